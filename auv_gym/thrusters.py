"""Thrusters as data: a thruster set, its allocation matrix, thrust curves, lag, saturation, failure and an allocator.

A :class:`ThrusterSet` holds, per thruster, its position and unit direction in the body frame (origin
at C_G, as everywhere in the model: docs/model.md), its steady thrust curve forward and reverse, its
deadband, time constant and thrust limits. The functions below are pure and batched over a leading
axis of N vehicles (one vehicle is a batch of one); each has a numba twin (``*_kernel``) with the same
arithmetic for the compiled kernels. The model, the two vehicles' tables and their sources are in
docs/thrusters.md.

The chain from an action to the body wrench is::

    command u in [-1, 1]  --steady_thrust-->  target thrust  --advance_thrust (lag)-->  thrust
    thrust x health(t) (failures)  --wrench (B @ t)-->  body force and torque at C_G

and the allocator goes back from a wrench to commands: pseudo-inverse, saturation handled by uniform
scaling or by redistribution, then the inverse thrust curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .validation import choice, nonnegative_number, positive_number

# Layout of the packed per-thruster row (ThrusterSet.packed(), shape (n, T_SIZE)) the kernels read.
T_POS, T_DIR = 0, 3  # position (m) and unit direction, body frame
T_FWD, T_REV = 6, 8  # (linear, quadratic) thrust-curve coefficients (N), forward and reverse
T_DEADBAND, T_TAU = 10, 11  # deadband (command units), time constant (s)
T_MAX_FWD, T_MAX_REV = 12, 13  # thrust limits (N, both > 0: forward thrust <= max_fwd, reverse >= -max_rev)
T_SIZE = 14

UNIT_TOLERANCE = 1e-9  # |norm(direction) - 1| allowed: round-off of a unit vector written to 16 digits
SATURATION_MODES = ("scale", "redistribute")
SNAP = 1e-12  # relative distance below which a scaled thrust is put exactly on its bound (round-off of lambda t)


def _per_thruster(value, name: str, n: int, width: int | None) -> np.ndarray:
    """``value`` broadcast to n rows (a scalar or one row shared by all, or one per thruster), finite."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"ThrusterSet.{name} must be real numbers, got {value!r}") from None
    shape = (n,) if width is None else (n, width)
    shared = () if width is None else (width,)
    if a.shape == shared:
        a = np.broadcast_to(a, shape).copy()
    if a.shape != shape:
        kind = "a number" if width is None else f"{width} numbers"
        raise ValueError(f"ThrusterSet.{name} must be {kind} (shared) or one per thruster, shape {shape}; "
                         f"got shape {a.shape}")  # fmt: skip
    if not np.all(np.isfinite(a)):
        raise ValueError(f"ThrusterSet.{name} must be finite, got {a.tolist()}")
    return a


def _as_tuple(a: np.ndarray) -> tuple:
    return tuple(a.tolist()) if a.ndim == 1 else tuple(tuple(row) for row in a.tolist())


