"""Random reference trajectories for ``AUVTrack-v0``: a documented distribution, a train/test split.

Every drawn reference is a :class:`~auv_gym.references.Reference` (the packed 24-float rows of
:data:`~auv_gym.references.REF_FIELDS`: b, R, nu, Omega, dnu, dOmega, body frame) with exact
derivatives, starting at rest at b = 0, R = I and ending at rest (zero velocity and acceleration at
both ends), after which it holds its final pose. Two families:

- **segments** (:func:`segment_chain`): a chain of 2-6 segments along ODIN's decoupling fields, each
  rest to rest with the quintic timing of :mod:`auv_gym.references`: a translation along a body axis
  (probability 0.45), a rotation about a body axis (0.4) or a hold (0.15). Segment k lasts
  ``D (0.5 / n + 0.5 w_k)`` with w ~ Dirichlet(2, ..., 2); a translation's peak speed is uniform in
  :data:`PEAK_SPEED`, a rotation's peak rate uniform in :data:`PEAK_RATE` (angle at most pi).
- **smooth** (:func:`smooth_curve`): translation and rotation at once. Each of the six coordinates
  q = (b_1, b_2, b_3, phi, theta, psi) (inertial position; Euler angles R = Rz(psi) Ry(theta) Rx(phi),
  as in the thesis) is q_j(t) = f_j(s(t / D)), f_j(s) = d_j s + sum_{k=1..3} a_jk sin(k pi s), with s the
  quintic time scaling; d and a are standard normal (harmonic k weighted 2^(1-k)), then the position
  part is scaled so that the peak speed is uniform in :data:`PEAK_SPEED` and the attitude part so that
  the peak of |Omega| is about uniform in :data:`PEAK_RATE`. The derivatives are exact: nu = R^T b',
  nu' = R^T b'' - Omega x nu, and Omega, Omega' the Euler-rate formulas (the forward map has no
  singularity; Euler angles are never inverted).

The duration D is uniform in :data:`DURATION_RANGE` (20-60 s). **Feasibility**: along every drawn
reference, the inverse-dynamics force and torque of ODIN's nominal model, buoyancy included
(:func:`~auv_gym.references.inverse_dynamics`), stay within :data:`FEASIBLE_FRACTION` (60 %) of the
actuator limits (150 N, 60 Nm per body axis), checked on a 0.01 s grid when the reference is drawn.
A draw that fails keeps its shape, timing and duration and has its amplitudes (displacements,
angles, curve coefficients) shrunk by :data:`SHRINK` until it passes; this ends, since at zero
amplitude only the 1.3 N net buoyancy remains.

**Split.** Train references are drawn with the env's own generator (``np_random``: PCG64 seeded from
``SeedSequence(seed)``). The fixed test set holds :data:`TEST_SET_SIZE` episodes per difficulty: test
episode k is drawn, reference first and then the initial tracking errors, with
``Generator(SFC64(SeedSequence((TEST_KEY, DIFFICULTY_CODES[difficulty], k))))``, a generator of another
algorithm, which no seed of ``np_random`` yields: no training or tuning seed can see it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit

from .missions import MISSIONS, Mission
from .params import ODIN
from .references import Reference, Rotation, SegmentPath, Translation, _quintic, inverse_dynamics, segment_row
from .validation import choice, positive_number

DIFFICULTIES = ("segments", "smooth", "mixed")
"""The reference families of ``AUVTrack-v0``'s ``difficulty``; ``"mixed"`` draws either with probability 1/2."""
DIFFICULTY_CODES = {"segments": 0, "smooth": 1, "mixed": 2}
"""Each difficulty's word in the test seed stream."""
SPLITS = ("train", "test")
DURATION_RANGE = (20.0, 60.0)
"""Drawn durations are uniform in this range (s)."""
SEGMENT_COUNTS = (2, 6)
"""Segment chains have a uniform number of segments in this range (inclusive)."""
MAX_SEGMENTS = 6
"""The most segments a chain may have (the batched tables are padded to it)."""
PEAK_SPEED = (0.1, 0.5)
"""Range of a drawn translation's peak speed (m/s), before any feasibility shrink."""
PEAK_RATE = (0.1, 0.8)
"""Range of a drawn rotation's peak angular rate (rad/s), before any feasibility shrink."""
FEASIBLE_FRACTION = 0.6
"""Drawn references need at most this fraction of the actuator limits, per body axis."""
FORCE_LIMIT, TORQUE_LIMIT = 150.0, 60.0  # N, Nm per body axis: ODIN's actuators (auv_gym.envs.core)
CHECK_DT = 0.01
"""Grid step (s) of the feasibility check."""
SHRINK = 0.8
"""Amplitude factor applied to an infeasible draw until it is feasible."""
RATE_LIMIT = 5.0
"""Drawn references keep |nu_r|, |Omega_r|, |dnu_r|, |dOmega_r| entries within this (half the env's
observation bound of 10 for each), checked with feasibility."""
TEST_SET_SIZE = 100
"""Episodes of the fixed test set (per difficulty)."""
TEST_KEY = 20_613
"""The first word of every test seed stream."""

