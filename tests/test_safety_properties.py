"""The SafetyFilter's invariants over adversarial inputs (issue 30, point 1).

On every command that leaves, the law's and the safe stop's:

1. it is finite;
2. ``|tau| <= clamp`` (the effort limits, capped at ``TORQUE_CEILING``);
3. ``|tau_k - tau_(k-1)| <= rate * period`` + ``spacing(|tau_(k-1)| + rate * period)``, the first against the
   computed initial state (the clamped seed, or zero). The tolerance: the filter's bounds ``prev +- step`` are
   rounded to the nearest double (at most half an ulp of ``|prev| + step`` away) and the test's own subtraction
   rounds once more (half an ulp at most): one ulp in all, e.g. 1.1e-13 N m at 1000 N m;

and a measured state the filter lets through is finite and inside every guard (an independent numpy oracle), a
non-finite law torque is refused, and the safe stop, from any cycle, ends at zero torque within
:meth:`~nrftc.hw.safety.SafetyFilter.stop_length`.

Two tests. The bulk, 10,000 seeded sequences, is a numpy fuzzer driving the filter directly through the loop's
calls in the loop's order (reset, then check_state, torque per cycle, then stop_torque until done): Hypothesis
spends about a millisecond generating each example, which at 10,000 examples of dozens of arrays is most of a
minute; the fuzzer's generator is a tenth of that, and each sequence's seed replays it. Then Hypothesis (fewer
examples, derandomized, shrinking a counterexample) drives the whole :class:`~nrftc.hw.loop.LoopRunner` on a
scripted robot and law, so the loop's own sequencing (the initial state from the model's gravity torque, the stop
on every way out, a robot that goes silent) is held to the same invariants.
"""

from __future__ import annotations

import gc
import math
import time
from types import SimpleNamespace
from unittest.mock import patch

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nrftc.hw.loop as loop_module
from nrftc.hw.loop import LoopRunner, LoopSettings
from nrftc.hw.safety import TORQUE_CEILING, SafetyFilter, SafetyLimits
from nrftc.simulation.log import log_buffers
from nrftc.simulation.loop import ReferenceTable
from nrftc.simulation.port import STATUS_OK, RobotSilent, State

MAX = float(np.finfo(float).max)
SPECIAL = np.array([np.nan, np.inf, -np.inf, 1e300, -1e300, MAX, -MAX, 5e-324, -5e-324, 1e-300, 0.0, -0.0])
SEQUENCES = 10_000


def adversarial(rng: np.random.Generator, shape: tuple[int, ...], scale: float, p_bad: float) -> np.ndarray:
    """Values mostly within +-scale, with probability p_bad each one of NaN, +-inf, huge, tiny, +-0 or a value beyond
    the scale by up to 1000x; every row's sign flipped with probability 1/2 (a chattering law)."""
    x = rng.uniform(-scale, scale, shape)
    bad = rng.random(shape) < p_bad
    if bad.any():
        pick = rng.integers(0, len(SPECIAL) + 1, shape)
        beyond = scale * 10 ** rng.uniform(0, 3, shape) * np.sign(rng.uniform(-1, 1, shape))
        x = np.where(bad, np.where(pick < len(SPECIAL), SPECIAL[np.minimum(pick, len(SPECIAL) - 1)], beyond), x)
    if len(shape) == 2:
        x *= np.where(rng.random((shape[0], 1)) < 0.5, -1.0, 1.0)
    return x


def pick(rng: np.random.Generator, options: tuple) -> float:
    """One of the options, uniformly (cheaper than ``rng.choice`` on a short tuple)."""
    return float(options[int(rng.integers(0, len(options)))])


def log_uniform(rng: np.random.Generator, lo: float, hi: float, n: int | None = None) -> np.ndarray:
    """10 ** uniform(lo, hi)."""
    return 10 ** rng.uniform(lo, hi, n)


