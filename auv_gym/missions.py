"""Missions of the thesis (Chapters 9 and 10): duration, path, buoyancy, gains and initial errors.

A :class:`Mission` bundles what a run needs; :data:`MISSIONS` holds the thesis' four. New missions
are built the same way from segments, e.g.::

    from auv_gym.missions import Mission
    from auv_gym.references import SegmentPath, Translation, Rotation
    dive_and_turn = Mission("dive_turn", SegmentPath([Translation((0, 0, 1), 6.0), Rotation(2, np.pi / 2, 8.0)]))
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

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


# --------------------------------------------------------------------------- the initial state, compiled
# An autoreset restarts a few vehicles at nearly every step of an exploring agent's batch; numpy's calls
# in initial_state cost about 60 us whatever the number of vehicles. packed_initial_state computes the
# same state in one compiled call. Its bits must be numpy's, and numpy's 3-term dot products are not all
# the plain sum: einsum over a contiguous axis sums its SIMD lanes as (p0 + p2) + p1, matmul calls BLAS
# (OpenBLAS: fused multiply-adds), and both depend on the build and the CPU. So the kernel offers the
# candidate orders below, and which one each product uses is found once per process by comparing with
# initial_state on probe batches (compiled_state_orders); where no candidate matches, initial_state runs.

DOT_ORDERS = ("sequential", "paired", "fused")
"""The 3-term dot products the compiled initial state can compute, as numpy's loops do (each starts from
+0, as numpy's accumulators do): ``sequential`` (p0 + p1) + p2, ``paired`` (p0 + p2) + p1 (einsum's SIMD
lanes), ``fused`` fma(a2, b2, fma(a1, b1, p0)) (a BLAS kernel with fused multiply-adds)."""

# The products of state_from_errors, in the order of the kernel's ``orders`` argument.
_PRODUCTS = ("R_r x", "R_r Q", "Q^T nu_t", "Q^T Omega_r")


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c with one rounding (llvm.fma: the instruction, or libm's fma without one)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


@njit(cache=True, inline="always")
def _dot3(a0, a1, a2, b0, b1, b2, order):
    if order == 0:
        return 0.0 + ((a0 * b0 + a1 * b1) + a2 * b2)
    if order == 1:
        return 0.0 + ((a0 * b0 + a2 * b2) + a1 * b1)
    return _fma(a2, b2, _fma(a1, b1, a0 * b0 + 0.0))


@njit(cache=True, error_model="numpy")
def _initial_state_rows(E, ref, attitude_only, orders, out):
    """state_from_errors (and initial_state's attitude-only plant) for each row m: errors E[m] (18,: x,
    Q row-major, v, omega) about the packed reference ref[m] (24,), into out[m] (18,: b, R row-major,
    nu, Omega), each operation as numpy's, the dot products in ``orders`` (see _PRODUCTS)."""
    for m in range(out.shape[0]):
        e, r, o = E[m], ref[m], out[m]
        xm0, xm1, xm2 = (0.0, 0.0, 0.0) if attitude_only else (e[0], e[1], e[2])
        w0, w1, w2 = r[15], r[16], r[17]  # Omega_r
        nt0 = r[12] + (w1 * xm2 - w2 * xm1)  # nu_t = nu_r + Omega_r x x (so3.cross)
        nt1 = r[13] + (w2 * xm0 - w0 * xm2)
        nt2 = r[14] + (w0 * xm1 - w1 * xm0)
        for i in range(3):
            o[i] = r[i] + _dot3(r[3 + 3 * i], r[4 + 3 * i], r[5 + 3 * i], xm0, xm1, xm2, orders[0])
            for j in range(3):
                o[3 + 3 * i + j] = _dot3(r[3 + 3 * i], r[4 + 3 * i], r[5 + 3 * i], e[3 + j], e[6 + j], e[9 + j],
                                         orders[1])  # fmt: skip
            q0, q1, q2 = e[3 + i], e[6 + i], e[9 + i]  # row i of Q^T
            o[12 + i] = 0.0 if attitude_only else e[12 + i] + _dot3(q0, q1, q2, nt0, nt1, nt2, orders[2])
            o[15 + i] = e[15 + i] + _dot3(q0, q1, q2, w0, w1, w2, orders[3])


