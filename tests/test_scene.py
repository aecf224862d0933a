"""Scene assembly, contacts, keypoints, table removal, PD gains and rendering."""

import mujoco
import numpy as np
import pytest

from hoi_gym.hand import keypoints_fk, open_pose
from hoi_gym.objects import load_object
from hoi_gym.sim import SceneRenderer, hand_contacts, hand_object_scene, hands_penetration, link_of_geom
from hoi_gym.sim.control import set_pd_gains


@pytest.fixture(scope="module")
def brick():
    return load_object("ycb/061_foam_brick")


def test_two_hands_and_objects_in_one_scene(brick):
    can = load_object("ycb/005_tomato_soup_can")
    scene = hand_object_scene(hands=("right", "left"), objects=[brick, can])
    m = scene.model
    assert m.nu == 102 and scene.table_top_z == 0.5
    for side in ("right", "left"):
        idx = scene.hands[side]
        assert idx.qpos.shape == (51,) and idx.actuators.shape == (51,) and idx.link_bodies.shape == (16,)
        assert len(set(idx.qpos)) == 51
    assert set(scene.objects) == {brick.name, can.name}
    with pytest.raises(ValueError, match="no object"):
        scene.object_body_id("ycb/nothing")
    with pytest.raises(ValueError, match="duplicate"):
        hand_object_scene(hands=("right", "right"))


def test_hands_penetration_is_the_deepest_overlap_of_two_hands():
    scene = hand_object_scene(hands=("right", "left"), table=False)
    right, left = scene.hands["right"], scene.hands["left"]
    assert hands_penetration(scene.model, scene.data, right, left) == 0.0  # apart at their home poses
    q = scene.home["left"].copy()
    q[:3] = scene.home["right"][:3]  # both wrists at one place: the palms overlap by centimetres
    scene.set_hand_qpos("left", q)
    depth = hands_penetration(scene.model, scene.data, right, left)
    assert depth == hands_penetration(scene.model, scene.data, left, right) > 0.01
    between = [i for i in range(scene.data.ncon)
               if {scene.model.body_rootid[scene.model.geom_bodyid[g]] for g in scene.data.contact.geom[i]}
               == {scene.model.body_rootid[right.palm_body], scene.model.body_rootid[left.palm_body]}]
    assert depth == pytest.approx(-min(scene.data.contact.dist[i] for i in between))


def test_scene_keypoints_equal_forward_kinematics():
    scene = hand_object_scene(hands=("left",), table=False)
    q = np.zeros(51)
    q[:3] = (0.1, 0.2, 0.3)
    q[3:6] = (0.2, -0.1, 0.5)
    q[6:] = open_pose()
    scene.set_hand_qpos("left", q)
    np.testing.assert_allclose(scene.keypoints("left"), keypoints_fk("left", q), atol=1e-12)


def test_objects_rest_on_the_table_and_fall_when_it_is_removed(brick):
    scene = hand_object_scene(hands=(), objects=[brick])
    m, d = scene.model, scene.data
    body = scene.object_body_id(brick.name)
    mujoco.mj_step(m, d, 300)
    z = d.xpos[body, 2]
    assert abs(z - 0.5) < 0.003  # body origin = bottom centre of the object
    assert abs(d.xipos[body, 2] - (0.5 + brick.com[2])) < 0.003
    scene.remove_table()
    mujoco.mj_step(m, d, 200)
    assert d.xpos[body, 2] < z - 0.05


def test_hand_contacts_report_exactly_the_touching_links(brick):
    scene = hand_object_scene(hands=("right",), objects=[brick], fixed_objects=True)
    m, d = scene.model, scene.data
    hand = scene.hands["right"]
    body = scene.object_body_id(brick.name)
    # palm flat on the top face of the brick: palm normal (-y) pointing down
    q = np.zeros(51)
    q[3] = np.pi / 2  # rotate about x: palm -y -> world -z
    q[6:] = open_pose()
    top = 0.5 + brick.extents[2]
    q[2] = top + 0.0135 - 0.002  # palm box half-thickness, 2 mm into the surface
    q[0] = 0.06
    scene.set_hand_qpos("right", q)
    flags, forces = hand_contacts(m, d, hand, body)
    assert flags[0] and forces[0] > 0
    lookup = link_of_geom(m, hand)
    expected = np.zeros(16, bool)
    for c in d.contact[: d.ncon]:
        for g, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if lookup[g] >= 0 and m.geom_bodyid[other] == body:
                expected[lookup[g]] = True
    np.testing.assert_array_equal(flags, expected)
    assert np.all(forces[~flags] == 0)
    # the table is another body: no contacts reported against it by the object query
    q[2] += 0.1
    scene.set_hand_qpos("right", q)
    flags, forces = hand_contacts(m, d, hand, body)
    assert not flags.any() and not forces.any()


def test_pd_gains_change_at_run_time():
    scene = hand_object_scene(hands=("right",), table=False)
    m, d = scene.model, scene.data
    hand = scene.hands["right"]
    set_pd_gains(m, hand.actuators[:3], 500.0, 3.0)
    assert np.all(m.actuator_gainprm[hand.actuators[:3], 0] == 500.0)
    assert np.all(m.actuator_biasprm[hand.actuators[:3], 1:3] == [-500.0, -3.0])
    q = np.zeros(51)
    q[2] = 0.5
    scene.set_hand_qpos("right", q)
    d.ctrl[hand.actuators[2]] = 0.6
    mujoco.mj_step(m, d, 500)
    assert abs(d.qpos[hand.qpos[2]] - 0.6) < 0.005


