"""One documented tuning procedure for the model-based baselines (geometric, PID and geometric-integral gains).

Procedure (the same for both): the cross-entropy method in log-gain space. The objective is the mean
episode return of the env (the reward RL agents maximise, effort term included) over the *training*
seeds ``TRAIN_SEEDS`` only; the evaluation seeds (``baselines.evaluation.DEFAULT_EVAL_SEEDS``) are
never seen. Each iteration draws ``population`` log-gain vectors from a Gaussian (mean = current
best estimate, starting at the thesis' gains for the geometric law and at the PIDGains defaults for
PID, std ``sigma0`` shrinking by the elites' spread), scores them, and refits the Gaussian to the
best ``elite`` of them. The best candidate ever scored is returned.

On the SE(3) missions both searches have six dimensions (attitude: below). PID: its six gains.
Geometric: one log-scale per gain matrix (L_nu, L_Omega, N, K) applied to the thesis' matrices (which
keeps their axis proportions), and the two ratios of K, parameterised as k2 = k1 (1 + exp r1),
k3 = k2 (1 + exp r2) so that 0 < k1 < k2 < k3 holds by construction; positivity holds by the log.

Geometric-integral (:mod:`baselines.policies.geometric_integral`): the geometric vector plus the logs
of two integral rates (1/s), K_ix = r_x N and K_iQ = r_Q I (the reciprocal integral times of the
position and attitude springs); it starts from the *tuned* geometric gains and r_x = r_Q =
``INTEGRAL_RATE0``, so its first candidate is the tuned geometric law with slow integral action.

The attitude mission (the SO(3) law on the attitude-only plant) is tuned on its first 60 s
(:data:`MISSION_ENV_OPTIONS`), and the entries of each vector that its plant never reads are held
fixed (:data:`INERT_ON_ATTITUDE`): the geometric search has four dimensions there, PID's three.

Second edition (``method="optuna"``, :func:`optuna_search`): the same vectors, starts and objective, searched
by Optuna's CMA-ES sampler within a budget stated as trials x seeds per trial (default 32 x 3, as RL's
32 trials x 3 training seeds): each trial is one gain set scored on the first ``seeds_per_trial`` training
seeds. docs/tuning.md gives the procedure, the budget in env steps, episodes and wall time, and the
comparison with the CEM on held-out seeds.

The NMPC (:func:`tune_nmpc`, ``auv-gym tune --controllers nmpc --method optuna``): the same Optuna search, budget
and objective over its settings, not gains (:func:`nmpc_search_space`: log terminal weight, log effort scale,
log pseudo-Huber delta, horizon, log step; the RK4 substeps follow the step), into its own file (docs/nmpc.md).

Vehicles (``vehicle``): ODIN's episodes are the ``AUV*`` ids'; another vehicle's are its registered ids'
(the BlueROV2 ids: thruster mode, the controllers' wrench through the allocator), and its results go to its
own tables (:func:`auv_gym.control.vehicle_table`).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from auv_gym.control import (
    DEFAULT_VEHICLE,
    TUNED_TABLES,
    VEHICLE_TABLES,
    GeometricGains,
    tuned_entry,
    tuned_table,
)
from auv_gym.envs.registry import ENV_IDS, ENVS, make_core
from auv_gym.missions import get_mission
from auv_gym.validation import positive_int
from auv_gym.vehicles import get_vehicle

from ..io import provenance, write_atomic
from ..policies.allocated import ThrusterAllocation
from ..policies.geometric import GeometricController
from ..policies.geometric_integral import GeometricIntegralController, GeometricIntegralGains
from ..policies.pid import PIDController, PIDGains
from .evaluation import run_episodes
from .worlds import NOMINAL_NAMES

TRAIN_SEEDS = tuple(range(8))


def geometric_to_vector(g: GeometricGains, base: GeometricGains) -> np.ndarray:
    """(log scales of L_nu, L_Omega, N, K relative to ``base``, log(k2/k1 - 1), log(k3/k2 - 1))."""
    k = g.K * g.phi_slope
    scale = lambda a, b: np.log(np.trace(a) / np.trace(b))  # noqa: E731
    return np.array([
        scale(g.L_nu, base.L_nu), scale(g.L_Omega, base.L_Omega), scale(g.N, base.N),
        np.log(k.sum() / (base.K * base.phi_slope).sum()), np.log(k[1] / k[0] - 1), np.log(k[2] / k[1] - 1),
    ])  # fmt: skip


def vector_to_geometric(z: np.ndarray, base: GeometricGains) -> GeometricGains:
    e = np.exp(z)
    ratios = np.array([1.0, 1 + e[4], (1 + e[4]) * (1 + e[5])])
    K = ratios * e[3] * (base.K * base.phi_slope).sum() / ratios.sum()
    # phi_slope is folded into K (only their product enters the law), so it is 1 here.
    return GeometricGains(L_nu=base.L_nu * e[0], L_Omega=base.L_Omega * e[1], N=base.N * e[2], K=K, phi_slope=1.0)


INTEGRAL_RATE0 = 0.1
"""Starting integral rate (1/s) of both springs: integral time 10 s, the PID defaults' ki/kp."""


