"""Issue 30, point 1: the red team's findings about the safety filter and the safe stop, one test each.

Each drives the real :class:`~nrftc.hw.loop.LoopRunner` (the one control loop) with the real
:class:`~nrftc.hw.safety.SafetyFilter` and the paper's NRFTC controller on the two-link arm, on a small fake robot
written here: the arm's own model integrated by semi-implicit Euler, reporting what the test wants (a NaN, a
5000 N m torque, a NaN velocity). Each of these tests fails on the code before the fix (the filter seeded its
rate limit with the reported torque and clamped before rate-limiting; the safe stop skipped the rate limit and
multiplied a NaN velocity out).
"""

from __future__ import annotations

import json
import textwrap
import time
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from nrftc.experiment.config import load_experiment
from nrftc.hw.loop import LoopRunner
from nrftc.hw.safety import SafetyFilter, SafetyLimits
from nrftc.simulation.log import log_buffers
from nrftc.simulation.port import STATUS_OK, State

from .conftest import ROOT
from .test_cli import cli

PAPER = ROOT / "configs" / "paper_table2.yaml"
STEP = 1.0  # the default rate limit, 1000 N m/s, at the paper's 1 ms period: 1 N m per cycle
TOL = 1e-9  # far above the rounding of prev +- 1 N m at these torques (ulp(100) ~ 1.4e-14), far below a finding


@pytest.fixture(scope="module")
def paper():
    """The paper's experiment (0.5 s) and its NRFTC controller (compiled once for the module)."""
    exp = load_experiment(PAPER, ["sim.T=0.5"])
    return exp, exp.build_controllers()[0]


class LyingArm:
    """The two-link arm (its plant model, semi-implicit Euler at the control period), reporting the torque it
    applies (the last command) unless the script says otherwise.

    Args:
        exp: the experiment (plant model, start state, period).
        tau_at: read index (0: the connect state) -> the tau_measured to report instead.
        v_at: read index -> the velocity to report instead (the arm itself moves on its true state).
    """

    owns_clock = True

    def __init__(self, exp: Any, tau_at: dict[int, Any] | None = None, v_at: dict[int, Any] | None = None):
        self.model = exp.plant_model
        self.data = self.model.createData()
        self.nq, self.nv, self.period = self.model.nq, self.model.nv, exp.sim.control_dt
        self.q, self.v = np.array(exp.q0, float), np.array(exp.v0, float)
        self.tau = np.zeros(self.nv)
        self.tau_at, self.v_at = tau_at or {}, v_at or {}
        self.k = 0
        self.written: list[np.ndarray] = []
        self.qs: list[np.ndarray] = []  # the q of every state reported, by read index
        self.newest_q: list[np.ndarray] = []
        self.stopped = 0

    def _state(self) -> State:
        tau = np.array(self.tau_at.get(self.k, self.tau), float)
        v = np.array(self.v_at.get(self.k, self.v), float)
        self.qs.append(self.q.copy())
        return State(self.k * self.period, self.q.copy(), v, tau, STATUS_OK, self.k, np.zeros(0), time.monotonic_ns())

    def connect(self) -> State:
        return self._state()

    def write(self, tau: np.ndarray) -> None:
        self.written.append(np.array(tau, float))
        self.newest_q.append(self.qs[-1])  # the q of the newest state the loop had when it wrote this
        self.tau = np.array(tau, float)

    def read(self) -> State:
        applied = np.where(np.isfinite(self.tau), self.tau, 0.0)  # a real drive would reject a NaN; hold zero
        a = pin.aba(self.model, self.data, self.q, self.v, applied)
        self.v = self.v + self.period * a
        self.q = self.q + self.period * self.v
        self.k += 1
        return self._state()

    def stop(self) -> None:
        self.stopped += 1

    def stats(self) -> dict[str, int]:
        return {}


def run(paper: Any, robot: LyingArm, effort: float, n: int = 300) -> tuple[Any, np.ndarray, dict]:
    """The loop for n cycles with the default safety limits and this effort clamp on both joints; returns
    (LoopResult, every command written (k, nv), the log buffers)."""
    exp, ctrl = paper
    ctrl.reset()
    rb, dt = exp.robot, exp.sim.control_dt
    table = exp.reference_samples(np.arange(n) * dt)
    safety = SafetyFilter(np.full(rb.nv, effort), rb.q_lower, rb.q_upper, rb.velocity_limit, dt, SafetyLimits())
    buf = log_buffers(n, rb.task.m, rb.nq, rb.nv)
    res = LoopRunner(robot, ctrl, safety, table, buf).run()
    assert robot.stopped == 1
    return res, np.array(robot.written), buf


