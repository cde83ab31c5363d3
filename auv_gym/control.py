"""The almost-global geometric tracking laws of the thesis, as functions of (state, reference).

``geometric_control`` is the SE(3) law (5.7)-(5.8) and, with ``attitude_only=True``, the SO(3) law
(4.8). Everything is in physical units (N, Nm) and batched over a leading axis.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import so3
from .missions import tracking_errors
from .validation import positive_number, spd_matrix


@dataclass(frozen=True)
class GeometricGains:
    """Gains of the geometric controller.

    Attributes:
        L_nu: translational damping (3x3 or diagonal), positive definite; unused by the SO(3) law.
        L_Omega: angular damping, positive definite.
        N: position stiffness, positive definite; unused by the SO(3) law.
        K: (k1, k2, k3) of K = diag(k1, k2, k3), with 0 < k1 < k2 < k3 so that
            Phi(tr(K - KQ)) is a Morse function with its only minimum at Q = I.
        phi_slope: Phi(x) = phi_slope * x (the thesis uses 7), > 0.
    """

    L_Omega: tuple
    K: tuple
    L_nu: tuple = (1.0, 1.0, 1.0)
    N: tuple = (1.0, 1.0, 1.0)
    phi_slope: float = 7.0

    def __post_init__(self):
        for name in ("L_nu", "L_Omega", "N"):
            object.__setattr__(self, name, spd_matrix(getattr(self, name), name))
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape == (3, 3):
            if np.any(K != np.diag(np.diag(K))):
                raise ValueError(f"K must be diagonal, got {K.tolist()}")
            K = np.diag(K)
        if K.shape != (3,) or not np.all(np.isfinite(K)):
            raise ValueError(f"K must be 3 numbers (k1, k2, k3), got {self.K!r}")
        if not (0 < K[0] < K[1] < K[2]):
            raise ValueError(f"K must satisfy 0 < k1 < k2 < k3 (Phi(tr(K - KQ)) must be a Morse function), got {K}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "phi_slope", positive_number(self.phi_slope, "phi_slope"))

    @classmethod
    def thesis(cls, mission: str) -> GeometricGains:
        """The thesis' gains for ``attitude`` (9.1.1), ``heave`` (Mission 1), ``surge``/``survey`` (2, 3)."""
        try:
            return THESIS_GAINS[mission]
        except KeyError:
            raise ValueError(f"no thesis gains for {mission!r}; choose one of {sorted(THESIS_GAINS)}") from None

    def to_dict(self) -> dict:
        """Plain-list form (for JSON/YAML)."""
        return {
            "L_nu": self.L_nu.tolist(),
            "L_Omega": self.L_Omega.tolist(),
            "N": self.N.tolist(),
            "K": self.K.tolist(),
            "phi_slope": float(self.phi_slope),
        }


_MISSIONS_2_3 = dict(
    L_nu=0.5 * np.array([10.0, 10, 10]),
    L_Omega=5 * np.array([4.4, 5.5, 6.6]),
    N=0.5 * np.array([12.0, 12, 12]),
    K=1.2 * np.array([1.0, 2, 3]),
)
THESIS_GAINS = {
    "attitude": GeometricGains(L_Omega=(3.3, 1.4, 2.1), K=2.1 * np.array([1.0, 2, 3])),
    "heave": GeometricGains(
        L_nu=4 * np.array([20.0, 30, 40]),
        L_Omega=5 * np.array([4.4, 5.5, 6.6]),
        N=8 * np.array([22.0, 26, 50]),
        K=1.2 * np.array([1.0, 2, 3]),
    ),
    "surge": GeometricGains(**_MISSIONS_2_3),
    "survey": GeometricGains(**_MISSIONS_2_3),
}


def _mv(A, x):
    """A @ x over a leading batch axis of x."""
    return x @ A.T


def _bmv(A, x):
    """Batched A[n] @ x[n]."""
    return np.einsum("...ij,...j->...i", A, x)


