"""The SynH2R-style grasp reference generator: quality, approach conditioning, determinism, unseen meshes,
short calls."""


import numpy as np
import pytest

from hoi_gym import frames
from hoi_gym.grasps import perturb
from hoi_gym.synthesis import GeneratorConfig, ShortfallWarning, generate
from hoi_gym.hand import keypoints_fk
from hoi_gym.objects import load_object
from hoi_gym.objects.unseen import unseen_objects
from hoi_gym.sim import hand_object_scene

OBJECTS = ["ycb/005_tomato_soup_can", "ycb/003_cracker_box", "ycb/025_mug", "ycb/006_mustard_bottle"]


def independent_check(obj, ref):
    """Rebuild the scene, set the reference pose and read MuJoCo's contact list directly.

    Returns the touching links (16,) bool, the deepest hand-object penetration [m] and the scene."""
    scene = hand_object_scene(hands=(ref.side,), objects=[obj], object_poses=[(ref.object_pos, ref.object_quat)],
                        fixed_objects=True)
    scene.set_hand_qpos(ref.side, ref.qpos)
    m, d = scene.model, scene.data
    body = scene.object_body_id(obj.name)
    link_of_body = {b: i for i, b in enumerate(scene.hands[ref.side].link_bodies)}
    touching, depth = np.zeros(16, bool), 0.0
    for c in d.contact[: d.ncon]:
        bodies = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        for mine, other in (bodies, bodies[::-1]):
            if mine in link_of_body and other == body:
                touching[link_of_body[mine]] = True
                depth = max(depth, -c.dist)
    return touching, depth, scene


@pytest.mark.parametrize("name", OBJECTS)
@pytest.mark.parametrize("side", ["right", "left"])
def test_references_are_human_like_grasps(name, side):
    obj = load_object(name)
    refs = generate(obj, side=side, n=2, seed=3)
    assert len(refs) == 2
    for ref in refs:
        assert ref.side == side and ref.object_name == obj.name
        touching, penetration, scene = independent_check(obj, ref)
        fingers = touching[1:].reshape(5, 3).any(axis=1)
        assert fingers[4], "thumb must touch"
        np.testing.assert_array_equal(touching[1:].reshape(5, 3).any(axis=1).sum(), ref.quality["n_contact_fingers"])
        assert fingers.sum() >= 3
        assert penetration <= 0.005 + 1e-4
        assert ref.quality["penetration_mm"] <= 5.0 and ref.quality["opposition"] >= 0.3
        assert ref.target_contacts[15]
        assert ref.quality["force_targets"] == 1.0 and ref.target_contacts.sum() >= 2  # links that carried force
        # keypoints are the hand's FK at the reference pose, in the object frame
        world = keypoints_fk(side, ref.qpos)
        np.testing.assert_allclose(ref.keypoints, frames.to_local(world, ref.object_pos, ref.object_quat), atol=1e-9)
        # the hand does not sit inside the table
        assert scene.keypoints(side)[:, 2].min() > 0.5 - 0.002


def test_approach_direction_is_respected():
    obj = load_object("ycb/005_tomato_soup_can")
    approach = np.array([0.0, -1.0, 0.2])
    approach /= np.linalg.norm(approach)
    for ref in generate(obj, approach=approach, n=3, seed=1):
        palm_normal = -frames.rotation(ref.wrist_quat).apply([0.0, 1.0, 0.0])  # palm faces -y
        assert palm_normal @ -approach > 0.9
        centre = ref.object_pos + [0, 0, obj.height / 2]
        to_hand = ref.wrist_pos - centre
        assert to_hand @ approach / np.linalg.norm(to_hand) > 0.5


def test_generation_is_deterministic_and_validates_input():
    obj = load_object("ycb/061_foam_brick")
    a = generate(obj, n=2, seed=5)
    b = generate(obj, n=2, seed=5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.qpos, y.qpos)
    with pytest.raises(ValueError, match="approach"):
        generate(obj, approach=np.zeros(3))
    with pytest.raises(ValueError, match="n must"):
        generate(obj, n=0)
    with pytest.warns(ShortfallWarning, match=r"0 of 1 references on 'ycb/061_foam_brick' \(right hand, on the "):
        assert generate(obj, n=1, config=GeneratorConfig(max_penetration_mm=-1.0, max_attempts=2)) == []


