"""What ``--record`` costs the control thread: bar_lite in MuJoCo, ticks with and without it.

Four ways, interleaved repeat by repeat in the same run, the same simulated seconds each:
no recording (the baseline); ``inline`` (encodes CDR, JSON and the /tf bodies in the
control thread); ``thread`` (the control thread queues copies, a writer thread in the same
interpreter encodes and writes, competing for the GIL); ``process`` (``bar run``'s and
``bar sim``'s way: the control thread copies numbers into a shared-memory ring, a writer
process encodes and writes). Measured: the control thread's wall time per tick, mean and
p99 (``loop.tick()`` alone; the writer thread or process runs beside it as in a command).
Each way twice: free-running (as ``bar sim`` ticks: the writer process cannot keep up,
and encodes flat out beside the loop) and paced at the loop's period (as ``bar run``
ticks on the wall clock). The process way is timed with ``full="drop"`` (``bar run``) and
its drops are printed;
``bar sim`` uses ``full="wait"``, which waits only when the ring (4096 rows) is full.
The recording's scene is built before timing (in the writer process: beside it).
Aim: the writer process's way costs the control thread at most 1.5× the baseline (mean
tick).

    python bench/record.py [--seconds 2] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from bar.record import McapRecorder
from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs/bar_lite.yaml"
AIM = 1.5


def tick_times(sim_seconds: float, mode: str, out: Path, paced: bool = False) -> np.ndarray:
    """Seconds per tick of the control thread, recording ``mode`` (none/inline/thread/process);
    ``paced``: one tick per loop period of wall time, as ``bar run`` ticks (free-running,
    as ``bar sim`` does, otherwise)."""
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    loop.start()
    recorder = None
    if mode != "none":
        recorder = McapRecorder(out, loop, writer=mode)  # type: ignore[arg-type]
    mm = stack.mode_manager
    assert mm.trigger("damp").success and mm.trigger("load").success
    ticks = round(sim_seconds * stack.update_rate)
    times = np.empty(ticks)
    period = loop.period
    due = time.perf_counter()
    for i in range(ticks):
        t0 = time.perf_counter()
        loop.tick()
        times[i] = time.perf_counter() - t0
        if paced:
            due += period
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
    if recorder is not None:
        recorder.close()
        assert not recorder.error and recorder.messages > 0, recorder.error
        if recorder.dropped:
            print(f"  ({mode}: {recorder.dropped} items dropped)")
    loop.stop()
    return times


def main() -> None:
    """Run and print both sides, the ratio, and whether the aim is met."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    modes = ("none", "inline", "thread", "process")
    print(f"bar_lite, {args.seconds:g} s simulated x {args.repeats}, load average "
          f"{os.getloadavg()[0]:.2f} at the start")
    ratio = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for paced in (False, True):
            results: dict[str, list[np.ndarray]] = {mode: [] for mode in modes}
            for r in range(args.repeats):
                for mode in modes:
                    results[mode].append(tick_times(args.seconds, mode,
                                                    Path(tmp) / f"{r}.mcap", paced))
            print(("paced at the loop's period, as bar run ticks" if paced else
                   "free-running, as bar sim ticks") +
                  f" (load average {os.getloadavg()[0]:.2f})")
            means = {}
            for mode, runs in results.items():
                means[mode] = statistics.median(float(t.mean()) for t in runs)
                p99 = statistics.median(float(np.percentile(t, 99)) for t in runs)
                print(f"  {mode:<10}  mean tick {means[mode] * 1e6:8.1f} us   "
                      f"p99 {p99 * 1e6:8.1f} us")
            for mode in modes[1:]:
                print(f"  {mode} / none: {means[mode] / means['none']:.2f}x")
            ratio = means["process"] / means["none"]
            print(f"  aim: the writer process's recording at most {AIM:g}x the baseline: "
                  f"{'met' if ratio <= AIM else 'NOT met'} ({ratio:.2f}x)")


if __name__ == "__main__":
    main()
