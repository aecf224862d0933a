"""Objects: the 21 DexYCB proxies, seeded procedural objects and user meshes; articulated objects
(ARCTIC stand-ins, seeded hinged objects, user URDFs).

Every rigid object is an :class:`ObjectAsset` (object frame: z up in the canonical resting pose,
origin at the centre of the bottom face of the bounding box), every articulated one an
:class:`ArticulatedAsset` (two such parts in the base's object frame and a hinge), and each has a
name (see :func:`load_object`, :func:`load_articulated`)::

    list_objects("ycb")                      # ['ycb/002_master_chef_can', ...]
    load_object("ycb/025_mug")
    load_object("procedural/0/17")           # == procedural_objects(18, seed=0)[17]
    from_mesh("part.stl", scale=0.001)       # a file in millimetres
    unseen.unseen_objects()                  # 24 user-style test meshes (hoi_gym.objects.unseen)
    list_articulated()                       # ['arctic/box', 'arctic/capsulemachine', ...]
    load_articulated("arctic/laptop")
    procedural_articulated(7, kind="door")   # == load_articulated("hinged/door/7")
    from_urdf("cabinet.urdf"); to_urdf(asset, "out/")

Assets are cached per process and shared: copy before mutating one.
"""

from .articulated import ArticulatedAsset, hinge_transform
from .asset import PRIMITIVE_KINDS, CollisionPrimitive, ConvexPart, ObjectAsset
from .cache import cache_dir
from .hinged import KINDS as HINGED_KINDS
from .hinged import procedural_articulated
from .mesh_import import from_mesh
from .procedural import FAMILIES, procedural_objects
from .registry import (ARTICULATED_COLLECTIONS, COLLECTIONS, check_object_name, list_articulated, list_objects,
                       load_articulated, load_object)
from .urdf import from_urdf, to_urdf

__all__ = [
    "check_object_name",
    "ARTICULATED_COLLECTIONS",
    "COLLECTIONS",
    "FAMILIES",
    "HINGED_KINDS",
    "PRIMITIVE_KINDS",
    "ArticulatedAsset",
    "CollisionPrimitive",
    "ConvexPart",
    "ObjectAsset",
    "cache_dir",
    "from_mesh",
    "from_urdf",
    "hinge_transform",
    "list_articulated",
    "list_objects",
    "load_articulated",
    "load_object",
    "procedural_articulated",
    "procedural_objects",
    "to_urdf",
]
