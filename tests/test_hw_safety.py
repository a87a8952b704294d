"""nrftc.hw.safety: the guards, the NaN guard, the clamp, the rate limit, the low-pass and the stop torque."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nrftc.hw.safety import SafetyFilter, SafetyLimits

INF = np.inf


def make(limits: SafetyLimits | None = None, effort=(10.0, 5.0)) -> SafetyFilter:
    nv = len(effort)
    return SafetyFilter(np.array(effort), -np.ones(nv), np.ones(nv), np.full(nv, 2.0), 1e-3, limits)


def test_clamp_to_effort_limits_and_saturated_flag():
    f = make(SafetyLimits(rate=INF))
    out = np.zeros(2)
    assert f.torque(np.array([20.0, -1.0]), out) is None
    assert out.tolist() == [10.0, -1.0] and f.saturated
    assert f.torque(np.array([3.0, -1.0]), out) is None
    assert out.tolist() == [3.0, -1.0] and not f.saturated


def test_rate_limit_default_one_newton_metre_per_millisecond():
    f = make()
    f.reset(np.zeros(2))
    out = np.zeros(2)
    for k in range(1, 4):
        f.torque(np.array([8.0, -8.0]), out)
        np.testing.assert_allclose(out, [k * 1.0, -k * 1.0])  # 1000 N m/s x 1 ms per cycle
        assert f.saturated


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_torque_is_a_violation_and_holds_the_previous(bad):
    f = make(SafetyLimits(rate=INF))
    out = np.zeros(2)
    f.torque(np.array([1.0, 2.0]), out)
    why = f.torque(np.array([bad, 0.0]), out)
    assert why is not None and "not finite" in why
    assert out.tolist() == [1.0, 2.0]


def test_lowpass_first_order_step_response():
    fc, dt = 10.0, 1e-3
    f = make(SafetyLimits(rate=INF, lowpass_hz=fc))
    out = np.zeros(2)
    alpha = dt / (dt + 1 / (2 * math.pi * fc))
    for k in range(1, 6):
        f.torque(np.array([1.0, 1.0]), out)
        np.testing.assert_allclose(out, 1 - (1 - alpha) ** k)


def test_position_and_velocity_guards_with_margin():
    f = make(SafetyLimits(q_margin=0.1, v_fraction=0.5))
    assert f.check_state(np.array([0.85, 0.0]), np.zeros(2)) is None
    why = f.check_state(np.array([0.95, 0.0]), np.zeros(2))
    assert why is not None and "joint 0" in why and "position limits" in why
    why = f.check_state(np.zeros(2), np.array([0.0, -1.5]))  # limit 2, half of it: 1
    assert why is not None and "joint 1" in why and "velocity" in why
    assert "not finite" in str(f.check_state(np.array([math.nan, 0.0]), np.zeros(2)))


def test_stop_torque_is_damping_ramped_to_zero_and_clamped():
    f = make(SafetyLimits(damping=4.0, rate=INF), effort=(10.0, 1.0))
    out = np.zeros(2)
    v = np.array([1.0, 1.0])
    assert not f.stop_torque(v, 0, 4, out)
    assert out.tolist() == [-4.0, -1.0]  # -D v, the second clamped
    assert not f.stop_torque(v, 2, 4, out)
    assert out.tolist() == [-2.0, -1.0]
    assert f.stop_torque(v, 4, 4, out)  # the ramp is over and the command is zero: done
    assert out.tolist() == [0.0, 0.0]


def test_stop_torque_goes_through_the_rate_limit():
    f = make(SafetyLimits(damping=4.0), effort=(10.0, 1.0))  # 1 N m per 1 ms cycle
    f.reset(np.array([8.0, 0.0]))
    out = np.zeros(2)
    v = np.array([1.0, 1.0])
    assert not f.stop_torque(v, 0, 4, out)
    assert out.tolist() == [7.0, -1.0]  # towards -D v = [-4, -1], 1 N m per cycle
    steps = [out.copy()]
    i = 1
    while not f.stop_torque(v, i, 4, out):
        steps.append(out.copy())
        i += 1
    assert out.tolist() == [0.0, 0.0] and i == 7  # 8 N m at 1 N m per cycle: 8 commands, past the 4-step ramp
    assert np.abs(np.diff(steps, axis=0)).max() <= 1.0 + 1e-12


@pytest.mark.parametrize(
    "kw", [{"rate": -1.0}, {"damping": math.nan}, {"lowpass_hz": 0.0}, {"lowpass_hz": math.inf}, {"stop_time": -1}]
)
def test_bad_limits_name_the_key(kw):
    with pytest.raises(ValueError, match=f"safety.{next(iter(kw))}"):
        SafetyLimits(**kw)
