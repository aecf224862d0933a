"""GraspReference: validation, files, D-Grasp importer, noisy variants, bundled sets."""

from __future__ import annotations

import collections
import importlib.util
import pickle
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hoi_gym import frames
from hoi_gym.grasps import (
    GraspReference, append_references, load_dgrasp_labels, load_reference_set, load_references, perturb,
    save_references,
)
from hoi_gym.grasps import reference_sets
from hoi_gym.grasps.perturb import UNIT_NOISE
from hoi_gym.hand import joint_limits, keypoints_fk



def make_ref(side="right", object_name="ycb/025_mug", seed=0, **changes) -> GraspReference:
    """A label whose keypoints are the forward kinematics of its pose (fingers mid-range)."""
    rng = np.random.default_rng(seed)
    lower, upper = joint_limits(side)[6:].T
    qpos = np.concatenate([[0.1, -0.2, 0.3], [0.3, -0.4, 1.2], (lower + upper) / 2])
    qpos[:6] += rng.uniform(-0.1, 0.1, 6)
    object_pos = np.array([0.05, 0.0, 0.8]) + rng.uniform(-0.1, 0.1, 3)
    object_quat = frames.quat_of(Rotation.from_rotvec(rng.uniform(-1, 1, 3)))
    keypoints = frames.to_local(keypoints_fk(side, qpos), object_pos, object_quat)
    contacts = np.zeros(16, bool)
    contacts[[0, 3, 6, 15]] = True
    ref = GraspReference.from_qpos(side, object_name, qpos, object_pos, object_quat, keypoints, contacts,
                                   quality={"n_contact_fingers": 4.0, "penetration_mm": 1.5},
                                   start_qpos=qpos + 0.05)
    return ref.replace(**changes) if changes else ref


# --- construction --------------------------------------------------------------------------------

BAD_FIELDS = [
    ("side", "up", "side: expected one of ('right', 'left'), got 'up'"),
    ("object_name", "", "object_name: expected a non-empty string"),
    ("object_name", 3, "object_name: expected a non-empty string"),
    ("finger_pose", np.zeros(44), "finger_pose: expected shape (45,), got (44,)"),
    ("finger_pose", np.full(45, np.nan), "finger_pose contains NaN or inf"),
    ("wrist_pos", np.zeros(2), "wrist_pos: expected shape (3,), got (2,)"),
    ("wrist_pos", [0.0, np.inf, 0.0], "wrist_pos contains NaN or inf"),
    ("wrist_quat", [0.5, 0.0, 0.0, 0.0], "wrist_quat: expected a unit quaternion (wxyz), got norm 0.5"),
    ("wrist_quat", np.zeros(3), "wrist_quat: expected shape (4,), got (3,)"),
    ("object_pos", np.zeros((3, 1)), "object_pos: expected shape (3,), got (3, 1)"),
    ("object_quat", [1.0, 0.0, 0.0, 0.1], "object_quat: expected a unit quaternion"),
    ("object_quat", [np.nan, 0, 0, 1], "object_quat contains NaN or inf"),
    ("keypoints", np.zeros(63), "keypoints: expected shape (21, 3), got (63,)"),
    ("target_contacts", np.zeros(15, bool), "target_contacts: expected shape (16,), got (15,)"),
    ("target_contacts", np.full(16, 0.5), "target_contacts: expected booleans or 0/1 values"),
    ("target_contacts", np.array(["x"] * 16), "target_contacts: expected booleans or 0/1 values"),
    ("start_qpos", np.zeros(50), "start_qpos: expected shape (51,), got (50,)"),
    ("quality", {"a": "x"}, "quality: value of 'a' must be a number"),
    ("quality", {"a": np.nan}, "quality: value of 'a' must be finite"),
    ("quality", {1: 2.0}, "quality: keys must be strings"),
    ("quality", [1.0], "quality: expected a dict"),
    ("part", "lid", "part: expected None (a rigid object) or one of ('base', 'top'), got 'lid'"),
    ("kind", "lift", "kind: expected one of ('grasp', 'articulate'), got 'lift'"),
    ("kind", "articulate", "kind: 'articulate' references are on the top, got part None"),
    ("angle", 0.3, "angle: a rigid object's reference (part None) has angle 0"),
    ("angle", "0.3", "angle: expected a number [rad], got str"),
    ("angle", np.nan, "angle: expected a finite number"),
]


