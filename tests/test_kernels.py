"""The compiled control step (nrftc.kernels) against closed forms, NumPy/Pinocchio and the plain-Python path."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import nrftc
from nrftc import kernels
from nrftc.exceptions import InputError, SingularityError
from nrftc.kernels import control as K
from nrftc.surfaces import SURFACES, NFTSSurface, register_surface
from nrftc.surfaces.base import SlidingSurface


@pytest.fixture
def python_path(monkeypatch):
    """Build controllers on the plain-Python path (NRFTC_JIT=0) inside the block."""

    class Switch:
        def __enter__(self):
            monkeypatch.setenv("NRFTC_JIT", "0")
            kernels.jit_enabled.cache_clear()

        def __exit__(self, *exc):
            monkeypatch.delenv("NRFTC_JIT")
            kernels.jit_enabled.cache_clear()

    yield Switch()
    kernels.jit_enabled.cache_clear()


def _rotation(rng, angle):
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    return pin.exp3(angle * axis)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 1e-5, 1e-3, 0.3, 1.5, 2.5, 3.0, math.pi - 0.05, math.pi - 1e-4,
                                   math.pi - 1e-7])  # fmt: skip
def test_log3_matches_pinocchio_near_zero_generic_and_near_pi(angle):
    rng = np.random.default_rng(7)
    out = np.zeros(3)
    for _ in range(20):
        R = _rotation(rng, angle)
        K.log3(R, out)
        ref = pin.log3(R)
        # near pi pin.log3 is the less accurate of the two (its exp3 round trip is off by up to 3e-11)
        assert np.allclose(out, ref, rtol=0, atol=1e-12 if angle < math.pi - 0.1 else 1e-8), (angle, out, ref)
        assert np.allclose(pin.exp3(out), R, rtol=0, atol=1e-14)


def test_log3_of_random_rotations_matches_pinocchio():
    rng = np.random.default_rng(3)
    out = np.zeros(3)
    for _ in range(500):
        q = rng.standard_normal(4)
        R = pin.Quaternion(*(q / np.linalg.norm(q))).toRotationMatrix()
        K.log3(R, out)
        near_pi = np.linalg.norm(out) > math.pi - 0.1  # pin.log3 is the less accurate there (round trip 3e-11)
        assert np.allclose(out, pin.log3(R), rtol=0, atol=1e-10 if near_pi else 1e-12)
        assert np.allclose(pin.exp3(out), R, rtol=0, atol=1e-14)


@pytest.mark.parametrize("m, nv", [(1, 2), (2, 2), (3, 6), (5, 7), (6, 6), (6, 7)])
def test_sigma_min_matches_the_svd(m, nv):
    rng = np.random.default_rng(m * 10 + nv)
    G = np.zeros((nv, nv))
    for _ in range(50):
        J = rng.standard_normal((m, nv)) * rng.uniform(0.1, 3.0, size=(1, nv))
        ref = np.linalg.svd(J, compute_uv=False)[-1]
        assert K.sigma_min(J, m, nv, G) == pytest.approx(ref, rel=1e-10, abs=1e-13)


def test_sigma_min_of_a_rank_deficient_jacobian_is_zero_to_rounding():
    rng = np.random.default_rng(5)
    G = np.zeros((7, 7))
    B = rng.standard_normal((5, 7))
    J = np.vstack([B, B[0] + B[1]])  # rank 5 of 6
    assert K.sigma_min(J, 6, 7, G) < 1e-7 * np.linalg.norm(J)
    D = np.diag([1.0, 2.0, 3.0])  # a known spectrum: J J^T = diag(1, 4, 9) -> sigma_min 1
    assert K.sigma_min(np.hstack([D, np.zeros((3, 3))]), 3, 6, G) == pytest.approx(1.0, rel=1e-15)


def test_cholesky_solve_matches_numpy_and_refuses_an_indefinite_matrix():
    rng = np.random.default_rng(11)
    for n in (1, 2, 6, 7):
        B = rng.standard_normal((n, n))
        A = B @ B.T + n * np.eye(n)
        L = np.zeros((n, n))
        assert K.cholesky(A, L, n)
        assert np.allclose(L @ L.T, A, rtol=1e-14, atol=1e-13)
        b = rng.standard_normal(n)
        x = np.zeros(n)
        K.cho_solve(L, n, b, x)
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)
    assert not K.cholesky(np.array([[1.0, 2.0], [2.0, 1.0]]), np.zeros((2, 2)), 2)


SURFACE_PARAMS = {"nfts": {}, "nts": {}, "fts": {"e_eps": 0.0, "singular_limit": 1e12}, "linear": {}}
ROBUST_PARAMS = {"super_twisting": {}, "sign": {}, "saturation": {}, "continuous": {}}


def _states(robot, n, seed):
    rng = np.random.default_rng(seed)
    q0 = robot.neutral() if robot.nq != robot.nv else None
    for _ in range(n):
        if q0 is None:
            lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
            q = np.clip(0.5 * (lo + hi) + 0.4 * rng.standard_normal(robot.nq), lo, hi)
        else:
            q = pin.integrate(robot.model, q0, 0.4 * rng.standard_normal(robot.nv))
        yield q, 0.5 * rng.standard_normal(robot.nv)


def _reference(robot, q, rng):
    pl = robot.placement(q)
    m = robot.task.m
    if robot.task.rotational:
        R = pl.rotation @ pin.exp3(0.05 * rng.standard_normal(3))
        xd = pin.SE3(R, pl.translation + 0.01 * rng.standard_normal(3))
    else:
        xd = robot.task.coordinates(pl) + 0.01 * rng.standard_normal(m)
    return xd, 0.1 * rng.standard_normal(m), rng.standard_normal(m)


def _pair(robot, spec, python_path):
    fast = nrftc.build_controller(robot, spec, dt=1e-3)
    with python_path:
        slow = nrftc.build_controller(robot, spec, dt=1e-3)
    assert fast.compiled is not None and slow.compiled is None
    return fast, slow


def _agree(fast, slow, robot, n=40, seed=0, f=True):
    rng = np.random.default_rng(seed + 100)
    for q, v in _states(robot, n, seed):
        xd, xd_dot, xd_ddot = _reference(robot, q, rng)
        f_ext = rng.standard_normal(robot.task.m) if f else None
        t1 = fast.compute(0.0, q, v, xd, xd_dot, xd_ddot, f_ext)
        t2 = slow.compute(0.0, q, v, xd, xd_dot, xd_ddot, f_ext)
        scale = max(1.0, float(np.max(np.abs(t2))))
        assert np.max(np.abs(t1 - t2)) <= 1e-10 * scale, (t1, t2)
        for a, b in ((fast.last.e, slow.last.e), (fast.last.edot, slow.last.edot), (fast.last.s, slow.last.s),
                     (fast.last.Fx, slow.last.Fx)):  # fmt: skip
            assert np.allclose(a, b, rtol=1e-10, atol=1e-12)
        assert fast.last.sigma_min == pytest.approx(slow.last.sigma_min, rel=1e-9, abs=1e-12)
        assert fast.last.regularized == slow.last.regularized
        assert np.allclose(fast.terms.Dx, slow.terms.Dx, rtol=1e-10, atol=1e-12)  # the record stays usable
        assert np.allclose(fast.terms.hx, slow.terms.hx, rtol=1e-10, atol=1e-10)
    state = (lambda c: c.law.fr.state) if fast.compiled.lsmc else (lambda c: c.law.robust.state)
    assert np.allclose(state(fast), state(slow), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("surface", sorted(SURFACE_PARAMS))
@pytest.mark.parametrize("robust", sorted(ROBUST_PARAMS))
def test_every_builtin_surface_and_robust_term_compiled_equals_plain_python(two_link, surface, robust, python_path):
    spec = {"law": "nrftc", "surface": surface, "robust": robust, "force_compensation": "measured",
            "params": {**SURFACE_PARAMS[surface], **ROBUST_PARAMS[robust]}}  # fmt: skip
    fast, slow = _pair(two_link, spec, python_path)
    _agree(fast, slow, two_link)


BOUND = {"force_compensation": "bound", "params": {"f_bar": [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]}}


@pytest.mark.parametrize("fc", [{"force_compensation": "none"}, {"force_compensation": "measured"}, BOUND])
def test_pose_task_and_force_compensations(ur5_pose, fc, python_path):
    fast, slow = _pair(ur5_pose, {"law": "nrftc", **fc}, python_path)
    _agree(fast, slow, ur5_pose, seed=1)


def test_redundant_arm_with_null_space_posture(panda_pose, python_path):
    spec = {"law": "nrftc", "null_space": {"kp": 20.0}}
    fast, slow = _pair(panda_pose, spec, python_path)
    _agree(fast, slow, panda_pose, seed=2, f=False)


def test_non_euclidean_arm_and_a_partial_rotational_task(python_path):
    kinova = nrftc.load_robot("kinova", task=["x", "y", "z", "rz"])  # continuous joints: nq 9, nv 6
    assert kinova.nq != kinova.nv
    fast, slow = _pair(kinova, {"law": "nrftc", "null_space": {"kp": 10.0}}, python_path)
    _agree(fast, slow, kinova, seed=3)


@pytest.mark.parametrize("arm", ["two_link", "ur5_pose", "panda_pose"])
def test_lsmc_compiled_equals_plain_python_square_and_redundant(arm, request, python_path):
    robot = request.getfixturevalue(arm)
    spec = {"law": "lsmc", **({"null_space": {"kp": 20.0}} if robot.is_redundant else {})}
    fast, slow = _pair(robot, spec, python_path)
    assert fast.compiled.lsmc
    _agree(fast, slow, robot, seed=4, f=False)
    assert np.allclose(fast.terms.Cx, slow.terms.Cx, rtol=1e-9, atol=1e-9)
    assert np.allclose(fast.law.fr.state, slow.law.fr.state, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("task", [["y"], ["rx", "ry", "rz"], ["y", "z", "rx"]])
def test_one_axis_orientation_only_and_unordered_row_tasks(task, python_path):
    robot = nrftc.load_robot("ur5", task=task)
    for spec in ({"law": "nrftc", "null_space": {"kp": 5.0}}, {"law": "lsmc", "null_space": {"kp": 5.0}}):
        fast, slow = _pair(robot, spec, python_path)
        _agree(fast, slow, robot, n=20, seed=5, f=False)


def test_singular_jacobian_is_damped_like_the_plain_path(two_link, python_path):
    fast, slow = _pair(two_link, {"law": "nrftc"}, python_path)
    q = np.array([0.4, 1e-4])  # the elbow stretched: sigma_min far below the threshold
    for c in (fast, slow):
        c.compute(0.0, q, np.zeros(2), np.array([1.0, 0.3]), np.zeros(2), np.zeros(2))
    assert fast.last.regularized and slow.last.regularized
    assert fast.terms.eps == pytest.approx(slow.terms.eps, rel=1e-9)


def test_ftsmc_fault_raises_the_surface_error_and_leaves_the_state(two_link, python_path):
    fast, slow = _pair(two_link, {"law": "ftsmc"}, python_path)
    q = np.array([0.3, 1.2])
    xd = fast.robot.task.coordinates(two_link.placement(q))  # e = 0 exactly, edot != 0: singular (eq. 11)
    for c in (fast, slow):
        before = c.law.robust.state.copy()
        with pytest.raises(SingularityError, match=r"singular on axis 0: e = 0 \(at zero\)"):
            c.compute(0.0, q, np.array([0.5, 0.0]), xd, np.zeros(2), np.zeros(2))
        assert np.array_equal(c.law.robust.state, before)


def test_super_twisting_state_advances_resets_and_can_be_set(two_link):
    c = nrftc.build_controller(two_link, {"law": "nrftc"}, dt=1e-3)
    st = c.law.robust
    q, v = np.array([0.3, 1.2]), np.zeros(2)
    xd = two_link.task.coordinates(two_link.placement(q)) + np.array([0.01, -0.02])
    c.compute(0.0, q, v, xd, np.zeros(2), np.zeros(2))
    # z_1 = k2 sgn(s_0) dt with e = x - xd = (-0.01, +0.02): sgn(s) = (-1, +1)
    assert np.allclose(st.z, [-11.0e-3, 11.0e-3], rtol=1e-15)
    c.reset()
    assert np.array_equal(st.state, np.zeros(2))
    st.z = [1.0, 2.0]
    tau_set = c.compute(0.0, q, v, xd, np.zeros(2), np.zeros(2))
    c.reset()
    assert not np.allclose(tau_set, c.compute(0.0, q, v, xd, np.zeros(2), np.zeros(2)))


def test_the_record_shows_the_last_compiled_call_even_after_a_manual_update(two_link):
    c = nrftc.build_controller(two_link, {"law": "nrftc"}, dt=1e-3)
    q, v, xd = np.array([0.3, 1.2]), np.array([0.1, -0.2]), np.array([0.6, 0.6])
    c.terms.update(np.array([-0.5, 0.8]), np.zeros(2))  # rebinds the record's arrays
    c.compute(0.0, q, v, xd, np.zeros(2), np.zeros(2))
    ref = two_link.task_dynamics(q, v)
    assert np.allclose(c.terms.J, ref.J, rtol=0, atol=1e-14)
    assert np.allclose(c.terms.Dx, ref.Dx, rtol=1e-12, atol=1e-12)
    assert np.allclose(c.terms.Jdot_v, ref.Jdot_v, rtol=1e-12, atol=1e-14)


def test_user_surface_and_overridden_float_method_run_on_the_python_path(two_link):
    class Mine(SlidingSurface):
        name = "mine_kernel_test"

        def evaluate(self, e, edot):
            return edot + 3.0 * e, -3.0 * edot, np.ones(self.m)

    class Tweaked(NFTSSurface):
        def evaluate_floats(self, e, edot):
            s, a, g = super().evaluate_floats(e, edot)
            return s, [2.0 * x for x in a], g

    try:
        register_surface("mine_kernel_test", Mine)
        register_surface("tweaked_kernel_test", Tweaked)
        for name in ("mine_kernel_test", "tweaked_kernel_test"):
            c = nrftc.build_controller(two_link, {"law": "nrftc", "surface": name}, dt=1e-3)
            assert c.compiled is None
            assert np.all(np.isfinite(c.compute(0.0, np.array([0.3, 1.2]), np.zeros(2), np.array([0.6, 0.6]),
                                                np.zeros(2), np.zeros(2))))  # fmt: skip
    finally:
        SURFACES.pop("mine_kernel_test", None)
        SURFACES.pop("tweaked_kernel_test", None)


def test_read_only_and_list_inputs_work_and_give_the_same_torque(two_link):
    c = nrftc.build_controller(two_link, {"law": "nrftc"}, dt=1e-3)
    q, v, xd = np.array([0.3, 1.2]), np.array([0.1, -0.2]), np.array([0.6, 0.6])
    ref = c.compute(0.0, q, v, xd, np.zeros(2), np.zeros(2))
    c.reset()
    ro = [np.array(x) for x in (q, v, xd, np.zeros(2), np.zeros(2))]
    for x in ro:
        x.flags.writeable = False
    assert np.array_equal(c.compute(0.0, *ro), ref)
    c.reset()
    assert np.array_equal(c.compute(0.0, q.tolist(), v.tolist(), xd.tolist(), [0.0, 0.0], (0.0, 0.0)), ref)


def test_check_inputs_switch_reaches_the_kernel(two_link):
    c = nrftc.build_controller(two_link, {"law": "nrftc"}, dt=1e-3)
    bad = np.array([np.nan, 0.0])
    args = (np.array([0.3, 1.2]), np.zeros(2), np.array([0.6, 0.6]), np.zeros(2))
    with pytest.raises(InputError, match="xd_ddot is not finite"):
        c.compute(0.0, *args, bad)
    c.check_inputs = False
    assert c.compiled.I_f[K.I_CHECK] == 0 and c.compiled.I_nof[K.I_CHECK] == 0
    c.compute(0.0, *args, bad)  # not checked: NaN goes through (the caller guarantees its inputs)
    c.check_inputs = True
    with pytest.raises(InputError, match="xd_ddot is not finite"):
        c.compute(0.0, *args, bad)
    with pytest.raises(InputError, match=r"q has shape \(3,\)"):  # shapes are checked even unchecked
        c.check_inputs = False
        c.compute(0.0, np.zeros(3), *args[1:], np.zeros(2))


def test_kernels_off_switch(two_link, python_path):
    with python_path:
        assert not kernels.jit_enabled()
        assert nrftc.build_controller(two_link, {"law": "nrftc"}, dt=1e-3).compiled is None
    assert kernels.jit_enabled()


def test_stale_cache_is_dropped_when_a_compiled_in_source_changes(tmp_path):
    mod, dep = tmp_path / "kern.py", tmp_path / "axis.py"
    mod.write_text("x = 1\n")
    dep.write_text("def f(): return 1\n")
    cache = tmp_path / "__pycache__"
    assert kernels.drop_stale_cache(str(mod), [str(dep)])  # no stamp yet: one is written
    (cache / "kern.step-3.py311.nbi").write_text("index")
    (cache / "kern.step-3.py311.1.nbc").write_text("code")
    (cache / "other.step-3.py311.nbi").write_text("another module's")
    assert not kernels.drop_stale_cache(str(mod), [str(dep)])  # unchanged: the cache stays
    assert (cache / "kern.step-3.py311.nbi").exists()
    dep.write_text("def f(): return 2\n")  # the compiled-in function changed: the module's cache goes
    assert kernels.drop_stale_cache(str(mod), [str(dep)])
    assert sorted(p.name for p in cache.iterdir()) == ["kern.sources.sha256", "other.step-3.py311.nbi"]
