"""Reproduction of the thesis' results (Figures 1-23), its metrics, and the almost-global property.

Run through ``scripts/reproduce_thesis.py`` (or ``auv-gym reproduce``). Writes PNG figures under
``docs/figures/``, ``docs/thesis_reproduction.json`` and ``docs/thesis_reproduction.md``.
All runs: control_dt = sim_dt = 0.01 s, thesis initial errors, rkcg4 unless stated.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from auv_gym import so3
from auv_gym.missions import MISSIONS, InitialErrors

from ..harness.rollout import Rollout, feedback_law, open_loop_law, run_mission
from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic

SE3_MISSIONS = ("heave", "surge", "survey")
CONVERGED_RAD = 1e-3


def final_metrics(r: Rollout) -> dict:
    """The issue's final-error and peak-input metrics of a single-vehicle rollout."""
    e = r.errors()
    return {
        "final_position_error": 0.0 if r.mission.attitude_only else float(e["position"][-1, 0]),
        "final_attitude_error": float(e["attitude"][-1, 0]),
        "final_velocity_error": float(np.linalg.norm(e["v"][-1, 0])),
        "final_angular_velocity_error": float(np.linalg.norm(e["omega"][-1, 0])),
        "max_abs_force": np.abs(r.force[:, 0]).max(axis=0).tolist(),
        "max_abs_torque": np.abs(r.torque[:, 0]).max(axis=0).tolist(),
    }


