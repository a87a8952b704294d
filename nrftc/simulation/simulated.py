"""The simulated arm behind the robot port: :class:`SimulatedRobot`.

A plant backend (:mod:`nrftc.simulation.engines`: the true state and the physics), the plant's signal path
(:class:`~nrftc.simulation.plant.path.SignalPath`: sensing in, actuation out) and the substeps of one control
period, with the shape of a real robot (:class:`~nrftc.simulation.port.RobotInterface`): :meth:`connect` gives the
first state, :meth:`write` commands a torque for the period, :meth:`read` advances the plant by that period and
gives the next state. It owns simulated time (``t = k control_dt``): unpaced in :func:`nrftc.simulation.simulate`,
paced at the wall clock by ``nrftc hw run --backend sim``.

It writes the plant's side of each log row into the :class:`~nrftc.simulation.recorder.Recorder` it is given (the
true state, what the controller saw, the torque the arm got), as a robot's own log would; the state it returns is
what the controller sees, with the truth beside it (:attr:`~nrftc.simulation.port.State.truth`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.exceptions import SimulationError
from .engines.base import contact_recorder
from .port import STATUS_OK, State

__all__ = ["Diverged", "SimulatedRobot"]


class Diverged(SimulationError):
    """The simulated state left the divergence bound ``v_max`` (or is not finite): the run stops there."""


class SimulatedRobot:
    """A plant backend, its signal path and the control period's substeps behind the robot port.

    Args:
        plant: the :class:`~nrftc.simulation.arm.Plant` (its human force; the model's sizes).
        backend: a :class:`~nrftc.simulation.engines.base.PlantBackend` made for ``plant``.
        signals: the run's :class:`~nrftc.simulation.plant.path.SignalPath`.
        settings: the :class:`~nrftc.simulation.arm.SimSettings` (dt, control_dt, v_max).
        rec: the :class:`~nrftc.simulation.recorder.Recorder` whose rows it fills (the plant's side).
        q0: the start configuration (nq,); v0: the start velocity (nv,).
        name: the controller's name (for the divergence message); bar: a progress bar (``update(1)``) or None.

    Attributes:
        period: ``control_dt`` [s]; owns_clock: False (the host paces it, or nobody: simulated time);
        nq, nv: the plant's sizes; n: the most rows (control steps) it can give.
    """

    owns_clock = False

    def __init__(self, plant: Any, backend: Any, signals: Any, settings: Any, rec: Any, q0: np.ndarray,
                 v0: np.ndarray, name: str = "", bar: Any = None):  # fmt: skip
        self.plant, self.backend, self.signals, self.settings, self.rec = plant, backend, signals, settings, rec
        self.q0, self.v0 = q0, v0
        self.name, self.bar = name, bar
        self.period = settings.control_dt
        # per-step constants, computed once: the substeps of a period, the plant step, the divergence bound
        self._sub, self._dt, self._v_max = settings.substeps, settings.dt, settings.v_max
        self._v_max2 = self._v_max * self._v_max
        self.nq, self.nv = plant.model.nq, plant.model.nv
        self.n = rec.n
        self._k = 0
        self._no_f = np.zeros(0)
        self._zero_tau = np.zeros(self.nv)
        self._contacts = contact_recorder(backend)  # an engine with contacts logs them per row
        self._steps = 0
        self._written = -1  # the row whose command is logged
        self._hold = self._zero_tau  # the torque the plant holds until the next read

    def connect(self) -> State:
        """Reset the signal path and the backend at (q0, v0), t = 0; the first state (row 0)."""
        buf = self.rec.buf
        buf["q"][0], buf["v"][0] = self.q0, self.v0
        self.signals.reset(self.q0, self.v0, self.settings.control_dt)
        self.backend.reset(self.q0, self.v0, 0.0)
        self._k, self._written = 0, -1
        return self._state(0)

    def _state(self, k: int) -> State:
        """Row k: the true state (already in the buffers), the human force there, and what the controller sees."""
        buf = self.rec.buf
        t = buf["t"][k] = k * self.period  # equal to np.arange(n) * control_dt, bit for bit
        q, v = buf["q"][k], buf["v"][k]
        f = self.plant.force(t, q, v)
        qc, vc, fc = q, v, f
        if self.signals.senses:  # the controller sees the measurement
            qc, vc, fc = self.signals.measure(q, v, f)
            buf["q_meas"][k], buf["v_meas"][k] = qc, vc
            if fc is not None:
                buf["f_meas"][k] = fc
        applied = buf["tau"][k - 1] if k else self._zero_tau  # the torque the arm got over the period before
        return State(t, qc, vc, applied, STATUS_OK, k, self._no_f if fc is None else fc, truth=(q, v, f))

    def write(self, tau: np.ndarray) -> None:
        """Command tau (nv,) [N m] for row k: the signal path turns it into the torque the arm gets (row k's).

        A second command in the same period, or one after the last row (a safe stop after the run), moves the
        plant but leaves the log as the run wrote it.
        """
        k, buf, signals = self._k, self.rec.buf, self.signals
        if k == self._written or k >= self.n:
            self._hold = np.array(signals.command(tau)[0], dtype=float)
            return
        self._written = k
        if signals.actuates or signals.clamps:
            buf["tau_cmd"][k] = tau
            tau, buf["saturated"][k] = signals.command(tau)
            if signals.actuates:
                buf["tau_applied"][k] = tau
        buf["tau"][k] = tau
        self._hold = buf["tau"][k]
        if k == self.n - 1 and self._contacts is not None:
            self._contacts(buf, k, True)

    def read(self) -> State:
        """Advance the plant one control period under row k's torque (zero-order hold); the state of row k + 1.

        Raises:
            Diverged: the new state is not finite or exceeds ``v_max`` (row k + 1 is not counted).
        """
        k, buf, backend = self._k, self.rec.buf, self.backend
        dt, t, sub = self._dt, k * self.period, self._sub
        logged = k + 1 < self.n
        backend.apply(self._hold)  # the row: the controller may overwrite its own array at the next call
        advance, contacts = backend.advance, self._contacts if logged else None
        for j in range(sub):
            vv = advance(dt, t + j * dt)
            if j == 0 and contacts is not None:  # the step's first stage was at row k's state
                contacts(buf, k)
        q, v = backend.state()
        self._steps += sub
        self._k = k + 1
        if not logged:  # after the run (a safe stop): the plant moves, the log is complete
            q, v = np.array(q), np.array(v)
            return State((k + 1) * self.period, q, v, self._hold, STATUS_OK, k + 1, self._no_f, truth=(q, v, None))
        buf["q"][k + 1], buf["v"][k + 1] = q, v
        if self.bar is not None:
            self.bar.update(1)
        v_max = self._v_max
        # cheap test first: |v|_2 <= v_max implies max |v_i| <= v_max (and a NaN fails it)
        if not (vv <= self._v_max2):
            vmax = float(np.abs(v).max())
            finite = math.isfinite(vmax) and bool(np.all(np.isfinite(q)))
            if not finite or vmax > v_max:
                what = "non-finite state" if not finite else f"|v| = {vmax:.3g} rad/s exceeds v_max = {v_max:g}"
                raise Diverged(self.name, t + self.period, what)
        return self._state(k + 1)

    def stop(self) -> None:
        """Nothing to release: the plant stays where it is."""

    def stats(self) -> dict[str, int]:
        """``{"plant_steps": N}``: the plant steps integrated."""
        return {"plant_steps": self._steps}
