r"""The compiled control step: everything of ``Controller.compute`` after Pinocchio's calls, in one numba call.

For a law of the computed-torque form (``laws.AccelerationLaw``: NRFTC, NTSMC, FTSMC) built from
built-in parts (a surface and a robust term with an ``AXIS`` function, a force compensation with an
``affine`` form), :func:`control_step` takes the terms Pinocchio's one ``computeAllTerms`` pass left
(D, ``C v + G``, the frame Jacobian, ``Jdot v``, the frame placement) and computes, with no Python in
between and no allocation but the returned torque:

* the task error ``e`` (``[p - p_d, log3(R R_d^T)]`` rows for a pose task) and ``edot = J v - xd_dot``;
* the smallest singular value of J (closed form for m <= 2, cyclic Jacobi on ``J J^T`` above), and the
  damping of eq. (5)'s inverse below ``sigma_threshold`` (:class:`~nrftc.task_dynamics.CoreTerms`' rule);
* ``X = D^-1 J^T`` and ``Lambda^-1 = J X`` by Cholesky factorizations (the task inertia is never formed);
* the surface (eqs. 9-12) and robust term (eqs. 17, 26, 27, 29) per axis: the built-ins' own ``AXIS``
  functions, compiled here (the plain-Python path runs the same functions);
* ``a = xd_ddot + a_eq + u`` (eqs. 15-16, the law's ``AXIS``),
  ``Fx = Dx (a + J D^-1 (C v + G) - Jdot v)`` (= ``Dx a + hx``), ``Ff = a_f + b_f f_ext`` (eq. 18),
  and ``tau = J^T (Fx + Ff) [- J^T Jbar^T tau_0 + tau_0]``.

The arithmetic is the plain-Python path's, in the same order, except the linear algebra (hand-written
Cholesky solves and sums instead of Eigen's and BLAS's): the torque agrees with the plain-Python path to
rounding (``tests/test_kernels.py`` bounds it).

Status codes, the kernels' return value: 0 done; 1 a non-finite input (nothing was written); 2 the surface
reported a fault on axis ``out[2]`` with code ``out[3]`` (nothing of the robust state changed); 3 / 4 the
Cholesky factorization of D / of ``Lambda^-1`` failed.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from ..laws.lsmc import lsmc_axis
from ..laws.sliding import nrftc_axis
from ..robust_terms.continuous import continuous_axis
from ..robust_terms.saturation import saturation_axis
from ..robust_terms.sign import sign_axis
from ..robust_terms.super_twisting import super_twisting_axis
from ..surfaces.fts import fts_axis
from ..surfaces.linear import linear_axis
from ..surfaces.nfts import nfts_axis
from ..surfaces.nts import nts_axis
from . import drop_stale_cache, njit

#: the surfaces' AXIS functions the kernel knows, by kind number (index)
SURFACE_AXES = (nfts_axis, nts_axis, fts_axis, linear_axis)
#: the robust terms' AXIS functions the kernel knows, by kind number (index)
ROBUST_AXES = (super_twisting_axis, sign_axis, saturation_axis, continuous_axis)

# the cached kernels compile these functions in: an edit to their files must discard the cache too
drop_stale_cache(__file__, [inspect.getfile(f) for f in (*SURFACE_AXES, *ROBUST_AXES, nrftc_axis, lsmc_axis)])
_inline = {"inline": "always", "cache": True}
_nfts = njit(**_inline)(nfts_axis)
_nts = njit(**_inline)(nts_axis)
_fts = njit(**_inline)(fts_axis)
_linear = njit(**_inline)(linear_axis)
_st = njit(**_inline)(super_twisting_axis)
_sign = njit(**_inline)(sign_axis)
_sat = njit(**_inline)(saturation_axis)
_cont = njit(**_inline)(continuous_axis)
_law = njit(**_inline)(nrftc_axis)
_lsmc = njit(**_inline)(lsmc_axis)

# I (int64): the layout of the integer settings array
I_M, I_NV, I_ROT, I_SURFACE, I_ROBUST, I_NULL, I_EUCLID, I_CHECK, I_HAS_F, I_ROWS = range(10)


@njit(**_inline)
def _surface(kind, e, d, c):
    if kind == 0:
        return _nfts(e, d, c)
    if kind == 1:
        return _nts(e, d, c)
    if kind == 2:
        return _fts(e, d, c)
    return _linear(e, d, c)


@njit(**_inline)
def _robust(kind, s, g, z, c):
    if kind == 0:
        return _st(s, g, z, c)
    if kind == 1:
        return _sign(s, g, z, c)
    if kind == 2:
        return _sat(s, g, z, c)
    return _cont(s, g, z, c)


@njit(cache=True)
def _finite(x):
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@njit(cache=True)
def _finite2(x):
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            if not math.isfinite(x[i, j]):
                return False
    return True


@njit(cache=True)
def log3(R, out):
    """The rotation vector of a rotation matrix R (3, 3) into out (3,) [rad], accurate near 0 and near pi."""
    wx = R[2, 1] - R[1, 2]
    wy = R[0, 2] - R[2, 0]
    wz = R[1, 0] - R[0, 1]
    s2 = math.sqrt(wx * wx + wy * wy + wz * wz)  # 2 sin(theta)
    c2 = R[0, 0] + R[1, 1] + R[2, 2] - 1.0  # 2 cos(theta)
    theta = math.atan2(s2, c2)
    if c2 > -1.99:  # theta below about pi - 0.1: the skew part gives the axis accurately
        k = 0.5 + theta * theta / 12.0 if theta < 1e-4 else theta / s2  # theta / (2 sin theta)
        out[0] = k * wx
        out[1] = k * wy
        out[2] = k * wz
        return
    # near pi: the axis from the symmetric part, (R + R^T)/2 - cos(theta) I = (1 - cos(theta)) n n^T
    ct = 0.5 * c2
    omc = 1.0 - ct
    j = 0
    if R[1, 1] > R[j, j]:
        j = 1
    if R[2, 2] > R[j, j]:
        j = 2
    nj = math.sqrt(max((R[j, j] - ct) / omc, 0.0))
    n0 = 0.5 * (R[0, j] + R[j, 0]) / (omc * nj)
    n1 = 0.5 * (R[1, j] + R[j, 1]) / (omc * nj)
    n2 = 0.5 * (R[2, j] + R[j, 2]) / (omc * nj)
    if j == 0:
        n0 = nj
    elif j == 1:
        n1 = nj
    else:
        n2 = nj
    if n0 * wx + n1 * wy + n2 * wz < 0.0:  # w = 2 sin(theta) n with sin(theta) >= 0
        theta = -theta
    out[0] = theta * n0
    out[1] = theta * n1
    out[2] = theta * n2


@njit(cache=True)
def min_eigenvalue(G, m):
    """The smallest eigenvalue of the symmetric G[:m, :m] by cyclic Jacobi rotations (G is overwritten)."""
    for _sweep in range(60):
        off = 0.0
        diag = 0.0
        for i in range(m):
            diag += G[i, i] * G[i, i]
            for j in range(i + 1, m):
                off += G[i, j] * G[i, j]
        if off <= 1e-32 * diag:
            break
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = G[p, q]
                if apq == 0.0:
                    continue
                theta = (G[q, q] - G[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(m):
                    gkp = G[k, p]
                    gkq = G[k, q]
                    G[k, p] = c * gkp - sn * gkq
                    G[k, q] = sn * gkp + c * gkq
                for k in range(m):
                    gpk = G[p, k]
                    gqk = G[q, k]
                    G[p, k] = c * gpk - sn * gqk
                    G[q, k] = sn * gpk + c * gqk
    lo = G[0, 0]
    for i in range(1, m):
        lo = min(lo, G[i, i])
    return lo


@njit(cache=True)
def sigma_min(J, m, nv, G):
    """Smallest singular value of J[:m, :nv] (m <= nv); G (>= m, >= m) is scratch."""
    if m == 1:
        acc = 0.0
        for k in range(nv):
            acc += J[0, k] * J[0, k]
        return math.sqrt(acc)
    for i in range(m):
        for j in range(i, m):
            acc = 0.0
            for k in range(nv):
                acc += J[i, k] * J[j, k]
            G[i, j] = acc
            G[j, i] = acc
    if m == 2:  # the smaller root of the 2x2 Gram matrix's characteristic polynomial
        a, b, c = G[0, 0], G[0, 1], G[1, 1]
        return math.sqrt(max(0.5 * (a + c) - math.sqrt(0.25 * (a - c) ** 2 + b * b), 0.0))
    return math.sqrt(max(min_eigenvalue(G, m), 0.0))


@njit(cache=True)
def cholesky(A, L, n):
    """Lower Cholesky factor of the symmetric positive definite A[:n, :n] into L; False if A is not."""
    for j in range(n):
        acc = A[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        if not acc > 0.0:
            return False
        d = math.sqrt(acc)
        L[j, j] = d
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    return True


@njit(cache=True)
def cho_solve(L, n, b, x):
    """x = A^-1 b for A = L L^T (L[:n, :n] lower); b, x (n,) may be the same array."""
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@njit(cache=True)
def _inputs_finite(I, q, v, xp, xR, xd_dot, xd_ddot, f):
    """True if every input the step reads is finite (always True when ``I[I_CHECK]`` is 0)."""
    if I[I_CHECK] == 0:
        return True
    ok = _finite(q) and _finite(v) and _finite(xp) and _finite(xd_dot) and _finite(xd_ddot)
    if ok and I[I_HAS_F] != 0:
        ok = _finite(f)
    if ok and I[I_ROT] != 0:
        ok = _finite2(xR)
    return ok


@njit(cache=True)
def _begin(I, J6, q, v, p, R, xp, xR, xd_dot, xd_ddot, f, J, rec):
    """A step's start: False if an input is not finite (status 1); else the task rows of J6 into J (m, nv),
    and e (``[p - p_d, log3(R R_d^T)]`` rows) and ``edot = J v - xd_dot`` into rec's rows 0 and 1."""
    if not _inputs_finite(I, q, v, xp, xR, xd_dot, xd_ddot, f):
        return False
    m = I[I_M]
    nv = I[I_NV]
    e = rec[0]
    ed = rec[1]
    for i in range(m):
        r = I[I_ROWS + i]
        for k in range(nv):
            J[i, k] = J6[r, k]
    if I[I_ROT] != 0:
        e6 = np.empty(6)
        for i in range(3):
            e6[i] = p[i] - xp[i]
        Rerr = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                Rerr[i, j] = R[i, 0] * xR[j, 0] + R[i, 1] * xR[j, 1] + R[i, 2] * xR[j, 2]
        log3(Rerr, e6[3:])
        for i in range(m):
            e[i] = e6[I[I_ROWS + i]]
    else:
        for i in range(m):
            e[i] = p[I[I_ROWS + i]] - xp[i]
    for i in range(m):
        acc = 0.0
        for k in range(nv):
            acc += J[i, k] * v[k]
        ed[i] = acc - xd_dot[i]
    return True