def geometric_integral_to_vector(g: GeometricIntegralGains, base: GeometricGains) -> np.ndarray:
    """The geometric vector of ``g`` followed by (log r_x, log r_Q), r_x = tr K_ix / tr N, r_Q = tr K_iQ / 3."""
    rates = np.log([np.trace(g.K_ix) / np.trace(g.N), np.trace(g.K_iQ) / 3])
    return np.concatenate([geometric_to_vector(g, base), rates])


def vector_to_geometric_integral(z: np.ndarray, base: GeometricGains) -> GeometricIntegralGains:
    geometric = vector_to_geometric(z[:6], base)
    r_x, r_Q = np.exp(z[6:8])
    return GeometricIntegralGains.from_geometric(geometric, K_ix=r_x * geometric.N, K_iQ=r_Q * np.eye(3))


def pid_to_vector(g: PIDGains) -> np.ndarray:
    return np.log(np.array([g.kp_force, g.kd_force, g.ki_force, g.kp_torque, g.kd_torque, g.ki_torque]))


def vector_to_pid(z: np.ndarray) -> PIDGains:
    return PIDGains(*np.exp(z).tolist())


def mean_return(policy, env_id, seeds, env_kwargs=None) -> float:
    """The mean episode return of ``policy`` on ``env_id`` over ``seeds`` (one batched run)."""
    return float(run_episodes(policy, env_id, seeds, env_kwargs)["return"].mean())


def cross_entropy(objective, z0, sigma0=1.5, population=16, elite=4, iterations=8, seed=0, progress=None,
                  fixed=()):  # fmt: skip
    """Maximise ``objective(z)`` by the cross-entropy method; returns (best z, best value, history).
    The entries ``fixed`` (indices) are held at ``z0``: every candidate has them, so they are not searched."""
    rng = np.random.default_rng(seed)
    free = np.ones(len(z0), dtype=bool)
    free[list(fixed)] = False
    mean, std = np.array(z0, dtype=float), np.where(free, float(sigma0), 0.0)
    best_z, best = mean.copy(), objective(mean)
    history = [best]
    for it in range(iterations):
        Z = mean + std * rng.normal(size=(population, len(z0)))
        scores = np.array([objective(z) for z in Z])
        order = np.argsort(scores)[::-1]
        if scores[order[0]] > best:
            best, best_z = float(scores[order[0]]), Z[order[0]].copy()
        top = Z[order[:elite]]
        mean = np.where(free, top.mean(axis=0), z0)  # fixed entries stay exact (a mean of copies may round)
        std = np.where(free, np.maximum(top.std(axis=0), 0.05), 0.0)
        history.append(best)
        if progress:
            progress(f"  iteration {it + 1}/{iterations}: best mean return {best:.2f}")
    return best_z, best, history


MISSION_ENV_OPTIONS = {"attitude": {"duration": 60.0}}
"""Env options of a mission's tuning episodes: the attitude mission is tuned on its first 60 s (1,200
steps instead of 12,000), the episode the benchmark (``sweeps/benchmark.yml``) evaluates."""

INERT_ON_ATTITUDE = {"geometric": (0, 2), "geometric-integral": (0, 2, 6), "pid": (0, 1, 2)}
"""Entries of each gains vector that the attitude-only plant never reads (translation is locked): the
geometric law's L_nu and N scales, the integral law's position rate r_x, PID's three force gains. The
tuner holds them at their start (:func:`cross_entropy`'s ``fixed``), so that it searches only what acts
and ships those gains at their start values (to round-off)."""


OPTUNA_TRIALS = 32
"""The Optuna search's default trials: RL's searches' 32 (issue 27: one budget in trials x seeds for all)."""

OPTUNA_SEEDS_PER_TRIAL = 3
"""The Optuna search's default seeds per trial: each trial's gain set is scored on the first 3 training
seeds, one episode each, as an RL trial trains 3 seeds (docs/tuning.md argues the correspondence)."""

