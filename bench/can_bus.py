"""Benchmark: the MIT codec, the driver's own cost per tick, and a 500 Hz ``bar run``.

1. **Codec**: frames encoded and decoded per second by bar's vectorized codec, for a
   tick's worth of motors and for large batches, against a baseline measured in the same
   run: the usual per-motor pure-Python packing (one motor at a time, float math then
   shifts, as most MIT-mode libraries do it; decoding Damiao replies with their state and
   temperatures). Both encode the same commands; the bench checks they agree to one count.
2. **Driver per tick**: the ``mit_can`` driver on 12 (bar_lite's legs, two buses of six)
   and 23 motors (``configs/bar_lite_can.yaml``, four buses), the simulated firmware in
   its own processes behind socket-pair buses, the bench pinned to its last CPU (real time
   where permitted) as ``bar run`` pins the loop. Measured: the CPU time of the driver's
   thread for one ``read`` + ``write`` (``time.thread_time``: the firmware's processes and
   the time spent blocked waiting for replies are not in it), against a baseline measured
   in the same run on the same buses and firmware: bare python-can sending the same
   encoded frames and receiving the same replies (``bus.send`` per frame, ``bus.recv``
   until every reply came). The ratio is the driver's cost over python-can's own. Beside
   it, the CPU time of the firmware processes per tick (``/proc/PID/schedstat``).
3. **bar run**: ``--motors`` 12 or 23 (default 23) simulated motors, run by ``bar run`` as
   a user runs it, for ``--seconds`` through damp → load → standby → locomotion → damp,
   with ``--summary``. Printed: achieved rate, period jitter, tick work, overruns, motor
   faults, the host tuning that took effect, and the CAN traffic per bus against what a
   1 Mbit/s bus carries (about 8,000 standard 8-byte frames a second).

Nothing is asserted: figures are printed, with the load average (the machine may be
shared). Run from the repository root::

    python bench/can_bus.py [--motors 23] [--seconds 20] [--ticks 3000] [--no-run]
"""

from __future__ import annotations

import sys
from pathlib import Path

# This file is named can.py: drop its folder from the path so that `import can` finds
# python-can, not this script.
if sys.path and Path(sys.path[0] or ".").resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)

import argparse
import contextlib
import json
import logging
import os
import platform
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from ruamel.yaml import YAML

from bar.hardware.mit.codec import (
    FORMAT_CODES,
    Ranges,
    ReplyFormat,
    decode_replies,
    encode_commands,
    encode_replies,
)
from bar.hardware.mit.driver import MitCanHardware
from bar.hardware.mit.spec import BITS_PER_FRAME
from bar.runtime.stack import make_hardware
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "bar_lite_can.yaml"
LEGS = 12


# ---------------------------------------------------------------------------- baseline
def _f2u(x: float, lo: float, hi: float, bits: int) -> int:
    x = min(max(x, lo), hi)
    return int((x - lo) * ((1 << bits) - 1) / (hi - lo))


def baseline_encode(cmds: list[tuple[float, float, float, float, float]],
                    r: tuple[float, float, float, float, float]) -> list[bytes]:
    """One motor at a time, in plain Python."""
    pm, vm, kpm, kdm, tm = r
    out = []
    for p, v, kp, kd, t in cmds:
        pi, vi = _f2u(p, -pm, pm, 16), _f2u(v, -vm, vm, 12)
        kpi, kdi, ti = _f2u(kp, 0, kpm, 12), _f2u(kd, 0, kdm, 12), _f2u(t, -tm, tm, 12)
        out.append(bytes((pi >> 8, pi & 0xFF, vi >> 4, ((vi & 0xF) << 4) | (kpi >> 8),
                          kpi & 0xFF, kdi >> 4, ((kdi & 0xF) << 4) | (ti >> 8), ti & 0xFF)))
    return out


def baseline_decode(frames: list[bytes], r: tuple[float, float, float, float, float]
                    ) -> list[tuple[int, int, float, float, float, int, int]]:
    """One Damiao reply at a time, in plain Python: id, state, p, v, t, temperatures."""
    pm, vm, _, _, tm = r
    out = []
    for d in frames:
        pi = (d[1] << 8) | d[2]
        vi = (d[3] << 4) | (d[4] >> 4)
        ti = ((d[4] & 0xF) << 8) | d[5]
        out.append((d[0] & 0xF, d[0] >> 4, pi * 2 * pm / 65535 - pm, vi * 2 * vm / 4095 - vm,
                    ti * 2 * tm / 4095 - tm, d[6], d[7]))
    return out


