"""Objects: YCB proxies, procedural objects, names, and their behaviour in MuJoCo."""

import dataclasses

import mujoco
import numpy as np
import pytest

from hoi_gym.objects import (FAMILIES, CollisionPrimitive, ConvexPart, list_objects, load_object,
                             procedural_objects)
from hoi_gym.objects import procedural, shapes
from hoi_gym.objects.assembly import assemble
from hoi_gym.objects.ycb import ycb_table
from hoi_gym.sim.objects import add_object
from hoi_gym.sim.scene import hand_object_scene
from object_checks import assert_object_frame, coverage

DT = 0.00222
TABLE = 0.5  # table top height [m]
YCB = {f"ycb/{e.name}": e for e in ycb_table()}


# --- helpers -------------------------------------------------------------------------------------


def settle(assets, seconds=2.0, after=1.0, per_scene=4):
    """Drop each asset from 1 cm above the table (four per scene, at the table's quadrants) and
    simulate ``seconds``. Returns per asset: deepest table penetration over the run [m] (>= 0),
    height of the object origin above the table top at the end [m], and the largest COM speed
    after ``after`` seconds [m/s] (jitter)."""
    results = []
    corners = [(-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2), (0.2, 0.2)]
    for start in range(0, len(assets), per_scene):
        group = assets[start : start + per_scene]
        poses = [((x, y, TABLE + 0.01), (1, 0, 0, 0)) for (x, y), _ in zip(corners, group)]
        scene = hand_object_scene(hands=(), objects=group, object_poses=poses, table_height=TABLE)
        model, data = scene.model, scene.data
        assert model.opt.timestep == pytest.approx(DT)
        assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        bodies = [scene.object_body_id(a.name) for a in group]
        table = scene.table.geom
        depth = dict.fromkeys(bodies, 0.0)
        speed = dict.fromkeys(bodies, 0.0)
        for step in range(round(seconds / DT)):
            mujoco.mj_step(model, data)
            for c in data.contact[: data.ncon]:
                if table in (c.geom1, c.geom2):
                    body = model.geom_bodyid[c.geom2 if c.geom1 == table else c.geom1]
                    depth[body] = max(depth[body], -c.dist)
            if step * DT >= after:
                mujoco.mj_subtreeVel(model, data)
                for b in bodies:
                    speed[b] = max(speed[b], float(np.linalg.norm(data.subtree_linvel[b])))
        for b in bodies:
            results.append((depth[b], data.xpos[b, 2] - TABLE, speed[b]))
    return results


def assert_settled(assets):
    failures = []
    for asset, (depth, height, speed) in zip(assets, settle(assets)):
        if depth > 0.002 or height < -0.002 or speed >= 0.001:
            failures.append(f"{asset.name}: penetration {depth * 1e3:.2f} mm, origin {height * 1e3:.2f} mm "
                            f"above the table, max COM speed after 1 s {speed * 1e3:.3f} mm/s")
    assert not failures, "\n".join(failures)


# --- names ---------------------------------------------------------------------------------------


def test_list_objects():
    names = list_objects("ycb")
    assert names == list(YCB) and len(names) == 21
    assert list_objects("procedural", n=3, seed=7) == ["procedural/7/0", "procedural/7/1", "procedural/7/2"]
    with pytest.raises(ValueError, match="give n"):
        list_objects("procedural")
    with pytest.raises(ValueError, match="unknown collection 'shapenet'"):
        list_objects("shapenet")


@pytest.mark.parametrize(("name", "suggestion"), [("ycb/003_cracker_bx", "ycb/003_cracker_box"),
                                                  ("cracker_box", "ycb/003_cracker_box"), ("mug", "ycb/025_mug")])
def test_unknown_name_suggests_close_matches(name, suggestion):
    with pytest.raises(ValueError, match=f"unknown object '{name}'.*'{suggestion}'"):
        load_object(name)


@pytest.mark.parametrize("name", ["procedural/x/1", "procedural/1", "procedural/-1/2", "procedural/1/2/3"])
def test_malformed_procedural_name(name):
    with pytest.raises(ValueError, match="malformed procedural object name"):
        load_object(name)


def test_load_object_keywords():
    mug = load_object("ycb/025_mug")
    assert load_object("ycb/025_mug") is mug  # cached
    slippery = load_object("ycb/025_mug", friction=0.3)
    assert slippery.friction == 0.3 and mug.friction == 0.8 and slippery.visual is mug.visual
    with pytest.raises(TypeError, match="accepts only friction"):
        load_object("ycb/025_mug", mass=1.0)


# --- YCB proxies ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(YCB))
def test_ycb_proxy_size_mass_frame(name):
    entry, asset = YCB[name], load_object(name)
    assert asset.name == name and asset.mass == entry.mass and asset.friction == 0.8
    targets = entry.target_extents
    for axis, target in enumerate(targets):
        if target is not None:
            assert asset.extents[axis] == pytest.approx(target, rel=0.10), f"axis {'xyz'[axis]}"
    if len(entry.bbox_mm) == 3:  # whatever the layout, the three sizes are the table's
        np.testing.assert_allclose(np.sort(asset.extents), np.sort(entry.bbox_mm) / 1000, rtol=0.10)
    if targets[0] is None:  # x is set by a handle standing out of the body
        assert asset.extents[0] > 1.2 * asset.extents[1]
    if targets[1] is None:  # y is set by the banana's bend
        assert asset.extents[1] > 1.2 * asset.extents[2]
    assert_object_frame(asset)


