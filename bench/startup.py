"""Benchmark: how long ``bar --help``, ``bar --version`` and ``bar validate`` take to start.

Each is run as a fresh process, side by side with ``python -c "import numpy"`` (the
baseline: what any numeric Python tool pays), turn by turn so that machine load falls on
both alike; medians over the repeats. Printed: seconds for each, the ratio, and whether
the aim (``bar --help`` ≤ 2× the baseline) is met. Nothing is asserted. Run from the
repository root::

    python bench/startup.py [--repeats 9]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = [sys.executable, "-c", "import numpy"]
COMMANDS = {
    "bar --help": ["--help"],
    "bar --version": ["--version"],
    "bar validate configs/bar_lite.yaml": ["validate", "configs/bar_lite.yaml"],
    "bar validate configs/bar_lite_can.yaml": ["validate", "configs/bar_lite_can.yaml"],
    "bar diagram configs/bar_lite.yaml": ["diagram", "configs/bar_lite.yaml"],
}
AIM = 2.0


def seconds(argv: list[str]) -> float:
    """Wall seconds of one run of ``argv`` in a fresh process (output discarded)."""
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)
    return time.perf_counter() - t0


def main() -> int:
    """Time each command against the baseline and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    bar = [sys.executable, "-m", "bar.cli.main"]
    seconds(BASELINE)  # warm the file cache for both sides
    for argv in COMMANDS.values():
        seconds(bar + argv)
    base: list[float] = []
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        base.append(seconds(BASELINE))
        for name, argv in COMMANDS.items():
            times[name].append(seconds(bar + argv))
    b = statistics.median(base)
    print(f"{'command':40s} {'s':>7s} {'ratio':>7s}")
    label = 'python -c "import numpy" (baseline)'
    print(f"{label:40s} {b:7.3f} {1.0:6.2f}×")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:40s} {m:7.3f} {m / b:6.2f}×")
    ratio = statistics.median(times["bar --help"]) / b
    print(f"aim bar --help ≤ {AIM}× import numpy: {'met' if ratio <= AIM else 'NOT met'}"
          f" ({ratio:.2f}×)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