def _rate(fn: Callable[[], object], frames: int, repeats: int = 7) -> float:
    """Frames per second: the median of ``repeats`` timed runs."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return frames / statistics.median(times)


def _codec_row(n: int, loops: int, rng: np.random.Generator,
               r5: tuple[float, float, float, float, float]) -> str:
    cmd = [rng.uniform(-14, 14, n), rng.uniform(-50, 50, n), rng.uniform(0, 500, n),
           rng.uniform(0, 5, n), rng.uniform(-60, 60, n)]
    r = Ranges.symmetric(*r5, n=n)
    out = np.empty((n, 8), dtype=np.uint8)
    rows = [(float(cmd[0][i]), float(cmd[1][i]), float(cmd[2][i]), float(cmd[3][i]),
             float(cmd[4][i])) for i in range(n)]
    mine, _ = encode_commands(*cmd, r, out=out.copy())
    theirs = np.frombuffer(b"".join(baseline_encode(rows, r5)), np.uint8).reshape(n, 8)
    diff = np.abs(mine.astype(int) - theirs.astype(int)).max()
    replies = encode_replies(np.arange(n) & 0xF, cmd[0], cmd[1], cmd[4], r, ReplyFormat.DAMIAO)
    lengths = np.full(n, 8)
    formats = np.full(n, FORMAT_CODES[ReplyFormat.DAMIAO], dtype=np.int8)
    reply_bytes = [bytes(row) for row in replies]

    def enc() -> None:
        for _ in range(loops):
            encode_commands(*cmd, r, out=out)

    def enc_base() -> None:
        for _ in range(loops):
            baseline_encode(rows, r5)

    def dec() -> None:
        for _ in range(loops):
            decode_replies(replies, lengths, formats, r)

    def dec_base() -> None:
        for _ in range(loops):
            baseline_decode(reply_bytes, r5)

    e, eb = _rate(enc, n * loops), _rate(enc_base, n * loops)
    d, db = _rate(dec, n * loops), _rate(dec_base, n * loops)
    return (f"  {n:>7}  {e:>12,.0f} {eb:>12,.0f} {e / eb:>5.2f}x   {d:>12,.0f} {db:>12,.0f} "
            f"{d / db:>5.2f}x   (counts agree within {diff} in the last byte)")


def bench_codec() -> None:
    """Print the codec table."""
    rng = np.random.default_rng(1)
    r5 = (12.5, 45.0, 500.0, 5.0, 54.0)
    print("codec: frames per second (median of 7), bar's vectorized codec vs a per-motor "
          "pure-Python baseline")
    print(f"  {'batch':>7}  {'encode bar':>12} {'baseline':>12} {'ratio':>6}   "
          f"{'decode bar':>12} {'baseline':>12} {'ratio':>6}")
    for n, loops in ((LEGS, 2000), (23, 2000), (10_000, 3)):
        print(_codec_row(n, loops, rng, r5))
    print(f"  one 1 Mbit/s bus carries ~{1_000_000 / BITS_PER_FRAME:,.0f} frames/s; a 500 Hz "
          f"tick of {LEGS} motors is {LEGS * 500:,} commands/s")


# ------------------------------------------------------------------------- bar run
def legs_config(folder: Path) -> Path:
    """bar_lite_can.yaml cut to its 12 leg joints, on two buses of six."""
    yaml = YAML()
    data = yaml.load(CONFIG.read_text())
    joints = data["robot"]["joints"][:LEGS]
    names = [j["name"] for j in joints]
    data["robot"]["joints"] = joints
    data["robot"]["name"] = "bar_lite_legs"
    data["hardware"]["motors"] = [m for m in data["hardware"]["motors"] if m["joint"] in names]
    for spec in data["controller_manager"]["controllers"].values():
        params = spec.get("params") or {}
        for key, value in list(params.items()):
            if isinstance(value, list) and len(value) > LEGS:
                params[key] = value[:LEGS]
    data["mode_manager"] = {"statechart": str(ROOT / "statecharts" / "mode_manager.yaml")}
    path = folder / "bar_lite_legs_can.yaml"
    with path.open("w") as f:
        yaml.dump(data, f)
    return path


def config_for(motors: int, folder: Path) -> Path:
    """The robot file with ``motors`` motors (12: the legs; 23: the whole robot)."""
    return legs_config(folder) if motors == LEGS else CONFIG


# --------------------------------------------------------------------- driver per tick
def _percentile(a: list[float], q: float) -> float:
    s = sorted(a)
    return s[round(q * (len(s) - 1))] if s else 0.0


def _driver(config: Path) -> MitCanHardware:
    report = validate_path(config)
    assert report.loaded is not None, report.problems
    hw = make_hardware(report.loaded)
    assert isinstance(hw, MitCanHardware)
    return hw


def bench_driver_tick(motors: int, ticks: int, folder: Path) -> str:
    """One row: the driver's CPU µs per tick and bare python-can's, same buses, same run."""
    hw = _driver(config_for(motors, folder))
    hw.start()
    try:
        n = hw.map.n
        cmd = np.zeros((n, 5))
        cmd[:, 3] = 5.0  # a soft hold: a realistic command, kp 5, kd 0.5
        cmd[:, 4] = 0.5
        period = 0.002
        driver_us: list[float] = []
        pids = _firmware_pids(hw)
        fw0 = _cpu_ns(pids)
        t0 = time.perf_counter()
        for k in range(ticks):
            t = time.perf_counter() - t0
            c0 = time.thread_time_ns()
            hw.read(t)
            hw.write(cmd, t)
            driver_us.append((time.thread_time_ns() - c0) / 1000.0)
            _sleep_until(t0 + (k + 1) * period)
        firmware_us = (_cpu_ns(pids) - fw0) / 1000.0 / ticks
        late = hw.counters.late_replies
        buses = [(b.bus, b.messages) for b in hw._buses if b.bus is not None]
        window = hw.spec.reply_window_ms / 1000.0
        base_us: list[float] = []
        t0 = time.perf_counter()
        for k in range(ticks):
            c0 = time.thread_time_ns()
            _bare_exchange(buses, window)
            base_us.append((time.thread_time_ns() - c0) / 1000.0)
            _sleep_until(t0 + (k + 1) * period)
        faults = int(hw.state.motor_fault.sum())
    finally:
        hw.stop()
    d50, d99 = _percentile(driver_us, 0.5), _percentile(driver_us, 0.99)
    b50, b99 = _percentile(base_us, 0.5), _percentile(base_us, 0.99)
    sent = ticks * motors
    return (f"  {motors:>6}  {d50:>9.0f} {d99:>9.0f}   {b50:>9.0f} {b99:>9.0f}   "
            f"{d50 / b50:>5.2f}x   {d50 - b50:>8.0f}   {firmware_us:>9.0f} "
            f"{firmware_us / (period * 1e6):>6.0%}   ({late} of {sent} replies after the "
            f"window, {faults} motors faulted at the end)")


def _firmware_pids(hw: MitCanHardware) -> list[int]:
    """The pids of the simulated firmware processes (not their launcher, which waits)."""
    pids = getattr(hw.sim, "pids", {})
    return [pid for name, pid in pids.items() if name != "launcher"]


def _cpu_ns(pids: list[int]) -> int:
    """CPU time the processes ran, ns (``/proc/PID/schedstat``: the scheduler's own sum)."""
    total = 0
    for pid in pids:
        with contextlib.suppress(OSError, ValueError, IndexError):  # a process gone
            total += int(Path(f"/proc/{pid}/schedstat").read_text().split()[0])
    return total


def _sleep_until(deadline: float) -> None:
    remaining = deadline - time.perf_counter()
    if remaining > 0:
        time.sleep(remaining)


def _bare_exchange(buses: list[tuple[Any, list[Any]]], window: float) -> None:
    """python-can alone: send each bus's frames, receive as many replies (or time out)."""
    for bus, messages in buses:
        for msg in messages:
            bus.send(msg)
    deadline = time.perf_counter() + window
    for bus, messages in buses:
        want = len(messages)
        while want:
            remaining = deadline - time.perf_counter()
            if remaining <= 0 or bus.recv(timeout=remaining) is None:
                break
            want -= 1
    for bus, _ in buses:  # late ones, as the driver takes them at its next read
        while bus.recv(timeout=0.0) is not None:
            pass


def bench_driver(ticks: int) -> None:
    """Print the driver-cost table for 12 and 23 motors."""
    print(f"\ndriver per tick: CPU time of the driver's thread (µs, {ticks} ticks at ~500 Hz; "
          "the firmware runs in other processes); firmware: the CPU time of all its "
          "processes per tick, and that as a share of one CPU")
    before = _placement()
    placed = _place_like_bar_run()
    print(f"  the driver's thread: {placed} (as bar run places the loop: the firmware then "
          "runs on the other CPUs)")
    print(f"  {'motors':>6}  {'driver p50':>9} {'p99':>9}   {'python-can':>9} {'p99':>9}   "
          f"{'ratio':>6}   {'on top':>8}   {'firmware':>9} {'share':>6}")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for motors in (LEGS, 23):
                print(bench_driver_tick(motors, ticks, Path(tmp)), flush=True)
    finally:
        _restore(before)  # the bar run started next must not inherit them


def _placement() -> tuple[set[int], int, int] | None:
    try:
        return (set(os.sched_getaffinity(0)), os.sched_getscheduler(0),
                os.sched_getparam(0).sched_priority)
    except (AttributeError, OSError):
        return None


def _restore(placement: tuple[set[int], int, int] | None) -> None:
    if placement is None:
        return
    cpus, policy, priority = placement
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, cpus)