@dataclass(frozen=True)
class ThrusterSet:
    """A vehicle's thrusters, one entry per thruster (SI units, body frame with its origin at C_G).

    The steady thrust of thruster i at command u is, with s = (|u| - d_i) / (1 - d_i) beyond the
    deadband d_i and 0 inside it,

        T_i(u) = min(a s + b s^2, max_forward_i)      for u > d_i, (a, b) = forward_curve[i]
        T_i(u) = -min(a s + b s^2, max_reverse_i)     for u < -d_i, (a, b) = reverse_curve[i]

    so the curve starts from zero at the edge of the deadband and reaches a + b at |u| = 1. Thrust acts
    along ``directions[i]`` at ``positions[i]``; the body wrench of thrusts t is B t (:attr:`B`).

    Attributes:
        positions: (n, 3) points of application (m), relative to C_G.
        directions: (n, 3) unit vectors along which a positive (forward) thrust acts.
        forward_curve: (a, b) in N, shared by all thrusters, or one pair per thruster: a >= 0,
            a + 2 b >= 0 (the curve rises over the whole command range), a + b > 0.
        reverse_curve: the same for negative commands (the magnitude of the reverse thrust).
        deadband: d in [0, 1): commands with |u| <= d give no thrust; shared or per thruster.
        time_constant: first-order lag tau >= 0 (s; 0 = instantaneous); shared or per thruster.
        max_forward, max_reverse: thrust limits (N), in (0, a + b]: a cap below the curve's end (a
            current or power limit); None = the curve's end a + b.
        name: a label (not compared).

    Every field is validated on construction; a bad value raises ``ValueError`` naming the field and
    what is allowed. Fields are stored as tuples (hashable, comparable).
    """

    positions: tuple
    directions: tuple
    forward_curve: tuple
    reverse_curve: tuple
    deadband: tuple | float = 0.0
    time_constant: tuple | float = 0.0
    max_forward: tuple | float | None = None
    max_reverse: tuple | float | None = None
    name: str = field(default="", compare=False)
    _packed: np.ndarray = field(init=False, repr=False, compare=False)
    _B: np.ndarray = field(init=False, repr=False, compare=False)
    _B_pinv: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        try:
            pos = np.asarray(self.positions, dtype=np.float64)
        except (TypeError, ValueError):
            msg = f"ThrusterSet.positions must be an (n, 3) array of reals, got {self.positions!r}"
            raise ValueError(msg) from None
        if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
            raise ValueError(f"ThrusterSet.positions must have shape (n, 3) with n >= 1, got shape {pos.shape}")
        n = pos.shape[0]
        pos = _per_thruster(pos, "positions", n, 3)
        dirs = _per_thruster(self.directions, "directions", n, 3)
        norms = np.linalg.norm(dirs, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOLERANCE)
        if bad.size:
            raise ValueError(f"ThrusterSet.directions must be unit vectors (|norm - 1| <= {UNIT_TOLERANCE}); "
                             f"thruster {int(bad[0])} has norm {norms[bad[0]]!r}")  # fmt: skip
        curves = {}
        for name in ("forward_curve", "reverse_curve"):
            c = _per_thruster(getattr(self, name), name, n, 2)
            a, b = c[:, 0], c[:, 1]
            bad = np.flatnonzero((a < 0) | (a + 2 * b < 0) | (a + b <= 0))
            if bad.size:
                j = int(bad[0])
                raise ValueError(f"ThrusterSet.{name} (a, b) must have a >= 0, a + 2b >= 0 (thrust rising "
                                 f"in the command), a + b > 0; thruster {j} has {c[j].tolist()}")  # fmt: skip
            curves[name] = c
        dead = _per_thruster(self.deadband, "deadband", n, None)
        if np.any((dead < 0) | (dead >= 1)):
            raise ValueError(f"ThrusterSet.deadband must lie in [0, 1) (command units), got {dead.tolist()}")
        tau = _per_thruster(self.time_constant, "time_constant", n, None)
        if np.any(tau < 0):
            raise ValueError(f"ThrusterSet.time_constant must be >= 0 s (0 = no lag), got {tau.tolist()}")
        limits = {}
        for name, curve in (("max_forward", "forward_curve"), ("max_reverse", "reverse_curve")):
            value = getattr(self, name)
            end = curves[curve].sum(axis=1)
            lim = end.copy() if value is None else _per_thruster(value, name, n, None)
            if np.any(lim <= 0) or np.any(lim > end):
                raise ValueError(f"ThrusterSet.{name} must be > 0 N and at most the curve's end a + b "
                                 f"({end.tolist()}), or None (the curve's end); got {lim.tolist()}")  # fmt: skip
            limits[name] = lim
        packed = np.empty((n, T_SIZE))
        packed[:, T_POS : T_POS + 3] = pos
        packed[:, T_DIR : T_DIR + 3] = dirs
        packed[:, T_FWD : T_FWD + 2] = curves["forward_curve"]
        packed[:, T_REV : T_REV + 2] = curves["reverse_curve"]
        packed[:, T_DEADBAND], packed[:, T_TAU] = dead, tau
        packed[:, T_MAX_FWD], packed[:, T_MAX_REV] = limits["max_forward"], limits["max_reverse"]
        B = allocation_matrix(pos, dirs)
        B_pinv = np.linalg.pinv(B)
        for array in (packed, B, B_pinv):
            array.flags.writeable = False
        object.__setattr__(self, "_packed", packed)
        object.__setattr__(self, "_B", B)
        object.__setattr__(self, "_B_pinv", B_pinv)
        stored = {"positions": pos, "directions": dirs, "deadband": dead, "time_constant": tau, **curves, **limits}
        for name, value in stored.items():
            object.__setattr__(self, name, _as_tuple(value))

    @property
    def n(self) -> int:
        """Number of thrusters."""
        return self._packed.shape[0]

    @property
    def B(self) -> np.ndarray:
        """Allocation matrix (6, n): column i is (d_i, r_i x d_i); the body wrench of thrusts t is B t."""
        return self._B

    @property
    def B_pinv(self) -> np.ndarray:
        """Moore-Penrose pseudo-inverse of :attr:`B` (n, 6): the minimum-norm thrusts of a wrench."""
        return self._B_pinv

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) thrust bounds (n,) each: -max_reverse and max_forward (N)."""
        return -self._packed[:, T_MAX_REV], self._packed[:, T_MAX_FWD]

    def packed(self) -> np.ndarray:
        """Per-thruster table (n, T_SIZE) the compiled kernels read (read-only); layout ``T_*``."""
        return self._packed

    def lag_factors(self, dt: float) -> np.ndarray:
        """exp(-dt / tau) per thruster (0 where tau = 0): the part of the thrust error left after dt."""
        dt = positive_number(dt, "dt", "s")
        tau = self._packed[:, T_TAU]
        safe = np.where(tau > 0, tau, 1.0)
        return np.where(tau > 0, np.exp(-dt / safe), 0.0)

    def mean_lag_factors(self, dt: float) -> np.ndarray:
        """(tau / dt)(1 - exp(-dt / tau)) per thruster (0 where tau = 0): the thrust error averaged over a
        step of length dt, as a fraction of the error at the step's start (see :func:`mean_thrust`)."""
        dt = positive_number(dt, "dt", "s")
        tau = self._packed[:, T_TAU]
        safe = np.where(tau > 0, tau, 1.0)
        return np.where(tau > 0, (safe / dt) * -np.expm1(-dt / safe), 0.0)