@pytest.mark.parametrize("name", list(YCB))
def test_ycb_collision(name):
    entry, asset = YCB[name], load_object(name)
    if name == "ycb/040_large_marker":  # the table's dgrasp_prim says box; its proxy shape, capsule
        assert [p.kind for p in asset.collision] == ["capsule"]
    elif entry.dgrasp_prim in ("box", "cylinder"):  # the reference code's primitive, exactly
        (prim,) = asset.collision
        assert isinstance(prim, CollisionPrimitive) and prim.kind == entry.dgrasp_prim
        half = asset.extents / 2
        np.testing.assert_allclose(prim.size, tuple(half) if prim.kind == "box" else (half[0], half[2]), rtol=1e-6)
    else:  # built shapes: several analytic convex pieces
        assert len(asset.collision) > 1
    recall, precision = coverage(asset)
    assert recall > 0.95 and precision > 0.95, (recall, precision)


def test_mug_has_a_cavity():
    mug = load_object("ycb/025_mug")
    height, radius = mug.height, mug.extents[1] / 2
    axis = np.array([mug.visual.bounds[0, 0] + radius, 0.0])  # the handle is on +x of the cup
    inside = np.array([[*axis, 0.5 * height], [*(axis + (0.02, 0.01)), 0.8 * height]])
    assert not mug.visual.contains(inside).any()
    assert not shapes.contains(mug.collision, inside).any()
    # straight down the axis from above the rim, the first surface hit is the floor, not a lid
    hits, _, _ = mug.visual.ray.intersects_location([[*axis, height + 0.05]], [[0, 0, -1]])
    assert hits[:, 2].max() == pytest.approx(0.075 * height, abs=1e-4)
    assert mug.metadata["volume"] < 0.35 * np.pi * radius**2 * height  # a shell, not a solid


def test_bowl_holds_a_small_sphere():
    """Ball A drops on the bowl's axis from 1 cm above its floor and comes to rest at the
    bottom; ball B drops off-centre from above the rim and stays inside (it rolls: MuJoCo's
    condim 4 has no rolling resistance)."""
    bowl = load_object("ycb/024_bowl")
    ball = assemble("ball", shapes.sphere(0.015), mass=0.02)  # COM 15 mm above its origin
    balls = [dataclasses.replace(ball, name=n) for n in ("ball_a", "ball_b")]
    bowls = [dataclasses.replace(bowl, name=n) for n in ("bowl_a", "bowl_b")]
    floor = 0.005
    poses = [((-0.2, 0, TABLE), (1, 0, 0, 0)), ((0.2, 0, TABLE), (1, 0, 0, 0)),
             ((-0.2, 0, TABLE + floor + 0.01), (1, 0, 0, 0)), ((0.22, 0.01, TABLE + bowl.height + 0.02), (1, 0, 0, 0))]
    scene = hand_object_scene(hands=(), objects=bowls + balls, object_poses=poses, table_height=TABLE)
    model, data = scene.model, scene.data
    pairs = [(scene.object_body_id(f"ball_{k}"), scene.object_body_id(f"bowl_{k}")) for k in "ab"]
    path = []
    for step in range(round(2.0 / DT)):
        mujoco.mj_step(model, data)
        if step * DT >= 1.0:
            path.append([data.xipos[b] - data.xpos[o] for b, o in pairs])
    path = np.array(path)  # (T, 2, 3) ball centre in its bowl's frame (bowls stay upright)
    assert np.all(path[:, :, 2] + 0.015 < bowl.height)  # wholly below the rim
    assert np.all(np.hypot(path[:, :, 0], path[:, :, 1]) < bowl.extents[0] / 2 - 0.015)
    np.testing.assert_allclose(path[-1, 0], (0, 0, floor + 0.015), atol=5e-4)  # on the floor, centred
    mujoco.mj_subtreeVel(model, data)
    assert np.linalg.norm(data.subtree_linvel[pairs[0][0]]) < 1e-3


def test_ycb_proxies_settle_on_the_table():
    assert_settled([load_object(n) for n in YCB])


# --- procedural ----------------------------------------------------------------------------------


def test_procedural_objects_settle_on_the_table():
    assert_settled(procedural_objects(50, seed=0))


def test_procedural_is_deterministic_however_requested():
    batch = procedural_objects(10, seed=3)
    assert batch[3] is load_object("procedural/3/3")
    procedural.procedural_object.cache_clear()
    alone = load_object("procedural/3/7")  # built first, alone, after the cache was emptied
    again = procedural_objects(10, seed=3)[7]
    for a, b in [(alone, batch[7]), (again, batch[7])]:
        assert a.name == b.name and a.mass == b.mass and a.metadata == b.metadata
        np.testing.assert_array_equal(a.visual.vertices, b.visual.vertices)
        np.testing.assert_array_equal(a.visual.faces, b.visual.faces)
        np.testing.assert_array_equal(a.inertia, b.inertia)
        assert len(a.collision) == len(b.collision)
        for p, q in zip(a.collision, b.collision):
            assert type(p) is type(q)
            if isinstance(p, ConvexPart):
                np.testing.assert_array_equal(p.vertices, q.vertices)
            else:
                assert p == q
    other = procedural_objects(1, seed=4)[0]
    assert other.metadata["material_density"] != batch[0].metadata["material_density"]


