"""Segmented point clouds from a model camera (SPEC §3: the Panda's wrist camera).

Two paths give the same cloud for the same state, pixel for pixel:
- :class:`RayCastCamera` (the default; no OpenGL): one ray per pixel centre from the camera
  through ``mujoco.mj_multiRay``, cast only for the pixels whose ray can meet a classed geom
  (:func:`box_pixels`: the others could hit an occluder at most, which gives no point);
- :class:`RenderedCamera`: MuJoCo's renderer, depth + segmentation images, deprojected.
Both see only the classed geoms (``geom_classes``: e.g. the visual geoms of the object and of the
human hand) and the given ``occluders`` (e.g. the table or the robot's fingers), which hide what is
behind them but give no points; every other geom is transparent to both (so the table is never in
a cloud). Ray casting costs little per seen geom, except for meshes next to the camera: the
Panda's hand housing, which the wrist camera sits beside, triples its time as an occluder. Every
ray costs about 0.4 µs even when it meets nothing (mj_multiRay tests it against each body's
bounding sphere), so skipping the rays that cannot give a point is what pays.

Camera frame (MuJoCo's): x right, y up, the camera looks along -z. Pixels are row-major from the
top-left corner; intrinsics from the camera's vertical field of view ``fovy`` and the image's
aspect, as MuJoCo renders it. :func:`kinect_noise` adds a depth sensor's noise to a cloud.
"""

from __future__ import annotations

import functools
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator, Sequence

import mujoco
import numpy as np

from hoi_gym.frames import to_local, to_world

VISUAL_GROUP = 2
_SEEN, _HIDDEN = 0, 5  # geom groups the seen / the other geoms get for the duration of a call
_ONLY_SEEN = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
_BOX_CORNERS = np.array([[(v >> axis) & 1 for axis in range(3)] for v in range(8)], dtype=np.float64) * 2.0 - 1.0
BOX_MARGIN = 1.0  # [pixels] around a projected box: far above the rounding of the projection (~1e-12 px)
KINECT_AXIAL = (0.0012, 0.0019, 0.4)  # sigma_z = a + b (z - c)^2 [m] (Nguyen, Izadi & Lovell 2012)
KINECT_LATERAL = 0.8 / 585.0  # lateral sigma per metre of depth: 0.8 pixels at the Kinect's 585 px focal length


@dataclass(frozen=True)
class PointCloud:
    """Points seen by a camera, one per classed pixel."""

    points: np.ndarray  # (n, 3) float64 [m], in the camera frame or the camera's ``frame_body``'s
    classes: np.ndarray  # (n,) int32 >= 1, the geom's class
    geoms: np.ndarray  # (n,) int32 geom ids
    pixels: np.ndarray  # (n,) int64 flat pixel indices (row * width + column)


def geom_classes(model: mujoco.MjModel, bodies_per_class: Sequence[Sequence[int]],
                 geomgroup: int = VISUAL_GROUP) -> np.ndarray:
    """(ngeom,) int32 class of each geom: k + 1 for the geoms in group ``geomgroup`` of the bodies
    ``bodies_per_class[k]``, 0 (not in clouds) for the others."""
    classes = np.zeros(model.ngeom, dtype=np.int32)
    for k, bodies in enumerate(bodies_per_class):
        classes[body_geoms(model, bodies, geomgroup)] = k + 1
    return classes


def body_geoms(model: mujoco.MjModel, bodies: Sequence[int], geomgroup: int = VISUAL_GROUP) -> np.ndarray:
    """Ids of the geoms in group ``geomgroup`` of ``bodies``, e.g. occluders."""
    of_bodies = np.isin(model.geom_bodyid, np.asarray(bodies, dtype=np.int64))
    return np.flatnonzero(of_bodies & (model.geom_group == geomgroup))


def focal_length(fovy: float, height: int) -> float:
    """Focal length [pixels] of an image ``height`` pixels high with vertical field of view ``fovy`` [deg]."""
    return 0.5 * height / np.tan(np.deg2rad(fovy) / 2.0)