def attitude_potential_gradient(Q, K) -> np.ndarray:
    """S(Q) = sum_i k_i e_i x (Q^T e_i) (batched), expanded: Q^T e_i is row i of Q."""
    return np.stack(
        [
            K[1] * Q[..., 1, 2] - K[2] * Q[..., 2, 1],
            K[2] * Q[..., 2, 0] - K[0] * Q[..., 0, 2],
            K[0] * Q[..., 0, 1] - K[1] * Q[..., 1, 0],
        ],
        axis=-1,
    )


def geometric_control(state: dict, ref: dict, params, gains: GeometricGains, attitude_only: bool = False):
    """Force and torque (body frame, N and Nm) of the geometric tracking law.

    Args:
        state: dict b, R, nu, Omega (batched, leading axis).
        ref: reference dict b, R, nu, Omega, dnu, dOmega at the same time (batched alike).
        params (VehicleParams): the nominal :class:`~auv_gym.VehicleParams` the law is designed on.
        gains: :class:`GeometricGains`.
        attitude_only: the SO(3) law (4.8) for the attitude-only plant (force returned as zero).

    See :func:`geometric_control_from_errors` for the law itself.
    """
    err = tracking_errors(state, ref)
    return geometric_control_from_errors(
        err["x"], err["Q"], err["v"], err["omega"], state["R"][..., 2, :],
        ref["nu"], ref["Omega"], ref["dnu"], ref["dOmega"], params, gains, attitude_only,
    )  # fmt: skip


def geometric_control_from_errors(x, Q, v, omega, g, nu_r, Omega_r, dnu_r, dOmega_r, params, gains, attitude_only):
    """The geometric law on tracking errors and reference rates, all batched arrays.

    x, Q, v, omega: tracking errors (Section 5.1); g = R^T e3 (gravity direction in the body frame);
    nu_r, Omega_r, dnu_r, dOmega_r: reference body velocities and their rates. This is everything the
    law needs, which is why the environments' observations hold exactly these.

    SE(3), (5.7)-(5.8), with nu_t = nu_r + Omega_r x x and nu_t' = nu_r' + Omega_r' x x + Omega_r x (Q v):

        phi = -L_nu v + M Q^T nu_t' + (Q^T Omega_r) x (M nu) - D_nu(nu) nu - (W - B) R^T e3 - Q^T N x
        tau = -L_Omega omega + J Q^T Omega_r' + (Q^T Omega_r) x (J Q^T Omega_r) + (Q^T nu_t) x (M Q^T nu_t)
              - D_Omega(Omega) Omega + B r_CB x (R^T e3) + Phi'(tr(K - KQ)) S(Q)

    with nu = v + Q^T nu_t and Omega = omega + Q^T Omega_r. SO(3), (4.8): the tau line without the nu
    terms and drag.
    """
    QT = np.swapaxes(Q, -1, -2)
    M, J = params.M, params.J
    QtOr = _bmv(QT, Omega_r)
    torque = (
        -_mv(gains.L_Omega, omega)
        + _mv(J, _bmv(QT, dOmega_r))
        + so3.cross(QtOr, _mv(J, QtOr))
        + so3.cross(params.r_cb_vector, params.buoyancy * g)
        + gains.phi_slope * attitude_potential_gradient(Q, gains.K)
    )
    if attitude_only:
        return np.zeros_like(torque), torque
    nu_t = nu_r + so3.cross(Omega_r, x)
    Qt_nu_t = _bmv(QT, nu_t)
    nu, Om = v + Qt_nu_t, omega + QtOr
    torque += so3.cross(Qt_nu_t, _mv(M, Qt_nu_t)) - params.D_Omega * np.abs(Om) * Om
    dnu_t = dnu_r + so3.cross(dOmega_r, x) + so3.cross(Omega_r, _bmv(Q, v))
    force = (
        -_mv(gains.L_nu, v)
        + _mv(M, _bmv(QT, dnu_t))
        + so3.cross(QtOr, _mv(M, nu))
        - params.D_nu * np.abs(nu) * nu
        - (params.weight - params.buoyancy) * g
        - _bmv(QT, _mv(gains.N, x))
    )
    return force, torque


