"""The lag margins of the tuned attitude laws (baselines/studies/lag_margin.py): the linear model against
the continuous-time bound and against the law's own code, its prediction against the simulator, and the
published table against its JSON."""

import json

import numpy as np
import pytest

from auv_gym import so3
from auv_gym.control import GeometricGains
from auv_gym.disturbances import Actuators, Disturbances
from auv_gym.params import ODIN
from baselines.harness.specs import BUILTIN_TUNED_TABLE
from baselines.policies.geometric_integral import attitude_integrand
from baselines.policies.pid import PIDController, PIDGains
from baselines.studies import REPO_ROOT
from baselines.studies.lag_margin import (
    DURATION,
    ENV,
    MAX_LAG,
    TABLES,
    axis_gains,
    lag_margin,
    lag_table,
    law_margins,
    loop_matrix,
    main,
    margins_as,
    righting_stiffness,
    spectral_radius,
)
from baselines.studies.tuning_world import CONTROL_DT, LAWS, fly, load_table

PUBLISHED = REPO_ROOT / "docs" / "results" / "lag_margin"


def _table(name):
    return load_table(TABLES[name])


@pytest.mark.parametrize("k, d", [(100.0, 30.0), (485.7, 67.3), (50.0, 40.0)])
def test_the_margin_tends_to_the_continuous_bound_as_the_step_shrinks(k, d):
    # J theta'' = a, a = lag(-(k theta + d omega)): tau J s^3 + J s^2 + d s + k is Hurwitz iff tau < d / k
    # (Routh). The sampling's loss is O(dt^2) (1 % for the stiffest of these at 0.05 s, 4e-6 at 1 ms), so at
    # 1 ms the margin agrees to 1e-5 relative.
    assert lag_margin(k, d, 0.0, inertia=5.46, dt=1e-3, tol=1e-8) == pytest.approx(d / k, rel=1e-5)


def test_the_loop_commands_what_the_pid_commands():
    # The loop's command row (no lag) against PIDController.predict on the first step of an episode, a small
    # rotation and rate about each axis: u = -(kp theta + kd omega + ki theta dt), the integral updated first.
    gains = _table("edition 2 (32 x 3)")["pid"]["attitude"]["gains"]
    pid = PIDController("attitude", gains=PIDGains(**gains), control_dt=CONTROL_DT)
    k, d, k_i = axis_gains("pid", gains)
    for axis in range(3):
        theta, omega = np.zeros(3), np.zeros(3)
        theta[axis], omega[axis] = 1e-3, -2e-3
        obs = np.zeros(pid.obs_dim)
        obs[pid.fields["Q"]] = so3.exp(theta).ravel()
        obs[pid.fields["omega"]] = omega
        action, _ = pid.predict(obs, episode_start=np.array([True]))
        row = loop_matrix(k[axis], d[axis], k_i[axis], 5.46, tau=0.0)[2]
        expected = row @ np.array([theta[axis], omega[axis], 0.0, 0.0])
        # float32 actions: 1e-6 relative of the torque
        assert action[axis] * pid.action_scale[axis] == pytest.approx(expected, rel=1e-6)


def test_the_linearised_geometric_stiffness_is_the_laws_own_torque():
    # e_Q (the torque-valued error the law and its integral weigh) for a 1e-5 rad rotation about each axis:
    # linear in the angle to 1e-4 relative (the next term is O(theta^2)).
    gains = _table("edition 2 (32 x 3)")["geometric"]["attitude"]["gains"]
    k, _, _ = axis_gains("geometric-tuned", gains)
    for axis in range(3):
        w = np.zeros(3)
        w[axis] = 1e-5
        e_q = attitude_integrand(so3.exp(w)[None], GeometricGains(**gains))[0]
        assert e_q / 1e-5 == pytest.approx(k[axis] * np.eye(3)[axis], rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("name", list(TABLES))
@pytest.mark.parametrize("law", LAWS)
def test_every_loop_loses_stability_once_as_the_lag_grows(name, law):
    # The bisection assumes one crossing: scanned on a 5 ms grid to MAX_LAG, stable below the margin and
    # not above, except within the bisection's tolerance (1e-4 s; the margin is the bracket's upper end).
    row = law_margins(law, _table(name)[BUILTIN_TUNED_TABLE[law]]["attitude"]["gains"])
    inertia = np.diag(ODIN.J)
    for axis, margin in enumerate(row["axis_margins"]):
        k, d, k_i = row["stiffness"][axis], row["damping"][axis], row["integral"][axis]
        for tau in np.arange(0.0, MAX_LAG, 0.005):
            if abs(tau - margin) > 1e-4:
                assert (spectral_radius(k, d, k_i, inertia[axis], tau) < 1.0) == (tau < margin)


def test_the_published_margins_are_the_tables_own():
    # Pure linear algebra on the committed gains: every published margin recomputes exactly.
    published = json.loads((PUBLISHED / "lag_margin.json").read_text())["results"]
    for row in published.values():
        gains = _table(row["table"])[BUILTIN_TUNED_TABLE[row["law"]]]["attitude"]["gains"]
        assert margins_as(law_margins(row["law"], gains), to_json=True)["axis_margins"] == row["axis_margins"]


def test_the_righting_moment_is_the_pids_alone():
    # B |r_CB| = 1215.8 N x 7 mm on roll and pitch, which the geometric laws cancel (docs/model.md).
    assert righting_stiffness("pid") == pytest.approx([8.5106, 8.5106, 0.0])
    assert not righting_stiffness("geometric-integral").any()
    with pytest.raises(ValueError, match="r_CB on the body z axis"):
        righting_stiffness("pid", ODIN.replace(r_cb=(0.01, 0.0, -0.007)))


def test_non_diagonal_gains_are_refused():
    gains = dict(_table("shipped")["geometric"]["attitude"]["gains"])
    gains["L_Omega"] = [[10.0, 1.0, 0.0], [1.0, 10.0, 0.0], [0.0, 0.0, 10.0]]
    with pytest.raises(ValueError, match="L_Omega must be diagonal"):
        axis_gains("geometric-tuned", gains)


def test_the_predicted_margin_is_where_the_simulated_law_breaks():
    # The edition-2 PID's attitude margin lies between 0.1 s and 0.15 s: flown on 3 episodes with the lag as
    # the only disturbance, it holds the 60 s mission at 0.1 s and loses it at 0.15 s (the published flights:
    # 1139 and 25 of about 1,180).
    table = _table("edition 2 (32 x 3)")
    margin = law_margins("pid", table["pid"]["attitude"]["gains"])["margin"]
    assert 0.1 < margin < 0.15
    held = fly("pid", table, ENV, Disturbances(actuators=Actuators(tau=0.1)), [1000, 1001, 1002], DURATION)
    lost = fly("pid", table, ENV, Disturbances(actuators=Actuators(tau=0.15)), [1000, 1001, 1002], DURATION)
    assert held["mean_return"] > 1000.0 and held["success_window"] == 1.0
    assert lost["mean_return"] < 300.0 and lost["success_window"] == 0.0


def test_the_published_table_is_its_json():
    published = json.loads((PUBLISHED / "lag_margin.json").read_text())["results"]
    rows = {key: margins_as(row, to_json=False) for key, row in published.items()}
    assert lag_table(rows) in (PUBLISHED / "lag_margin.md").read_text()
    assert {row["law"] for row in rows.values()} == set(LAWS)


def test_the_command_line_refuses_no_episodes(capsys):
    assert main(["--episodes", "0", "--out", "unused"]) == 2
    assert "--episodes must be >= 1" in capsys.readouterr().err