_SEGMENTS, _SMOOTH = 0.0, 1.0
_SEG_SIZE = 18  # a row of the segment table (auv_gym.references.SegmentPath.table)
_COEF_SIZE = 24  # smooth curves: d (6), then a (6 x 3, row-major)
_HARMONIC_WEIGHTS = np.array([1.0, 0.5, 0.25])
_MAX_SHRINKS = 80  # 0.8^80 ~ 2e-8: far past where every draw is feasible
_KIND_P = (0.45, 0.4, 0.15)  # translation, rotation, hold


@njit(cache=True, error_model="numpy")
def _smooth_row(t, D, c, w, o):
    """Packed reference (24,) at time t of the smooth curve with coefficients c (24,) and duration D;
    w (3, 6) is scratch for the coordinates and their first two derivatives."""
    s, ds, dds = _quintic(t / D)
    sd, sdd = ds / D, dds / (D * D)
    for j in range(6):
        f, f1, f2 = c[j] * s, c[j], 0.0
        for k in range(3):
            a = c[6 + 3 * j + k]
            wk = math.pi * (k + 1)
            sn, cs = math.sin(wk * s), math.cos(wk * s)
            f += a * sn
            f1 += a * wk * cs
            f2 -= a * wk * wk * sn
        w[0, j], w[1, j], w[2, j] = f, f1 * sd, f2 * sd * sd + f1 * sdd
    phi, th, psi = w[0, 3], w[0, 4], w[0, 5]
    dphi, dth, dpsi = w[1, 3], w[1, 4], w[1, 5]
    ddphi, ddth, ddpsi = w[2, 3], w[2, 4], w[2, 5]
    cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
    o[0], o[1], o[2] = w[0, 0], w[0, 1], w[0, 2]
    # R = Rz(psi) Ry(theta) Rx(phi), row-major
    o[3], o[4], o[5] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    o[6], o[7], o[8] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    o[9], o[10], o[11] = -st, ct * sf, ct * cf
    # Omega = Rx^T Ry^T psi' e3 + Rx^T theta' e2 + phi' e1, and its time derivative
    o15 = dphi - dpsi * st
    o16 = dth * cf + dpsi * ct * sf
    o17 = -dth * sf + dpsi * ct * cf
    o[15], o[16], o[17] = o15, o16, o17
    o[21] = ddphi - ddpsi * st - dpsi * dth * ct
    o[22] = ddth * cf - dth * dphi * sf + ddpsi * ct * sf - dpsi * dth * st * sf + dpsi * dphi * ct * cf
    o[23] = -ddth * sf - dth * dphi * cf + ddpsi * ct * cf - dpsi * dth * st * cf - dpsi * dphi * ct * sf
    # nu = R^T b', nu' = R^T b'' - Omega x nu
    for i in range(3):
        o[12 + i] = o[3 + i] * w[1, 0] + o[6 + i] * w[1, 1] + o[9 + i] * w[1, 2]
        o[18 + i] = o[3 + i] * w[2, 0] + o[6 + i] * w[2, 1] + o[9 + i] * w[2, 2]
    n0, n1, n2 = o[12], o[13], o[14]
    o[18] -= o16 * n2 - o17 * n1
    o[19] -= o17 * n0 - o15 * n2
    o[20] -= o15 * n1 - o16 * n0


