"""The thesis' geometric tracking law as a policy on observations.

The law itself (:func:`auv_gym.control.geometric_control`, its gains and Lyapunov function) lives in
:mod:`auv_gym.control`, where the envs' residual mode uses it too.
"""

from __future__ import annotations

from auv_gym.control import GeometricGains, geometric_control_from_errors

from .base import ObservationPolicy


class GeometricController(ObservationPolicy):
    """The thesis' geometric tracking law (5.7)-(5.8), or (4.8) on the attitude mission.

    Args:
        mission (Mission | str): mission (or name) whose nominal model and thesis gains are used.
        gains: :class:`GeometricGains` (default: the thesis' for the mission).
        action_scale (array_like | None): actuator limits per action component (default: the env's).
        params (VehicleParams | None): the nominal model the law assumes (default: the mission's).
    """

    def __init__(self, mission, gains: GeometricGains | None = None, action_scale=None, params=None):
        super().__init__(mission, action_scale, params)
        self.gains = GeometricGains.thesis(self.mission.gains) if gains is None else gains

    def forces(self, f):
        return geometric_control_from_errors(
            f["x"], f["Q"], f["v"], f["omega"], f["g"], f["nu_r"], f["Omega_r"], f["dnu_r"], f["dOmega_r"],
            self.params, self.gains, self.attitude_only,
        )  # fmt: skip
