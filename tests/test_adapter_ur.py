"""The ``ur`` robot (``nrftc.hw.ur``) against a recording fake of ur_rtde's Python API (no arm here).

The fake stands in for ur_rtde 1.6.5's modules ``rtde_receive``, ``rtde_control`` and ``dashboard_client`` (their
signatures as the wheel's bindings print them): it records every call with its arguments and returns scripted
states, a new sample (the controller's timestamp one period on) after each ``directTorque``.
"""

from __future__ import annotations

import json
import sys
import types
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from nrftc.cli import main
from nrftc.core.exceptions import ConfigError
from nrftc.experiment.config import load_experiment
from nrftc.hw.robots import ROBOTS, RobotContext, ur_joint_order
from nrftc.hw.ur import UR_JOINTS, URError, URRobot
from nrftc.simulation.port import STATUS_STOPPED

from .conftest import ROOT

UR5 = ROOT / "configs" / "ur5_circle_pose.yaml"
UR_SET = ["sim.control_dt=0.002", "sim.T=0.05"]
Q0 = [1.747, 0.396, -1.855, -0.334, -2.184, 2.346]  # the config's start [rad], UR's order = the model's
HOST = "127.0.0.1"


class FakeUR:
    """A recording fake of ur_rtde: ``calls`` is every call as ``(name, args)``; ``fail`` maps a call's name to the
    exception it raises; the other attributes are what the controller reports."""

    def __init__(self):
        self.calls: list[tuple[str, tuple]] = []
        self.fail: dict[str, BaseException] = {}
        self.version = "URSoftware 5.26.0.1002034 (Jul 01 2025)"
        self.remote, self.robot_mode, self.safety_bits, self.runtime = True, 7, 1, 2  # running, normal, playing
        self.q = list(Q0)
        self.qd = [0.01, -0.02, 0.03, -0.04, 0.05, -0.06]  # [rad/s]
        self.moment = [0.5, -60.0, -20.0, -1.5, 0.2, 0.0]  # [N m]
        self.connected = True
        self.torque_ok = True
        self.commands = 0
        self.ts0 = 4321.0  # the controller's clock at the first sample [s]

    def call(self, name: str, *args):
        self.calls.append((name, args))
        if name in self.fail:
            raise self.fail[name]

    def names(self) -> list[str]:
        return [c[0] for c in self.calls]

    def args(self, name: str) -> list[tuple]:
        return [a for n, a in self.calls if n == name]

    def install(self, monkeypatch) -> None:
        fake = self

        class DashboardClient:
            def __init__(self, hostname, port=29999, verbose=False):
                fake.call("DashboardClient", hostname)

            def connect(self, timeout_ms=2000):
                fake.call("dashboard.connect", timeout_ms)

            def polyscopeVersion(self):
                fake.call("polyscopeVersion")
                return fake.version

            def isInRemoteControl(self):
                fake.call("isInRemoteControl")
                return fake.remote

            def disconnect(self):
                fake.call("dashboard.disconnect")

        class RTDEReceiveInterface:
            def __init__(self, hostname, frequency=-1.0, variables=(), verbose=False, upper=False, rt_priority=0):
                fake.call("RTDEReceiveInterface", hostname, frequency)

            def getTimestamp(self):
                fake.call("getTimestamp")
                return fake.ts0 + 0.002 * fake.commands

            def getActualQ(self):
                fake.call("getActualQ")
                return fake.q if fake.q is None else list(fake.q)

            def getActualQd(self):
                fake.call("getActualQd")
                return list(fake.qd)

            def getTargetMoment(self):
                fake.call("getTargetMoment")
                return list(fake.moment)

            def getRobotMode(self):
                fake.call("getRobotMode")
                return fake.robot_mode

            def getSafetyStatusBits(self):
                fake.call("getSafetyStatusBits")
                return fake.safety_bits

            def getRuntimeState(self):
                fake.call("getRuntimeState")
                return fake.runtime

            def isConnected(self):
                fake.call("receive.isConnected")
                return fake.connected

            def disconnect(self):
                fake.call("receive.disconnect")

        class RTDEControlInterface:
            def __init__(self, hostname, frequency=-1.0, flags=1, ur_cap_port=50002, rt_priority=0):
                fake.call("RTDEControlInterface", hostname, frequency)

            def setWatchdog(self, min_frequency=10.0):
                fake.call("setWatchdog", min_frequency)
                return True

            def directTorque(self, torque, viscous_scale=(0.9,) * 6, coulomb_scale=(0.8,) * 6):
                fake.call("directTorque", list(torque))
                fake.commands += 1
                return fake.torque_ok

            def kickWatchdog(self):
                fake.call("kickWatchdog")
                return True

            def servoStop(self, a=10.0):
                fake.call("servoStop")
                return True

            def stopScript(self):
                fake.call("stopScript")

            def disconnect(self):
                fake.call("control.disconnect")

        for name, cls in (("rtde_receive", RTDEReceiveInterface), ("rtde_control", RTDEControlInterface),
                          ("dashboard_client", DashboardClient)):  # fmt: skip
            mod = types.ModuleType(name)
            setattr(mod, cls.__name__, cls)
            monkeypatch.setitem(sys.modules, name, mod)


