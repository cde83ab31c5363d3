"""Rendering: frames of the single env, the native vector env and the SB3 VecEnv (auv_gym.envs.render)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401
from auv_gym.envs.render import (
    _VIEWS,
    AXIS_LENGTH,
    FRAME_SIZE,
    HULL_FACE,
    MARGIN,
    ODIN_RADIUS,
    REFERENCE_COLOR,
    TrackingRenderer,
    layout,
)

pytest.importorskip("matplotlib")

FULL_SURGE = np.array([1.0, 0, 0, 0, 0, 0], np.float32)


def hull_pixels(frame: np.ndarray) -> int:
    """How many pixels show ODIN's hull: its face colour at alpha 0.75 over the panel's background
    (within 12 levels per channel, for the grid lines under it and the antialiased rim)."""
    face = np.array([int(HULL_FACE[k : k + 2], 16) for k in (1, 3, 5)])
    panel = np.array([0xFB, 0xFB, 0xFD])
    blended = 0.75 * face + 0.25 * panel
    return int(np.all(np.abs(frame.astype(float) - blended) <= 12, axis=2).sum())


def disc_area(box) -> float:
    """The area in pixels of ODIN's disc when the views are fitted to the world box (2, 3)."""
    panel, xlim, _ = layout(*box)[0]
    scale = panel[2] / (xlim[1] - xlim[0])  # px/m
    return np.pi * (ODIN_RADIUS * scale) ** 2


