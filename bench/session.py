"""bar sim's default session: the runner in a second process against the runner in-process.

Four things over the same simulated time (the default script, 21 s), in the same run:

* **process**: what ``bar sim configs/bar_lite.yaml`` does — the stack's Zenoh bridge, the
  runner as ``bar policy run`` in a second process started in the background (its start-up
  overlaps the session's first seconds; the simulation stands still for it only if it is
  not up at the first policy step it is needed for), the session in lockstep with it;
* **upfront**: the same, the runner's liveliness token waited for before the session
  begins (``bar sim --runner-start upfront``, how bar sim started it before);
* **in-process**: the same session with the same PolicyRunner on the stack's bus
  (``bar sim --runner inprocess``, also the fallback when no second process can start);
* **bare**: bench/sim.py's bare loop (``mj_step`` + a numpy MIT law) for as many simulated
  seconds.

For each runner way it prints the start-up before the session (spawn until the token for
upfront, the spawn alone in the background, building the runner in-process), the session
loop (the summary's ``wall_time_s``; for process, the wait for the runner to come up is
part of it and shown), and the two together, with the CPU seconds of bar sim and of the
runner process over the same span; then both ratios against in-process — the
session loop, and start-up plus session — and whether the aim is met: the default session
within 1.5× of the in-process one. ``--commands`` also times the whole ``bar sim`` command
(a subprocess: imports, validation, start-up, session, exit) each way, and judges the aim
on it too: in the background the runner's start-up overlaps the session's first seconds,
which the session-loop figure counts as standing still but the whole command does not
pay twice. The stack listens on
a free port.

    python bench/session.py [--repeats 3] [--commands]
"""

from __future__ import annotations

import argparse
import os
import resource
import socket
import statistics
import subprocess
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


WAYS = {"process": ("process", True), "upfront": ("process", False),
        "inprocess": ("inprocess", True)}
"""bench name → (runner mode, started in the background)."""


def session(config: Path, way: str) -> dict[str, Any]:
    """One default session with the runner ``way``; its times and lockstep figures."""
    mode, background = WAYS[way]
    report = load_validated(config)
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    t0, cpu0, child0 = time.perf_counter(), _cpu(resource.RUSAGE_SELF), \
        _cpu(resource.RUSAGE_CHILDREN)
    runner = start_remote_runner(loop, config, mode, background=background)
    start_up = time.perf_counter() - t0
    try:
        assert runner.mode == mode, runner.note
        summary = run_session(loop, parse_script(SIM_SCRIPT))
        total = time.perf_counter() - t0
        cpu = _cpu(resource.RUSAGE_SELF) - cpu0
        sent = dict(runner.bridge.sent) if runner.bridge is not None else {}
    finally:
        runner.close()
        loop.stop()
    runner_cpu = _cpu(resource.RUSAGE_CHILDREN) - child0  # the runner process, reaped
    out = runner.summary(loop)
    assert summary.final_state == "finished" and not summary.error, summary.error
    lockstep = out.get("lockstep") or {}
    return {"wall": summary.wall_time_s, "sim": summary.sim_time_s, "start_up": start_up,
            "total": total, "start_wait": lockstep.get("start_wait_s", 0.0),
            "came_up": out.get("came_up_after_s"), "accepted": out["commands_accepted"],
            "cpu": cpu, "runner_cpu": runner_cpu,
            "lockstep": out.get("lockstep"), "sent": sent}


def _cpu(who: int) -> float:
    use = resource.getrusage(who)
    return use.ru_utime + use.ru_stime


