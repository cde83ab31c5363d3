"""Single-vehicle Gymnasium environments, one per mission."""

from __future__ import annotations

import sys
import textwrap

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from ..references import unpack
from . import reward
from .core import REASONS, SE3_FIELDS, SO3_FIELDS, TrackingCore, field_slices, info_dict
from .options import env_options, options_doc, show_options
from .registry import ENV_IDS, ENVS
from .render import TrackingRenderer
from .time_limits import LENGTH_DOC, check_registered_length, time_limit_of

_COMMON_DOC = """
    ## Action Space
    ``Box(-1, 1, ({action_dim},), float32)``: {action_text} Each component is scaled by the actuator
    limit of its axis (150 N for forces, 60 Nm for torques); actions outside [-1, 1] are clipped to the
    action space. The action is held for ``control_dt`` (zero-order hold) while the physics advances in
    steps of ``sim_dt``.

    ## Observation Space
    ``Box(-bound, bound, ({obs_dim},), float32)``, SI units, body or reference frame as stated. The
    bounds are loose physical limits: episodes terminate well inside them.

{obs_table}
    Together these are exactly what the geometric controller needs, so
    ``baselines.GeometricController.for_env(env)`` acts on the observation alone.

    ## Rewards
    Dense, in [0, 1] at every step whatever the mission (``auv_gym.envs.reward``):
    ``r = 1 - sum_k w_k tanh(e_k / s_k) - {effort_weight:g} * mean(clip(a, -1, 1)^2)`` with {reward_text}
    (the weights add up to 1). tanh is linear near zero (precise tracking keeps paying) and saturates for
    large errors (a diverging episode cannot dominate a batch of returns); the effort term penalises
    actuator use. Rewards are positive so that terminating early never pays: a return is at most the
    episode's number of steps.

    ## Starting State
    The reference starts at rest at b = 0, R = I. ``reset(options={{"initial_error": ...}})`` chooses the
    initial tracking errors: ``"random"`` (default; see ``auv_gym.envs.initial_errors.InitialErrorSampler``:
    attitude error up to 75 deg about a random axis{random_text}), ``"global"`` (the attitude error
    Haar-uniform on SO(3), the other errors as ``"random"``: the almost-global tasks' draw, for that reset;
    the autoresets that follow draw ``"random"``), ``"thesis"`` (exactly the thesis' initial state), or a
    dict with any of ``x`` (3,), ``Q`` (3, 3), ``v`` (3,), ``omega`` (3,).
    Random draws use the env's ``np_random``: the same seed gives the same episode.

    ## Episode End
    - Truncation: Gymnasium's TimeLimit, registered with ``max_episode_steps={max_steps}`` (the
      mission's {duration:g} s at the default ``control_dt=0.05``); ``gym.make("{env_id}",
      max_episode_steps=K)`` changes it. Past the mission's end the reference holds its final pose at
      rest. The env class itself never truncates.
{length_doc}
    - Termination: the vehicle diverged: non-finite state, position error over 5 m or angular
      velocity error over 10 rad/s; ``info["termination_reason"]`` says which.
{after_end}
    ## Arguments
    ``gym.make("{env_id}", **kwargs)`` with, all optional:

{options_list}
    - ``render_mode=None``: ``"rgb_array"`` (480 x 480 frames: two orthographic views of ODIN, its
      axes, the reference and both paths; see ``auv_gym.envs.render``) or ``"human"`` (those frames in
      a tkinter window where a display exists; otherwise a warning and nothing shown).
    - ``mission=None``: a user-defined ``auv_gym.missions.Mission`` to track instead.
    - ``max_episode_steps``: read by ``gym.make`` (the TimeLimit), see Episode End.

    ``info`` holds ``t`` (s), ``position_error`` (m), ``attitude_error`` (rad), ``velocity_error``
    (m/s), ``angular_velocity_error`` (rad/s) and ``control`` (the applied (6,) force and torque, N
    and Nm); with ``action_mode="thrusters"`` also ``thrust`` (what each thruster delivered, N) and
    ``saturated`` (whether its command asked for at least its limit).
    ``env.unwrapped.state`` is the vehicle's state and ``env.unwrapped.reference(t)`` the
    reference at time t.

    ## Version History
    - v0: initial release.
"""

AFTER_END_DOC = """\
    - After the end: ``step()`` once the episode has returned ``terminated=True`` or ``truncated=True``
      (the TimeLimit's too), without ``reset()``, raises ``auv_gym.envs.tracking.EpisodeEndedError``
      (a Gymnasium ``ResetNeeded`` and a ``RuntimeError``) naming ``reset()``, and changes nothing.
      It raises where Gymnasium's CartPole only warns because the benchmark's returns are published:
      a training loop with a reset bug would otherwise add rewards from a diverged or finished
      vehicle, and a warning is easily lost (Python shows it once per call site; a worker's log hides
      it). SB3's ``Monitor`` raises likewise. Any ``gymnasium.wrappers.TimeLimit`` whose ``reset()``
      started the episode counts (``gym.make``'s, or one of your own): the env finds it at
      ``reset()``. The vector env and the SB3 VecEnv reset a finished env by themselves, and so do
      Gymnasium's vector envs over ``gym.make`` envs in their autoreset modes: none of them raises this.
"""
"""The Episode End entry on stepping after the episode's end, shared by every single env's docstring."""


