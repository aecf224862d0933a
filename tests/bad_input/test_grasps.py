"""Bad input to the grasp-reference API: perturb's noise levels, generate's object argument."""

import numpy as np
import pytest

from hoi_gym.grasps import load_reference_set, perturb
from hoi_gym.synthesis import GeneratorConfig, generate
from hoi_gym.grasps.perturb import MAX_NOISE
from hoi_gym.objects import load_object


@pytest.fixture(scope="module")
def ref():
    return load_reference_set("ycb", "right", "train")[0]


@pytest.mark.parametrize("noise", [
    1e6,  # was: a wrist 24.6 km from the label
    10.5, {"wrist_pos": 5.0}, {"finger": 50.0}, {"wrist_rot": 4.0},
])
def test_perturb_rejects_noise_beyond_the_physical_bounds(ref, noise):
    with pytest.raises(ValueError, match=r"exceed the physical bounds .* a scale may be at most 10"):
        perturb(ref, noise, seed=0)


@pytest.mark.parametrize("noise", [-1.0, np.inf, {"wrist_pos": np.nan}, {"finger": -0.1}])
def test_perturb_rejects_negative_or_non_finite_noise(ref, noise):
    with pytest.raises(ValueError, match="must be finite and >= 0"):
        perturb(ref, noise, seed=0)


def test_perturb_accepts_the_bounds_themselves(ref):
    out = perturb(ref, 10.0, seed=0)
    assert out.quality["noise_wrist_pos_m"] == pytest.approx(MAX_NOISE["wrist_pos"])
    assert perturb(ref, dict(MAX_NOISE), seed=0).quality["noise_finger_rad"] == np.pi


def test_perturb_needs_a_reference():
    with pytest.raises(TypeError, match="perturb: ref must be a GraspReference, got str"):
        perturb("ycb/025_mug", 1.0, seed=0)


def test_generate_accepts_an_object_name():
    cfg = GeneratorConfig(hold_time=0.0)  # no hold test: the object argument is what is tested
    by_name = generate("ycb/061_foam_brick", n=1, seed=5, config=cfg)[0]
    by_asset = generate(load_object("ycb/061_foam_brick"), n=1, seed=5, config=cfg)[0]
    assert by_name.object_name == "ycb/061_foam_brick"
    np.testing.assert_array_equal(by_name.qpos, by_asset.qpos)  # the same grasp (quality holds the time)


@pytest.mark.parametrize(("obj", "kwargs", "error", "match"), [
    (None, {}, TypeError, "generate: obj must be an ObjectAsset or an object name, got NoneType"),
    ("ycb/025_mugg", {}, ValueError, "unknown object 'ycb/025_mugg'"),
    ("ycb/025_mug", {"n": 1.5}, TypeError, "generate: n must be an integer"),  # was: 2 references
    ("ycb/025_mug", {"n": True}, TypeError, "generate: n must be an integer"),
    ("ycb/025_mug", {"n": 0}, ValueError, "n must be >= 1"),
])
def test_generate_rejects_bad_arguments(obj, kwargs, error, match):
    with pytest.raises(error, match=match):
        generate(obj, seed=0, **kwargs)
