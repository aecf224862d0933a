"""Wrist-camera point clouds per frame: ray casting (``RayCastCamera``, no OpenGL) and rendered depth +
segmentation (``RenderedCamera``, EGL) on a HandoverSim scene (Panda at home, a right hand and a can
in front of its wrist camera, the table behind them). Target (issue 14): a 1,024-ray cloud by ray
casting within 1 ms on one core. Also the IK solve per action. Prints ``name: value`` lines (ms are
the median over ``--repeats`` calls, after one warm-up call).

    MUJOCO_GL=egl python benchmarks/pointcloud_speed.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from hoi_gym.hand import open_pose
from hoi_gym.objects import load_object
from hoi_gym.robot import PandaController, PandaIndex, action_to_target, reset_panda
from hoi_gym.robot.layout import TABLE_CENTER_XY, TABLE_TOP_HALF_SIZE, TABLE_TOP_Z, TIMESTEP
from hoi_gym.sim import Hand, HandIndex, Panda, Table, add_object, new_spec
from hoi_gym.sim.pointcloud import RayCastCamera, RenderedCamera, body_geoms, geom_classes


def median_ms(fn, repeats: int, *args) -> float:
    """Median wall-clock ms of ``fn(*args)`` over ``repeats`` calls after a warm-up call."""
    fn(*args)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()

    spec = new_spec(timestep=TIMESTEP)
    Table(height=TABLE_TOP_Z, half_size=TABLE_TOP_HALF_SIZE, xy=TABLE_CENTER_XY).add(spec)
    Hand("right").add(spec)
    add_object(spec, load_object("ycb/005_tomato_soup_can"), "can", pos=(0.63, -0.14, 1.20), free=False)
    Panda().add(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    panda, hand = PandaIndex.of(model), HandIndex.of(model, "right")
    reset_panda(model, data, panda)
    data.qpos[hand.qpos[:3]] = (0.52, -0.10, 1.18)
    data.qpos[hand.qpos[6:]] = open_pose()
    mujoco.mj_forward(model, data)

    classes = geom_classes(model, [[model.body("can").id], [hand.palm_body, *hand.link_bodies]])
    table = [model.body("table").id]
    occluders = {"none": [], "table": table, "table_fingers": table + list(panda.finger_bodies),
                 "table_fingers_hand": table + list(panda.finger_bodies) + [panda.hand_body],
                 "table_robot": table + list(panda.bodies)}
    print(f"model_ngeom: {model.ngeom}")
    for name, bodies in occluders.items():
        camera = RayCastCamera(model, panda.camera, 32, 32, classes, occluders=body_geoms(model, bodies),
                               frame_body=panda.hand_body)
        print(f"raycast_1024_rays_occluders_{name}_ms: {median_ms(camera, args.repeats, data):.3f}")
    camera = RayCastCamera(model, panda.camera, 32, 32, classes, occluders=body_geoms(model, table))
    print(f"raycast_1024_rays_points: {len(camera(data).points)}")
    camera = RayCastCamera(model, panda.camera, 224, 224, classes, occluders=body_geoms(model, table))
    print(f"raycast_224x224_occluders_table_ms: {median_ms(camera, max(args.repeats // 20, 5), data):.2f}")
    print(f"raycast_224x224_points: {len(camera(data).points)}")
    for size in (32, 224):
        with RenderedCamera(model, panda.camera, size, size, classes, occluders=body_geoms(model, table)) as camera:
            ms = median_ms(camera, max(args.repeats // 20, 5), data)
        print(f"rendered_{size}x{size}_occluders_table_ms: {ms:.2f}")

    controller = PandaController(model, panda)
    target = action_to_target(np.array([0.5, -0.5, 1.0, 0.3, -0.3, 0.5]), *controller.ee_pose(data))
    ik_ms = median_ms(controller.joint_targets, args.repeats // 4, data, *target)
    print(f"ik_solve_6cm_action_ms: {ik_ms:.2f}")
    print(f"ik_iterations_per_solve_max: {controller.iterations}")


if __name__ == "__main__":
    main()