def oracle_bad(f: SafetyFilter, q, v, tau, force, lim: SafetyLimits) -> np.ndarray:
    """Whether each measured state (rows of q (k, nq), v, tau (k, nv), force (k, m)) must be refused, computed here
    from the filter's inputs, not its buffers: (k,) bool."""
    q, v, tau, force = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, tau, force))
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(q).all(1) | ~np.isfinite(v).all(1) | ~np.isfinite(tau).all(1) | ~np.isfinite(force).all(1)
        bad |= (q < f.q_lower + lim.q_margin).any(1) | (q > f.q_upper - lim.q_margin).any(1)
        v_max = np.array([math.inf if math.isinf(x) else x * lim.v_fraction for x in f.v_limit])
        bad |= (np.abs(v) > v_max).any(1)
        if math.isfinite(lim.tau_factor):
            bad |= (np.abs(tau) > np.minimum(f.effort, TORQUE_CEILING) * lim.tau_factor).any(1)
        bad |= (np.abs(force) > lim.f_limit).any(1)
    return bad


def assert_invariants(cmds: np.ndarray, start: np.ndarray, f: SafetyFilter, where: str) -> None:
    """The three invariants on the commands (k, nv) that left, the first against ``start`` (nv,)."""
    if not len(cmds):
        return
    assert np.isfinite(cmds).all(), f"{where}: a non-finite command"
    clamp = np.minimum(f.effort, TORQUE_CEILING)
    assert (np.abs(cmds) <= clamp).all(), f"{where}: a command above the clamp {clamp}: {np.abs(cmds).max(0)}"
    prev = np.vstack([start, cmds[:-1]])
    step = f.limits.rate * f.period
    if math.isfinite(step):
        jump = np.abs(cmds - prev)
        tol = np.spacing(np.abs(prev) + step)
        assert (jump <= step + tol).all(), f"{where}: a step of {jump.max():.17g} N m, the limit {step:.17g} N m"


