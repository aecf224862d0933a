"""Object names: every object is addressable by one string.

Rigid objects (:func:`load_object`):
- ``ycb/<name>``: the 21 DexYCB proxies, e.g. ``ycb/003_cracker_box``;
- ``procedural/<seed>/<index>``: object ``index`` of procedural generator ``seed``;
- a path to a mesh file (``.obj .stl .ply .glb .gltf .off``): imported with ``from_mesh``.

Articulated objects (:func:`load_articulated`):
- ``arctic/<name>``: the 10 ARCTIC stand-ins, e.g. ``arctic/laptop``;
- ``hinged/<kind>/<seed>``: hinged object ``seed`` of ``kind`` (lid, hinged_box, door, lever);
- a path to a ``.urdf`` file: imported with ``from_urdf``.
"""

from __future__ import annotations

import dataclasses
import difflib
from pathlib import Path

from . import arctic, hinged, procedural, ycb
from .articulated import ArticulatedAsset
from .asset import ObjectAsset
from .mesh_import import MESH_SUFFIXES, from_mesh
from .urdf import from_urdf

COLLECTIONS = (ycb.COLLECTION, procedural.COLLECTION)
ARTICULATED_COLLECTIONS = (arctic.COLLECTION, hinged.COLLECTION)


def list_objects(collection: str = "ycb", n: int | None = None, seed: int = 0) -> list[str]:
    """Names in a collection: "ycb" (all 21) or "procedural" (the first ``n`` of ``seed``; the
    procedural collection is unbounded, so ``n`` is required)."""
    if collection == ycb.COLLECTION:
        return ycb.ycb_names()
    if collection == procedural.COLLECTION:
        if n is None:
            raise ValueError("the procedural collection is unbounded: give n (and seed) to list its first n objects")
        return [procedural.procedural_name(seed, i) for i in range(n)]
    raise ValueError(f"unknown collection {collection!r}; choose one of {COLLECTIONS}")


def load_object(name: str, **kw) -> ObjectAsset:
    """The object called ``name`` (see the module doc). Keywords: ``friction`` for YCB and
    procedural objects; for mesh paths, those of :func:`from_mesh`."""
    if Path(name).suffix.lower() in MESH_SUFFIXES:
        return from_mesh(name, **kw)
    if set(kw) - {"friction"}:
        raise TypeError(f"load_object({name!r}) accepts only friction=, got {sorted(kw)}")
    asset = _builtin(name)
    return dataclasses.replace(asset, **kw) if kw else asset


def check_object_name(name: str) -> None:
    """ValueError (with suggestions) if ``name`` is no object :func:`load_object` knows, without
    building it; FileNotFoundError for a mesh path that does not exist."""
    if Path(name).suffix.lower() in MESH_SUFFIXES:
        if not Path(name).is_file():
            raise FileNotFoundError(f"object mesh not found: {name}")
        return
    collection, _, rest = name.partition("/")
    if collection == ycb.COLLECTION and name in ycb.ycb_names():
        return
    if collection == procedural.COLLECTION:
        seed, _, index = rest.partition("/")
        if seed.isdigit() and index.isdigit():
            return
        raise ValueError(f"malformed procedural object name {name!r}: expected 'procedural/<seed>/<index>', "
                         "both non-negative integers")
    close = difflib.get_close_matches(name, ycb.ycb_names(), n=3, cutoff=0.5)
    if not close:  # also match the bare YCB name, e.g. "cracker_box"
        by_bare = {n.split("_", 1)[1]: n for n in ycb.ycb_names()}
        close = [by_bare[m] for m in difflib.get_close_matches(name, by_bare, n=3, cutoff=0.5)]
    hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
    raise ValueError(f"unknown object {name!r}; {hint}names are 'ycb/<name>' (list_objects('ycb')), "
                     f"'procedural/<seed>/<index>' or a mesh file path ({', '.join(MESH_SUFFIXES)})")


def _builtin(name: str) -> ObjectAsset:
    check_object_name(name)
    collection, _, rest = name.partition("/")
    if collection == ycb.COLLECTION:
        return ycb.ycb_proxy(rest)
    seed, _, index = rest.partition("/")
    return procedural.procedural_object(int(seed), int(index))


def list_articulated(collection: str = "arctic", n: int | None = None) -> list[str]:
    """Names in an articulated collection: "arctic" (all 10) or "hinged" (seeds 0 .. n-1; the
    collection is unbounded, so ``n`` is required)."""
    if collection == arctic.COLLECTION:
        return arctic.arctic_names()
    if collection == hinged.COLLECTION:
        if n is None:
            raise ValueError("the hinged collection is unbounded: give n to list its first n objects")
        return [hinged.hinged_name(seed, hinged.kind_of(seed)) for seed in range(n)]
    raise ValueError(f"unknown articulated collection {collection!r}; choose one of {ARTICULATED_COLLECTIONS}")


def load_articulated(name: str, **kw) -> ArticulatedAsset:
    """The articulated object called ``name`` (see the module doc); keywords go to
    :func:`from_urdf` for a URDF path. ValueError (with suggestions) for an unknown name."""
    if Path(name).suffix.lower() == ".urdf":
        return from_urdf(name, **kw)
    if kw:
        raise TypeError(f"load_articulated({name!r}) takes keywords only for a URDF path, got {sorted(kw)}")
    collection, _, rest = name.partition("/")
    if collection == arctic.COLLECTION and name in arctic.arctic_names():
        return arctic.arctic_object(rest)
    if collection == hinged.COLLECTION:
        kind, _, seed = rest.partition("/")
        if kind in hinged.KINDS and seed.isdigit():
            return hinged.procedural_articulated(int(seed), kind)
        raise ValueError(f"malformed hinged object name {name!r}: expected 'hinged/<kind>/<seed>', kind one of "
                         f"{hinged.KINDS}, seed a non-negative integer")
    close = difflib.get_close_matches(name, arctic.arctic_names(), n=3, cutoff=0.5)
    if not close:  # also match the bare ARCTIC name, e.g. "laptop"
        bare = [e.name for e in arctic.arctic_table()]
        close = [f"{arctic.COLLECTION}/{m}" for m in difflib.get_close_matches(name, bare, n=3, cutoff=0.5)]
    hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
    raise ValueError(f"unknown articulated object {name!r}; {hint}names are 'arctic/<name>' "
                     "(list_articulated('arctic')), 'hinged/<kind>/<seed>' or a .urdf file path")
