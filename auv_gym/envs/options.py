"""The env options, declared once.

Every front end (the single env, the native vector env, the SB3 VecEnv, ``AUVTrack-v0``), the batched
core, the trained agents' loader and the sweep read :data:`ENV_OPTIONS`: its names, defaults and
documentation. A front end's own arguments (``num_envs``, ``render_mode``, ``mission``,
``max_episode_steps``, AUVTrack's ``difficulty`` and ``preview_horizons``) are not env options: they
choose the front end, not the world its vehicles fly in.

The values are checked where they are used (:class:`~auv_gym.envs.core.TrackingCore`), which knows
the mission they apply to; this module checks only the names.
"""

from __future__ import annotations

import inspect
import textwrap
from dataclasses import dataclass


@dataclass(frozen=True)
class EnvOption:
    """One keyword argument that every auv-gym env takes.

    Attributes:
        name: the keyword.
        default: its value when not given.
        doc: one sentence for the env docstrings (``{integrators}`` is filled per env).
        world: True where the option chooses the world the vehicle is flown in rather than what the
            agent acts on (an agent is evaluated in other worlds than the one it trained in).
    """

    name: str
    default: object
    doc: str
    world: bool = False


ENV_OPTIONS: tuple[EnvOption, ...] = (
    EnvOption("control_dt", 0.05, "control interval (s), a whole multiple of ``sim_dt``; the action is held over it."),
    EnvOption("sim_dt", 0.01, "integration step (s)."),
    EnvOption("integrator", "rkcg4", "``rkcg4``, ``cg3``, ``cg4``, ``rk4``{integrators} (``auv_gym.integrators``)."),
    EnvOption(
        "duration",
        None,
        "the mission's length (s; default the mission's); sets the phase field and when the reference starts holding.",
    ),
    EnvOption(
        "action_mode",
        "direct",
        '``"direct"`` (the normalised force and torque), ``"residual"`` '
        "(``residual_scale`` times the action added to the geometric law's normalised output, the sum "
        'saturated to [-1, 1]), ``"certified"`` (the residual corrected by the smallest change that keeps '
        "the geometric law's Lyapunov function decreasing: :mod:`auv_gym.certified`), "
        '``"thrusters"`` (one command in [-1, 1] per thruster of the vehicle: curve, deadband, lag, limit '
        "and failure, then the allocation matrix; docs/thrusters.md) or "
        '``"residual-thrusters"`` (the residual\'s wrench through the allocator to the thrusters).',
    ),
    EnvOption(
        "vehicle",
        "odin",
        '``"odin"`` (the thesis\' AUV) or ``"bluerov2-heavy"`` (its parameters and eight T200 thrusters; '
        "the wrench bounds are its allocation's axis reach: docs/thrusters.md).",
    ),
    EnvOption("residual_scale", 0.2, "the action's weight in residual mode, in (0, 2]."),
    EnvOption(
        "residual_gains",
        None,
        'the base law\'s gains in residual mode: ``"tuned"``, ``"thesis"``, a '
        "``GeometricGains`` or a dict of its fields (default: tuned where shipped, else the thesis').",
    ),
    EnvOption(
        "disturbances",
        None,
        '``"nominal"``, ``"ocean"``, ``"ocean-train"``, ``"thruster-failure"``, ``"sensors"``, ``"ocean-sensors"``, '
        "a dict of parts or an ``auv_gym.disturbances.Disturbances`` (currents, external forces, model mismatch, "
        'sensor noise, thrusters; the navigation sensors of ``observation="estimated"``); at reset '
        '``info["disturbance"]`` reports the episode\'s draw (docs/disturbances.md gives every range and its '
        "source).",
        world=True,
    ),
    EnvOption(
        "observation",
        "true",
        '``"true"`` (the tracking errors of the true state) or ``"estimated"`` (those of a navigation '
        "filter's estimate, fed by an IMU, a DVL, a depth sensor, a compass and acoustic fixes at every "
        "``sim_dt``: ``auv_gym.sensors``, ``auv_gym.estimator``; the sensors are the ``disturbances``' "
        "``sensors`` part, default ``Sensors()``); reward, termination and the info's errors stay on the "
        'truth, and ``info`` adds the estimation errors (docs/sensors.md, "In the envs").',
    ),
    EnvOption(
        "reward_weights",
        None,
        "the reward's weights by term name (``position``, ``attitude``, ``velocity``, ``angular_velocity``; "
        "the attitude plant: ``attitude``, ``angular_velocity``) and ``effort``, each in [0, 1], the others "
        "the mission's, all adding up to 1 (default: the mission's; ``auv_gym.envs.reward``).",
    ),
    EnvOption(
        "severity",
        1.0,
        "every disturbance range times this (``auv_gym.disturbances.scaled``): 0 is the "
        "nominal world bit for bit, 1 the world given, 2 twice every range; needs ``disturbances``.",
        world=True,
    ),
)
"""Every env option, in the order the docstrings list them."""