def sequence(seed: int) -> None:
    """One adversarial run of the filter through the loop's calls (see the module docstring)."""
    rng = np.random.default_rng(seed)
    nv = int(rng.integers(1, 8))
    period = pick(rng, (1e-4, 5e-4, 1e-3, 2e-3, 4e-3))
    step = math.inf if rng.random() < 0.1 else float(log_uniform(rng, -3, 3))
    effort = np.minimum(step, 1e12) * log_uniform(rng, -2, 2, nv)  # up to 100 steps from zero to the clamp
    effort[rng.random(nv) < 0.05] = 0.0
    unlimited = rng.random(nv) < 0.1
    effort[unlimited] = np.inf
    q_lower = -log_uniform(rng, -1, 1, nv)
    q_upper = log_uniform(rng, -1, 1, nv)
    q_lower[rng.random(nv) < 0.1], q_upper[rng.random(nv) < 0.1] = -np.inf, np.inf
    v_limit = log_uniform(rng, -1, 2, nv)
    v_limit[rng.random(nv) < 0.1] = np.inf
    lim = SafetyLimits(
        rate=step / period,
        lowpass_hz=None if rng.random() < 0.4 else float(log_uniform(rng, -1, 4)),
        q_margin=pick(rng, (0.0, 0.02, 0.1)),
        v_fraction=pick(rng, (0.0, 0.5, 0.95, 1.0, 3.0)),
        tau_factor=pick(rng, (0.5, 1.0, 2.0, np.inf)),
        f_limit=pick(rng, (np.inf, 1.0, 100.0)),
        damping=pick(rng, (0.0, 1.0, 5.0, 1e3)),
        stop_time=pick(rng, (0.0, 1e-3, 5e-3, 0.02)),
    )
    f = SafetyFilter(effort, q_lower, q_upper, v_limit, period, lim)
    clamp = np.minimum(effort, TORQUE_CEILING)
    scale = float(np.where(np.isfinite(effort), effort, 100 * np.minimum(step, 1e3)).max(initial=1.0)) + 1.0
    # the seed: a computed torque, or garbage reset() must refuse; for an unlimited joint (clamp 1e9) kept within
    # a hundred steps, or the stop's ramp down from 1e9 N m would take 1e9 / step cycles
    tau0 = adversarial(rng, (nv,), 1.5 * scale, 0.3)
    tau0[unlimited & ~(np.abs(tau0) <= 100 * step)] = 0.0
    start = np.clip(tau0, -clamp, clamp) if np.isfinite(tau0).all() else np.zeros(nv)
    f.reset(tau0)
    assert np.array_equal(f.prev, start), f"seed {seed}: reset({tau0}) -> {f.prev}, expected {start}"

    # the cycles' measured states (inside the guards, then one value in a poisoned cycle replaced by a special or
    # an out-of-range one) and law torques, drawn at once
    n = int(rng.integers(1, 40))
    stop_at = int(rng.integers(0, n + 1))  # an outside reason (a signal, the monitor) stops it here
    m = int(pick(rng, (0, 2, 3, 6)))
    lo_m = np.maximum(q_lower + lim.q_margin, -1e3)
    hi_m = np.minimum(q_upper - lim.q_margin, 1e3)
    q = lo_m + rng.random((n, nv)) * (hi_m - lo_m)
    v_max = np.minimum(np.where(np.isinf(v_limit), 10.0, v_limit) * lim.v_fraction, 10.0)
    v = rng.uniform(-1, 1, (n, nv)) * v_max
    tau_max = clamp * lim.tau_factor if math.isfinite(lim.tau_factor) else np.full(nv, scale)
    tau_m = rng.uniform(-1, 1, (n, nv)) * np.minimum(tau_max, scale)
    force = rng.uniform(-1, 1, (n, m)) * min(lim.f_limit, 50.0)
    p_state = pick(rng, (0.0, 0.01, 0.05, 0.3))
    for k in np.flatnonzero(rng.random(n) < p_state):
        which = [q, v, tau_m] + ([force] if m else [])
        x = which[int(rng.integers(0, len(which)))]
        j = int(rng.integers(0, x.shape[1]))
        x[k, j] = SPECIAL[int(rng.integers(0, len(SPECIAL)))] if rng.random() < 0.5 else x[k, j] * 1.01 + 1e3
    law = adversarial(rng, (n, nv), 3 * scale, pick(rng, (0.0, 0.005, 0.05)))
    refused = oracle_bad(f, q, v, tau_m, force, lim)
    law_ok = np.isfinite(law).all(1)
    cmds = np.zeros((n + 400, nv))
    k_out = 0
    out = np.zeros(nv)
    last_v: np.ndarray | None = None
    for k in range(n):
        last_v = v[k]
        why = f.check_state(q[k], v[k], tau_m[k], force[k])
        assert (why is not None) == refused[k], f"seed {seed} cycle {k}: check_state said {why!r}"
        if why is not None or k == stop_at:
            break
        before = None if law_ok[k] else f.prev.copy()
        why = f.torque(law[k], out)
        assert (why is None) == law_ok[k], f"seed {seed} cycle {k}: torque({law[k]}) said {why!r}"
        if before is not None:  # refused: the previous command is held, nothing leaves
            assert np.array_equal(out, before) and np.array_equal(f.prev, before)
            break
        cmds[k_out] = out
        k_out += 1
    # the safe stop from here: each step's velocity new (finite, NaN, huge), the same, or gone (None)
    steps = int(rng.integers(1, 11))
    # the hold (the loop's: the model's gravity torque at the newest good q): none, within the clamp or beyond it,
    # or not finite (then zero); on an unlimited joint within 100 steps of zero (the test keeps the stops short)
    hold: np.ndarray | None = None
    if rng.random() >= 0.2:
        near = 100 * step if math.isfinite(step) else 1e3
        with np.errstate(over="ignore", invalid="ignore"):  # inf x 0 and huge x huge: not finite, as meant
            hold = adversarial(rng, (nv,), 1.0, 0.2) * np.where(np.isfinite(effort), effort, near)
        hold = np.where(np.isfinite(effort) | ~np.isfinite(hold), hold, np.clip(hold, -near, near))
    clamp = np.minimum(f.effort, TORQUE_CEILING)
    held = np.clip(hold, -clamp, clamp) if hold is not None and np.isfinite(hold).all() else np.zeros(nv)
    most = f.stop_length(steps, hold)
    assert most <= 400, f"seed {seed}: a stop of {most} steps (the test keeps them short)"
    stop_v = adversarial(rng, (most, nv), 10.0, 0.1)
    kind = rng.random(most)
    done = False
    for i in range(most):
        if kind[i] < 0.1:
            last_v = None  # the state is gone
        elif kind[i] < 0.5 or last_v is None:
            last_v = stop_v[i]
        done = f.stop_torque(last_v, i, steps, out, hold)
        cmds[k_out] = out
        k_out += 1
        if done:
            break
    assert done, f"seed {seed}: the stop did not reach its hold within its {most} steps"
    assert np.array_equal(out, held), f"seed {seed}: the stop ended at {out}, not the clamped hold {held}"
    assert_invariants(cmds[:k_out], start, f, f"seed {seed}")