@njit(cache=True)
def _factor(I, P, M, J, X, A, W, out):
    """sigma_min(J), ``X = D^-1 J^T``, ``A = Lambda^-1 = J X`` (+ eps I below the threshold) and its Cholesky
    factor (in W); returns the status (0, or 3 / 4 when D / A is not positive definite)."""
    m = I[I_M]
    nv = I[I_NV]
    L = W[:, :nv]
    smin = sigma_min(J, m, nv, W[:m, nv : nv + m])
    out[0] = smin
    if not cholesky(M, L, nv):
        return 3.0
    for j in range(m):  # X = D^-1 J^T, column by column
        col = X[:, j]
        for k in range(nv):
            col[k] = J[j, k]
        cho_solve(L, nv, col, col)
    tr = 0.0
    for i in range(m):  # Lambda^-1 = J D^-1 J^T (eq. 5)
        for j in range(m):
            acc = 0.0
            for k in range(nv):
                acc += J[i, k] * X[k, j]
            A[i, j] = acc
        tr += A[i, i]
    eps = 0.0
    thr = P[0]
    if smin < thr:  # the inverse damped below the threshold (CoreTerms' rule)
        eps = max(P[1] ** 2 * (1.0 - (smin / thr) ** 2) * tr / m, 1e-12 * tr)
        for i in range(m):
            A[i, i] += eps
    out[1] = eps
    if not cholesky(A, W[:m, nv + m : nv + 2 * m], m):
        return 4.0
    return 0.0


