"""How well the grasp reference generator's labels hold: ``generate(obj, n=3, seed=1)`` on each of
the 21 YCB proxies (``GeneratorConfig(table=False)`` where the default falls short of ``n``), and the
hold test's figure ``quality["hold_slip_mm"]`` of every reference (a reference holds below 20 mm).
References missing from a short call count as not holding; ``failed_objects``: objects with none.
``--no-selection`` takes each reference's first candidate that passes the contact checks
(``GeneratorConfig(hold_candidates=1)``), to measure the candidates themselves. Prints ``name: value``
lines; ``seconds_per_reference`` is the wall-clock time of the generate calls (scene building and
failed calls included) over the references made. One process, one core.

    python benchmarks/generator_hold.py [--n 3] [--seed 1] [--no-selection] [--per-object]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate
from hoi_gym.objects import list_objects, load_object

HOLD_MM = 1000.0 * GeneratorConfig().hold_select  # a reference holds if it slips at most this in the hold test


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-selection", action="store_true", help="hold_candidates=1 (see above)")
    parser.add_argument("--per-object", action="store_true", help="also print each object's slips [mm]")
    args = parser.parse_args()
    extra = {"hold_candidates": 1} if args.no_selection else {}
    slips: dict[str, list[float]] = {}
    wall, made, failed = 0.0, 0, 0
    for name in list_objects("ycb"):
        obj = load_object(name)
        start = time.perf_counter()
        for table in (True, False):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ShortfallWarning)  # a short set is counted below
                refs = generate(obj, n=args.n, seed=args.seed, config=GeneratorConfig(table=table, **extra))
            if len(refs) == args.n:
                break
        wall += time.perf_counter() - start
        made, failed = made + len(refs), failed + (not refs)
        slips[name] = [r.quality["hold_slip_mm"] for r in refs] + [float("inf")] * (args.n - len(refs))
        if args.per_object:
            print(f"slip_mm[{name}]: " + " ".join(f"{s:.1f}" for s in slips[name]), flush=True)
    every = np.concatenate([np.asarray(s) for s in slips.values()])
    print(f"references: {made}")
    print(f"failed_objects: {failed}")
    print(f"hold_pass_rate: {np.mean(every <= HOLD_MM):.3f}")
    print(f"objects_with_a_hold: {sum(min(s) <= HOLD_MM for s in slips.values())}/{len(slips)}")
    print(f"median_hold_slip_mm: {np.median(every):.1f}")
    print(f"seconds_per_reference: {wall / max(made, 1):.2f}")


if __name__ == "__main__":
    main()