class EpisodeEndedError(ResetNeeded, RuntimeError):
    """``step()`` on a single env whose episode has ended (or before its first ``reset()``): call ``reset()``.

    A Gymnasium ``ResetNeeded`` (what ``OrderEnforcing`` raises for a step before the first reset) and
    a ``RuntimeError``. Raised before anything changes.
    """


@show_options
class AUVTrackingEnv(gym.Env):
    """Trajectory tracking of the ODIN AUV on one mission (see the mission-specific subclasses).

    ``AUVTrackingEnv(mission=my_mission)`` tracks a user-defined :class:`~auv_gym.missions.Mission`
    (e.g. built from :class:`~auv_gym.references.SegmentPath` segments) with the same spaces, reward
    and options as the registered envs; the vector env takes the same ``mission`` argument. The class
    never truncates by itself: wrap it in ``gymnasium.wrappers.TimeLimit(env, max_episode_steps=K)``
    (``gym.make`` does that for the registered ids), as for Gymnasium's MuJoCo envs; a step after
    its truncation raises :class:`EpisodeEndedError` as one after a termination does (see Episode End
    in a registered env's docstring).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    mission_name = "heave"

    def __init__(self, *, render_mode: str | None = None, mission=None, **options):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        mission = self.mission_name if mission is None else mission
        self.core = TrackingCore(mission, num_envs=1, **env_options(options, type(self).__name__))
        check_registered_length(self.core.mission_steps, sys._getframe(1))
        self._attach_core(render_mode)

    def _attach_core(self, render_mode) -> None:
        """Spaces, render settings and state derived from ``self.core`` (shared with subclasses)."""
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1 / self.core.control_dt))}
        self.action_space = spaces.Box(-1.0, 1.0, (self.core.action_dim,), np.float32)
        self.observation_space = spaces.Box(self.core.obs_low, self.core.obs_high, dtype=np.float32)
        self.obs_slices = field_slices(self.core.fields)
        # Created now, not at the first frame: it records the path at every step (its figure waits for a frame).
        self._renderer = None
        if render_mode is not None:
            self._renderer = TrackingRenderer(self.core, 0, render_mode, self.metadata["render_fps"])
        self._episode_end = "no reset() yet"  # None while an episode runs, else why it is over
        # The TimeLimit whose reset() started this episode, if any. A plain reference (a cycle through the
        # wrappers, which the collector frees): a weak one would not pickle, and would make a deepcopy
        # watch the original's TimeLimit.
        self._time_limit = None

    @property
    def mission(self):
        """The :class:`~auv_gym.missions.Mission` tracked."""
        return self.core.mission

    @property
    def state(self) -> dict:
        """The vehicle's state now: b, R, nu, Omega (copies)."""
        return self.core.state(0)

    def reference(self, t) -> dict:
        """The reference at time t (s): b (3,), R (3, 3), nu, Omega, dnu, dOmega (3,); for a 1-D array
        of M times, each with a leading axis of M."""
        return unpack(self.core.reference_rows(t), squeeze=np.ndim(t) == 0)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        reset_kwargs = self.core.parse_reset_options(options)  # before anything changes
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random
        self.core.reset_one(0, **reset_kwargs)
        self._episode_end = None
        self._time_limit = time_limit_of(self)
        info = self.core.info(0)
        if self.core.dist is not None:
            info["disturbance"] = self.core.reset_reports[0]
        if self._renderer is not None:
            self._renderer.restart()
        if self.render_mode == "human":
            self.render()
        return self.core.obs[0].copy(), info

    def step(self, action):
        if self._episode_end is not None:
            raise EpisodeEndedError(self._refusal())
        limit = self._time_limit
        if limit is not None and limit._elapsed_steps >= limit._max_episode_steps:  # it returned truncated=True
            self._episode_end = "truncated=True (by its TimeLimit)"
            raise EpisodeEndedError(self._refusal())
        core = self.core
        reward, reason, truncated, t = core.step_one(action)  # raises before anything changes
        terminated = reason != 0
        info = info_dict(t, core.err[0].tolist(), core.control_row, core.estimation_info(0))
        if core.thrusters is not None:
            info.update(core.thruster_info(0))
        if terminated:
            info["termination_reason"] = REASONS[reason]
            self._episode_end = f"terminated=True ({info['termination_reason']})"
        elif truncated:
            self._episode_end = "truncated=True"
        if self._renderer is not None:
            self._renderer.record()
        if self.render_mode == "human":
            self.render()
        return core.obs[0].copy(), reward, terminated, truncated, info

    def _refusal(self) -> str:
        """The message of the :class:`EpisodeEndedError` a step raises now."""
        if self._episode_end == "no reset() yet":
            return "step() called before reset(): call reset() to start an episode"
        return (
            f"step() called after this episode returned {self._episode_end}, without reset(): call reset() "
            "to start a new episode (auv-gym refuses to step a vehicle whose episode is over; any further "
            "steps would be undefined behavior, see Episode End in the env's docstring)"
        )

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        return self._renderer.render(self.spec.id if self.spec is not None else self.mission.name)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()  # keeps recording the path: a later render() draws it