@njit(cache=True, error_model="numpy")
def _batch_eval(t, vehicles, header, segments, coeffs, out):
    """out[m] = the packed reference of vehicle ``vehicles[m]`` at time t[m]. header (N, 3): kind,
    duration, segment count; segments (N, MAX_SEGMENTS, 18); coeffs (N, 24)."""
    w = np.empty((3, 6))
    for m in range(t.shape[0]):
        v = vehicles[m]
        if header[v, 0] == _SEGMENTS:
            segment_row(t[m], segments[v], int(header[v, 2]), out[m])
        else:
            _smooth_row(t[m], header[v, 1], coeffs[v], w, out[m])


def _n_segments(value) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or not 1 <= value <= MAX_SEGMENTS:
        raise ValueError(f"n_segments must be an integer in [1, {MAX_SEGMENTS}], got {value!r}")
    return int(value)


def _duration(value, rng) -> float:
    if value is None:
        return float(rng.uniform(*DURATION_RANGE))
    return positive_number(value, "duration", "s")


class DrawnReference(Reference):
    """One drawn reference: a segment chain or a smooth curve (see the module docstring).

    Built by :func:`segment_chain`, :func:`smooth_curve` or :func:`draw_reference`, not directly.

    Attributes:
        kind: ``"segments"`` or ``"smooth"``.
        duration: seconds; it holds its final pose at rest afterwards.
        segments: the chain's :class:`~auv_gym.references.Translation` / :class:`~auv_gym.references.Rotation`
            segments (a hold is a zero translation); empty for a smooth curve.
        coefficients: the smooth curve's (24,) coefficients d (6) and a (6 x 3, row-major); None for a chain.
    """

    def __init__(self, kind: str, duration: float, segments=(), coefficients=None):
        self.kind = kind
        self.duration = float(duration)
        self.segments = tuple(segments)
        self.coefficients = None if coefficients is None else np.array(coefficients, dtype=np.float64)
        self.header = np.zeros((1, 3))
        self.segment_table = np.zeros((1, MAX_SEGMENTS, _SEG_SIZE))
        self.coefficient_table = np.zeros((1, _COEF_SIZE))
        self.header[0, 1] = self.duration
        if kind == "segments":
            table = SegmentPath(self.segments).table
            self.header[0, 0], self.header[0, 2] = _SEGMENTS, table.shape[0]
            self.segment_table[0, : table.shape[0]] = table
        else:
            self.header[0, 0], self.header[0, 2] = _SMOOTH, 0
            self.coefficient_table[0] = self.coefficients

    def evaluate_packed(self, t, out):
        _batch_eval(t, np.zeros(t.shape[0], dtype=np.int64), self.header, self.segment_table,
                    self.coefficient_table, out)  # fmt: skip

    def scaled(self, factor: float) -> DrawnReference:
        """The same shape and timing with every amplitude (displacements, angles, coefficients) times ``factor``."""
        if self.kind == "smooth":
            return DrawnReference("smooth", self.duration, coefficients=self.coefficients * factor)
        segments = [
            Translation(tuple(np.asarray(s.displacement) * factor), s.duration, s.frame)
            if isinstance(s, Translation) else Rotation(s.axis, s.angle * factor, s.duration)
            for s in self.segments
        ]  # fmt: skip
        return DrawnReference("segments", self.duration, segments=segments)

    def __repr__(self):
        return f"DrawnReference({self.kind!r}, duration={self.duration:.2f})"


