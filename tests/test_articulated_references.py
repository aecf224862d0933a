"""Grasp and articulation references on an articulated object (hoi_gym.synthesis.articulated): the
part and kind they record, their frames, the hinge-turn test they passed, their files."""

import re
from collections import Counter

import mujoco
import numpy as np
import pytest

from hoi_gym import frames
from hoi_gym.grasps import load_reference_set, load_references, save_references
from hoi_gym.grasps.reference_sets import (AIMED_HOLD_SLIP, ARCTIC_ARTICULATION_OBJECTS, ARCTIC_OBJECTS, ARCTIC_TEST,
                                           ARCTIC_TRAIN, GRASP_AIMS)
from hoi_gym.hand import keypoints_fk
from hoi_gym.objects import load_articulated
from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, complete_references, generate_articulated
from hoi_gym.synthesis.articulated import ARTICULATE_ANGLE, part_pose, synthesis_scene, turn_test
from hoi_gym.synthesis.generator import hold_test

OBJECT = "arctic/ketchup"  # a bottle the hand wraps and a small flip lid: both kinds come within seconds
BASE = (np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]))  # the generator's canonical base pose
REPEAT = 1e-6  # [m, rad]: two references of an object this close in every hand coordinate are one found twice
# the bundled (side, object, kind) sets with fewer than ARCTIC_TRAIN + ARCTIC_TEST references: (train, test)
SHORT_SETS = {("right", "arctic/capsulemachine", "articulate"): (3, 2), ("right", "arctic/mixer", "articulate"): (3, 2),
              ("left", "arctic/microwave", "articulate"): (3, 1)}  # the repeat of one (two) removed


@pytest.fixture(scope="module")
def refs():
    asset = load_articulated(OBJECT)
    return asset, (generate_articulated(asset, "right", "grasp", n=1, seed=1)[0],
                   generate_articulated(asset, "right", "articulate", n=1, seed=1)[0])


def test_a_grasp_on_the_base_and_an_articulation_on_the_top_record_their_part(refs):
    asset, (grasp, articulate) = refs
    assert (grasp.part, grasp.kind, grasp.angle) == ("base", "grasp", 0.0)
    assert (articulate.part, articulate.kind, articulate.angle) == ("top", "articulate", ARTICULATE_ANGLE)
    for ref in refs[1]:
        assert ref.object_name == OBJECT and ref.side == "right" and ref.target_contacts[15]
        assert ref.quality["thumb_contact"] == 1 and ref.quality["n_contact_fingers"] >= 3
        assert ref.quality["penetration_mm"] <= 5.0 and ref.start_qpos is not None
        # the object pose is the part's, the keypoints the hand's in that part's frame
        pos, quat = part_pose(asset, ref.part, ref.angle, BASE)
        np.testing.assert_allclose(ref.object_pos, pos, atol=1e-12)
        np.testing.assert_allclose(ref.object_quat, quat, atol=1e-12)
        np.testing.assert_allclose(ref.keypoints, frames.to_local(keypoints_fk("right", ref.qpos), pos, quat),
                                   atol=1e-9)
    # the top's frame at 0.5 rad is the object frame turned about the hinge: its origin has moved
    assert np.linalg.norm(articulate.object_pos - BASE[0]) > 0.01


