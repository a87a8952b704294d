"""The ``franka`` robot (``nrftc.hw.franka``) against a recording fake of pylibfranka's Python API (no arm here).

The fake stands in for pylibfranka 0.21.3 (``Robot``, ``start_torque_control()`` -> ``readOnce()`` /
``writeOnce(Torques)``, ``Model.gravity(state)``, its exception classes, as the wheel's ``_pylibfranka.pyi`` declares
them): it records every call with its arguments and returns scripted states, one packet (1 ms on the arm's clock) per
``readOnce``.
"""

from __future__ import annotations

import json
import sys
import types
from types import SimpleNamespace

import numpy as np
import pytest

from nrftc.cli import main
from nrftc.core.exceptions import ConfigError
from nrftc.experiment.config import load_experiment
from nrftc.hw.franka import FrankaError, FrankaRobot
from nrftc.hw.robots import ROBOTS, RobotContext, franka_joint_order
from nrftc.simulation.port import STATUS_STOPPED

from .conftest import ROOT

PANDA = ROOT / "configs" / "panda_figure8.yaml"
Q0 = [-1.58, 0.627, 0.21, -2.407, 0.485, 0.705, 0.334]  # the config's start [rad]
EFFORT = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]  # the URDF's (Franka's datasheet values) [N m]
NAMES = [f"panda_joint{i}" for i in range(1, 8)]
HOST = "172.16.0.2"


class FakeFranka:
    """A recording fake of pylibfranka: ``calls`` is every call as ``(name, args)``; ``fail`` maps a call's name to
    the exception it raises (``readOnce#k``: the k-th readOnce only); the other attributes are what the arm reports."""

    def __init__(self):
        self.calls: list[tuple[str, tuple]] = []
        self.fail: dict[str, BaseException] = {}
        self.q = list(Q0)
        self.dq = [0.01 * (i + 1) for i in range(7)]  # [rad/s]
        self.tau_j = [0.1, -25.0, 0.5, 20.0, 0.3, 1.8, 0.0]  # [N m], gravity included
        self.gravity = [0.0, -24.0, 0.4, 19.5, 0.2, 1.7, 0.0]  # the robot's model [N m]
        self.mode, self.errors, self.success = "Move", "", 1.0
        self.reads = 0
        self.t0 = 98.765  # the arm's clock at the first packet [s]
        mod = types.ModuleType("pylibfranka")
        mod.FrankaException = type("FrankaException", (Exception,), {})
        for name in ("ControlException", "NetworkException", "RealtimeException", "CommandException"):
            setattr(mod, name, type(name, (RuntimeError,), {}))
        fake = self

        class Duration:
            def __init__(self, s):
                self.s = s

            def to_sec(self):
                return self.s

        class Errors:
            def __init__(self, text):
                self.text = text

            def __bool__(self):
                return bool(self.text)

            def __str__(self):
                return self.text

        class Torques:
            def __init__(self, tau_J):
                if len(tau_J) != 7:  # as pybind11's FixedSize(7): a TypeError
                    raise TypeError("__init__(): incompatible constructor arguments")
                self.tau_J, self.motion_finished = list(tau_J), False

        class Model:
            def gravity(self, state):
                fake.call("Model.gravity", state.k)
                return list(fake.gravity)

        class ActiveControl:
            def readOnce(self):
                fake.reads += 1
                fake.call("readOnce")
                fake.call(f"readOnce#{fake.reads}")
                state = SimpleNamespace(
                    k=fake.reads, q=list(fake.q), dq=list(fake.dq), tau_J=list(fake.tau_j),
                    time=Duration(fake.t0 + 0.001 * (fake.reads - 1)), robot_mode=SimpleNamespace(name=fake.mode),
                    current_errors=Errors(fake.errors), control_command_success_rate=fake.success,
                )  # fmt: skip
                return state, Duration(0.001)

            def writeOnce(self, command):
                fake.call("writeOnce", list(command.tau_J), command.motion_finished)

        class Robot:
            def __init__(self, robot_ip_address, realtime_config=None):
                fake.call("Robot", robot_ip_address)

            def load_model(self):
                fake.call("load_model")
                return Model()

            def start_torque_control(self):
                fake.call("start_torque_control")
                return ActiveControl()

            def stop(self):
                fake.call("Robot.stop")

        for cls in (Duration, Errors, Torques, Model, Robot):
            setattr(mod, cls.__name__, cls)
        self.module = mod

    def call(self, name: str, *args):
        self.calls.append((name, args))
        if name in self.fail:
            raise self.fail[name]

    def names(self) -> list[str]:
        return [c[0] for c in self.calls if "#" not in c[0]]

    def args(self, name: str) -> list[tuple]:
        return [a for n, a in self.calls if n == name]

    def error(self, kind: str, text: str) -> BaseException:
        return getattr(self.module, kind)(text)