def allocation_matrix(positions, directions) -> np.ndarray:
    """B (6, n) from thruster positions r_i (n, 3) and unit directions d_i (n, 3): force rows d_i,
    torque rows r_i x d_i (about the body origin, C_G)."""
    r = np.asarray(positions, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    return np.concatenate([d, np.cross(r, d)], axis=1).T.copy()


# --- thrust curve, saturation, inverse ---------------------------------------------------------------------


def _check_batch(x, name: str, width: int) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"{name} must have shape (N, {width}) (a leading batch axis), got {a.shape}")
    return a


def _check_commands(thrusters: ThrusterSet, commands) -> np.ndarray:
    u = _check_batch(commands, "commands", thrusters.n)
    if not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
        raise ValueError("commands must be finite and lie in [-1, 1] (clip actions to the action space first)")
    return u


def _curve_parts(thrusters: ThrusterSet, u: np.ndarray):
    """(raw curve magnitude, limit, sign) for commands u (N, n): the magnitude before the limit."""
    p = thrusters.packed()
    fwd = u > 0
    d = p[:, T_DEADBAND]
    s = np.maximum(np.abs(u) - d, 0.0) / (1.0 - d)
    a = np.where(fwd, p[:, T_FWD], p[:, T_REV])
    b = np.where(fwd, p[:, T_FWD + 1], p[:, T_REV + 1])
    raw = (a + b * s) * s
    limit = np.where(fwd, p[:, T_MAX_FWD], p[:, T_MAX_REV])
    sign = np.where(fwd, 1.0, -1.0)
    return raw, limit, sign


def steady_thrust(thrusters: ThrusterSet, commands) -> np.ndarray:
    """Steady thrust (N, n) in N of commands (N, n) in [-1, 1]: curve, deadband and limit."""
    raw, limit, sign = _curve_parts(thrusters, _check_commands(thrusters, commands))
    return sign * np.minimum(raw, limit)


def saturated(thrusters: ThrusterSet, commands) -> np.ndarray:
    """Which thrusters are saturated (N, n) bool: the command asks for at least the thrust limit
    (|u| = 1 on a curve whose end is the limit, or a limit below the curve's end)."""
    raw, limit, _ = _curve_parts(thrusters, _check_commands(thrusters, commands))
    return (raw >= limit) & (raw > 0)