OPTION_NAMES: tuple[str, ...] = tuple(o.name for o in ENV_OPTIONS)
"""The env options' names."""

WORLD_OPTION_NAMES: tuple[str, ...] = tuple(o.name for o in ENV_OPTIONS if o.world)
"""The options that choose the world (an agent's evaluation sets them; its training record keeps them apart)."""

DEFAULTS: dict = {o.name: o.default for o in ENV_OPTIONS}
"""Option name -> default value."""


def env_options(options: dict, where: str) -> dict:
    """Every env option's value: the defaults updated by ``options``.

    Raises ``TypeError`` (as Python does for an unexpected keyword argument) naming the first unknown
    key, ``where`` it was passed, and the options there are."""
    unknown = [k for k in options if k not in DEFAULTS]
    if unknown:
        raise TypeError(f"{where} got an unexpected keyword argument {unknown[0]!r}; the env options are "
                        f"{list(OPTION_NAMES)}")  # fmt: skip
    return {**DEFAULTS, **options}


def option_parameters() -> list[inspect.Parameter]:
    """The env options as keyword-only parameters with their defaults (for a front end's signature)."""
    return [inspect.Parameter(o.name, inspect.Parameter.KEYWORD_ONLY, default=o.default) for o in ENV_OPTIONS]


def show_options(cls: type) -> type:
    """Class decorator: ``cls.__init__(self, <its own arguments>, **options)`` shows the env options in
    its signature (``help(cls)``, ``inspect.signature``, IDEs), after its own arguments."""
    init = cls.__init__
    own = [p for p in inspect.signature(init).parameters.values() if p.kind != inspect.Parameter.VAR_KEYWORD]
    names = {p.name for p in own}
    positional = [p for p in own if p.kind != inspect.Parameter.KEYWORD_ONLY]
    keyword = [p for p in own if p.kind == inspect.Parameter.KEYWORD_ONLY]
    keyword += [p for p in option_parameters() if p.name not in names]
    init.__signature__ = inspect.Signature(positional + keyword)
    return cls


def options_doc(indent: str = "    ", integrators: str = "", skip: tuple = ()) -> str:
    """The env options as a Markdown list for an env docstring (``integrators`` names the extra
    integrators the env's plant allows, e.g. ``", lgvi"``; ``skip``: options the env refuses)."""
    shown = (o for o in ENV_OPTIONS if o.name not in skip)
    items = (f"- ``{o.name}={_literal(o.default)}``: {o.doc.format(integrators=integrators)}" for o in shown)
    wrap = dict(width=108, initial_indent=indent, subsequent_indent=indent + "  ", break_on_hyphens=False)
    return "\n".join(textwrap.fill(item, **wrap) for item in items)


def _literal(value) -> str:
    """A default as the docs write it: strings in double quotes."""
    return f'"{value}"' if isinstance(value, str) else repr(value)