OPTUNA_SIGMA0 = 1.5
"""The CMA-ES start's standard deviation in log-gain space: the CEM's ``sigma0``. The search box is the start
+- 3 sigma0 on each free entry (a factor e^4.5 = 90 either way), which makes it CMA-ES' default (box / 6)."""

METHODS = ("cem", "gradient", "optuna")
"""``tune_all``'s methods: the first edition's CEM, the JAX gradient (geometric law), Optuna's CMA-ES."""


def optuna_search(objective, z0, trials=OPTUNA_TRIALS, fixed=(), seed=0, population=None, progress=None,
                  bounds=None):  # fmt: skip
    """Maximise ``objective(z)`` with Optuna's CMA-ES sampler (``optuna.samplers.CmaEsSampler``) in
    ``trials`` evaluations, the first at ``z0``; returns (best z, best value, history: the best value after
    each trial). The entries ``fixed`` (indices) stay at ``z0``; the free ones range over z0 +- 3
    :data:`OPTUNA_SIGMA0`, or over ``bounds`` = (lower, upper) arrays where given (the NMPC's search space),
    with the CMA-ES start at z0 and a sixth of each range its initial step (Optuna normalises each range).
    ``population``: CMA-ES' population (default: its own, 4 + 3 ln(dimension)). A candidate the objective
    scores -inf (gains outside the valid set) is pruned: it counts in the budget and CMA-ES ignores it."""
    import optuna

    trials = positive_int(trials, "trials")
    z0 = np.asarray(z0, dtype=float)
    free = [i for i in range(len(z0)) if i not in set(fixed)]
    if bounds is None:
        bounds = (z0 - 3 * OPTUNA_SIGMA0, z0 + 3 * OPTUNA_SIGMA0)
    lower, upper = (np.asarray(b, dtype=float) for b in bounds)
    if lower.shape != z0.shape or upper.shape != z0.shape or not np.all((lower <= z0) & (z0 <= upper)):
        raise ValueError(f"bounds must be two arrays of z0's shape {z0.shape} that enclose z0")
    names = [f"z{i}" for i in free]
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.CmaEsSampler(seed=seed, popsize=population, n_startup_trials=1,
                                           warn_independent_sampling=False)  # fmt: skip
    study = optuna.create_study(direction="maximize", sampler=sampler)
    study.enqueue_trial({name: float(z0[i]) for name, i in zip(names, free, strict=True)})
    history, best, best_z = [], -np.inf, z0.copy()
    for number in range(trials):
        trial = study.ask()
        z = z0.copy()
        for name, i in zip(names, free, strict=True):
            z[i] = trial.suggest_float(name, lower[i], upper[i])
        value = float(objective(z))
        if np.isfinite(value):
            study.tell(trial, value)
        else:
            study.tell(trial, state=optuna.trial.TrialState.PRUNED)
        if value > best:
            best, best_z = value, z
        history.append(best)
        if progress and ((number + 1) % 8 == 0 or number + 1 == trials):
            progress(f"  trial {number + 1}/{trials}: best mean return {best:.2f}")
    return best_z, best, history


def tuning_env_id(mission_name: str, vehicle: str = DEFAULT_VEHICLE) -> str:
    """The env id a mission is tuned on for ``vehicle``: ODIN's ``AUV*`` id, another vehicle's registered id
    (``BlueROV2Heave-v0``: its thruster mode included)."""
    name = get_vehicle(vehicle).name
    if name == DEFAULT_VEHICLE:
        return ENV_IDS[mission_name]
    for e in ENVS.values():
        if e.mission == mission_name and e.initial_error == "random" and dict(e.options).get("vehicle") == name:
            return e.env_id
    raise ValueError(f"vehicle {name!r} has no registered env for mission {mission_name!r}")


def make_controller(controller: str, core, gains):
    """``controller`` with ``gains`` for ``core`` (its flown mission, limits and layout; ``for_env``), through
    the allocator on a core in thruster mode: what ``baselines.harness.specs`` builds for a plain name."""
    cls = {"geometric": GeometricController, "geometric-integral": GeometricIntegralController,
           "pid": PIDController}[controller]  # fmt: skip
    policy = cls.for_env(core, gains=gains)
    return policy if core.thrusters is None else ThrusterAllocation(policy, core.vehicle.thrusters)


CEM_POPULATION = 16
"""The CEM's candidates per iteration (``population=None``); CMA-ES' own default is 4 + 3 ln(dimension)."""