def test_the_invariants_hold_over_10000_seeded_adversarial_sequences():
    for seed in range(SEQUENCES):
        sequence(seed)


# ---------------------------------------------------------------- the whole loop, with Hypothesis
NV = M = 2
value = st.one_of(
    st.floats(-50.0, 50.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float(x) for x in SPECIAL]),
)
pair = st.lists(value, min_size=NV, max_size=NV)
unit = st.lists(st.floats(-1.0, 1.0), min_size=NV, max_size=NV)
# a cycle: a state inside the guards (as shares of each bound), the law's torque (anything), and with probability
# 1/4 one value of the state replaced by anything (the oracle decides whether it is refused)
cycle = st.fixed_dictionaries(
    {
        "q": unit, "v": unit, "tau": unit, "f": unit, "law": pair,
        "poison": st.one_of(st.none(), st.none(), st.none(),
                            st.tuples(st.sampled_from(["q", "v", "tau", "f"]), st.integers(0, NV - 1), value)),
    }
)  # fmt: skip


def states(script: list[dict], clamp: np.ndarray) -> list[dict[str, list[float]]]:
    """The script's measured states: q within +-0.97 rad (limits +-1, margin 0.02), v within 19 rad/s (95 % of 20),
    tau within its bound (2 x the clamp, at most 10 N m), f within 10 N; then the poisoned value."""
    bound = {"q": np.full(NV, 0.97), "v": np.full(NV, 19.0), "tau": np.minimum(2 * clamp, 10.0), "f": np.full(M, 10.0)}
    out = []
    for c in script:
        s = {key: list(np.array(c[key]) * bound[key]) for key in bound}
        if c["poison"] is not None:
            key, j, x = c["poison"]
            s[key][j] = x
        out.append(s)
    return out


class ScriptedRobot:
    """A robot that owns the clock and reports a script of states; ``silent_at``: read raises RobotSilent from
    that read on (the stop then has no state); ``interrupt_at``: that read raises KeyboardInterrupt."""

    owns_clock = True
    nq, nv, period = NV, NV, 1e-3

    def __init__(self, script, silent_at, interrupt_at, stop_v):
        self.script, self.silent_at, self.interrupt_at, self.stop_v = script, silent_at, interrupt_at, stop_v
        self.reads = 0
        self.written: list[np.ndarray] = []
        self.newest: list[State] = []
        self.stopped = 0
        self.interrupted = False

    def _state(self, k: int) -> State:
        c = self.script[k] if k < len(self.script) else {**self.script[-1], "v": self.stop_v}
        return State(k * self.period, np.array(c["q"]), np.array(c["v"]), np.array(c["tau"]), STATUS_OK, k,
                     np.array(c["f"]), time.monotonic_ns())  # fmt: skip

    def connect(self) -> State:
        self.last = self._state(0)
        return self.last

    def read(self) -> State:
        self.reads += 1
        if self.interrupt_at is not None and self.reads == self.interrupt_at:
            self.interrupted = True
            raise KeyboardInterrupt
        if self.silent_at is not None and self.reads >= self.silent_at:
            raise RobotSilent(0.01, "no state")
        self.last = self._state(self.reads)  # the newest state the loop has
        return self.last

    def write(self, tau: np.ndarray) -> None:
        self.written.append(np.array(tau, dtype=float))
        self.newest.append(self.last)  # the newest state the loop had when it wrote this

    def stop(self) -> None:
        self.stopped += 1

    def stats(self) -> dict[str, int]:
        return {}


class ScriptedLaw:
    """compute -> the script's law torque of the cycle; ``robot.gravity_torque`` -> a scripted G (maybe NaN)."""

    def __init__(self, script, g):
        self.script, self.k = script, 0
        self.robot = SimpleNamespace(gravity_torque=lambda q: np.array(g))
        self.last = SimpleNamespace(
            e=np.zeros(M), edot=np.zeros(M), s=np.zeros(M), Fx=np.zeros(M), sigma_min=1.0, regularized=False
        )
        self.placement = SimpleNamespace(translation=np.zeros(3), rotation=np.eye(3))

    def compute(self, t, q, v, xd, xd_dot, xd_ddot, f_ext=None):
        tau = np.array(self.script[min(self.k, len(self.script) - 1)]["law"])
        self.k += 1
        return tau


