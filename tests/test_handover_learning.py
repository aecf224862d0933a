"""The handover agent learns: a short stage-1 TD3 + BC run by ``--preset small`` lifts the benchmark's
success on an easy s0 test scene (2, a cracker box the expert hands over) from 0 to a handover within
40 episodes.

Success is the benchmark's (``TD3BCTrainer.evaluate``: ``hoi_gym.handover_benchmark.run_episode``,
sequential, the human moving, the expert's grasp decision). The recipe (``small_recipe``) is sized for
a test, not SPEC's. Measured on a loaded 2-core machine, seeds 0, 1, 2: a handover at iteration 40,
30, 40 (evaluation 0 at 10 and 20 for all three; 105-139 s each; CHANGELOG)."""

from __future__ import annotations

import pytest

from hoi_agents import cli
from hoi_agents.handover_config import PRESETS, HandoverTask, TD3BCConfig
from hoi_agents.handover_sizes import SMALL_SIZES
from hoi_agents.td3bc import TD3BCTrainer

pytestmark = [pytest.mark.usefixtures("one_torch_thread"), pytest.mark.filterwarnings("ignore:No target network updater")]

LEARN = PRESETS["small"](TD3BCConfig(env=HandoverTask(subset="test", scenes=(2,)), iterations=40, eval_every=10,
                                     checkpoint_every=40))
LATE = (30, 40)  # the evaluations that must see a handover (the success flips between evaluations near the
                 # standoff's tolerance: seed 1 hands over at 30, not at 40)


def learning_run(cfg: TD3BCConfig, run_dir) -> tuple[float, dict[int, float]]:
    """The untrained actor's success on the run's scenes, then {iteration: success} of the
    evaluations during training."""
    with TD3BCTrainer(cfg, run_dir) as trainer:
        before = trainer.evaluate()
        rows = trainer.train(progress=False)
    return before, {r["iteration"]: r["eval_success"] for r in rows if r["eval_success"] == r["eval_success"]}


@pytest.mark.learning  # ~2 min: outside the default suite, `pytest -m learning`
def test_stage1_lifts_the_benchmark_success_on_an_easy_scene(tmp_path):
    before, during = learning_run(LEARN, tmp_path / "run")
    assert before == 0.0, before
    assert sorted(during) == [10, 20, 30, 40]
    assert max(during[i] for i in LATE) == 1.0, during


def test_preset_small_is_the_recipe_before_the_flags():
    cfg = cli.config_from_args(cli.parser("td3bc").parse_args(
        ["train", "handover", "--run-dir", "x", "--preset", "small", "--td3.lr", "1e-3"]))
    assert cfg.net == SMALL_SIZES and cfg.td3.lr == 1e-3 and cfg.td3.encoder_lr == 3e-3  # the flags win
    assert (cfg.td3.policy_delay, cfg.td3.bc_weight, cfg.stage1.random_start) == (1, 1.0, 0.0)
    assert (cfg.stage1.dagger_before, cfg.stage1.dagger_p) == (cfg.stage1.max_steps, 1.0)  # every actor step
    assert cfg.td3.tau == TD3BCConfig().td3.tau and cfg.stage1.explore_ratio == 0.5  # the rest: the defaults