def test_perturbed_references_keep_their_label_but_move():
    obj = load_object("ycb/005_tomato_soup_can")
    ref = generate(obj, n=1, seed=2)[0]
    noisy = perturb(ref, {"finger": 0.1, "wrist_pos": 0.005, "wrist_rot": 0.05}, seed=0)
    assert not np.allclose(noisy.qpos, ref.qpos)
    np.testing.assert_array_equal(noisy.target_contacts, ref.target_contacts)
    np.testing.assert_allclose(noisy.keypoints, frames.to_local(keypoints_fk("right", noisy.qpos),
                                                                 ref.object_pos, ref.object_quat), atol=1e-9)
    free = perturb(ref.replace(quality={**ref.quality, "table": 0.0}), 1.0, seed=0)
    assert free.quality["table"] == 0.0 and "hold_slip_mm" not in free.quality  # the envs read "table"


def test_bundled_reference_sets_cover_every_proxy_and_hand():
    from hoi_gym.grasps import load_reference_set
    from hoi_gym.objects import list_objects

    for side in ("right", "left"):
        train = load_reference_set("ycb", side=side, split="train")
        test = load_reference_set("ycb", side=side, split="test")
        counts = {}
        for split, column in ((train, 0), (test, 1)):
            for ref in split:
                counts.setdefault(ref.object_name, [0, 0])[column] += 1
                assert ref.side == side
                assert ref.quality["thumb_contact"] == 1 and ref.quality["n_contact_fingers"] >= 3
                assert ref.quality["penetration_mm"] <= 5.0 and ref.quality["opposition"] >= 0.3
        # every proxy in both splits, 20 + 6 asked for: a set that ended short (the generator's note)
        # or lost references to the reselection keeps the test share
        assert set(counts) == set(list_objects("ycb"))
        for name, (n_train, n_test) in counts.items():
            total = n_train + n_test
            assert 4 <= total <= 26 and n_test == (6 if total == 26 else max(1, round(total * 6 / 26))), (name, n_train, n_test)
        assert not any(np.array_equal(a.qpos, b.qpos) for a in train[:20] for b in test[:6])
    # the recorded figures hold up when a sample is re-measured independently
    refs = load_reference_set("ycb", side="right", split="all")
    for ref in refs[::50]:
        touching, depth, _ = independent_check(load_object(ref.object_name), ref)
        fingers = touching[1:].reshape(5, 3).any(axis=1)
        assert fingers[4] and fingers.sum() >= 3 and depth <= 0.005 + 1e-4


def test_hold_test_is_recorded_and_drops_an_ungrasped_object():
    from hoi_gym.synthesis import generator

    obj = load_object("ycb/005_tomato_soup_can")
    cfg = GeneratorConfig()
    ref = generate(obj, n=1, seed=2, config=cfg)[0]
    assert np.isfinite(ref.quality["hold_slip_mm"]) and ref.quality["hold_slip_mm"] >= 0
    hold = generator._scene_for(obj, "right", cfg).hold
    away = ref.qpos.copy()
    away[:3] += 0.1 * frames.rotation(ref.wrist_quat).apply([0.0, 1.0, 0.0])  # 10 cm back (the palm faces -y)
    slip = generator.hold_test(hold, "right", away, (ref.object_pos, ref.object_quat), cfg.hold_time)[0]
    assert slip > 1.0  # free fall for 1 s: about 4.9 m
    with pytest.warns(ShortfallWarning, match="slipped more than -1000 mm in the hold test"):
        assert generate(obj, n=1, config=GeneratorConfig(hold_slip=-1.0, max_attempts=2)) == []


def test_a_candidate_whose_hold_test_blew_up_is_never_taken(monkeypatch):
    from hoi_gym.synthesis import generator

    monkeypatch.setattr(generator, "hold_test", lambda *args, **kwargs: (float("inf"), np.zeros(16, bool)))
    with pytest.warns(ShortfallWarning, match="the physics blew up") as caught:
        assert generate(load_object("ycb/005_tomato_soup_can"), n=1, config=GeneratorConfig(max_attempts=2)) == []
    assert caught[0].message.rejected["unstable"] >= 1


