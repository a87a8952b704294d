"""One control loop for simulation and hardware (issue 29): the simulated robot behind the robot port, robots as
plug-ins (``nrftc hw run --backend NAME``, ``--plugin FILE.py``), and the same bits from ``hw run --backend sim``
as from ``nrftc run``."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from nrftc.experiment.config import load_experiment
from nrftc.hw.robots import ROBOTS, RobotPlugin
from nrftc.simulation.cycles import ControlLoop
from nrftc.simulation.port import RobotInterface

from .conftest import ROOT
from .test_cli import assert_one_line_error, cli

PAPER = ROOT / "configs" / "paper_table2.yaml"


def test_hw_run_on_the_simulated_robot_equals_nrftc_run_bit_for_bit(tmp_path):
    """The rate limit set so it never binds (--rate 1e9); the clamp is the config's; nothing else changes."""
    hw, sim = tmp_path / "hw", tmp_path / "sim"
    r = cli(
        "hw", "run", str(PAPER), "--backend", "sim", "--controller", "NRFTC", "--duration", "5", "--rate", "1e9",
        "--out", str(hw), "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime", "--quiet",
        "--abort-after", "100000",  # a loaded test machine may miss deadlines; the bits do not depend on them
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = cli("run", str(PAPER), "--set", "sim.T=5", "--out", str(sim), "--no-html", "--no-figures", "--quiet")
    assert r.returncode == 0, r.stderr
    a, b = np.load(hw / "NRFTC.npz"), np.load(sim / "NRFTC.npz")
    common = sorted(set(a.files) & set(b.files))
    assert {"t", "q", "v", "tau", "e", "edot", "s", "x", "xd"} <= set(common)
    assert len(a["t"]) == 5001
    differ = [k for k in common if a[k].tobytes() != b[k].tobytes()]
    assert not differ, f"arrays that differ between hw run --backend sim and nrftc run: {differ}"
    loop = json.loads((hw / "metrics.json").read_text())["NRFTC"]["loop"]
    # the simulated robot's own count (its stats()) in the loop section: the run's 5000 periods and the safe
    # stop's 100 (stop_time 0.1 s at 1 ms) after it, which move the plant but not the log
    assert loop["plant_steps"] == 5000 + 100


def test_the_simulated_robot_has_the_ports_shape():
    from nrftc.simulation.simulated import SimulatedRobot

    for name in ("period", "owns_clock", "nq", "nv", "connect", "read", "write", "stop", "stats"):
        assert hasattr(SimulatedRobot, name) or name in ("period", "nq", "nv"), name
    assert isinstance(ROBOTS["sim"]().open(_ctx()), RobotInterface)


def _ctx(n: int = 11):
    from nrftc.hw.robots import RobotContext

    return RobotContext(load_experiment(PAPER, ["sim.T=0.01"]), n, "NRFTC")


def test_the_loop_calls_only_the_ports_methods():
    """A recording proxy around the simulated robot: every call the loop makes is a port method."""
    exp = load_experiment(PAPER, ["sim.T=0.01"])
    plugin = ROBOTS["sim"]()
    ctx = _ctx()
    inner = plugin.open(ctx)
    calls: list[str] = []

    class Proxy:
        period, owns_clock, nq, nv = inner.period, inner.owns_clock, inner.nq, inner.nv

        def __getattr__(self, name):
            method = getattr(inner, name)

            def counted(*args):
                calls.append(name)
                return method(*args)

            return counted

    ctrl = exp.build_controllers()[0]
    table = exp.reference_samples(np.arange(ctx.n) * exp.sim.control_dt)
    loop = ControlLoop(Proxy(), ctrl, table, plugin.recorder(ctx, inner))
    rows, why = loop.run(Proxy().connect(), ctx.n)
    assert (rows, why) == (ctx.n, "")
    assert set(calls) <= {"connect", "read", "write", "stop", "stats"}, set(calls)
    assert calls.count("write") == ctx.n and calls.count("read") == ctx.n - 1


USER_ROBOT = '''
"""A user's robot: their own simulator of the arm (Pinocchio's ABA, semi-implicit Euler) behind nrftc's port."""
import time

import numpy as np
import pinocchio as pin

from nrftc.hw.robots import RobotPlugin, register_robot
from nrftc.simulation.port import STATUS_OK, State


class EulerArm:
    owns_clock = False  # the host paces it

    def __init__(self, model, q0, v0, period):
        self.model, self.data = model, model.createData()
        self.nq, self.nv, self.period = model.nq, model.nv, period
        self.q, self.v = np.array(q0, float), np.array(v0, float)
        self.tau = np.zeros(self.nv)
        self.k = 0
        self.steps = 0

    def _state(self):
        return State(self.k * self.period, self.q, self.v, self.tau, STATUS_OK, self.k, np.zeros(0),
                     time.monotonic_ns())

    def connect(self):
        return self._state()

    def write(self, tau):
        self.tau = np.array(tau, float)

    def read(self):
        a = pin.aba(self.model, self.data, self.q, self.v, self.tau)
        self.v = self.v + self.period * a
        self.q = self.q + self.period * self.v
        self.k += 1
        self.steps += 1
        return self._state()

    def stop(self):
        pass

    def stats(self):
        return {"euler_steps": self.steps}


class EulerArmPlugin(RobotPlugin):
    def open(self, ctx):
        exp = ctx.exp
        return EulerArm(exp.plant_model, exp.q0, exp.v0, exp.sim.control_dt)


register_robot("euler_arm", EulerArmPlugin)
'''


def test_a_users_robot_class_runs_through_hw_run_with_its_plugin_file(tmp_path):
    plugin = tmp_path / "euler_arm.py"
    plugin.write_text(textwrap.dedent(USER_ROBOT))
    out = tmp_path / "run"
    r = cli(
        "hw", "run", str(PAPER), "--backend", "euler_arm", "--plugin", str(plugin), "--controller", "NRFTC",
        "--duration", "0.5", "--out", str(out), "--no-html", "--no-figures", "--no-compare-sim", "--no-realtime",
        "--quiet", "--abort-after", "100000",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    log = np.load(out / "NRFTC.npz")
    assert len(log["t"]) == 501 and np.all(np.isfinite(log["q"]))
    # NRFTC tracks on the user's plant too (Euler at 1 kHz, the same model): from the paper's 0.1 m initial
    # error to within a few cm after 0.5 s, as on nrftc's own plant (14 mm there)
    assert abs(log["e"][0][0]) == pytest.approx(0.1) and np.abs(log["e"][-1]).max() < 0.03
    # the user's own count, in the loop section: 500 periods of the run, 100 of the safe stop after it
    assert json.loads((out / "metrics.json").read_text())["NRFTC"]["loop"]["euler_steps"] == 500 + 100


def test_an_unknown_backend_is_one_line_naming_the_robots(tmp_path):
    r = cli("hw", "run", str(PAPER), "--backend", "nosuch", "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert_one_line_error(r.stderr, "--backend", "nosuch", "loopback", "sim")
    assert not (tmp_path / "x").exists()


def test_connect_is_refused_for_a_robot_that_is_no_plant_process(tmp_path):
    r = cli("hw", "run", str(PAPER), "--backend", "sim", "--connect", "127.0.0.1:9", "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert_one_line_error(r.stderr, "--connect", "--backend sim")


def test_robot_plugins_are_a_registry_of_the_base():
    assert {"loopback", "sim", "ur", "franka"} <= set(ROBOTS)
    with pytest.raises(TypeError):
        ROBOTS.register("bad", object)  # type: ignore[arg-type]
    assert issubclass(ROBOTS["sim"], RobotPlugin)
