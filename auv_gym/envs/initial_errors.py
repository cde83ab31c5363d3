"""The random initial tracking errors (:class:`InitialErrorSampler`), drawn for many vehicles at once.

Two distributions (:data:`INITIAL_ERROR_KINDS`): ``"random"``, every env's default (attitude errors up to
75 deg), and ``"global"``, the almost-global tasks' (``AUVAttitudeGlobal-v0``, ``AUVHeaveGlobal-v0``:
the attitude error Haar-uniform on SO(3), so every angle up to 180 deg occurs, with density
(1 - cos t) / pi). Each env draws its initial errors with its own numpy ``Generator``. A batched restart draws every
finished vehicle's in one compiled pass from its generator's raw words, bit for bit what numpy's calls
would have drawn (see the section below); :class:`InitialErrorSampler` called on one generator makes
numpy's calls themselves.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from .. import so3

# --------------------------------------------------------------------------- numpy's draws, from raw words
# The batched reset draws every finished vehicle's initial errors in one compiled pass: it reads each
# vehicle's generator's raw 64-bit outputs (one ``bit_generator.random_raw`` call per vehicle) and turns
# them into the doubles and normals numpy's Generator would have drawn, bit for bit: next_double, and
# the 256-layer ziggurat of ``Generator.standard_normal`` with numpy's own tables (numba ships a copy
# of them for its Generator support). Without those tables the draw falls back to numpy's calls.

# Bit generators whose raw output is the next_uint64 numpy's doubles and normals are made of
# (MT19937's raw outputs are 32-bit).
_RAW64_BIT_GENERATORS = (np.random.PCG64, np.random.PCG64DXSM, np.random.SFC64, np.random.Philox)
_FEWEST_WORDS = 14  # the raw outputs one draw reads at least: 6 normals and 8 uniforms (global: 7 and 7)
_U1, _U8, _U9, _U11 = np.uint64(1), np.uint64(8), np.uint64(9), np.uint64(11)
_LOW8, _LOW52 = np.uint64(0xFF), np.uint64(0x000FFFFFFFFFFFFF)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53
try:
    from numba.np.random import _constants as _tables

    _ZIG_K = np.asarray(_tables.ki_double).astype(np.uint64)
    _ZIG_W = np.asarray(_tables.wi_double, dtype=np.float64)
    _ZIG_F = np.asarray(_tables.fi_double, dtype=np.float64)
    _ZIG_R, _ZIG_INV_R = float(_tables.ziggurat_nor_r), float(_tables.ziggurat_nor_inv_r)
    _TABLES_FOUND = _ZIG_K.shape == _ZIG_W.shape == _ZIG_F.shape == (256,)
except (ImportError, AttributeError, TypeError, ValueError):  # pragma: no cover - another numba: numpy's calls
    _ZIG_K, _ZIG_W, _ZIG_F, _ZIG_R, _ZIG_INV_R = np.zeros(256, np.uint64), np.zeros(256), np.zeros(256), 0.0, 0.0
    _TABLES_FOUND = False


@functools.cache
def word_draws() -> bool:
    """Whether :meth:`InitialErrorSampler.draw` decodes raw words: numba ships numpy's ziggurat tables
    and, checked once per process on 4096 normals (slow paths included), they decode to numpy's own
    normals bit for bit. Otherwise the draw makes numpy's own calls, one vehicle at a time."""
    if not _TABLES_FOUND:
        return False
    n = 4096
    words = np.random.PCG64(29).random_raw(2 * n)
    decoded, at = np.empty(n), 0
    for k in range(n):
        decoded[k], at = _word_normal(words, at)
    return decoded.tobytes() == np.random.Generator(np.random.PCG64(29)).standard_normal(n).tobytes()


@njit(cache=True, inline="always")
def _word_double(word):
    """numpy's ``next_double`` of one raw 64-bit output: its top 53 bits as a double in [0, 1)."""
    return np.float64(word >> _U11) * _TO_DOUBLE