def lyapunov(state: dict, ref: dict, params, gains: GeometricGains, attitude_only: bool = False) -> np.ndarray:
    """V = 1/2 v^T M v + 1/2 x^T N x + 1/2 omega^T J omega + Phi(tr(K - KQ)) (Theorem 6.2), batched.

    For the attitude-only plant the translational terms are absent.
    """
    err = tracking_errors(state, ref)
    Q, x, v, omega = err["Q"], err["x"], err["v"], err["omega"]
    KQ_trace = np.einsum("i,...ii->...", gains.K, Q)
    V = 0.5 * np.einsum("...i,...i->...", omega, _mv(params.J, omega)) + gains.phi_slope * (gains.K.sum() - KQ_trace)
    if not attitude_only:
        V = V + 0.5 * np.einsum("...i,...i->...", v, _mv(params.M, v))
        V = V + 0.5 * np.einsum("...i,...i->...", x, _mv(gains.N, x))
    return V


def attitude_error(state: dict, ref: dict) -> np.ndarray:
    """|log(R_r^T R)| in radians (batched)."""
    return so3.angle(np.swapaxes(ref["R"], -1, -2) @ state["R"])


TUNED_GAINS_FILE = Path(__file__).with_name("tuned_gains.json")

DEFAULT_VEHICLE = "odin"
"""The vehicle whose tuned gains are the table's top level (the first edition's keys, as published)."""

VEHICLE_TABLES = "vehicles"
"""The top-level key under which another vehicle's tuned gains ship: ``table["vehicles"][vehicle]`` has
the layout of the top level (one table per controller, ``procedure``, ``provenance``)."""


_TABLE_IN_USE: list[dict] = []
"""The tables :func:`using_tuned_table` put in force, innermost last (empty: the shipped file)."""


def tuned_table() -> dict:
    """The tuning results in force: the shipped ones (``auv_gym/tuned_gains.json``; empty if none), or the
    table of an enclosing :func:`using_tuned_table`. ODIN's tables at the top level, other vehicles' under
    :data:`VEHICLE_TABLES` (:func:`vehicle_table` picks one)."""
    if _TABLE_IN_USE:
        return _TABLE_IN_USE[-1]
    return json.loads(TUNED_GAINS_FILE.read_text()) if TUNED_GAINS_FILE.exists() else {}


@contextmanager
def using_tuned_table(table: dict | None):
    """Within the block, every reader of tuned gains (:func:`tuned_entry`, :func:`load_gains`,
    :func:`has_tuned_gains`, hence the tuned controllers and a residual agent's base law) reads ``table``
    (the layout of ``auv_gym/tuned_gains.json``) instead of the shipped file; None changes nothing. A sweep
    spec's ``tuned_gains`` key runs its jobs this way (the second edition's equal-budget gains)."""
    if table is None:
        yield
        return
    if not isinstance(table, dict):
        raise ValueError(f"a tuned-gains table is a mapping {{controller: {{key: entry}}}}, got {type(table).__name__}")
    _TABLE_IN_USE.append(table)
    try:
        yield
    finally:
        _TABLE_IN_USE.pop()


def vehicle_table(table: dict, vehicle: str = DEFAULT_VEHICLE) -> dict:
    """The part of a tuned-gains ``table`` (the layout of ``auv_gym/tuned_gains.json``) that holds
    ``vehicle``'s tables: the top level for ODIN, ``table["vehicles"][vehicle]`` (empty if absent) else.
    ``ValueError`` naming ``vehicle`` for a name that is no vehicle."""
    from .vehicles import get_vehicle

    name = get_vehicle(vehicle).name
    return table if name == DEFAULT_VEHICLE else table.get(VEHICLE_TABLES, {}).get(name, {})