@njit(cache=True)
def _force_compensation(I, CF, f, Fx):
    """``Fx += Ff``, ``Ff = a + b f`` entry by entry (eq. 18)."""
    for i in range(I[I_M]):
        ff = CF[0, i]
        if CF[1, i] != 0.0:
            ff += CF[1, i] * f[i]
        Fx[i] += ff


@njit(cache=True)
def _torque(I, NS, M, nle, q, v, J, X, W, Fx, tau):
    """``tau = J^T Fx``, plus ``(I - J^T Jbar^T) tau_0`` with the null-space posture (redundant arms)."""
    m = I[I_M]
    nv = I[I_NV]
    if I[I_NULL] != 0:  # J^T Fx + (I - J^T Jbar^T) tau_0 = J^T (Fx - Jbar^T tau_0) + tau_0
        dq = np.empty(nv)
        for k in range(nv):
            dq[k] = NS[0, k] * ((NS[2, k] - q[k]) if I[I_EUCLID] != 0 else NS[2, k]) - NS[1, k] * v[k]
        for k in range(nv):
            acc = 0.0
            for j in range(nv):
                acc += M[k, j] * dq[j]
            tau[k] = acc + nle[k]  # tau_0 = D (kp dq - kd v) + C v + G
        y = np.empty(m)
        for i in range(m):
            acc = 0.0
            for k in range(nv):
                acc += X[k, i] * tau[k]
            y[i] = acc
        cho_solve(W[:m, nv + m : nv + 2 * m], m, y, y)  # Jbar^T tau_0 = Dx J D^-1 tau_0
        for k in range(nv):
            acc = 0.0
            for i in range(m):
                acc += J[i, k] * (Fx[i] - y[i])
            tau[k] += acc
    else:
        for k in range(nv):
            acc = 0.0
            for i in range(m):
                acc += J[i, k] * Fx[i]
            tau[k] = acc