HOLD_MM = 1000.0 * GeneratorConfig().hold_select  # a reference holds if it slips at most this in the hold test


def test_candidates_closed_on_the_free_object_hold():
    """Without the hold selection (the first candidate that passes the contact checks), labels
    closed on the free object hold on most of these fixed (object, seed) pairs; labels closed on
    the fixed object held on about 1 in 10 (benchmarks/generator_hold.py)."""
    pairs = [("ycb/005_tomato_soup_can", 0), ("ycb/005_tomato_soup_can", 1), ("ycb/005_tomato_soup_can", 2),
             ("ycb/008_pudding_box", 0), ("ycb/008_pudding_box", 3), ("ycb/010_potted_meat_can", 1),
             ("ycb/004_sugar_box", 1), ("ycb/021_bleach_cleanser", 3)]
    cfg = GeneratorConfig(hold_candidates=1)
    slips = [generate(load_object(name), n=1, seed=seed, config=cfg)[0].quality["hold_slip_mm"] for name, seed in pairs]
    assert sum(s <= HOLD_MM for s in slips) >= 6, slips


def test_hold_selection_finds_holding_grasps():
    """The mustard bottle's first candidates slip out; the selection finds ones that hold, and
    re-running the hold test on the label gives the recorded figure."""
    from hoi_gym.synthesis import generator

    obj = load_object("ycb/006_mustard_bottle")
    refs = [generate(obj, n=1, seed=seed)[0] for seed in range(4)]
    slips = [ref.quality["hold_slip_mm"] for ref in refs]
    assert sum(s <= HOLD_MM for s in slips) >= 3, slips
    hold = generator._scene_for(obj, "right", GeneratorConfig()).hold
    best = refs[int(np.argmin(slips))]
    again = generator.hold_test(hold, "right", best.qpos, (best.object_pos, best.object_quat), 1.0)[0]
    assert 1000.0 * again == pytest.approx(best.quality["hold_slip_mm"], abs=1.0)


def test_relabel_keeps_the_hand_object_relative_pose():
    from hoi_gym.synthesis.generator import relabel

    rng = np.random.default_rng(0)
    q = np.concatenate([rng.normal(0, 0.1, 3) + [0, 0, 0.6], rng.uniform(-1, 1, 3), np.zeros(45)])
    a_pos, a_quat = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0])
    b_pos, b_quat = np.array([0.03, -0.02, 0.55]), frames.quat_of(frames.rotation(rng.normal(size=4)))
    moved = relabel(q, a_pos, a_quat, b_pos, b_quat)
    np.testing.assert_allclose(frames.to_local(keypoints_fk("right", moved), b_pos, b_quat),
                               frames.to_local(keypoints_fk("right", q), a_pos, a_quat), atol=1e-9)
    np.testing.assert_array_equal(moved[6:], q[6:])


def test_targets_are_the_links_that_carried_force_in_the_hold_test():
    from hoi_gym.synthesis import generator

    obj = load_object("ycb/005_tomato_soup_can")
    ref = generate(obj, n=1, seed=3)[0]
    ss = generator._scene_for(obj, "right", GeneratorConfig())
    carrying = np.zeros(16, bool)
    carrying[[0, 4]] = True
    out = generator._reference(ss, "right", obj.name, ref.qpos, dict(ref.quality), np.random.default_rng(0), carrying)
    np.testing.assert_array_equal(np.flatnonzero(out.target_contacts), [0, 4, 15])  # + thumb distal, always
    near = generator._reference(ss, "right", obj.name, ref.qpos, {}, np.random.default_rng(0), None)
    ss.scene.set_hand_qpos("right", ref.qpos)
    within = ss.link_distances(generator.TARGET_CONTACT_DISTANCE)[0] < generator.TARGET_CONTACT_DISTANCE
    within[15] = True
    np.testing.assert_array_equal(near.target_contacts, within)  # without a hold test: the distance rule


