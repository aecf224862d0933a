"""Layouts of articulated objects before assembly: two shapes and a hinge in one frame at angle 0
(see :func:`hoi_gym.objects.articulated.assemble_articulated`), and the common ones: a lid on a
top face, a door on a front face, a lever standing on a top face.

Frame: x front, y left, z up, the base standing on z = 0; a positive angle opens the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from trimesh import transformations as tf

from . import shapes as sh

BACK_HINGE = (0.0, -1.0, 0.0)  # axis of a top hinged at its back (-x) edge: a positive angle lifts its front
FORWARD_HINGE = (0.0, 1.0, 0.0)  # axis of a standing lever: a positive angle tilts it forward (+x)


@dataclass(frozen=True)
class Layout:
    """Both parts and the hinge (unit axis (3,), a point on it (3,)) in one frame, at angle 0."""

    base: sh.Shape
    top: sh.Shape
    axis: tuple[float, float, float]
    anchor: tuple[float, float, float]

    def turned(self, quarter_turns: int) -> Layout:
        """The layout turned about z by ``quarter_turns`` x 90 degrees (e.g. a lid hinged on
        another edge)."""
        turn = tf.rotation_matrix(quarter_turns * np.pi / 2, (0.0, 0.0, 1.0))
        rot = turn[:3, :3]
        return Layout(self.base.transformed(turn), self.top.transformed(turn), tuple(rot @ self.axis),
                      tuple(rot @ self.anchor))


def lid_layout(base: sh.Shape, top: sh.Shape, hinge_x: float) -> Layout:
    """``top`` lying on the top face of ``base`` (the highest z of its mesh), centred in y, its back
    (-x) edge on the hinge along y at ``hinge_x`` on that face; a positive angle lifts its front."""
    (x0, y0, z0), (_, y1, _) = top.mesh.bounds
    z = float(base.mesh.bounds[1, 2])
    return Layout(base, top.translated((hinge_x - x0, -(y0 + y1) / 2, z - z0)), BACK_HINGE, (hinge_x, 0.0, z))


def door_layout(body, door, side: float = 1.0) -> Layout:
    """A block of ``body`` (3,) size with a door slab of ``door`` (thickness, width, height) in
    front of it, centred in height and flush with its right (``side`` 1: -y) or left (-1: +y)
    side, on a vertical hinge at the door's back outer edge; a positive angle swings it out."""
    x, y, z = body
    t, w, h = door
    slab = sh.standing_box(door).translated((x / 2 + t / 2, side * (w / 2 - y / 2), (z - h) / 2))
    return Layout(sh.standing_box(body), slab, (0.0, 0.0, -side), (x / 2, -side * y / 2, 0.0))


def lever_layout(body, radius: float, length: float, y: float = 0.0) -> Layout:
    """A block of ``body`` (3,) size with a round lever (``radius``, ``length``) standing up flush
    with the front of its top at ``y``, tilting forward about the front top edge: its weight holds
    it back against the stop at 0 until it leans past atan(radius / (length / 2))."""
    x, _, z = body
    lever = sh.cylinder(radius, length).translated((x / 2 - radius, y, z + length / 2))
    return Layout(sh.standing_box(body), lever, FORWARD_HINGE, (x / 2, 0.0, z))
