"""nrftc.hw.timing: the miss accounting of CycleStats, the percentiles and the pacer's deadline arithmetic.

No timing bound is asserted here (timing goals are measured by ``nrftc hw run`` and tools/, not unit tests).
"""

from __future__ import annotations

import numpy as np
import pytest

from nrftc.hw.timing import CycleStats, Pacer, percentiles

MS = 1_000_000


def test_misses_runs_and_lost_samples():
    st = CycleStats(10, 1e-3)
    start = 0
    # on time, late, late, on time, a sample lost then on time, late
    for late, lost in [(False, 0), (True, 0), (True, 0), (False, 0), (False, 2), (True, 0)]:
        end = start + (2 * MS if late else MS // 2)
        st.record(start, 1000, end, start + MS, lost)
        start += MS
    s = st.summary()
    assert s["missed_deadlines"] == 2 + 2 + 1
    assert s["lost_samples"] == 2
    assert s["longest_miss_run"] == 2
    assert s["cycles"] == 6 and s["ticks"] == 8
    assert s["overrun_us"]["max"] == pytest.approx(1000.0)
    assert s["compute_us"]["p50"] == pytest.approx(1.0)


def test_run_of_misses_counts_lost_samples_in_a_row():
    st = CycleStats(4, 1e-3)
    assert st.record(0, 0, 2 * MS, MS) == 1
    assert st.record(MS, 0, 3 * MS, 2 * MS, lost=3) == 5  # the run the abort-after-N check sees
    assert st.record(2 * MS, 0, 2 * MS, 3 * MS) == 0


def test_period_error_is_the_start_interval_minus_the_period():
    st = CycleStats(3, 1e-3)
    for start in (0, MS + 300_000, 2 * MS + 100_000):
        st.record(start, 0, start, start + MS)
    np.testing.assert_array_equal(st.period_err_ns[:3], [0, 300_000, -200_000])
    assert st.summary()["period_error_us"]["max"] == pytest.approx(300.0)  # absolute values


def test_percentiles():
    p = percentiles(np.arange(1001.0))
    assert [p["p50"], p["p99"], p["p99.9"], p["max"]] == pytest.approx([500.0, 990.0, 999.0, 1000.0])
    assert percentiles(np.zeros(0)) == {"p50": 0.0, "p99": 0.0, "p99.9": 0.0, "max": 0.0}


class FakeClock:
    """``time.monotonic_ns`` and ``time.sleep`` of a clock that moves only when slept on (or advanced)."""

    def __init__(self):
        self.now = 10 * MS
        self.slept: list[int] = []

    def monotonic_ns(self) -> int:
        self.now += 1_000  # every reading costs 1 us (the spin ends)
        return self.now

    def sleep(self, s: float) -> None:
        self.slept.append(round(s * 1e9))
        self.now += round(s * 1e9)


@pytest.fixture
def clock(monkeypatch):
    import nrftc.hw.timing as timing

    c = FakeClock()
    monkeypatch.setattr(timing, "_now", c.monotonic_ns)
    monkeypatch.setattr(timing.time, "sleep", c.sleep)
    return c


def test_pacer_deadlines_are_absolute_sleep_then_spin(clock):
    pacer = Pacer(1e-3, spin=200e-6)
    first = pacer.start()
    for k in range(1, 4):
        woke = pacer.wait()
        assert first + (k - 1) * MS <= woke < first + (k - 1) * MS + 10_000  # returned at its deadline
        assert pacer.deadline_ns == first + k * MS  # start + k periods: not "now + period"
        assert clock.slept[-1] <= MS - 200_000  # slept until the spin window, then spun
    assert pacer.skipped == 0


def test_pacer_skips_the_deadlines_an_overrun_passed(clock):
    pacer = Pacer(1e-3, spin=0.0)
    first = pacer.start()
    pacer.wait()
    clock.now += 5 * MS + 300_000  # a cycle of 5.3 ms
    pacer.wait()
    assert pacer.skipped == 4  # the deadline at +1 ms is served late (wait returns at once), +2 .. +5 ms skipped
    assert pacer.deadline_ns > clock.now and (pacer.deadline_ns - first) % MS == 0


def test_pacer_refuses_a_bad_period():
    with pytest.raises(ValueError, match="period"):
        Pacer(0.0)