def feasibility(reference: Reference, params=ODIN, dt: float = CHECK_DT) -> dict:
    """Peaks along ``reference`` (sampled every ``dt`` over [0, duration]): ``force`` and ``torque`` (3,),
    the largest |inverse-dynamics force / torque| per body axis (N, Nm; nominal model ``params``,
    buoyancy included), and ``rates`` (4,), the largest entries of |nu_r|, |Omega_r|, |dnu_r|, |dOmega_r|."""
    t = np.linspace(0.0, reference.duration, int(np.ceil(reference.duration / dt)) + 1)
    ref = reference(t)
    force, torque = inverse_dynamics(ref["nu"], ref["Omega"], ref["dnu"], ref["dOmega"], ref["R"][:, 2, :], params)
    rates = [np.abs(ref[k]).max() for k in ("nu", "Omega", "dnu", "dOmega")]
    return {"force": np.abs(force).max(axis=0), "torque": np.abs(torque).max(axis=0), "rates": np.array(rates)}


def is_feasible(reference: Reference, params=ODIN) -> bool:
    """Whether ``reference`` needs at most :data:`FEASIBLE_FRACTION` of the actuator limits on every
    axis and keeps its rates within :data:`RATE_LIMIT` (see :func:`feasibility`)."""
    peaks = feasibility(reference, params)
    return bool(
        np.all(peaks["force"] <= FEASIBLE_FRACTION * FORCE_LIMIT)
        and np.all(peaks["torque"] <= FEASIBLE_FRACTION * TORQUE_LIMIT)
        and np.all(peaks["rates"] <= RATE_LIMIT)
    )


def make_feasible(reference: DrawnReference, params=ODIN) -> DrawnReference:
    """``reference``, its amplitudes shrunk by :data:`SHRINK` as often as needed to be feasible."""
    for _ in range(_MAX_SHRINKS):
        if is_feasible(reference, params):
            return reference
        reference = reference.scaled(SHRINK)
    raise RuntimeError(f"{reference!r} is not feasible even shrunk {_MAX_SHRINKS} times")  # pragma: no cover


def segment_chain(rng: np.random.Generator, n_segments: int | None = None, duration: float | None = None,
                  feasible: bool = True) -> DrawnReference:  # fmt: skip
    """A random segment chain (see the module docstring), drawn with ``rng``.

    Args:
        rng: the generator.
        n_segments: the number of segments, 1-6 (default: uniform in 2-6).
        duration: its length (s), > 0 (default: uniform in 20-60).
        feasible: shrink it until it is feasible (:func:`make_feasible`).
    """
    n = int(rng.integers(SEGMENT_COUNTS[0], SEGMENT_COUNTS[1] + 1)) if n_segments is None else _n_segments(n_segments)
    D = _duration(duration, rng)
    durations = D * (0.5 / n + 0.5 * rng.dirichlet(np.full(n, 2.0)))
    durations[-1] = D - durations[:-1].sum()  # the chain lasts D exactly
    kinds = rng.choice(3, size=n, p=_KIND_P)
    if np.all(kinds == 2):  # a chain of holds only would not move: its first segment translates
        kinds[0] = 0
    segments = []
    for kind, T in zip(kinds, durations, strict=True):
        axis, sign = int(rng.integers(3)), float(rng.choice((-1.0, 1.0)))
        if kind == 0:  # the quintic's peak rate is 1.875 amplitude / T
            displacement = np.zeros(3)
            displacement[axis] = sign * rng.uniform(*PEAK_SPEED) * T / 1.875
            segments.append(Translation(tuple(displacement), T, frame="body"))
        elif kind == 1:
            segments.append(Rotation(axis, sign * min(rng.uniform(*PEAK_RATE) * T / 1.875, np.pi), T))
        else:
            segments.append(Translation((0.0, 0.0, 0.0), T))
    reference = DrawnReference("segments", D, segments=segments)
    return make_feasible(reference) if feasible else reference


