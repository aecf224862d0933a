"""Articulated objects from and to URDF files (through yourdfpy).

A URDF describes an :class:`ArticulatedAsset` when it has exactly two links, each with a
positive ``<inertial><mass>``, joined by one ``revolute`` joint with ``<limit lower upper>``:
the joint's parent is the base, its child the top. Fixed joints are not merged: join such links
into one first. Geometry: ``<visual>`` and ``<collision>`` boxes, cylinders, spheres and meshes
(any format trimesh reads; ``scale`` honoured; paths relative to the URDF file or ``package://``),
meshes repaired to watertight solids and collision meshes made convex parts (the hull, or a CoACD
decomposition) as :func:`~hoi_gym.objects.from_mesh` does; a part's visual mesh is its link's
visual elements concatenated. A link without ``<collision>`` collides with its visual
geometry, one without ``<visual>`` shows its collision geometry. Inertia: the URDF's, or the
visual solid's at the link mass when it gives none. Frames: the object frame is the base link's
axes with the origin moved to the centre of the bottom face of the base's bounding box (z up).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
import yourdfpy
from trimesh import transformations as tf

from . import shapes as sh
from .articulated import PART_NAMES, ArticulatedAsset
from .asset import CollisionPrimitive, ConvexPart, ObjectAsset
from .assembly import assemble, frozen, object_frame_offset
from .mesh_import import convex_parts, read_mesh, repaired

URDF_PRIMITIVES = ("box", "cylinder", "sphere")  # collision primitives URDF has; others go out as meshes


def from_urdf(path, name: str | None = None, rest_angle: float | None = None,
              friction: float = 0.8) -> ArticulatedAsset:
    """The articulated object of a URDF file (see the module doc). ``name`` defaults to
    ``urdf/<file stem>``; ``rest_angle`` [rad] to 0 clipped into the joint limits; ``friction``:
    both parts' contact friction with the hand. Raises FileNotFoundError (the file, a mesh) or
    ValueError naming what is wrong (links, joint, limits, mass, geometry)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: {path}")
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False).robot
    except Exception as err:  # lxml and yourdfpy raise many types for malformed files
        raise ValueError(f"cannot read URDF file {path}: {err}") from err
    joint = _revolute_joint(robot, path)
    by_name = {link.name: link for link in robot.links}
    links = dict(zip(PART_NAMES, (by_name[joint.parent], by_name[joint.child])))
    poses = dict(zip(PART_NAMES, (np.eye(4), _matrix(joint.origin))))  # link frames in the base link's, angle 0
    shapes = {part: _link_shape(links[part], poses[part], path) for part in PART_NAMES}
    to_object = tf.translation_matrix(object_frame_offset(shapes["base"].mesh))
    name = name or f"urdf/{path.stem}"
    parts = {part: _part(f"{name}/{part}", links[part], to_object @ poses[part], shapes[part].transformed(to_object),
                         friction, path) for part in PART_NAMES}
    axis = poses["top"][:3, :3] @ np.asarray(joint.axis, dtype=float)
    if not np.linalg.norm(axis) > 0:
        raise ValueError(f"{path}: joint {joint.name!r} has a zero axis")
    dynamics = joint.dynamics or yourdfpy.Dynamics()
    damping, frictionloss = (_number(value, f"{path}: joint {joint.name!r} <dynamics {field}>")
                             for value, field in ((dynamics.damping, "damping"), (dynamics.friction, "friction")))
    lower, upper = joint.limit.lower, joint.limit.upper
    return ArticulatedAsset(
        name=name, axis=axis / np.linalg.norm(axis), anchor=(to_object @ poses["top"])[:3, 3], limits=(lower, upper),
        damping=damping, frictionloss=frictionloss,
        rest_angle=float(np.clip(0.0, lower, upper)) if rest_angle is None else rest_angle,
        metadata={"source": str(path), "links": (joint.parent, joint.child), "joint": joint.name}, **parts,
    )