@pytest.fixture
def ur(monkeypatch) -> FakeUR:
    fake = FakeUR()
    fake.install(monkeypatch)
    return fake


@pytest.fixture(scope="module")
def exp():
    return load_experiment(UR5, UR_SET)


def _robot(exp, **ctx):
    return ROBOTS["ur"]().open(RobotContext(exp=exp, n=26, controller="NRFTC", robot_ip=HOST, **ctx))


def _bare(order=range(6), names=UR_JOINTS, effort=(150.0, 150.0, 150.0, 28.0, 28.0, 28.0)):
    """A URRobot with no gravity (what write sends is tau, reordered)."""
    return URRobot(HOST, list(order), 0.002, np.array(effort), list(names), lambda q: np.zeros(6))


def test_connect_checks_the_controller_then_opens_rtde_and_the_watchdog(ur, exp):
    robot = _robot(exp, timeout=0.01)
    assert (robot.period, robot.owns_clock, robot.nq, robot.nv) == (0.002, False, 6, 6)
    state = robot.connect()
    want = ["DashboardClient", "dashboard.connect", "polyscopeVersion", "isInRemoteControl", "dashboard.disconnect",
            "RTDEReceiveInterface", "getRobotMode", "getSafetyStatusBits", "getTimestamp", "getActualQ", "getActualQd",
            "getTargetMoment", "RTDEControlInterface", "setWatchdog", "kickWatchdog"]  # fmt: skip
    assert ur.names() == want
    assert ur.args("DashboardClient") == [(HOST,)] and ur.args("dashboard.connect") == [(2000,)]
    assert ur.args("RTDEReceiveInterface") == [(HOST, 500.0)] and ur.args("RTDEControlInterface") == [(HOST, 500.0)]
    assert ur.args("setWatchdog") == [(100.0,)]  # 1 / --timeout-ms
    # units: ur_rtde's rad, rad/s, N m reach the state unscaled (the UR's order is the model's here)
    assert state.q.tolist() == Q0 and state.v.tolist() == ur.qd and state.tau_measured.tolist() == ur.moment
    assert (state.t, state.seq, state.status) == (0.0, 0, 0) and len(state.f_ext) == 0


def test_each_cycle_reads_a_new_sample_and_its_seq_comes_from_the_controllers_clock(ur, exp):
    robot = _robot(exp)
    robot.connect()
    for k in range(1, 4):
        robot.write(np.zeros(6))
        st = robot.read()
        assert st.seq == k and st.t == pytest.approx(0.002 * k)
    assert ur.names().count("directTorque") == ur.names().count("kickWatchdog") - 1 == 3  # and one at connect
    assert robot.stats() == {"ur_commands": 3, "ur_waits": 0, "ur_repeated_samples": 0}


def test_a_sample_already_read_is_waited_for_then_returned_as_it_is(ur, exp):
    robot = _robot(exp)
    robot.connect()
    st = robot.read()  # no command written: the controller's timestamp has not moved
    assert st.seq == 0
    assert robot.stats()["ur_waits"] == 1 and robot.stats()["ur_repeated_samples"] == 1
    ur.connected = False
    with pytest.raises(URError, match=r"RTDE connection to 127\.0\.0\.1 was lost"):
        robot.read()


