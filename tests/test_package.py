"""Packaging: hoi_gym stays torch-free, gymnasium-robotics' assets load, the pins' reasons hold."""

import os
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


def test_pettingzoo_is_pinned_and_imported_by_the_parallel_env_and_its_training_wrapper_only():
    # hoi-gym's PettingZoo env (hoi_gym/envs/artigrasp_v0.py) imports it; gymnasium-robotics also
    # declares and imports it (its MaMuJoCo envs load with `gym.register_envs(gymnasium_robotics)`)
    import re
    from importlib.metadata import requires
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    importers = sorted(p.relative_to(root).as_posix() for d in ("hoi_gym", "hoi_agents") for p in (root / d).rglob("*.py")
                       if re.search(r"^\s*(import|from) pettingzoo\b", p.read_text(), re.M))
    assert importers == ["hoi_agents/envs.py", "hoi_gym/envs/artigrasp_v0.py"]  # and the training env's info filter
    assert any(r.lower().startswith("pettingzoo") for r in requires("gymnasium-robotics"))
    assert "pettingzoo==1.28.0" in _pyproject()["project"]["dependencies"]
    code = "import sys, gymnasium as gym, gymnasium_robotics; gym.register_envs(gymnasium_robotics); assert 'pettingzoo' in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_import_leaves_the_gl_backend_to_the_user_and_rendering_says_what_to_set():
    """``import hoi_gym`` does not set MUJOCO_GL; without a display or a backend, rendering fails
    with an error that names MUJOCO_GL; the ``hoi`` application picks EGL itself."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    code = ("import os, hoi_gym; print(os.environ.get('MUJOCO_GL'));\n"
            "from hoi_gym.sim import SceneRenderer, hand_object_scene\n"
            "try:\n    SceneRenderer(hand_object_scene().model, 32, 24)\nexcept RuntimeError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    first, message = out.stdout.splitlines()[:2]
    assert first == "None" and "MUJOCO_GL=egl" in message
    app = subprocess.run([sys.executable, "-c", "import os, hoi_agents.cli; print(os.environ['MUJOCO_GL'])"],
                         env=env, capture_output=True, text=True, timeout=120)
    assert app.stdout.strip() == "egl"
