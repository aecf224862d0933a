"""The handover agent's behaviour-cloning warm start (hoi_agents.handover_bc, handover_bc_data): the
dataset's chunks (expert episodes, labelled, the same in 1 or 2 workers, a rerun extending them),
pretraining lowering L_BC, exact resume, a DAgger round, the checkpoint starting a TD3 + BC run
(stage 1 and 2) and loading as an eval policy, the CLI and its refusals."""

from __future__ import annotations

import csv
import dataclasses
import math
import re
import shutil

import pytest
import torch
from test_agents_td3bc import TINY, TINY_FLAGS, TINY_NET

from hoi_agents import cli, handover_bc_data
from hoi_agents.handover_bc import BCTrainer
from hoi_agents.handover_config import (
    BCConfig,
    BCDataParams,
    HandoverTask,
    Stage1Params,
)
from hoi_agents.handover_policy import load_actor_policy
from hoi_agents.td3bc import TD3BCTrainer
from hoi_agents.td3bc_loss import EXPERT_MASK, GOAL_MASK

pytestmark = [pytest.mark.usefixtures("one_torch_thread"), pytest.mark.filterwarnings("ignore:No target network")]

# one s0 test scene the expert hands over, 6-step episodes, 4 expert episodes in 2 chunks (the first held out)
TINY_BC = BCConfig(env=HandoverTask(subset="test", scenes=(2,)), net=TINY_NET, stage1=Stage1Params(max_steps=6),
                   data=BCDataParams(episodes=4, chunk_episodes=2, val_chunks=1, dagger_episodes=1), batch_size=8,
                   lr=3e-3, encoder_lr=3e-3, iterations=3)
BC_FLAGS = [*TINY_FLAGS[:4], *TINY_FLAGS[8:-1]]  # TINY's env, episode, net and checkpoint flags (not --td3.*, --quiet)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """TINY_BC's expert chunks, collected once."""
    folder = tmp_path_factory.mktemp("bc") / "data"
    assert len(handover_bc_data.collect_round(TINY_BC, folder, 0, progress=False)) == 2
    return folder


def _with_data(data, run):
    shutil.copytree(data, run / "data")
    return run


def test_chunks_hold_labelled_expert_episodes_the_same_in_two_workers_and_a_rerun_extends(data, tmp_path):
    chunks = handover_bc_data.load_round(TINY_BC, data, 0)
    assert [len(c["episodes"]) for c in chunks] == [2, 2] and all(c["points"] == TINY_NET.points for c in chunks)
    for k, chunk in enumerate(chunks):
        frames = chunk["frames"]
        assert frames["points"].shape[1:] == (TINY_NET.points, 5)
        # expert episodes: every step with a plan labelled (an episode without one: a single unlabelled step)
        assert torch.equal(frames[EXPERT_MASK], frames[GOAL_MASK]) and frames[EXPERT_MASK].any()
        assert set(frames["episode"].tolist()) == {2 * k, 2 * k + 1}
        assert not any(e["rl"] for e in chunk["episodes"])
        assert sum(e["steps"] for e in chunk["episodes"]) == len(frames["episode"])
    assert len(handover_bc_data.frames_of(chunks)) == sum(int(c["frames"][EXPERT_MASK].sum()) for c in chunks)
    one, single = tmp_path / "one", dataclasses.replace(TINY_BC.data, episodes=1, chunk_episodes=1, val_chunks=0)
    assert handover_bc_data.collect_round(dataclasses.replace(TINY_BC, data=single), one, 0,
                                          progress=False) == [one / "expert-00-00000.pt"]
    kept = (one / "expert-00-00000.pt").stat().st_mtime_ns
    more = dataclasses.replace(TINY_BC, data=dataclasses.replace(single, episodes=3, workers=2))
    assert handover_bc_data.collect_round(more, one, 0, progress=False) == [one / "expert-00-00001.pt",
                                                                            one / "expert-00-00002.pt"]  # extended
    assert (one / "expert-00-00000.pt").stat().st_mtime_ns == kept  # the first chunk kept
    assert handover_bc_data.collect_round(more, one, 0, progress=False) == []  # nothing missing: nothing made
    # episode i is drawn from (seed, 0, i) in whichever chunk and worker: the same frames as the fixture's
    first_three = sum(e["steps"] for e in [e for c in chunks for e in c["episodes"]][:3])
    assert (handover_bc_data.frames_of(handover_bc_data.load_round(more, one, 0)) ==
            handover_bc_data.frames_of(chunks)[:first_three]).all()
    with pytest.raises(ValueError, match="holds 1 episodes of 64-point clouds, the run asks 1 of 32"):
        handover_bc_data.load_round(dataclasses.replace(more, net=dataclasses.replace(TINY_NET, points=32)), one, 0)


