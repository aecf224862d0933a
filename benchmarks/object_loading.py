"""Object loading times: 2,000 procedural objects, and a 160,000-face user mesh through from_mesh
(first load with CoACD, then from the decomposition cache). These were wall-clock asserts in the
tests (targets: 2,000 objects < 30 s, the mesh < 20 s, the cached load faster); the tests now check
the work done instead. Prints ``name: value`` lines.

    python benchmarks/object_loading.py [--objects 2000]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import trimesh

from hoi_gym.objects import from_mesh, procedural_objects
from hoi_gym.objects import procedural


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=2000)
    args = parser.parse_args()

    procedural.procedural_object.cache_clear()
    start = time.perf_counter()
    procedural_objects(args.objects, seed=11, progress=False)
    elapsed = time.perf_counter() - start
    print(f"procedural_objects: {args.objects}")
    print(f"procedural_s: {elapsed:.2f}")
    print(f"procedural_per_s: {args.objects / elapsed:.0f}")
    print(f"procedural_target_30s_per_2000_met: {elapsed * 2000 / args.objects < 30}")

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["HOI_GYM_CACHE"] = os.path.join(tmp, "cache")  # a cold decomposition cache
        torus = trimesh.creation.torus(0.05, 0.015, major_sections=400, minor_sections=200)
        path = os.path.join(tmp, "torus.ply")
        torus.export(path)
        start = time.perf_counter()
        asset = from_mesh(path)
        first = time.perf_counter() - start
        start = time.perf_counter()
        from_mesh(path)
        cached = time.perf_counter() - start
    print(f"mesh_faces: {len(torus.faces)}")
    print(f"mesh_sim_faces: {len(asset.sim_visual.faces)}")
    print(f"mesh_decomposition: {asset.metadata['decomposition']}")
    print(f"mesh_first_load_s: {first:.2f}")
    print(f"mesh_cached_load_s: {cached:.2f}")
    print(f"mesh_target_20s_met: {first < 20}")


if __name__ == "__main__":
    main()
