"""The lag margins of the tuned attitude laws (baselines/studies/lag_margin.py): the linear model against
the continuous-time bound and against the law's own code, its prediction against the simulator, and the
published table against its JSON."""

import json
import math

import numpy as np
import pytest

from auv_gym import so3
from auv_gym.control import GeometricGains
from auv_gym.disturbances import Actuators, Disturbances
from auv_gym.params import ODIN
from baselines.policies.geometric_integral import attitude_integrand
from baselines.studies import REPO_ROOT
from baselines.studies.lag_margin import (
    DURATION,
    ENV,
    LAWS,
    TABLES,
    axis_gains,
    lag_margin,
    lag_table,
    law_margins,
    main,
    spectral_radius,
)
from baselines.studies.tuning_world import fly

PUBLISHED = REPO_ROOT / "docs" / "results" / "lag_margin"


def _table(name):
    return json.loads((REPO_ROOT / TABLES[name]).read_text())


@pytest.mark.parametrize("k, d", [(100.0, 30.0), (485.7, 67.3), (50.0, 40.0)])
def test_the_margin_tends_to_the_continuous_bound_as_the_step_shrinks(k, d):
    # J theta'' = a, a = lag(-(k theta + d omega)): tau J s^3 + J s^2 + d s + k is Hurwitz iff tau < d / k
    # (Routh). Sampled at 1 ms the margin agrees to 1e-4 relative (the sampling's phase loss is O(dt)).
    assert lag_margin(k, d, 0.0, inertia=5.46, dt=1e-3, tol=1e-7) == pytest.approx(d / k, rel=1e-4)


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
    # The bisection assumes one crossing: scanned on a 5 ms grid to 1 s, stable below the margin, not above.
    gains = _table(name)[{"geometric-tuned": "geometric"}.get(law, law)]["attitude"]["gains"]
    k, d, k_i = axis_gains(law, gains)
    inertia = np.diag(ODIN.J)
    for axis, margin in enumerate(law_margins(law, gains)["axis_margins"]):
        for tau in np.arange(0.0, 1.0, 0.005):
            stable = spectral_radius(k[axis], d[axis], k_i[axis], inertia[axis], tau) < 1.0
            assert stable == (tau < margin - 1e-3) or abs(tau - margin) <= 1e-3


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
    rows = {key: {**row, "margin": math.inf if row["margin"] is None else row["margin"],
                  "axis_margins": [math.inf if m is None else m for m in row["axis_margins"]]}
            for key, row in published.items()}  # fmt: skip
    assert lag_table(rows) in (PUBLISHED / "lag_margin.md").read_text()
    assert {row["law"] for row in rows.values()} == set(LAWS)


def test_the_command_line_refuses_no_episodes(capsys):
    assert main(["--episodes", "0", "--out", "unused"]) == 2
    assert "--episodes must be >= 1" in capsys.readouterr().err