def test_the_articulation_reference_follows_a_hinge_turn(refs):
    asset, (_, articulate) = refs
    cfg = GeneratorConfig()
    assert cfg.turn == 0.3 and articulate.quality["turn_slip"] <= cfg.turn_slip
    hold = synthesis_scene(asset, "right", "articulate", "top", articulate.angle, cfg).hold
    pose = (articulate.object_pos, articulate.object_quat)
    slide, carrying, figures = turn_test(hold, "right", articulate.qpos, pose, cfg)
    assert slide == pytest.approx(articulate.quality["hold_slip_mm"] / 1000, rel=0.01) and carrying.any()  # replayed
    assert figures["turn_slip"] <= cfg.turn_slip  # the palm slid less than a quarter of its travel
    assert figures["turn_rad"] == pytest.approx(0.3, abs=0.1)  # the top turned with the hand
    hinge = hold.scene.parts[asset.name].hinge_qpos
    assert hold.scene.data.qpos[hinge] == pytest.approx(articulate.angle + figures["turn_rad"], abs=0.01)  # squeeze
    # the same wrist motion 5 cm back from the top (the palm faces -y) leaves the lid behind (it falls shut)
    away = articulate.qpos.copy()
    away[:3] += 0.05 * frames.rotation(articulate.wrist_quat).apply([0.0, 1.0, 0.0])
    _, _, figures = turn_test(hold, "right", away, pose, cfg)
    assert figures["turn_slip"] > 0.8 and figures["turn_rad"] < 0.0


def test_the_synthesis_scene_locks_the_hinge_and_the_grips_place_their_part():
    asset = load_articulated(OBJECT)
    cfg = GeneratorConfig()
    for kind, part, angle in [("grasp", "top", 0.3), ("articulate", "top", 0.5), ("grasp", "base", 0.0)]:
        ss = synthesis_scene(asset, "right", kind, part, angle, cfg)
        hinge = ss.scene.parts[asset.name].hinge
        np.testing.assert_array_equal(ss.scene.model.jnt_range[hinge], [angle, angle])
        m, d = ss.hold.scene.model, ss.hold.scene.data
        mujoco.mj_resetData(m, d)
        ss.hold.grip.place(d, ss.object_pos, ss.object_quat)
        pos, quat = ss.hold.grip.pose(m, d)
        np.testing.assert_allclose(pos, ss.object_pos, atol=1e-12)
        np.testing.assert_allclose(quat, ss.object_quat, atol=1e-12)


def test_an_aim_at_the_mixer_column_gives_a_base_grasp_that_holds_the_whole_mixer():
    asset, aim = load_articulated("arctic/mixer"), GRASP_AIMS["arctic/mixer"]
    cfg = GeneratorConfig(hold_slip=AIMED_HOLD_SLIP)
    with pytest.warns(ShortfallWarning) as caught:  # aimed at the base's box centre: no candidate holds
        assert generate_articulated(asset, "right", "grasp", n=1, seed=8, config=cfg) == []
    assert caught[0].message.placements == 2 * cfg.max_attempts
    [ref] = generate_articulated(asset, "right", "grasp", n=1, seed=8, config=cfg, aim=aim)
    assert (ref.part, ref.kind, ref.angle) == ("base", "grasp", 0.0)
    assert ref.quality["thumb_contact"] == 1 and ref.quality["hold_slip_mm"] <= 1000 * AIMED_HOLD_SLIP
    wrist = frames.to_local(ref.wrist_pos, ref.object_pos, ref.object_quat)
    assert wrist[0] < -0.048  # the hand is behind the column's front face (x = -48 mm), not over the foot
    # replayed: the base free, the hinge locked, the full mass hanging on the hand, with gravity
    hold = synthesis_scene(asset, "right", "grasp", "base", 0.0, cfg, np.asarray(aim)).hold
    index = hold.scene.parts[asset.name]
    assert index.free_qpos is not None
    assert hold.scene.model.body_mass[[index.base, index.top]].sum() == pytest.approx(asset.mass)
    slip, carrying = hold_test(hold, "right", ref.qpos, (ref.object_pos, ref.object_quat), cfg.hold_time)
    assert slip == pytest.approx(ref.quality["hold_slip_mm"] / 1000, rel=0.01) and carrying[13:].any()
    # the same hand 5 cm back from the column (the palm faces -y) holds nothing: the mixer falls
    away = ref.qpos.copy()
    away[:3] += 0.05 * frames.rotation(ref.wrist_quat).apply([0.0, 1.0, 0.0])
    assert hold_test(hold, "right", away, (ref.object_pos, ref.object_quat), cfg.hold_time)[0] > 0.2


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_bundled_set_holds_aimed_grasp_references_on_the_added_objects(side):
    for name in GRASP_AIMS:
        assert name in ARCTIC_OBJECTS
        for split, count in (("train", ARCTIC_TRAIN), ("test", ARCTIC_TEST)):
            grasps = [r for r in load_reference_set("arctic", side, split)
                      if r.object_name == name and r.kind == "grasp"]
            assert len(grasps) == count and all(r.part == "base" and r.side == side for r in grasps)
            assert all(r.quality["hold_slip_mm"] <= 1000 * AIMED_HOLD_SLIP for r in grasps)


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_bundled_set_holds_no_reference_twice_and_only_grasps_that_held_their_object(side):
    # a table-free call re-found its seed's on-table grasps (within 1.7e-13 here): one was kept per pair
    refs = [r for split in ("train", "test") for r in load_reference_set("arctic", side, split)]
    for name in {r.object_name for r in refs}:
        qpos = np.stack([r.qpos for r in refs if r.object_name == name])  # (k, 51), both kinds, both splits
        apart = np.abs(qpos[:, None] - qpos[None]).max(axis=-1) + np.eye(len(qpos))
        assert apart.min() > REPEAT, name
    grasps = [r for r in refs if r.kind == "grasp"]
    assert {r.object_name for r in grasps} == set(ARCTIC_OBJECTS)  # not the espresso machine's, which fell
    counts = Counter((r.object_name, r.kind, split) for split in ("train", "test")
                     for r in load_reference_set("arctic", side, split))
    for name, kind in {(r.object_name, r.kind) for r in refs}:
        expected = SHORT_SETS.get((side, name, kind), (ARCTIC_TRAIN, ARCTIC_TEST))
        assert (counts[name, kind, "train"], counts[name, kind, "test"]) == expected, (name, kind)
    assert len({(r.object_name, r.kind) for r in refs}) == len(ARCTIC_ARTICULATION_OBJECTS) + len(ARCTIC_OBJECTS)
    assert max(r.quality["hold_slip_mm"] for r in grasps) <= 1000 * AIMED_HOLD_SLIP  # the data: 33.4 mm


