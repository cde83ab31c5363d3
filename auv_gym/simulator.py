"""The :class:`Simulator`: the public, Gymnasium-free face of the physics."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numba
import numpy as np
from numba import njit

from . import dynamics as dyn
from . import state as row
from .integrators import DEFAULT_INTEGRATOR, get_integrator
from .params import ODIN, VehicleParams
from .validation import positive_int, positive_number, real_array

# Below this batch size the serial kernel wins: thread start-up costs more than it saves. On two
# (virtual) cores the second thread gained nothing measurable (scripts/bench_simulator.py measures
# both), so the threaded kernel is the default only from four threads up.
PARALLEL_THRESHOLD = 1024
PARALLEL_MIN_THREADS = 4

# From this batch size the kernel advances blocks of dyn.LANES vehicles with vector instructions;
# below it, one vehicle at a time (the same code on one lane). Measured crossover: see
# scripts/bench_simulator.py.
SIMD_MIN_ENVS = 4

STATE_LIMITS = {"b": 1e6, "nu": 100.0, "Omega": 100.0}
"""The state the model accepts (Euclidean norms, m, m/s, rad/s): far beyond what ODIN reaches (about
0.8 m/s at full thrust), near enough that the quadratic drag stays finite in double precision over a
step. :meth:`Simulator.reset` and :meth:`Simulator.set_state` reject states outside it."""

INPUT_LIMIT = dyn.INPUT_LIMIT
"""The largest body force (N) or torque (Nm) per axis the model accepts, about 67 times ODIN's
thrusters; :meth:`Simulator.step` rejects larger inputs (checked in the kernel, with the finiteness
check: they only drive the state out of range)."""

# The state checks run compiled first, with a margin: only a batch that is not plainly inside a limit
# (closer to it than round-off could blur) goes through numpy's check, which decides and names the
# problem; so a batch of many vehicles is checked fast, and the decisions are numpy's.
_CHECK_MARGIN = 1e-12  # relative: far above the few ulps by which the two computations can differ


@njit(cache=True, error_model="numpy", inline="always")
def _rotation_error(A):
    """The largest |A^T A - I| entry and the determinant of A, read as A[i, j] = A[3 * i + j] (9,)."""
    worst = 0.0
    for i in range(3):
        for j in range(3):
            s = A[i] * A[j] + A[3 + i] * A[3 + j] + A[6 + i] * A[6 + j]
            worst = max(worst, abs(s - (1.0 if i == j else 0.0)))
    det = (A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6])
           + A[2] * (A[3] * A[7] - A[4] * A[6]))  # fmt: skip
    return worst, det


@njit(cache=True, error_model="numpy")
def _rotation_bounds(R):
    """The largest |R^T R - I| entry and the smallest determinant over the matrices R (n, 3, 3)."""
    worst, lowest = 0.0, math.inf
    A = np.empty(9)
    for m in range(R.shape[0]):
        for q in range(9):
            A[q] = R[m, q // 3, q % 3]
        error, det = _rotation_error(A)
        worst, lowest = max(worst, error), min(lowest, det)
    return worst, lowest


@njit(cache=True, error_model="numpy")
def _largest_norm(a):
    """The largest Euclidean norm of the rows of a (n, 3) (NaN if a row's is)."""
    peak = 0.0
    for m in range(a.shape[0]):
        r = math.sqrt(a[m, 0] * a[m, 0] + a[m, 1] * a[m, 1] + a[m, 2] * a[m, 2])
        if r != r:
            return r
        peak = max(peak, r)
    return peak


@njit(cache=True, error_model="numpy")
def _set_rows_if_plainly_valid(X, index, rows, b_limit, nu_limit, Omega_limit, attitude_only):
    """X[index[m]] = rows[m] for every m if every row is plainly a state :meth:`Simulator.reset` accepts
    (finite; b, nu, Omega norms inside their limits and R a rotation, each by more than the check's
    margin; nu zero on the attitude-only plant): 1; else nothing changes: 0, or -1 for an index
    outside X."""
    for m in range(rows.shape[0]):
        if not 0 <= index[m] < X.shape[0]:
            return -1
        r = rows[m]
        for q in range(18):
            if not math.isfinite(r[q]):
                return 0
        for at, limit in ((0, b_limit), (12, nu_limit), (15, Omega_limit)):
            if not math.sqrt(r[at] * r[at] + r[at + 1] * r[at + 1] + r[at + 2] * r[at + 2]) <= limit:
                return 0
        if attitude_only and (r[12] != 0.0 or r[13] != 0.0 or r[14] != 0.0):
            return 0
        worst, det = _rotation_error(r[3:12])
        if not (worst <= 1e-9 - _CHECK_MARGIN and det > 0.5):
            return 0
    for m in range(rows.shape[0]):
        X[index[m], :] = rows[m]
    return 1


# The limits below which a state is plainly inside STATE_LIMITS (see _CHECK_MARGIN): b, nu, Omega.
_PLAIN_LIMITS = tuple(STATE_LIMITS[name] * (1.0 - _CHECK_MARGIN) for name in ("b", "nu", "Omega"))


Control = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple]
"""``control(t, b, R, nu, Omega) -> (force, torque)``, batched (N, 3) arrays in, (N, 3) or (3,) out."""