def test_joints_are_mapped_by_name_whatever_the_models_order():
    # a model that lists UR's joints wrist 3 first (prefixed, as ur_description's tf_prefix does)
    names = [f"ur5e_{j}" for j in reversed(UR_JOINTS)]
    model = SimpleNamespace(names=["universe", *names], njoints=7, nv=6,
                            joints=[None, *(SimpleNamespace(nq=1, nv=1, idx_v=i) for i in range(6))])  # fmt: skip
    order, by_v = ur_joint_order(model)
    assert order == [5, 4, 3, 2, 1, 0] and by_v == names


def test_the_mapping_reorders_state_and_command(ur):
    robot = _bare(order=[5, 4, 3, 2, 1, 0], names=list(reversed(UR_JOINTS)), effort=[28.0] * 3 + [150.0] * 3)
    ur.q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]  # UR's order: base first
    st = robot.connect()
    assert st.q.tolist() == [0.6, 0.5, 0.4, 0.3, 0.2, 0.1]
    assert st.v.tolist() == ur.qd[::-1] and st.tau_measured.tolist() == ur.moment[::-1]
    robot.write(np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))  # model order: wrist 3 first
    assert ur.args("directTorque") == [([6.0, 5.0, 4.0, 3.0, 2.0, 1.0],)]


def test_a_model_that_is_not_a_ur_arm_is_refused_naming_its_joints(exp):
    panda = load_experiment(ROOT / "configs" / "panda_figure8.yaml", ["sim.T=0.01"])
    with pytest.raises(ConfigError) as err:
        ROBOTS["ur"]().preflight(panda, HOST)
    msg = str(err.value)
    assert "panda_joint1" in msg and "shoulder_pan_joint" in msg and "wrist_3_joint" in msg and "\n" not in msg


def test_the_period_must_be_a_multiple_of_the_controllers_2_ms(ur):
    exp1 = load_experiment(UR5, ["sim.T=0.01"])  # the config's 1 ms
    with pytest.raises(ConfigError, match=r"sim.control_dt = 0.001: .*500 Hz.*--set sim.control_dt=0.002"):
        ROBOTS["ur"]().preflight(exp1, HOST)


def test_ipv6_is_refused_as_ur_rtde_opens_ipv4_sockets(ur, exp):
    with pytest.raises(ConfigError, match="IPv4 only"):
        ROBOTS["ur"]().preflight(exp, "fe80::1")


def test_the_gravity_the_controller_adds_is_taken_off_the_laws_torque(ur, exp):
    """What reaches directTorque for the loop's tau: tau - G(q), G the law's model gravity at the measured q."""
    robot = _robot(exp)
    st = robot.connect()
    model = exp.robot.model
    g = pin.computeGeneralizedGravity(model, model.createData(), np.array(Q0)).copy()
    assert np.abs(g).max() > 1.0  # a real gravity torque at this posture
    tau = np.array([10.0, -20.0, 30.0, -4.0, 5.0, -6.0])
    robot.write(tau)
    np.testing.assert_allclose(ur.args("directTorque")[0][0], tau - g, rtol=0, atol=1e-12)
    assert st.q.tolist() == Q0


def test_commands_within_the_effort_limits_reach_the_controller_unchanged_and_none_above(ur):
    robot = _bare()
    robot.connect()
    limit = np.array([150.0, 150.0, 150.0, 28.0, 28.0, 28.0])  # the URDF's (UR5: 150 N m base joints, 28 wrists)
    robot.write(limit)
    robot.write(-limit)
    assert ur.args("directTorque") == [(limit.tolist(),), ((-limit).tolist(),)]
    for bad in (limit * (1 + 1e-9), np.array([0, 0, 0, 0, np.nan, 0.0]), np.zeros(5)):
        with pytest.raises(URError, match="refused the torque command"):
            robot.write(bad)
    assert len(ur.args("directTorque")) == 2  # nothing refused reached the fake


def test_a_failed_direct_torque_is_an_error_not_silence(ur):
    robot = _bare()
    robot.connect()
    ur.torque_ok = False
    with pytest.raises(URError, match="directTorque failed"):
        robot.write(np.zeros(6))