@pytest.mark.parametrize(("name", "value", "message"), BAD_FIELDS,
                         ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(BAD_FIELDS)])
def test_invalid_field_raises_naming_it(name, value, message):
    ref = make_ref()
    with pytest.raises(ValueError, match=re.escape(message)):
        ref.replace(**{name: value})
    fields = {f: getattr(ref, f) for f in ref.__dataclass_fields__}
    with pytest.raises(ValueError, match=re.escape(message)):
        GraspReference(**{**fields, name: value})


def test_non_numeric_field_raises_type_error_naming_it():
    with pytest.raises(TypeError, match=re.escape("finger_pose must be an array of numbers")):
        make_ref().replace(finger_pose=["a"] * 45)


def test_from_qpos_rejects_bad_qpos():
    ref = make_ref()
    with pytest.raises(ValueError, match=re.escape("qpos: expected shape (51,), got (45,)")):
        GraspReference.from_qpos("right", "x", np.zeros(45), ref.object_pos, ref.object_quat,
                                 ref.keypoints, ref.target_contacts)


def test_coercion_copies_and_normalisation():
    ref = make_ref()
    finger = list(range(45))
    quat = np.array([-1.0, 0.0, 0.0, 5e-4])  # norm within 1e-3 of 1, w < 0
    contacts = np.zeros(16, int)
    contacts[15] = 1
    new = ref.replace(finger_pose=finger, wrist_pos=[1, 2, 3], wrist_quat=quat, target_contacts=contacts)
    assert new.finger_pose.dtype == np.float64 and new.wrist_pos.dtype == np.float64
    np.testing.assert_array_equal(new.wrist_pos, [1.0, 2.0, 3.0])
    assert new.target_contacts.dtype == bool and new.target_contacts.tolist() == [False] * 15 + [True]
    assert new.wrist_quat[0] > 0 and np.isclose(np.linalg.norm(new.wrist_quat), 1.0, atol=1e-15)
    np.testing.assert_allclose(new.wrist_quat, -quat / np.linalg.norm(quat))
    contacts[0] = 1  # inputs are copied
    assert not new.target_contacts[0]
    assert make_ref(start_qpos=None).start_qpos is None
    assert ref.replace(quality={}).quality == {}


def test_allclose():
    ref = make_ref()
    assert ref.allclose(make_ref())
    assert not ref.allclose(make_ref(seed=1))
    assert not ref.allclose(ref.replace(side="left"))
    assert not ref.allclose(ref.replace(start_qpos=None))
    assert not ref.allclose(ref.replace(quality={"n_contact_fingers": 4.0}))
    assert not ref.allclose(ref.replace(target_contacts=np.ones(16, bool)))
    assert ref.allclose(ref.replace(wrist_pos=ref.wrist_pos + 1e-10))


# --- joint vector <-> wrist quaternion --------------------------------------------------------------

def _axis_quat(axis: int, angle: float) -> np.ndarray:
    q = np.zeros(4)
    q[0], q[1 + axis] = np.cos(angle / 2), np.sin(angle / 2)
    return q


