"""Lag margins of the tuned attitude laws: how slow a thruster may be before a law's attitude loop is unstable.

Why: on AUVAttitude-v0 in the ocean world, the geometric-integral and PID gains tuned at the second
edition's budget (``sweeps/edition2/tuned_gains.json``) collapse (return 184 and 23 of about 1,190) where
the shipped gains hold. Removing one part of the ocean at a time shows which part breaks them: the
thrusters' first-order lag (``Actuators.tau`` = 0.15 s, docs/disturbances.md). The gains were tuned in
the nominal world, whose thrusters act at once, and the search drove the stiffness up until the
loop had no room left for a lag.

The linear check: per body axis, near the reference, the attitude error theta obeys J theta'' = a + r (the
attitude plant has no drag, docs/model.md; a is the applied torque and r the buoyancy's righting moment,
which the geometric law cancels and which adds a stiffness of at most B |r_CB| = 8.5 Nm/rad to the PID's
roll and pitch, B |r_CB| (R^T e3)_z, taken here at its upright value, the largest, which gives the smallest
margin). Each law is then, to first order, the same PID on theta: a = lag(-(k theta + d omega + k_I z)),
z the integral of theta, with

- PID: k = kp_torque, d = kd_torque, k_I = ki_torque (isotropic);
- geometric law: axis i's stiffness is Phi' (tr K - K_ii) (the linearised S(Q), docs/model.md), d the
  diagonal of L_Omega, no integral; geometric-integral: the same plus k_I = K_iQ,ii Phi' (tr K - K_ii)
  (it integrates the torque-valued e_Q). The gains are read as diagonal matrices (refused otherwise).

The env samples the law every ``control_dt`` and holds its command; the lag is the env's own discrete
filter a_k = a_(k-1) + (1 - exp(-dt / tau)) (u_k - a_(k-1)) (``auv_gym.disturbances._load``), and the
integral is updated before use, as both laws do. Over one step the rigid axis is exact for a held
torque, so the loop is a linear map of (theta, omega, a_(k-1), z), and it is stable where its spectral
radius is below 1. The **lag margin** is the smallest tau at which it is not (bisection).

The simulated check: every law and gains table flown on the same 50 episodes of AUVAttitude-v0's 60 s
episode (the sweeps' seeds 1000-1049) in worlds whose only disturbance is the lag at each tau, and in
the ocean with and without its thrusters' lag. Outputs (under ``out``, atomically): ``lag_margin.json``
and ``lag_margin.md`` (docs/results/lag_margin/).

    python scripts/lag_margin.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from auv_gym.control import GeometricGains
from auv_gym.disturbances import Actuators, Disturbances
from auv_gym.params import ODIN

from ..harness.specs import BUILTIN_TUNED_TABLE
from ..io import provenance, write_atomic, write_json_atomic
from ..policies.geometric_integral import GeometricIntegralGains
from ..policies.pid import PIDGains
from .tuning_world import (
    CONTROL_DT,
    LAWS,
    MISSIONS,
    NOMINAL_TABLE,
    OCEAN_TRAIN_TABLE,
    SEEDS,
    fly,
    load_table,
    study_main,
)

ENV, DURATION = MISSIONS["attitude"]
"""The attitude task as the second edition's sweeps run it (its first 60 s)."""

TABLES = {
    "shipped": "auv_gym/tuned_gains.json",
    "edition 2 (32 x 3)": NOMINAL_TABLE,
    "edition 2, scored in ocean-train": OCEAN_TRAIN_TABLE,
}
"""The gains tables compared (paths in the checkout): the shipped (first edition's CEM, nominal world) gains,
the second edition's Optuna gains (32 x 3, nominal world) and the same search scored in the ``ocean-train``
world, whose thrusters lag by 0.1 s (:mod:`baselines.studies.tuning_world`)."""

LAGS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3)
"""The thruster time constants (s) flown in the lag-only worlds; 0.15 s is the ocean's."""

OCEAN_WORLDS = {
    "ocean": "ocean",
    "ocean, no current": {"current": None},
    "ocean, no external load": {"external": None},
    "ocean, no mismatch": {"mismatch": None},
    "ocean, no sensor noise": {"sensor_noise": None},
    "ocean, no thruster lag": {"actuators": None},
}
"""The ocean world, and the ocean less one of its parts at a time (on top of ``"ocean"``; "no thruster lag":
without its ``Actuators``, the lag and the saturation)."""

MAX_LAG = 2.0
"""The bisection's upper end (s): a loop still stable there is reported as ``> MAX_LAG``."""


