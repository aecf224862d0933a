"""Articulated objects: the ARCTIC stand-ins, the hinged generator, URDF round trips, and the
scene part in MuJoCo."""

import dataclasses

import mujoco
import numpy as np
import pytest
import scipy.spatial
import trimesh

from hoi_gym.objects import (HINGED_KINDS, ArticulatedAsset, from_urdf, hinged, list_articulated, load_articulated,
                             load_object, procedural_articulated, to_urdf)
from hoi_gym.objects.arctic import arctic_table
from hoi_gym.sim import ArticulatedObject, Floor, Hand, Light, RigidObject, Table, build_scene
from object_checks import assert_object_frame

ARCTIC = {e.name: e for e in arctic_table()}
SPEC_OBJECTS = {"box", "capsulemachine", "espressomachine", "ketchup", "laptop", "microwave", "mixer", "notebook",
                "phone", "waffleiron"}
G = 9.81
IMPACT_OVERSHOOT = 0.2  # rad past a limit when the top hits it at speed (MuJoCo's limits are soft)
AT_LIMIT = 0.03  # rad: where the hinge rests against a limit (the phone's 1 N m frictionloss holds 0.027)


def _fixed(asset, angle=None):
    """A scene of ``asset`` alone with its base welded at the origin; its index; hinge at ``angle``."""
    scene = build_scene([ArticulatedObject(asset, fixed_base=True)])
    idx = scene.parts[asset.name]
    if angle is not None:
        scene.data.qpos[idx.hinge_qpos] = angle
    mujoco.mj_forward(scene.model, scene.data)
    return scene, idx