def kinect_noise(points: np.ndarray, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    """(n, 3) ``points`` (camera frame, looking along -z) with a Kinect's depth-sensor noise times
    ``scale`` (Nguyen, Izadi & Lovell 2012): the depth z moves by N(0, sigma_z(z)) along the point's
    ray, sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m, and x, y by N(0, 0.8 z / 585) m (0.8 of the
    sensor's pixels, whatever this camera's resolution)."""
    points = np.asarray(points, dtype=np.float64)
    z = -points[:, 2]
    a, b, c = KINECT_AXIAL
    noisy = points * ((z + scale * rng.normal(0.0, 1.0, len(z)) * (a + b * (z - c) ** 2)) / z)[:, None]
    noisy[:, :2] += rng.normal(0.0, 1.0, (len(z), 2)) * (scale * KINECT_LATERAL * z)[:, None]
    return noisy


def pixel_rays(fovy: float, width: int, height: int) -> np.ndarray:
    """(height * width, 3) directions through the pixel centres in the camera frame, scaled to
    z = -1 (so a point at depth z along the optical axis is z times its ray); fovy in degrees."""
    f = focal_length(fovy, height)
    x = (np.arange(width) + 0.5 - 0.5 * width) / f
    y = (0.5 * height - np.arange(height) - 0.5) / f
    xx, yy = np.meshgrid(x, y)
    return np.stack([xx.ravel(), yy.ravel(), -np.ones(width * height)], axis=1)


def aabb_corners(aabb: np.ndarray) -> np.ndarray:
    """(k, 8, 3) corners of the boxes ``aabb`` (k, 6: centre, half sizes; e.g. ``model.geom_aabb``,
    in each geom's frame, which holds every point of the geom)."""
    aabb = np.asarray(aabb, dtype=np.float64)
    return aabb[:, None, :3] + _BOX_CORNERS * aabb[:, None, 3:]


def box_pixels(corners: np.ndarray, focal: float, width: int, height: int) -> np.ndarray:
    """(height * width,) bool, row-major: the pixels whose centre ray (:func:`pixel_rays`, focal
    length ``focal`` [pixels]) can meet one of the boxes ``corners`` (k, 8, 3, camera frame,
    looking along -z). A box in front of the camera projects within the rectangle of its corners'
    projections (widened by ``BOX_MARGIN``); one across the camera plane can project anywhere (all
    pixels), one behind it nowhere."""
    depth = -corners[..., 2]
    in_front = depth > 0
    if not in_front.all():
        some = in_front.any(axis=1)
        if np.any(some & ~in_front.all(axis=1)):
            return np.ones(height * width, bool)
        corners, depth = corners[some], depth[some]
    x, y, margin = _pixel_slopes(focal, width, height)
    slopes = corners[..., :2] / depth[..., None]  # x and y at depth 1, as pixel_rays'
    lo, hi = slopes.min(axis=1) - margin, slopes.max(axis=1) + margin  # (k, 2)
    columns = (x >= lo[:, :1]) & (x <= hi[:, :1])  # (k, width)
    rows = (y >= lo[:, 1:]) & (y <= hi[:, 1:])  # (k, height)
    return (rows.T.astype(np.float32) @ columns.astype(np.float32)).ravel() > 0


@functools.lru_cache(maxsize=16)
def _pixel_slopes(focal: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray, float]:
    """x (width,) and y (height,) of the pixel-centre rays at depth 1 (:func:`pixel_rays`), and
    ``BOX_MARGIN`` in the same units."""
    x = (np.arange(width) + 0.5 - 0.5 * width) / focal
    y = (0.5 * height - np.arange(height) - 0.5) / focal
    return x, y, BOX_MARGIN / focal


class _Camera:
    """What both paths share: the camera, the geom classes and the geom groups that show only the
    seen geoms (mj_multiRay and mjvOption filter geoms by group alone, so for the length of a call
    the seen geoms get group 0 and the others group 5; the model's groups are restored after)."""

    def __init__(self, model: mujoco.MjModel, camera: int | str, width: int, height: int, geom_class: np.ndarray,
                 occluders: Sequence[int], frame_body: int | None):
        self.model, self.camera, self.frame_body = model, model.camera(camera).id, frame_body
        self.geom_class = np.asarray(geom_class, dtype=np.int32)
        if self.geom_class.shape != (model.ngeom,):
            raise ValueError(f"geom_class: expected shape ({model.ngeom},), got {self.geom_class.shape}")
        seen = self.geom_class > 0
        seen[np.asarray(occluders, dtype=np.int64)] = True
        self._groups = np.where(seen, _SEEN, _HIDDEN).astype(model.geom_group.dtype)
        self._rays = pixel_rays(model.cam_fovy[self.camera], width, height)

    @contextmanager
    def _only_seen(self) -> Iterator[None]:
        groups = self.model.geom_group.copy()
        self.model.geom_group[:] = self._groups
        try:
            yield
        finally:
            self.model.geom_group[:] = groups

    def _cloud(self, data: mujoco.MjData, pixels: np.ndarray, geoms: np.ndarray, points: np.ndarray) -> PointCloud:
        """The classed ones of the hits (pixels (n,), geoms (n,), points (n, 3) in the camera frame)."""
        keep = self.geom_class[geoms] > 0
        points = points[keep]
        if self.frame_body is not None:
            world = to_world(points, data.cam_xpos[self.camera], data.cam_xmat[self.camera].reshape(3, 3))
            points = to_local(world, data.xpos[self.frame_body], data.xmat[self.frame_body].reshape(3, 3))
        return PointCloud(points=points, classes=self.geom_class[geoms[keep]], geoms=geoms[keep], pixels=pixels[keep])


class RayCastCamera(_Camera):
    """Point clouds of camera ``camera`` (id or name) at width x height by ray casting, no OpenGL.

    geom_class: (ngeom,) from :func:`geom_classes`; occluders: geom ids that hide but give no
    points; frame_body: express the points in this body's frame (e.g. the end-effector) instead
    of the camera's; cutoff: no hits beyond it [m].
    """

    def __init__(self, model: mujoco.MjModel, camera: int | str, width: int, height: int, geom_class: np.ndarray,
                 occluders: Sequence[int] = (), frame_body: int | None = None, cutoff: float = 10.0):
        super().__init__(model, camera, width, height, geom_class, occluders, frame_body)
        self._unit = self._rays / np.linalg.norm(self._rays, axis=1, keepdims=True)
        self._cutoff = cutoff
        self._focal, self._size = focal_length(model.cam_fovy[self.camera], height), (width, height)
        self._classed = np.flatnonzero(self.geom_class > 0)
        self._corners = aabb_corners(model.geom_aabb[self._classed])  # (k, 8, 3) in each geom's frame
        self._vec = np.empty_like(self._unit)
        self._geomid = np.empty(len(self._unit), dtype=np.int32)
        self._dist = np.empty(len(self._unit))

    def __call__(self, data: mujoco.MjData) -> PointCloud:
        """The cloud of the current state (after mj_forward / mj_step: camera poses are current):
        the same, bit for bit, as casting every pixel's ray."""
        pos, rot = data.cam_xpos[self.camera], data.cam_xmat[self.camera].reshape(3, 3)
        np.matmul(self._unit, rot.T, out=self._vec)  # every ray: a subset's rows are then the full cast's
        candidates = np.flatnonzero(box_pixels(self._classed_corners(data, pos, rot), self._focal, *self._size))
        n = len(candidates)
        geomid, dist = self._geomid[:n], self._dist[:n]
        if n:
            with self._only_seen():
                mujoco.mj_multiRay(self.model, data, pos, self._vec[candidates].ravel(), _ONLY_SEEN, 1, -1, geomid,
                                   dist, None, n, self._cutoff)
        hit = geomid >= 0
        pixels = candidates[hit]
        return self._cloud(data, pixels, geomid[hit], self._unit[pixels] * dist[hit, None])

    def _classed_corners(self, data: mujoco.MjData, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """(k, 8, 3) corners of the classed geoms' boxes in the camera frame (at pos, rot)."""
        geoms = self._classed
        turned = np.matmul(self._corners, data.geom_xmat[geoms].reshape(-1, 3, 3).transpose(0, 2, 1))
        return (turned + (data.geom_xpos[geoms] - pos)[:, None]) @ rot


class RenderedCamera(_Camera):
    """Point clouds of camera ``camera`` from rendered depth + segmentation images (needs OpenGL,
    e.g. ``MUJOCO_GL=egl``); arguments as :class:`RayCastCamera`. The same cloud up to the depth
    buffer's precision and the tessellation of curved primitives. Call :meth:`close` (or use
    ``with``) when done."""

    def __init__(self, model: mujoco.MjModel, camera: int | str, width: int, height: int, geom_class: np.ndarray,
                 occluders: Sequence[int] = (), frame_body: int | None = None):
        super().__init__(model, camera, width, height, geom_class, occluders, frame_body)
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = _ONLY_SEEN
        self._option.sitegroup[:] = 0

    def __call__(self, data: mujoco.MjData) -> PointCloud:
        """The cloud of the current state."""
        r = self._renderer
        with self._only_seen():
            r.update_scene(data, camera=self.camera, scene_option=self._option)
        r.enable_depth_rendering()
        depth = r.render().ravel()  # distance along the optical axis [m]
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render().reshape(-1, 2)  # (object id, object type) per pixel, -1 for the background
        r.disable_segmentation_rendering()
        pixels = np.flatnonzero(seg[:, 1] == mujoco.mjtObj.mjOBJ_GEOM)
        return self._cloud(data, pixels, seg[pixels, 0].astype(np.int32), self._rays[pixels] * depth[pixels, None])

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> "RenderedCamera":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
