"""The foundation demo: synthesize a grasp on a YCB proxy, hold it with PD with the table removed.

    python -m hoi_gym.demo --object ycb/005_tomato_soup_can --out out

Builds the scene (right hand, object resting on the table), synthesizes a grasp reference with the
SynH2R-style generator, places the hand at it (PD targets = the reference: the Label+PD baseline),
lets it settle, removes the table, holds for ``--hold`` seconds and reports what happened; writes
``grasp.png`` (the reference grasp) and ``hold.png`` (the end of the hold).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from hoi_gym import frames
from hoi_gym.grasps import GraspReference, generate
from hoi_gym.objects import load_object
from hoi_gym.sim import SceneRenderer, build_scene, hand_contacts
from hoi_gym.sim.control import critical_damping, set_pd_gains

SETTLE_S = 0.2
WRIST_KP = 500.0  # the stiffer wrist translation of D-Grasp's motion synthesis (SPEC §1)
HELD_SLIP_M = 0.02  # the object counts as held if it moved less than this relative to the wrist


@dataclass(frozen=True)
class HoldResult:
    """What happened during the hold: slip [m] of the object relative to the wrist, its drop [m]
    in the world, contact links at the end, and whether it stayed in the hand."""

    slip: float
    drop: float
    contact_links: int
    held: bool


def hold(ref: GraspReference, obj, hold_s: float, render: tuple[int, int] | None = (640, 480),
         ) -> tuple[HoldResult, list[np.ndarray]]:
    """Place the hand at ``ref`` in a scene with ``obj`` free on the table, settle, remove the
    table, hold for ``hold_s`` seconds. Returns the result and rendered frames (grasp, end)."""
    scene = build_scene(hands=(ref.side,), objects=[obj], object_poses=[(ref.object_pos, ref.object_quat)])
    m, d = scene.model, scene.data
    hand = scene.hands[ref.side]
    body = scene.object_body_id(obj.name)
    set_pd_gains(m, hand.actuators[:3], WRIST_KP, critical_damping(m, hand, WRIST_KP))
    scene.set_hand_qpos(ref.side, ref.qpos)
    mujoco.mj_step(m, d, int(SETTLE_S / m.opt.timestep))
    images = []
    renderer = SceneRenderer(m, *render) if render else None
    view = dict(lookat=ref.object_pos + np.array([0, 0, obj.height / 2]), distance=0.5, azimuth=150.0)
    if renderer:
        images.append(renderer.render(d, **view))
    palm = hand.palm_body

    def object_in_wrist() -> np.ndarray:
        return frames.to_local(d.xpos[body], d.xpos[palm], d.xquat[palm])

    start_rel, start_z = object_in_wrist(), d.xpos[body, 2]
    scene.remove_table()
    mujoco.mj_step(m, d, int(hold_s / m.opt.timestep))
    slip = float(np.linalg.norm(object_in_wrist() - start_rel))
    touch, _ = hand_contacts(m, d, hand, body)
    if renderer:
        images.append(renderer.render(d, **view))
        renderer.close()
    result = HoldResult(slip=slip, drop=float(start_z - d.xpos[body, 2]), contact_links=int(touch.sum()),
                        held=bool(slip < HELD_SLIP_M and touch.any()))
    return result, images


def main(argv: list[str] | None = None) -> HoldResult:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", default="ycb/005_tomato_soup_can")
    parser.add_argument("--side", default="right", choices=["right", "left"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", type=float, default=2.0, help="seconds to hold after the table is removed")
    parser.add_argument("--out", type=Path, default=Path("out"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    obj = load_object(args.object)
    print(f"object: {obj.name}  mass {obj.mass:.3f} kg  size {np.round(obj.extents * 100, 1)} cm")
    start = time.perf_counter()
    ref = generate(obj, side=args.side, n=1, seed=args.seed)[0]
    q = ref.quality
    print(f"grasp reference ({time.perf_counter() - start:.2f} s): {q['n_contact_fingers']:.0f} fingers "
          f"in contact (thumb {'yes' if q['thumb_contact'] else 'no'}), palm contact "
          f"{'yes' if q['palm_contact'] else 'no'}, max penetration {q['penetration_mm']:.1f} mm, "
          f"{int(ref.target_contacts.sum())} target contact links")
    result, images = hold(ref, obj, args.hold)
    verdict = "HELD" if result.held else "DROPPED"
    print(f"Label+PD hold for {args.hold:.1f} s with the table removed: {verdict} — object slipped "
          f"{result.slip * 1000:.1f} mm relative to the wrist, fell {result.drop * 1000:.1f} mm, "
          f"{result.contact_links} links still touching")
    if not result.held:
        print("(a static reference held by PD alone is often unstable: the thesis' motivation for "
              "learning the grasping policy)")
    for name, image in zip(("grasp.png", "hold.png"), images):
        Image.fromarray(image).save(args.out / name)
        print(f"wrote {args.out / name}")
    return result


if __name__ == "__main__":
    main()
