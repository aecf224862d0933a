"""Headless RGB rendering (set MUJOCO_GL=egl on a machine without a display); shadows and
reflections off for speed. ``HumanViewer``: MuJoCo's interactive passive viewer, where a display
exists."""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np


def has_display() -> bool:
    """Whether an interactive window can open (an X11 / Wayland display, or macOS / Windows)."""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class HumanViewer:
    """MuJoCo's passive viewer on one (model, data) pair: ``render(data, ...)`` shows the current
    state (the camera is placed on the first call, then the user's); returns None."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData):
        import mujoco.viewer

        self._viewer = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
        self._placed = False

    def render(self, data: mujoco.MjData, lookat=(0.0, 0.0, 0.5), distance: float = 0.6,
               azimuth: float = 135.0, elevation: float = -25.0) -> None:
        if not self._placed:
            cam = self._viewer.cam
            cam.lookat[:] = lookat
            cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
            self._placed = True
        self._viewer.sync()

    def close(self) -> None:
        self._viewer.close()


class SceneRenderer:
    """Offscreen renderer of one model: ``render(data, ...) -> (height, width, 3) uint8``."""

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480):
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self._camera = mujoco.MjvCamera()
        self._option = mujoco.MjvOption()

    def render(self, data: mujoco.MjData, lookat=(0.0, 0.0, 0.5), distance: float = 0.6,
               azimuth: float = 135.0, elevation: float = -25.0, camera: str | int | None = None) -> np.ndarray:
        """Render from a named/indexed model camera, or a free camera (lookat, distance, degrees)."""
        if camera is None:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._camera.lookat[:] = lookat
            self._camera.distance, self._camera.azimuth, self._camera.elevation = distance, azimuth, elevation
            cam = self._camera
        else:
            cam = camera
        self._renderer.update_scene(data, camera=cam, scene_option=self._option)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> "SceneRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