def vehicle_of(flown) -> str:
    """The vehicle name of ``flown``: a core (anything with a ``vehicle`` attribute, e.g. a
    :class:`~auv_gym.envs.core.TrackingCore`), a mission name (ODIN's), or a
    :class:`~auv_gym.missions.Mission` (the vehicle whose published parameters it carries, as
    :func:`auv_gym.vehicles.fly` gives them; ODIN otherwise, the thesis' missions and their variants)."""
    from .missions import get_mission
    from .vehicles import VEHICLES

    vehicle = getattr(flown, "vehicle", None)
    if vehicle is not None:
        return vehicle.name
    params = get_mission(flown).params
    for v in VEHICLES.values():
        if not v.uses_mission_params and params == v.params:
            return v.name
    return DEFAULT_VEHICLE


TUNED_TABLES = ("geometric", "pid", "geometric-integral")
"""The controllers whose tuning results ship, each a table of ``auv_gym/tuned_gains.json``."""


def tuned_key(controller: str, mission) -> str:
    """The key of ``mission``'s entry in ``controller``'s table: the geometric law's entries belong to a
    gain set (``mission.gains``: missions sharing a gain set share its tuned gains), the others' to the
    mission (``mission.name``)."""
    from .missions import get_mission

    if controller not in TUNED_TABLES:
        raise ValueError(f"controller must be one of {list(TUNED_TABLES)}, got {controller!r}")
    mission = get_mission(mission)
    return mission.gains if controller == "geometric" else mission.name


def tuned_entry(controller: str, mission, vehicle: str | None = None) -> dict | None:
    """The shipped tuning result of ``controller`` (one of :data:`TUNED_TABLES`) for ``mission`` flown
    by ``vehicle``, or None if none ships. Its ``"gains"`` are the controller's keyword dict.

    ``mission``: a :class:`~auv_gym.missions.Mission`, its name, or a core (its ``mission`` and
    ``vehicle``). ``vehicle``: a vehicle name (default: :func:`vehicle_of` ``mission``, so a mission the
    BlueROV2 flies, a core's included, reads the BlueROV2's entries; ODIN's lookups are the first
    edition's, unchanged). The one place that knows which key each table uses (:func:`tuned_key`):
    :func:`load_gains` and :func:`has_tuned_gains`, which a residual agent's base law goes through, take
    the gain set directly. A vehicle without an entry gets None, never another vehicle's gains."""
    if vehicle is None:
        vehicle = vehicle_of(mission)
    if hasattr(mission, "vehicle"):  # a core: the mission it flies
        mission = mission.mission
    key = tuned_key(controller, mission)
    return vehicle_table(tuned_table(), vehicle).get(controller, {}).get(key)


def has_tuned_gains(mission_gains: str, vehicle: str = DEFAULT_VEHICLE) -> bool:
    """Whether tuned geometric gains ship for this gain set (on ``vehicle``: ODIN by default)."""
    return mission_gains in vehicle_table(tuned_table(), vehicle).get("geometric", {})


def load_gains(mission_gains: str, which: str = "tuned", vehicle: str = DEFAULT_VEHICLE) -> GeometricGains:
    """Gains by preset: ``"thesis"`` (the thesis' for the mission's gain set, whatever the vehicle) or
    ``"tuned"`` (this package's tuned gains for ``vehicle``, ODIN by default, ``auv_gym/tuned_gains.json``,
    written by ``auv-gym tune --out`` naming it)."""
    if which == "thesis":
        return GeometricGains.thesis(mission_gains)
    if which != "tuned":
        raise ValueError(f"gains must be 'thesis' or 'tuned', got {which!r}")
    table = vehicle_table(tuned_table(), vehicle)
    if mission_gains not in table.get("geometric", {}):
        where = "" if vehicle == DEFAULT_VEHICLE else f" --vehicle {vehicle}"
        raise ValueError(f"no tuned gains for {mission_gains!r} (vehicle {vehicle!r}) in {TUNED_GAINS_FILE}; run "
                         f"auv-gym tune{where} --out {TUNED_GAINS_FILE}")  # fmt: skip
    return GeometricGains(**table["geometric"][mission_gains]["gains"])