def tune_mission(mission_name: str, controller: str, iterations=16, population=None, progress=print,
                 start_gains: dict | None = None, disturbances: str | None = None, method: str = "cem",
                 trials: int = OPTUNA_TRIALS, seeds_per_trial: int = OPTUNA_SEEDS_PER_TRIAL,
                 vehicle: str = DEFAULT_VEHICLE, sampler_seed: int = 0, episode_duration: float | None = None,
                 ) -> dict:  # fmt: skip
    """Tune ``controller`` (one of ``CONTROLLERS``) for a mission on the training seeds; returns a result dict.

    ``start_gains``: for "geometric-integral", the tuned geometric gains to start from (a
    :class:`GeometricGains` keyword dict; default: the shipped ones for ``vehicle``, ``auv_gym/tuned_gains.json``).
    ``disturbances``: the world the objective's episodes run in, a preset name of
    :mod:`auv_gym.disturbances` (default: the nominal world, in which the shipped gains are tuned);
    recorded as the result's ``"world"``.
    ``method``: ``"cem"`` (:func:`cross_entropy`, ``iterations`` x ``population`` candidates on all of
    :data:`TRAIN_SEEDS`; ``population`` None: :data:`CEM_POPULATION`) or ``"optuna"`` (:func:`optuna_search`,
    ``trials`` candidates on the first ``seeds_per_trial`` training seeds; ``population``: CMA-ES', None for
    its default). ``vehicle``: the
    vehicle flown (:func:`tuning_env_id`). ``episode_duration`` (s): shorter tuning episodes (tests)."""
    if method not in ("cem", "optuna"):
        raise ValueError(f"method must be 'cem' or 'optuna' (tune_all runs 'gradient'), got {method!r}")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {controller!r}")
    trials = positive_int(trials, "trials")
    seeds_per_trial = positive_int(seeds_per_trial, "seeds_per_trial")
    if seeds_per_trial > len(TRAIN_SEEDS):
        raise ValueError(f"seeds_per_trial must be at most {len(TRAIN_SEEDS)} (the training seeds "
                         f"{list(TRAIN_SEEDS)}), got {seeds_per_trial}")  # fmt: skip
    vehicle = get_vehicle(vehicle).name
    mission = get_mission(mission_name)
    env_id = tuning_env_id(mission.name, vehicle)
    start, load_at_start = time.time(), os.getloadavg()[0]
    env_options = dict(MISSION_ENV_OPTIONS.get(mission.name, {}))
    if episode_duration is not None:
        env_options["duration"] = episode_duration
    env_kwargs = {**env_options, **({"disturbances": disturbances} if disturbances is not None else {})} or None
    core = make_core(env_id, **env_options)
    baseline = GeometricGains.thesis(mission.gains) if controller != "pid" else PIDGains()
    if controller == "geometric-integral":
        if start_gains is None:
            start_gains = (tuned_entry("geometric", mission, vehicle) or {}).get("gains")
            if start_gains is None:
                raise ValueError(f"geometric-integral starts from the tuned geometric gains: tune 'geometric' "
                                 f"on {mission.name!r} (vehicle {vehicle!r}) first")  # fmt: skip
        start_from = GeometricIntegralGains(**start_gains, K_ix=INTEGRAL_RATE0 * np.asarray(start_gains["N"]),
                                            K_iQ=INTEGRAL_RATE0 * np.eye(3))  # fmt: skip
        z0 = geometric_integral_to_vector(start_from, baseline)
        decode = lambda z: vector_to_geometric_integral(z, baseline)  # noqa: E731
    elif controller == "geometric":
        z0 = geometric_to_vector(baseline, baseline)
        decode = lambda z: vector_to_geometric(z, baseline)  # noqa: E731
    else:
        z0 = pid_to_vector(baseline)
        decode = vector_to_pid

    seeds = TRAIN_SEEDS if method == "cem" else TRAIN_SEEDS[:seeds_per_trial]
    spent = {"episodes": 0, "env_steps": 0}

    def objective(z):
        try:
            policy = make_controller(controller, core, decode(z))
            if method == "cem":  # the first edition's scoring call, as it was
                return mean_return(policy, env_id, seeds, env_kwargs)
            run = run_episodes(policy, env_id, seeds, env_kwargs)
        except ValueError:  # a gain vector outside the valid set (e.g. overflow): worst score
            return -np.inf
        spent["episodes"] += len(seeds)
        spent["env_steps"] += int(run["steps"].sum())
        return float(run["return"].mean())

    world = f" in the {disturbances!r} world" if disturbances is not None else ""
    fixed = INERT_ON_ATTITUDE[controller] if mission.attitude_only else ()
    if method == "cem":
        progress(f"tuning {controller} gains on {env_id}{world} by CEM ({len(seeds)} training seeds)")
        population = CEM_POPULATION if population is None else population
        z, best, history = cross_entropy(objective, z0, population=population, iterations=iterations,
                                         progress=progress, fixed=fixed)  # fmt: skip
        evaluations = 1 + iterations * population
    else:
        progress(f"tuning {controller} gains on {env_id}{world} by Optuna CMA-ES ({trials} trials x "
                 f"{seeds_per_trial} seeds)")  # fmt: skip
        z, best, history = optuna_search(objective, z0, trials, fixed=fixed, seed=sampler_seed,
                                         population=population, progress=progress)  # fmt: skip
        evaluations = trials
    gains = decode(z)
    to_dict = gains.to_dict() if controller != "pid" else {k: float(v) for k, v in vars(gains).items()}
    result = {
        "gains": to_dict,
        "train_mean_return": best,
        "start_mean_return": history[0],
        "history": history,
        "train_seeds": list(seeds),
        "evaluations": evaluations,
        "env_options": env_options,
        "episode_steps": episode_steps(env_id, env_options),
        "seconds": time.time() - start,
        "provenance": provenance(seeds=list(seeds)),
    }
    if method == "optuna":
        import optuna

        result.update(method="optuna-cmaes", sampler={"name": "CmaEsSampler", "seed": sampler_seed,
                      "population": population, "sigma0": OPTUNA_SIGMA0, "optuna": optuna.__version__},
                      trials=trials, seeds_per_trial=seeds_per_trial, episodes=spent["episodes"],
                      env_steps=spent["env_steps"], env_id=env_id, vehicle=vehicle,
                      load_average=[load_at_start, os.getloadavg()[0]])  # fmt: skip
    elif vehicle != DEFAULT_VEHICLE:
        result.update(env_id=env_id, vehicle=vehicle)
    if disturbances is not None:
        result["world"] = disturbances
    return result


