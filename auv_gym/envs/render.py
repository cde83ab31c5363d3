"""Rendering of a tracking env: the vehicle's body axes, the reference pose as a ghost, the paths."""

from __future__ import annotations

import numpy as np

AXIS_LENGTH = 0.4  # m
COLORS = ("tab:red", "tab:green", "tab:blue")


class TrackingRenderer:
    """Draws the env's current frame with matplotlib (Agg for ``rgb_array``, a window for ``human``).

    The inertial frame has e3 pointing down (depth increases downwards in the picture).
    """

    def __init__(self, env, human: bool = False, size=(480, 480)):
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self.env, self.human, self.plt = env, human, plt
        self.fig = plt.figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
        self.ax = self.fig.add_subplot(projection="3d")
        mission = env.unwrapped.mission
        times = np.linspace(0.0, mission.duration, 200)
        self.ref_path = mission.reference(times)["b"]
        self.path: list = []
        span = np.ptp(self.ref_path, axis=0).max()
        self.half = max(span / 2 + 0.6, 0.8)
        self.center = (self.ref_path.max(axis=0) + self.ref_path.min(axis=0)) / 2

    def clear(self) -> None:
        self.path = []

    def _axes(self, b, R, alpha, style):
        for j in range(3):
            tip = b + AXIS_LENGTH * R[:, j]
            self.ax.plot(*zip(b, tip, strict=True), style, color=COLORS[j], alpha=alpha, lw=2)

    def render(self):
        env = self.env.unwrapped
        state = env.state
        t = float(env.core.t[0])
        ref = env.reference(t)
        self.path.append(state["b"])
        ax = self.ax
        ax.cla()
        ax.plot(*self.ref_path.T, ":", color="grey", lw=1, label="reference path")
        path = np.array(self.path)
        ax.plot(*path.T, "-", color="black", lw=1.2, label="vehicle path")
        self._axes(ref["b"], ref["R"], 0.35, "--")
        self._axes(state["b"], state["R"], 1.0, "-")
        c, h = self.center, self.half
        ax.set_xlim(c[0] - h, c[0] + h)
        ax.set_ylim(c[1] - h, c[1] + h)
        ax.set_zlim(c[2] + h, c[2] - h)  # e3 points down
        ax.set_xlabel("e1 (m)")
        ax.set_ylabel("e2 (m)")
        ax.set_zlabel("e3, down (m)")
        info = env.core.info(0)
        name = env.spec.id if env.spec else env.mission.name
        attitude_deg = np.degrees(info["attitude_error"])
        errors = f"position error {info['position_error']:.3f} m, attitude error {attitude_deg:.1f} deg"
        ax.set_title(f"{name}  t = {t:.2f} s\n{errors}", fontsize=8)
        ax.legend(loc="upper left", fontsize=6)
        self.fig.canvas.draw()
        if self.human:
            self.plt.pause(0.001)
            return None
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.plt.close(self.fig)
