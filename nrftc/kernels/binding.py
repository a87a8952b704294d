"""Bind a controller to the compiled control step: which controllers qualify, and the arrays the kernel reads.

:func:`compiled_step` decides once, when a controller is built, whether its step runs compiled
(:func:`nrftc.kernels.control.control_step`) or on the plain-Python path, and prepares everything the
kernel reads that does not change from call to call (live views into the controller's ``pin.Data``,
the parts' constants, the buffers it writes), so a call costs four Pinocchio calls and one kernel call.

A controller qualifies when the kernels are on (:func:`nrftc.kernels.jit_enabled`) and every piece is
a built-in whose math the kernel compiles: a law whose ``acceleration`` is NRFTC's (eqs. 15-16: nrftc,
ntsmc, ftsmc), a surface and a robust term whose ``AXIS`` functions the kernel knows and whose
float methods are the base classes' (so the ``AXIS`` function is what runs), a force compensation of the
affine form ``Ff = a + b f`` (:meth:`~nrftc.force_compensation.ForceCompensation.affine`), and no or the
built-in null-space posture. Anything else (a user plug-in, LSMC) runs on the plain-Python path.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import jit_enabled


def _defined_by(cls: type, name: str) -> type | None:
    """The class in ``cls``'s MRO that defines attribute ``name``."""
    for klass in cls.__mro__:
        if name in vars(klass):
            return klass
    return None


class CompiledStep:
    """The fixed arguments of :func:`~nrftc.kernels.control.control_step` for one controller.

    Attributes:
        kernel: the compiled function.
        fixed_f / fixed_nof: the fixed arguments (a tuple) for a call with / without a sensed force
            (they differ in the "has a force" flag only).
        out: ``[sigma_min, eps, fault axis, fault code]`` (4,), written by each call (the status is returned).
        tau: the torque (nv,), written by each call (the controller returns a copy).
        record: the CoreTerms arrays the kernel writes: ``(J, Jdot_v, MiJT, Lambda^-1)``.
        rec: ``[e, edot, s, Fx]`` (4, m), written by each call (the controller's ``last`` views its rows).
        lsmc: the kernel is LSMC's (eq. 32; it reads the Coriolis matrix and Jdot); Dx, Cx: its (m, m) outputs.
        xR_none: a (3, 3) placeholder for tasks without rotation.
        zeros_m: (m,) zeros, the force of a call without one.
        needs_f: True if the force compensation reads the sensed force (``b != 0``).
        ns: the (3, nv) null-space array ``[kp, kd, posture]`` (row 2 is overwritten with
            ``q_posture - q`` each call on a non-Euclidean configuration space), or None.
        euclidean: the configuration space is a plain vector space (``q_posture - q`` is a difference).
    """

    def __init__(self, ctrl: Any, kernel: Any, rows: np.ndarray, lsmc: bool = False):
        from .control import I_CHECK, I_EUCLID, I_HAS_F, I_NULL, I_ROBUST, I_ROT, I_SURFACE, ROBUST_AXES, SURFACE_AXES

        law, ct = ctrl.law, ctrl.terms
        m, nv = ct.m, ct.nv
        self.kernel = kernel
        self.lsmc = lsmc
        self.Dx: np.ndarray | None = None
        self.Cx: np.ndarray | None = None
        ns = ctrl.null_space
        self.euclidean = ns is None or ns._euclidean
        I = np.zeros(9 + m, dtype=np.int64)
        I[0], I[1] = m, nv
        I[I_ROT] = int(ctrl.robot.task.rotational)
        if lsmc:  # eq. (32): its own (sigma1, Kp) and the super-twisting force's constants
            CS, CR, z = _constants(law._rows, m), _constants(law.fr._rows, m), law.fr.state
        else:
            I[I_SURFACE] = SURFACE_AXES.index(law.surface.AXIS)
            I[I_ROBUST] = ROBUST_AXES.index(law.robust.AXIS)
            CS, CR, z = _constants(law.surface._rows, m), _constants(law.robust._rows, m), law.robust.state
        I[I_NULL] = int(ns is not None)
        I[I_EUCLID] = int(self.euclidean)
        I[I_CHECK] = 1
        I[9:] = rows
        self._I_CHECK, self._I_HAS_F = I_CHECK, I_HAS_F
        self.I_nof = I
        self.I_f = I.copy()
        self.I_f[I_HAS_F] = 1
        P = np.array([ct.sigma_threshold, ct.damping])
        a, b = ctrl.force_compensation.affine()
        CF = np.array([np.broadcast_to(np.asarray(a, float), (m,)), np.broadcast_to(np.asarray(b, float), (m,))])
        self.needs_f = bool(np.any(CF[1] != 0.0))
        if ns is None:
            self.ns = None
        else:  # row 2: the posture (Euclidean), or q_posture - q written before each call (pin.difference)
            self.ns = np.zeros((3, nv))
            self.ns[0], self.ns[1] = ns.kp, ns.kd
            if self.euclidean:
                self.ns[2] = ns.posture
        NS = self.ns if self.ns is not None else np.zeros((3, nv))
        self.out = np.zeros(4)
        self.tau = np.zeros(nv)
        self.rec = np.zeros((4, m))
        W = np.zeros((nv, nv + 2 * m))
        self.xR_none = np.eye(3)
        self.zeros_m = np.zeros(m)
        pl = ct.placement  # live views into the controller's pin.Data (updated by every Pinocchio call)
        # the record's arrays the kernel writes (J, Jdot v, D^-1 J^T, Lambda^-1): the controller points its
        # CoreTerms at them after every call (a manual CoreTerms.update in between rebinds them)
        self.record = (ct.J, ct.Jdot_v, ct.MiJT, ct._lam_inv)
        tail: tuple[Any, ...] = (CS, CR, z, CF, NS, *self.record, W, self.out, self.rec)
        head: tuple[Any, ...] = (ct.M, ct.nle, pl.translation, pl.rotation)
        if lsmc:  # the Coriolis matrix (a live view, filled by computeCoriolisMatrix) and the [Dx; Cx] buffer
            DC = np.zeros((2 * m, m))
            self.Dx, self.Cx = DC[:m], DC[m:]
            head, tail = (ct.data.C, *head), (*tail, DC)
        tail = (*tail, self.tau)
        self.fixed_nof = (*head, self.I_nof, P, *tail)
        self.fixed_f = (*head, self.I_f, P, *tail)

    def set_check(self, on: bool) -> None:
        """Turn the kernel's finiteness check of the inputs on or off."""
        self.I_nof[self._I_CHECK] = self.I_f[self._I_CHECK] = int(on)