_V = "float64[:]"
_Mx = "float64[:, :]"
# M, nle, p, R, I, P, CS, CR, z, CF, NS, J, jdv, X, A, W, out, rec
_FIXED = (
    f"{_Mx}, {_V}, {_V}, {_Mx}, int64[:], {_V}, {_Mx}, {_Mx}, {_V}, {_Mx}, {_Mx}, {_Mx}, {_V}, {_Mx}, {_Mx}, {_Mx}, "
    f"{_V}, {_Mx}"
)
_PER_CALL = f"{_V}, {_V}, {_V}, {_Mx}, {_V}, {_V}, {_V}"  # q, v, xp, xR, xd_dot, xd_ddot, f
_SIGNATURE = f"float64({_Mx}, {_V}, {_PER_CALL}, {_FIXED}, {_V})"
_SIGNATURE_LSMC = f"float64({_Mx}, {_Mx}, {_PER_CALL}, {_Mx}, {_FIXED}, {_Mx}, {_V})"


@njit(_SIGNATURE, cache=True)
def control_step(
    J6, a6, q, v, xp, xR, xd_dot, xd_ddot, f, M, nle, p, R, I, P, CS, CR, z, CF, NS, J, jdv, X, A, W, out, rec, tau
):
    """One NRFTC-form control step after Pinocchio's calls into tau (nv,) [N m]; returns the status (module doc).

    The arguments that change every call come first, then the fixed ones (live views and buffers the
    caller binds once: :class:`~nrftc.kernels.binding.CompiledStep`).

    Args:
        J6: the frame's ``LOCAL_WORLD_ALIGNED`` Jacobian (6, nv); a6: its classical acceleration at zero
            joint acceleration (6,) (= ``Jdot v``);
        q: (nq,); v: (nv,); xp: the desired task coordinates (m,), or the desired position (3,) for a
            rotational task; xR: the desired rotation (3, 3) (rotational tasks; else any (3, 3));
        xd_dot, xd_ddot: (m,); f: the sensed force (m,) (zeros when there is none);
        M: D(q) (nv, nv); nle: ``C v + G`` (nv,); p: the frame's world position (3,); R: its rotation (3, 3);
        I: int64 settings (``I_*`` layout, task rows from ``I_ROWS``); P: ``[sigma_threshold, damping]``;
        CS: the surface's constants (m, k); CR: the robust term's (m, k); z: the robust state (m,), advanced;
        CF: ``[a_f, b_f]`` (2, m) of ``Ff = a_f + b_f f``; NS: ``[kp, kd, posture or q_posture - q]`` (3, nv);
        J, jdv, X, A: the record's J (m, nv), ``Jdot v`` (m,), ``D^-1 J^T`` (nv, m), ``Lambda^-1`` (m, m),
            written; W: scratch (nv, nv + 2 m); out: ``[sigma_min, eps, fault axis, fault code]``, written;
        rec: ``[e, edot, s, Fx]`` (4, m), written (Fx includes Ff); tau: the torque (nv,), written.

    Writing into tau instead of returning a new array saves numba's boxing of a fresh array (about
    0.6 us a call); the caller copies it.
    """
    m = I[I_M]
    nv = I[I_NV]
    if not _begin(I, J6, q, v, p, R, xp, xR, xd_dot, xd_ddot, f, J, rec):
        return 1.0
    e = rec[0]
    ed = rec[1]
    s = rec[2]
    Fx = rec[3]
    for i in range(m):
        jdv[i] = a6[I[I_ROWS + i]]
    status = _factor(I, P, M, J, X, A, W, out)
    if status != 0.0:
        return status
    a_eq = np.empty(m)
    g = np.empty(m)
    for i in range(m):  # the surface first: a fault leaves the robust state untouched
        si, ai, gi, fault = _surface(I[I_SURFACE], e[i], ed[i], CS[i])
        if fault != 0.0:
            out[2] = i
            out[3] = fault
            return 2.0
        s[i] = si
        a_eq[i] = ai
        g[i] = gi
    rk = I[I_ROBUST]
    for i in range(m):
        u, z[i] = _robust(rk, s[i], g[i], z[i], CR[i])
        acc = 0.0  # rhs = (J D^-1 (C v + G) - Jdot v) + a, a = xd_ddot + a_eq + u (eqs. 15-16)
        for k in range(nv):
            acc += X[k, i] * nle[k]
        Fx[i] = (acc - jdv[i]) + _law(xd_ddot[i], a_eq[i], u)
    cho_solve(W[:m, nv + m : nv + 2 * m], m, Fx, Fx)  # Fx = Dx a + hx
    _force_compensation(I, CF, f, Fx)
    _torque(I, NS, M, nle, q, v, J, X, W, Fx, tau)
    return 0.0


