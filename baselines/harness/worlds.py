"""The world a run is trained or evaluated in, as env options: one rule for every command that names a
world (``auv-gym train``, ``evaluate``, ``compare``, ``tune-rl``, and the jobs of ``auv-gym sweep``).
"""

from __future__ import annotations

NOMINAL_NAMES = ("none", "nominal")
"""The names of the nominal world (the thesis' world, the envs' default)."""


def disturbance_options(disturbances: str | None = None, severity: float = 1.0) -> dict:
    """The env options of the world ``disturbances`` at ``severity`` (``--disturbances`` and ``--severity``).

    ``None`` (no world named), ``"none"`` and ``"nominal"`` are the nominal world, which adds no option:
    the envs' default is that world, bit for bit. Any other name is passed on as ``disturbances`` (the env
    checks it against :data:`auv_gym.disturbances.PRESETS`). A severity other than 1 is passed on as
    ``severity``; with the nominal world named, so is ``disturbances="nominal"`` (scaling it leaves it
    nominal), and with no world named the env refuses it, as a severity scales nothing there."""
    nominal = disturbances in NOMINAL_NAMES
    options = {}
    if disturbances is not None and (not nominal or severity != 1.0):
        options["disturbances"] = "nominal" if nominal else disturbances
    if severity != 1.0:
        options["severity"] = severity
    return options
