"""Benchmark: the MIT codec's throughput, and a 500 Hz ``bar run`` on 12 simulated motors.

1. **Codec**: frames encoded and decoded per second by bar's vectorized codec, for a
   tick's worth of motors (12 per call) and for large batches, against a baseline measured
   in the same run: the usual per-motor pure-Python packing (one motor at a time, float
   math then shifts, as most MIT-mode libraries do it; decoding Damiao replies with their
   state and temperatures). Both encode the same commands; the bench checks they agree to
   one count (the baseline uses float64, the firmware and bar float32).
2. **bar run**: a 12-joint robot (bar_lite's legs, from ``configs/bar_lite_can.yaml``) on
   two virtual buses of six simulated motors, run by ``bar run`` as a user runs it, for
   ``--seconds`` (default 20) through damp → load → standby → locomotion → damp. Printed:
   achieved rate, period jitter p50/p99/max, tick work, overruns, and the CAN traffic per
   bus against what a 1 Mbit/s bus carries (about 8,000 standard 8-byte frames a second).

Nothing is asserted: figures are printed. Run from the repository root::

    python bench/can_bus.py [--seconds 20] [--no-run]
"""

from __future__ import annotations

import sys
from pathlib import Path

# This file is named can.py: drop its folder from the path so that `import can` finds
# python-can, not this script.
if sys.path and Path(sys.path[0] or ".").resolve() == Path(__file__).resolve().parent:
    sys.path.pop(0)

import argparse
import os
import platform
import re
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable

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
from bar.hardware.mit.spec import BITS_PER_FRAME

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


def bench_run(seconds: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        config = legs_config(Path(tmp))
        script = (f"1.0:damp,2.0:load,{min(6.5, seconds - 2):g}:start_locomotion,"
                  f"{max(seconds - 1.5, 0.1):g}:damp")
        cmd = [sys.executable, "-m", "bar.cli.main", "run", str(config), "--duration",
               f"{seconds:g}", "--script", script]
        print(f"\nbar run: {LEGS} simulated motors (2 virtual buses of 6) at 500 Hz for "
              f"{seconds:g} s")
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                              env=os.environ | {"PYTHONPATH": str(ROOT)})
    out = proc.stdout
    if proc.returncode != 0:
        print(f"  bar run failed ({proc.returncode}):\n{out}\n{proc.stderr}")
        return
    for line in out.splitlines():
        if line.startswith(("real-time", "CPU affinity", "memory:", "loop:", "period jitter",
                            "tick work", "overruns", "ended:")) or " → " in line:
            print("  " + line.strip())
    m = re.search(r"frames sent (\d+), frames received (\d+)", out)
    t = re.search(r"loop: \d+ ticks in ([\d.]+) s", out)
    if m and t:
        sent, received, elapsed = int(m.group(1)), int(m.group(2)), float(t.group(1))
        per_bus = (sent + received) / elapsed / 2
        capacity = 1_000_000 / BITS_PER_FRAME
        print(f"  CAN: {per_bus:,.0f} frames/s per bus (commands + replies) = "
              f"{per_bus / capacity:.0%} of the ~{capacity:,.0f} a 1 Mbit/s bus carries")
    c = re.search(r"CAN: (.*)", out)
    if c:
        print("  counters: " + c.group(1))


def main() -> int:
    """Run both parts."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="length of the bar run")
    ap.add_argument("--no-run", action="store_true", help="only the codec")
    args = ap.parse_args()
    print(f"{platform.python_implementation()} {platform.python_version()}, numpy "
          f"{np.__version__}, {os.cpu_count()} CPUs, {platform.machine()}")
    bench_codec()
    if not args.no_run:
        bench_run(args.seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