def to_urdf(asset: ArticulatedAsset, folder) -> Path:
    """Write ``asset`` as ``<folder>/<its name, "/" as "_">.urdf`` with its meshes beside it
    (STL: each part's visual, and its collision pieces that URDF has no primitive for); returns
    the URDF's path. Links ``base`` and ``top`` (the top's frame: the object frame moved to the
    anchor), joint ``hinge``; its limit has lower and upper only (no actuator effort or velocity).
    The rest angle is not stored (URDF has no field for it)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = asset.name.replace("/", "_")
    frames = {"base": np.zeros(3), "top": asset.anchor}  # link origins in the object frame
    links = [_urdf_link(f"{stem}_{part}", part, getattr(asset, part), frames[part], folder) for part in PART_NAMES]
    joint = yourdfpy.Joint(
        name="hinge", type="revolute", parent="base", child="top", origin=tf.translation_matrix(asset.anchor),
        axis=np.asarray(asset.axis), limit=yourdfpy.Limit(lower=asset.limits[0], upper=asset.limits[1]),
        dynamics=yourdfpy.Dynamics(damping=asset.damping, friction=asset.frictionloss),
    )
    out = folder / f"{stem}.urdf"
    robot = yourdfpy.Robot(name=stem, links=links, joints=[joint])
    yourdfpy.URDF(robot, build_scene_graph=False, load_meshes=False,
                  filename_handler=yourdfpy.filename_handler_null).write_xml_file(str(out))
    return out


# --- reading --------------------------------------------------------------------------------


def _revolute_joint(robot: yourdfpy.Robot, path: Path) -> yourdfpy.Joint:
    """The URDF's one revolute joint with finite limits lower < upper, both links with a mass."""
    joints = ", ".join(f"{j.name!r} ({j.type})" for j in robot.joints) or "none"
    if len(robot.links) != 2 or len(robot.joints) != 1:
        hint = "; fixed joints are not merged: join their links into one" if any(
            j.type == "fixed" for j in robot.joints) else ""
        raise ValueError(f"{path}: an articulated object is two links joined by one revolute joint; this URDF has "
                         f"{len(robot.links)} links ({', '.join(repr(k.name) for k in robot.links)}) and joints "
                         f"{joints}{hint}")
    joint = robot.joints[0]
    if joint.type != "revolute":
        raise ValueError(f"{path}: joint {joint.name!r} is {joint.type}; an articulated object needs a revolute "
                         "joint with <limit lower=... upper=...>")
    limit = joint.limit
    if limit is None or limit.lower is None or limit.upper is None:
        raise ValueError(f"{path}: joint {joint.name!r} has no <limit lower=... upper=...> [rad]")
    if not (np.isfinite(limit.lower) and np.isfinite(limit.upper) and limit.lower < limit.upper):
        raise ValueError(f"{path}: joint {joint.name!r}: limit lower={limit.lower} must be below upper={limit.upper} "
                         "(finite, radians)")
    for link in robot.links:
        mass = None if link.inertial is None else link.inertial.mass
        if mass is None or not mass > 0:
            raise ValueError(f"{path}: link {link.name!r} has mass {mass}: both links need a positive "
                             "<inertial><mass value=...> [kg]")
    return joint


def _number(value, what: str) -> float:
    """A URDF attribute as a float (yourdfpy leaves some as strings); 0 when absent."""
    try:
        return 0.0 if value is None else float(value)
    except ValueError:
        raise ValueError(f"{what} must be a number, got {value!r}") from None


def _link_shape(link: yourdfpy.Link, pose: np.ndarray, path: Path) -> sh.Shape:
    """The link's geometry at ``pose`` (its frame in the base link's): the visual mesh
    (concatenated) and the collision pieces."""
    visuals = [_element_shape(v, link, path, collision=False) for v in link.visuals]
    collisions = [_element_shape(c, link, path, collision=True) for c in link.collisions]
    if not visuals and not collisions:
        raise ValueError(f"{path}: link {link.name!r} has no <visual> or <collision> geometry")
    if not collisions:
        collisions = [_element_shape(v, link, path, collision=True) for v in link.visuals]
    mesh = trimesh.util.concatenate([s.mesh for s in visuals or collisions])
    return sh.Shape(mesh, tuple(p for s in collisions for p in s.parts)).transformed(pose)


def _element_shape(element, link: yourdfpy.Link, path: Path, collision: bool) -> sh.Shape:
    """One ``<visual>`` / ``<collision>`` element in its link's frame; its pieces only if
    ``collision``."""
    g = element.geometry
    if g is None or (g.box, g.cylinder, g.sphere, g.mesh) == (None,) * 4:
        raise ValueError(f"{path}: link {link.name!r} has a <visual> or <collision> without geometry")
    if g.box is not None:
        shape = sh.box(np.asarray(g.box.size, dtype=float))
    elif g.cylinder is not None:
        shape = sh.cylinder(g.cylinder.radius, g.cylinder.length)
    elif g.sphere is not None:
        shape = sh.sphere(g.sphere.radius)
    else:
        shape = _mesh_shape(g.mesh, link, path, collision)
    return shape.transformed(_matrix(element.origin))