class Simulator:
    """A batch of ``num_envs`` vehicles advanced by one of the integrators of docs/model.md.

    Args:
        params: a :class:`VehicleParams` shared by all vehicles, or a sequence of ``num_envs`` of them
            (one per vehicle, e.g. for model mismatch).
        integrator: registry name (see :data:`auv_gym.integrators.INTEGRATORS`), default ``"rkcg4"``.
        dt: integration step in seconds, > 0.
        num_envs: batch size N >= 1.
        attitude_only: simulate the Chapter 4 plant (translation locked, no drag) instead of 6-DOF.
        parallel: use the multi-threaded kernel; default (None): when num_envs >= 1024 and numba has
            at least 4 threads. Results are identical either way.
        simd: advance the vehicles in blocks of :data:`auv_gym.dynamics.LANES`, vectorised across
            vehicles; default (None): when num_envs >= :data:`SIMD_MIN_ENVS`. Results are identical
            either way (bit for bit).

    State is read through ``b`` (N, 3), ``R`` (N, 3, 3), ``nu`` (N, 3), ``Omega`` (N, 3) and ``t``
    (seconds since reset). Inputs are body-frame force and torque; ``current`` sets the inertial
    velocity of the water: the drag and the added-mass terms act on the velocity relative to it
    (docs/model.md).

    Example::

        sim = Simulator(ODIN, integrator="rkcg4", dt=0.01, num_envs=1)
        sim.reset(np.zeros((1, 3)), np.eye(3)[None], np.zeros((1, 3)), np.zeros((1, 3)))
        sim.step(np.array([[10.0, 0, 0]]), np.zeros((1, 3)), n_steps=100)   # 1 s of 10 N surge
    """

    def __init__(
        self,
        params: VehicleParams | Sequence[VehicleParams] = ODIN,
        integrator: str = DEFAULT_INTEGRATOR,
        dt: float = 0.01,
        num_envs: int = 1,
        attitude_only: bool = False,
        parallel: bool | None = None,
        simd: bool | None = None,
    ):
        num_envs = positive_int(num_envs, "num_envs")
        dt = positive_number(dt, "dt", "s")
        self.method = get_integrator(integrator)
        if self.method.attitude_only and not attitude_only:
            raise ValueError(
                f"integrator {integrator!r} integrates only the attitude-only plant; "
                "pass attitude_only=True or choose one of rkcg4, cg3, cg4, rk4"
            )
        self.num_envs = int(num_envs)
        self.dt = float(dt)
        self.attitude_only = bool(attitude_only)
        self._X = np.zeros((self.num_envs, dyn.STATE_SIZE))  # updated in place only: the view below stays valid
        self._X_view = self._X.view()
        self._X_view.flags.writeable = False
        self._X[:, row.R] = np.eye(3).ravel()
        self._current = np.zeros((self.num_envs, 3))
        self.set_params(params)
        self.t = 0.0
        if parallel is None:
            parallel = self.num_envs >= PARALLEL_THRESHOLD and numba.get_num_threads() >= PARALLEL_MIN_THREADS
        if simd is None:
            simd = self.num_envs >= SIMD_MIN_ENVS
        self._input_shape = (self.num_envs, 3)
        # The fused kernel (compiled for this plant, method and layout) and its method-specific
        # arguments (between the params and n_steps), fixed at construction so the hot path does not
        # rebuild them.
        m = self.method
        simd, parallel = bool(simd), bool(parallel)
        self._n_chunks = min(dyn.block_count(self.num_envs, simd), 64) if parallel else 1
        if m.kind == "cf":
            self._advance = dyn.cf_advance(self.attitude_only, m.lie, simd, parallel)
            self._method_args = (m.T, self.dt)
        else:
            self._advance = dyn.lgvi_advance(m.thesis_variant, simd, parallel)
            self._method_args = (self.dt,)

    # ------------------------------------------------------------------ configuration

    @property
    def integrator(self) -> str:
        """Name of the integrator in use."""
        return self.method.name

    def set_params(self, params: VehicleParams | Sequence[VehicleParams], index=None) -> None:
        """Set the vehicle parameters of all vehicles, or of the vehicles selected by ``index``."""
        if isinstance(params, VehicleParams):
            rows = params.packed()[None]
        else:
            params = list(params) if isinstance(params, Sequence) else params
            if not isinstance(params, list) or not params:
                raise ValueError(f"params must be a VehicleParams or a non-empty sequence of them, got {params!r}")
            if not all(isinstance(p, VehicleParams) for p in params):
                raise ValueError("params must be a VehicleParams or a sequence of VehicleParams")
            rows = np.stack([p.packed() for p in params])
        if index is None:
            if rows.shape[0] not in (1, self.num_envs):
                raise ValueError(f"params: expected 1 or num_envs={self.num_envs} entries, got {rows.shape[0]}")
            self._P = np.array(rows, order="C")  # a writable copy, as below: one compiled signature
            return
        if self._P.shape[0] == 1:
            self._P = np.repeat(self._P, self.num_envs, axis=0)
        self._P[index] = rows

    def set_param_rows(self, rows, index) -> None:
        """Set the packed parameter rows (k, P), laid out as :meth:`VehicleParams.packed`, of the k
        vehicles selected by ``index``. For callers that derive rows from validated parameters (the
        model mismatch, drawn at every reset) and would otherwise build a VehicleParams per draw; rows
        are checked for shape and finiteness only."""
        rows = np.asarray(rows, dtype=np.float64)
        if self._P.shape[0] == 1:
            self._P = np.repeat(self._P, self.num_envs, axis=0)
        shape = self._P[index].shape
        if rows.shape != shape or not np.isfinite(rows).all():
            raise ValueError(f"rows must be a finite array of shape {shape}, got {rows.shape}")
        self._P[index] = rows

    def params_array(self) -> np.ndarray:
        """Packed parameters, one row per vehicle (N, P) (a copy)."""
        return np.broadcast_to(self._P, (self.num_envs, self._P.shape[1])).copy()

    @property
    def current(self) -> np.ndarray:
        """Inertial water velocity per vehicle (N, 3), m/s."""
        return self._current.copy()

    @current.setter
    def current(self, value) -> None:
        self._current[:] = self._vectors(value, "current")

    # ------------------------------------------------------------------ state

    def reset(self, b=None, R=None, nu=None, Omega=None, t: float = 0.0, index=None) -> None:
        """Set the state (all vehicles, or those selected by ``index``); omitted parts are zero / I.

        Shapes: b, nu, Omega (N, 3) or (3,); R (N, 3, 3) or (3, 3), a rotation matrix to 1e-9.
        For ``attitude_only`` simulators, b is kept as given and nu must be zero.
        """
        X = self._X if index is None else self._X[index]
        n = X.shape[0] if X.ndim == 2 else 1
        new = np.zeros((n, dyn.STATE_SIZE))
        new[:, row.B] = 0.0 if b is None else self._vectors(b, "b", n)
        Rm = np.broadcast_to(np.eye(3), (n, 3, 3)) if R is None else self._rotations(R, "R", n)
        new[:, row.R] = Rm.reshape(n, 9)
        new[:, row.NU] = 0.0 if nu is None else self._vectors(nu, "nu", n)
        new[:, row.OMEGA] = 0.0 if Omega is None else self._vectors(Omega, "Omega", n)
        for name, part in (("b", new[:, row.B]), ("nu", new[:, row.NU]), ("Omega", new[:, row.OMEGA])):
            self._check_limit(part, name, STATE_LIMITS[name])
        if self.attitude_only and np.any(new[:, row.NU] != 0):
            raise ValueError("nu must be zero for an attitude_only simulator (translation is locked)")
        if not (np.isscalar(t) and np.isfinite(t)):
            raise ValueError(f"t must be a finite number of seconds, got {t!r}")
        if index is None:
            self._X[:] = new
        else:
            self._X[index] = new.reshape(self._X[index].shape)
        self.t = float(t)

    def reset_rows(self, rows, index) -> None:
        """:meth:`reset` of the distinct vehicles ``index`` (k,) int64 to packed states ``rows`` (k, 18)
        (laid out as :meth:`get_state`), with its checks: one compiled pass over the rows, and
        :meth:`reset` itself, which decides and names the problem, for a batch not plainly inside the
        model's range. For callers that build packed states (the envs' batched autoreset)."""
        if not (rows.__class__ is np.ndarray and rows.dtype == np.float64 and rows.flags.c_contiguous):
            rows = np.ascontiguousarray(rows, dtype=np.float64)
        if not (index.__class__ is np.ndarray and index.dtype == np.int64):
            index = np.asarray(index, dtype=np.int64)
        if not (rows.ndim == 2 and rows.shape == (index.shape[0], dyn.STATE_SIZE) and index.ndim == 1):
            raise ValueError(f"rows must have shape (len(index), {dyn.STATE_SIZE}), got {rows.shape}")
        written = _set_rows_if_plainly_valid(self._X, index, rows, *_PLAIN_LIMITS, self.attitude_only)
        if written == 1:
            self.t = 0.0
            return
        if written < 0:
            raise ValueError(f"index must hold vehicle indices in [0, {self.num_envs}), got {index.tolist()}")
        k = rows.shape[0]
        self.reset(rows[:, row.B], rows[:, row.R].reshape(k, 3, 3), rows[:, row.NU], rows[:, row.OMEGA], index=index)

    def get_state(self) -> np.ndarray:
        """The packed state (N, 18): b, R (row-major), nu, Omega (a copy)."""
        return self._X.copy()

    @property
    def state_array(self) -> np.ndarray:
        """The packed state (N, 18), laid out as :meth:`get_state`, as a read-only view (no copy).

        For loops that read every vehicle's state each step (the envs' observation kernel); change
        the state through :meth:`reset` or :meth:`set_state`."""
        return self._X_view

    def set_state(self, X) -> None:
        """Restore a packed state from :meth:`get_state`: checked like :meth:`reset` (finite, within
        :data:`STATE_LIMITS`, each R a rotation) before anything changes."""
        X = real_array(X, "state", self._X.shape)
        self._rotations(X[:, row.R].reshape(-1, 3, 3), "state's R", self.num_envs)
        for name, part in (("b", X[:, row.B]), ("nu", X[:, row.NU]), ("Omega", X[:, row.OMEGA])):
            self._check_limit(part, f"state's {name}", STATE_LIMITS[name])
        self._X[:] = X

    @property
    def b(self) -> np.ndarray:
        """Inertial positions (N, 3), m."""
        return self._X[:, row.B].copy()

    @property
    def R(self) -> np.ndarray:
        """Attitudes (N, 3, 3), body to inertial."""
        return self._X[:, row.R].reshape(self.num_envs, 3, 3).copy()

    @property
    def nu(self) -> np.ndarray:
        """Body translational velocities (N, 3), m/s."""
        return self._X[:, row.NU].copy()

    @property
    def Omega(self) -> np.ndarray:
        """Body angular velocities (N, 3), rad/s."""
        return self._X[:, row.OMEGA].copy()

    def state(self) -> dict:
        """The current state as a dict of copies: b, R, nu, Omega, t."""
        return {"b": self.b, "R": self.R, "nu": self.nu, "Omega": self.Omega, "t": self.t}

    # ------------------------------------------------------------------ stepping

    def step(self, force, torque, n_steps: int = 1, states=None) -> None:
        """Advance ``n_steps`` steps of ``dt`` with body ``force`` and ``torque`` (N, 3) held.

        ``states``: an optional (n_steps, N, 18) C-contiguous float64 array into which the kernel
        writes the packed state after each step (laid out as :meth:`get_state`), in the same call: for
        a caller that needs the states between steps (the estimated envs' sensors) without a call per
        step. The states are those of ``n_steps`` single steps, bit for bit.

        Raises ``ValueError`` (state unchanged) for wrong shapes or non-finite inputs.
        """
        # Hot path (a control loop calls this every step): exact-type checks first, the full
        # validation only when they fail. Finiteness is checked inside the kernel.
        if n_steps.__class__ is not int or n_steps < 1:
            if not (isinstance(n_steps, int | np.integer) and n_steps >= 1):
                raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
            n_steps = int(n_steps)
        given_force, given_torque = force, torque
        if force.__class__ is not np.ndarray or force.shape != self._input_shape or force.dtype != np.float64:
            force = self._kernel_input(force, "force")
        if torque.__class__ is not np.ndarray or torque.shape != self._input_shape or torque.dtype != np.float64:
            torque = self._kernel_input(torque, "torque")
        if states is None:
            done = self._advance(self._X, force, torque, self._current, self._P, *self._method_args, n_steps,
                                 self._n_chunks)  # fmt: skip
        else:
            self._check_states_buffer(states, n_steps)
            done = self._advance(self._X, force, torque, self._current, self._P, *self._method_args, n_steps,
                                 self._n_chunks, states)  # fmt: skip
        if not done:
            # The kernel changed nothing: say which input, as given, is non-finite or out of range.
            for name, value in (("force", given_force), ("torque", given_torque)):
                value = self._vectors(value, name)
                if not np.abs(value).max() <= INPUT_LIMIT:
                    raise ValueError(f"{name} must be at most {INPUT_LIMIT:g} (N or Nm) per axis, the range the "
                                     f"model accepts; got {np.abs(value).max():.3g}")  # fmt: skip
        self.t += n_steps * self.dt

    def _check_states_buffer(self, states, n_steps) -> None:
        """Refuse a ``states`` buffer that :meth:`step`'s kernel cannot write as it is."""
        shape = (n_steps, self.num_envs, dyn.STATE_SIZE)
        if not (states.__class__ is np.ndarray and states.shape == shape and states.dtype == np.float64
                and states.flags.c_contiguous and states.flags.writeable):  # fmt: skip
            raise ValueError(f"states must be a writeable C-contiguous float64 array of shape {shape} (n_steps, "
                             f"num_envs, {dyn.STATE_SIZE}), got {getattr(states, 'shape', states)!r}")  # fmt: skip

    def kernel_parts(self) -> tuple:
        """``(advance, X, current, P, method_args)``: what :meth:`step` hands its compiled kernel, for
        a compiled caller that advances the vehicles itself (the envs' fused step of one vehicle):
        ``advance(X, force, torque, current, P, *method_args, n_steps, 1)`` updates the state X (N, 18)
        in place (serial layout only: check ``n_chunks == 1``), or returns False, changing nothing,
        for an input that is not finite or over :data:`INPUT_LIMIT` (call :meth:`step` then: it names
        it). The caller adds ``n_steps * dt`` to :attr:`t`, as :meth:`step` does. P may be replaced by
        :meth:`set_params`: take the parts anew for each call."""
        return self._advance, self._X, self._current, self._P, self._method_args

    @property
    def n_chunks(self) -> int:
        """The work units the kernel splits the blocks into (1: the serial kernel)."""
        return self._n_chunks

    def step_control(self, control: Control, n_steps: int = 1) -> None:
        """Advance ``n_steps`` steps with a continuous-time input ``control(t, b, R, nu, Omega)``.

        The control is evaluated at every integrator stage (its stage time and stage state), so a
        continuous-time law is simulated without sampling error. For the LGVIs it is evaluated at
        t_k and at t_{k+1} with R_{k+1} and a predicted Omega_{k+1} (``lgvi``: J^-1 F^T (Pi_k + h tau_k),
        second-order accurate; ``lgvi-thesis``: Omega_k, as in the thesis' (8.11)).
        """
        if not (isinstance(n_steps, int | np.integer) and n_steps >= 1):
            raise ValueError(f"n_steps must be an integer >= 1, got {n_steps!r}")
        if not callable(control):
            raise ValueError(f"control must be callable as control(t, b, R, nu, Omega), got {control!r}")
        for _ in range(int(n_steps)):
            if self.method.kind == "cf":
                self._cf_step_control(control)
            else:
                self._lgvi_step_control(control)
            self.t += self.dt

    # The stage-by-stage drivers hold the whole batch as one structure-of-arrays block (one column per
    # vehicle, as the kernels read it); the control sees rows (N, 3) as everywhere else.

    def _eval_control(self, control, t, Xc) -> np.ndarray:
        """The inputs (9, N) at time t and block state Xc (18, N)."""
        n = Xc.shape[1]
        X = Xc.T
        out = control(t, X[:, row.B], X[:, row.R].reshape(n, 3, 3), X[:, row.NU], X[:, row.OMEGA])
        if not (isinstance(out, tuple | list) and len(out) == 2):
            raise ValueError("control must return a pair (force, torque)")
        U = np.empty((dyn.INPUT_SIZE, n))
        U[6:9] = self._current.T
        U[0:3] = self._vectors(out[0], "force returned by control", n).T
        U[3:6] = self._vectors(out[1], "torque returned by control", n).T
        return U

    def _params_block(self) -> np.ndarray:
        return np.array(np.broadcast_to(self._P, (self.num_envs, self._P.shape[1])).T, order="C")  # writable copy

    def _cf_step_control(self, control) -> None:
        m, h, N = self.method, self.dt, self.num_envs
        S = m.stages
        K = np.empty((S, dyn.RATES_SIZE, N))
        X0 = np.ascontiguousarray(self._X.T)
        Xs = np.empty_like(X0)
        P = self._params_block()
        for i in range(S):
            dyn.cf_stage_state(i, X0, Xs, m.T, m.lie, h, K)
            U = self._eval_control(control, self.t + m.c[i] * h, Xs)
            dyn.cf_stage_rates(i, Xs, U, P, self.attitude_only, m.lie, K)
        dyn.cf_stage_state(S, X0, Xs, m.T, m.lie, h, K)
        self._X[:] = Xs.T

    def _lgvi_step_control(self, control) -> None:
        h, thesis = self.dt, self.method.thesis_variant
        X0 = np.ascontiguousarray(self._X.T)
        P = self._params_block()
        U = self._eval_control(control, self.t, X0)
        X_new = np.empty_like(X0)
        F = np.empty((9, self.num_envs))
        dyn.lgvi_begin(X0, U, P, h, thesis, X_new, F)
        U_next = self._eval_control(control, self.t + h, X_new)
        dyn.lgvi_end(X0, X_new, U, U_next, P, h, thesis, F)
        self._X[:] = X_new.T

    # ------------------------------------------------------------------ validation helpers

    def _kernel_input(self, a, name) -> np.ndarray:
        """A validated (N, 3) or shared (1, 3) float64 array for the fused kernel."""
        if a.__class__ is np.ndarray and a.shape == (3,) and a.dtype == np.float64:
            return a.reshape(1, 3)  # one input for every vehicle (finiteness: checked in the kernel)
        a = self._vectors(a, name)
        return np.ascontiguousarray(a[:1] if a.strides[0] == 0 else a)

    def _vectors(self, a, name, n=None) -> np.ndarray:
        n = self.num_envs if n is None else n
        return np.broadcast_to(real_array(a, name, (n, 3), also=((3,),), copy=False), (n, 3))

    @staticmethod
    def _check_limit(a, name, limit) -> None:
        """Raise if a row of ``a`` (…, 3) has a norm over ``limit`` (the model's accepted range)."""
        a = np.asarray(a)
        if a.ndim == 2 and a.dtype == np.float64 and _largest_norm(a) <= limit * (1.0 - _CHECK_MARGIN):
            return  # plainly inside (NaN is not)
        peak = float(np.linalg.norm(a, axis=-1).max(initial=0.0))
        if peak > limit:
            raise ValueError(f"{name} must have norm <= {limit:g} (the range the model accepts), got {peak:.3g}")

    def _rotations(self, R, name, n) -> np.ndarray:
        R = np.asarray(R, dtype=np.float64)
        if R.shape not in ((n, 3, 3), (3, 3)):
            raise ValueError(f"{name} must have shape ({n}, 3, 3) or (3, 3), got {R.shape}")
        if not np.all(np.isfinite(R)):
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        R = np.broadcast_to(R, (n, 3, 3))
        worst, lowest = _rotation_bounds(R)
        if worst <= 1e-9 - _CHECK_MARGIN and lowest > 0.5:  # plainly rotations: numpy's check would pass
            return R
        err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max()
        if err > 1e-9 or np.any(np.linalg.det(R) < 0):
            raise ValueError(
                f"{name} must be rotation matrices (R^T R = I to 1e-9, det +1); max |R^T R - I| = {err:.2e}. "
                "Use auv_gym.so3.project to project onto SO(3)."
            )
        return R