def smooth_curve(rng: np.random.Generator, duration: float | None = None, feasible: bool = True) -> DrawnReference:
    """A random smooth SE(3) curve (see the module docstring), drawn with ``rng``.

    Args:
        rng: the generator.
        duration: its length (s), > 0 (default: uniform in 20-60).
        feasible: shrink it until it is feasible (:func:`make_feasible`).
    """
    D = _duration(duration, rng)
    d = rng.normal(size=6)
    a = rng.normal(size=(6, 3)) * _HARMONIC_WEIGHTS
    speed, rate = rng.uniform(*PEAK_SPEED), rng.uniform(*PEAK_RATE)
    t = np.linspace(0.0, D, 401)
    curve = lambda d, a: DrawnReference("smooth", D, coefficients=np.concatenate([d, a.ravel()]))  # noqa: E731
    for part, target, field in ((slice(0, 3), speed, "nu"), (slice(3, 6), rate, "Omega")):
        alone_d, alone_a = np.zeros(6), np.zeros((6, 3))  # the position part, or the attitude part, alone
        alone_d[part], alone_a[part] = d[part], a[part]
        peak = np.linalg.norm(curve(alone_d, alone_a)(t)[field], axis=1).max()
        factor = target / peak if peak > 0 else 0.0  # |nu| is linear in the position part; |Omega| nearly so
        d[part] *= factor
        a[part] *= factor
    reference = curve(d, a)
    return make_feasible(reference) if feasible else reference


def draw_reference(rng: np.random.Generator, difficulty: str = "mixed", *, n_segments: int | None = None,
                   duration: float | None = None) -> DrawnReference:  # fmt: skip
    """A feasible reference of ``difficulty`` (``"segments"``, ``"smooth"`` or ``"mixed"``) drawn with ``rng``.

    ``n_segments`` (1-6) applies to segment chains; ``duration`` (s, > 0) to both (defaults: drawn).
    """
    choice(difficulty, "difficulty", DIFFICULTIES)
    if n_segments is not None:
        _n_segments(n_segments)
    if duration is not None:
        positive_number(duration, "duration", "s")
    family = difficulty if difficulty != "mixed" else ("segments" if rng.random() < 0.5 else "smooth")
    if family == "segments":
        return segment_chain(rng, n_segments, duration)
    return smooth_curve(rng, duration)


def test_generator(k: int, difficulty: str) -> np.random.Generator:
    """The generator of test episode ``k`` (0 <= k < :data:`TEST_SET_SIZE`) of ``difficulty``: SFC64
    seeded with ``SeedSequence((TEST_KEY, DIFFICULTY_CODES[difficulty], k))``."""
    choice(difficulty, "difficulty", DIFFICULTIES)
    k = _test_episode(k)
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence((TEST_KEY, DIFFICULTY_CODES[difficulty], k))))


test_generator.__test__ = False  # not a pytest test, despite its name


def _test_episode(k) -> int:
    if isinstance(k, bool | np.bool_) or not isinstance(k, numbers.Integral) or not 0 <= k < TEST_SET_SIZE:
        raise ValueError(f"test_episode must be an integer in [0, {TEST_SET_SIZE}), got {k!r}")
    return int(k)


class VehicleReference(Reference):
    """Vehicle ``index``'s current reference in a :class:`ReferenceBatch` (it follows the redraws)."""

    def __init__(self, batch: ReferenceBatch, index: int):
        self.batch, self.index = batch, index

    @property
    def duration(self) -> float:
        return self.batch.drawn[self.index].duration

    def evaluate_packed(self, t, out):
        self.batch.evaluate_packed(t, out, np.full(t.shape[0], self.index, dtype=np.int64))