def command_for_thrust(thrusters: ThrusterSet, thrust) -> np.ndarray:
    """The commands (N, n) whose steady thrust is ``thrust`` (N, n): the inverse curve, outside the
    deadband. Each thrust must lie within the thruster's limits."""
    t = _check_batch(thrust, "thrust", thrusters.n)
    lower, upper = thrusters.limits
    if not np.all(np.isfinite(t)) or np.any(t < lower) or np.any(t > upper):
        raise ValueError("thrust must be finite and within each thruster's limits [-max_reverse, max_forward]")
    p = thrusters.packed()
    fwd = t > 0
    a = np.where(fwd, p[:, T_FWD], p[:, T_REV])
    b = np.where(fwd, p[:, T_FWD + 1], p[:, T_REV + 1])
    mag = np.abs(t)
    # s solving a s + b s^2 = |t|, in the form that stays accurate for b -> 0 and b < 0.
    root = np.sqrt(np.maximum(a * a + 4.0 * b * mag, 0.0))
    denom = a + root
    s = np.where(mag > 0, 2.0 * mag / np.where(denom > 0, denom, 1.0), 0.0)
    d = p[:, T_DEADBAND]
    return np.where(mag > 0, np.sign(t) * np.minimum(d + (1.0 - d) * s, 1.0), 0.0)


# --- lag, wrench, failure ------------------------------------------------------------------------------------


def advance_thrust(thrust, target, factors) -> np.ndarray:
    """Thrust (N, n) after one step of the first-order lag tau t' = target - t, the target held over the
    step (zero-order hold): exact, t + (target - t)(1 - exp(-dt / tau)); ``factors`` = lag_factors(dt)."""
    t = np.asarray(thrust, dtype=np.float64)
    g = np.asarray(target, dtype=np.float64)
    if t.ndim != 2 or g.shape != t.shape or np.shape(factors) != (t.shape[1],):
        raise ValueError(f"thrust and target must share a shape (N, n) and factors be (n,); got "
                         f"{t.shape}, {g.shape}, {np.shape(factors)}")  # fmt: skip
    return g + (t - g) * np.asarray(factors, dtype=np.float64)


def mean_thrust(thrust, target, mean_factors) -> np.ndarray:
    """The thrust (N, n) averaged over one step of the lag that starts at ``thrust``, the target held:
    exact, target + (thrust - target)(tau / dt)(1 - exp(-dt / tau)); ``mean_factors`` =
    mean_lag_factors(dt). Held over the step, it gives the physics the lagged thrust's exact impulse."""
    return advance_thrust(thrust, target, mean_factors)


def wrench(thrusters: ThrusterSet, thrust) -> np.ndarray:
    """Body wrench (N, 6) = (force, torque about C_G) of thrusts (N, n): B t row by row."""
    return _check_batch(thrust, "thrust", thrusters.n) @ thrusters.B.T


@dataclass(frozen=True)
class ThrusterFailure:
    """One thruster loses thrust from a time on: it delivers ``factor`` times its thrust (0 = dead).

    Attributes:
        thruster: index of the thruster (0-based, < n).
        factor: remaining fraction of thrust in [0, 1) (0 = failed, 0.5 = half thrust).
        onset: time (s, >= 0) from which it applies.
    """

    thruster: int
    factor: float = 0.0
    onset: float = 0.0

    def __post_init__(self):
        if isinstance(self.thruster, bool) or not isinstance(self.thruster, int | np.integer) or self.thruster < 0:
            raise ValueError(f"ThrusterFailure.thruster must be an integer >= 0, got {self.thruster!r}")
        f = nonnegative_number(self.factor, "ThrusterFailure.factor")
        if f >= 1:
            raise ValueError(f"ThrusterFailure.factor must lie in [0, 1) (1 would be no failure), got {self.factor!r}")
        object.__setattr__(self, "thruster", int(self.thruster))
        object.__setattr__(self, "factor", f)
        object.__setattr__(self, "onset", nonnegative_number(self.onset, "ThrusterFailure.onset", "s"))