def episode_steps(env_id: str, env_options: dict) -> int:
    """Control steps of one tuning (and evaluation) episode of ``env_id`` made with ``env_options``."""
    return int(make_core(env_id, **env_options).mission_steps)


TUNABLE_MISSIONS = ("heave", "surge", "survey", "attitude")
CONTROLLERS = TUNED_TABLES


TUNE_OUT = "runs/tuned_gains.json"
"""Where :func:`tune_all` (``auv-gym tune``) writes by default: never into the installed package. The envs
and ``geometric-tuned`` read the shipped table (``auv_gym/tuned_gains.json``); a maintainer updates it by
naming it as ``out``."""


def tune_all(missions=TUNABLE_MISSIONS, controllers=CONTROLLERS, iterations=16, population=None,
             out=TUNE_OUT, progress=print, disturbances=None, method="cem", trials=OPTUNA_TRIALS,
             seeds_per_trial=OPTUNA_SEEDS_PER_TRIAL, vehicle=DEFAULT_VEHICLE, resume=False,
             episode_duration=None) -> dict:  # fmt: skip
    """Tune each controller on each mission and write the table of gains to ``out`` (atomically, after
    each mission, so an interrupted run keeps what it finished). About 7 minutes on 2 cores for
    geometric and PID on the four missions by CEM. Returns the table. ``out``: :data:`TUNE_OUT` by default;
    the shipped table only when named (``auv_gym/tuned_gains.json`` in a source checkout).

    Each write re-reads ``out`` and replaces only the entry just tuned, so other controllers' tables, other
    vehicles' and runs of other missions in parallel, are kept. Where ``out`` does not exist yet, CEM and
    gradient start it from the package's table; Optuna from an empty one (a second edition's file holds only
    what it tuned). Each entry carries its own provenance; a table's top-level ``provenance`` is its first
    run's. "geometric-integral" starts from the "geometric" entry of ``out`` (or the package's), the
    vehicle's. ``disturbances``: the tuning world (see :func:`tune_mission`); the shipped table is the
    nominal one's. ``method`` (:data:`METHODS`): ``"cem"`` (:func:`cross_entropy`), ``"optuna"``
    (:func:`optuna_search`, ``trials`` x ``seeds_per_trial``) or ``"gradient"`` (the geometric law only,
    ODIN, nominal world: :func:`baselines.harness.gradient_tuning.tune_gradient`, at the env steps of the
    search it replaces).
    ``vehicle``: the vehicle flown (ODIN's tables are the top level; another's go under ``"vehicles"``).
    ``population``: the CEM's candidates per iteration (None: :data:`CEM_POPULATION`), CMA-ES' population
    (None: its own). ``resume``: skip the entries ``out`` already holds from this method at this budget (an interrupted
    run picks up where it stopped). ``episode_duration`` (s): shorter tuning episodes (tests)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}, got {method!r}")
    if disturbances in NOMINAL_NAMES:  # one name for the nominal world, so that resume and the entries agree
        disturbances = None
    if method == "gradient" and (set(controllers) != {"geometric"} or disturbances is not None
                                 or get_vehicle(vehicle).name != DEFAULT_VEHICLE):  # fmt: skip
        raise ValueError("method 'gradient' tunes the geometric law of ODIN in the nominal world only: pass "
                         "controllers=['geometric'], no disturbances and vehicle 'odin'")  # fmt: skip
    if method == "optuna":
        positive_int(trials, "trials")
        positive_int(seeds_per_trial, "seeds_per_trial")
    for name in missions:
        if name not in TUNABLE_MISSIONS:
            raise ValueError(f"missions: {name!r} is not tunable; choose from {list(TUNABLE_MISSIONS)}")
    for name in controllers:
        if name not in CONTROLLERS:
            raise ValueError(f"controllers: unknown {name!r}; choose from {list(CONTROLLERS)}")
    vehicle = get_vehicle(vehicle).name
    for name in missions:
        tuning_env_id(name, vehicle)  # every env exists before anything runs
    out = Path(out)

    def current() -> dict:
        if out.exists():
            return json.loads(out.read_text())
        return {} if method == "optuna" else tuned_table()

    def tables(table: dict) -> dict:
        """The part of ``table`` that holds ``vehicle``'s tables (made where absent)."""
        if vehicle == DEFAULT_VEHICLE:
            return table
        return table.setdefault(VEHICLE_TABLES, {}).setdefault(vehicle, {})

    procedure = _procedure(method, trials, seeds_per_trial, disturbances)
    cem_population = CEM_POPULATION if population is None else population
    for controller in controllers:
        for mission in missions:
            done = tables(current()).get(controller, {}).get(mission)
            if resume and done is not None and _same_budget(done, method, trials, seeds_per_trial,
                                                            1 + iterations * cem_population, disturbances):  # fmt: skip
                progress(f"{controller} {mission}: already in {out}, skipped (resume)")
                continue
            start_gains = tables(current()).get("geometric", {}).get(mission, {}).get("gains")
            if method == "gradient":
                from .gradient_tuning import tune_gradient

                result = tune_gradient(mission, cem_iterations=iterations, cem_population=cem_population,
                                       progress=progress)  # fmt: skip
            else:
                result = tune_mission(mission, controller, iterations=iterations, population=population,
                                      progress=progress, start_gains=start_gains, disturbances=disturbances,
                                      method=method, trials=trials, seeds_per_trial=seeds_per_trial,
                                      vehicle=vehicle, episode_duration=episode_duration)  # fmt: skip
            table = current()
            part = tables(table)
            part.setdefault(controller, {})[mission] = result
            part["procedure"] = procedure
            part.setdefault("provenance", result["provenance"])
            write_atomic(out, json.dumps(table, indent=2) + "\n")
            progress(f"{controller} {mission}: {result['start_mean_return']:.2f} -> {result['train_mean_return']:.2f}")
    return current()


