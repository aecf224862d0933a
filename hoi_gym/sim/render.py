"""Headless RGB rendering (set MUJOCO_GL=egl on a machine without a display); shadows and
reflections off for speed. ``HumanViewer``: MuJoCo's interactive passive viewer, where a display
exists. Markers (``Marker``, ``goal_markers``) are drawn as user geoms of the scene only: the
physics model is not changed."""

from __future__ import annotations

import os
import sys

from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import mujoco
import numpy as np


@dataclass(frozen=True)
class Marker:
    """A visual-only geom added to the rendered scene (``mujoco.mjv_initGeom``): no physics."""

    type: int  # mujoco.mjtGeom
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    mat: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # 3x3 rotation, row-major
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 0.4)


def goal_markers(pos: Sequence[float], quat: Sequence[float], radius: float = 0.03,
                 rgba: Sequence[float] = (0.1, 0.85, 0.3, 0.35), axis_length: float | None = None) -> list[Marker]:
    """A goal pose as markers: a translucent sphere at ``pos`` and the frame of ``quat`` (wxyz) as
    three thin cylinders along its x (red), y (green) and z (blue) axes."""
    pos = np.asarray(pos, dtype=np.float64)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=np.float64))
    rot = rot.reshape(3, 3)
    length = 2.0 * radius if axis_length is None else axis_length
    markers = [Marker(mujoco.mjtGeom.mjGEOM_SPHERE, (radius, radius, radius), tuple(pos), rgba=tuple(rgba))]
    colours = ((0.9, 0.1, 0.1, 0.9), (0.1, 0.8, 0.1, 0.9), (0.1, 0.2, 0.9, 0.9))
    for axis, colour in zip(range(3), colours):
        direction = rot[:, axis]
        # a cylinder's axis is its local z: a frame whose z is ``direction``
        z = direction / np.linalg.norm(direction)
        x = np.cross([0.0, 0.0, 1.0] if abs(z[2]) < 0.9 else [1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        mat = np.column_stack([x, np.cross(z, x), z])
        markers.append(Marker(mujoco.mjtGeom.mjGEOM_CYLINDER, (0.1 * radius, length / 2, 0.0),
                              tuple(pos + z * length / 2), tuple(mat.ravel()), colour))
    return markers


def free_camera(position: Sequence[float], target: Sequence[float]) -> dict[str, object]:
    """MuJoCo free-camera settings (lookat, distance, azimuth and elevation in degrees) of a camera
    at world ``position`` looking at ``target``."""
    lookat = np.asarray(target, dtype=np.float64)
    offset = lookat - np.asarray(position, dtype=np.float64)  # the viewing direction
    distance = float(np.linalg.norm(offset))
    return dict(lookat=lookat, distance=distance, azimuth=float(np.degrees(np.arctan2(offset[1], offset[0]))),
                elevation=float(np.degrees(np.arcsin(offset[2] / distance))))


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
    """Offscreen renderer of one model: ``render(data, ...) -> (height, width, 3) uint8``.

    geom_rgba: {geom id: rgba} drawn instead of the model's colours (the model is not changed)."""

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480,
                 geom_rgba: Mapping[int, Sequence[float]] | None = None):
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except mujoco.FatalError as err:  # no OpenGL context: MuJoCo tried GLFW without a display
            raise RuntimeError(f"offscreen rendering needs an OpenGL backend ({err}); on a machine without a display, "
                               "set MUJOCO_GL=egl (or osmesa) before mujoco is first imported") from None
        self._camera = mujoco.MjvCamera()
        self._option = mujoco.MjvOption()
        self._rgba = {int(g): np.asarray(c, dtype=np.float32) for g, c in (geom_rgba or {}).items()}

    def render(self, data: mujoco.MjData, lookat=(0.0, 0.0, 0.5), distance: float = 0.6,
               azimuth: float = 135.0, elevation: float = -25.0, camera: str | int | None = None,
               markers: Iterable[Marker] = ()) -> np.ndarray:
        """Render from a named/indexed model camera, or a free camera (lookat, distance, degrees);
        ``markers`` are added to the scene's user geoms for this frame."""
        if camera is None:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._camera.lookat[:] = lookat
            self._camera.distance, self._camera.azimuth, self._camera.elevation = distance, azimuth, elevation
            cam = self._camera
        else:
            cam = camera
        self._renderer.update_scene(data, camera=cam, scene_option=self._option)
        scene = self._renderer.scene
        if self._rgba:
            for i in range(scene.ngeom):
                g = scene.geoms[i]
                if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in self._rgba:
                    g.rgba[:] = self._rgba[g.objid]
        for m in markers:
            if scene.ngeom >= scene.maxgeom:
                raise RuntimeError(f"SceneRenderer: the scene holds at most {scene.maxgeom} geoms")
            mujoco.mjv_initGeom(scene.geoms[scene.ngeom], int(m.type), np.asarray(m.size, np.float64),
                                np.asarray(m.pos, np.float64), np.asarray(m.mat, np.float64),
                                np.asarray(m.rgba, np.float32))
            scene.ngeom += 1
        flags = scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> "SceneRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
