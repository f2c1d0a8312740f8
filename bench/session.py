"""bar sim's default session: the runner in a second process against the runner in-process.

Three things over the same simulated time (the default script, 21 s), in the same run:

* **process**: what ``bar sim configs/bar_lite.yaml`` does — the stack's Zenoh bridge, the
  runner as ``bar policy run`` in a second process, the session in lockstep with it;
* **in-process**: the same session with the same PolicyRunner on the stack's bus
  (``bar sim --runner inprocess``, also the fallback when no second process can start);
* **bare**: bench/sim.py's bare loop (``mj_step`` + a numpy MIT law) for as many simulated
  seconds.

It prints the session's wall time (the loop, as the summary's ``wall_time_s``), the start-up
of the runner (spawn until its liveliness token is seen), the per-policy-step round trip
the lockstep waited, both ratios against in-process and bare, and whether the aim is met:
the default session within 1.5× of the in-process one. The stack listens on a free port.

    python bench/session.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bar.cli.sim import SIM_SCRIPT
from bar.runtime import ControlLoop, build_stack
from bar.runtime.remote_runner import start_remote_runner
from bar.runtime.script import parse_script
from bar.runtime.session import run_session
from bar.validation import load_validated

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim import CONFIG as BARE_CONFIG  # bench/sim.py's bare loop: the same baseline
from sim import bare_runner

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
AIM = 1.5


def on_free_port(where: Path) -> Path:
    """bar_lite listening on a free loopback port (7448 may be another run's)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    here = where / "configs"
    here.mkdir()
    for source in CONFIGS.iterdir():
        if source.is_dir():
            (here / source.name).symlink_to(source, target_is_directory=True)
    (where / "statecharts").symlink_to(ROOT / "statecharts", target_is_directory=True)
    text = (CONFIGS / "bar_lite.yaml").read_text()
    path = here / "bar_lite.yaml"
    path.write_text(text.replace("tcp/127.0.0.1:7448", f"tcp/127.0.0.1:{port}"))
    return path


def bare_seconds(sim_seconds: float) -> float:
    """Wall time of bench/sim.py's bare mj_step + numpy MIT-law loop for ``sim_seconds``."""
    run = bare_runner(BARE_CONFIG)
    return sum(run(round(sim_seconds * 500))) / 1e9  # bar_lite's update_rate: 500 Hz


def session(config: Path, mode: str) -> dict[str, Any]:
    """One default session with the runner ``mode``; its times and lockstep figures."""
    report = load_validated(config)
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    t0 = time.perf_counter()
    runner = start_remote_runner(loop, config, mode)
    start_up = time.perf_counter() - t0
    try:
        assert runner.mode == mode, runner.note
        summary = run_session(loop, parse_script(SIM_SCRIPT))
        sent = dict(runner.bridge.sent) if runner.bridge is not None else {}
    finally:
        runner.close()
        loop.stop()
    out = runner.summary(loop)
    assert summary.final_state == "finished" and not summary.error, summary.error
    return {"wall": summary.wall_time_s, "sim": summary.sim_time_s, "start_up": start_up,
            "accepted": out["commands_accepted"], "lockstep": out.get("lockstep"), "sent": sent}


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    load_before = os.getloadavg()
    runs: dict[str, list[dict[str, Any]]] = {"process": [], "inprocess": []}
    bare: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bar-bench-session-") as tmp:
        config = on_free_port(Path(tmp))
        for _ in range(args.repeats):  # interleaved so machine noise hits all three alike
            for mode in runs:
                runs[mode].append(session(config, mode))
            bare.append(bare_seconds(runs["process"][-1]["sim"]))
    load_after = os.getloadavg()

    def median(mode: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[mode])

    proc, inproc, bare_wall = median("process", "wall"), median("inprocess", "wall"), \
        statistics.median(bare)
    proc_up, inproc_up = median("process", "start_up"), median("inprocess", "start_up")
    waits = [r["lockstep"] for r in runs["process"]]
    steps = statistics.median(w["waits"] + w["answered_before_wait"] for w in waits)
    round_trip = statistics.median(w["mean_wait_ms"] for w in waits)
    resends = sum(w["resends"] for w in waits)
    sim_s = runs["process"][0]["sim"]
    print(f"bar sim's default session, {sim_s:g} s simulated at 500 Hz, median of "
          f"{args.repeats}; load average {load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(f"  bare loop (mj_step + numpy MIT law): {bare_wall:7.3f} s wall")
    print(f"  session, runner in-process:          {inproc:7.3f} s wall "
          f"(+ {inproc_up:.3f} s runner start-up)")
    print(f"  session, runner in a second process: {proc:7.3f} s wall "
          f"(+ {proc_up:.3f} s runner start-up)")
    print(f"  lockstep: {steps:g} policy steps answered, mean round trip waited "
          f"{round_trip:.3f} ms per wait, {resends} resends in {args.repeats} runs; commands "
          f"accepted {[r['accepted'] for r in runs['process']]} (process), "
          f"{[r['accepted'] for r in runs['inprocess']]} (in-process)")
    puts = runs["process"][-1]["sent"]
    print(f"  Zenoh puts in the last process session: {sum(puts.values())} "
          f"({', '.join(f'{t} {n}' for t, n in sorted(puts.items()))})")
    print(f"  ratio process/in-process: {proc / inproc:.2f}x session, "
          f"{(proc + proc_up) / (inproc + inproc_up):.2f}x with start-up")
    print(f"  ratio process/bare: {proc / bare_wall:.2f}x; in-process/bare: "
          f"{inproc / bare_wall:.2f}x")
    met = "met" if proc / inproc <= AIM else "NOT met"
    print(f"  aim: default session within {AIM:g}x of the in-process runner: {met} "
          f"({proc / inproc:.2f}x)")


if __name__ == "__main__":
    main()
