"""A HandoverSim scene for the robot tests: table top, a right hand, a can and the Panda at home."""

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from hoi_gym.hand import open_pose
from hoi_gym.objects import load_object
from hoi_gym.robot import PandaIndex, reset_panda
from hoi_gym.robot.layout import TABLE_CENTER_XY, TABLE_TOP_HALF_SIZE, TABLE_TOP_Z, TIMESTEP
from hoi_gym.sim import Hand, HandIndex, Panda, add_object, new_spec

CAN_POS = (0.63, -0.14, 1.20)  # in front of the wrist camera at home, 0.3 m away
HAND_WRIST = (0.52, -0.10, 1.18)  # beside it
UNDER_TABLE = (0.75, 0.05, 0.75)  # a second can below the table top, in the camera's view through it
PROBE_HALF_SIZE = (0.01, 0.015, 0.01)  # a mocap box parked out of the way (tests move it)
PROBE_PARK = (2.0, 2.0, 0.5)


@dataclass
class HandoverScene:
    model: mujoco.MjModel
    data: mujoco.MjData
    panda: PandaIndex
    hand: HandIndex

    def reset(self) -> None:
        """Panda at home, hand open at HAND_WRIST, the probe parked (fixed objects need no reset)."""
        mujoco.mj_resetData(self.model, self.data)
        q = np.zeros(self.hand.qpos.shape)
        q[:3], q[6:] = HAND_WRIST, open_pose()
        self.data.qpos[self.hand.qpos] = q
        self.data.ctrl[self.hand.actuators] = q
        reset_panda(self.model, self.data, self.panda)


@pytest.fixture(scope="package")
def handover_scene() -> HandoverScene:
    spec = new_spec(timestep=TIMESTEP)
    table = spec.worldbody.add_body(name="table", pos=[*TABLE_CENTER_XY, TABLE_TOP_Z - TABLE_TOP_HALF_SIZE[2]])
    table.add_geom(name="table_col", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TABLE_TOP_HALF_SIZE), group=3)
    table.add_geom(name="table_vis", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TABLE_TOP_HALF_SIZE), group=2,
                   contype=0, conaffinity=0)
    Hand("right").add(spec)
    can = load_object("ycb/005_tomato_soup_can")
    add_object(spec, can, "can", pos=CAN_POS, free=False)
    add_object(spec, can, "hidden_can", pos=UNDER_TABLE, free=False)
    probe = spec.worldbody.add_body(name="probe", mocap=True, pos=list(PROBE_PARK))
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PROBE_HALF_SIZE), group=3)
    Panda().add(spec)
    model = spec.compile()
    scene = HandoverScene(model, mujoco.MjData(model), PandaIndex.of(model), HandIndex.of(model, "right"))
    scene.reset()
    return scene


@pytest.fixture
def scene(handover_scene: HandoverScene) -> HandoverScene:
    handover_scene.reset()
    return handover_scene