@pytest.fixture
def franka(monkeypatch) -> FakeFranka:
    fake = FakeFranka()
    monkeypatch.setitem(sys.modules, "pylibfranka", fake.module)
    return fake


@pytest.fixture(scope="module")
def exp():
    return load_experiment(PANDA, ["sim.T=0.05"])


def _robot(exp):
    return ROBOTS["franka"]().open(RobotContext(exp=exp, n=51, controller="NRFTC", robot_ip=HOST))


def test_connect_starts_torque_control_and_reads_the_first_packet(franka, exp):
    robot = _robot(exp)
    assert (robot.period, robot.owns_clock, robot.nq, robot.nv) == (0.001, True, 7, 7)
    st = robot.connect()
    assert franka.names() == ["Robot", "load_model", "start_torque_control", "readOnce", "Model.gravity"]
    assert franka.args("Robot") == [(HOST,)]
    # units: libfranka's rad, rad/s, N m reach the state unscaled; tau_measured is tau_J (gravity included)
    assert st.q.tolist() == Q0 and st.v.tolist() == franka.dq and st.tau_measured.tolist() == franka.tau_j
    assert (st.t, st.seq, st.status) == (0.0, 0, 0) and len(st.f_ext) == 0


def test_the_robots_own_gravity_is_taken_off_the_laws_full_torque(franka, exp):
    """libfranka's torques are "without gravity and friction": writeOnce gets tau - Model.gravity(state), so that
    the arm's tau_c = tau_d + tau_f + tau_g is the law's torque (plus friction compensation)."""
    robot = _robot(exp)
    robot.connect()
    tau = np.array([1.0, -20.0, 3.0, 18.0, 0.5, 1.0, -0.25])
    robot.write(tau)
    sent, finished = franka.args("writeOnce")[0]
    np.testing.assert_allclose(sent, tau - np.array(franka.gravity), rtol=0, atol=1e-12)
    assert finished is False
    franka.gravity = [0.0, -30.0, 0.0, 25.0, 0.0, 2.0, 0.0]  # the next state's gravity: the next command's
    robot.read()
    robot.write(tau)
    np.testing.assert_allclose(franka.args("writeOnce")[1][0], tau - np.array(franka.gravity), rtol=0, atol=1e-12)
    # the gravity is the one of the state the command answers
    assert [a for n, a in franka.calls if n in ("Model.gravity", "readOnce#1", "readOnce#2")][1::2] == [(1,), (2,)]


def test_joints_are_mapped_by_name_whatever_the_models_order(franka):
    names = [f"left_fr3_joint{i}" for i in (7, 6, 5, 4, 3, 2, 1)]  # a model listing joint 7 first, prefixed
    model = SimpleNamespace(names=["universe", *names], njoints=8, nv=7,
                            joints=[None, *(SimpleNamespace(nq=1, nv=1, idx_v=i) for i in range(7))])  # fmt: skip
    order, by_v = franka_joint_order(model)
    assert order == [6, 5, 4, 3, 2, 1, 0] and by_v == names
    robot = FrankaRobot(HOST, order, np.array(EFFORT[::-1]), by_v)
    franka.q, franka.gravity = [0.1 * (i + 1) for i in range(7)], [0.0] * 7
    st = robot.connect()
    assert st.q.tolist() == pytest.approx([0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1])
    assert st.tau_measured.tolist() == franka.tau_j[::-1]
    robot.write(np.arange(1.0, 8.0))  # model order: joint 7 first
    assert franka.args("writeOnce")[0][0] == [7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]


def test_a_model_that_is_not_a_franka_is_refused_naming_its_joints():
    ur5 = load_experiment(ROOT / "configs" / "ur5_circle_pose.yaml", ["sim.T=0.01"])
    with pytest.raises(ConfigError) as err:
        ROBOTS["franka"]().preflight(ur5, HOST)
    msg = str(err.value)
    assert "shoulder_pan_joint" in msg and "fr3_joint1" in msg and "\n" not in msg