def command(config: Path, way: str) -> float:
    """Wall seconds of the whole ``bar sim CONFIG --quiet`` command the runner ``way``."""
    mode, background = WAYS[way]
    argv = [sys.executable, "-m", "bar.cli.main", "sim", str(config), "--quiet",
            "--runner", mode, "--runner-start", "background" if background else "upfront"]
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    wall = time.perf_counter() - t0
    assert done.returncode == 0, done.stdout + done.stderr
    return wall


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--commands", action="store_true",
                        help="also time the whole bar sim command each way (a subprocess)")
    args = parser.parse_args()
    load_before = os.getloadavg()
    runs: dict[str, list[dict[str, Any]]] = {way: [] for way in WAYS}
    commands: dict[str, list[float]] = {way: [] for way in WAYS}
    bare: list[float] = []
    with tempfile.TemporaryDirectory(prefix="bar-bench-session-") as tmp:
        config = on_free_port(Path(tmp))
        for _ in range(args.repeats):  # interleaved so machine noise hits all alike
            for way in WAYS:
                runs[way].append(session(config, way))
            bare.append(bare_seconds(runs["process"][-1]["sim"]))
            if args.commands:
                for way in WAYS:
                    commands[way].append(command(config, way))
    load_after = os.getloadavg()

    def median(way: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[way])

    bare_wall = statistics.median(bare)
    sim_s = runs["process"][0]["sim"]
    print(f"bar sim's default session, {sim_s:g} s simulated at 500 Hz, median of "
          f"{args.repeats}; load average {load_before[0]:.2f} before, {load_after[0]:.2f} after")
    print(f"  bare loop (mj_step + numpy MIT law): {bare_wall:7.3f} s wall")
    labels = {"inprocess": "runner in-process", "process": "second process, background",
              "upfront": "second process, upfront"}
    for way in ("inprocess", "upfront", "process"):
        up, wall, total = median(way, "start_up"), median(way, "wall"), median(way, "total")
        line = (f"  {labels[way] + ':':<29} start-up {up:6.3f} s + session {wall:6.3f} s "
                f"= {total:6.3f} s")
        if WAYS[way][0] == "process":
            came = [r["came_up"] for r in runs[way]]
            line += (f"  (runner up {statistics.median(c for c in came if c is not None):.2f} s"
                     f" after spawn; session stood still {median(way, 'start_wait'):.3f} s "
                     "for it)")
        print(line)
        print(f"  {'':<29} CPU: bar sim {median(way, 'cpu'):6.3f} s, runner process "
              f"{median(way, 'runner_cpu'):6.3f} s (start-up, session, exit)")
    for way in ("upfront", "process"):
        waits = [r["lockstep"] for r in runs[way]]
        steps = statistics.median(w["waits"] + w["answered_before_wait"] for w in waits)
        round_trip = statistics.median(w["mean_wait_ms"] for w in waits)
        resends = sum(w["resends"] for w in waits)
        print(f"  lockstep ({way}): {steps:g} policy steps answered, mean round trip waited "
              f"{round_trip:.3f} ms per wait, {resends} resends in {args.repeats} runs; "
              f"commands accepted {[r['accepted'] for r in runs[way]]}")
    print(f"  commands accepted in-process: {[r['accepted'] for r in runs['inprocess']]}")
    puts = runs["process"][-1]["sent"]
    print(f"  Zenoh puts in the last process session: {sum(puts.values())} "
          f"({', '.join(f'{t} {n}' for t, n in sorted(puts.items()))})")
    inproc, inproc_total = median("inprocess", "wall"), median("inprocess", "total")
    for way in ("upfront", "process"):
        wall, total = median(way, "wall"), median(way, "total")
        print(f"  ratio {way}/in-process: {wall / inproc:.2f}x session loop "
              f"({(wall - median(way, 'start_wait')) / inproc:.2f}x without standing still for "
              f"the runner), {total / inproc_total:.2f}x start-up + session")
    if args.commands:
        cmd = {way: statistics.median(commands[way]) for way in WAYS}
        print(f"  whole bar sim command: in-process {cmd['inprocess']:.3f} s, upfront "
              f"{cmd['upfront']:.3f} s, background {cmd['process']:.3f} s; ratios to "
              f"in-process {cmd['upfront'] / cmd['inprocess']:.2f}x (upfront), "
              f"{cmd['process'] / cmd['inprocess']:.2f}x (background)")
    proc = median("process", "wall")
    print(f"  ratio process/bare: {proc / bare_wall:.2f}x; in-process/bare: "
          f"{inproc / bare_wall:.2f}x")
    loop_ratio = proc / inproc
    print(f"  aim: default session within {AIM:g}x of the in-process runner, session loop "
          f"(standing still for the runner's start-up included): "
          f"{'met' if loop_ratio <= AIM else 'NOT met'} ({loop_ratio:.2f}x; "
          f"{median('process', 'total') / inproc_total:.2f}x with the spawn)")
    if args.commands:
        whole = cmd["process"] / cmd["inprocess"]
        print(f"  aim, the whole bar sim command (what a user waits for: imports, validation, "
              f"the runner's start-up, session, exit): {'met' if whole <= AIM else 'NOT met'} "
              f"({whole:.2f}x)")


if __name__ == "__main__":
    main()