def _visual_vertices(scene, body_name):
    """(V, 3) world vertices of a body's visual mesh geom."""
    m, d = scene.model, scene.data
    geom = m.geom(f"{body_name}_visual").id
    mesh = m.geom_dataid[geom]
    verts = m.mesh_vert[m.mesh_vertadr[mesh]: m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
    return d.geom_xpos[geom] + verts @ d.geom_xmat[geom].reshape(3, 3).T


def _drive(scene, idx, torque, steps):
    """Hinge angles (steps,) while ``torque`` [N m] is applied at the hinge."""
    scene.data.qfrc_applied[idx.hinge_dof] = torque
    angles = np.empty(steps)
    for i in range(steps):
        mujoco.mj_step(scene.model, scene.data)
        angles[i] = scene.data.qpos[idx.hinge_qpos]
    return angles


# --- the ARCTIC stand-ins -------------------------------------------------------------------------


def test_the_table_lists_the_spec_objects_by_name():
    assert set(ARCTIC) == SPEC_OBJECTS
    assert list_articulated() == [f"arctic/{n}" for n in ARCTIC]
    assert list_articulated("hinged", n=3) == [f"hinged/{hinged.kind_of(s)}/{s}" for s in range(3)]
    with pytest.raises(ValueError, match="give n"):
        list_articulated("hinged")
    with pytest.raises(ValueError, match="did you mean 'arctic/laptop'"):
        load_articulated("laptp")


@pytest.mark.parametrize("name", sorted(SPEC_OBJECTS))
def test_arctic_stand_in_compiles_with_the_tabled_size_mass_and_joint(name):
    entry, asset = ARCTIC[name], load_articulated(f"arctic/{name}")
    scene, idx = _fixed(asset, angle=0.0)
    m = scene.model
    assert m.body_mass[idx.base] == pytest.approx(entry.base_mass, rel=1e-9)
    assert m.body_mass[idx.top] == pytest.approx(entry.top_mass, rel=1e-9)
    for part, size in (("base", entry.base_size), ("top", entry.top_size)):
        verts = _visual_vertices(scene, f"{asset.name}_{part}")
        np.testing.assert_allclose(verts.max(0) - verts.min(0), size, atol=1e-6, err_msg=part)
    assert_object_frame(asset.base)  # the object frame is the base's: bottom centre at the origin
    np.testing.assert_allclose(m.jnt_range[idx.hinge], (0.0, entry.upper))
    assert m.dof_damping[idx.hinge_dof] == entry.damping and m.dof_frictionloss[idx.hinge_dof] == entry.frictionloss
    assert idx.free_qpos is None and idx.free_dof is None
    assert len(idx.base_geoms) == len(asset.base.collision) and len(idx.top_geoms) == len(asset.top.collision)
    assert asset.top.visual.is_volume and asset.base.visual.is_volume


@pytest.mark.parametrize("name", sorted(SPEC_OBJECTS))
def test_arctic_hinge_moves_under_a_torque_and_stops_at_its_limits(name):
    asset = load_articulated(f"arctic/{name}")
    scene, idx = _fixed(asset)
    lower, upper = asset.limits
    lever = np.linalg.norm(asset.top.com - asset.anchor)
    torque = 1.5 * (asset.top.mass * G * lever + asset.frictionloss) + 2.0 * asset.damping  # >= 2 rad/s
    opening = _drive(scene, idx, torque, 1500)
    peak = int(np.argmax(opening))
    assert np.all(np.diff(opening[: peak + 1]) > -1e-9), "the hinge turned against the torque"
    assert np.any(np.abs(opening - upper) < 0.01) and opening.max() < upper + IMPACT_OVERSHOOT
    assert abs(_drive(scene, idx, 0.0, 300)[-1] - upper) < AT_LIMIT
    closing = _drive(scene, idx, -torque, 1500)
    assert np.any(np.abs(closing - lower) < 0.01) and closing.min() > lower - IMPACT_OVERSHOOT
    assert abs(_drive(scene, idx, 0.0, 300)[-1] - lower) < AT_LIMIT


def test_the_top_turns_about_the_hinge_and_a_scene_starts_at_the_rest_angle():
    asset = dataclasses.replace(load_articulated("arctic/microwave"), rest_angle=0.3)  # vertical axis
    scene, idx = _fixed(asset)
    assert scene.model.qpos0[idx.hinge_qpos] == 0.3 and scene.data.qpos[idx.hinge_qpos] == 0.3
    for angle in (0.3, 0.0, 1.2):
        scene.data.qpos[idx.hinge_qpos] = angle
        mujoco.mj_forward(scene.model, scene.data)
        expected = trimesh.transform_points(asset.top.visual.vertices, asset.top_transform(angle))
        got = _visual_vertices(scene, f"{asset.name}_top")
        for a, b in ((got, expected), (expected, got)):  # the same point sets (MuJoCo stores float32)
            assert scipy.spatial.cKDTree(b).query(a)[0].max() < 1e-6
    opened = expected[:, 0].max() - asset.top.visual.vertices[:, 0].max()
    assert opened > 0.05  # a positive angle swings the door out to the front (+x)


# --- the generator ----------------------------------------------------------------------------


def test_the_generator_is_deterministic_per_seed():
    first = procedural_articulated(11)
    hinged._hinged.cache_clear()  # build it again, not from the cache
    again = procedural_articulated(11, kind=first.metadata["kind"])
    assert again is not first and again.name == first.name == load_articulated(first.name).name
    for part in ("base", "top"):
        a, b = getattr(first, part), getattr(again, part)
        np.testing.assert_array_equal(a.visual.vertices, b.visual.vertices)
        assert (a.mass, a.inertia.tolist()) == (b.mass, b.inertia.tolist())
    assert (first.axis.tolist(), first.anchor.tolist(), first.limits, first.damping, first.frictionloss) == \
        (again.axis.tolist(), again.anchor.tolist(), again.limits, again.damping, again.frictionloss)


def test_the_generator_varies_kinds_sizes_masses_and_axes_within_plausible_ranges():
    assets = [procedural_articulated(seed) for seed in range(40)]
    assert {a.metadata["kind"] for a in assets} == set(HINGED_KINDS)
    assert len({tuple(np.round(a.axis, 6)) for a in assets}) >= 5  # several directions in the object frame
    extents = np.array([a.base.visual.extents for a in assets])
    masses = np.array([(a.base.mass, a.top.mass) for a in assets])
    assert len(np.unique(np.round(extents, 4), axis=0)) == 40 and len(np.unique(masses[:, 1])) == 40
    assert extents.min() >= 0.01 - 1e-9 and extents.max() <= 0.35 + 1e-9
    assert np.all((masses[:, 0] >= 0.05) & (masses[:, 0] <= 3.0) & (masses[:, 1] >= 0.005) & (masses[:, 1] <= 1.0))
    assert all(0.8 <= a.limits[1] <= np.pi and a.limits[0] == 0 and 0 <= a.damping <= 0.5 for a in assets)
    assert len({a.limits[1] for a in assets}) == 40
    for a in assets:
        assert_object_frame(a.base)
        assert a.top.visual.is_volume


def test_generated_objects_compose_in_one_scene_and_rest_closed():
    assets = [procedural_articulated(seed) for seed in range(8)]
    parts = [Floor(), Light()] + [ArticulatedObject(a, pos=(0.5 * (i % 4), 0.5 * (i // 4), 0.0))
                                  for i, a in enumerate(assets)]
    scene = build_scene(parts)
    mujoco.mj_step(scene.model, scene.data, 300)
    for a in assets:
        idx = scene.parts[a.name]
        assert abs(scene.data.qpos[idx.hinge_qpos]) < 0.02, a.name
        assert np.linalg.norm(scene.data.qvel[idx.free_dof: idx.free_dof + 6]) < 0.01, a.name


# --- URDF ---------------------------------------------------------------------------------------


def assert_same(a: ArticulatedAsset, b: ArticulatedAsset):
    for part in ("base", "top"):
        x, y = getattr(a, part), getattr(b, part)
        assert y.mass == pytest.approx(x.mass, rel=1e-12)
        np.testing.assert_allclose(y.com, x.com, atol=1e-9)
        np.testing.assert_allclose(y.inertia, x.inertia, atol=1e-12)
        np.testing.assert_allclose(y.visual.bounds, x.visual.bounds, atol=1e-6)  # STL: float32 vertices
        assert [type(p) for p in y.collision] == [type(p) for p in x.collision]
    np.testing.assert_allclose(b.axis, a.axis, atol=1e-12)
    np.testing.assert_allclose(b.anchor, a.anchor, atol=1e-9)
    assert (b.limits, b.damping, b.frictionloss) == (a.limits, a.damping, a.frictionloss)


@pytest.mark.parametrize("name", ["arctic/box", "arctic/ketchup", "arctic/phone", "hinged/door/4"])
def test_from_urdf_round_trips_to_urdf(tmp_path, name):
    asset = load_articulated(name)
    path = to_urdf(asset, tmp_path)
    assert path == tmp_path / f"{name.replace('/', '_')}.urdf"
    back = from_urdf(path)
    assert back.name == f"urdf/{path.stem}" and back.rest_angle == 0.0
    assert_same(asset, back)
    assert load_articulated(str(path)).name == back.name


HAND_WRITTEN = """<?xml version="1.0"?>
<robot name="cabinet">
  <link name="carcass">
    <inertial><origin xyz="0.05 0 0.3"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial>
    <visual><origin xyz="0.05 0 0.3"/><geometry><mesh filename="meshes/carcass.stl"/></geometry></visual>
    <collision><origin xyz="0.05 0 0.3"/><geometry><box size="0.3 0.2 0.2"/></geometry></collision>
  </link>
  <link name="door">
    <inertial><origin xyz="0 0.1 0" rpy="0 0 1.5707963267948966"/><mass value="0.25"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.003"/></inertial>
    <visual><origin xyz="0 0.1 0"/><geometry><box size="0.01 0.2 0.18"/></geometry></visual>
  </link>
  <joint name="door_hinge" type="revolute">
    <parent link="carcass"/><child link="door"/>
    <origin xyz="0.205 -0.1 0.3" rpy="0 0 0"/><axis xyz="0 0 -2"/>
    <limit lower="0" upper="2.0" effort="10" velocity="1"/><dynamics damping="0.1" friction="0.01"/>
  </joint>
</robot>
"""


def test_from_urdf_reads_a_hand_written_file_into_the_object_frame(tmp_path):
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box((0.3, 0.2, 0.2)).export(tmp_path / "meshes" / "carcass.stl")
    (tmp_path / "cabinet.urdf").write_text(HAND_WRITTEN)
    asset = from_urdf(tmp_path / "cabinet.urdf", rest_angle=0.5)
    assert_object_frame(asset.base)  # the carcass's bottom centre (0.05, 0, 0.2) in its link moves to the origin
    np.testing.assert_allclose(asset.base.com, (0, 0, 0.1), atol=1e-12)
    np.testing.assert_allclose(asset.axis, (0, 0, -1))  # normalized
    np.testing.assert_allclose(asset.anchor, (0.155, -0.1, 0.1), atol=1e-12)
    np.testing.assert_allclose(asset.top.com, (0.155, 0.0, 0.1), atol=1e-12)
    np.testing.assert_allclose(asset.top.inertia, np.diag([0.001, 0.002, 0.003]), atol=1e-12)  # turned 90 deg about z
    assert [p.kind for p in asset.base.collision] == ["box"] and [p.kind for p in asset.top.collision] == ["box"]
    assert (asset.limits, asset.damping, asset.frictionloss, asset.rest_angle) == ((0.0, 2.0), 0.1, 0.01, 0.5)
    scene = build_scene([Floor(), ArticulatedObject(asset)])
    mujoco.mj_step(scene.model, scene.data, 200)
    assert abs(scene.data.qpos[scene.parts[asset.name].hinge_qpos] - 0.5) < 1e-3  # vertical axis: no gravity torque


# --- the scene part with hands and a table -------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SPEC_OBJECTS))
def test_arctic_object_on_a_table_beside_a_hand_steps_stably(name):
    asset = load_articulated(f"arctic/{name}")
    # beside the hand: its home pose, 25 cm above the table, reaches into the taller objects
    scene = build_scene([Floor(), Light(), Table(), Hand("right"), ArticulatedObject(asset, pos=(-0.2, 0.0, 0.5))])
    m, d = scene.model, scene.data
    idx = scene.parts[asset.name]
    start = d.qpos[idx.free_qpos: idx.free_qpos + 7].copy()
    np.testing.assert_allclose(start, (-0.2, 0.0, 0.5, 1, 0, 0, 0))
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert np.linalg.norm(d.qpos[idx.free_qpos: idx.free_qpos + 3] - start[:3]) < 1e-3  # rests on the table
    assert -0.01 < d.qpos[idx.hinge_qpos] < 0.01  # and stays closed
    assert np.abs(d.qvel[idx.free_dof: idx.free_dof + 6]).max() < 1e-3


def test_the_index_finds_the_parts_beside_two_hands_and_a_rigid_object():
    laptop, brick = load_articulated("arctic/laptop"), load_object("ycb/061_foam_brick")
    scene = build_scene([Floor(), Light(), Table(), Hand("right"), Hand("left"),
                         ArticulatedObject(laptop, pos=(-0.15, 0.1, 0.5)), RigidObject(brick, pos=(0.2, -0.2, 0.5))])
    m, idx = scene.model, scene.parts[laptop.name]
    free = m.body_jntadr[idx.base]
    assert m.jnt_type[free] == mujoco.mjtJoint.mjJNT_FREE
    assert m.jnt_qposadr[free] == idx.free_qpos and m.jnt_dofadr[free] == idx.free_dof
    assert m.jnt_qposadr[idx.hinge] == idx.hinge_qpos and m.jnt_dofadr[idx.hinge] == idx.hinge_dof
    assert m.body_parentid[idx.top] == idx.base and m.jnt_bodyid[idx.hinge] == idx.top
    assert set(m.geom_bodyid[idx.top_geoms]) == {idx.top} and set(m.geom_bodyid[idx.base_geoms]) == {idx.base}
    assert scene.objects == {brick.name: scene.parts[brick.name].body}  # scene.objects keeps the rigid ones
    mujoco.mj_step(m, scene.data, 100)
    assert np.all(np.isfinite(scene.data.qpos))


def test_from_urdf_takes_the_inertia_of_the_visual_solid_when_the_urdf_gives_none(tmp_path):
    box = '<geometry><box size="0.2 0.1 0.04"/></geometry>'
    (tmp_path / "lid.urdf").write_text(f"""<robot name="lid">
  <link name="base"><inertial><mass value="1.0"/></inertial><visual>{box}</visual></link>
  <link name="top"><inertial><mass value="0.3"/></inertial><visual><origin xyz="0.1 0 0.02"/>{box}</visual></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="top"/><origin xyz="-0.1 0 0.02"/>
    <axis xyz="0 -1 0"/><limit lower="0" upper="1.5"/></joint>
</robot>""")
    asset = from_urdf(tmp_path / "lid.urdf")
    size = np.array([0.2, 0.1, 0.04])
    for part, mass, z in (("base", 1.0, 0.02), ("top", 0.3, 0.06)):
        p = getattr(asset, part)
        np.testing.assert_allclose(p.com, (0, 0, z), atol=1e-12)
        np.testing.assert_allclose(p.inertia, np.diag(mass / 12 * ((size**2).sum() - size**2)),
                                   atol=1e-12)
