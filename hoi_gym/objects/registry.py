"""Object names: every object is addressable by one string.

- ``ycb/<name>``: the 21 DexYCB proxies, e.g. ``ycb/003_cracker_box``;
- ``procedural/<seed>/<index>``: object ``index`` of procedural generator ``seed``;
- a path to a mesh file (``.obj .stl .ply .glb .gltf .off``): imported with ``from_mesh``.
"""

from __future__ import annotations

import dataclasses
import difflib
from pathlib import Path

from . import procedural, ycb
from .asset import ObjectAsset
from .mesh_import import MESH_SUFFIXES, from_mesh

COLLECTIONS = (ycb.COLLECTION, procedural.COLLECTION)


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