def _procedure(method: str, trials: int, seeds_per_trial: int, world: str | None = None) -> str:
    """The ``procedure`` line of a table tuned by ``method`` (in the tuning ``world``; None: the nominal, unnamed)."""
    where = "" if world is None else f" in the {world!r} world"
    if method == "optuna":
        return (f"Optuna CMA-ES (CmaEsSampler) in log-gain space, {trials} trials x {seeds_per_trial} seeds per "
                f"trial, on the mean env return{where} over training seeds {list(TRAIN_SEEDS[:seeds_per_trial])} "
                "(see baselines/harness/tuning.py, docs/tuning.md)")  # fmt: skip
    return (f"cross-entropy method in log-gain space on the mean env return{where} over training seeds "
            f"{list(TRAIN_SEEDS)} (see baselines/harness/tuning.py)")  # fmt: skip


def _same_budget(entry: dict, method: str, trials: int, seeds_per_trial: int, cem_evaluations: int,
                 world: str | None = None) -> bool:  # fmt: skip
    """Whether a written ``entry`` came from ``method`` at this budget in this tuning ``world`` (None: the
    nominal; what ``resume`` skips)."""
    if entry.get("world") != world:
        return False
    if method != "optuna":
        return "method" not in entry and entry.get("evaluations") == cem_evaluations
    budget = (entry.get("method"), entry.get("trials"), entry.get("seeds_per_trial"))
    return budget == ("optuna-cmaes", trials, seeds_per_trial)


# --- the NMPC's settings (issue 24) ---------------------------------------------------------------------