def test_the_period_must_be_the_fcis_1_ms(franka):
    slow = load_experiment(PANDA, ["sim.T=0.01", "sim.control_dt=0.002"])
    with pytest.raises(ConfigError, match=r"sim.control_dt = 0.002: .*1 kHz"):
        ROBOTS["franka"]().preflight(slow, HOST)


def test_commands_within_the_effort_limits_reach_the_arm_unchanged_and_none_above(franka):
    robot = FrankaRobot(HOST, range(7), np.array(EFFORT), NAMES)
    franka.gravity = [0.0] * 7
    robot.connect()
    robot.write(np.array(EFFORT))
    robot.write(-np.array(EFFORT))
    assert [a[0] for a in franka.args("writeOnce")] == [EFFORT, [-x for x in EFFORT]]
    for bad in (np.array(EFFORT) * (1 + 1e-9), np.array([0.0] * 6 + [np.inf]), np.zeros(6)):
        with pytest.raises(FrankaError, match="refused the torque command"):
            robot.write(bad)
    assert len(franka.args("writeOnce")) == 2  # nothing refused reached the fake


@pytest.mark.parametrize(
    ("kind", "text"),
    [("NetworkException", "libfranka: Connection to FCI refused. Please install FCI feature or enable FCI mode."),
     ("RealtimeException", "libfranka: Running kernel does not have realtime capabilities."),
     ("FrankaException", "libfranka: Incompatible library version (server version: 9, library version: 10).")],
)  # fmt: skip
def test_connect_failures_are_one_line(franka, exp, kind, text):
    franka.fail["Robot"] = franka.error(kind, text)
    with pytest.raises(FrankaError) as err:
        _robot(exp).connect()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"--robot-ip {HOST}: libfranka could not connect: {text}")
    if kind == "RealtimeException":
        assert "PREEMPT_RT" in msg
    assert "start_torque_control" not in franka.names()


def test_a_failed_start_of_torque_control_stops_the_robot(franka, exp):
    why = 'libfranka: Move command rejected: command not possible in the current mode ("User stopped")!'
    franka.fail["start_torque_control"] = franka.error("ControlException", why)
    with pytest.raises(FrankaError, match=r"could not start torque control: libfranka: Move command rejected"):
        _robot(exp).connect()
    assert franka.names()[-1] == "Robot.stop"


def test_a_reflex_is_status_stopped_with_libfrankas_reason(franka, exp):
    robot = _robot(exp)
    robot.connect()
    robot.write(np.zeros(7))
    franka.fail["readOnce#2"] = franka.error(
        "ControlException", 'libfranka: Move command aborted: motion aborted by reflex! ["communication_constraints_'
        'violation"]\ncontrol_command_success_rate: 0.78'
    )  # fmt: skip
    with pytest.raises(FrankaError) as err:
        robot.read()
    msg = str(err.value)
    assert "\n" not in msg and "communication_constraints_violation" in msg and msg.startswith("the Franka stopped")
    assert robot._state.status == STATUS_STOPPED


@pytest.mark.parametrize(("mode", "errors", "needle"), [("Reflex", "", "robot mode Reflex"),
                                                        ("Move", "joint_reflex, tau_j_range_violation",
                                                         "errors joint_reflex, tau_j_range_violation")])  # fmt: skip
def test_a_state_that_reports_a_stop_ends_the_run(franka, exp, mode, errors, needle):
    robot = _robot(exp)
    robot.connect()
    robot.write(np.zeros(7))
    franka.mode, franka.errors = mode, errors
    with pytest.raises(FrankaError, match=needle):
        robot.read()
    assert robot._state.status == STATUS_STOPPED


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [("q", [0.0] * 6, "q gave [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]: 6 values, expected 7"),
     ("dq", [0.0] * 6 + [float("nan")], "dq gave a non-finite value for joint 7"),
     ("gravity", [float("inf")] + [0.0] * 6, "Model.gravity gave a non-finite value for joint 1")],
)  # fmt: skip
def test_what_libfranka_returns_is_checked_for_size_and_finiteness(franka, exp, field, value, needle):
    robot = _robot(exp)
    good = robot.connect()
    v_before = good.v.copy()
    robot.write(np.zeros(7))
    setattr(franka, field, value)
    with pytest.raises(FrankaError) as err:
        robot.read()
    assert needle in str(err.value)
    np.testing.assert_array_equal(good.v, v_before)  # the state keeps its last valid values (the safe stop's)


