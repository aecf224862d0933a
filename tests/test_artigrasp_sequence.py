"""ArtiGrasp sequences (hoi_gym.artigrasp_sequence): the phase logic on constructed inputs, a chained
sequence end to end, the 4D file, ArtiGraspParallelEnv.set_reference and ``hoi rollout artigrasp``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hoi_agents import rollout_artigrasp
from hoi_agents.cli import main
from hoi_gym import artigrasp_sequence as seq
from hoi_gym import frames
from hoi_gym.artigrasp_controllers import compose
from hoi_gym.artigrasp_evaluation import episode_pool
from hoi_gym.envs import artigrasp_v0
from hoi_gym.tasks import artigrasp as task

PHONE, MIXER = "arctic/phone", "arctic/mixer"
CFG = seq.SequenceConfig()


# ----------------------------------------------------------------------------- pure phase logic

def test_stability_counts_consecutive_steps_of_held_contacts_and_a_still_object():
    assert seq.grasp_stable([True, True], 0.01, 0.1, 0.05, 0.5)
    assert not seq.grasp_stable([True, False], 0.01, 0.1, 0.05, 0.5)  # every grasping hand must hold
    assert not seq.grasp_stable([True], 0.06, 0.1, 0.05, 0.5)  # the base still moving
    assert not seq.grasp_stable([True], 0.01, -0.6, 0.05, 0.5)  # the hinge still swinging
    assert not seq.grasp_stable([], 0.0, 0.0, 0.05, 0.5)
    count = 0
    for ok in (True, True, False, True, True, True):
        count = seq.count_held(count, ok)
    assert count == 3


def test_poses_goals_and_release_targets():
    level = np.array([1.0, 0.0, 0.0, 0.0])
    pos, quat = seq.placement(np.array([0.0, 0.0, 0.5]), level, (0.1, -0.2, np.pi / 2), lift=0.15)
    np.testing.assert_allclose(pos, [0.1, -0.2, 0.65])
    assert frames.geodesic_angle(quat, level) == pytest.approx(np.pi / 2)
    assert seq.pose_reached(pos + [0.02, 0, 0], quat, pos, quat, (0.05, 0.2))
    assert not seq.pose_reached(pos + [0.06, 0, 0], quat, pos, quat, (0.05, 0.2))
    assert not seq.pose_reached(pos, level, pos, quat, (0.05, 0.2))

    start = np.linspace(0.0, 1.0, 51)
    opened, away = np.zeros(45), start[:3] + [0.1, 0.0, 0.0]
    np.testing.assert_allclose(seq.release_targets(start, opened, away, 0, 20, 50), start)
    mid = seq.release_targets(start, opened, away, 10, 20, 50)
    np.testing.assert_allclose(mid[6:], start[6:] / 2)  # half open, the wrist not yet moving
    np.testing.assert_allclose(mid[:6], start[:6])
    done = seq.release_targets(start, opened, away, 70, 20, 50)
    np.testing.assert_allclose(done[:3], away)
    np.testing.assert_allclose(done[3:6], start[3:6])  # the rotation held
    np.testing.assert_allclose(done[6:], opened)

    wrist, centre = np.array([0.3, 0.0, 0.6]), np.array([0.0, 0.0, 0.6])
    pre, pre_quat = seq.pregrasp_pose(wrist, level, centre, 0.05)
    np.testing.assert_allclose(pre, [0.35, 0.0, 0.6])
    np.testing.assert_allclose(pre_quat, level)
    with pytest.raises(ValueError, match="object's centre"):
        seq.away_direction(centre, centre)


def test_interpolation_is_linear_in_position_and_slerps_the_rotation():
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    q1 = frames.quat_from_euler_xyz(np.array([0.0, 0.0, 1.2]))
    p0, p1 = np.zeros(3), np.array([0.2, -0.4, 0.1])
    pos, quat = seq.interpolate_pose(p0, q0, p1, q1, 0.25)
    np.testing.assert_allclose(pos, 0.25 * p1)
    assert frames.geodesic_angle(quat, q0) == pytest.approx(0.3)
    assert frames.geodesic_angle(quat, q1) == pytest.approx(0.9)
    end = seq.interpolate_pose(p0, q0, p1, q1, 1.7)  # clipped
    np.testing.assert_allclose(end[0], p1)
    assert frames.geodesic_angle(end[1], q1) < 1e-9


def test_config_and_plan_checks():
    with pytest.raises(ValueError, match="one cap per phase"):
        seq.SequenceConfig(max_steps=(10,)).validate()
    with pytest.raises(ValueError, match=r"max_steps\[release\] = 30 is shorter"):
        seq.SequenceConfig(max_steps=(300, 300, 300, 30, 160, 400)).validate()
    with pytest.raises(ValueError, match="back_off"):
        seq.SequenceConfig(back_off=0.0).validate()
    pool = episode_pool([PHONE])
    good = seq.ObjectPlan(PHONE, {"left_hand": 1}, ("right_hand", 0), 1.0)
    assert seq.check_plan(good, pool) is good
    bad = {
        "unknown object": seq.ObjectPlan(MIXER, {"left_hand": 0}, ("right_hand", 0), 1.0),
        "grasp reference of left_hand": seq.ObjectPlan(PHONE, {"left_hand": 5}, ("right_hand", 0), 1.0),
        "grasp agent": seq.ObjectPlan(PHONE, {"middle_hand": 0}, ("right_hand", 0), 1.0),
        "articulation reference of right_hand": seq.ObjectPlan(PHONE, {"left_hand": 0}, ("right_hand", 9), 1.0),
        "angle": seq.ObjectPlan(PHONE, {"left_hand": 0}, ("right_hand", 0), 3.0),
        "at least one agent": seq.ObjectPlan(PHONE, {}, ("right_hand", 0), 1.0),
    }
    for message, plan in bad.items():
        with pytest.raises(ValueError, match=message):
            seq.check_plan(plan, pool)
    with pytest.raises(ValueError, match="non-empty list"):
        seq.run_chain([])


# ----------------------------------------------------------------------------- end to end

@pytest.fixture(scope="module")
def chain():
    """The phone relocated by the left hand (its right hand then tries to open it), then the
    mixer grasped and articulated by the right hand; the object's centre of mass and the
    articulating hand's reference recorded at every step."""
    plans = [seq.ObjectPlan(PHONE, {"left_hand": 1}, ("right_hand", 1), 1.0),
             seq.ObjectPlan(MIXER, {"right_hand": 2}, ("right_hand", 1), 1.0)]
    env = artigrasp_v0.parallel_env(objects=(PHONE, MIXER), **seq.SEQUENCE_ENV)
    centres, goals = [], []

    def on_step(env, phase):
        scene = env.sim.scene
        centres.append(scene.data.subtree_com[scene.parts[env.cores["left_hand"].asset.name].base].copy())
        goals.append(env.cores["right_hand"].goal.grasp)

    rollout = seq.run_chain(plans, seq.default_policies("D-Grasp-adapted"), env=env, on_step=on_step)
    return plans, env, rollout, np.array(centres), goals