def _probe_batches():
    """(errors as rows (k, 18), reference rows (k, 24)) batches to compare the kernel with numpy on:
    random entries of several magnitudes, exact zeros and negative zeros (the signs of zeros must agree
    too), identity rotations."""
    rng = np.random.default_rng(2026)
    batches = []
    for k in (1, 2, 3, 7, 64, 257):
        E = rng.standard_normal((k, 18)) * 10.0 ** rng.integers(-3, 3, (k, 1))
        rows = rng.standard_normal((k, 24)) * 10.0 ** rng.integers(-3, 3, (k, 1))
        if k > 3:
            E[:3], rows[:3] = 0.0, 0.0  # zero errors about an identity reference at rest
            E[:3, 3:12] = rows[:3, 3:12] = np.eye(3).ravel()
            E[1, [0, 4, 12, 16]] = -0.0
            rows[2, [1, 5, 13, 15]] = -0.0
            E[3::5, rng.integers(0, 18)] = 0.0
        batches.append((E, rows))
    return batches


def _numpy_rows(E, rows, attitude_only) -> np.ndarray:
    """initial_state's state, packed (k, 18), for the errors E (k, 18) laid out as the batched reset's
    numpy path lays them (each error contiguous: InitialErrorSampler.draw)."""
    from .references import unpack

    k = rows.shape[0]
    errors = {"x": E[:, 0:3].copy(), "Q": E[:, 3:12].reshape(k, 3, 3).copy(), "v": E[:, 12:15].copy(),
              "omega": E[:, 15:18].copy()}  # fmt: skip
    plant = MISSIONS["attitude" if attitude_only else "heave"]
    s = initial_state(plant, errors, unpack(rows))
    return np.concatenate([s["b"], s["R"].reshape(k, 9), s["nu"], s["Omega"]], axis=1)


@functools.cache
def compiled_state_orders() -> tuple | None:
    """The dot-product orders (indices into :data:`DOT_ORDERS`, one per product of state_from_errors)
    with which the compiled initial state is this process's :func:`initial_state` bit for bit on every
    probe batch (both plants), found once per process; None if some product matches no candidate."""
    batches = _probe_batches()
    expected = {(a, j): _numpy_rows(*batch, a) for a in (False, True) for j, batch in enumerate(batches)}
    columns = (slice(0, 3), slice(3, 12), slice(12, 15), slice(15, 18))  # what each product writes
    chosen = []
    for p, cols in enumerate(columns):
        for candidate in range(len(DOT_ORDERS)):
            orders = np.zeros(len(_PRODUCTS), dtype=np.int64)
            orders[p] = candidate
            if all(_kernel_rows(*batch, False, orders)[:, cols].tobytes() == expected[(False, j)][:, cols].tobytes()
                   for j, batch in enumerate(batches)):  # fmt: skip
                chosen.append(candidate)
                break
        else:
            return None
    orders = np.array(chosen, dtype=np.int64)
    for (attitude_only, j), rows in expected.items():
        if _kernel_rows(*batches[j], attitude_only, orders).tobytes() != rows.tobytes():
            return None
    return tuple(chosen)


def _kernel_rows(E, rows, attitude_only, orders) -> np.ndarray:
    out = np.empty((rows.shape[0], 18))
    _initial_state_rows(E, rows, attitude_only, orders, out)
    return out


def packed_initial_state(errors: np.ndarray, ref_rows: np.ndarray, attitude_only: bool) -> np.ndarray | None:
    """:func:`initial_state` for batched errors as rows ``errors`` (k, 18: x, Q row-major, v, omega, as
    ``InitialErrorSampler.draw_rows`` gives them) about the packed reference rows ``ref_rows`` (k, 24),
    packed (k, 18) as ``Simulator.get_state``, in one compiled call: bit for bit initial_state's (see
    :func:`compiled_state_orders`); None where this process's numpy computes some product in none of the
    kernel's orders (call initial_state then)."""
    orders = _orders_array()
    if orders is None:
        return None
    return _kernel_rows(errors, ref_rows, attitude_only, orders)


@functools.cache
def _orders_array() -> np.ndarray | None:
    orders = compiled_state_orders()
    return None if orders is None else np.array(orders, dtype=np.int64)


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
            raise ValueError(
                f"initial_error must be 'random', 'global', 'thesis' or a dict of x, Q, v, omega; got {value!r}"
            )
        value = mission.thesis_errors
    if isinstance(value, InitialErrors):
        value = value.as_dict()
    if not isinstance(value, dict):
        raise ValueError(
            "initial_error must be 'random', 'global', 'thesis' or a dict of x, Q, v, omega; got "
            f"{type(value).__name__}"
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