def gravity(exp: Any, q: np.ndarray) -> np.ndarray:
    """G(q) (nv,) [N m] of the controller's model (computed here, independently of nrftc's method)."""
    model = exp.robot.model
    return pin.computeGeneralizedGravity(model, model.createData(), np.asarray(q, float)).copy()


def assert_rate_limited(written: np.ndarray, start: np.ndarray) -> None:
    """Every command within 1 N m of the one before, the first within 1 N m of ``start``."""
    steps = np.abs(np.diff(np.vstack([start, written]), axis=0))
    assert steps.max() <= STEP + TOL, f"a step of {steps.max():.4g} N m (limit {STEP} N m per cycle)"


def test_nan_tau_measured_at_connect_gives_no_nan_command(paper):
    """Finding: a NaN ``tau_measured`` in the first state seeded the rate limit: 1794 of 1898 commands NaN."""
    arm = LyingArm(paper[0], tau_at={0: [np.nan, 0.0]})
    res, written, _ = run(paper, arm, 1000.0)
    assert np.isfinite(written).all(), f"{int((~np.isfinite(written)).any(axis=1).sum())} NaN commands"
    assert res.status == "stopped" and "tau_measured is not finite" in res.reason, res.reason


def test_reported_5000_nm_at_connect_never_exceeds_the_effort_limit(paper):
    """Finding: a reported 5000 N m gave commands of 4999, 4998, ... N m against an effort limit of 1000."""
    arm = LyingArm(paper[0], tau_at={0: [5000.0, 5000.0]})
    res, written, _ = run(paper, arm, 1000.0)
    assert np.abs(written).max() <= 1000.0, f"a command of {np.abs(written).max():.6g} N m"
    assert res.status == "stopped" and "measured torque 5000" in res.reason, res.reason


def test_reported_100_nm_with_a_20_nm_limit_never_exceeds_20(paper):
    """Finding: with a 20 N m limit and 100 N m reported, the largest command was 99 N m."""
    arm = LyingArm(paper[0], tau_at={0: [100.0, 100.0]})
    res, written, _ = run(paper, arm, 20.0)
    assert np.abs(written).max() <= 20.0, f"a command of {np.abs(written).max():.6g} N m"
    assert res.status == "stopped"


def test_a_reported_torque_inside_its_bound_still_never_seeds_the_rate_limit(paper):
    """A plausible reported torque (30 N m against a 20 N m clamp: under the measured-torque bound, 2 x 20)
    runs, and the first command starts from the model's gravity torque, clamped, not from the report."""
    exp = paper[0]
    arm = LyingArm(exp, tau_at={0: [30.0, 30.0]})
    res, written, _ = run(paper, arm, 20.0)
    assert (res.status, res.rows) == ("ok", 300), res.reason
    assert np.abs(written).max() <= 20.0, f"a command of {np.abs(written).max():.6g} N m"
    seed = np.clip(gravity(exp, exp.q0), -20.0, 20.0)
    assert_rate_limited(written, seed)


def test_nan_tau_measured_mid_run_safe_stops_with_a_reason(paper):
    """Finding: a NaN ``tau_measured`` mid-run ended up silently in the log."""
    arm = LyingArm(paper[0], tau_at={100: [0.0, np.nan]})
    res, written, buf = run(paper, arm, 1000.0)
    assert res.status == "stopped" and res.rows == 100, (res.status, res.rows, res.reason)
    assert "the measured torque tau_measured is not finite (joint 1: nan) at t = 0.100 s" in res.reason
    assert np.isfinite(buf["tau_applied"][: res.rows]).all()
    assert np.isfinite(written).all()


def test_safe_stop_with_nan_velocity_sends_only_finite_commands(paper):
    """Finding: with a NaN velocity in the state, 101 commands of ``[-0, nan]`` went out."""
    arm = LyingArm(paper[0], v_at={k: [0.0, np.nan] for k in range(100, 1000)})  # the velocity sensor is gone
    res, written, _ = run(paper, arm, 1000.0)
    assert np.isfinite(written).all(), f"{int((~np.isfinite(written)).any(axis=1).sum())} non-finite commands"
    assert res.status == "stopped" and "velocity v is not finite" in res.reason, res.reason
    # with v unknown, the stop ramps the last command to the hold (G at the stop's q) within the rate limit
    assert_rate_limited(written, written[0])
    assert written[-1].tolist() == np.clip(gravity(paper[0], arm.newest_q[res.rows]), -1000.0, 1000.0).tolist()


