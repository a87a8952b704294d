r"""The plant-backend seam: what a physics engine must do for nrftc's loop.

A run's loop (:func:`nrftc.simulation.loop.simulate`) talks to the arm through two objects:

* the **realistic-plant effects** (:mod:`nrftc.simulation.plant`: sensing, delays, actuator, friction, payload,
  pushes), which are engine-independent signal paths and joint torques; and
* a **plant backend** (:class:`PlantBackend`): the thing that holds the true state ``(q, v)`` and moves
  it forward in time under a held joint torque.

A backend is made per run by an :class:`Engine`, the plug-in chosen by ``plant.engine`` in a config
(``pinocchio``, the default, is :class:`nrftc.simulation.engines.pinocchio.PinocchioEngine`). An engine is built
once per experiment from its parameters and a context (:class:`EngineContext`); its
:meth:`Engine.backend` makes a fresh backend for each controller's run.

The dynamics a backend integrates is eq. (1) of the paper,

    ``D(q) qddot + C(q, qdot) qdot + G(q) = tau + tau_d - J^T Kf f(t)``,

where ``tau`` is the torque given to :meth:`PlantBackend.apply` (zero-order hold) and
``tau_d - J^T Kf f`` plus the plant's own joint torques (friction, pushes) is
:meth:`nrftc.simulation.arm.Plant.external_torque` at the backend's current stage state: a backend calls it
wherever its integrator evaluates the dynamics (every RK4 stage), or documents that it holds it over
a step. The configuration and velocity are in the order of the controller's (reduced) Pinocchio model:
a backend whose engine orders joints differently maps them. A backend with contacts also offers
``record_contacts`` (:func:`contact_recorder`), which fills the log's contact columns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from ...core.plugin import Plugin

if TYPE_CHECKING:
    from ..arm import Plant, SimSettings


@runtime_checkable
class PlantBackend(Protocol):
    """One run's physics: the true state of the arm and its motion under a held torque.

    Attributes:
        nq: configuration size; nv: velocity size (those of the controller's model).
        t: the backend's time [s] (0 after :meth:`reset` unless given).
    """

    nq: int
    nv: int
    t: float

    def reset(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None:
        """Set the state to (q (nq,), v (nv,) [rad/s, m/s]) at time t [s]; the held torque becomes zero."""
        ...

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The current ``(q (nq,), v (nv,))``: read-only views, valid until the next :meth:`advance`."""
        ...

    def apply(self, tau: np.ndarray) -> None:
        """Hold the joint torque tau (nv,) [N m] from now on (zero-order hold) until the next call."""
        ...

    def advance(self, dt: float, t: float | None = None) -> float:
        """Integrate the dynamics by dt [s] under the held torque, from time ``t``; :attr:`t` becomes ``t + dt``.

        ``t`` is the step's start time [s] when the caller knows it exactly (a loop on a control grid passes
        ``k control_dt + j dt``, so time-dependent terms see the grid's bits); None: the backend's :attr:`t`.

        Returns:
            ``v.v`` [rad^2/s^2] of the new state, or NaN when the new state is not finite (the loop's cheap
            divergence test).
        """
        ...


ContactRecorder = Callable[..., None]
"""``record(buf, k, now=False)``: an engine's contacts written into row k of the log buffers ``buf`` (the log's
``contact_force`` (3,) [N], ``contacts`` and ``contact_depth`` [m] columns); ``now``: from the backend's current
state (the last row), else from the state at the start of the step that just began."""


def contact_recorder(backend: PlantBackend) -> ContactRecorder | None:
    """The backend's contact recorder, or None: the seam's one optional part.

    A backend whose engine has contacts (MuJoCo with a scene) offers ``record_contacts``, a
    :data:`ContactRecorder` (or None when its model has no contacts); the simulated robot calls it at every
    logged row. Every other backend leaves the log's contact columns zero and needs nothing.
    """
    record = getattr(backend, "record_contacts", None)
    return record if callable(record) else None


@dataclass
class EngineContext:
    """What an engine may need to build its backends.

    Attributes:
        model: the plant's ``pin.Model`` (reduced to the controlled chain, payload applied).
        frame: the end-effector frame name; m: the task dimension.
        dt: the plant step [s]; control_dt: the control period [s]; integrator: ``sim.integrator``.
        robot: the :class:`~nrftc.model.robot.Robot` the controller uses (its ``loaded`` description: file,
            chain, locked joints and their positions), or None for a bare model.
        scene: the config's ``scene`` section (a mapping) or None.
        extra: anything else a caller passes (``nq``, ``nv``, ``seed``, ...).
    """

    model: Any
    frame: str
    m: int
    dt: float
    control_dt: float
    integrator: str = "rk4"
    robot: Any = None
    scene: Mapping[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class Engine(Plugin):
    """Base of the ``plant.engine`` plug-ins: built once per experiment, makes one backend per run.

    Class attributes:
        name: the registry name (for messages and the log).

    Args:
        params: the engine's parameters (without ``type``); path: their key path (``plant.engine``);
        context: an :class:`EngineContext` (or a mapping with its fields).
    """

    param_attributes = True
    name: ClassVar[str] = ""

    def __init__(self, params: Mapping[str, Any] | None = None, path: str = "plant.engine", context: Any = None):
        self.context = context
        self._configure(params, path, {} if context is None else _as_mapping(context))

    def backend(self, plant: Plant, settings: SimSettings) -> PlantBackend:  # pragma: no cover - abstract
        """A fresh backend for one run of ``plant`` (its model, human force, disturbance and joint torques)."""
        raise NotImplementedError


def _as_mapping(context: Any) -> Mapping[str, Any]:
    """An :class:`EngineContext` as the mapping :meth:`Plugin.resolve` takes (its fields, then ``extra``)."""
    if isinstance(context, Mapping):
        return context
    out = {k: getattr(context, k) for k in ("model", "frame", "m", "dt", "control_dt", "integrator", "robot", "scene")}
    out.update(context.extra)
    return out


__all__ = ["ContactRecorder", "Engine", "EngineContext", "PlantBackend", "contact_recorder"]
