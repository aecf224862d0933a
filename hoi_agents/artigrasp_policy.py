"""ArtiGrasp's trained hands as per-hand policies (``policy(hand, obs) -> action`` (51,), the
Gaussian mean) of the evaluation protocol (:mod:`hoi_gym.artigrasp_evaluation`) and the sequences
(:mod:`hoi_gym.artigrasp_sequence`).

A stage-3 run gives both hands (each taken out of the group's actor and normalizer with
:func:`~hoi_agents.models.copy_from_agent`), a stage-1 run the right hand, a stage-2 run the left;
each hand is a :class:`~hoi_agents.policy.TrainedPolicy`. :func:`learned_method` makes the row of a
run (or of a stage-1 and a stage-2 run) with the env kwargs the hands were trained with
(``ArtiGraspTask.policy_kwargs``), refusing hands that need different ones.
"""

from __future__ import annotations

from pathlib import Path

from hoi_agents.artigrasp_config import STAGE_HANDS, ArtiGraspRun
from hoi_agents.config import from_dict
from hoi_agents.envs import GROUP
from hoi_agents.mappo import AGENTS, load_run
from hoi_agents.models import copy_from_agent, make_agent, make_group_agent
from hoi_agents.policy import TrainedPolicy
from hoi_gym.artigrasp_evaluation import Method
from hoi_gym.tasks.artigrasp import FEATURE_DIM

ACT_DIM = 51  # the hands' residual PD targets
FLAGS = {"right_hand": "--policy-right", "left_hand": "--policy-left"}  # the stage run of each hand


def hand_states(state: dict) -> dict[str, dict]:
    """agent -> a one-hand PPO checkpoint (as :class:`TrainedPolicy` takes it) of each hand the
    ArtiGrasp run ``state`` trained: its own for stages 1–2, each hand's part for stage 3."""
    run = from_dict(ArtiGraspRun, state["config"])
    if run.stage in STAGE_HANDS:
        return {STAGE_HANDS[run.stage]: state}
    obs_dim, act_dim = int(state["obs_dim"]), int(state["act_dim"])
    norm, actor, _ = make_group_agent(GROUP, len(AGENTS), obs_dim, act_dim, run.ppo, run.critic == "central")
    norm.load_state_dict(state["norm"])
    actor.load_state_dict(state["actor"])
    hands = {}
    for i, agent in enumerate(AGENTS):
        single_norm, single_actor, _ = make_agent(obs_dim, act_dim, run.ppo)
        copy_from_agent(norm, actor, i, single_norm, single_actor)
        hands[agent] = {**state, "norm": single_norm.state_dict(), "actor": single_actor.state_dict()}
    return hands


def hand_policies(state: dict) -> dict[str, TrainedPolicy]:
    """agent -> the deterministic policy of each hand the ArtiGrasp run ``state`` trained."""
    return {agent: TrainedPolicy(s) for agent, s in hand_states(state).items()}


def variants(run: ArtiGraspRun) -> list[str]:
    """The thesis' ablations a run is (its table label's tail): "w/o curriculum" for stage 3 from
    scratch, "w/o I_art" without the articulation features."""
    return ((["w/o curriculum"] if run.stage == 3 and not run.init_right else [])
            + ([] if run.env.articulation_info else ["w/o I_art"]))


def learned_method(policy: str | Path | None = None, right: str | Path | None = None,
                   left: str | Path | None = None) -> tuple[Method, dict]:
    """The row of the stage-3 run ``policy`` (its folder, checkpoint or exported file), or of the
    stage-1 run ``right`` with the stage-2 run ``left``: the :class:`Method` "ours (stage 3, N
    frames)" / "ours (stages 1+2, N+M frames)" ("ours (stages 1+2, BC warm start)" for two
    warm starts alone, ``ppo.demos``' iteration 0; "BC warm start+M frames" for one; then the
    run's :func:`variants`; its env kwargs the hands' training ones) and what it was made of
    (flag -> path, iteration, frames).
    ValueError naming the flag (``--policy``, ``--policy-right``, ``--policy-left``) for a missing
    file, a checkpoint of another task or stage, a combination that is not one of those two, or
    hands that need different env settings."""
    if policy and (right or left):
        raise ValueError("--policy (a stage-3 run: both hands) or --policy-right with --policy-left "
                         "(a stage-1 and a stage-2 run), not both")
    if policy:
        state = load_run(policy, "--policy", 3, "--policy takes a stage-3 run (both hands); pass a stage-1 run as "
                                                "--policy-right and a stage-2 run as --policy-left")
        hands, sources = hand_policies(state), {"--policy": (policy, state)}
        name = f"ours (stage 3, {state['frames']} frames)"
    elif right and left:
        sources = {FLAGS[agent]: (path, load_run(path, FLAGS[agent], stage, f"{FLAGS[agent]} takes a stage-{stage} "
                                                 f"run ({agent})"))
                   for agent, stage, path in (("right_hand", 1, right), ("left_hand", 2, left))}
        hands = {agent: hand_policies(sources[FLAGS[agent]][1])[agent] for agent in FLAGS}
        frames = [sources[FLAGS[agent]][1]["frames"] for agent in ("right_hand", "left_hand")]
        warm = [hands[agent].warm_start_only for agent in ("right_hand", "left_hand")]  # ppo.demos' fit alone
        if all(warm):
            name = "ours (stages 1+2, BC warm start)"
        elif not any(warm):
            name = f"ours (stages 1+2, {frames[0]}+{frames[1]} frames)"
        else:
            parts = ("BC warm start" if w else f"{n} frames" for w, n in zip(warm, frames))
            name = f"ours (stages 1+2, {'+'.join(parts)})"
    elif right or left:
        raise ValueError("--policy-right and --policy-left come together (the stage-1 and the stage-2 run)")
    else:
        raise ValueError("learned_method: no run given (--policy, or --policy-right with --policy-left)")
    for flag, (path, state) in sources.items():
        if (int(state["obs_dim"]), int(state["act_dim"])) != (FEATURE_DIM, ACT_DIM):
            raise ValueError(f"{flag}: {path} observes {state['obs_dim']} and acts on {state['act_dim']} features, "
                             f"the evaluation's hands {FEATURE_DIM} and {ACT_DIM}")
    kwargs = {agent: hand.env_kwargs for agent, hand in hands.items()}
    if kwargs["left_hand"] != kwargs["right_hand"]:
        differ = ", ".join(f"{k} {kwargs['right_hand'][k]!r} vs {kwargs['left_hand'][k]!r}"
                           for k in kwargs["right_hand"] if kwargs["right_hand"][k] != kwargs["left_hand"][k])
        raise ValueError(f"--policy-right and --policy-left were trained with different env settings ({differ}, "
                         "right vs left); one evaluation env serves both hands")
    info = {flag: {"path": str(path), "iteration": state.get("iteration"), "frames": state.get("frames")}
            for flag, (path, state) in sources.items()}
    tail = variants(from_dict(ArtiGraspRun, next(iter(sources.values()))[1]["config"]))  # the hands share the env
    if tail:
        name = f"{name[:-1]}, {', '.join(tail)})"
    return Method(name, hands, kwargs["right_hand"]), info