def _mesh_shape(mesh: yourdfpy.Mesh, link: yourdfpy.Link, path: Path, collision: bool) -> sh.Shape:
    file = Path(yourdfpy.filename_handler_magic(mesh.filename, dir=str(path.parent)))
    if not file.is_file():
        raise FileNotFoundError(f"{path}: link {link.name!r}: mesh file not found: {mesh.filename} "
                                f"(looked for {file})")
    loaded = read_mesh(file)
    if mesh.scale is not None:
        loaded.apply_scale(mesh.scale)
    solid = repaired(loaded)[0]
    return sh.Shape(solid, convex_parts(solid)[0] if collision else ())


def _part(name: str, link: yourdfpy.Link, pose: np.ndarray, shape: sh.Shape, friction: float,
          path: Path) -> ObjectAsset:
    """The link as a part at ``pose`` (its frame in the object frame), ``shape`` already there;
    inertia from the URDF, or from the visual solid when the URDF gives none."""
    inertial = link.inertial
    if inertial.inertia is None:
        if not shape.mesh.is_volume:
            raise ValueError(f"{path}: link {link.name!r} gives no <inertia> and its visual mesh is not a closed "
                             "solid to compute one from")
        return assemble(name, shape, mass=inertial.mass, friction=friction, centre=False)
    frame = pose @ _matrix(inertial.origin)
    rot = frame[:3, :3]
    inertia = rot @ np.asarray(inertial.inertia, dtype=float) @ rot.T
    return ObjectAsset(name=name, visual=shape.mesh, collision=shape.parts, mass=float(inertial.mass),
                       com=frozen(frame[:3, 3]), inertia=frozen(inertia), friction=float(friction),
                       metadata={"source": str(path), "link": link.name})


# --- writing --------------------------------------------------------------------------------


def _urdf_link(stem: str, part: str, asset: ObjectAsset, origin: np.ndarray, folder: Path) -> yourdfpy.Link:
    """The part as a URDF link whose frame is the object frame moved to ``origin`` (3,)."""
    to_link = tf.translation_matrix(-np.asarray(origin, dtype=float))
    visual_file = f"{stem}_visual.stl"
    asset.visual.copy().apply_transform(to_link).export(folder / visual_file)
    collisions = []
    for k, piece in enumerate(asset.collision):
        if isinstance(piece, CollisionPrimitive) and piece.kind in URDF_PRIMITIVES:
            pose, geometry = to_link @ _piece_pose(piece), _primitive(piece)
        else:
            pose, file = np.eye(4), f"{stem}_col{k}.stl"
            _piece_mesh(piece).apply_transform(to_link).export(folder / file)
            geometry = yourdfpy.Geometry(mesh=yourdfpy.Mesh(filename=file))
        collisions.append(yourdfpy.Collision(name=f"{part}_col{k}", origin=pose, geometry=geometry))
    inertial = yourdfpy.Inertial(origin=to_link @ tf.translation_matrix(asset.com), mass=asset.mass,
                                 inertia=np.asarray(asset.inertia))
    visual = yourdfpy.Visual(name=f"{part}_visual", origin=np.eye(4),
                             geometry=yourdfpy.Geometry(mesh=yourdfpy.Mesh(filename=visual_file)))
    return yourdfpy.Link(name=part, inertial=inertial, visuals=[visual], collisions=collisions)


def _primitive(piece: CollisionPrimitive) -> yourdfpy.Geometry:
    """A box, cylinder or sphere piece as URDF geometry (full sizes where MuJoCo's are halves)."""
    size = piece.size
    if piece.kind == "box":
        return yourdfpy.Geometry(box=yourdfpy.Box(size=2 * np.asarray(size)))
    if piece.kind == "cylinder":
        return yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=size[0], length=2 * size[1]))
    return yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=size[0]))


def _piece_mesh(piece: CollisionPrimitive | ConvexPart) -> trimesh.Trimesh:
    """A collision piece as a convex mesh in the part's frame (a piece URDF has no primitive for)."""
    if isinstance(piece, ConvexPart):
        return trimesh.convex.convex_hull(piece.vertices)
    size = piece.size
    shape = sh.capsule(size[0], 2 * (size[0] + size[1])) if piece.kind == "capsule" else sh.ellipsoid(size)
    return shape.transformed(_piece_pose(piece)).mesh


def _piece_pose(piece: CollisionPrimitive) -> np.ndarray:
    """(4, 4) pose of a primitive in its part's frame."""
    return tf.translation_matrix(piece.pos) @ tf.quaternion_matrix(piece.quat)


def _matrix(origin) -> np.ndarray:
    """A URDF ``<origin>`` as yourdfpy gives it (a 4x4 or None: the identity) as a float array."""
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)