def _hamilton(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


@pytest.mark.parametrize("euler", [(0.3, -0.4, 1.2), (-2.5, 1.2, 3.0), (0.0, 0.0, 0.0), (3.1, -1.5, -3.1)])
def test_qpos_round_trip_and_wrist_quaternion(euler):
    ref = make_ref()
    qpos = ref.qpos.copy()
    qpos[3:6] = euler
    new = GraspReference.from_qpos("right", "x", qpos, ref.object_pos, ref.object_quat, ref.keypoints,
                                   ref.target_contacts)
    # three nested hinges x, y, z: R = Rx(a) Ry(b) Rz(c), built independently by quaternion products
    expected = _hamilton(_hamilton(_axis_quat(0, euler[0]), _axis_quat(1, euler[1])), _axis_quat(2, euler[2]))
    expected *= np.sign(expected[0]) or 1.0
    np.testing.assert_allclose(new.wrist_quat, expected, atol=1e-12)
    scipy_quat = Rotation.from_euler("XYZ", euler).as_quat(scalar_first=True)
    np.testing.assert_allclose(new.wrist_quat, scipy_quat * np.sign(scipy_quat[0] or 1.0), atol=1e-12)
    rx, ry, rz = (Rotation.from_rotvec(np.eye(3)[i] * euler[i]).as_matrix() for i in range(3))
    np.testing.assert_allclose(frames.rotation(new.wrist_quat).as_matrix(), rx @ ry @ rz, atol=1e-12)
    np.testing.assert_allclose(new.qpos, qpos, atol=1e-9)
    np.testing.assert_array_equal(new.finger_pose, qpos[6:])
    np.testing.assert_array_equal(new.wrist_pos, qpos[:3])


def test_keypoints_world_is_forward_kinematics():
    ref = make_ref()
    np.testing.assert_allclose(ref.keypoints_world, keypoints_fk("right", ref.qpos), atol=1e-12)


# --- files ----------------------------------------------------------------------------------------

def test_save_load_one(tmp_path):
    ref = make_ref()
    ref.save(tmp_path / "one.npz")
    loaded = GraspReference.load(tmp_path / "one.npz")
    assert loaded.allclose(ref, atol=0.0)
    assert loaded.quality == ref.quality and isinstance(loaded.side, str)


def test_save_load_many_with_splits(tmp_path):
    refs = [make_ref(seed=0), make_ref("left", "ycb/011_banana", seed=1, start_qpos=None, quality={}),
            make_ref(seed=2)]
    path = tmp_path / "many.npz"
    save_references(path, refs, splits=["train", "test", "train"])
    for split, rows in [(None, [0, 1, 2]), ("all", [0, 1, 2]), ("train", [0, 2]), ("test", [1])]:
        loaded = load_references(path, split=split)
        assert len(loaded) == len(rows)
        assert all(a.allclose(refs[i], atol=0.0) for a, i in zip(loaded, rows))
    assert load_references(path, split="test")[0].start_qpos is None
    with pytest.raises(ValueError, match="holds 3 references; use load_references"):
        GraspReference.load(path)


def test_append_keeps_the_file_s_references_bit_for_bit(tmp_path):
    path = tmp_path / "set.npz"
    save_references(path, [make_ref(seed=0), make_ref("left", seed=1)], splits=["train", "test"])
    with np.load(path) as npz:  # a quaternion 2e-16 off unit length (one of arctic_left.npz): loading renormalizes it
        quats = npz["wrist_quat"].copy()
    quats[0] = [0.6249707561820779, 0.7328101013064651, 0.2667729079427682, -0.035115878576076516]
    _rewrite(path, wrist_quat=quats)
    with np.load(path) as npz:
        before = {k: npz[k] for k in npz.files}
    assert load_references(path)[0].wrist_quat.tobytes() != quats[0].tobytes()
    added = [make_ref(object_name="arctic/laptop", seed=2, part="base"), make_ref(seed=3)]
    append_references(path, added, splits=["test", "train"])
    with np.load(path) as npz:
        after = {k: npz[k] for k in npz.files}
    assert set(after) == set(before) and after["format_version"] == before["format_version"]
    for key in set(before) - {"format_version", "quality"}:
        assert after[key][:2].tobytes() == before[key].astype(after[key].dtype).tobytes(), key
    loaded = load_references(path)
    assert len(loaded) == 4 and all(a.allclose(b, atol=0.0) for a, b in zip(loaded[2:], added))
    assert [r.quality for r in loaded[:2]] == [make_ref(seed=0).quality, make_ref("left", seed=1).quality]
    assert list(after["split"]) == ["train", "test", "test", "train"] and loaded[2].part == "base"
    with pytest.raises(ValueError, match="records splits; give splits"):
        append_references(path, added)
    save_references(path, added)
    with pytest.raises(ValueError, match="has no splits; give none"):
        append_references(path, added, splits=["train", "test"])
    with pytest.raises(ValueError, match="append_references: no references"):
        append_references(path, [])
    with np.load(path) as npz:  # a file load_references would reject is not appended to
        _rewrite(path, keypoints=npz["keypoints"][:1])
    with pytest.raises(ValueError, match="keypoints"):
        append_references(path, added)


def test_articulated_fields_round_trip(tmp_path):
    refs = [make_ref(object_name="arctic/laptop", part="base"),
            make_ref("left", "arctic/laptop", seed=1, part="top", kind="articulate", angle=0.5),
            make_ref(seed=2)]
    path = tmp_path / "articulated.npz"
    save_references(path, refs)
    loaded = load_references(path)
    assert all(a.allclose(b, atol=0.0) for a, b in zip(loaded, refs))
    assert [(r.part, r.kind, r.angle) for r in loaded] == [("base", "grasp", 0.0), ("top", "articulate", 0.5),
                                                           (None, "grasp", 0.0)]
    assert not refs[1].allclose(refs[1].replace(angle=0.6)) and not refs[1].allclose(refs[1].replace(kind="grasp"))


def test_a_version_1_file_loads_as_rigid_object_references(tmp_path):
    path = tmp_path / "old.npz"
    ref = make_ref()
    ref.save(path)
    _rewrite(path, format_version=np.array(1), part=None, kind=None, angle=None)  # as hoi-gym wrote it before
    with np.load(path) as npz:
        assert "part" not in npz.files
    (old,) = load_references(path)
    assert (old.part, old.kind, old.angle) == (None, "grasp", 0.0) and old.allclose(ref, atol=0.0)


def test_save_refuses_bad_input(tmp_path):
    path = tmp_path / "x.npz"
    with pytest.raises(ValueError, match="no references to save"):
        save_references(path, [])
    with pytest.raises(TypeError, match="item 1 is a dict"):
        save_references(path, [make_ref(), {}])
    with pytest.raises(ValueError, match="2 splits for 1 references"):
        save_references(path, [make_ref()], splits=["train", "test"])
    with pytest.raises(ValueError, match=re.escape("unknown split ['val']")):
        save_references(path, [make_ref()], splits=["val"])
    assert not list(tmp_path.iterdir())


def test_atomic_save_keeps_old_file(tmp_path, monkeypatch):
    path = tmp_path / "refs.npz"
    old = make_ref(seed=0)
    old.save(path)

    def crash(file, **arrays):
        file.write(b"PK\x03\x04 half a zip")
        raise RuntimeError("disk full")

    monkeypatch.setattr(np, "savez_compressed", crash)
    with pytest.raises(RuntimeError, match="disk full"):
        save_references(path, [make_ref(seed=1)])
    assert [p.name for p in tmp_path.iterdir()] == ["refs.npz"]  # no temp file left behind
    monkeypatch.undo()
    assert GraspReference.load(path).allclose(old)


def _rewrite(path, **changes):
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays.update(changes)
    for key in [k for k, v in changes.items() if v is None]:
        del arrays[key]
    np.savez(path, **arrays)


def test_load_errors(tmp_path):
    path = tmp_path / "refs.npz"
    with pytest.raises(FileNotFoundError, match="refs.npz"):
        load_references(path)
    make_ref().save(path)
    with pytest.raises(ValueError, match=re.escape("split: expected one of ('all', 'train', 'test')")):
        load_references(path, split="val")
    with pytest.raises(ValueError, match="has no 'split' key"):
        load_references(path, split="train")

    for changes, message in [
        ({"format_version": np.array(3)}, "format_version 3 is not supported"),
        ({"format_version": np.array(0)}, "format_version 0 is not supported"),
        ({"format_version": np.array("1")}, "'format_version' is not an integer"),
        ({"format_version": None}, "missing key 'format_version'"),
        ({"keypoints": None}, "missing key 'keypoints'"),
        ({"part": None}, "missing key 'part'"),
        ({"angle": np.zeros(2)}, "key 'angle' has shape (2,), expected 1 rows"),
        ({"part": np.array(["lid"])}, "reference 0: part: expected None"),
        ({"keypoints": np.zeros((2, 21, 3))}, "key 'keypoints' has shape (2, 21, 3), expected 1 rows"),
        ({"keypoints": np.zeros((1, 20, 3))}, "reference 0: keypoints: expected shape (21, 3)"),
        ({"quality": np.array("{not json")}, "key 'quality' is not valid JSON"),
        ({"quality": np.array("[]")}, "key 'quality' must be a JSON list of 1 dicts"),
    ]:
        bad = tmp_path / "bad.npz"
        make_ref().save(bad)
        _rewrite(bad, **changes)
        with pytest.raises(ValueError, match=re.escape(message)) as info:
            load_references(bad)
        assert "bad.npz" in str(info.value)

    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"\x00not a zip file" * 10)
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    labels = write_pickle(tmp_path / "labels.pkl", {1: {}})
    for path in (garbage, single, labels):
        with pytest.raises(ValueError, match=f"{path.name}: not a grasp reference file"):
            load_references(path)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes((tmp_path / "refs.npz").read_bytes()[:300])
    with pytest.raises(ValueError, match="truncated.npz: not a readable grasp reference file"):
        load_references(truncated)