def _place_like_bar_run() -> str:
    """Pin this process to its last CPU, at SCHED_FIFO 80 where permitted (as bar run does),
    so that the firmware processes, started after, go to the CPUs it leaves."""
    done: list[str] = []
    try:
        cpu = max(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        done.append(f"pinned to CPU {cpu}")
    except (AttributeError, OSError):
        done.append("not pinned")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(80))
        done.append("SCHED_FIFO 80")
    except (AttributeError, OSError):
        done.append("normal scheduling (real time not permitted)")
    return ", ".join(done)


def bench_run(seconds: float, motors: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        config = config_for(motors, Path(tmp))
        summary_path = Path(tmp) / "summary.json"
        loco = min(6.5, seconds - 2)
        script = (f"1.0:damp,2.0:load,{loco:g}:start_locomotion,"
                  f"{max(seconds - 1.5, loco + 0.5):g}:damp,{seconds - 0.5:g}:quit")
        cmd = [sys.executable, "-m", "bar.cli.main", "run", str(config), "--no-transport",
               "--script", script, "--summary", str(summary_path)]
        print(f"\nbar run: {motors} simulated motors (firmware in its own processes) at 500 Hz "
              f"for {seconds:g} s, load average {_load()}")
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                              env=os.environ | {"PYTHONPATH": str(ROOT)})
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
    out = proc.stdout
    if proc.returncode != 0:
        print(f"  bar run ended with {proc.returncode}:\n{out}\n{proc.stderr}")
    for line in out.splitlines():
        if line.startswith(("real-time", "CPU affinity", "memory:", "loop:", "period jitter",
                            "tick work", "overruns", "ended:", "firmware:", "session:")) \
                or " → " in line:
            print("  " + line.strip())
    if summary is None:
        return
    ticks = summary["ticks"]
    print(f"  summary: {summary['achieved_rate_hz']:.2f} Hz, overruns {summary['overruns']} "
          f"({100 * summary['overruns'] / max(ticks, 1):.2f} % of {ticks} ticks), jitter p99 "
          f"{summary['jitter_us']['p99']:.0f} µs, motor faults "
          f"{summary['motor_faults']}, safety events {len(summary['safety_events'])}")
    print("  host tuning: " + "; ".join(f"{k}: {v}" for k, v in summary["host_tuning"].items()))
    elapsed = ticks / max(summary["achieved_rate_hz"], 1e-9)
    capacity = 1_000_000 / BITS_PER_FRAME
    for bus, c in summary["buses"].items():
        per_s = (c["sent"] + c["received"]) / elapsed
        print(f"  {bus}: {c}; {per_s:,.0f} frames/s = {per_s / capacity:.0%} of a 1 Mbit/s bus")


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main() -> int:
    """Run every part."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="length of the bar run")
    ap.add_argument("--motors", type=int, choices=(LEGS, 23), default=23,
                    help="motors of the bar run (12: the legs; 23: the whole robot)")
    ap.add_argument("--ticks", type=int, default=3000, help="ticks of each driver measurement")
    ap.add_argument("--no-run", action="store_true", help="only the codec and the driver")
    args = ap.parse_args()
    print(f"{platform.python_implementation()} {platform.python_version()}, numpy "
          f"{np.__version__}, {os.cpu_count()} CPUs, {platform.machine()}, load average "
          f"{_load()}")
    logging.getLogger("bar.hardware.mit.driver").setLevel(logging.ERROR)  # counted instead
    bench_codec()
    bench_driver(args.ticks)
    if not args.no_run:
        bench_run(args.seconds, args.motors)
    return 0


if __name__ == "__main__":
    sys.exit(main())