def test_pretraining_lowers_the_bc_loss_and_resumes_exactly(data, tmp_path):
    cfg = dataclasses.replace(TINY_BC, iterations=100, checkpoint_every=50, batch_size=4)
    with BCTrainer(cfg, _with_data(data, tmp_path / "a")) as trainer:
        trainer.make_data(progress=False)
        before = trainer.losses(trainer._train)
        rows = trainer.train(progress=False)
        after = trainer.losses(trainer._train)
        want = {k: v.clone() for k, v in trainer.actor.state_dict().items()}
    assert after[0] < 0.5 * before[0] and after[1] < 0.5 * before[1], (before, after)  # L_BC and L_AUX
    assert all(math.isfinite(r[k]) for r in rows for k in ("loss_bc", "loss_aux", "val_bc", "val_aux"))
    chunks = handover_bc_data.load_round(cfg, data, 0)
    assert rows[-1]["frames"] == sum(int(c["frames"][EXPERT_MASK].sum()) for c in chunks)  # the labelled frames
    with open(tmp_path / "a" / "progress.csv") as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == list(range(1, 101))
    with BCTrainer(dataclasses.replace(cfg, iterations=50), _with_data(data, tmp_path / "b")) as trainer:
        trainer.train(progress=False)
    with BCTrainer(cfg, tmp_path / "b", resume=True) as trainer:
        rest = trainer.train(progress=False)
        assert all(torch.equal(want[k], v) for k, v in trainer.actor.state_dict().items())
    timing = ("collect_s", "epoch_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in rest] == \
        [{k: v for k, v in r.items() if k not in timing} for r in rows[50:]]


def test_a_dagger_round_adds_the_actors_states_relabelled(data, tmp_path):
    cfg = dataclasses.replace(TINY_BC, iterations=2, data=dataclasses.replace(TINY_BC.data, dagger_every=1))
    with BCTrainer(cfg, _with_data(data, tmp_path / "run")) as trainer:
        rows = trainer.train(progress=False)
    (chunk,) = handover_bc_data.load_round(cfg, tmp_path / "run" / "data", 1)
    assert [r["dagger_rounds"] for r in rows] == [0, 1] and [r["episodes"] for r in rows] == [4, 5]
    assert chunk["episodes"][0]["rl"] and chunk["frames"][EXPERT_MASK].all()  # the actor drove, every state labelled
    assert rows[1]["frames"] == rows[0]["frames"] + len(chunk["frames"]["episode"])


@pytest.fixture(scope="module")
def warm_start(data, tmp_path_factory):
    run = _with_data(data, tmp_path_factory.mktemp("warm") / "run")
    with BCTrainer(TINY_BC, run) as trainer:
        trainer.train(progress=False)
    return run


def test_the_warm_start_starts_td3bc_stage1_and_stage2_and_evaluates(warm_start, tmp_path):
    actor = torch.load(warm_start / "checkpoint.pt", weights_only=True)["actor"]
    with TD3BCTrainer(dataclasses.replace(TINY, init=str(warm_start), iterations=4), tmp_path / "s1") as trainer:
        assert all(torch.equal(actor[k], v) for k, v in trainer.actor.state_dict().items())
        target = trainer.learner.loss.target_actor_network_params.flatten_keys(".")
        assert all(torch.equal(target[k], v) for k, v in trainer.actor.state_dict().items())  # targets with it
        assert len(trainer.buffer) == 0 and trainer.learner.updates == 0
        trainer.train(progress=False)
        assert trainer.learner.updates > 0
    stage2 = dataclasses.replace(TINY, stage=2, init=str(warm_start / "checkpoint.pt"))
    with TD3BCTrainer(stage2, tmp_path / "s2") as trainer:
        assert all(torch.equal(actor[k], v) for k, v in trainer.teacher.state_dict().items())
    with pytest.raises(ValueError, match="the run it starts from, but net.actor_hidden is 16"):
        TD3BCTrainer(dataclasses.replace(TINY, init=str(warm_start), net=dataclasses.replace(TINY_NET, actor_hidden=8)),
                     tmp_path / "bad")
    policy = load_actor_policy(warm_start / "checkpoint.pt")
    assert policy.name == "bc warm start (expert grasp), iteration 3" and policy.points == TINY_NET.points
    assert all(torch.equal(actor[k], v) for k, v in policy.actor.state_dict().items())


def test_cli_trains_evaluates_and_refuses_bad_input(data, warm_start, tmp_path, capsys):
    run = _with_data(data, tmp_path / "cli")
    flags = [*BC_FLAGS, "--data.episodes", "4", "--data.chunk-episodes", "2", "--batch-size", "8", "--quiet"]
    cli.main(["train", "handover", "--algo", "bc", "--run-dir", str(run), "--iterations", "1", *flags])
    assert "trained to iteration 1" in capsys.readouterr().out
    args = cli.parser("bc").parse_args(["eval", "handover", "--policy", str(warm_start / "checkpoint.pt"),
                                        "--subset", "test", "--scenes", "2", "--out", str(tmp_path / "eval")])
    from hoi_agents.evaluate_handover import prepare_args

    assert prepare_args(args)[1] == "bc warm start (expert grasp), iteration 3"
    for bad, message in [(["--data.val-chunks", "2"], "--data.val-chunks must be 0 or more and leave a training chunk"),
                         (["--stage1.explore-ratio", "0.3"], "--stage1.explore-ratio is set by the warm start"),
                         (["--data.workers", "0"], "--data.workers must be positive"),
                         (["--batch-size", "0"], "--batch-size must be positive"),
                         (["--stage1.start-far", "0.1"], "--stage1.start-far must be at least stage1.start_near")]:
        with pytest.raises(SystemExit, match=re.escape(message)):
            cli.main(["train", "handover", "--algo", "bc", "--run-dir", str(tmp_path / "x"), *flags, *bad])
    assert not (tmp_path / "x").exists()  # refused before any work
    with pytest.raises(SystemExit, match="--resume continues .* --lr 0.1"):
        cli.main(["train", "handover", "--algo", "bc", "--run-dir", str(run), "--resume", "--lr", "0.1", *flags])
