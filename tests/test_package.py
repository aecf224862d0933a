"""Packaging: hoi_gym stays torch-free, gymnasium-robotics' assets load, the pins' reasons hold."""

import subprocess
import sys

import numpy as np
import pytest


def test_hoi_gym_does_not_import_torch():
    code = ("import sys, hoi_gym, hoi_gym.hand, hoi_gym.objects, hoi_gym.grasps, hoi_gym.robot, hoi_gym.sim, "
            "hoi_gym.sim.pointcloud, hoi_gym.envs, hoi_gym.evaluation; "
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("asset, bodies", [("hand/manipulate_block.xml", "robot0:ffproximal"),
                                           ("kitchen_franka/kitchen_assets/kitchen_env_model.xml", "panda0_link7")])
def test_gymnasium_robotics_assets_load_and_step(asset, bodies):
    """What hoi-gym uses gymnasium-robotics for: its MJCF assets (the Shadow hand of the throughput
    comparison, the Panda of the handover scene) compile and step with the pinned mujoco. Its own
    MuJoCo envs need mujoco < 3.12 (README)."""
    from pathlib import Path

    import gymnasium_robotics
    import mujoco

    path = Path(gymnasium_robotics.__file__).parent / "envs" / "assets" / asset
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 20)
    assert model.body(bodies).id > 0 and np.all(np.isfinite(data.qpos))


def _pyproject() -> dict:
    import tomllib
    from pathlib import Path

    return tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())


def test_license_is_an_spdx_string_with_a_setuptools_that_reads_it():
    # a TOML table (license = {text = ...}) is deprecated in setuptools >= 77, which reads the string
    meta = _pyproject()
    assert meta["project"]["license"] == "MIT"
    assert "setuptools>=77" in meta["build-system"]["requires"]


def test_pettingzoo_is_pinned_because_gymnasium_robotics_requires_and_imports_it():
    # hoi-gym itself never imports pettingzoo; gymnasium-robotics declares and imports it (its
    # MaMuJoCo envs load with `gym.register_envs(gymnasium_robotics)`), so the pin stays
    import re
    from importlib.metadata import requires
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    ours = "\n".join(p.read_text() for d in ("hoi_gym", "hoi_agents") for p in (root / d).rglob("*.py"))
    assert not re.search(r"^\s*(import|from) pettingzoo\b", ours, re.M)
    assert any(r.lower().startswith("pettingzoo") for r in requires("gymnasium-robotics"))
    assert "pettingzoo==1.28.0" in _pyproject()["project"]["dependencies"]
    code = "import sys, gymnasium as gym, gymnasium_robotics; gym.register_envs(gymnasium_robotics); assert 'pettingzoo' in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