@njit(_SIGNATURE_LSMC, cache=True)
def lsmc_step(
    J6, dJ6, q, v, xp, xR, xd_dot, xd_ddot, f, C, M, nle, p, R, I, P, CS, CR, z, CF, NS, J, jdv, X, A, W, out, rec,
    DC, tau,
):  # fmt: skip
    """One LSMC step (eq. 32) after Pinocchio's calls into tau (nv,) [N m]; returns the status.

    Like :func:`control_step`, with ``dJ6`` the frame Jacobian's time variation (6, nv) (``Jdot v = dJ v``)
    and ``C`` the Coriolis matrix (nv, nv); it forms ``Dx = Lambda``, ``Jbar = D^-1 J^T Dx``,
    ``Cx = Jbar^T C Jbar - Dx Jdot Jbar`` and ``hx = Dx (J D^-1 (C v + G) - Jdot v)`` (eq. 5, the general
    form) into ``DC = [Dx, Cx]`` (2, m, m) flattened to (2 m, m), and the law per axis with LSMC's own
    functions: ``s`` (eq. 9, ``linear_axis``), ``Fr`` (super-twisting, ``super_twisting_axis`` with
    k1'', k2''), ``(a, r)`` (``lsmc_axis``), ``Fx = Dx a + hx - Cx s + r``. CS holds ``(sigma1, Kp)`` per
    axis, CR the super-twisting constants of k1'', k2''.
    """
    m = I[I_M]
    nv = I[I_NV]
    if not _begin(I, J6, q, v, p, R, xp, xR, xd_dot, xd_ddot, f, J, rec):
        return 1.0
    e = rec[0]
    ed = rec[1]
    s = rec[2]
    Fx = rec[3]
    for i in range(m):  # Jdot v from the Jacobian's time variation (what the Coriolis form uses)
        r = I[I_ROWS + i]
        acc = 0.0
        for k in range(nv):
            acc += dJ6[r, k] * v[k]
        jdv[i] = acc
    status = _factor(I, P, M, J, X, A, W, out)
    if status != 0.0:
        return status
    Lc = W[:m, nv + m : nv + 2 * m]
    Dx = DC[:m]
    Cx = DC[m:]
    col = np.empty(m)
    for j in range(m):  # Dx = Lambda: A^-1, column by column
        for i in range(m):
            col[i] = 1.0 if i == j else 0.0
        cho_solve(Lc, m, col, col)
        for i in range(m):
            Dx[i, j] = col[i]
    Jbar = np.empty((nv, m))
    for k in range(nv):  # Jbar = D^-1 J^T Dx
        for j in range(m):
            acc = 0.0
            for i in range(m):
                acc += X[k, i] * Dx[i, j]
            Jbar[k, j] = acc
    CJ = np.empty((nv, m))
    for k in range(nv):
        for j in range(m):
            acc = 0.0
            for i in range(nv):
                acc += C[k, i] * Jbar[i, j]
            CJ[k, j] = acc
    dJJ = np.empty((m, m))
    for i in range(m):
        r = I[I_ROWS + i]
        for j in range(m):
            acc = 0.0
            for k in range(nv):
                acc += dJ6[r, k] * Jbar[k, j]
            dJJ[i, j] = acc
    for i in range(m):  # Cx = Jbar^T C Jbar - Dx Jdot Jbar
        for j in range(m):
            acc = 0.0
            for k in range(nv):
                acc += Jbar[k, i] * CJ[k, j]
            acc2 = 0.0
            for k in range(m):
                acc2 += Dx[i, k] * dJJ[k, j]
            Cx[i, j] = acc - acc2
    h = np.empty(m)
    for i in range(m):  # h_acc = J D^-1 (C v + G) - Jdot v
        acc = 0.0
        for k in range(nv):
            acc += X[k, i] * nle[k]
        h[i] = acc - jdv[i]
    a = np.empty(m)
    r_ = np.empty(m)
    for i in range(m):  # eq. (9), the super-twisting force Fr, and eq. (32)'s per-axis parts
        si = _linear(e[i], ed[i], CS[i])[0]
        fr, z[i] = _st(si, 1.0, z[i], CR[i])
        a[i], r_[i] = _lsmc(xd_ddot[i], ed[i], si, fr, CS[i])
        s[i] = si
    for i in range(m):  # Fx = Dx a + hx - Cx s + r, hx = Dx h_acc
        acc = 0.0
        for k in range(m):
            acc += Dx[i, k] * (a[k] + h[k]) - Cx[i, k] * s[k]
        Fx[i] = acc + r_[i]
    _force_compensation(I, CF, f, Fx)
    _torque(I, NS, M, nle, q, v, J, X, W, Fx, tau)
    return 0.0