def _span(track, object_id, phase):
    steps = np.flatnonzero((track.object == object_id) & (track.phase == seq.PHASES.index(phase)))
    return steps[0] - 1, steps[-1]  # the step before the phase's first (its start state) and its last


def test_chain_runs_every_phase_in_order_with_one_clock(chain):
    plans, _, rollout, centres, _ = chain
    track = rollout.track
    assert not rollout.unstable and track.objects == [PHONE, MIXER]
    assert [(r.object, r.phase) for r in rollout.phases] == [(p.object, ph) for p in plans for ph in seq.PHASES]
    for i in (0, 1):  # each object: one record after its reset, then one per step of its phases
        assert np.sum(track.object == i) == 1 + sum(r.steps for r in rollout.phases if r.object == plans[i].object)
        assert np.all(np.diff(track.phase[track.object == i]) >= 0)
    np.testing.assert_allclose(np.diff(track.time), 0.01)
    assert len(centres) == len(track)
    reached = {(r.object, r.phase): r.reached for r in rollout.phases}
    assert reached[(PHONE, "place")] and reached[(PHONE, "release")] and reached[(PHONE, "approach")]
    assert reached[(MIXER, "grasp")] and reached[(MIXER, "articulate")]


def test_relocation_moves_the_phone_and_the_release_backs_off(chain):
    plans, _, rollout, centres, _ = chain
    track = rollout.track
    first, last = _span(track, 0, "place")
    goal = seq.placement(track.base_pos[0], track.base_quat[0], plans[0].move)
    assert seq.pose_reached(track.base_pos[last], track.base_quat[last], *goal, CFG.pose_tolerance)
    assert track.base_pos[last, 2] - track.base_pos[0, 2] < 0.05  # set down, not left in the air
    start, end = _span(track, 0, "release")
    before = np.linalg.norm(track.left[start, :3] - centres[start])
    after = np.linalg.norm(track.left[end, :3] - centres[end])
    assert after - before > CFG.back_off - 0.01
    np.testing.assert_allclose(track.left[end, 3:6], track.left[start, 3:6], atol=0.05)  # the rotation held


