"""nrftc.hw.loop: the LoopRunner on an in-process fake robot: the safe stop on every way out, the abort after N
missed deadlines, and a hot path that allocates nothing that outlives a cycle (tracemalloc over 1,000 cycles)."""

from __future__ import annotations

import time
import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest

from nrftc.hw.loop import LoopRunner, LoopSettings
from nrftc.hw.safety import SafetyFilter, SafetyLimits
from nrftc.simulation.log import log_buffers
from nrftc.simulation.loop import ReferenceTable
from nrftc.simulation.port import STATUS_OK, RobotSilent, State

NQ = NV = M = 2


class FakeRobot:
    """A robot that owns the clock: its seq is the number of periods since connect (a stalled loop skips seqs)."""

    owns_clock = True
    nq, nv = NQ, NV

    def __init__(self, period=1e-3, silent_at=None, on_read=None, real_time=True, frozen_at=None, stale_at=None):
        self.period = period
        self.silent_at = silent_at
        self.on_read = on_read
        self.real_time = real_time
        self.frozen_at = frozen_at  # from this read on, the same sample again and again
        self.stale_at = stale_at  # from this read on, the same sample, its arrival time too (a driver that hangs)
        self.state = State(0.0, np.zeros(NQ), np.full(NV, 0.5), np.zeros(NV), STATUS_OK, 0, np.zeros(M), 0)
        self.written: list[np.ndarray] = []
        self.keep = False
        self.stopped = 0
        self.reads = 0

    def connect(self):
        self.t0 = time.monotonic_ns()
        return self.state

    def read(self):
        self.reads += 1
        if self.on_read is not None:
            self.on_read(self.reads)
        if self.silent_at is not None and self.reads >= self.silent_at:
            raise RobotSilent(0.01, "no state")
        st = self.state
        if self.stale_at is not None and self.reads >= self.stale_at:
            return st
        if self.frozen_at is not None and self.reads >= self.frozen_at:
            st.received_ns = time.monotonic_ns()
            return st
        if self.real_time:
            time.sleep(self.period / 4)
            st.seq = max(st.seq + 1, (time.monotonic_ns() - self.t0) // round(self.period * 1e9))
        else:
            st.seq += 1
        st.t = st.seq * self.period
        st.received_ns = time.monotonic_ns()
        return st

    def write(self, tau):
        if self.keep:
            self.written.append(np.array(tau))

    def stop(self):
        self.stopped += 1

    def stats(self):
        return {"reads": self.reads}


class StubLaw:
    """compute -> a fixed torque (preallocated); ``bad_at``: NaN from that call; ``sleep``: seconds per call."""

    def __init__(self, bad_at=None, sleep=0.0, raise_at=None):
        self.tau = np.array([0.1, -0.1])
        self.nan = np.array([np.nan, 0.0])
        self.calls = 0
        self.bad_at, self.sleep, self.raise_at = bad_at, sleep, raise_at
        self.last = SimpleNamespace(
            e=np.zeros(M), edot=np.zeros(M), s=np.zeros(M), Fx=np.zeros(M), sigma_min=1.0, regularized=False
        )
        self.placement = SimpleNamespace(translation=np.zeros(3), rotation=np.eye(3))

    def compute(self, t, q, v, xd, xd_dot, xd_ddot, f_ext=None):
        self.calls += 1
        if self.sleep:
            time.sleep(self.sleep)
        if self.raise_at is not None and self.calls >= self.raise_at:
            raise ZeroDivisionError("a user law divided by zero")
        if self.bad_at is not None and self.calls >= self.bad_at:
            return self.nan
        return self.tau


def runner(robot, law, n=200, settings=None, damping=2.0):
    ref = ReferenceTable(np.zeros((n + 10_000, M)), np.zeros((n + 10_000, M)), np.zeros((n + 10_000, M)), None)
    big = np.full(NV, 1e3)
    limits = SafetyLimits(rate=1e9, damping=damping, stop_time=0.005)
    safety = SafetyFilter(big, -big, big, big, robot.period, limits)
    return LoopRunner(robot, law, safety, ref, log_buffers(n, M, NQ, NV), settings)


def test_a_full_run_logs_every_cycle_then_stops_safely():
    robot = FakeRobot(real_time=False)
    robot.keep = True
    r = runner(robot, StubLaw(), n=50)
    res = r.run()
    assert (res.status, res.reason, res.rows) == ("ok", "", 50)
    assert res.stats["cycles"] == 50
    np.testing.assert_array_equal(r.buf["tau"][:50], np.tile([0.1, -0.1], (50, 1)))
    # the safe stop: -D v ramped to zero (D = 2, v = 0.5), then stop()
    ramp = np.array(robot.written[50:])
    np.testing.assert_allclose(ramp[0], [-1.0, -1.0])
    np.testing.assert_allclose(ramp[-1], [0.0, 0.0])
    assert np.all(np.diff(ramp[:, 0]) > 0) and robot.stopped == 1


def test_nan_from_the_law_safe_stops_and_is_never_written():
    robot = FakeRobot(real_time=False)
    robot.keep = True
    res = runner(robot, StubLaw(bad_at=10), n=50).run()
    assert res.status == "stopped" and "not finite" in res.reason and res.rows == 9
    assert all(np.isfinite(w).all() for w in robot.written)
    assert robot.stopped == 1


def test_an_exception_of_the_law_safe_stops_with_its_message():
    robot = FakeRobot(real_time=False)
    res = runner(robot, StubLaw(raise_at=5), n=50).run()
    assert res.status == "stopped" and "ZeroDivisionError: a user law divided by zero" in res.reason
    assert robot.stopped == 1


def test_a_silent_robot_safe_stops():
    robot = FakeRobot(real_time=False, silent_at=20)
    res = runner(robot, StubLaw(), n=50).run()
    assert res.status == "stopped" and res.reason.startswith("robot silent") and res.rows == 20  # connect + 19 reads
    assert robot.stopped == 1


def test_the_watchdog_stops_a_host_paced_loop_whose_state_stops_changing():
    robot = FakeRobot(real_time=False, frozen_at=30)
    robot.owns_clock = False  # the host paces (Pacer) and read() returns at once, fresh or not
    res = runner(robot, StubLaw(), n=200, settings=LoopSettings(watchdog=0.01)).run()
    assert res.status == "stopped" and "has not changed for" in res.reason
    assert 30 < res.rows <= 30 + 12  # at most 10 ms at (at least) 1 ms per cycle, then the stop
    assert robot.stopped == 1


def test_a_host_paced_robot_whose_state_stops_aging_safe_stops():
    """A driver that hangs hands out the same sample, arrival time and all: the watchdog measures on the host's
    clock (it measured on the sample's, which never moved: only the miss counter stopped such a run, and not with
    a large ``abort_after``)."""
    robot = FakeRobot(real_time=False, stale_at=30)
    robot.owns_clock = False
    res = runner(robot, StubLaw(), n=200, settings=LoopSettings(watchdog=0.01, abort_after=10_000)).run()
    assert res.status == "stopped" and ("has not changed for" in res.reason or "ms old" in res.reason), res.reason
    assert 30 <= res.rows <= 30 + 12 and robot.stopped == 1


def test_sequence_jump_is_never_complete():
    """seq jumps from 286 past the reference's end: a safe stop (it ended "ok" after 287 of 2001 cycles), with the
    lost samples counted as the misses they are."""

    def jump(reads):
        if reads == 287:
            robot.state.seq = 10**6

    robot = FakeRobot(real_time=False, on_read=jump)
    r = runner(robot, StubLaw(), n=2001)
    r.ref = ReferenceTable(np.zeros((2001, M)), np.zeros((2001, M)), np.zeros((2001, M)), None)
    res = r.run()
    assert res.status == "stopped" and res.rows == 287, (res.status, res.rows)
    assert "jumped from 286 to 1000001" in res.reason and "the abort after 20" in res.reason
    assert res.stats["seq_jumps"] == 1 and res.stats["lost_samples"] == 10**6 - 286
    assert robot.stopped == 1


def test_a_small_jump_is_counted_and_the_run_goes_on():
    def skip(reads):
        if reads == 50:
            robot.state.seq += 5  # 5 samples lost (fewer than abort_after in a row)

    robot = FakeRobot(real_time=False, on_read=skip)
    res = runner(robot, StubLaw(), n=100).run()
    assert (res.status, res.rows) == ("ok", 100)
    assert res.stats["seq_jumps"] == 1 and res.stats["lost_samples"] == 5


def test_stream_restart_at_zero_is_refused():
    """A robot that owns the clock starts its seq again at 0 mid-run: refused at once (it ran on, the reference
    started over)."""

    def restart(reads):
        if reads == 100:
            robot.state.seq = -1  # the read adds 1: seq 0

    robot = FakeRobot(real_time=False, on_read=restart)
    res = runner(robot, StubLaw(), n=300).run()
    assert res.status == "stopped" and res.rows == 100, (res.status, res.rows, res.reason)
    assert "seq went back (0 after 99)" in res.reason and res.stats["seq_restarts"] == 1
    assert robot.stopped == 1


def test_repeats_up_to_max_seq_faults_are_tolerated_and_counted():
    def repeat(reads):
        if reads in (40, 80):
            robot.state.seq -= 1  # the same sample again

    robot = FakeRobot(real_time=False, on_read=repeat)
    res = runner(robot, StubLaw(), n=200).run()
    assert res.status == "stopped" and res.rows == 40 and "seq repeated (39 after 39)" in res.reason, res.reason
    robot = FakeRobot(real_time=False, on_read=repeat)
    res = runner(robot, StubLaw(), n=200, settings=LoopSettings(max_seq_faults=2)).run()
    assert (res.status, res.rows, res.stats["seq_repeats"], res.stats["seq_restarts"]) == ("ok", 200, 2, 0)
    with pytest.raises(ValueError, match="max_seq_faults"):
        LoopSettings(max_seq_faults=-1)


def test_a_stalled_law_counts_overruns_and_the_abort_fires():
    robot = FakeRobot(period=1e-3)
    res = runner(robot, StubLaw(sleep=5e-3), n=500, settings=LoopSettings(abort_after=20)).run()
    assert res.status == "stopped" and "consecutive missed deadlines (the abort after 20)" in res.reason
    assert res.stats["longest_miss_run"] >= 20
    assert res.stats["overrun_us"]["max"] > 1000.0 and res.stats["lost_samples"] > 0
    assert res.rows < 20  # a run of >= 20 misses within a handful of 5 ms cycles


@pytest.mark.parametrize("exc", [KeyboardInterrupt, SystemExit])
def test_a_signal_in_the_loop_safe_stops_and_is_kept_for_the_caller(exc):
    def boom(reads):
        if reads == 30:
            raise exc()

    robot = FakeRobot(real_time=False, on_read=boom)
    res = runner(robot, StubLaw(), n=50).run()
    assert isinstance(res.interrupt, exc) and res.status == "stopped" and res.rows == 30
    assert robot.stopped == 1


JUMPY = '''
import time

import numpy as np

from nrftc.hw.robots import RobotPlugin, register_robot
from nrftc.simulation.port import STATUS_OK, State


class Jumpy:
    """Holds the start state; host-paced; its seq jumps from 286 to 1,000,000."""

    owns_clock = False

    def __init__(self, exp):
        self.nq, self.nv, self.period = exp.plant_model.nq, exp.plant_model.nv, exp.sim.control_dt
        q, v = np.array(exp.q0, float), np.array(exp.v0, float)
        self.st = State(0.0, q, v, np.zeros(self.nv), STATUS_OK, 0, np.zeros(0), time.monotonic_ns())

    def connect(self):
        return self.st

    def read(self):
        st = self.st
        st.seq = 10**6 if st.seq == 286 else st.seq + 1
        st.t, st.received_ns = st.seq * self.period, time.monotonic_ns()
        return st

    def write(self, tau):
        pass

    def stop(self):
        pass

    def stats(self):
        return {}


class JumpyPlugin(RobotPlugin):
    def open(self, ctx):
        return Jumpy(ctx.exp)


register_robot("jumpy", JumpyPlugin, replace=True)
'''


def test_hw_run_whose_robot_jumps_past_the_end_fails_and_exits_1(tmp_path, capsys):
    """``nrftc hw run`` on a robot whose seq jumps past the reference's end after 287 of 2001 cycles: ``failed``,
    exit 1 (it said ``complete``, exit 0)."""
    import json
    from pathlib import Path

    from nrftc.cli import main
    from nrftc.hw.robots import ROBOTS

    plugin = tmp_path / "jumpy.py"
    plugin.write_text(JUMPY)
    config = Path(__file__).resolve().parents[1] / "configs" / "paper_table2.yaml"
    out = tmp_path / "run"
    try:
        code = main(["hw", "run", str(config), "--backend", "jumpy", "--plugin", str(plugin), "--controller",
                     "NRFTC", "--duration", "2", "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime",
                     "--quiet", "--out", str(out)])  # fmt: skip
    finally:
        ROBOTS.pop("jumpy")  # the registry is the process's: leave it as it was
    printed = capsys.readouterr()
    assert code == 1, printed
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and "jumped from 286 to 1000000" in run["message"]
    loop = json.loads((out / "metrics.json").read_text())["NRFTC"]["loop"]
    assert loop["cycles"] == 287 and loop["seq_jumps"] == 1 and loop["status"] == "stopped"


def test_the_hot_path_allocates_nothing_that_outlives_a_cycle():
    """tracemalloc between cycle 100 and cycle 1,100: the traced memory does not grow, and no more than a few
    blocks allocated in nrftc/hw or nrftc/simulation (the one loop, the recorder) are alive (a per-cycle list append
    or array would leave 1,000)."""
    marks = {}

    def mark(reads):
        if reads in (100, 1100):
            marks[reads] = (tracemalloc.get_traced_memory()[0], tracemalloc.take_snapshot())

    robot = FakeRobot(real_time=False, on_read=mark)
    r = runner(robot, StubLaw(), n=1200)
    tracemalloc.start()
    try:
        res = r.run()
    finally:
        tracemalloc.stop()
    assert res.status == "ok" and res.rows == 1200
    (m0, s0), (m1, s1) = marks[100], marks[1100]
    filt = [tracemalloc.Filter(True, "*nrftc/hw/*"), tracemalloc.Filter(True, "*nrftc/simulation/*")]
    diff = s1.filter_traces(filt).compare_to(s0.filter_traces(filt), "lineno")
    # alive now and not then: at most the loop's current counters (an int above 256 is an object, 100 is cached);
    # anything kept per cycle would leave about 1,000 blocks
    assert sum(max(d.count_diff, 0) for d in diff) <= 8, [d for d in diff if d.count_diff > 0]
    # the second snapshot itself is traced memory; it is far smaller than 1,000 cycles of anything
    assert m1 - m0 < 64 * 1024
