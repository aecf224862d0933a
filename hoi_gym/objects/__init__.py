"""Rigid objects: the 21 DexYCB proxies, seeded procedural objects and user meshes.

Every object is an :class:`ObjectAsset` (object frame: z up in the canonical resting pose, origin
at the centre of the bottom face of the bounding box) and has a name (see :func:`load_object`)::

    list_objects("ycb")                      # ['ycb/002_master_chef_can', ...]
    load_object("ycb/025_mug")
    load_object("procedural/0/17")           # == procedural_objects(18, seed=0)[17]
    from_mesh("part.stl", scale=0.001)       # a file in millimetres
    unseen.unseen_objects()                  # 24 user-style test meshes (hoi_gym.objects.unseen)

Assets are cached per process and shared: copy before mutating one.
"""

from .asset import PRIMITIVE_KINDS, CollisionPrimitive, ConvexPart, ObjectAsset
from .cache import cache_dir
from .mesh_import import from_mesh
from .procedural import FAMILIES, procedural_objects
from .registry import COLLECTIONS, check_object_name, list_objects, load_object

__all__ = [
    "check_object_name",
    "COLLECTIONS",
    "FAMILIES",
    "PRIMITIVE_KINDS",
    "CollisionPrimitive",
    "ConvexPart",
    "ObjectAsset",
    "cache_dir",
    "from_mesh",
    "list_objects",
    "load_object",
    "procedural_objects",
]