def test_procedural_2000_distinct_diverse_and_built_once_each():
    """Its time is a benchmark (benchmarks/object_loading.py); here: each object is built once."""
    procedural.procedural_object.cache_clear()
    objects = procedural_objects(2000, seed=11, progress=False)
    assert procedural.procedural_object.cache_info().misses == 2000
    assert procedural_objects(2000, seed=11, progress=False)[1999] is objects[1999]  # cached, not rebuilt
    assert procedural.procedural_object.cache_info().misses == 2000
    keys = {(o.metadata["family"], *np.round(o.extents, 5), round(o.mass, 6)) for o in objects}
    assert len(keys) == 2000
    assert {o.metadata["family"] for o in objects} == set(FAMILIES)
    largest = np.array([o.extents.max() for o in objects])
    assert largest.min() >= 0.03 and largest.max() <= 0.25
    masses = np.array([o.mass for o in objects])
    assert masses.min() > 0 and masses.max() <= procedural.MAX_MASS
    density = np.array([o.metadata["material_density"] for o in objects])
    assert density.min() >= 200 and density.max() <= 1500
    assert all(o.visual.is_watertight for o in objects)
    procedural.procedural_object.cache_clear()


def test_procedural_families_are_well_formed():
    for asset in procedural_objects(60, seed=5):
        assert_object_frame(asset)
        recall, precision = coverage(asset, n=4000)
        assert recall > 0.93 and precision > 0.93, (asset.name, asset.metadata["family"], recall, precision)


# --- MuJoCo body -----------------------------------------------------------------------------------


def test_add_object_builds_bodies_geoms_and_inertia():
    mug = load_object("ycb/025_mug")
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    add_object(spec, mug, "mug_a", pos=(0.3, 0, 0.1))
    add_object(spec, mug, "mug_b", pos=(-0.3, 0, 0.1), quat=(0, 0, 0, 1))
    shelf = spec.worldbody.add_body(name="shelf", pos=(0, 0.5, 0))
    add_object(spec, mug, "mug_fixed", free=False, parent=shelf)
    with pytest.raises(ValueError, match="free body must be a child of the world"):
        add_object(spec, mug, "mug_bad", parent=shelf)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)

    assert model.njnt == 2 and model.jnt_type.tolist() == [mujoco.mjtJoint.mjJNT_FREE] * 2
    for name in ("mug_a", "mug_b", "mug_fixed"):
        body = model.body(name)
        assert body.mass[0] == pytest.approx(mug.mass)
        np.testing.assert_allclose(np.sort(body.inertia), np.linalg.eigvalsh(mug.inertia), rtol=1e-6)
        np.testing.assert_allclose(data.xipos[body.id] - data.xpos[body.id],
                                   data.xmat[body.id].reshape(3, 3) @ mug.com, atol=1e-9)
        geoms = [model.geom(g) for g in range(model.ngeom) if model.geom_bodyid[g] == body.id]
        collision = [g for g in geoms if g.group[0] == 3]
        (visual,) = [g for g in geoms if g.group[0] == 2]
        assert len(collision) == len(mug.collision)
        assert all(g.contype[0] == 1 and g.conaffinity[0] == 1 and g.condim[0] == 4 for g in collision)
        assert all(g.friction[0] == mug.friction and g.priority[0] == 1 for g in collision)
        assert visual.contype[0] == 0 and visual.conaffinity[0] == 0
        assert model.mesh(f"{name}_visual").vertnum[0] == len(mug.visual.vertices)
    assert model.body("mug_fixed").parentid[0] == model.body("shelf").id
    # MuJoCo re-centres meshes on their own frame; the parts still land where the asset puts them
    for k, part in enumerate(mug.collision):
        if isinstance(part, ConvexPart):
            mesh = model.mesh(f"mug_a_part{k}")
            local = model.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
            geom = model.geom(f"mug_a_col{k}").id
            world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
            np.testing.assert_allclose(world.min(axis=0), part.vertices.min(axis=0) + (0.3, 0, 0.1), atol=1e-6)
            np.testing.assert_allclose(world.max(axis=0), part.vertices.max(axis=0) + (0.3, 0, 0.1), atol=1e-6)


def test_add_object_primitive_collision_matches_the_asset():
    box = load_object("ycb/003_cracker_box")
    spec = mujoco.MjSpec()
    add_object(spec, box, "box", pos=(0, 0, 0.2))
    model = spec.compile()
    geom = model.geom("box_col0")
    assert geom.type[0] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(geom.size, box.extents / 2)
    np.testing.assert_allclose(geom.pos, (0, 0, box.height / 2), atol=1e-12)