def test_references_on_parts_round_trip_through_a_file(refs, tmp_path):
    path = tmp_path / "ketchup.npz"
    save_references(path, list(refs[1]))
    loaded = load_references(path)
    assert [(r.part, r.kind, r.angle) for r in loaded] == [(r.part, r.kind, r.angle) for r in refs[1]]
    assert all(a.allclose(b, atol=0.0) for a, b in zip(loaded, refs[1]))
    with pytest.raises(ValueError, match="on the top of an articulated object"):
        complete_references([loaded[1]])  # the rigid generator's completion does not apply


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"kind": "lift"}, ValueError, "kind must be one of ('grasp', 'articulate')"),
    ({"kind": "articulate", "part": "base"}, ValueError, "articulation references are on the top"),
    ({"part": "lid"}, ValueError, "part must be one of ('base', 'top')"),
    ({"angle": 3.0}, ValueError, "angle"),
    ({"n": 0}, ValueError, "n must be >= 1"),
    ({"approach": np.zeros(3)}, ValueError, "approach must be a finite non-zero"),
    ({"aim": (0.0, 0.0)}, ValueError, "aim: expected shape (3,)"),
    ({"aim": (0.0, np.nan, 0.1)}, ValueError, "aim contains NaN or inf"),
    ({"aim": (0.0, 0.0, 0.5)}, ValueError, "aim [0.0, 0.0, 0.5] is outside the base's bounding box"),
    ({"kind": "articulate", "aim": (0.0, 0.0, 0.05)}, ValueError, "outside the top's bounding box"),
])
def test_bad_arguments_fail_before_any_work(kwargs, error, message):
    with pytest.raises(error, match=re.escape(message)):
        generate_articulated(OBJECT, **kwargs)
    with pytest.raises(TypeError, match="must be an ArticulatedAsset"):
        generate_articulated(3)