@njit(cache=True, error_model="numpy")
def _word_normal(words, at):
    """numpy's ``Generator.standard_normal`` read from ``words`` (raw outputs of its bit generator) from
    position ``at``, slow paths included. Returns (x, the position after the words read), or (nan, -1)
    if it needs more words than there are."""
    n = words.shape[0]
    while at < n:
        r = words[at]
        at += 1
        idx = r & _LOW8
        rabs = (r >> _U9) & _LOW52
        x = np.float64(rabs) * _ZIG_W[idx]
        if (r >> _U8) & _U1:
            x = -x
        if rabs < _ZIG_K[idx]:
            return x, at
        if idx == 0:  # the tail beyond r: Marsaglia's exponential method
            while at + 2 <= n:
                xx = -_ZIG_INV_R * math.log1p(-_word_double(words[at]))
                yy = -math.log1p(-_word_double(words[at + 1]))
                at += 2
                if yy + yy > xx * xx:
                    return (-(_ZIG_R + xx) if (rabs >> _U8) & _U1 else _ZIG_R + xx), at
            return np.nan, -1
        if at >= n:
            break
        at += 1
        if (_ZIG_F[idx - 1] - _ZIG_F[idx]) * _word_double(words[at - 1]) + _ZIG_F[idx] < math.exp(-0.5 * x * x):
            return x, at
    return np.nan, -1


@njit(cache=True, error_model="numpy", inline="always")
def _word_uniform(low, high, word):
    """numpy's ``Generator.uniform(low, high)`` of one raw output: low + (high - low) * next_double."""
    return low + (high - low) * _word_double(word)


def _norm3(v) -> float:
    """|v| of a 3-vector as the batched draw sums it (:func:`_unit_normal3`). Not ``np.linalg.norm``: that
    is BLAS's ddot, whose AVX-512 kernel (OpenBLAS on an Intel Xeon here) sums in another order and
    changes the last bit, so the one-at-a-time and the batched draws would differ by the machine."""
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@njit(cache=True, error_model="numpy")
def _unit_normal3(words, at, out):
    """out = three of numpy's ``Generator.normal()`` (0.0 + 1.0 * z, as numpy computes it) divided by
    their norm; the position after them, or -1 if ``words`` runs out."""
    for k in range(3):
        z, at = _word_normal(words, at)
        if at < 0:
            return -1
        out[k] = 0.0 + 1.0 * z
    norm = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])  # _norm3's sum, in order
    for k in range(3):
        out[k] /= norm
    return at


@njit(cache=True, error_model="numpy")
def haar_rotation(q0, q1, q2, q3, out):
    """out (9,) = the rotation (row-major) of the unit quaternion (q0, q1, q2, q3) / |q| (q0 the scalar
    part). Four independent standard normals give a quaternion uniform on the 3-sphere, hence a rotation
    Haar-uniform on SO(3) (Shoemake 1992; the sphere's measure is the double cover's of Haar's). Both
    draws of the ``"global"`` sampler (numpy's calls and the raw words) go through this one function,
    so they agree bit for bit."""
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    w, x, y, z = q0 / n, q1 / n, q2 / n, q3 / n
    out[0], out[1], out[2] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    out[3], out[4], out[5] = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
    out[6], out[7], out[8] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, error_model="numpy")
def _word_attitude(words, limits, Q):
    """The attitude error's draw into Q (9,), row-major, from ``words`` (from position 0); the position
    after it, or -1 if ``words`` runs out. ``limits[5]`` > 0: Haar (4 normals); else a uniform axis (3
    normals) and a uniform angle in [0, limits[0]] (1 uniform)."""
    if limits[5] > 0:
        q = np.empty(4)
        at = 0
        for k in range(4):
            z, at = _word_normal(words, at)
            if at < 0:
                return -1
            q[k] = 0.0 + 1.0 * z  # numpy's Generator.normal(): loc + scale * z
        haar_rotation(q[0], q[1], q[2], q[3], Q)
        return at
    axis = np.empty(3)
    at = _unit_normal3(words, 0, axis)
    if at < 0 or at >= words.shape[0]:
        return -1
    angle = _word_uniform(0.0, limits[0], words[at])
    e = so3.exp_entries(axis[0] * angle, axis[1] * angle, axis[2] * angle)
    for k in range(9):
        Q[k] = e[k]
    return at + 1


@njit(cache=True, error_model="numpy")
def _errors_from_words(words, limits, out):
    """One vehicle's :class:`InitialErrorSampler` draw from its generator's raw outputs ``words``, into
    ``out`` (18,): x, Q (row-major), v, omega. ``limits``: max angle, position radius, velocity, angular
    velocity, 1.0 for the attitude mission (x and v zero), and 1.0 for Haar attitudes (``"global"``).
    Returns the number of words read, or -1 if ``words`` runs out (a normal's slow path reads more than
    one)."""
    direction, Q = np.empty(3), np.empty(9)
    at = _word_attitude(words, limits, Q)
    if at < 0:
        return -1
    at = _unit_normal3(words, at, direction)
    if at < 0 or at + 7 > words.shape[0]:
        return -1
    scale = _word_uniform(0.0, 1.0, words[at]) ** (1 / 3)
    for k in range(3):
        out[k] = direction[k] * limits[1] * scale
        out[12 + k] = _word_uniform(-limits[2], limits[2], words[at + 1 + k])
        out[15 + k] = _word_uniform(-limits[3], limits[3], words[at + 4 + k])
    for q in range(9):
        out[3 + q] = Q[q]
    if limits[4] > 0:
        out[0:3] = 0.0
        out[12:15] = 0.0
    return at + 7