@pytest.mark.slow
def test_frame_without_pyplot_in_a_fresh_process():
    """rgb_array frames come from an Agg canvas: pyplot is never imported (it would switch the user's
    backend) and 25 envs rendering at once raise no warning (pyplot warns past 20 open figures)."""
    script = textwrap.dedent("""
        import sys, warnings
        warnings.simplefilter("error")
        import gymnasium as gym
        import numpy as np
        import auv_gym
        envs = [gym.make("AUVHeave-v0", render_mode="rgb_array") for _ in range(25)]
        for env in envs:
            env.reset(seed=0)
            env.step(np.zeros(6, np.float32))
            frame = env.render()
            assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8, (frame.shape, frame.dtype)
        assert "matplotlib.pyplot" not in sys.modules
        print("ok")
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


def test_frame_shows_odin_in_both_views():
    env = gym.make("AUVSurvey-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"initial_error": "thesis"})
    frame = env.render()
    assert frame.shape == (*FRAME_SIZE, 3) and frame.dtype == np.uint8
    # two discs of radius 0.32 m (about 780 px each at the survey's 49 px/m); half of that is a safe
    # floor whatever the axes and the reference drawn over them
    assert hull_pixels(frame) > 2 * 0.5 * disc_area(env.unwrapped._renderer.view_box)


def test_trail_recorded_at_every_step_without_rendering():
    """The path is recorded in step(): a frame taken after N steps, with no frame in between, holds
    the N + 1 positions visited, and draws them."""
    env = gym.make("AUVSurge-v0", render_mode="rgb_array")
    plain = gym.make("AUVSurge-v0")
    env.reset(seed=3)
    plain.reset(seed=3)
    visited = [plain.unwrapped.state["b"]]
    for _ in range(60):
        env.step(FULL_SURGE)
        plain.step(FULL_SURGE)
        visited.append(plain.unwrapped.state["b"])
    renderer = env.unwrapped._renderer
    np.testing.assert_array_equal(renderer.trail.points, np.array(visited))  # the same physics: exact
    with_trail = env.render()
    renderer.trail.clear()
    renderer.record()  # only the current position
    without_trail = env.render()
    # the vehicle surged about a metre: its path is a line some 60 px long in each view
    assert np.any(with_trail != without_trail, axis=2).sum() > 100
    env.reset(seed=4)
    assert renderer.trail.points.shape == (1, 3)  # a reset starts a new trail


def test_render_is_deterministic_and_leaves_the_simulation_alone():
    """Rendering at every step changes no observation or reward (bit for bit), and a frame depends on
    the state only: two envs in the same state give the same pixels, however often they rendered."""
    rendering = gym.make("AUVHeave-v0", render_mode="rgb_array")
    plain = gym.make("AUVHeave-v0")
    rarely = gym.make("AUVHeave-v0", render_mode="rgb_array")
    results = [env.reset(seed=7, options={"initial_error": "thesis"})[0] for env in (rendering, plain, rarely)]
    np.testing.assert_array_equal(results[0], results[1])
    rng = np.random.default_rng(0)
    for _ in range(40):
        action = rng.uniform(-0.2, 0.2, 6).astype(np.float32)
        a = rendering.step(action)
        b = plain.step(action)
        rarely.step(action)
        rendering.render()
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]
    first, again = rendering.render(), rendering.render()
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(first, rarely.render())


def test_views_widen_when_the_vehicle_leaves_them():
    """Pushed sideways out of the surge mission's narrow views, ODIN stays in the picture, whole; the
    next reset brings the mission's views back."""
    env = gym.make("AUVSurge-v0", render_mode="rgb_array")
    env.reset(seed=0, options={"initial_error": "thesis"})
    renderer = env.unwrapped._renderer
    env.render()
    sway = np.array([0, 1.0, 0.3, 0, 0, 0], np.float32)
    for _ in range(80):  # 4 s at full sway: some 2.5 m off the path, past the views' 0.9 m margin
        _, _, terminated, _, _ = env.step(sway)
        assert not terminated
    b = env.unwrapped.state["b"]
    assert b[1] > 2
    frame = env.render()
    box = renderer.view_box
    assert np.all(box[0] + MARGIN <= b + 1e-12) and np.all(b <= box[1] - MARGIN + 1e-12)
    assert hull_pixels(frame) > 2 * 0.5 * disc_area(box)  # both discs, whatever is drawn over them
    env.reset(seed=0, options={"initial_error": "thesis"})
    env.render()
    np.testing.assert_array_equal(renderer.view_box, renderer.mission_box)


def reference_path_pixels(frame: np.ndarray, box, b) -> int:
    """How many pixels of the panels show the reference's grey (within 12 levels per channel) farther
    than AXIS_LENGTH + 0.2 m from the vehicle at b (3,): the reference path away from the vehicle, its
    reference pose and their axes (the views fitted to the world box (2, 3))."""
    grey = np.array([int(REFERENCE_COLOR[k : k + 2], 16) for k in (1, 3, 5)])
    mask = np.all(np.abs(frame.astype(float) - grey) <= 12, axis=2)
    rows, cols = np.indices(mask.shape)
    total = 0
    for (i, j, *_), ((left, bottom, w, h), xlim, ylim) in zip(_VIEWS, layout(*box), strict=True):
        top = FRAME_SIZE[0] - bottom - h  # matplotlib counts from the bottom; ylim[0] is the panel's bottom
        inside = (cols > left + 2) & (cols < left + w - 2) & (rows > top + 2) & (rows < top + h - 2)  # no spines
        scale = w / (xlim[1] - xlim[0])  # px/m, one scale on both axes
        cx, cy = left + (b[i] - xlim[0]) * scale, top + (b[j] - ylim[1]) * scale
        far = np.hypot(cols - cx, rows - cy) > (AXIS_LENGTH + 0.2) * scale
        total += int((mask & inside & far).sum())
    return total


def test_track_frames_show_each_episodes_reference():
    """AUVTrack-v0 draws a reference per episode: each reset's frame shows that episode's path (not the
    placeholder at the origin the env is built with) in views fitted to it. A path that is a dot under
    the vehicle (AUVAttitude-v0's) has none; a drawn one has tens or more (58 and 107 for seeds 0 and 1
    when written, 28 for seed 2's short path), so 20 separates them."""
    env = gym.make("AUVTrack-v0", render_mode="rgb_array")
    renderer = env.unwrapped._renderer
    frames, boxes = [], []
    for seed in (0, 1):
        env.reset(seed=seed)
        frames.append(env.render())
        boxes.append(renderer.view_box)
        np.testing.assert_array_equal(renderer.view_box, renderer.mission_box)
        assert np.ptp(renderer.reference_path, axis=0).max() > 0.5  # m: a path, not a point
        assert reference_path_pixels(frames[-1], boxes[-1], env.unwrapped.state["b"]) > 20
    assert not np.array_equal(frames[0], frames[1]) and not np.array_equal(boxes[0], boxes[1])
    still = gym.make("AUVAttitude-v0", render_mode="rgb_array")
    still.reset(seed=0)
    assert reference_path_pixels(still.render(), still.unwrapped._renderer.view_box, still.unwrapped.state["b"]) == 0


def test_layout_one_scale_and_the_box_inside():
    """Both views at one scale, equal on both axes, and every view holds the world box."""
    for lo, hi in (((0, 0, 0), (5, 0, 0)), ((0, 0, 0), (0, 0, 2.5)), ((0, 0, 0), (5, 2, 0)), ((0, 0, 0), (0, 0, 0))):
        lo, hi = np.array(lo, float) - MARGIN, np.array(hi, float) + MARGIN
        scales = []
        for (i, j), (box, xlim, ylim) in zip(((0, 1), (0, 2)), layout(lo, hi), strict=True):
            sx, sy = box[2] / (xlim[1] - xlim[0]), box[3] / (ylim[0] - ylim[1])
            scales += [sx, sy]
            tol = 1e-9  # m, round-off of the centring
            assert xlim[0] - tol <= lo[i] and hi[i] <= xlim[1] + tol
            assert ylim[1] - tol <= lo[j] and hi[j] <= ylim[0] + tol
            assert box[0] >= 0 and box[1] >= 0 and box[0] + box[2] <= FRAME_SIZE[1] and box[1] + box[3] <= FRAME_SIZE[0]
        np.testing.assert_allclose(scales, scales[0], rtol=1e-12)  # one scale, up to round-off


def test_vector_env_renders_env_0():
    """gym.make_vec(..., render_mode="rgb_array") draws env 0: its path is env 0's (the same as a single
    env seeded alike), and restarts when env 0 is reset automatically."""
    venv = gym.make_vec("AUVHeave-v0", num_envs=3, render_mode="rgb_array", max_episode_steps=30)
    single = gym.make("AUVHeave-v0", render_mode="rgb_array")
    venv.reset(seed=11)
    single.reset(seed=11)
    actions = np.tile(FULL_SURGE, (3, 1))
    for _ in range(20):
        venv.step(actions)
        single.step(FULL_SURGE)
    frame = venv.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (*FRAME_SIZE, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(venv.unwrapped._renderer.trail.points, single.unwrapped._renderer.trail.points)
    for _ in range(11):  # past the 30-step episode: the 31st step resets env 0
        venv.step(actions)
    assert venv.unwrapped._renderer.trail.points.shape == (1, 3)
    assert venv.render().shape == (*FRAME_SIZE, 3)
    venv.close()


def test_vector_env_render_mode_checked():
    with pytest.raises(ValueError, match="render_mode"):
        gym.make_vec("AUVHeave-v0", num_envs=2, render_mode="ascii")
    venv = gym.make_vec("AUVHeave-v0", num_envs=2)
    venv.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert venv.render() is None


def test_renderer_arguments_checked():
    core = gym.make("AUVHeave-v0").unwrapped.core
    for kwargs, name in (({"mode": "ascii"}, "mode"), ({"index": 1}, "index"), ({"fps": 0}, "fps")):
        with pytest.raises(ValueError, match=name):
            TrackingRenderer(core, **kwargs)


def test_human_mode_without_a_display(monkeypatch):
    """Without a display, human mode warns once and shows nothing; the env runs on unchanged."""
    if not sys.platform.startswith("linux"):
        pytest.skip("a display is detected through $DISPLAY on Linux only")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("AUVHeave-v0", render_mode="human")
    plain = gym.make("AUVHeave-v0")
    with pytest.warns(UserWarning, match="no display"):
        obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, plain.reset(seed=0)[0])
    for _ in range(3):
        np.testing.assert_array_equal(env.step(FULL_SURGE)[0], plain.step(FULL_SURGE)[0])
    assert env.render() is None
    env.close()


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run for a headless display")
def test_human_mode_opens_a_window_under_xvfb():
    """With a display, human mode shows each frame in a tkinter window at render_fps (in a fresh
    process on a virtual X display, so no window appears on the developer's screen)."""
    script = textwrap.dedent("""
        import time, warnings
        warnings.simplefilter("error")
        import gymnasium as gym
        import numpy as np
        import auv_gym
        env = gym.make("AUVHeave-v0", render_mode="human")
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(10):
            env.step(np.zeros(6, np.float32))
        elapsed = time.perf_counter() - t0
        photo = env.unwrapped._renderer._window.photo
        assert (photo.width(), photo.height()) == (480, 480)
        assert elapsed >= 9 / 20, elapsed  # 11 frames (reset + 10 steps) at 20 fps: at least 0.45 s
        env.close()
        print("ok")
    """)
    result = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"


def test_sb3_vec_env_renders_env_0_and_records_a_video(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("moviepy")
    from stable_baselines3.common.vec_env import VecVideoRecorder

    from auv_gym.envs.sb3 import AUVSB3VecEnv

    venv = AUVSB3VecEnv("AUVHeave-v0", 2, render_mode="rgb_array")
    assert venv.metadata["render_fps"] == 20
    venv.reset()
    venv.step(np.tile(FULL_SURGE, (2, 1)))
    frame = venv.render()
    assert frame.shape == (*FRAME_SIZE, 3) and frame.dtype == np.uint8
    images = venv.get_images()
    assert len(images) == 2 and images[1] is None
    np.testing.assert_array_equal(images[0], frame)
    recorder = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=10)
    recorder.reset()
    for _ in range(12):
        recorder.step(np.tile(FULL_SURGE, (2, 1)))
    recorder.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