def test_the_approach_ends_at_the_articulation_references_pregrasp(chain):
    _, env, rollout, _, goals = chain
    track = rollout.track
    asset = env.pool.assets[PHONE]
    start, end = _span(track, 0, "approach")
    goal = goals[end]  # the articulation reference (right hand's) in the top's frame, carried by the top
    part = task.part_pose("top", track.base_pos[start], track.base_quat[start], asset.axis, asset.anchor,
                          track.angle[start])  # where it was when the approach was planned
    ref_pos, ref_quat = compose(*part, goal.wrist_pos, goal.wrist_quat)
    wrist = track.right[end]
    gap = np.linalg.norm(wrist[:3] - ref_pos)
    assert abs(gap - CFG.pregrasp_offset) < CFG.approach_tolerance[0] + 0.01  # at the offset, not on the grasp
    assert frames.geodesic_angle(frames.quat_from_euler_xyz(wrist[3:6]), ref_quat) < CFG.approach_tolerance[1]
    assert np.linalg.norm(track.right[start, :3] - ref_pos) > 3 * gap  # it came from afar


def test_the_articulation_turns_the_hinge_to_the_target(chain):
    plans, _, rollout, _, _ = chain
    track = rollout.track
    start, end = _span(track, 1, "articulate")
    target = plans[1].angle
    assert track.angle[end] > track.angle[start] + 0.5
    assert abs(track.angle[end] - target) < CFG.angle_tolerance
    assert rollout.finals[1]["final_angle"] == track.angle[-1]


# ----------------------------------------------------------------------------- the 4D file

def test_track_file_round_trip_and_format_checks(chain, tmp_path):
    track = chain[2].track
    path = tmp_path / "r.npz"
    seq.save_track(path, track)
    back = seq.load_track(path)
    n = len(track)
    assert back.objects == track.objects and len(back) == n
    for name, shape in (("left", (n, 51)), ("right", (n, 51)), ("base_pos", (n, 3)), ("base_quat", (n, 4)),
                        ("angle", (n,)), ("phase", (n,)), ("object", (n,)), ("time", (n,))):
        assert getattr(back, name).shape == shape
        np.testing.assert_array_equal(getattr(back, name), getattr(track, name))

    with pytest.raises(ValueError, match="not a hoi-gym/artigrasp-4d file"):
        seq.load_track(Path(seq.__file__).parent / "grasps" / "data" / "arctic_left.npz")
    text = tmp_path / "t.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a 4D sequence file"):
        seq.load_track(text)
    arrays = dict(np.load(path))
    for change, message in ((dict(left=arrays["left"][:, :50]), r"left must have shape"),
                            (dict(phase=arrays["phase"] + 6), "phase ids must lie in"),
                            (dict(time=arrays["time"][::-1].copy()), "time must increase"),
                            (dict(version=np.array(2)), "version"),
                            (dict(extra=np.zeros(1)), "entries")):
        bad = tmp_path / "bad.npz"
        np.savez(bad, **{**arrays, **change})
        with pytest.raises(ValueError, match=message):
            seq.load_track(bad)


# ----------------------------------------------------------------------------- env support

