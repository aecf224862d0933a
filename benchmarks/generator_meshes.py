"""The grasp reference generator on meshes nobody tuned it for: ``generate(obj, n)`` on each of the
24 meshes of :mod:`hoi_gym.objects.unseen` (handles, rings, 2 mm plates, a 30 cm rod, a 1 cm cube,
non-convex channels and hooks), loaded through ``from_mesh`` as a user's files are. Each mesh gets
the default config (on the table) first and, if that falls short, ``GeneratorConfig(table=False)``
for the rest, as ``scripts/generate_reference_set.py`` does. Prints one line per mesh (references
on the table + without it, how many of them are pinches, wall-clock seconds of its generate calls,
and the ShortfallWarning's reasons where a call fell short), then ``name: value`` lines:
``delivery_rate`` is the share of meshes with all ``n`` references, ``table_rate`` the share with
all ``n`` on the table. ``--no-pinch``: power grasps only (``GeneratorConfig(pinch=False)``). One process.

    python benchmarks/generator_meshes.py [--n 4] [--seed 0] [--side right] [--no-pinch] [--meshes torus hook]
"""

from __future__ import annotations

import argparse
import time
import warnings

from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate
from hoi_gym.objects.unseen import UNSEEN_MESHES, unseen_objects


def attempt(obj, n: int, seed: int, side: str, config: GeneratorConfig) -> tuple[list, str]:
    """``generate``'s references and its ShortfallWarning's message ("" when it delivered ``n``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ShortfallWarning)
        refs = generate(obj, side=side, n=n, seed=seed, config=config)
    short = [str(w.message) for w in caught if issubclass(w.category, ShortfallWarning)]
    return refs, short[0] if short else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--side", default="right")
    parser.add_argument("--no-pinch", dest="pinch", action="store_false", help="power grasps only (see above)")
    parser.add_argument("--meshes", nargs="+", choices=[m.name for m in UNSEEN_MESHES], help="default: all")
    args = parser.parse_args()
    objects = unseen_objects(names=args.meshes)
    full = on_table = made = 0
    wall = 0.0
    for obj in objects:
        start = time.perf_counter()
        table, why = attempt(obj, args.n, args.seed, args.side, GeneratorConfig(pinch=args.pinch))
        free, why_free = (attempt(obj, args.n - len(table), args.seed, args.side,
                                  GeneratorConfig(table=False, pinch=args.pinch)) if len(table) < args.n else ([], ""))
        seconds = time.perf_counter() - start
        wall, made = wall + seconds, made + len(table) + len(free)
        full += len(table) + len(free) == args.n
        on_table += len(table) == args.n
        pinches = sum(r.quality.get("pinch", 0.0) > 0 for r in table + free)
        print(f"{obj.name}: {len(table) + len(free)}/{args.n} (table {len(table)}, free {len(free)}, pinch {pinches}) "
              f"{seconds:.0f} s", flush=True)
        for message in filter(None, (why, why_free)):
            print(f"    {message}", flush=True)
    print(f"meshes: {len(objects)}")
    print(f"references: {made}/{args.n * len(objects)}")
    print(f"delivery_rate: {full / len(objects):.3f}")
    print(f"table_rate: {on_table / len(objects):.3f}")
    print(f"seconds_per_reference: {wall / max(made, 1):.1f}")


if __name__ == "__main__":
    main()
