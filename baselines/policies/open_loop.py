"""The thesis' open-loop control as a policy: feed-forward inverse dynamics along the reference."""

from __future__ import annotations

import numpy as np

from auv_gym.references import inverse_dynamics

from .base import ObservationPolicy


class OpenLoopController(ObservationPolicy):
    """Feed-forward inverse dynamics along the reference only (the thesis' open-loop control)."""

    def forces(self, f):
        g_r = np.einsum("nij,nj->ni", f["Q"], f["g"])  # R_r^T e3 = Q R^T e3
        return inverse_dynamics(
            f["nu_r"], f["Omega_r"], f["dnu_r"], f["dOmega_r"], g_r, self.params, self.attitude_only
        )