def test_set_reference_switches_a_hand_mid_episode_and_checks_its_inputs():
    env = artigrasp_v0.parallel_env(objects=(PHONE,), **seq.SEQUENCE_ENV)
    articulate = env.pool.references(PHONE, "right", "articulate")[0]
    with pytest.raises(RuntimeError, match="call reset"):
        env.set_reference("right_hand", articulate, "articulate", 1.0)
    env.reset(seed=0, options={"object": PHONE, "roles": {"left_hand": "hold_static", "right_hand": "grasp"},
                               "references": {"left_hand": 0, "right_hand": 0}})
    core = env.cores["right_hand"]
    core.start_motion((np.array([0.0, 0.0, 0.8]), np.array([1.0, 0.0, 0.0, 0.0])))
    palm = core._hand.palm_body
    assert env.sim.data.xfrc_applied[palm, 2] > 0
    for args, error in (((articulate, "articulate", 3.0), "angle"), ((articulate, "hold_static", 1.0), "role"),
                        ((env.pool.references(PHONE, "left", "grasp")[0], "grasp", 0.0), "the left hand"),
                        (("nope", "grasp", 0.0), "GraspReference")):
        with pytest.raises((ValueError, TypeError), match=error):
            env.set_reference("right_hand", *args)
    assert core.role is task.Role.MOTION  # nothing changed
    env.set_reference("right_hand", articulate, "articulate", 1.0)
    assert core.role is task.Role.ARTICULATE and core.reference is articulate and core.goal.angle == 1.0
    assert core.motion_goal is None and env.sim.data.xfrc_applied[palm, 2] == 0.0
    steps = core.steps
    obs, _, _, _, infos = env.step({a: np.zeros(51, np.float32) for a in seq.AGENTS})
    assert core.steps == steps + 1 and infos["right_hand"]["target_angle"] == 1.0
    np.testing.assert_array_equal(infos["right_hand"]["target_contacts"], articulate.target_contacts)
    env.close()


def test_set_reference_can_take_the_wrist_guidance_off_a_grasp():
    env = artigrasp_v0.parallel_env(objects=(PHONE,))  # wrist guidance on, as a trained hand's env
    grasp = env.pool.references(PHONE, "right", "grasp")[0]
    env.reset(seed=0, options={"object": PHONE, "roles": {"left_hand": "hold_static", "right_hand": "grasp"}})
    core = env.cores["right_hand"]
    env.set_reference("right_hand", grasp, "grasp")
    assert core.guided  # the env's
    with pytest.raises(TypeError, match="guided"):
        env.set_reference("right_hand", grasp, "grasp", guided="no")
    generation = core.generation
    env.set_reference("right_hand", grasp, "grasp", guided=False)
    assert not core.guided and core.generation > generation  # the hands' targets are stacked again
    q = core.hand_qpos()
    env.step({a: np.zeros(51, np.float32) for a in seq.AGENTS})  # zero residuals hold the wrist where it is
    assert np.linalg.norm(env.sim.data.ctrl[env.scene.hands["right"].actuators[:3]] - q[:3]) < 1e-9
    env.close()


# ----------------------------------------------------------------------------- CLI

def test_cli_writes_the_video_and_the_track(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(rollout_artigrasp, "VIDEO_EVERY", 20)  # fewer frames: software rendering is slow
    out = tmp_path / "ro"
    main(["rollout", "artigrasp", "--object", MIXER, "--size", "48", "36", "--out", str(out)])
    text = capsys.readouterr().out
    assert "articulate reached" in text and "angle 0.00 -> 1.00" in text and "rollout.gif" in text
    from PIL import Image

    with Image.open(out / "rollout.gif") as gif:
        assert gif.size == (48, 36) and gif.n_frames == -(-len(seq.load_track(out / "rollout.npz")) // 20)
    track = seq.load_track(out / "rollout.npz")
    assert track.objects == [MIXER] and abs(track.angle[-1] - 1.0) < CFG.angle_tolerance


def test_cli_checks_its_inputs_before_work(tmp_path):
    out = tmp_path / "ro"
    cases = ((["--object", "arctic/nope"], "unknown articulated object"),
             (["--references", "left0-right0"], "expected GRASP:ARTICULATE"),
             (["--references", "left0+left1:right0"], "a hand grasps once"),
             (["--references", "left7:right0"], "grasp reference of left_hand"),
             (["--angles", "3.5"], "angle"),
             (["--angles", "1.0", "1.0", "1.0"], "one value or one per object"),
             (["--size", "0", "10"], "--size"))
    for flags, message in cases:
        with pytest.raises(SystemExit, match=message):
            main(["rollout", "artigrasp", *flags, "--out", str(out)])
    assert not out.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit, match="is a file"):
        main(["rollout", "artigrasp", "--out", str(tmp_path / "file")])