def test_render_shows_the_hand():
    scene = hand_object_scene(hands=("right",), table=False, floor=False)
    q = np.zeros(51)
    q[6:] = open_pose()
    scene.set_hand_qpos("right", q)
    with SceneRenderer(scene.model, 160, 120) as renderer:
        img = renderer.render(scene.data, lookat=(-0.08, 0, 0), distance=0.4, azimuth=90, elevation=0.0)
        q[0] = 5.0  # hand out of view
        scene.set_hand_qpos("right", q)
        empty = renderer.render(scene.data, lookat=(-0.08, 0, 0), distance=0.4, azimuth=90, elevation=0.0)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    skin = np.all(np.abs(img.astype(int) - [219, 178, 148]) < 60, axis=-1)
    assert skin.mean() > 0.05 and np.abs(img.astype(int) - empty).mean() > 5


@pytest.mark.parametrize("tilt, slides", [(0.6, False), (0.75, True)])
def test_hand_object_friction_is_0_8(brick, tilt, slides):
    """A brick on a slab with the hand's contact parameters sticks below atan(0.8) and slides above."""
    from hoi_gym import frames
    from hoi_gym.hand.builder import HAND_FRICTION, HAND_SOLIMP, HAND_SOLREF
    from hoi_gym.sim.collision import HAND
    from hoi_gym.sim import new_spec
    from hoi_gym.sim.objects import add_object

    spec = new_spec()
    quat = frames.quat_from_rpy([tilt, 0.0, 0.0])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.01], quat=quat,
                            contype=HAND["right"][0], conaffinity=HAND["right"][1], condim=4,
                            friction=HAND_FRICTION, priority=1, solref=HAND_SOLREF, solimp=HAND_SOLIMP)
    normal = np.array([0.0, -np.sin(tilt), np.cos(tilt)])
    add_object(spec, brick, "brick", pos=normal * 0.0101, quat=quat)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    start = d.xpos[m.body("brick").id].copy()
    mujoco.mj_step(m, d, 900)
    moved = np.linalg.norm(d.xpos[m.body("brick").id] - start)
    assert (moved > 0.1) if slides else (moved < 0.002)


def test_build_scene_composes_parts_and_indexes_each(brick):
    from hoi_gym.sim import Floor, Hand, Light, RigidObject, Table, build_scene

    scene = build_scene([Floor(), Light(), Table(height=0.7, half_size=(0.3, 0.2, 0.02), xy=(0.1, 0.0)),
                         Hand("left"), RigidObject(brick, pos=(0.1, 0.0, 0.7))])
    m = scene.model
    assert set(scene.parts) == {"floor", "top", "table", "left_hand", brick.name}
    assert scene.table.top_z == 0.7 and m.geom_size[scene.table.geom] == pytest.approx([0.3, 0.2, 0.02])
    top = scene.data.geom_xpos[scene.table.geom, 2] + m.geom_size[scene.table.geom, 2]
    assert top == pytest.approx(0.7)
    obj = scene.parts[brick.name]
    assert scene.objects[brick.name] == obj.body and scene.data.qpos[obj.free_qpos + 2] == pytest.approx(0.7)
    assert scene.home["left"][2] == pytest.approx(0.95)  # 25 cm above the table
    with pytest.raises(ValueError, match="duplicate part names"):
        build_scene([Floor(), Floor()])


def test_collision_table():
    from hoi_gym.sim import collision as c

    assert c.collides(c.HAND["right"], c.OBJECT) and c.collides(c.HAND["right"], c.HAND["left"])
    assert c.collides(c.TABLE, c.HAND["left"]) and c.collides(c.TABLE, c.OBJECT)
    assert not c.collides(c.TABLE_WITHOUT_HANDS, c.HAND["right"]) and not c.collides(c.TABLE_WITHOUT_HANDS, c.HAND["left"])
    assert c.collides(c.TABLE_WITHOUT_HANDS, c.OBJECT)
    assert not c.collides(c.HAND["right"], c.HAND["right"])  # a hand's own links
    assert not any(c.collides(c.VISUAL, b) for b in (c.OBJECT, c.TABLE, c.HAND["right"], c.FLOOR))
    # the handover: the replayed hand and the held object touch the robot only; released, the object
    # touches all but the replayed hand
    for bits in (c.REPLAYED_HAND, c.HELD_OBJECT):
        assert c.collides(bits, c.ROBOT) and c.collides(bits, c.ROBOT_FINGER)
        assert not any(c.collides(bits, b) for b in (c.TABLE, c.FLOOR, c.OBJECT, c.HAND["right"], c.REPLAYED_HAND,
                                                     c.HELD_OBJECT))
    assert not c.collides(c.OBJECT, c.REPLAYED_HAND) and c.collides(c.OBJECT, c.ROBOT_FINGER)
    assert c.collides(c.ROBOT, c.ROBOT) and c.collides(c.ROBOT, c.ROBOT_FINGER) and c.collides(c.ROBOT, c.HAND["left"])
    assert not c.collides(c.ROBOT_FINGER, c.ROBOT_FINGER)