class _NoCollect:
    """``gc`` for :mod:`nrftc.hw.loop` with ``collect`` a no-op: the loop collects before it streams, which costs tens
    of milliseconds with Hypothesis's objects alive, most of an example's time and no part of what is tested."""

    def __getattr__(self, name):
        return (lambda: 0) if name == "collect" else getattr(gc, name)


@settings(max_examples=150, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
@given(
    script=st.lists(cycle, min_size=1, max_size=12),
    effort=st.lists(st.one_of(st.floats(0.0, 100.0), st.just(math.inf)), min_size=NV, max_size=NV),
    rate=st.one_of(st.floats(1e3, 1e6), st.just(math.inf)),  # at most 100 cycles to ramp 100 N m down
    lowpass=st.one_of(st.none(), st.floats(1.0, 1e3)),
    g=pair,
    damping=st.floats(0.0, 100.0),
    ends=st.one_of(st.none(), st.tuples(st.sampled_from(["silent", "interrupt"]), st.integers(1, 15))),
    stop_v=pair,
)
def test_the_loop_holds_the_invariants_on_every_command_it_writes(script, effort, rate, lowpass, g, damping, ends,
                                                                  stop_v):  # fmt: skip
    n = len(script)
    effort = np.array(effort)
    clamp = np.minimum(effort, TORQUE_CEILING)
    measured = states(script, clamp)
    # an unlimited joint's clamp is 1e9 N m: keep the scripted seed within a few hundred steps of zero there
    g = [x if math.isfinite(e) or abs(x) <= 100 * rate * 1e-3 else 0.0 for x, e in zip(g, effort)]
    lim = SafetyLimits(rate=rate, lowpass_hz=lowpass, damping=damping, stop_time=0.005)
    q_lim = np.full(NV, 1.0)
    safety = SafetyFilter(effort, -q_lim, q_lim, np.full(NV, 20.0), 1e-3, lim)
    silent_at = ends[1] if ends is not None and ends[0] == "silent" else None
    interrupt_at = ends[1] if ends is not None and ends[0] == "interrupt" else None
    robot = ScriptedRobot(measured, silent_at, interrupt_at, stop_v)
    ref = ReferenceTable(np.zeros((n + 400, M)), np.zeros((n + 400, M)), np.zeros((n + 400, M)), None)
    runner = LoopRunner(robot, ScriptedLaw(script, g), safety, ref, log_buffers(n, M, NV, NV),
                        LoopSettings(abort_after=10**6, watchdog=10.0))  # fmt: skip
    with patch.object(loop_module, "gc", _NoCollect()):
        res = runner.run()
    assert robot.stopped == 1
    q0, g_arr = np.array(measured[0]["q"]), np.array(g)
    inside = bool(np.isfinite(q0).all() and (np.abs(q0) <= 1.0).all() and np.isfinite(g_arr).all())
    start = np.clip(g_arr, -clamp, clamp) if inside else np.zeros(NV)
    cmds = np.array(robot.written).reshape(-1, NV)
    assert len(cmds) > 0
    assert_invariants(cmds, start, safety, "the loop")
    if not (robot.interrupted and res.interrupt is None):  # a signal during the stop cuts it short: stop()
        # else the stop ran to its hold: G (the scripted gravity) at the newest state's q when the stop began,
        # if that q is finite and inside the limits and G finite, clamped; else zero
        q_stop = robot.newest[res.rows].q
        good = bool(np.isfinite(q_stop).all() and (np.abs(q_stop) <= 1.0).all() and np.isfinite(g_arr).all())
        held = np.clip(g_arr, -clamp, clamp) if good else np.zeros(NV)
        assert cmds[-1].tolist() == held.tolist(), (cmds[-1], held)
    # a state the oracle refuses among the cycles that ran stops the run, with a reason
    refused = oracle_bad(safety, *([c[key] for c in measured] for key in ("q", "v", "tau", "f")), lim)
    first = int(np.argmax(refused)) if refused.any() else n
    if first < n and first <= res.rows:  # a refused state among the cycles that ran: the run stopped there
        assert res.status == "stopped" and res.rows == first and res.reason, (first, res)
    if res.status == "ok":
        assert res.rows == n and not res.reason
    else:
        assert res.reason and "\n" not in res.reason