def test_safe_stop_respects_the_rate_limit(paper):
    """Finding: the safe stop skipped the torque-rate limit (113 N m to 0 in one tick)."""
    exp = paper[0]
    arm = LyingArm(exp)
    res, written, _ = run(paper, arm, 1000.0)
    assert (res.status, res.rows) == ("ok", 300)
    assert np.abs(written[res.rows - 1]).max() > 10 * STEP  # the law holds the arm up: tens of N m at the end
    assert_rate_limited(written, np.clip(gravity(exp, exp.q0), -1000.0, 1000.0))
    # the stop ends at the hold, G at the q where it began (not zero torque: the arm is held, not dropped),
    # reached within the rate limit
    assert written[-1].tolist() == np.clip(gravity(exp, arm.newest_q[res.rows]), -1000.0, 1000.0).tolist()


NAN_ARM = '''
"""A robot whose first state reports a NaN joint torque (then what it applies)."""
import time

import numpy as np
import pinocchio as pin

from nrftc.hw.robots import RobotPlugin, register_robot
from nrftc.simulation.port import STATUS_OK, State


class NanArm:
    owns_clock = False

    def __init__(self, model, q0, v0, period):
        self.model, self.data = model, model.createData()
        self.nq, self.nv, self.period = model.nq, model.nv, period
        self.q, self.v = np.array(q0, float), np.array(v0, float)
        self.tau = np.array([np.nan] * self.nv)
        self.k = 0
        self.bad = 0

    def _state(self):
        return State(self.k * self.period, self.q, self.v, self.tau, STATUS_OK, self.k, np.zeros(0),
                     time.monotonic_ns())

    def connect(self):
        return self._state()

    def write(self, tau):
        if np.isfinite(tau).all():
            self.tau = np.array(tau, float)
        else:  # a drive rejects it and holds the last torque (zero at first); counted
            self.bad += 1
            self.tau = np.where(np.isfinite(self.tau), self.tau, 0.0)

    def read(self):
        a = pin.aba(self.model, self.data, self.q, self.v, self.tau)
        self.v = self.v + self.period * a
        self.q = self.q + self.period * self.v
        self.k += 1
        return self._state()

    def stop(self):
        pass

    def stats(self):
        return {"non_finite_commands": self.bad}


class NanArmPlugin(RobotPlugin):
    def open(self, ctx):
        exp = ctx.exp
        return NanArm(exp.plant_model, exp.q0, exp.v0, exp.sim.control_dt)


register_robot("nan_arm", NanArmPlugin)
'''


def test_nan_tau_measured_at_connect_fails_the_hw_run_not_complete(tmp_path):
    """Finding: the NaN ``tau_measured`` run exited 0 (``complete``); it is a safe stop: ``failed``, exit 1."""
    plugin = tmp_path / "nan_arm.py"
    plugin.write_text(textwrap.dedent(NAN_ARM))
    out = tmp_path / "run"
    r = cli(
        "hw", "run", str(PAPER), "--backend", "nan_arm", "--plugin", str(plugin), "--controller", "NRFTC",
        "--duration", "0.2", "--out", str(out), "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime",
        "--quiet", "--abort-after", "100000",
    )  # fmt: skip
    run_json = json.loads((out / "run.json").read_text())
    loop = json.loads((out / "metrics.json").read_text())["NRFTC"]["loop"]
    assert (r.returncode, run_json["status"]) == (1, "failed"), (r.returncode, run_json["status"], r.stderr)
    assert "tau_measured is not finite" in run_json["message"], run_json["message"]
    assert loop["status"] == "stopped" and "tau_measured is not finite" in loop["reason"]
    assert loop["non_finite_commands"] == 0


def test_the_initial_state_is_the_models_gravity_torque_or_zero(paper):
    """What the fix rests on: ``LoopRunner.initial_torque`` is G(q) of the controller's model at a finite q inside
    the limits (``Robot.gravity_torque``), and zero for a NaN q or one beyond the limits."""
    from nrftc.core.exceptions import InputError

    exp, ctrl = paper
    rb = exp.robot
    np.testing.assert_allclose(rb.gravity_torque(exp.q0), gravity(exp, exp.q0), rtol=0, atol=1e-12)
    with pytest.raises(InputError, match="q"):
        rb.gravity_torque(np.zeros(3))
    safety = SafetyFilter(rb.effort_limit, rb.q_lower, rb.q_upper, rb.velocity_limit, exp.sim.control_dt)
    table = exp.reference_samples(np.arange(3) * exp.sim.control_dt)
    runner = LoopRunner(LyingArm(exp), ctrl, safety, table, log_buffers(3, rb.task.m, rb.nq, rb.nv))

    def first(q):
        return runner.initial_torque(State(0.0, np.array(q, float), np.zeros(2), np.full(2, 5000.0)))

    np.testing.assert_array_equal(first(exp.q0), rb.gravity_torque(exp.q0))  # never the reported 5000 N m
    assert first([np.nan, 0.0]).tolist() == [0.0, 0.0]
    assert first([4.0, 0.0]).tolist() == [0.0, 0.0]  # beyond the +-pi limit of joint 0