def observation_table(fields) -> tuple[str, int]:
    """An observation layout as a Markdown table (index, field, meaning, bound) and its length."""
    rows, i = [], 0
    for name, size, bound, meaning in fields:
        index = f"{i}-{i + size - 1}" if size > 1 else f"{i}"
        rows.append(f"    | {index} | {name} | {meaning} | {bound:g} |")
        i += size
    return "    | index | field | meaning | bound |\n    |---|---|---|---|\n" + "\n".join(rows) + "\n", i


def _document(cls, description, action_text, random_text, lgvi_text=""):
    """Write the env's docstring, in Gymnasium's sections, from the one observation table and reward."""
    attitude = cls.mission_name == "attitude"
    table, i = observation_table(SO3_FIELDS if attitude else SE3_FIELDS)
    weights = reward.SO3_REWARD if attitude else reward.SE3_REWARD
    entry = ENVS[ENV_IDS[cls.mission_name]]
    cls.__doc__ = f"""{description}
{_COMMON_DOC.format(
        action_dim=3 if attitude else 6, action_text=action_text, obs_dim=i, obs_table=table,
        effort_weight=weights.effort, reward_text=weights.describe(), random_text=random_text,
        duration=entry.duration, max_steps=entry.max_episode_steps, env_id=entry.env_id,
        options_list=options_doc(integrators=lgvi_text), after_end=AFTER_END_DOC,
        length_doc=textwrap.indent(LENGTH_DOC, "      ").replace("      ", "    - Length: ", 1),
    )}"""  # fmt: skip
    return cls


_SE3_ACTION = "(phi_1, phi_2, phi_3, tau_1, tau_2, tau_3), body-frame force and torque."
_SE3_RANDOM = ", position error up to 0.15 m, velocity errors up to 0.05 m/s and 0.3 rad/s per axis"


_MISSION_TEXT = {
    "heave": ("Mission 1 of the thesis: ODIN (a 0.64 m spherical AUV) dives 2.5 m straight down in 8 s\n"
              "    along a quintic rest-to-rest profile, starting with attitude, position and velocity errors."),
    "surge": ("Mission 2 of the thesis: ODIN surges 5 m along the inertial e1 axis in 30 s, rest to rest,\n"
              "    starting with attitude, position and velocity errors."),
    "survey": ("Mission 3 of the thesis, an L-shaped seabed survey: pitch to -20 deg (0-5 s), surge 5 m\n"
               "    at that pitch and constant depth (5-35 s), then sway 2 m (35-47 s); ODIN is 0.82 N buoyant."),
    "attitude": ("The attitude mission of the thesis' Section 9.1: ODIN, translation locked and in an ideal\n"
                 "    fluid (no drag), tracks an attitude whose Euler angles drift linearly for 600 s."),
}  # fmt: skip
"""Each thesis mission's description, the first section of its envs' docstrings."""


def mission_class(base: type, mission: str, *bases: type) -> type:
    """The subclass of ``base`` (and ``bases``) that tracks one thesis mission, named and placed where
    the registry's entry point for that mission names it (the single env's, or the vector env's for a
    ``VectorEnv`` base); the single env's docstring is written in Gymnasium's sections, the vector
    env's points to it. Every mission's envs are made here, once for both front ends."""
    entry = ENVS[ENV_IDS[mission]]
    vector = issubclass(base, gym.vector.VectorEnv)
    module, _, name = (entry.vector_entry_point if vector else entry.entry_point).partition(":")
    cls = type(name, (base, *bases), {"mission_name": mission, "__module__": module, "__qualname__": name})
    if vector:
        cls.__doc__ = (f":class:`{base.__name__}` on the {mission} mission (``gym.make_vec(\"{entry.env_id}\", "
                       f"num_envs=N)``); the mission, spaces and options of :class:`{entry.class_name}`.")  # fmt: skip
        return cls
    if mission == "attitude":
        text = ("(tau_1, tau_2, tau_3), body-frame torque.", ", angular velocity errors up to 0.03 rad/s per axis",
                ", ``lgvi``, ``lgvi-thesis``")  # fmt: skip
    else:
        text = (_SE3_ACTION, _SE3_RANDOM)
    return _document(cls, "## Description\n    " + _MISSION_TEXT[mission], *text)


AUVHeaveEnv = mission_class(AUVTrackingEnv, "heave")
AUVSurgeEnv = mission_class(AUVTrackingEnv, "surge")
AUVSurveyEnv = mission_class(AUVTrackingEnv, "survey")
AUVAttitudeEnv = mission_class(AUVTrackingEnv, "attitude")