@pytest.mark.parametrize(
    ("version", "needles"),
    [
        ("URSoftware 5.22.1.1203 (Mar 2025)", ("PolyScope 5.22.1", ">= 5.26.0")),
        ("URSoftware 5.25.1.0 (2025)", ("PolyScope 5.25.1", ">= 5.26.0")),
        ("URSoftware 3.15.8.106339 (Sep 2023)", ("CB-Series", "3.15.8")),
        ("PolyScope X 10.11.0", ("PolyScope X 10.11.0", "URCapX")),
    ],
)
def test_firmware_without_direct_torque_is_refused_at_connect_before_anything_is_commanded(ur, exp, version, needles):
    ur.version = version
    with pytest.raises(URError) as err:
        _robot(exp).connect()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("--robot-ip 127.0.0.1: ") and "nothing was commanded" in msg
    assert all(n in msg for n in needles), msg
    assert "RTDEReceiveInterface" not in ur.names() and "RTDEControlInterface" not in ur.names()
    assert ur.names()[-1] == "dashboard.disconnect"


@pytest.mark.parametrize(
    ("setup", "needles"),
    [
        (lambda f: f.fail.update({"dashboard.connect": RuntimeError("Connection refused")}), ("TCP 29999", "2 s")),
        (lambda f: setattr(f, "remote", False), ("local control", "Remote Control")),
        (lambda f: f.fail.update({"RTDEReceiveInterface": RuntimeError("connect: Connection refused")}), ("30004",)),
        (lambda f: setattr(f, "robot_mode", 5), ("robot mode 5 (IDLE)", "release the brakes")),
        (lambda f: setattr(f, "safety_bits", 1 << 2), ("protective stop",)),
        (lambda f: f.fail.update({"RTDEControlInterface": RuntimeError("ur_rtde: Failed to start control script,\n"
                                                                       "before timeout of 5 seconds")}),
         ("control script", "Failed to start control script, before timeout")),
    ],
)  # fmt: skip
def test_connect_failures_are_one_line_and_close_what_was_opened(ur, exp, setup, needles):
    setup(ur)
    with pytest.raises(URError) as err:
        _robot(exp).connect()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("--robot-ip 127.0.0.1:") and all(n in msg for n in needles), msg
    if "RTDEReceiveInterface" in ur.names() and "RTDEReceiveInterface" not in ur.fail:
        assert ur.names()[-1] == "receive.disconnect"  # the receive interface opened is closed again
    assert "directTorque" not in ur.names()


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [("q", [0.0] * 5, "getActualQ() gave [0.0, 0.0, 0.0, 0.0, 0.0]: 5 values, expected 6"),
     ("qd", [0.0, 0.0, float("nan"), 0.0, 0.0, 0.0], "non-finite value for elbow_joint"),
     ("moment", [0.0] * 5 + [float("inf")], "non-finite value for wrist_3_joint"),
     ("q", None, "getActualQ() gave None")],
)  # fmt: skip
def test_what_ur_rtde_returns_is_checked_for_size_and_finiteness(ur, exp, field, value, needle):
    robot = _robot(exp)
    good = robot.connect()
    v_before = good.v.copy()
    setattr(ur, field, value)
    robot.write(np.zeros(6))
    with pytest.raises(URError) as err:
        robot.read()
    assert needle in str(err.value)
    np.testing.assert_array_equal(good.v, v_before)  # the state keeps its last valid values (the safe stop's)


def test_a_protective_stop_mid_run_is_status_stopped_with_its_reason(ur, exp):
    robot = _robot(exp)
    robot.connect()
    robot.write(np.zeros(6))
    ur.safety_bits = 1 << 2
    with pytest.raises(URError, match=r"the UR arm stopped: a protective stop at t = 0\.002 s"):
        robot.read()
    ur.safety_bits, ur.runtime = 1, 1  # the control script stopped (its watchdog fired)
    robot.write(np.zeros(6))
    with pytest.raises(URError, match="end of ur_rtde's control script"):
        robot.read()
    assert robot._state.status == STATUS_STOPPED


def test_stop_never_raises_and_tries_every_step(ur, exp):
    robot = _robot(exp)
    robot.connect()
    for name in ("servoStop", "stopScript", "control.disconnect", "receive.disconnect"):
        ur.fail[name] = RuntimeError(f"{name} failed")
    robot.stop()
    assert ur.names()[-4:] == ["servoStop", "stopScript", "control.disconnect", "receive.disconnect"]
    robot.stop()  # a second stop does nothing
    assert ur.names()[-4:] == ["servoStop", "stopScript", "control.disconnect", "receive.disconnect"]


