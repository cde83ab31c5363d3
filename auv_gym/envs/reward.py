"""The reward of every auv-gym environment, in one place.

``r = 1 - sum_k w_k tanh(e_k / s_k) - w_u mean(clip(a, -1, 1)^2)``, with the error norms
``e = (|x|, |log Q|, |v|, |omega|)``. The weights add up to 1, so every step's reward lies in [0, 1]
whatever the mission. tanh is linear near zero (precise tracking keeps paying) and saturates for large
errors (a diverging episode cannot dominate a batch of returns); the effort term penalises actuator
use. Rewards are positive so that ending an episode early (diverging) only forfeits reward: an agent
never gains by terminating (with rewards in [-1, 0] it would).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

ERROR_TERMS = ("position", "attitude", "velocity", "angular_velocity")
"""The four error norms, in the order of the core's error array (m, rad, m/s, rad/s)."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights ``w_k`` and scales ``s_k`` of the error terms (by name) and the effort weight ``w_u``."""

    terms: dict
    effort: float

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(weights, scales) as (4,) arrays in :data:`ERROR_TERMS` order (absent terms: weight 0)."""
        w = np.array([self.terms.get(k, (0.0, 1.0))[0] for k in ERROR_TERMS])
        s = np.array([self.terms.get(k, (0.0, 1.0))[1] for k in ERROR_TERMS])
        return w, s

    def reweighted(self, weights) -> RewardWeights:
        """These terms and scales with new weights: ``weights`` maps any of this reward's term names and
        ``"effort"`` to a weight >= 0 (the others keep theirs); the weights must still add up to 1, so that
        every step's reward stays in [0, 1]. Raises ``ValueError`` naming the key otherwise."""
        if not isinstance(weights, dict):
            raise ValueError(f"reward_weights must be a dict of weights by term name, got {weights!r}")
        allowed = [*self.terms, "effort"]
        for key, value in weights.items():
            if key not in allowed:
                raise ValueError(f"reward_weights: unknown term {key!r}; this reward's terms are {allowed}")
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
                raise ValueError(f"reward_weights[{key!r}] must be a number in [0, 1], got {value!r}")
        terms = {k: (float(weights.get(k, w)), scale) for k, (w, scale) in self.terms.items()}
        effort = float(weights.get("effort", self.effort))
        total = sum(w for w, _ in terms.values()) + effort
        if abs(total - 1.0) > 1e-9:
            raise ValueError(f"reward_weights: the weights must add up to 1 (the reward stays in [0, 1]); with "
                             f"{weights!r} they add up to {total:g}")  # fmt: skip
        return RewardWeights(terms, effort)

    def describe(self) -> str:
        """The reward's terms in words, for the env docstrings."""
        units = {"position": "m", "attitude": "rad", "velocity": "m/s", "angular_velocity": "rad/s"}
        symbols = {"position": "|x|", "attitude": "|log Q|", "velocity": "|v|", "angular_velocity": "|omega|"}
        names = [k for k in ERROR_TERMS if k in self.terms]
        return (
            f"e = ({', '.join(symbols[k] for k in names)}), "
            f"w = ({', '.join(f'{self.terms[k][0]:g}' for k in names)}), "
            f"s = ({', '.join(f'{self.terms[k][1]:g} {units[k]}' for k in names)})"
        )


SE3_REWARD = RewardWeights(
    {"position": (0.4, 0.1), "attitude": (0.25, 0.2), "velocity": (0.1, 0.1), "angular_velocity": (0.1, 0.2)},
    effort=0.15,
)
"""The SE(3) missions' reward (heave, surge, survey, track)."""

SO3_REWARD = RewardWeights({"attitude": (0.6, 0.2), "angular_velocity": (0.25, 0.2)}, effort=0.15)
"""The attitude mission's reward."""


@njit(cache=True, error_model="numpy")
def rewards(err, a, weights, scales, effort_weight, out):
    """out[n] = 1 - sum_k weights[k] tanh(err[n, k] / scales[k]) - effort_weight * mean(clip(a[n])^2).

    Shapes: err (N, 4), a (N, dim), weights and scales (4,), out (N,)."""
    for n in range(err.shape[0]):
        r = 0.0
        for k in range(4):
            r += weights[k] * math.tanh(err[n, k] / scales[k])
        effort = 0.0
        for j in range(a.shape[1]):
            c = min(max(a[n, j], -1.0), 1.0)
            effort += c * c
        out[n] = 1.0 - (r + effort_weight * effort / a.shape[1])