def test_the_pinch_brings_the_tips_together_where_the_power_closing_cannot():
    """Tips (wrist frame): the power grasp's closing keeps the thumb 4.5 cm or more from the index
    tip all the way; the pinch meets at PINCH_POINT from an opening that clears a 2 cm object."""
    from hoi_gym.grasps import synthesis_poses as sp

    tips = lambda fingers: keypoints_fk("right", np.concatenate([np.zeros(6), fingers]))[[16, 17, 20]]  # FF MF TH
    start, closed = sp.thumb_standoff(sp.preshape(thumb_flat=True), 1.2), sp.closed()
    gaps = [np.linalg.norm(np.subtract(*tips(start + t * (closed - start))[[0, 2]])) for t in np.linspace(0, 1, 21)]
    assert min(gaps) > 0.044
    assert np.linalg.norm(tips(sp.pinch()) - sp.PINCH_POINT, axis=1).max() < 0.005
    assert np.linalg.norm(tips(sp.pinch_open()) - sp.PINCH_POINT, axis=1).min() > 0.02


@pytest.mark.parametrize(("name", "table"), [("angle_bracket", True), ("hook", False), ("cube_1cm", False)])
def test_unseen_meshes_get_valid_references(name, table):
    """User meshes the generator was not tuned on (hoi_gym.objects.unseen, through from_mesh): a
    non-convex bracket on the table, a steel hook lying flat and a 1 cm cube (by pinches) without it."""
    obj = unseen_objects(names=[name])[0]
    refs = generate(obj, n=2, seed=0, config=GeneratorConfig(table=table))
    assert len(refs) == 2
    for ref in refs:
        touching, penetration, scene = independent_check(obj, ref)
        fingers = touching[1:].reshape(5, 3).any(axis=1)
        assert fingers[4] and fingers.sum() >= 3 and penetration <= 0.005 + 1e-4
        assert ref.quality["table"] == float(table) and ref.quality["hold_slip_mm"] <= HOLD_MM
        assert ref.quality.get("pinch", 0.0) == float(name == "cube_1cm")  # power grasps miss a 1 cm cube
        if table:
            assert scene.keypoints("right")[:, 2].min() > 0.5 - 0.002


def test_pinch_references_replay_their_hold_test_with_the_pinch():
    """complete_references and the hold selection close a pinch reference towards the pinch, as it
    was synthesized: the recorded slip is reproduced; closing towards the power grasp's closed pose
    instead drops the cube."""
    from hoi_gym.synthesis import generator

    obj = unseen_objects(names=["cube_1cm"])[0]
    cfg = GeneratorConfig(table=False)
    ref = generate(obj, n=1, seed=0, config=cfg)[0]
    hold, pose = generator._scene_for(obj, "right", cfg).hold, (ref.object_pos, ref.object_quat)
    again = generator.hold_test(hold, "right", ref.qpos, pose, cfg.hold_time, pinch=True)[0]
    assert 1000.0 * again == pytest.approx(ref.quality["hold_slip_mm"], abs=1.0)
    assert generator.hold_test(hold, "right", ref.qpos, pose, cfg.hold_time)[0] > 1.0  # free fall


def test_a_short_call_returns_what_it_found_and_warns_why():
    """No raise after the work: fewer references and a ShortfallWarning with the counts. Power
    grasps alone never touch a 1 cm cube with the thumb (it closes 4.5 cm in front of the
    fingertips); the pinch fallback finds one of two in one placement each."""
    cube = unseen_objects(names=["cube_1cm"])[0]
    power = GeneratorConfig(table=False, pinch=False, max_attempts=3)
    with pytest.warns(ShortfallWarning, match=r"0 of 2 references on 'mesh/cube_1cm' \(right hand, without the "
                                              r"table\): 6 placements tried .*the thumb does not touch") as caught:
        assert generate(cube, n=2, seed=0, config=power) == []
    warning = caught[0].message
    assert (warning.requested, warning.delivered, warning.placements) == (2, 0, 6)
    assert max(warning.rejected, key=warning.rejected.get) == "thumb"
    with pytest.warns(ShortfallWarning, match=r"1 of 2 references .*: 2 placements \+ 2 pinch placements") as caught:
        refs = generate(cube, n=2, seed=0, config=GeneratorConfig(table=False, max_attempts=1))
    assert len(refs) == caught[0].message.delivered == 1 and refs[0].quality["pinch"] == 1.0