def _constants(rows: list[tuple[float, ...]], m: int) -> np.ndarray:
    """The per-axis constant tuples as an (m, k) float array (k >= 1)."""
    k = max((len(r) for r in rows), default=1) or 1
    C = np.zeros((m, k))
    for i, r in enumerate(rows):
        C[i, : len(r)] = r
    return C


def compiled_step(ctrl: Any, builtin_null_space: bool) -> CompiledStep | None:
    """The :class:`CompiledStep` of a controller whose step the kernel can run, else None (see the module doc).

    Args:
        ctrl: the :class:`~nrftc.controller.Controller`.
        builtin_null_space: its null-space term is None or the built-in posture (the caller checks the type).
    """
    if not jit_enabled() or not builtin_null_space:
        return None
    from ..laws.lsmc import LSMCLaw
    from ..laws.sliding import NRFTCLaw
    from ..robust_terms.base import RobustTerm
    from ..robust_terms.super_twisting import SuperTwistingTerm
    from ..surfaces.base import SlidingSurface

    law, fc = ctrl.law, ctrl.force_compensation
    if _defined_by(type(fc), "affine") is not _defined_by(type(fc), "value") or fc.affine() is None:
        return None
    ct = ctrl.terms
    rows = np.arange(6)[ct.rows]
    if isinstance(law, LSMCLaw):
        if _defined_by(type(law), "force") is not LSMCLaw or type(law.fr) is not SuperTwistingTerm:
            return None
        from .control import lsmc_axis, lsmc_step

        return CompiledStep(ctrl, lsmc_step, rows, lsmc=True) if law.AXIS is lsmc_axis else None
    if not isinstance(law, NRFTCLaw) or _defined_by(type(law), "acceleration") is not NRFTCLaw:
        return None
    surface, robust = law.surface, law.robust
    if _defined_by(type(surface), "evaluate_floats") is not SlidingSurface:
        return None
    if _defined_by(type(robust), "compute_floats") is not RobustTerm:
        return None
    if ct.with_cx or ct._square:
        return None
    from .control import ROBUST_AXES, SURFACE_AXES, control_step, nrftc_axis

    if surface.AXIS not in SURFACE_AXES or robust.AXIS not in ROBUST_AXES or law.AXIS is not nrftc_axis:
        return None
    return CompiledStep(ctrl, control_step, rows)
