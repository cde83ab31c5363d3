"""The vectorised (structure-of-arrays) kernel against the scalar one and against the previous kernel.

The kernel advances blocks of ``dynamics.LANES`` vehicles with the same per-lane scalar code as a
block of one, without fastmath (no FMA contraction, no reassociation), so every comparison here is
expected to be exact; the tolerances say what the issue requires (1e-12) and the measured gap is 0.
"""

import numpy as np
import pytest

from auv_gym import INTEGRATORS, ODIN, Simulator, so3
from auv_gym.dynamics import LANES

from .kernel_cases import initial_batch, param_variants, run_cases

REFERENCE = "tests/data/kernel_reference.npz"


@pytest.mark.parametrize("simd", [True, False])
def test_kernel_equals_the_previous_kernel_bit_for_bit(simd):
    """Zero current: every integrator, held and stage-by-stage inputs, per-vehicle parameters, the
    sin/cos branch of exp included, gives exactly the final states of the scalar kernel of commit
    57a4d6b (tests/kernel_cases.py). The thesis figures depend on this."""
    ref = np.load(REFERENCE)
    out = run_cases(simd=simd)
    assert sorted(out) == sorted(ref.files)
    for key in ref.files:
        assert np.array_equal(out[key], ref[key]), (key, np.abs(out[key] - ref[key]).max())


def advance(name, simd, parallel=False, n=2 * LANES + 5, n_steps=30, attitude_only=None):
    """A batch with per-vehicle parameters and currents, spinning fast enough in places for exp's
    sin/cos branch, advanced by one fused call; returns the final packed states."""
    attitude_only = INTEGRATORS[name].attitude_only if attitude_only is None else attitude_only
    variants = param_variants()
    rng = np.random.default_rng(3)
    sim = Simulator(
        [variants[i % len(variants)] for i in range(n)],
        integrator=name,
        num_envs=n,
        attitude_only=attitude_only,
        simd=simd,
        parallel=parallel,
    )
    b, R, nu, Om, f, tq = initial_batch(seed=1, attitude_only=attitude_only)
    k = np.arange(n) % len(b)
    sim.reset(b[k], R[k], nu[k], Om[k])
    if not attitude_only:
        sim.current = 0.4 * rng.normal(size=(n, 3))
    sim.step(f[k], tq[k], n_steps=n_steps)
    return sim.get_state()


@pytest.mark.parametrize("name", list(INTEGRATORS) + ["rkcg4-attitude"])
def test_simd_equals_scalar_kernel(name):
    """Blocks of LANES vehicles (two full blocks and a partial one) against one vehicle at a time,
    with per-vehicle parameters and currents: equal to 1e-12 (measured: identical)."""
    attitude_only = True if name == "rkcg4-attitude" else None
    name = name.replace("-attitude", "")
    simd = advance(name, simd=True, attitude_only=attitude_only)
    scalar = advance(name, simd=False, attitude_only=attitude_only)
    assert np.abs(simd - scalar).max() <= 1e-12
    assert np.array_equal(simd, scalar)


@pytest.mark.parametrize(("name", "simd"), [("rkcg4", True), ("lgvi", False)])
def test_threaded_kernel_equals_serial(name, simd):
    """The threaded kernel splits the blocks among threads; each block's arithmetic is unchanged. The split
    (a ``prange`` over chunks of blocks) is the same code for either layout and kernel family, so one
    layout per family covers it: each threaded variant is a compile of 40-90 s on the CI machine."""
    assert np.array_equal(advance(name, simd, parallel=True), advance(name, simd, parallel=False))


def test_a_vehicle_does_not_depend_on_its_block():
    """A vehicle's path is the same alone and as any lane of a block (its neighbours differ)."""
    batch = advance("rkcg4", simd=True)
    for i in (0, LANES - 1, LANES, 2 * LANES + 4):
        variants = param_variants()
        b, R, nu, Om, f, tq = initial_batch(seed=1)
        k = i % len(b)
        one = Simulator(variants[i % len(variants)], num_envs=1, simd=False)
        one.reset(b[k], R[k], nu[k], Om[k])
        one.current = 0.4 * np.random.default_rng(3).normal(size=(batch.shape[0], 3))[i]
        one.step(f[k], tq[k], n_steps=30)
        assert np.array_equal(one.get_state()[0], batch[i])