class ReferenceBatch:
    """The references of N vehicles, one drawn reference each, redrawn at every reset.

    The per-vehicle tables (kind, duration, segment count (N, 3); segment tables (N, 6, 18); curve
    coefficients (N, 24)) are evaluated by one compiled kernel: row n of :meth:`evaluate_packed` is
    vehicle n's reference. Before its first reset a vehicle holds the start pose (b = 0, R = I) at rest.

    Args:
        num_envs: N, >= 1.
        difficulty: ``"segments"``, ``"smooth"`` or ``"mixed"``.
    """

    reset_options = ("split", "test_episode")
    """The reset options it adds to the core's."""

    def __init__(self, num_envs: int, difficulty: str = "mixed"):
        self.difficulty = choice(difficulty, "difficulty", DIFFICULTIES)
        self.num_envs = int(num_envs)
        n = self.num_envs
        self.header = np.zeros((n, 3))
        self.segments = np.zeros((n, MAX_SEGMENTS, _SEG_SIZE))
        self.coefficients = np.zeros((n, _COEF_SIZE))
        rest = DrawnReference("segments", DURATION_RANGE[1], segments=[Translation((0.0, 0.0, 0.0), DURATION_RANGE[1])])
        self.drawn: list[DrawnReference] = [rest] * n
        """Each vehicle's current reference."""
        self.split = ["train"] * n
        """Each vehicle's split."""
        self.test_episode: list[int | None] = [None] * n
        """Each vehicle's test episode (None on the train split)."""
        for i in range(n):
            self.install(i, rest)
        self._everyone = np.arange(n, dtype=np.int64)
        surge = MISSIONS["surge"]
        self.missions = [
            Mission("track", VehicleReference(self, i), duration=DURATION_RANGE[1], params=ODIN, gains=surge.gains,
                    thesis_errors=surge.thesis_errors)
            for i in range(n)
        ]  # fmt: skip
        """Vehicle i's :class:`~auv_gym.missions.Mission`: ODIN, the surge mission's gain preset and initial
        errors, and vehicle i's current reference."""

    def install(self, index: int, reference: DrawnReference) -> None:
        """Make ``reference`` vehicle ``index``'s."""
        self.drawn[index] = reference
        self.header[index] = reference.header[0]
        self.segments[index] = reference.segment_table[0]
        self.coefficients[index] = reference.coefficient_table[0]

    def evaluate_packed(self, t: np.ndarray, out: np.ndarray, vehicles: np.ndarray | None = None) -> None:
        """out[m] (24,) = vehicle ``vehicles[m]``'s reference at t[m] (default vehicles: 0..N-1, one row each)."""
        vehicles = self._everyone if vehicles is None else np.asarray(vehicles, dtype=np.int64)
        _batch_eval(t, vehicles, self.header, self.segments, self.coefficients, out)

    def parse_options(self, options: dict) -> dict:
        """Validate the split options of one reset: ``split`` (default ``"train"``) and ``test_episode``
        (test split only, 0-99, default 0). Raises ``ValueError`` naming the option."""
        out = dict(options)
        out["split"] = choice(options.get("split", "train"), "split", SPLITS)
        if "test_episode" in options:
            if out["split"] != "test":
                raise ValueError("test_episode is a test-split option: pass it with split='test'")
            out["test_episode"] = _test_episode(options["test_episode"])
        return out

    def reset(self, index: int, rng: np.random.Generator, split: str | None = None,
              test_episode: int | None = None) -> np.random.Generator:  # fmt: skip
        """Draw vehicle ``index``'s next reference; returns the generator its initial errors are drawn with.

        - ``split="train"``: a reference drawn with ``rng`` (the vehicle's own generator, returned).
        - ``split="test"``: test episode ``(test_episode + index) mod 100`` (default test_episode 0), so
          vehicle i of a batch plays the episode after vehicle i - 1's, as seeds s + i do; its reference
          and then its initial errors come from :func:`test_generator` (which is returned).
        - ``split=None`` (an autoreset): the vehicle goes on with its split: a new train draw, or the
          test episode ``num_envs`` after its last one (mod 100), so a batch cycles through the test set.
        """
        if split is None:
            split = self.split[index]
            k = None if split == "train" else (self.test_episode[index] + self.num_envs) % TEST_SET_SIZE
        else:
            split = choice(split, "split", SPLITS)
            k = None if split == "train" else (_test_episode(test_episode or 0) + index) % TEST_SET_SIZE
        if split == "test":
            rng = test_generator(k, self.difficulty)
        self.install(index, draw_reference(rng, self.difficulty))
        self.split[index], self.test_episode[index] = split, k
        return rng

    def describe(self, index: int) -> dict:
        """Vehicle ``index``'s episode: ``kind`` of its reference, ``duration`` (s), ``split``, ``test_episode``."""
        ref = self.drawn[index]
        return {"kind": ref.kind, "duration": ref.duration, "split": self.split[index],
                "test_episode": self.test_episode[index]}  # fmt: skip