NMPC = "nmpc"
"""The NMPC's name in ``auv-gym tune --controllers``: its settings, not gains, are searched (:func:`tune_nmpc`)."""

NMPC_TUNE_OUT = "runs/nmpc_tuned.json"
"""Where :func:`tune_nmpc_all` writes by default; ``nmpc-tuned`` reads the shipped
``baselines/policies/nmpc_tuned.json`` (:data:`baselines.policies.nmpc.TUNED_SETTINGS_FILE`), which a
maintainer updates by naming it."""

NMPC_LOG_HALF_WIDTH = 3.0
"""Half-width of the NMPC search's log ranges of c_T, the effort scale and delta: a factor e^3 = 20 either way
of the defaults (c_T 1-400, effort scale 0.05-20, delta 0.005-2)."""

NMPC_HORIZONS = (4, 12)
"""The horizon N's range (intervals), searched as a real number rounded to the nearest integer."""

NMPC_STEPS = (0.15, 0.35)
"""The interval length's range (s), searched in log space. Its top keeps a 12-interval solve within about 2.5
times the default's RK4 steps, so that 20 episodes of survey still fit the sweep's 10-minute cap."""

NMPC_MAX_SUBSTEP = 0.25 / 3
"""The longest RK4 substep (s): the defaults' 0.25 s / 3, stable on the rotational drag up to 2.46 rad/s
(docs/nmpc.md). A candidate's ``substeps`` is the fewest that keep its substep at most this long."""


def nmpc_search_space():
    """(z0, lower, upper) of the NMPC's search: z = (log c_T, log effort_scale, log huber_delta, N, log step),
    z0 at the defaults (:class:`~baselines.policies.nmpc.NMPCSettings`)."""
    from ..policies.nmpc import NMPCSettings

    d = NMPCSettings()
    logs = np.log([d.terminal_weight, d.effort_scale, d.huber_delta])
    z0 = np.concatenate([logs, [d.horizon, np.log(d.step)]])
    lower = np.concatenate([logs - NMPC_LOG_HALF_WIDTH, [NMPC_HORIZONS[0] - 0.49, np.log(NMPC_STEPS[0])]])
    upper = np.concatenate([logs + NMPC_LOG_HALF_WIDTH, [NMPC_HORIZONS[1] + 0.49, np.log(NMPC_STEPS[1])]])
    return z0, lower, upper


def vector_to_nmpc_settings(z: np.ndarray):
    """The :class:`~baselines.policies.nmpc.NMPCSettings` of a search vector (the rest at their defaults; the
    real settings to 6 significant digits, so that z0 gives the defaults exactly); ``substeps`` the fewest
    keeping the RK4 substep within :data:`NMPC_MAX_SUBSTEP`."""
    from ..policies.nmpc import NMPCSettings

    terminal_weight, effort_scale, huber_delta, step = (float(f"{np.exp(v):.6g}") for v in z[[0, 1, 2, 4]])
    substeps = max(1, int(np.ceil(step / NMPC_MAX_SUBSTEP - 1e-9)))
    return NMPCSettings(terminal_weight=terminal_weight, effort_scale=effort_scale, huber_delta=huber_delta,
                        horizon=int(round(z[3])), step=step, substeps=substeps)  # fmt: skip