# --- D-Grasp labels -------------------------------------------------------------------------------

def dgrasp_block(refs: list[GraspReference]) -> dict[str, np.ndarray]:
    """The D-Grasp label arrays of some references (as the reference code stores them)."""
    return {
        "final_qpos": np.stack([r.qpos for r in refs]),
        "final_ee": np.stack([r.keypoints_world.reshape(63) for r in refs]),
        "final_ee_rel": np.stack([r.keypoints.reshape(63) for r in refs]),
        "final_obj_pos": np.stack([np.concatenate([r.object_pos, r.object_quat]) for r in refs]),
        "final_contacts": np.stack([r.target_contacts.astype(np.float64) for r in refs]),
        "qpos_reset": np.stack([r.start_qpos for r in refs]),
        "obj_w_stacked": np.full(len(refs), 0.1),
    }


def write_pickle(path, data, protocol=pickle.HIGHEST_PROTOCOL):
    with open(path, "wb") as f:
        pickle.dump(data, f, protocol=protocol)
    return path


@pytest.mark.parametrize("protocol", [2, 4, 5])
def test_dgrasp_import_maps_every_field(tmp_path, protocol):
    mugs = [make_ref(seed=i, quality={}) for i in range(3)]
    cans = [make_ref(object_name="ycb/002_master_chef_can", seed=10 + i, quality={}) for i in range(2)]
    mugs = [r.replace(object_name="ycb/025_mug") for r in mugs]
    path = write_pickle(tmp_path / "labels.pkl",
                        {np.int64(14): dgrasp_block(mugs), 1: dgrasp_block(cans)}, protocol)
    loaded = load_dgrasp_labels(path)
    assert len(loaded) == 5
    for got, want in zip(loaded, mugs + cans):
        assert got.allclose(want, atol=1e-9), (got, want)
        np.testing.assert_allclose(got.qpos, want.qpos, atol=1e-9)
    # explicit names, left side, (N, 21, 3) keypoints
    block = dgrasp_block(cans)
    block["final_ee_rel"] = block["final_ee_rel"].reshape(-1, 21, 3)
    path = write_pickle(tmp_path / "named.pkl", {"7": block})
    loaded = load_dgrasp_labels(path, object_names={7: "mine/can"}, side="left")
    assert [r.object_name for r in loaded] == ["mine/can"] * 2 and {r.side for r in loaded} == {"left"}
    np.testing.assert_allclose(loaded[1].keypoints, cans[1].keypoints)