def failure_table(failures, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-thruster (onset (n,), factor (n,)) of a sequence of :class:`ThrusterFailure` for a set of n
    thrusters: onset = inf and factor = 1 where nothing fails. Two failures of one thruster are refused."""
    onset, factor = np.full(n, np.inf), np.ones(n)
    for f in failures:
        if not isinstance(f, ThrusterFailure):
            raise ValueError(f"failures must be ThrusterFailure objects, got {f!r}")
        if f.thruster >= n:
            raise ValueError(f"ThrusterFailure.thruster must be < {n} (the set's size), got {f.thruster}")
        if np.isfinite(onset[f.thruster]):
            raise ValueError(f"thruster {f.thruster} fails twice; give one ThrusterFailure per thruster")
        onset[f.thruster], factor[f.thruster] = f.onset, f.factor
    return onset, factor


def health(t, onset, factor) -> np.ndarray:
    """Thrust multiplier (N, n) at times t (N,): ``factor`` where t >= onset, 1 before. ``onset`` and
    ``factor`` are (n,) (shared) or (N, n) (per vehicle), e.g. from :func:`failure_table`."""
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"t must have shape (N,), got {t.shape}")
    on, fac = np.broadcast_arrays(np.asarray(onset, dtype=np.float64), np.asarray(factor, dtype=np.float64))
    return np.where(t[:, None] >= on, fac, 1.0)


# --- allocator -----------------------------------------------------------------------------------------------


class Allocation(NamedTuple):
    """The allocator's answer for N wrenches: commands (N, n), their steady thrusts (N, n), which
    thrusters the request saturated (N, n) and the delivered wrench B t (N, 6)."""

    commands: np.ndarray
    thrust: np.ndarray
    saturated: np.ndarray
    wrench: np.ndarray


def _reach(t: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Largest c >= 0 with c t inside the bounds (which contain 0); inf for t = 0."""
    c = np.inf
    for ti, lo, hi in zip(t, lower, upper, strict=True):
        if ti > 0:
            c = min(c, hi / ti)
        elif ti < 0:
            c = min(c, lo / ti)
    return c


def _redistribute_row(B: np.ndarray, w: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Redistributed pseudo-inverse: clamp the thrusters the least-norm solution pushes past a bound,
    solve for the rest of the wrench with the others, repeat (at most n rounds)."""
    n = B.shape[1]
    t = np.zeros(n)
    free = np.ones(n, dtype=bool)
    for _ in range(n):
        rest = w - B[:, ~free] @ t[~free]
        t[free] = np.linalg.pinv(B[:, free]) @ rest
        high, low = free & (t > upper), free & (t < lower)
        if not (high.any() or low.any()):
            break
        t[high], t[low] = upper[high], lower[low]
        free &= ~(high | low)
        if not free.any():
            break
    return t


def allocate(thrusters: ThrusterSet, wrenches, saturation: str = "scale") -> Allocation:
    """Thruster commands for body wrenches (N, 6) (force N, torque N m about C_G).

    The minimum-norm thrusts t = B^+ w are exact when they lie within the limits. Otherwise:

    - ``"scale"``: t is scaled by the largest lambda <= 1 that brings every thrust inside its limit, so
      the delivered wrench lambda w keeps the requested direction (all axes shrink together);
    - ``"redistribute"``: the thrusters pushed past a limit are held at it and the remaining wrench is
      re-solved with the others (redistributed pseudo-inverse, at most n rounds); it delivers more of
      the request when only some thrusters saturate, but the delivered wrench may change direction.

    Thrusts then go through the inverse thrust curve (:func:`command_for_thrust`), so a thrust just
    above zero maps to a command just outside the deadband. ``saturated`` marks the thrusters left at a
    limit in the rows the pseudo-inverse could not serve (as :func:`saturated` does in thruster mode).
    """
    choice(saturation, "saturation", SATURATION_MODES)
    w = _check_batch(wrenches, "wrenches", 6)
    if not np.all(np.isfinite(w)):
        raise ValueError("wrenches must be finite")
    lower, upper = thrusters.limits
    t = w @ thrusters.B_pinv.T
    over = (t > upper) | (t < lower)
    for i in np.flatnonzero(over.any(axis=1)):
        if saturation == "scale":
            t[i] *= min(1.0, _reach(t[i], lower, upper))
        else:
            t[i] = _redistribute_row(thrusters.B, w[i], lower, upper)
    # lambda t lands on the binding thruster's bound up to round-off: snap it there (relative SNAP).
    rows = over.any(axis=1)[:, None]
    t = np.where(rows & (np.abs(t - upper) <= SNAP * upper), upper, t)
    t = np.where(rows & (np.abs(t - lower) <= SNAP * -lower), lower, t)
    t = np.clip(t, lower, upper)
    sat = ((t >= upper) | (t <= lower)) & rows
    return Allocation(command_for_thrust(thrusters, t), t, sat, t @ thrusters.B.T)


def axis_capacity(thrusters: ThrusterSet) -> np.ndarray:
    """Largest pure wrench per body axis (6, 2): for axis k, the most negative and most positive w_k
    with every other wrench component zero, over all thrusts within the limits (a linear program,
    scipy's HiGHS). The allocator's own reach along an axis is :func:`allocator_axis_capacity`."""
    from scipy.optimize import linprog

    lower, upper = thrusters.limits
    out = np.zeros((6, 2))
    for k in range(6):
        others = [j for j in range(6) if j != k]
        for col, sense in ((0, 1.0), (1, -1.0)):
            res = linprog(sense * thrusters.B[k], A_eq=thrusters.B[others], b_eq=np.zeros(5),
                          bounds=list(zip(lower, upper, strict=True)), method="highs")  # fmt: skip
            out[k, col] = thrusters.B[k] @ res.x if res.status == 0 else 0.0
    return out


def allocator_axis_capacity(thrusters: ThrusterSet) -> np.ndarray:
    """Largest pure wrench per body axis (6, 2) that the pseudo-inverse with uniform scaling delivers:
    min over thrusters of limit / |B^+ e_k| (negative, positive)."""
    lower, upper = thrusters.limits
    out = np.zeros((6, 2))
    for k in range(6):
        out[k] = -_reach(-thrusters.B_pinv[:, k], lower, upper), _reach(thrusters.B_pinv[:, k], lower, upper)
    return out


def required_fraction(thrusters: ThrusterSet, wrenches) -> np.ndarray:
    """Smallest fraction c (N,) of the thrust limits that delivers each wrench (N, 6) exactly: min c with
    B t = w and c lower <= t <= c upper (a linear program per row, scipy's HiGHS); c <= 1 means the
    thrusters can deliver w, inf that no thrusts can (w outside the range of B)."""
    from scipy.optimize import linprog

    w = _check_batch(wrenches, "wrenches", 6)
    lower, upper = thrusters.limits
    n = thrusters.n
    a_eq = np.hstack([thrusters.B, np.zeros((6, 1))])
    a_ub = np.vstack([np.hstack([np.eye(n), -upper[:, None]]), np.hstack([-np.eye(n), lower[:, None]])])
    cost = np.r_[np.zeros(n), 1.0]
    out = np.empty(len(w))
    for i, row in enumerate(w):
        res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(2 * n), A_eq=a_eq, b_eq=row,
                      bounds=[(None, None)] * n + [(0, None)], method="highs")  # fmt: skip
        out[i] = res.x[-1] if res.status == 0 else np.inf
    return out


def allocator_required_fraction(thrusters: ThrusterSet, wrenches) -> np.ndarray:
    """Fraction (N,) of the thrust limits the pseudo-inverse needs for each wrench (N, 6): the largest
    t_i / limit_i of t = B^+ w (the scaling of :func:`allocate` is 1 / this when it exceeds 1)."""
    lower, upper = thrusters.limits
    t = _check_batch(wrenches, "wrenches", 6) @ thrusters.B_pinv.T
    return np.max(np.maximum(t / upper, t / lower), axis=1)


# --- numba twins (same arithmetic, loops over the batch) ---------------------------------------------------


@njit(cache=True, error_model="numpy")
def steady_thrust_kernel(table, commands, out, sat):
    """Numba twin of :func:`steady_thrust` and :func:`saturated`: fills out (N, n) and sat (N, n)."""
    N, n = commands.shape
    for i in range(N):
        for j in range(n):
            u = commands[i, j]
            d = table[j, T_DEADBAND]
            s = max(abs(u) - d, 0.0) / (1.0 - d)
            if u > 0:
                a, b, limit, sign = table[j, T_FWD], table[j, T_FWD + 1], table[j, T_MAX_FWD], 1.0
            else:
                a, b, limit, sign = table[j, T_REV], table[j, T_REV + 1], table[j, T_MAX_REV], -1.0
            raw = (a + b * s) * s
            out[i, j] = sign * min(raw, limit)
            sat[i, j] = raw >= limit and raw > 0


@njit(cache=True, error_model="numpy")
def advance_thrust_kernel(thrust, target, factors):
    """Numba twin of :func:`advance_thrust`, in place on thrust (N, n)."""
    N, n = thrust.shape
    for i in range(N):
        for j in range(n):
            thrust[i, j] = target[i, j] + (thrust[i, j] - target[i, j]) * factors[j]


@njit(cache=True, error_model="numpy")
def wrench_kernel(B, thrust, out):
    """Numba twin of :func:`wrench`: out (N, 6) = thrust (N, n) @ B.T, summed in thruster order."""
    N, n = thrust.shape
    for i in range(N):
        for k in range(6):
            acc = 0.0
            for j in range(n):
                acc += B[k, j] * thrust[i, j]
            out[i, k] = acc


@njit(cache=True, error_model="numpy")
def health_kernel(t, onset, factor, out):
    """Numba twin of :func:`health` for per-vehicle tables onset, factor (N, n): fills out (N, n)."""
    N, n = out.shape
    for i in range(N):
        for j in range(n):
            out[i, j] = factor[i, j] if t[i] >= onset[i, j] else 1.0


@njit(cache=True, error_model="numpy")
def command_for_thrust_kernel(table, thrust, out):
    """Numba twin of :func:`command_for_thrust` (thrusts assumed within the limits): fills out (N, n)."""
    N, n = thrust.shape
    for i in range(N):
        for j in range(n):
            t = thrust[i, j]
            if t == 0.0:
                out[i, j] = 0.0
                continue
            if t > 0:
                a, b = table[j, T_FWD], table[j, T_FWD + 1]
            else:
                a, b = table[j, T_REV], table[j, T_REV + 1]
            mag = abs(t)
            denom = a + math.sqrt(max(a * a + 4.0 * b * mag, 0.0))
            s = 2.0 * mag / denom if denom > 0 else 0.0
            d = table[j, T_DEADBAND]
            u = min(d + (1.0 - d) * s, 1.0)
            out[i, j] = u if t > 0 else -u


@njit(cache=True, error_model="numpy")
def _reach_kernel(t, lower, upper):
    c = np.inf
    for j in range(t.shape[0]):
        if t[j] > 0:
            c = min(c, upper[j] / t[j])
        elif t[j] < 0:
            c = min(c, lower[j] / t[j])
    return c


@njit(cache=True, error_model="numpy")
def allocate_kernel(table, B, B_pinv, wrenches, redistribute, thrust, sat):
    """Numba twin of :func:`allocate`'s thrusts: fills thrust (N, n) and sat (N, n) for wrenches (N, 6);
    ``redistribute`` False = uniform scaling. Commands follow with :func:`command_for_thrust_kernel`."""
    N, n = thrust.shape
    lower = -table[:, T_MAX_REV]
    upper = table[:, T_MAX_FWD]
    for i in range(N):
        over_any = False
        for j in range(n):
            acc = 0.0
            for k in range(6):
                acc += B_pinv[j, k] * wrenches[i, k]
            thrust[i, j] = acc
            if acc > upper[j] or acc < lower[j]:
                over_any = True
        if over_any:
            if not redistribute:
                lam = min(1.0, _reach_kernel(thrust[i], lower, upper))
                for j in range(n):
                    thrust[i, j] *= lam
            else:
                free = np.ones(n, dtype=np.bool_)
                t = np.zeros(n)
                for _ in range(n):
                    rest = wrenches[i].copy()
                    for j in range(n):
                        if not free[j]:
                            rest -= B[:, j] * t[j]
                    idx = np.flatnonzero(free)
                    sol = np.linalg.pinv(np.ascontiguousarray(B[:, idx])) @ rest
                    for m in range(idx.shape[0]):
                        t[idx[m]] = sol[m]
                    moved = False
                    for j in range(n):
                        if free[j] and (t[j] > upper[j] or t[j] < lower[j]):
                            t[j] = upper[j] if t[j] > upper[j] else lower[j]
                            free[j] = False
                            moved = True
                    if not moved or not free.any():
                        break
                thrust[i] = t
        for j in range(n):
            x = thrust[i, j]
            if over_any and abs(x - upper[j]) <= SNAP * upper[j]:
                x = upper[j]
            if over_any and abs(x - lower[j]) <= SNAP * -lower[j]:
                x = lower[j]
            thrust[i, j] = min(max(x, lower[j]), upper[j])
            sat[i, j] = over_any and (thrust[i, j] >= upper[j] or thrust[i, j] <= lower[j])


# --- the two vehicles' thruster sets (docs/thrusters.md gives every figure's source) -------------------------

_H = math.sqrt(0.5)  # cos 45 deg, so that the 45-degree directions are unit vectors to round-off

# Blue Robotics T200 at 16 V (T200 public performance data, September 2019), fitted in docs/thrusters.md:
# thrust a s + b s^2 beyond a deadband of 0.075 in the command (PWM - 1500 us) / 400 us.
T200_16V_FORWARD = (29.768, 21.668)  # N; a + b = 51.436 N = 5.245 kgf, the published maximum
T200_16V_REVERSE = (24.498, 15.410)  # N; a + b = 39.908 N = 4.069 kgf
T200_DEADBAND = 0.075
T200_TIME_CONSTANT = 0.03  # s, judgement from two estimates (docs/thrusters.md)

BLUEROV2_HEAVY_THRUSTERS = ThrusterSet(
    # von Benzon et al. (2022), Table A1: horizontal thrusters at (+-0.156, +-0.111, 0.085) m, vertical at
    # (+-0.120, +-0.218, 0) m, body frame x forward, y starboard, z down, origin at C_G.
    positions=((0.156, 0.111, 0.085), (0.156, -0.111, 0.085), (-0.156, 0.111, 0.085), (-0.156, -0.111, 0.085),
               (0.120, 0.218, 0.0), (0.120, -0.218, 0.0), (-0.120, 0.218, 0.0), (-0.120, -0.218, 0.0)),
    directions=((_H, -_H, 0.0), (_H, _H, 0.0), (-_H, -_H, 0.0), (-_H, _H, 0.0),
                (0.0, 0.0, -1.0), (0.0, 0.0, -1.0), (0.0, 0.0, -1.0), (0.0, 0.0, -1.0)),
    forward_curve=T200_16V_FORWARD,
    reverse_curve=T200_16V_REVERSE,
    deadband=T200_DEADBAND,
    time_constant=T200_TIME_CONSTANT,
    name="BlueROV2 Heavy, 8 x T200 at 16 V",
)  # fmt: skip
"""The BlueROV2 Heavy's eight T200 thrusters (layout: von Benzon et al. 2022; curve: Blue Robotics)."""

ODIN_THRUSTER_RADIUS = 0.40  # m, judgement: ODIN's 0.32 m hull radius plus the thruster body
ODIN_THRUST_LIMIT = 150.0 / (4 * _H)  # 53.03 N, judgement: the allocation's surge reach = 150 N
_ODIN_AZIMUTHS = np.deg2rad([45.0, 135.0, 225.0, 315.0])

ODIN_THRUSTERS = ThrusterSet(
    # Four horizontal thrusters in the plane of C_G, tangential (counter-clockwise seen from above,
    # i.e. positive thrust gives +yaw), then four vertical ones pushing along +b3 (down), all on the
    # diagonals at 0.40 m from the axis. Every figure is judgement (docs/thrusters.md).
    positions=[(ODIN_THRUSTER_RADIUS * math.cos(a), ODIN_THRUSTER_RADIUS * math.sin(a), 0.0) for a in _ODIN_AZIMUTHS]
    + [(ODIN_THRUSTER_RADIUS * math.cos(a), ODIN_THRUSTER_RADIUS * math.sin(a), 0.15) for a in _ODIN_AZIMUTHS],
    directions=[(-math.sin(a), math.cos(a), 0.0) for a in _ODIN_AZIMUTHS] + [(0.0, 0.0, 1.0)] * 4,
    forward_curve=(ODIN_THRUST_LIMIT, 0.0),
    reverse_curve=(ODIN_THRUST_LIMIT, 0.0),
    deadband=0.0,
    time_constant=0.1,
    name="ODIN, 4 horizontal + 4 vertical (judgement layout)",
)
"""ODIN's eight thrusters, 4 horizontal and 4 vertical (ODIN-III's arrangement; geometry and limits judgement)."""