def tune_nmpc(mission_name: str, trials: int = OPTUNA_TRIALS, seeds_per_trial: int = OPTUNA_SEEDS_PER_TRIAL,
              progress=print, sampler_seed: int = 0, episode_duration: float | None = None) -> dict:  # fmt: skip
    """Tune the NMPC's settings for a mission (ODIN, nominal world) by the controllers' second-edition procedure:
    :func:`optuna_search` (CMA-ES, ``trials`` x ``seeds_per_trial`` training seeds, the first trial at the
    defaults) over :func:`nmpc_search_space`, on the mean env return; the attitude mission on its first 60 s.
    Returns the result dict (``"settings"``: the best's :meth:`NMPCSettings.to_dict`; ``"trials_log"``: every
    trial's settings, return, fallback fraction and seconds). ``episode_duration`` (s): shorter episodes (tests)."""
    from ..policies.nmpc import NMPCController

    trials = positive_int(trials, "trials")
    seeds_per_trial = positive_int(seeds_per_trial, "seeds_per_trial")
    if seeds_per_trial > len(TRAIN_SEEDS):
        raise ValueError(f"seeds_per_trial must be at most {len(TRAIN_SEEDS)}, got {seeds_per_trial}")
    mission = get_mission(mission_name)
    env_id = ENV_IDS[mission.name]
    env_options = dict(MISSION_ENV_OPTIONS.get(mission.name, {}))
    if episode_duration is not None:
        env_options["duration"] = episode_duration
    core = make_core(env_id, **env_options)
    seeds = TRAIN_SEEDS[:seeds_per_trial]
    spent = {"episodes": 0, "env_steps": 0}
    log = []
    start, cpu_start, load_at_start = time.time(), time.process_time(), os.getloadavg()[0]

    def objective(z):
        settings = vector_to_nmpc_settings(z)
        began = time.perf_counter()
        try:
            run = run_episodes(NMPCController.for_env(core, settings=settings), env_id, seeds, env_options or None)
        except ValueError:  # settings outside the valid set: the worst score
            return -np.inf
        spent["episodes"] += len(seeds)
        spent["env_steps"] += int(run["steps"].sum())
        value = float(run["return"].mean())
        steps = run["steps"].sum()
        log.append({"settings": settings.to_dict(), "mean_return": value, "seconds": time.perf_counter() - began,
                    "fallback_fraction": float(run["nmpc_fallbacks"].sum() / steps)})  # fmt: skip
        return value

    z0, lower, upper = nmpc_search_space()
    progress(f"tuning nmpc settings on {env_id} by Optuna CMA-ES ({trials} trials x {seeds_per_trial} seeds)")
    z, best, history = optuna_search(objective, z0, trials, seed=sampler_seed, progress=progress,
                                     bounds=(lower, upper))  # fmt: skip
    import optuna

    return {
        "settings": vector_to_nmpc_settings(z).to_dict(),
        "train_mean_return": best,
        "start_mean_return": history[0],
        "history": history,
        "trials_log": log,
        "search_space": {"z": ["log terminal_weight", "log effort_scale", "log huber_delta", "horizon", "log step"],
                         "lower": lower.tolist(), "upper": upper.tolist(), "max_substep_s": NMPC_MAX_SUBSTEP},
        "train_seeds": list(seeds),
        "env_id": env_id,
        "env_options": env_options,
        "episode_steps": episode_steps(env_id, env_options),
        "method": "optuna-cmaes",
        "sampler": {"name": "CmaEsSampler", "seed": sampler_seed, "optuna": optuna.__version__},
        "trials": trials,
        "seeds_per_trial": seeds_per_trial,
        "episodes": spent["episodes"],
        "env_steps": spent["env_steps"],
        "seconds": time.time() - start,
        "cpu_seconds": time.process_time() - cpu_start,
        "load_average": [load_at_start, os.getloadavg()[0]],
        "provenance": provenance(seeds=list(seeds)),
    }  # fmt: skip


def tune_nmpc_all(missions=TUNABLE_MISSIONS, trials=OPTUNA_TRIALS, seeds_per_trial=OPTUNA_SEEDS_PER_TRIAL,
                  out=NMPC_TUNE_OUT, progress=print, resume=False, episode_duration=None) -> dict:  # fmt: skip
    """:func:`tune_nmpc` on each mission, each result written into ``out`` (``{"nmpc": {mission: result},
    "procedure": ...}``) atomically as soon as it is done, re-reading ``out`` so that other entries stay.
    ``resume``: skip the missions ``out`` already holds at this budget. Returns the table."""
    for name in missions:
        if name not in TUNABLE_MISSIONS:
            raise ValueError(f"missions: {name!r} is not tunable; choose from {list(TUNABLE_MISSIONS)}")
    positive_int(trials, "trials")
    positive_int(seeds_per_trial, "seeds_per_trial")
    out = Path(out)

    def current() -> dict:
        return json.loads(out.read_text()) if out.exists() else {}

    for mission in missions:
        done = current().get(NMPC, {}).get(mission)
        if resume and done is not None and _same_budget(done, "optuna", trials, seeds_per_trial, 0):
            progress(f"nmpc {mission}: already in {out}, skipped (resume)")
            continue
        result = tune_nmpc(mission, trials, seeds_per_trial, progress, episode_duration=episode_duration)
        table = current()
        table.setdefault(NMPC, {})[mission] = result
        table["procedure"] = (f"Optuna CMA-ES (CmaEsSampler) over the NMPC's settings (log c_T, log effort scale, "
                              f"log delta, horizon, log step), {trials} trials x {seeds_per_trial} seeds per "
                              "trial, on the mean env return over the first training seeds "
                              "(baselines/harness/tuning.py, docs/nmpc.md)")  # fmt: skip
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, json.dumps(table, indent=2) + "\n")
        progress(f"nmpc {mission}: {result['start_mean_return']:.2f} -> {result['train_mean_return']:.2f} "
                 f"({result['seconds']:.0f} s)")  # fmt: skip
    return current()