def test_dgrasp_import_single_dict_and_no_reset(tmp_path):
    refs = [make_ref(seed=i, start_qpos=None, quality={}) for i in range(2)]
    block = dgrasp_block([make_ref(seed=i) for i in range(2)])
    del block["qpos_reset"]
    path = write_pickle(tmp_path / "single.pkl", block)
    with pytest.raises(ValueError, match="without an object id; pass object_name="):
        load_dgrasp_labels(path)
    loaded = load_dgrasp_labels(path, object_name="ycb/025_mug")
    assert all(a.allclose(b, atol=1e-9) for a, b in zip(loaded, refs))
    with pytest.raises(ValueError, match="keyed by object id"):
        load_dgrasp_labels(write_pickle(tmp_path / "keyed.pkl", {1: block}), object_name="x")


def test_dgrasp_import_errors(tmp_path):
    good = dgrasp_block([make_ref(seed=0), make_ref(seed=1)])

    def expect(data, message, **kwargs):
        path = write_pickle(tmp_path / "bad.pkl", data)
        with pytest.raises(ValueError, match=re.escape(message)) as info:
            load_dgrasp_labels(path, **kwargs)
        assert "bad.pkl" in str(info.value)

    expect([1, 2], "expected a dict at the top level, got list")
    expect({"mug": good}, "top-level key 'mug' is not an object id")
    expect({99: good}, "object id 99 has no name in object_names (known ids: [1, 2,")
    expect({1: [1]}, "object 1: expected a dict of label arrays")
    expect({1: {k: v for k, v in good.items() if k != "final_contacts"}},
           "object 1: missing keys ['final_contacts']")
    expect({1: {**good, "final_qpos": good["final_qpos"][:, :50]}},
           "object 1: 'final_qpos' expected shape (N, 51), got (2, 50)")
    expect({1: {**good, "final_obj_pos": good["final_obj_pos"][:1]}},
           "object 1: 'final_obj_pos' has 1 rows, 'final_qpos' has 2")
    expect({1: {**good, "qpos_reset": np.zeros((2, 3))}}, "object 1: 'qpos_reset' expected shape (N, 51)")
    expect({1: {**good, "final_ee_rel": [["a"] * 63] * 2}}, "object 1: 'final_ee_rel' is not a numeric array")
    bad_quat = good["final_obj_pos"].copy()
    bad_quat[1, 3:] = [2.0, 0.0, 0.0, 0.0]
    expect({1: {**good, "final_obj_pos": bad_quat}},
           "object 1 row 1: object_quat: expected a unit quaternion")
    expect({1: good}, "side: expected one of", side="middle")
    expect({1: {**good, "evil": collections.Counter()}}, "refusing to unpickle collections.Counter")

    with pytest.raises(FileNotFoundError, match="missing.pkl"):
        load_dgrasp_labels(tmp_path / "missing.pkl")