def axis_gains(law: str, gains: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per body axis, the linearised law's stiffness k (Nm/rad), damping d (Nm s/rad) and integral gain
    k_I (Nm/(rad s)) from a tuned entry's ``gains`` (see the module docstring); ``ValueError`` for a law
    this model does not cover or gains that are not diagonal."""
    if law == "pid":
        g = PIDGains(**gains)
        return np.full(3, g.kp_torque), np.full(3, g.kd_torque), np.full(3, g.ki_torque)
    if law not in ("geometric-tuned", "geometric-integral"):
        raise ValueError(f"law must be one of {LAWS}, got {law!r}")
    g = GeometricIntegralGains(**gains) if law == "geometric-integral" else GeometricGains(**gains)
    for name in ("K", "L_Omega", *(("K_iQ",) if law == "geometric-integral" else ())):
        matrix = np.asarray(getattr(g, name), dtype=float)
        if matrix.ndim == 2 and np.any(matrix != np.diag(np.diag(matrix))):
            raise ValueError(f"{law} gains: {name} must be diagonal for the per-axis model, got {matrix.tolist()}")
    K = np.diag(np.asarray(g.K, dtype=float)) if np.ndim(g.K) == 1 else np.asarray(g.K, dtype=float)
    k = g.phi_slope * (np.trace(K) - np.diag(K))
    k_i = np.diag(np.asarray(g.K_iQ, dtype=float)) * k if law == "geometric-integral" else np.zeros(3)
    return k, np.diag(np.asarray(g.L_Omega, dtype=float)).copy(), k_i


def righting_stiffness(law: str, vehicle=ODIN) -> np.ndarray:
    """The buoyancy's righting stiffness (Nm/rad) per body axis that a law leaves in its loop: B |r_CB| on
    roll and pitch for the PID (upright, the largest), none for the geometric laws, which cancel it. The
    centre of buoyancy must lie on the body z axis (ODIN's), else ``ValueError``."""
    r_cb = vehicle.r_cb_vector
    if np.any(r_cb[:2] != 0.0):
        raise ValueError(f"vehicle: the righting model needs r_CB on the body z axis, got {r_cb.tolist()}")
    upright = vehicle.buoyancy * abs(float(r_cb[2]))
    return np.array([upright, upright, 0.0]) if law == "pid" else np.zeros(3)


def loop_matrix(k: float, d: float, k_i: float, inertia: float, tau: float, dt: float = CONTROL_DT) -> np.ndarray:
    """One control step of a linearised attitude axis under the law, the lag and the held command: the
    map of (theta, omega, a_(k-1), z_(k-1)) (z left out where ``k_i`` is 0, where it would only add an
    eigenvalue 1 that feeds nothing). ``k``, ``d``, ``k_i``: the loop's stiffness, damping and integral
    gain; ``inertia``: the axis's J (kg m^2); ``tau``: the thrusters' time constant (s)."""
    lag = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
    # u_k = -(k theta + d omega + k_i (z + theta dt)); a_k = (1 - lag) a_(k-1) + lag u_k
    a_row = np.array([-lag * (k + k_i * dt), -lag * d, 1.0 - lag, -lag * k_i])
    rigid = np.array([[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    push = np.array([dt * dt / (2.0 * inertia), dt / inertia])  # the held torque's effect over the step
    m = np.vstack([rigid + np.outer(push, a_row), a_row, [dt, 0.0, 0.0, 1.0]])
    return m if k_i else m[:3, :3]


def spectral_radius(k, d, k_i, inertia, tau, dt=CONTROL_DT) -> float:
    """The largest eigenvalue modulus of :func:`loop_matrix` (stable below 1)."""
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(k, d, k_i, inertia, tau, dt)))))


def lag_margin(k, d, k_i, inertia, dt=CONTROL_DT, tol=1e-4) -> float:
    """The smallest thruster time constant (s) at which the linearised axis is unstable, to ``tol``; 0
    if it is unstable without a lag, ``inf`` if it is stable up to :data:`MAX_LAG`. Bisection: the
    instability sets in once and stays as the lag grows, for the loops checked here (a scan in the test)."""
    if spectral_radius(k, d, k_i, inertia, 0.0, dt) >= 1.0:
        return 0.0
    if spectral_radius(k, d, k_i, inertia, MAX_LAG, dt) < 1.0:
        return math.inf
    low, high = 0.0, MAX_LAG
    while high - low > tol:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if spectral_radius(k, d, k_i, inertia, mid, dt) < 1.0 else (low, mid)
    return high


def law_margins(law: str, gains: dict, vehicle=ODIN) -> dict:
    """A law's per-axis loop gains (its stiffness with the righting moment it leaves, :func:`righting_stiffness`)
    and lag margins, and the law's margin (the smallest axis's)."""
    inertia = np.diag(vehicle.J)
    k, d, k_i = axis_gains(law, gains)
    k = k + righting_stiffness(law, vehicle)
    margins = [lag_margin(k[a], d[a], k_i[a], inertia[a]) for a in range(3)]
    return {"stiffness": k.tolist(), "damping": d.tolist(), "integral": k_i.tolist(),
            "axis_margins": margins, "margin": min(margins)}  # fmt: skip


def lag_study(tables=TABLES, lags=LAGS, seeds=SEEDS, log=print) -> dict:
    """Every law on every table (``tables``: name -> path in the checkout): its linear lag margins and its
    flights in the lag-only and ocean worlds."""
    tables = {name: load_table(path) for name, path in tables.items()}
    results = {}
    for name, table in tables.items():
        for law in LAWS:
            entry = table[BUILTIN_TUNED_TABLE[law]]["attitude"]
            row = {"table": name, "law": law, **law_margins(law, entry["gains"]), "flights": {}}
            for tau in lags:
                lag_only = Disturbances(actuators=Actuators(tau=tau))
                row["flights"][f"lag {tau:g} s"] = fly(law, table, ENV, lag_only, seeds, DURATION)
            for world, disturbances in OCEAN_WORLDS.items():
                row["flights"][world] = fly(law, table, ENV, disturbances, seeds, DURATION)
            log(f"{name:>20} {law:>18}: margin {row['margin']:.3f} s; "
                + ", ".join(f"{w} {f['mean_return']:.0f}" for w, f in row["flights"].items()))  # fmt: skip
            results[f"{name}/{law}"] = row
    return results


def margins_as(row: dict, to_json: bool) -> dict:
    """``row`` with its margins as JSON holds them (``to_json``: an unbounded margin as null) or back (inf)."""
    convert = (lambda m: None if math.isinf(m) else m) if to_json else (lambda m: math.inf if m is None else m)
    return {**row, "axis_margins": [convert(m) for m in row["axis_margins"]], "margin": convert(row["margin"])}


def _seconds(value: float) -> str:
    return f"> {MAX_LAG:g}" if math.isinf(value) else f"{value:.3f}"


def lag_table(results: dict) -> str:
    """The Markdown table: per table and law, the linear margin (axes and law) and the flights' mean
    return and window success per world."""
    worlds = list(next(iter(results.values()))["flights"])
    head = "| gains | law | lag margin per axis (s) | lag margin (s) | " + " | ".join(worlds) + " |"
    lines = [head, "|" + "---|" * (4 + len(worlds))]
    for row in results.values():
        flights = " | ".join(f"{f['mean_return']:.1f} ({f['success_window']:.0%})" for f in row["flights"].values())
        axes = ", ".join(_seconds(m) for m in row["axis_margins"])
        lines.append(f"| {row['table']} | {row['law']} | {axes} | {_seconds(row['margin'])} | {flights} |")
    return "\n".join(lines) + "\n"


def write_lag_study(results: dict, out: str | Path, seeds=SEEDS, tables=TABLES) -> None:
    """``lag_margin.json`` (results, the study's ``tables``, provenance) and ``lag_margin.md`` under ``out``."""
    out = Path(out)
    json_rows = {key: margins_as(row, to_json=True) for key, row in results.items()}
    record = {"env": ENV, "duration": DURATION, "tables": tables, "results": json_rows,
              "provenance": provenance(list(seeds))}  # fmt: skip
    write_json_atomic(out / "lag_margin.json", record)
    note = (f"# Lag margins of the tuned attitude laws ({ENV}, {DURATION:g} s)\n\n"
            "Generated by `python scripts/lag_margin.py` (baselines/studies/lag_margin.py has the model). "
            "Lag margin: the thruster time constant at which the law's linearised attitude loop (sampled "
            f"every {CONTROL_DT:g} s, the env's lag filter) becomes unstable (null in the JSON: stable to "
            f"{MAX_LAG:g} s). Flights: mean return (window success) over the {len(seeds)} episodes of seeds "
            f"{seeds[0]}-{seeds[-1]}, in worlds whose only disturbance is the lag, and in the ocean (lag 0.15 s), "
            "whole and with each of its parts removed in turn.\n\n")  # fmt: skip
    write_atomic(out / "lag_margin.md", note + lag_table(results))


def main(argv=None) -> int:
    """The command line (``python scripts/lag_margin.py --help``); the exit code."""
    return study_main(argv, __doc__, "docs/results/lag_margin", lag_study, write_lag_study)
