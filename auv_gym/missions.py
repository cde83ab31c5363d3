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
from .validation import positive_number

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
        object.__setattr__(self, "duration", positive_number(duration, "duration", "s"))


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


def initial_state(mission: Mission, errors: dict, ref: dict | None = None) -> dict:
    """The state at t = 0 with tracking errors ``errors`` (dict of x, Q, v, omega; missing ones zero,
    any of them batched over a leading axis), batched (N, ...). On the attitude-only plant x and v are
    ignored and nu is zero (translation is locked). ``ref``: the reference at t = 0, batched (N, ...)
    (default: the mission's; per-vehicle references pass each vehicle's)."""
    Q = np.asarray(errors.get("Q", np.eye(3)), dtype=np.float64)
    n = Q.shape[0] if Q.ndim == 3 else 1
    part = lambda k: np.broadcast_to(np.asarray(errors.get(k, np.zeros(3)), dtype=np.float64), (n, 3))  # noqa: E731
    x, v = (np.zeros((n, 3)), np.zeros((n, 3))) if mission.attitude_only else (part("x"), part("v"))
    ref = mission.reference(np.zeros(n)) if ref is None else ref
    state = state_from_errors(ref, x, np.broadcast_to(Q, (n, 3, 3)), v, part("omega"))
    if mission.attitude_only:
        state["nu"] = np.zeros((n, 3))
    return state


INITIAL_ERROR_LIMITS = {"x": 5.0, "v": 5.0, "omega": 10.0}
"""The largest initial tracking errors the model accepts (m, m/s, rad/s, Euclidean norms): the envs
terminate an episode at a 5 m position error or a 10 rad/s angular velocity error, so a start beyond
these is not an episode; the velocity limit is six times ODIN's top speed at full thrust."""


def parse_initial_errors(value, mission: Mission, batched: bool = False) -> dict:
    """The one parser of initial tracking errors: ``"thesis"`` (the mission's own), an
    :class:`InitialErrors`, or a dict with any of ``x`` (3,), ``Q`` (3, 3), ``v`` (3,), ``omega`` (3,)
    (missing ones zero / I; with ``batched``, each may also carry a leading batch axis).

    Returns a dict of float64 arrays x, Q, v, omega. Raises ``ValueError`` naming the key for an
    unknown key, a wrong shape or type, a non-finite entry, a Q that is not a rotation, an error
    beyond :data:`INITIAL_ERROR_LIMITS`, or a non-zero x or v on the attitude-only plant.
    """
    if isinstance(value, str):
        if value != "thesis":
            raise ValueError(f"initial_error must be 'random', 'thesis' or a dict of x, Q, v, omega; got {value!r}")
        value = mission.thesis_errors
    if isinstance(value, InitialErrors):
        value = value.as_dict()
    if not isinstance(value, dict):
        raise ValueError(
            f"initial_error must be 'random', 'thesis' or a dict of x, Q, v, omega; got {type(value).__name__}"
        )
    allowed = ("x", "Q", "v", "omega")
    unknown = sorted(set(value) - set(allowed), key=str)
    if unknown:
        raise ValueError(f"initial_error: unknown keys {unknown}; allowed {list(allowed)}")
    out = {"x": np.zeros(3), "Q": np.eye(3), "v": np.zeros(3), "omega": np.zeros(3)}
    for key in allowed:
        if key not in value:
            continue
        a = np.asarray(value[key])
        shape = (3, 3) if key == "Q" else (3,)
        ok_shape = a.shape == shape or (batched and a.ndim == len(shape) + 1 and a.shape[1:] == shape)
        if a.dtype.kind not in "iuf" or not ok_shape or not np.all(np.isfinite(a)):
            raise ValueError(f"initial_error[{key!r}] must be a finite real array of shape {shape}, got {value[key]!r}")
        out[key] = a.astype(np.float64)
    Q = out["Q"]
    if np.max(so3.orthogonality_error(Q.reshape(-1, 3, 3))) > 1e-9 or np.any(np.linalg.det(Q) < 0):
        raise ValueError("initial_error['Q'] must be a rotation matrix (use auv_gym.so3.project)")
    for key, limit in INITIAL_ERROR_LIMITS.items():
        with np.errstate(over="ignore"):  # an absurd entry (1e300) overflows to inf: still rejected
            norm = np.linalg.norm(out[key], axis=-1).max()
        if norm > limit:
            raise ValueError(f"initial_error[{key!r}] must have norm <= {limit:g}, got {norm:.3g}")
    if mission.attitude_only and (np.any(out["x"] != 0) or np.any(out["v"] != 0)):
        raise ValueError("initial_error: x and v must be zero for the attitude mission (translation is locked)")
    return out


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