def test_dgrasp_joblib_file_without_joblib(tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "joblib" else real(name, *a))
    # the start of a joblib.dump stream: a joblib NumpyArrayWrapper where an array would be
    path = tmp_path / "joblib.pkl"
    path.write_bytes(b"\x80\x02}q\x00K\x01cjoblib.numpy_pickle\nNumpyArrayWrapper\nq\x01)\x81q\x02.")
    with pytest.raises(ImportError, match="joblib.pkl: was written by joblib.dump.*pip install joblib"):
        load_dgrasp_labels(path)
    compressed = tmp_path / "compressed.pkl"
    compressed.write_bytes(b"\x78\x9c" + bytes(range(40)))  # zlib header, as joblib's compress=True
    with pytest.raises(ValueError, match="compressed.pkl: a compressed file .*pip install joblib"):
        load_dgrasp_labels(compressed)
    garbage = tmp_path / "garbage.pkl"
    garbage.write_bytes(b"not a pickle at all")
    with pytest.raises(ValueError, match="garbage.pkl: not a readable D-Grasp label file"):
        load_dgrasp_labels(garbage)


def test_dgrasp_joblib_file_with_joblib(tmp_path):
    import joblib

    refs = [make_ref(seed=i, quality={}) for i in range(2)]
    joblib.dump({14: dgrasp_block(refs)}, tmp_path / "labels.pkl")
    loaded = load_dgrasp_labels(tmp_path / "labels.pkl")
    assert all(a.allclose(b, atol=1e-9) for a, b in zip(loaded, refs))


