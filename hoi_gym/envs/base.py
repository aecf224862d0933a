"""The simulation core of an environment, apart from Gymnasium or PettingZoo.

A Gymnasium env (one agent) or a PettingZoo parallel env (several) owns a :class:`SimCore` and adds
its task: spaces, reset and step rules, rewards. The core holds what every MuJoCo env here needs:
the scenes (built once per key, e.g. per object, then reused), guarded stepping (a blow-up is
reported, not raised), model fields an episode changes put back at the next reset, and rendering
(offscreen RGB or MuJoCo's passive viewer).
"""

from __future__ import annotations

from typing import Callable, Hashable, Sequence

import mujoco
import numpy as np

from hoi_gym.sim import HumanViewer, Scene, SceneRenderer, collision, has_display
from hoi_gym.sim.stepping import guarded_step, warning_counts

RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> None:
    """ValueError for an unknown mode, or 'human' without a display."""
    if render_mode not in (None, *RENDER_MODES):
        raise ValueError(f"render_mode must be one of {list(RENDER_MODES)} or None, got {render_mode!r}")
    if render_mode == "human" and not has_display():
        raise ValueError("render_mode='human' needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
                         "use render_mode='rgb_array' on a headless machine")


class SimCore:
    """Scenes, guarded stepping, model edits undone at reset, rendering.

    frame_skip: physics steps per control step. render_mode: None, 'rgb_array' or 'human';
    size: (width, height) of rgb_array images.
    """

    def __init__(self, frame_skip: int, render_mode: str | None = None, size: tuple[int, int] = (480, 360)):
        check_render_mode(render_mode)
        self.frame_skip, self.render_mode, self.size = frame_skip, render_mode, size
        self.scene: Scene | None = None
        self._scenes: dict[Hashable, tuple[object, Scene]] = {}
        self._kept: dict[tuple, tuple[mujoco.MjModel, str, int, np.ndarray]] = {}
        self._renderer: HumanViewer | SceneRenderer | None = None
        self._counts: np.ndarray | None = None

    @property
    def model(self) -> mujoco.MjModel:
        return self.scene.model

    @property
    def data(self) -> mujoco.MjData:
        return self.scene.data

    @property
    def dt(self) -> float:
        """Control step [s]."""
        return self.scene.model.opt.timestep * self.frame_skip

    def use(self, key: Hashable, owner: object, build: Callable[[], Scene]) -> Scene:
        """Make the scene cached under ``key`` current; ``build()`` makes it the first time, or again
        when ``owner`` (what the scene was built from, e.g. the object asset) is another object
        than last time."""
        cached = self._scenes.get(key)
        if cached is None or cached[0] is not owner:
            self._scenes[key] = (owner, build())
        scene = self._scenes[key][1]
        if scene is not self.scene:
            self._close_renderer()  # a renderer is bound to its model
            self.scene, self._counts = scene, warning_counts(scene.data)
        return scene

    def step(self) -> bool:
        """One control step (``frame_skip`` physics steps); False if the physics blew up (MuJoCo
        has then reset the data)."""
        return guarded_step(self.scene.model, self.scene.data, self.frame_skip, self._counts)

    def keep(self, field: str, rows: int | Sequence[int] | np.ndarray) -> None:
        """Record ``model.<field>[rows]`` of the current scene, unless already recorded, for
        :meth:`restore` to put back: call it before an episode changes those entries."""
        array = getattr(self.scene.model, field)
        for row in np.atleast_1d(rows).tolist():
            key = (id(self.scene.model), field, row)
            if key not in self._kept:
                self._kept[key] = (self.scene.model, field, row, array[row].copy())

    def restore(self) -> None:
        """Put back every model entry recorded by :meth:`keep`, in every scene."""
        for model, field, row, value in self._kept.values():
            getattr(model, field)[row] = value
        self._kept.clear()

    def table_without_hands(self) -> None:
        """Make the current scene's table collide with the objects only, until :meth:`restore`
        (a reference synthesized without support: the table carries the object, not the hand)."""
        geom = self.scene.table.geom
        self.keep("geom_contype", geom)
        self.keep("geom_conaffinity", geom)
        collision.set_bits(self.scene.model, geom, collision.TABLE_WITHOUT_HANDS)

    def render(self, lookat: Sequence[float], distance: float, azimuth: float, elevation: float,
               camera: str | int | None = None) -> np.ndarray | None:
        """rgb_array: (height, width, 3) uint8 of the current state, from the free camera (lookat,
        distance, azimuth and elevation in degrees) or the model's ``camera``; human: update the
        viewer window (its camera is the user's after the first call); None without a render mode."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = (HumanViewer(self.model, self.data) if self.render_mode == "human"
                              else SceneRenderer(self.model, *self.size))
        view = dict(lookat=lookat, distance=distance, azimuth=azimuth, elevation=elevation)
        if self.render_mode == "human":
            return self._renderer.render(self.data, **view)
        return self._renderer.render(self.data, **view, camera=camera)

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close(self) -> None:
        self._close_renderer()


class SimEnv:
    """What an env owning a :class:`SimCore` as ``self.sim`` shares, Gymnasium or PettingZoo: the
    read-only views ``dt``, ``scene``, ``model``, ``data``, ``close()``, and ``_show()`` (the
    'human' viewer's update after a reset or step; the class defines ``render()``)."""

    @property
    def dt(self) -> float:
        """Control step [s]."""
        return self.sim.dt

    @property
    def scene(self) -> Scene:
        """The current scene (model, data, part indices)."""
        return self.sim.scene

    @property
    def model(self) -> mujoco.MjModel:
        return self.sim.model

    @property
    def data(self) -> mujoco.MjData:
        return self.sim.data

    def _show(self) -> None:
        if self.render_mode == "human":
            self.render()

    def close(self):
        if hasattr(self, "sim"):  # a constructor that failed early has none
            self.sim.close()