def test_large_rotation_steps_take_the_trigonometric_branch_per_lane():
    """One lane with h |Omega| far beyond the series' range (0.37 rad) among slow ones: only that
    lane's exponentials are redone with sin/cos, and the lane follows exactly its lone path."""
    free = ODIN.replace(buoyancy=ODIN.weight, r_cb=(0, 0, 0), drag=(0,) * 6)
    Om = np.full((LANES, 3), 0.01)
    Om[5] = [3.0, -2.0, 1.0]
    block = Simulator(free, num_envs=LANES, dt=0.1, attitude_only=True, simd=True)
    block.reset(Omega=Om)
    block.step(np.zeros(3), np.zeros(3), n_steps=10)
    one = Simulator(free, num_envs=1, dt=0.1, attitude_only=True, simd=False)
    one.reset(Omega=Om[5])
    one.step(np.zeros(3), np.zeros(3), n_steps=10)
    assert np.array_equal(one.get_state()[0], block.get_state()[5])
    assert so3.orthogonality_error(block.R).max() < 1e-14  # exact exponentials: R stays on SO(3)


def _batch(name, simd, attitude_only):
    """advance()'s batch (per-vehicle parameters and currents, some spinning fast), not yet stepped,
    and its held inputs."""
    variants = param_variants()
    n = 2 * LANES + 5
    sim = Simulator([variants[i % len(variants)] for i in range(n)], integrator=name, num_envs=n,
                    attitude_only=attitude_only, simd=simd, parallel=False)  # fmt: skip
    b, R, nu, Om, f, tq = initial_batch(seed=1, attitude_only=attitude_only)
    k = np.arange(n) % len(b)
    sim.reset(b[k], R[k], nu[k], Om[k])
    if not attitude_only:
        sim.current = 0.4 * np.random.default_rng(3).normal(size=(n, 3))
    return sim, f[k], tq[k]


@pytest.mark.parametrize(("name", "simd"), [("rkcg4", True), ("rkcg4", False), ("lgvi", True)])
def test_recorded_states_are_the_single_steps(name, simd):
    """``step(n_steps=k, states=buffer)`` (one kernel call, the estimated envs' physics) writes into
    buffer[j] exactly the state that j + 1 single-step calls reach, and ends where they end (bit for
    bit: the recording only copies the lanes out). Both kernel families; the vectorised layout and the
    one-lane one for the explicit kernel (each a compile of its own: the threaded kernel's recording
    is the same copy inside the same chunk loop, left to test_threaded_kernel_equals_serial's split)."""
    attitude_only = INTEGRATORS[name].attitude_only
    fused, f, tq = _batch(name, simd, attitude_only)
    single, _, _ = _batch(name, simd, attitude_only)
    buffer = np.full((7, fused.num_envs, 18), np.nan)
    fused.step(f, tq, n_steps=7, states=buffer)
    for j in range(7):
        single.step(f, tq)
        assert np.array_equal(buffer[j], single.get_state()), j
    assert np.array_equal(fused.get_state(), single.get_state())


def test_a_states_buffer_of_the_wrong_shape_is_refused():
    """A states buffer that the kernel cannot write as it is gets a ValueError naming it, nothing stepped."""
    sim = Simulator(num_envs=2)
    with pytest.raises(ValueError, match="states must be a writeable C-contiguous float64 array of shape"):
        sim.step(np.zeros(3), np.zeros(3), n_steps=3, states=np.zeros((2, 2, 18)))
    assert np.array_equal(sim.get_state()[:, 3:12], np.tile(np.eye(3).ravel(), (2, 1)))