# --------------------------------------------------------------------------- through the command line


def _hw(tmp_path, *extra: str) -> list[str]:
    return ["hw", "run", str(UR5), "--backend", "ur", "--controller", "NRFTC", "--duration", "0.05", "--out",
            str(tmp_path / "run"), "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime", "--quiet",
            "--abort-after", "100000", "--set", "sim.control_dt=0.002", *extra]  # fmt: skip


def test_hw_run_on_the_fake_arm_end_to_end(ur, tmp_path, capsys):
    rc = main(_hw(tmp_path, "--robot-ip", HOST))
    assert rc == 0, capsys.readouterr().err
    run = tmp_path / "run"
    assert json.loads((run / "run.json").read_text())["status"] == "complete"
    log = np.load(run / "NRFTC.npz")
    n = len(log["t"])
    assert n == 26  # 0.05 s at 2 ms, both ends
    names = ur.names()
    # connect, n x (read, write), the safe stop (50 periods of 2 ms, written after the last row), stop
    assert names.index("setWatchdog") < names.index("directTorque")
    assert names.count("directTorque") == n + 51 and names.count("kickWatchdog") == n + 51 + 1
    assert names[-4:] == ["servoStop", "stopScript", "control.disconnect", "receive.disconnect"]
    # what reached the controller for each row: the loop's torque (after the safety filter) minus the model gravity
    model = load_experiment(UR5, UR_SET).robot.model
    g = pin.computeGeneralizedGravity(model, model.createData(), np.array(Q0))
    sent = np.array([a[0] for a in ur.args("directTorque")[:n]])
    np.testing.assert_allclose(sent, log["tau"] - g, rtol=0, atol=1e-9)
    assert np.all(np.abs(log["tau"]) <= np.array([150.0] * 3 + [28.0] * 3))
    np.testing.assert_array_equal(log["tau_applied"][0], ur.moment)  # tau_measured: getTargetMoment()
    loop = json.loads((run / "metrics.json").read_text())["NRFTC"]["loop"]
    assert loop["ur_commands"] == n + 51


def test_a_missing_ur_rtde_is_one_line_naming_the_extra_and_writes_nothing(monkeypatch, tmp_path, capsys):
    for name in ("rtde_receive", "rtde_control", "dashboard_client"):
        monkeypatch.setitem(sys.modules, name, None)  # import fails as if not installed
    assert main(_hw(tmp_path, "--robot-ip", HOST)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install "nrftc[ur]"' in err[0] and err[0].startswith("nrftc: error: --backend")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("extra", "needles"),
    [((), ("--backend", "needs --robot-ip ADDR")),
     (("--robot-ip", "10.0.0.300"), ("--robot-ip", "10.0.0.300", "IPv4 or IPv6")),
     (("--robot-ip", "ur 5"), ("--robot-ip", "'ur 5'"))],
)  # fmt: skip
def test_robot_ip_is_required_and_checked(ur, tmp_path, capsys, extra, needles):
    assert main(_hw(tmp_path, *extra)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(n in err[0] for n in needles), err
    assert not (tmp_path / "run").exists()


def test_robot_ip_is_refused_by_a_backend_that_takes_no_address(tmp_path, capsys):
    rc = main(["hw", "run", str(UR5), "--backend", "sim", "--robot-ip", "10.0.0.2", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--robot-ip" in err[0] and "--backend sim takes no address" in err[0]


@pytest.mark.parametrize("argv", [["--backend", "ur", "--help"], ["--help", "--backend=ur"]])
def test_backend_help_adds_the_robots_own_section(capsys, argv):
    with pytest.raises(SystemExit) as done:
        main(["hw", "run", *argv])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert "--duration" in out and "--robot-ip ADDR" in out  # the general help first
    for needle in ("NOT RUN ON AN ARM YET", "PolyScope >= 5.26.0", 'pip install "nrftc[ur]"', "Remote Control",
                   "direct cable", "multiple of 0.002 s"):  # fmt: skip
        assert needle in out, needle
    with pytest.raises(SystemExit):
        main(["hw", "run", "--help"])
    assert "NOT RUN ON AN ARM YET" not in capsys.readouterr().out  # only with --backend ur