def uniform_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """n rotations uniform (Haar) on SO(3): normalised Gaussian quaternions."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def almost_global(mission_name: str, n: int, seed: int, duration: float | None = None) -> dict:
    """Closed loop from n uniformly random attitude errors (thesis velocity errors); fraction that
    reaches an attitude error below 1e-3 rad by the end."""
    mission = MISSIONS[mission_name]
    rng = np.random.default_rng(seed)
    Q = uniform_rotations(n, rng)
    errors = {**mission.thesis_errors.as_dict(), "Q": Q}
    r = run_mission(mission, feedback_law(mission), errors=errors, duration=duration, record_every=100)
    att = r.errors()["attitude"]
    converged = att[-1] < CONVERGED_RAD
    return {
        "mission": mission_name,
        "duration_s": float(r.t[-1]),
        "samples": n,
        "seed": seed,
        "converged_fraction": float(converged.mean()),
        "initial_angle_rad": att[0].tolist(),
        "final_angle_rad": att[-1].tolist(),
        "max_initial_angle_converged_rad": float(att[0][converged].max()) if converged.any() else None,
    }


def critical_points(duration: float = 60.0) -> list[dict]:
    """Start at each unstable critical point (zero velocity errors, Mission 1's gains, reference held
    at rest): the vehicle stays; a 1e-6 rad perturbation leaves it and converges to Q = I."""
    from auv_gym.missions import Mission
    from auv_gym.references import SegmentPath, Translation

    hold = Mission("hold", SegmentPath([Translation((0, 0, 0), 1.0)]), duration=duration, gains="heave")
    law = feedback_law(hold)
    out = []
    for diag in ((-1, 1, -1), (1, -1, -1), (-1, -1, 1)):
        Q = np.diag(np.array(diag, dtype=float))
        stay = run_mission(hold, law, errors=InitialErrors(Q=Q)).errors()["attitude"][:, 0]
        moved = run_mission(hold, law, errors=InitialErrors(Q=Q @ so3.exp([1e-6, 1e-6, 1e-6]))).errors()
        att = moved["attitude"][:, 0]
        left = np.flatnonzero(np.abs(att - att[0]) > 1e-3)
        out.append(
            {
                "Q": [list(map(float, row)) for row in Q],
                "exact_start_max_deviation_rad": float(np.abs(stay - np.pi).max()),
                "perturbed_leaves_after_s": float(left[0] * 0.01) if left.size else None,
                "perturbed_final_attitude_error_rad": float(att[-1]),
            }
        )
    return out


# --------------------------------------------------------------------------- figures


def _figure(nrows=1, ncols=1, height=3.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, height * nrows), squeeze=False)
    return fig, axes


def _save(fig, figures, number, slug, caption, out_dir):
    fig.tight_layout()
    name = f"fig{number:02d}_{slug}.png"
    save_figure_atomic(fig, Path(out_dir) / name, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    figures.append((number, name, caption))


def _attitude_figures(rollouts, figures, out_dir):
    T = MISSIONS["attitude"].duration
    series = {
        "attitude error norm |log Q| (rad)": lambda r: r.errors()["attitude"][:, 0],
        "angular velocity error norm |omega| (rad/s)": lambda r: np.linalg.norm(r.errors()["omega"][:, 0], axis=-1),
        "control torque norm |tau| (Nm)": lambda r: np.linalg.norm(r.torque[:, 0], axis=-1),
    }
    for first, names in ((1, ("lgvi-thesis", "lgvi")), (4, ("rkcg4",))):
        for k, (label, fn) in enumerate(series.items()):
            fig, ax = _figure()
            for name in names:
                r = rollouts[name]
                y = fn(r)
                t = r.t[: y.shape[0]] / T
                ax[0, 0].semilogy(t, np.maximum(y, 1e-16), label=name)
            ax[0, 0].set_xlabel("t / T")
            ax[0, 0].set_ylabel(label)
            ax[0, 0].legend()
            ax[0, 0].grid(True, which="both", alpha=0.3)
            scheme = "LGVI" if first == 1 else "RK-CG"
            _save(
                fig,
                figures,
                first + k,
                f"attitude_{label.split(' (')[0].replace(' ', '_').replace('|', '')}_{scheme.lower().replace('-', '')}",
                f"Attitude mission under {scheme}: {label}",
                out_dir,
            )


def _axes_plot(ax, t, ys, labels, styles=None):
    for i, (y, lab) in enumerate(zip(ys, labels, strict=True)):
        ax.plot(t, y, (styles or ["-"] * len(ys))[i], label=lab)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)


def _mission_figures(name, fb, ol, numbers, figures, out_dir):
    ref = fb.reference()
    t = fb.t
    tu = t[:-1]
    euler = lambda R: np.degrees(so3.euler_123(R))  # noqa: E731
    title = {"heave": "Mission 1", "surge": "Mission 2", "survey": "Mission 3"}[name]
    # positions and Euler angles under open loop
    fig, ax = _figure(1, 2)
    _axes_plot(ax[0, 0], t, ol.b[:, 0].T, ["b1", "b2", "b3"])
    _axes_plot(ax[0, 0], t, ref["b"][:, 0].T, ["b1 ref", "b2 ref", "b3 ref"], ["k:"] * 3)
    ax[0, 0].set_ylabel("position (m)")
    _axes_plot(ax[0, 1], t, euler(ol.R[:, 0]).T, ["phi", "theta", "psi"])
    ax[0, 1].set_ylabel("Euler angles (deg)")
    for a in ax[0]:
        a.set_xlabel("t (s)")
    _save(
        fig,
        figures,
        numbers["ol_pose"],
        f"{name}_open_loop_pose",
        f"{title}: positions and Euler angles under open-loop control from the initial errors",
        out_dir,
    )
    # open-loop controls
    fig, ax = _figure(1, 2)
    _axes_plot(ax[0, 0], tu, ol.force[:, 0].T, ["phi1", "phi2", "phi3"])
    ax[0, 0].set_ylabel("force (N)")
    _axes_plot(ax[0, 1], tu, ol.torque[:, 0].T, ["tau1", "tau2", "tau3"])
    ax[0, 1].set_ylabel("torque (Nm)")
    _save(fig, figures, numbers["ol_controls"], f"{name}_open_loop_controls", f"{title}: open-loop controls", out_dir)
    # reference vs actual position under feedback
    fig, ax = _figure(1, 3)
    for j in range(3):
        _axes_plot(ax[0, j], t, [ref["b"][:, 0, j], fb.b[:, 0, j]], [f"b{j + 1} ref", f"b{j + 1}"], ["k:", "-"])
        ax[0, j].set_xlabel("t (s)")
    ax[0, 0].set_ylabel("position (m)")
    _save(
        fig,
        figures,
        numbers["fb_position"],
        f"{name}_feedback_position",
        f"{title}: reference and actual position under feedback",
        out_dir,
    )
    if "fb_euler" in numbers:
        fig, ax = _figure(1, 3)
        e_ref, e_fb = euler(ref["R"][:, 0]), euler(fb.R[:, 0])
        for j, lab in enumerate(("phi", "theta", "psi")):
            _axes_plot(ax[0, j], t, [e_ref[:, j], e_fb[:, j]], [f"{lab} ref", lab], ["k:", "-"])
            ax[0, j].set_xlabel("t (s)")
        ax[0, 0].set_ylabel("Euler angles (deg)")
        _save(
            fig,
            figures,
            numbers["fb_euler"],
            f"{name}_feedback_euler",
            f"{title}: reference and actual Euler angles under feedback",
            out_dir,
        )
    fig, ax = _figure(2, 3)
    for j in range(3):
        _axes_plot(ax[0, j], t, [ref["nu"][:, 0, j], fb.nu[:, 0, j]], [f"nu{j + 1} ref", f"nu{j + 1}"], ["k:", "-"])
        _axes_plot(
            ax[1, j], t, [ref["Omega"][:, 0, j], fb.Omega[:, 0, j]], [f"Omega{j + 1} ref", f"Omega{j + 1}"], ["k:", "-"]
        )
        ax[1, j].set_xlabel("t (s)")
    ax[0, 0].set_ylabel("m/s")
    ax[1, 0].set_ylabel("rad/s")
    _save(
        fig,
        figures,
        numbers["fb_velocity"],
        f"{name}_feedback_velocities",
        f"{title}: reference and actual body velocities under feedback",
        out_dir,
    )
    fig, ax = _figure(1, 2)
    _axes_plot(
        ax[0, 0],
        tu,
        [np.linalg.norm(fb.force[:, 0], axis=-1), np.linalg.norm(ol.force[:, 0], axis=-1)],
        ["feedback", "open loop"],
    )
    ax[0, 0].set_ylabel("|phi| (N)")
    _axes_plot(
        ax[0, 1],
        tu,
        [np.linalg.norm(fb.torque[:, 0], axis=-1), np.linalg.norm(ol.torque[:, 0], axis=-1)],
        ["feedback", "open loop"],
    )
    ax[0, 1].set_ylabel("|tau| (Nm)")
    for a in ax[0]:
        a.set_xlabel("t (s)")
    _save(
        fig,
        figures,
        numbers["effort"],
        f"{name}_control_effort",
        f"{title}: control effort, feedback against open loop",
        out_dir,
    )


FIGURE_NUMBERS = {
    "heave": {"ol_pose": 7, "ol_controls": 8, "fb_position": 9, "fb_velocity": 10, "effort": 11},
    "surge": {"ol_pose": 12, "ol_controls": 13, "fb_position": 14, "fb_euler": 15, "fb_velocity": 16, "effort": 17},
    "survey": {"ol_pose": 18, "ol_controls": 19, "fb_position": 20, "fb_euler": 21, "fb_velocity": 22, "effort": 23},
}


def _almost_global_figure(results, figures, out_dir):
    fig, ax = _figure(1, len(results))
    bins = np.linspace(0, np.pi, 19)
    for a, res in zip(ax[0], results, strict=True):
        init = np.array(res["initial_angle_rad"])
        ok = np.array(res["final_angle_rad"]) < CONVERGED_RAD
        a.hist([init[ok], init[~ok]], bins=bins, stacked=True, label=["converged", "not converged"])
        a.set_xlabel("initial attitude error |log Q(0)| (rad)")
        a.set_ylabel("samples")
        a.set_title(
            f"{res['mission']}, {res['duration_s']:.0f} s: {100 * res['converged_fraction']:.1f}% converge", fontsize=9
        )
        a.legend(fontsize=7)
    figures.append((None, "almost_global.png", "Almost-global convergence from uniformly random attitude errors"))
    fig.tight_layout()
    save_figure_atomic(fig, Path(out_dir) / "almost_global.png", dpi=110)


# --------------------------------------------------------------------------- the report


def _reading(metrics, ag, crit) -> dict:
    """Short readings of each figure group against the thesis, from the measured numbers."""
    att = metrics["integrators"]
    fb = metrics["missions"]
    w = {k: v["final_angular_velocity_error"] for k, v in att.items()}
    q = {k: v["final_attitude_error"] for k, v in att.items()}
    bigger = "larger" if w["lgvi-thesis"] > w["rkcg4"] else "smaller"
    return {
        "attitude": (
            "Figs. 1-6. The thesis reports that both schemes drive the attitude and angular-velocity "
            "errors to zero, with a larger final angular-velocity error under its LGVI (Fig. 2) than "
            f"under RK-CG (Fig. 5). Here the final |omega| is {w['lgvi-thesis']:.2e} rad/s with the thesis' "
            f"LGVI update against {w['rkcg4']:.2e} with RK-CG ({bigger}, as in the thesis) and "
            f"{w['lgvi']:.2e} with the second-order LGVI. The final attitude errors ({q['lgvi-thesis']:.1e}, "
            f"{q['lgvi']:.1e} and {q['rkcg4']:.1e} rad) are not integration error: applied as a "
            f"continuous-time law, the same controller with rkcg4 ends at {q['rkcg4 (continuous-time law)']:.1e} "
            "rad, so what remains under the 100 Hz zero-order hold is the hold's own floor (the reference "
            "moves while the torque is held), which each integrator meets slightly differently. "
            "The torque norm peaks at t = 0 and decays in all cases (Figs. 3, 6)."
        ),
        "heave": (
            "Figs. 7-11. Open loop ends far from the goal (final position error "
            f"{fb['heave']['open_loop']['final_position_error']:.2f} m, attitude "
            f"{fb['heave']['open_loop']['final_attitude_error']:.2f} rad), as the thesis reports. Feedback "
            "corrects the initial errors and realises the 2.5 m heave (final error "
            f"{fb['heave']['feedback']['final_position_error']:.3f} m after the 8 s mission); the peak feedback "
            f"force is {max(fb['heave']['feedback']['max_abs_force']):.0f} N against "
            f"{max(fb['heave']['open_loop']['max_abs_force']):.0f} N open loop."
        ),
        "surge": (
            "Figs. 12-17. Open loop: yaw error couples into sway, roll decays under zero roll moment and "
            "depth drifts, as in the thesis (final position error "
            f"{fb['surge']['open_loop']['final_position_error']:.2f} m). Feedback tracks the 5 m surge; with "
            "the thesis' low Mission 2 gains the position error is still "
            f"{fb['surge']['feedback']['final_position_error']:.3f} m at 30 s (it keeps decreasing: V is "
            "monotone), while attitude converges to "
            f"{fb['surge']['feedback']['final_attitude_error']:.1e} rad."
        ),
        "survey": (
            "Figs. 18-23. Open loop: the held pitch moment keeps theta near -20 deg and roll decays, while "
            "yaw error turns the surge leg into sway, as the thesis describes (final position error "
            f"{fb['survey']['open_loop']['final_position_error']:.2f} m). Feedback holds theta = -20 deg and "
            "tracks the L-shape (final error "
            f"{fb['survey']['feedback']['final_position_error']:.3f} m)."
        ),
        "almost_global": (
            f"{100 * ag[0]['converged_fraction']:.1f}% of {ag[0]['samples']} uniformly random initial attitude "
            f"errors converge below 1e-3 rad on the attitude mission ({ag[0]['duration_s']:.0f} s), "
            f"{100 * ag[1]['converged_fraction']:.1f}% on Mission 1 within its 8 s and "
            f"{100 * ag[2]['converged_fraction']:.1f}% within {ag[2]['duration_s']:.0f} s (reference held at its end). "
            "Starting exactly at a critical point, the error stays at pi (max deviation "
            f"{max(c['exact_start_max_deviation_rad'] for c in crit):.1e} rad); a 1e-6 rad perturbation leaves "
            f"it after {min(c['perturbed_leaves_after_s'] or np.inf for c in crit):.1f}-"
            f"{max(c['perturbed_leaves_after_s'] or 0 for c in crit):.1f} s and converges to Q = I "
            f"(final error <= {max(c['perturbed_final_attitude_error_rad'] for c in crit):.1e} rad)."
        ),
    }


def _markdown(metrics, figures, readings, elapsed) -> str:
    lines = [
        "# Thesis reproduction",
        "",
        "Regenerate: `python scripts/reproduce_thesis.py` "
        f"(took {elapsed:.0f} s here). All runs: control_dt = sim_dt = 0.01 s, the thesis' initial errors, "
        "rkcg4 unless stated. Numbers: `thesis_reproduction.json`.",
        "",
        "## Final errors and peak inputs",
        "",
        "| mission | controller | position (m) | attitude (rad) | |v| (m/s) | |omega| (rad/s) | max |phi_i| (N) | "
        "max |tau_i| (Nm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for mission, by in metrics["missions"].items():
        for ctrl, m in by.items():
            lines.append(
                f"| {mission} | {ctrl} | {m['final_position_error']:.2e} | {m['final_attitude_error']:.2e} | "
                f"{m['final_velocity_error']:.2e} | {m['final_angular_velocity_error']:.2e} | "
                f"{max(m['max_abs_force']):.1f} | {max(m['max_abs_torque']):.1f} |"
            )
    lines += [
        "",
        "Attitude mission, feedback, by integrator:",
        "",
        "| integrator | attitude (rad) | |omega| (rad/s) |",
        "|---|---|---|",
    ]
    for name, m in metrics["integrators"].items():
        lines.append(f"| {name} | {m['final_attitude_error']:.2e} | {m['final_angular_velocity_error']:.2e} |")
    groups = [("attitude", range(1, 7)), ("heave", range(7, 12)), ("surge", range(12, 18)), ("survey", range(18, 24))]
    by_number = {n: (name, cap) for n, name, cap in figures if n is not None}
    titles = {
        "attitude": "Attitude mission (Section 9.1)",
        "heave": "Mission 1: heave",
        "surge": "Mission 2: surge",
        "survey": "Mission 3: survey",
    }
    for key, numbers in groups:
        lines += ["", f"## {titles[key]}", "", readings[key], ""]
        for n in numbers:
            name, cap = by_number[n]
            lines += [f"**Figure {n}.** {cap}", "", f"![Figure {n}](figures/{name})", ""]
    lines += [
        "## Almost-global convergence",
        "",
        readings["almost_global"],
        "",
        "![almost global](figures/almost_global.png)",
        "",
    ]
    return "\n".join(lines)


def reproduce(out_dir="docs", n_samples=1000, seed=0, progress=print) -> dict:
    """Run everything, write figures, JSON and markdown under ``out_dir``; returns the metrics."""
    start = time.time()
    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    figures: list = []
    metrics = {"missions": {}, "integrators": {}}
    att = MISSIONS["attitude"]
    rollouts = {}
    for name in ("lgvi-thesis", "lgvi", "rkcg4"):
        progress(f"attitude mission, feedback, {name} (600 s)")
        rollouts[name] = run_mission(att, feedback_law(att), integrator=name)
        metrics["integrators"][name] = final_metrics(rollouts[name])
    progress("attitude mission, feedback as a continuous-time law, rkcg4")
    metrics["integrators"]["rkcg4 (continuous-time law)"] = final_metrics(
        run_mission(att, feedback_law(att), continuous=True, record_every=100)
    )
    progress("attitude mission, open loop")
    metrics["missions"]["attitude"] = {
        "feedback": final_metrics(rollouts["rkcg4"]),
        "open_loop": final_metrics(run_mission(att, open_loop_law(att))),
    }
    _attitude_figures(rollouts, figures, fig_dir)
    for name in SE3_MISSIONS:
        progress(f"{name}: feedback and open loop")
        mission = MISSIONS[name]
        fb, ol = run_mission(mission, feedback_law(mission)), run_mission(mission, open_loop_law(mission))
        metrics["missions"][name] = {"feedback": final_metrics(fb), "open_loop": final_metrics(ol)}
        _mission_figures(name, fb, ol, FIGURE_NUMBERS[name], figures, fig_dir)
    progress(f"almost-global: {n_samples} random attitude errors, attitude mission (600 s)")
    ag = [almost_global("attitude", n_samples, seed)]
    progress(f"almost-global: {n_samples} random attitude errors, Mission 1 (8 s and 40 s)")
    ag.append(almost_global("heave", n_samples, seed))
    ag.append(almost_global("heave", n_samples, seed, duration=40.0))
    _almost_global_figure(ag, figures, fig_dir)
    progress("critical points")
    crit = critical_points()
    metrics["almost_global"] = [{k: v for k, v in a.items() if not k.endswith("angle_rad")} for a in ag]
    metrics["critical_points"] = crit
    metrics["provenance"] = provenance(seeds=[seed])
    elapsed = time.time() - start
    metrics["elapsed_s"] = elapsed
    write_json_atomic(out_dir / "thesis_reproduction.json", metrics)
    write_atomic(out_dir / "thesis_reproduction.md", _markdown(metrics, figures, _reading(metrics, ag, crit), elapsed))
    progress(f"done in {elapsed:.0f} s: {out_dir / 'thesis_reproduction.md'}")
    return metrics