# --- perturb --------------------------------------------------------------------------------------

def test_perturb_is_deterministic():
    ref = make_ref()
    a, b = perturb(ref, 1.0, seed=3), perturb(ref, 1.0, seed=3)
    assert a.allclose(b, atol=0.0)
    assert not a.allclose(perturb(ref, 1.0, seed=4))
    assert a.allclose(perturb(ref, 1.0, np.random.default_rng(3)), atol=0.0)
    scaled = {key: 2.0 * unit for key, unit in UNIT_NOISE.items()}
    assert perturb(ref, 2.0, seed=5).allclose(perturb(ref, scaled, seed=5), atol=0.0)


def test_perturb_zero_noise_keeps_pose_and_recomputes_keypoints():
    ref = make_ref()
    out = perturb(ref, 0.0, seed=0)
    np.testing.assert_array_equal(out.finger_pose, ref.finger_pose)
    np.testing.assert_array_equal(out.wrist_pos, ref.wrist_pos)
    np.testing.assert_allclose(out.wrist_quat, ref.wrist_quat, atol=1e-12)
    fk = frames.to_local(keypoints_fk("right", ref.qpos), ref.object_pos, ref.object_quat)
    np.testing.assert_allclose(out.keypoints, fk, atol=1e-12)
    # keypoints are recomputed, not copied: a label with inconsistent keypoints gets FK ones
    shifted = ref.replace(keypoints=ref.keypoints + 0.01)
    np.testing.assert_allclose(perturb(shifted, 0.0, seed=0).keypoints, fk, atol=1e-12)


def test_perturb_keeps_object_contacts_start_and_reports_noise():
    ref = make_ref()
    out = perturb(ref, {"finger": 0.2, "wrist_rot": 0.05}, seed=1)
    np.testing.assert_array_equal(out.wrist_pos, ref.wrist_pos)  # no wrist_pos key: no noise
    for name in ("object_pos", "object_quat", "target_contacts", "start_qpos"):
        np.testing.assert_array_equal(getattr(out, name), getattr(ref, name))
    assert (out.side, out.object_name) == (ref.side, ref.object_name)
    assert out.quality == {"noise_finger_rad": 0.2, "noise_wrist_pos_m": 0.0, "noise_wrist_rot_rad": 0.05}
    fk = frames.to_local(keypoints_fk("right", out.qpos), ref.object_pos, ref.object_quat)
    np.testing.assert_allclose(out.keypoints, fk, atol=1e-12)


def test_perturb_noise_statistics():
    ref = make_ref()
    sigma = {"finger": 0.04, "wrist_pos": 0.01, "wrist_rot": 0.05}
    outs = [perturb(ref, sigma, seed=s) for s in range(300)]
    finger = np.array([o.finger_pose - ref.finger_pose for o in outs])
    pos = np.array([o.wrist_pos - ref.wrist_pos for o in outs])
    angle = np.array([frames.geodesic_angle(o.wrist_quat, ref.wrist_quat) for o in outs])
    # fingers start mid-range (>= 0.25 rad = 6 sigma from a limit), so clipping is negligible
    assert abs(finger.std() - 0.04) < 0.004 and abs(finger.mean()) < 0.002
    assert abs(pos.std() - 0.01) < 0.001 and abs(pos.mean()) < 0.001
    # |rotation vector|^2 of N(0, s^2 I_3) has mean 3 s^2
    assert abs(np.mean(angle**2) / (3 * 0.05**2) - 1.0) < 0.15


