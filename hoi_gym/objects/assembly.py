"""Turn a :class:`~hoi_gym.objects.shapes.Shape` into an :class:`ObjectAsset` in the object frame."""

from __future__ import annotations

import numpy as np
import trimesh

from .asset import ObjectAsset
from .shapes import Shape


def assemble(
    name: str,
    shape: Shape,
    *,
    mass: float | None = None,
    density: float | None = None,
    friction: float = 0.8,
    metadata: dict | None = None,
    sim_visual: trimesh.Trimesh | None = None,
    centre: bool = True,
) -> ObjectAsset:
    """The asset of ``shape`` moved into the object frame (origin at the centre of the bottom face
    of the mesh's bounding box, axes kept; ``centre=False`` keeps the shape's frame, e.g. an
    articulated part in its base's frame), with mass = ``mass`` or ``density`` x mesh volume
    [kg/m^3] (give exactly one) and the inertia of the mesh solid at that mass.
    ``sim_visual`` (a lighter copy of the mesh, same frame as ``shape``) moves along.
    metadata gains ``volume`` [m^3] and ``density`` (effective, mass / volume)."""
    if (mass is None) == (density is None):
        raise ValueError("give exactly one of mass and density")
    if density is not None and not density > 0:
        raise ValueError(f"object {name!r}: density must be positive, got {density}")
    if centre:
        offset = object_frame_offset(shape.mesh)
        shape = shape.translated(offset)
        if sim_visual is not None:
            sim_visual = sim_visual.copy().apply_translation(offset)

    props = shape.mesh.mass_properties  # at unit density
    volume = float(props.volume)
    if not volume > 0:
        raise ValueError(f"object {name!r}: the mesh encloses no volume")
    mass = float(density * volume if mass is None else mass)
    if not mass > 0:
        raise ValueError(f"object {name!r}: mass must be positive, got {mass}")
    return ObjectAsset(
        name=name,
        visual=shape.mesh,
        collision=shape.parts,
        mass=mass,
        com=frozen(props.center_mass),
        inertia=frozen(props.inertia * (mass / volume)),
        friction=float(friction),
        metadata={**(metadata or {}), "volume": volume, "density": mass / volume},
        sim_visual=sim_visual,
    )


def object_frame_offset(mesh: trimesh.Trimesh) -> np.ndarray:
    """(3,) translation that moves ``mesh`` into the object frame: the centre of the bottom face
    of its bounding box to the origin."""
    (x0, y0, z0), (x1, y1, _) = mesh.bounds
    return -np.array([(x0 + x1) / 2, (y0 + y1) / 2, z0])


def frozen(array) -> np.ndarray:
    """A read-only float64 copy (assets are cached and shared)."""
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out
