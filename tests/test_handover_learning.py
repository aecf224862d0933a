"""The handover agent learns: a short stage-1 TD3 + BC run lifts the benchmark's success on an easy s0
test scene (2, a cracker box the expert hands over) from 0 to a handover within 40 episodes.

Success is the benchmark's (``TD3BCTrainer.evaluate``: ``hoi_gym.handover_benchmark.run_episode``,
sequential, the human moving, the expert's grasp decision). The recipe is sized for a test, not SPEC's:
a small network (128 points, one-layer MLPs), lr 3e-3 on everything, an actor step per critic step,
λ = 1 (with SPEC's 0.9 the untrained critic's term kept the actor from the standoff in 50 episodes),
home starts only, and DAgger on every actor step (``dagger_before`` 30, p 1: the actor drifted off
near the standoff, where the expert's own episodes give few labels). Measured on a loaded 2-core
machine, seeds 0, 1, 2: a handover at iteration 40, 30, 40 (evaluation 0 at 10 and 20 for all
three; CHANGELOG)."""

from __future__ import annotations

import pytest

from hoi_agents.handover_config import HandoverTask, Stage1Params, TD3BCConfig, TD3Params
from hoi_agents.handover_sizes import NetSizes
from hoi_agents.td3bc import TD3BCTrainer

pytestmark = [pytest.mark.usefixtures("one_torch_thread"), pytest.mark.filterwarnings("ignore:No target network updater")]

SMALL_NET = NetSizes(points=128, sa1_centres=16, sa1_samples=8, sa1_widths=(32,), sa2_centres=8, sa2_samples=8,
                     sa2_widths=(32,), sa3_widths=(64,), fc_widths=(64,), actor_hidden=64, critic_hidden=64)
LEARN = TD3BCConfig(env=HandoverTask(subset="test", scenes=(2,)), net=SMALL_NET,
                    td3=TD3Params(lr=3e-3, encoder_lr=3e-3, policy_delay=1, bc_weight=1.0),
                    stage1=Stage1Params(random_start=0.0, dagger_before=30, dagger_p=1.0),
                    iterations=40, eval_every=10, checkpoint_every=40)
LATE = (30, 40)  # the evaluations that must see a handover (the success flips between evaluations near the
                 # standoff's tolerance: seed 1 hands over at 30, not at 40)


def learning_run(cfg: TD3BCConfig, run_dir) -> tuple[float, dict[int, float]]:
    """The untrained actor's success on the run's scenes, then {iteration: success} of the
    evaluations during training."""
    with TD3BCTrainer(cfg, run_dir) as trainer:
        before = trainer.evaluate()
        rows = trainer.train(progress=False)
    return before, {r["iteration"]: r["eval_success"] for r in rows if r["eval_success"] == r["eval_success"]}


@pytest.mark.slow
def test_stage1_lifts_the_benchmark_success_on_an_easy_scene(tmp_path):
    before, during = learning_run(LEARN, tmp_path / "run")
    assert before == 0.0, before
    assert sorted(during) == [10, 20, 30, 40]
    assert max(during[i] for i in LATE) == 1.0, during
