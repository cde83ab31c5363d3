"""Missions of the thesis (Chapters 9 and 10): duration, path, buoyancy, gains and initial errors.

A :class:`Mission` bundles what a run needs; :data:`MISSIONS` holds the thesis' four. New missions
are built the same way from segments, e.g.::

    from auv_gym.missions import Mission
    from auv_gym.references import SegmentPath, Translation, Rotation
    dive_and_turn = Mission("dive_turn", SegmentPath([Translation((0, 0, 1), 6.0), Rotation(2, np.pi / 2, 8.0)]))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import so3
from .params import ODIN, VehicleParams
from .references import EulerLinearAttitude, Reference, Rotation, SegmentPath, Translation

# Thesis initial attitude error, printed to 4 digits: projected onto SO(3) (nearest rotation).
THESIS_Q0 = so3.project(np.array([[0.9567, -0.2863, 0.0524], [0.1063, 0.5115, 0.8527], [-0.2709, -0.8102, 0.5198]]))


@dataclass(frozen=True)
class InitialErrors:
    """Tracking errors at t = 0 (Section 5.1): x (m), Q (rotation), v (m/s), omega (rad/s)."""

    x: tuple = (0.0, 0.0, 0.0)
    Q: np.ndarray = field(default_factory=lambda: np.eye(3))
    v: tuple = (0.0, 0.0, 0.0)
    omega: tuple = (0.0, 0.0, 0.0)

    def as_dict(self) -> dict:
        return {"x": self.x, "Q": self.Q, "v": self.v, "omega": self.omega}


@dataclass(frozen=True)
class Mission:
    """A tracking mission.

    Attributes:
        name: short identifier.
        reference: the reference trajectory.
        duration: seconds (default: the reference's own duration).
        params: the vehicle (e.g. ODIN with the mission's buoyancy).
        attitude_only: the Chapter 4 plant (translation locked, no drag).
        gains: name of the thesis gain preset for the geometric controller (see ``baselines``).
        thesis_errors: the thesis' initial tracking errors for this mission.
    """

    name: str
    reference: Reference
    duration: float | None = None
    params: VehicleParams = ODIN
    attitude_only: bool = False
    gains: str = "surge"
    thesis_errors: InitialErrors = field(default_factory=InitialErrors)

    def __post_init__(self):
        if not isinstance(self.reference, Reference):
            raise ValueError(f"reference must be a Reference, got {self.reference!r}")
        duration = self.reference.duration if self.duration is None else self.duration
        if not (np.isscalar(duration) and np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be a finite number of seconds > 0, got {duration!r}")
        object.__setattr__(self, "duration", float(duration))


_SE3_ERRORS = InitialErrors(x=(0.07, 0.08, 0.09), Q=THESIS_Q0, v=(0.03, 0.04, 0.045), omega=(0.252, -0.189, 0.147))

MISSIONS: dict[str, Mission] = {
    "attitude": Mission(
        "attitude",
        EulerLinearAttitude(),
        attitude_only=True,
        gains="attitude",
        thesis_errors=InitialErrors(Q=THESIS_Q0, omega=(0.0252, -0.0189, 0.0147)),
    ),
    "heave": Mission("heave", SegmentPath([Translation((0, 0, 2.5), 8.0)]), gains="heave", thesis_errors=_SE3_ERRORS),
    "surge": Mission("surge", SegmentPath([Translation((5, 0, 0), 30.0)]), gains="surge", thesis_errors=_SE3_ERRORS),
    "survey": Mission(
        "survey",
        SegmentPath([Rotation(1, np.radians(-20.0), 5.0), Translation((5, 0, 0), 30.0), Translation((0, 2, 0), 12.0)]),
        params=ODIN.replace(buoyancy=ODIN.weight + 0.82),
        gains="survey",
        thesis_errors=_SE3_ERRORS,
    ),
}
"""The thesis' missions: ``attitude`` (9.1), ``heave`` (Mission 1), ``surge`` (2), ``survey`` (3)."""


def get_mission(name: str | Mission) -> Mission:
    """A mission by name (or the mission itself); ``ValueError`` listing the names otherwise."""
    if isinstance(name, Mission):
        return name
    try:
        return MISSIONS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown mission {name!r}; choose one of {sorted(MISSIONS)}") from None


def state_from_errors(ref: dict, x, Q, v, omega) -> dict:
    """The vehicle state with tracking errors (x, Q, v, omega) about the reference ``ref``.

    Inverts Section 5.1: R = R_r Q, b = b_r + R_r x, nu = v + Q^T (nu_r + Omega_r x x),
    Omega = omega + Q^T Omega_r. Works batched (leading axis) or not.
    """
    x, Q, v, omega = (np.asarray(a, dtype=np.float64) for a in (x, Q, v, omega))
    Rr = ref["R"]
    QT = np.swapaxes(Q, -1, -2)
    nu_t = ref["nu"] + so3.cross(ref["Omega"], x)
    return {
        "b": ref["b"] + np.einsum("...ij,...j->...i", Rr, x),
        "R": Rr @ Q,
        "nu": v + np.einsum("...ij,...j->...i", QT, nu_t),
        "Omega": omega + np.einsum("...ij,...j->...i", QT, ref["Omega"]),
    }


def initial_state(mission: Mission, errors: dict) -> dict:
    """The state at t = 0 with tracking errors ``errors`` (dict of x, Q, v, omega; missing ones zero,
    any of them batched over a leading axis), batched (N, ...). On the attitude-only plant x and v are
    ignored and nu is zero (translation is locked)."""
    Q = np.asarray(errors.get("Q", np.eye(3)), dtype=np.float64)
    n = Q.shape[0] if Q.ndim == 3 else 1
    part = lambda k: np.broadcast_to(np.asarray(errors.get(k, np.zeros(3)), dtype=np.float64), (n, 3))  # noqa: E731
    x, v = (np.zeros((n, 3)), np.zeros((n, 3))) if mission.attitude_only else (part("x"), part("v"))
    state = state_from_errors(mission.reference(np.zeros(n)), x, np.broadcast_to(Q, (n, 3, 3)), v, part("omega"))
    if mission.attitude_only:
        state["nu"] = np.zeros((n, 3))
    return state


def tracking_errors(state: dict, ref: dict) -> dict:
    """Tracking errors of Section 5.1 (batched or not): x, Q, v, omega, and nu_t = nu_r + Omega_r x x.

    x = R_r^T (b - b_r), Q = R_r^T R, v = nu - Q^T nu_t, omega = Omega - Q^T Omega_r.
    """
    RrT = np.swapaxes(ref["R"], -1, -2)
    x = np.einsum("...ij,...j->...i", RrT, state["b"] - ref["b"])
    Q = RrT @ state["R"]
    QT = np.swapaxes(Q, -1, -2)
    nu_t = ref["nu"] + so3.cross(ref["Omega"], x)
    return {
        "x": x,
        "Q": Q,
        "v": state["nu"] - np.einsum("...ij,...j->...i", QT, nu_t),
        "omega": state["Omega"] - np.einsum("...ij,...j->...i", QT, ref["Omega"]),
        "nu_t": nu_t,
    }