def test_perturb_clips_to_joint_limits():
    lower, upper = joint_limits("right")[6:].T
    at_limit = make_ref(finger_pose=upper.copy())
    out = perturb(at_limit, {"finger": 1.0}, seed=0)
    assert np.all(out.finger_pose <= upper) and np.all(out.finger_pose >= lower)
    beyond = upper + 0.3
    out = perturb(make_ref(finger_pose=beyond), {"finger": 1.0}, seed=0)
    assert np.all(out.finger_pose <= beyond) and np.all(out.finger_pose >= lower)


@pytest.mark.parametrize(("noise", "message"), [
    (-1.0, "must be finite and >= 0"), ({"finger": -0.1}, "must be finite and >= 0"),
    (np.nan, "must be finite and >= 0"), ({"fingers": 0.1}, "noise: unknown keys ['fingers']"),
])
def test_perturb_rejects_bad_noise(noise, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        perturb(make_ref(), noise, seed=0)


# --- bundled reference sets -----------------------------------------------------------------------

def test_load_reference_set_argument_errors():
    message = "unknown reference collection 'shapenet'; valid: ('ycb', 'arctic')"
    with pytest.raises(ValueError, match=re.escape(message)):
        load_reference_set("shapenet")
    with pytest.raises(ValueError, match=re.escape("unknown side 'both'; valid: ('right', 'left')")):
        load_reference_set("ycb", "both")
    with pytest.raises(ValueError, match=re.escape("unknown split 'val'; valid: ('train', 'test', 'all')")):
        load_reference_set("ycb", "right", "val")


def test_load_reference_set_missing_file_says_how_to_regenerate(tmp_path, monkeypatch):
    monkeypatch.setattr(reference_sets, "_data_dir", lambda: tmp_path)
    with pytest.raises(FileNotFoundError, match="ycb_left.npz.*scripts/generate_reference_set.py"):
        load_reference_set("ycb", "left")
    with pytest.raises(FileNotFoundError, match="arctic_right.npz.*generate_articulated_references.py --bundled"):
        load_reference_set("arctic", "right", "all")


def test_load_reference_set_reads_splits(tmp_path, monkeypatch):
    refs = [make_ref(seed=i) for i in range(4)]
    save_references(tmp_path / "ycb_right.npz", refs, splits=["train", "train", "test", "train"])
    monkeypatch.setattr(reference_sets, "_data_dir", lambda: tmp_path)
    train = load_reference_set()
    assert len(train) == 3 and train[2].allclose(refs[3])
    assert load_reference_set(split="test")[0].allclose(refs[2])
    assert len(load_reference_set(split="all")) == 4
    save_references(tmp_path / "arctic_right.npz", refs)  # no splits: 'all' only
    assert len(load_reference_set("arctic", split="all")) == 4
    with pytest.raises(ValueError, match="no 'split' key"):
        load_reference_set("arctic", "right", "train")



# --- correction (Label+IK) ------------------------------------------------------------------------

def test_correction_puts_target_links_back_on_the_surface():
    from hoi_gym import frames
    from hoi_gym.grasps import load_reference_set
    from hoi_gym.synthesis.correction import correct_reference
    from hoi_gym.hand import keypoints_fk
    from hoi_gym.objects import load_object

    ref = load_reference_set("ycb", "right", "test")[0]
    obj = load_object(ref.object_name)
    noisy = perturb(ref, {"finger": 0.08}, seed=0)
    fixed = correct_reference(noisy, obj)
    assert fixed.quality["ik_gap_after_mm"] < 0.5 * fixed.quality["ik_gap_before_mm"]
    np.testing.assert_array_equal(fixed.wrist_pos, noisy.wrist_pos)  # the wrist stays
    np.testing.assert_allclose(fixed.keypoints, frames.to_local(keypoints_fk("right", fixed.qpos),
                                                                 ref.object_pos, ref.object_quat), atol=1e-9)