def test_the_command_success_rate_is_counted(franka, exp):
    robot = _robot(exp)
    robot.connect()
    for rate in (1.0, 0.97, 0.99):
        robot.write(np.zeros(7))
        franka.success = rate
        robot.read()
    assert robot.stats() == {"franka_reads": 4, "franka_low_success_reads": 2, "franka_min_success_rate_pct": 97}


def test_stop_finishes_the_motion_then_stops_and_never_raises(franka, exp):
    robot = _robot(exp)
    robot.connect()
    robot.write(np.zeros(7))
    robot.stop()  # a write was last: one readOnce, then the finishing command, then Robot.stop
    assert franka.names()[-3:] == ["readOnce", "writeOnce", "Robot.stop"]
    assert franka.args("writeOnce")[-1] == ([0.0] * 7, True)
    robot = _robot(exp)
    robot.connect()
    for name in ("readOnce", "writeOnce", "Robot.stop"):
        franka.fail[name] = franka.error("ControlException", f"{name} failed")
    robot.stop()
    assert franka.names()[-2:] == ["writeOnce", "Robot.stop"]  # each step tried, nothing raised
    robot.stop()


# --------------------------------------------------------------------------- through the command line


def _hw(tmp_path, *extra: str) -> list[str]:
    return ["hw", "run", str(PANDA), "--backend", "franka", "--controller", "NRFTC", "--duration", "0.05", "--out",
            str(tmp_path / "run"), "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime", "--quiet",
            "--abort-after", "100000", *extra]  # fmt: skip


def test_hw_run_on_the_fake_arm_end_to_end(franka, tmp_path, capsys):
    rc = main(_hw(tmp_path, "--robot-ip", HOST))
    assert rc == 0, capsys.readouterr().err
    run = tmp_path / "run"
    assert json.loads((run / "run.json").read_text())["status"] == "complete"
    log = np.load(run / "NRFTC.npz")
    n = len(log["t"])
    assert n == 51  # 0.05 s at 1 ms, both ends
    np.testing.assert_allclose(log["t"], np.arange(n) * 0.001, rtol=0, atol=1e-9)  # the arm's clock
    names = franka.names()
    # connect (one readOnce), n - 1 more readOnce and n writeOnce, the safe stop (100 periods: 101 writes, 100
    # reads), stop (a readOnce, the finishing writeOnce, Robot.stop)
    assert names[:3] == ["Robot", "load_model", "start_torque_control"]
    assert names.count("readOnce") == n + 100 + 1 and names.count("writeOnce") == n + 101 + 1
    assert names[-3:] == ["readOnce", "writeOnce", "Robot.stop"] and franka.args("writeOnce")[-1][1] is True
    sent = np.array([a[0] for a in franka.args("writeOnce")[:n]])
    np.testing.assert_allclose(sent, log["tau"] - np.array(franka.gravity), rtol=0, atol=1e-9)
    assert np.all(np.abs(log["tau"]) <= np.array(EFFORT))
    np.testing.assert_array_equal(log["tau_applied"][0], franka.tau_j)  # tau_measured: tau_J
    loop = json.loads((run / "metrics.json").read_text())["NRFTC"]["loop"]
    assert loop["franka_reads"] == n + 100 and loop["franka_min_success_rate_pct"] == 100


def test_a_missing_pylibfranka_is_one_line_naming_the_extra_and_writes_nothing(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pylibfranka", None)  # import fails as if not installed
    assert main(_hw(tmp_path, "--robot-ip", HOST)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install "nrftc[franka]"' in err[0] and err[0].startswith("nrftc: error: --backend")
    assert not (tmp_path / "run").exists()


def test_a_connect_failure_through_the_command_line_is_one_line_exit_1(franka, tmp_path, capsys):
    franka.fail["Robot"] = franka.error("NetworkException", "libfranka: Connection timeout")
    assert main(_hw(tmp_path, "--robot-ip", HOST)) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"nrftc: error: --robot-ip {HOST}: libfranka could not connect")
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"


def test_backend_help_adds_the_robots_own_section(capsys):
    with pytest.raises(SystemExit) as done:
        main(["hw", "run", "--help", "--backend", "franka"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    for needle in ("--duration", "NOT RUN ON AN ARM YET", 'pip install "nrftc[franka]"', "PREEMPT_RT", "FCI",
                   "without gravity and friction", "sim.control_dt = 0.001"):  # fmt: skip
        assert needle in out, needle
