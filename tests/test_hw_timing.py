"""nrftc.hw.timing: the miss accounting of CycleStats, the percentiles and the pacer's deadline arithmetic.

No timing bound is asserted here (timing goals are measured by ``nrftc hw run`` and tools/, not unit tests).
"""

from __future__ import annotations

import time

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


def test_pacer_deadlines_are_absolute_and_overruns_skip():
    pacer = Pacer(2e-3, spin=0.0)
    first = pacer.start()
    t = pacer.wait()
    assert t >= first
    assert pacer.deadline_ns == first + pacer.period_ns  # start + 2 periods: not "now + period"
    time.sleep(0.011)  # more than 5 periods late
    pacer.wait()
    assert pacer.skipped >= 4
    assert pacer.deadline_ns > time.monotonic_ns()
    assert (pacer.deadline_ns - first) % pacer.period_ns == 0


def test_pacer_refuses_a_bad_period():
    with pytest.raises(ValueError, match="period"):
        Pacer(0.0)
