"""Headless RGB rendering (set MUJOCO_GL=egl on a machine without a display); shadows and
reflections off for speed."""

from __future__ import annotations

import mujoco
import numpy as np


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