@njit(cache=True, error_model="numpy")
def _errors_from_word_rows(words, limits, out, used):
    """:func:`_errors_from_words` for each row of ``words`` (k, L) into out (k, 18), the words read into used (k,);
    returns how many rows read other than the fewest words (a slow path's more, or -1)."""
    odd = 0
    for j in range(words.shape[0]):
        used[j] = _errors_from_words(words[j], limits, out[j])
        odd += used[j] != _FEWEST_WORDS
    return odd


INITIAL_ERROR_KINDS = ("random", "global")
"""The random initial-error distributions of :class:`InitialErrorSampler`: ``"random"`` (every env's
default) and ``"global"`` (the almost-global tasks': Haar-uniform attitude errors)."""

MAX_ANGULAR_VELOCITY_BOUND = 5.0
"""The largest per-axis angular velocity bound (rad/s) a sampler takes: a draw's norm stays under
sqrt(3) * 5 = 8.7 rad/s, inside the model's 10 rad/s (:data:`auv_gym.missions.INITIAL_ERROR_LIMITS`)."""


class InitialErrorSampler:
    """The random initial-error distributions (drawn with each env's own generator).

    ``kind="random"``, every env's default:

    - attitude error: rotation about a uniformly random axis by an angle uniform in [0, 75 deg]
      (the thesis' Q(0) is a 60.4 deg rotation);
    - position error (SE(3) missions): uniform in a ball of radius 0.15 m;
    - velocity error: each component uniform in [-0.05, 0.05] m/s (thesis: up to 0.045);
    - angular velocity error: each component uniform in [-0.3, 0.3] rad/s (thesis: up to 0.252), or
      [-0.03, 0.03] rad/s for the attitude mission (thesis: up to 0.0252).

    ``kind="global"``, the almost-global tasks': the attitude error is Haar-uniform on SO(3) (a unit
    quaternion from four normals, :func:`haar_rotation`), so its angle t in [0, pi] has the density
    (1 - cos t) / pi: angles near 180 deg are the likeliest, and a rotation by exactly pi about one
    of the three body axes of the potential's saddles (the measure-zero set the law cannot leave) has
    probability zero. The other errors keep the default's ranges.

    ``angular_velocity`` (rad/s, in (0, 5]): the per-axis bound of the angular velocity error instead
    of the default's 0.3 (0.03 on the attitude mission): larger spins to start from, for a basin of
    attraction in the (Q, omega) space rather than at near rest.

    Calling it draws one vehicle's errors with numpy's Generator calls; :meth:`draw` draws many
    vehicles' at once, each exactly as the call would with its generator (the default's draws are
    those of the sampler before ``"global"`` existed, bit for bit).
    """

    max_angle = np.radians(75.0)
    position_radius = 0.15
    velocity = 0.05

    def __init__(self, attitude_only: bool, kind: str = "random", angular_velocity: float | None = None):
        if kind not in INITIAL_ERROR_KINDS:
            raise ValueError(f"kind must be one of {list(INITIAL_ERROR_KINDS)}, got {kind!r}")
        self.attitude_only = attitude_only
        self.kind = kind
        self.angular_velocity = 0.03 if attitude_only else 0.3
        if angular_velocity is not None:
            bound = float(angular_velocity) if isinstance(angular_velocity, int | float | np.floating) else np.nan
            if not 0.0 < bound <= MAX_ANGULAR_VELOCITY_BOUND:
                raise ValueError(f"angular_velocity must be a number in (0, {MAX_ANGULAR_VELOCITY_BOUND:g}] rad/s "
                                 f"(per axis), got {angular_velocity!r}")  # fmt: skip
            self.angular_velocity = bound
        self._limits = np.array([self.max_angle, self.position_radius, self.velocity, self.angular_velocity,
                                 float(attitude_only), float(kind == "global")])  # fmt: skip

    def __call__(self, rng: np.random.Generator) -> dict:
        if self.kind == "global":
            Q = np.empty(9)
            haar_rotation(*rng.normal(size=4).tolist(), Q)
            Q = Q.reshape(3, 3)
        else:
            axis = rng.normal(size=3)
            axis /= _norm3(axis)
            Q = so3.exp(axis * rng.uniform(0.0, self.max_angle))
        direction = rng.normal(size=3)
        direction /= _norm3(direction)
        x = direction * self.position_radius * rng.uniform() ** (1 / 3)
        v = rng.uniform(-self.velocity, self.velocity, size=3)
        omega = rng.uniform(-self.angular_velocity, self.angular_velocity, size=3)
        if self.attitude_only:
            x, v = np.zeros(3), np.zeros(3)
        return {"x": x, "Q": Q, "v": v, "omega": omega}

    def draw(self, rngs, extra: int = 0) -> tuple[dict, np.ndarray]:
        """The errors of ``len(rngs)`` vehicles, vehicle j's drawn with ``rngs[j]`` (distinct generators)
        exactly as calling the sampler draws them: a dict of x (k, 3), Q (k, 3, 3), v (k, 3), omega (k, 3);
        and the ``extra`` raw 64-bit outputs each generator gives next (k, extra) uint64 (the
        disturbances' seeds), drawn with them."""
        out, after = self.draw_rows(rngs, extra)
        part = lambda a, b: np.ascontiguousarray(out[:, a:b])  # noqa: E731
        k = len(rngs)
        return {"x": part(0, 3), "Q": part(3, 12).reshape(k, 3, 3), "v": part(12, 15), "omega": part(15, 18)}, after

    def draw_rows(self, rngs, extra: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`draw` with the errors as rows (k, 18): x, Q (row-major), v, omega."""
        k = len(rngs)
        decode = word_draws()
        by_words = [decode and type(rng.bit_generator) in _RAW64_BIT_GENERATORS for rng in rngs]
        if all(by_words):
            out, after = self._draw_words(rngs, extra)
        else:
            out, after = np.empty((k, 18)), np.empty((k, extra), dtype=np.uint64)
            group = [j for j in range(k) if by_words[j]]
            if group:
                out[group], after[group] = self._draw_words([rngs[j] for j in group], extra)
        for j in (j for j in range(k) if not by_words[j]):  # numpy's own calls
            e = self(rngs[j])
            out[j, 0:3], out[j, 3:12], out[j, 12:15], out[j, 15:18] = e["x"], e["Q"].ravel(), e["v"], e["omega"]
            after[j] = rngs[j].bit_generator.random_raw(extra)
        return out, after

    def _draw_words(self, rngs, extra) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`draw` from raw words, for generators with 64-bit raw outputs: the errors (k, 18) (x, Q
        row-major, v, omega) and the next ``extra`` words (k, extra). Each generator gives the fewest
        words a draw reads, plus ``extra``, in one call; a draw that reads more (a normal's slow path, in
        about 1 draw of 12) takes the words after them."""
        k, width = len(rngs), _FEWEST_WORDS + extra
        words = np.concatenate([rng.bit_generator.random_raw(width) for rng in rngs]).reshape(k, width)
        out, used = np.empty((k, 18)), np.empty(k, dtype=np.int64)
        odd = _errors_from_word_rows(words, self._limits, out, used)
        after = words[:, _FEWEST_WORDS:].copy()
        if not odd:  # (most batches of an autoreset: a few numpy calls fewer)
            return out, after
        for j in np.flatnonzero(used > _FEWEST_WORDS).tolist():  # it read some of the extra words
            after[j] = np.concatenate([words[j, used[j] :], rngs[j].bit_generator.random_raw(used[j] - _FEWEST_WORDS)])
        short = np.flatnonzero(used < 0)
        if short.size:
            self._finish_short(rngs, short, words[short], out, after)
        return out, after

    def _finish_short(self, rngs, short, words, out, after) -> None:
        """The draws of vehicles ``short`` that need more than their ``words``, together: one more word
        each per round, until each is complete (so that no generator runs ahead of numpy's own draw);
        then their ``after`` words, drawn anew."""
        while short.size:
            more = np.array([rngs[j].bit_generator.random_raw() for j in short.tolist()], dtype=np.uint64)
            words = np.concatenate([words, more[:, None]], axis=1)
            sub, used = np.empty((short.size, 18)), np.empty(short.size, dtype=np.int64)
            _errors_from_word_rows(words, self._limits, sub, used)
            done = used >= 0
            out[short[done]] = sub[done]
            for j in short[done].tolist():
                after[j] = rngs[j].bit_generator.random_raw(after.shape[1])
            short, words = short[~done], words[~done]
