"""The pacer: a fixed grid of deadlines, overruns, dropped periods, jitter, gc."""

from __future__ import annotations

import gc

import pytest

from bar.runtime.pacer import Pacer, gc_paused


class FakeTime:
    """A clock that moves only when slept on or told to (sleep lands a little late)."""

    def __init__(self, oversleep: float = 30e-6) -> None:
        self.t = 100.0
        self.oversleep = oversleep
        self.sleeps: list[float] = []

    def clock(self) -> float:
        self.t += 1e-6  # every look costs a microsecond, so spinning ends
        return self.t

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s + self.oversleep


def make(period: float = 0.002) -> tuple[Pacer, FakeTime]:
    ft = FakeTime()
    return Pacer(period, spin_s=200e-6, clock=ft.clock, sleep=ft.sleep), ft


def test_deadlines_lie_on_a_grid_and_are_met_by_spinning() -> None:
    pacer, ft = make()
    pacer.start()
    t0 = ft.t
    for k in range(1, 101):
        ft.t += 0.0005  # the tick's work
        assert pacer.wait() is False
        assert ft.t >= t0 + k * 0.002 - 1e-9  # never early
        assert ft.t < t0 + k * 0.002 + 1e-5  # and late by only the spin's step
    s = pacer.stats()
    assert s.ticks == 100 and s.overruns == 0 and s.missed_periods == 0
    assert s.rate_hz == pytest.approx(500.0, rel=1e-3)
    assert s.jitter_max < 1e-5
    assert s.work_p50 == pytest.approx(0.0005, abs=1e-5)
    assert all(x == pytest.approx(0.002 - 0.0005 - 200e-6, abs=1e-5) for x in ft.sleeps)


def test_an_overrun_starts_the_next_tick_at_once_and_drops_whole_periods() -> None:
    pacer, ft = make()
    pacer.start()
    t0 = ft.t
    ft.t += 0.0025  # late by half a period
    assert pacer.wait() is True
    ft.t += 0.0001
    assert pacer.wait() is False
    assert ft.t == pytest.approx(t0 + 0.004, abs=1e-5)  # back on the grid
    ft.t += 0.0071  # due at 0.006, now 0.0111: that tick runs late, 0.008 and 0.010 are lost
    assert pacer.wait() is True
    assert pacer.overruns == 2 and pacer.missed_periods == 2
    ft.t += 0.0001
    pacer.wait()
    assert ft.t == pytest.approx(t0 + 0.012, abs=1e-5)
    s = pacer.stats()
    assert s.overruns == 2 and s.jitter_max == pytest.approx(0.0051, abs=1e-4)


def test_percentiles_over_the_recent_window() -> None:
    pacer, ft = make()
    pacer.start()
    for k in range(50):
        ft.t += 0.003 if k == 10 else 0.0002
        pacer.wait()
    assert pacer.stats().jitter_max > 0.0009
    assert pacer.stats(last=20).jitter_p99 < 1e-4


def test_period_must_be_positive() -> None:
    with pytest.raises(ValueError, match="positive"):
        Pacer(0.0)


def test_gc_is_off_inside_and_young_garbage_is_collected_in_idle_time() -> None:
    pacer, ft = make()
    was = gc.isenabled()
    with gc_paused():
        assert not gc.isenabled()
        pacer.start()
        for _ in range(5):
            junk = [[] for _ in range(2000)]
            for a in junk:
                a.append(a)  # cycles only the collector can free
            del junk
            ft.t += 0.0002
            pacer.wait()
    assert gc.isenabled() == was
    assert pacer.gc_collections >= 1
