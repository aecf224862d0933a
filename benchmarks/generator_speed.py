"""CPU seconds per synthesized grasp reference (hold-test selection and start pose included), once
the object's synthesis scene is built. Formerly a test's bound (3 s); speed belongs here.

    python benchmarks/generator_speed.py [--object ycb/006_mustard_bottle] [--n 5]
"""

from __future__ import annotations

import argparse
import time

from hoi_gym.synthesis import generate
from hoi_gym.objects import load_object


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="ycb/006_mustard_bottle")
    parser.add_argument("--n", type=int, default=5)
    args = parser.parse_args()
    obj = load_object(args.object)
    generate(obj, n=1, seed=0)  # builds and caches the synthesis scene
    start = time.process_time()  # this process's CPU time
    refs = generate(obj, n=args.n, seed=11)
    print(f"references: {len(refs)}")
    print(f"cpu_s_per_reference: {(time.process_time() - start) / len(refs):.2f}")


if __name__ == "__main__":
    main()
