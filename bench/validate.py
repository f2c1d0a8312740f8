"""Benchmark: ``bar validate``'s chart check on charts of 10, 50 and 100 states.

Each chart is a chain of stiff states (zero_torque, damping, finished and n - 3 standby
states linked by guarded load edges), checked against bar_lite's controllers exactly as
``bar validate`` checks a robot's chart: structure, kinds, then the exhaustive run of the
real python-statemachine machine. The baseline, measured in the same run, is reading and
schema-checking the same chart file (YAML with positions + pydantic) without checking it.
Printed: seconds per check, its multiple of the baseline, and the checker's work (sends,
machine instances). Nothing is asserted. Run from the repository root::

    python bench/validate.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "unit" / "modes"))

from test_checks_stiffness import chain_chart  # noqa: E402

from bar.modes.checks import ExploreStats, check_chart  # noqa: E402
from bar.modes.spec import load_chart  # noqa: E402
from bar.validation import controller_facts, validate_path  # noqa: E402


def best_of(repeats: int, fn) -> float:  # type: ignore[no-untyped-def]
    """The fastest of ``repeats`` runs of ``fn``, seconds (the least disturbed by load)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    """Print the table."""
    loaded = validate_path(ROOT / "configs/bar_lite.yaml").loaded
    assert loaded is not None
    facts = controller_facts(loaded)
    print(f"{'states':>6}  {'load (s)':>9}  {'check (s)':>9}  {'×load':>6}  {'sends':>6}  "
          f"{'machines':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in (10, 50, 100):
            path = Path(tmp) / f"chart{n}.yaml"
            path.write_text(chain_chart(n))
            base = best_of(5, lambda p=path: load_chart(p))
            stats = ExploreStats()
            problems = check_chart(load_chart(path), facts, stats)
            assert not problems, problems
            check = best_of(3, lambda p=path: check_chart(load_chart(p), facts))
            print(f"{n:>6}  {base:>9.4f}  {check:>9.4f}  {check / base:>6.1f}  "
                  f"{stats.sends:>6}  {stats.machines:>8}")


if __name__ == "__main__":
    main()
