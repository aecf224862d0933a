"""Actors and critics of the D-Grasp agents.

PPO (SPEC §1 PPO defaults): observation normalizer → MLP [128, 128] LeakyReLU → Gaussian mean, with a
state-independent learned std (init 1.0, floored at 0.2). Critic: the same MLP shape → V(s).
Orthogonal init: gain √2 on hidden layers, 0.01 on the actor's output and 1.0 on the critic's (the
reference's scales).

TD3 (``make_td3_agent``): the same normalizer → MLP ReLU → tanh scaled to the action bounds, its
last layer zero-initialized so that the untrained actor acts exactly 0 (under a base controller:
the controller itself); twin critics MLP(normalized observation ‖ action) → Q(s, a).

Multi-agent PPO (``make_group_agent``, ArtiGrasp's hands): the same per agent of a TorchRL group,
on TorchRL's MultiAgentMLP with parameters of each agent's own; ``copy_into_agent`` puts a
single-agent actor into one agent's place (ArtiGrasp's stage 3 from stages 1–2), ``copy_from_agent``
takes one out (a stage-3 hand as a policy of its own).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import MLP, IndependentNormal, MultiAgentMLP, ProbabilisticActor, ValueOperator

from hoi_agents.config import PPOConfig, TD3Config

OBS, OBS_NORM, ACTION = "observation", "observation_norm", "action"


class RunningNorm(nn.Module):
    """Observation normalizer with running mean and variance (buffers, so they checkpoint and sync
    to collector workers with the policy weights). ``forward``: (..., *shape) → clip((x − μ)/σ, ±clip).

    ``shape``: D, or (A, D) for A agents with statistics of their own (``count`` (A,): each agent's).
    Statistics change only through ``update`` (the learner calls it once per iteration, after the
    PPO epochs), so collection and learning within an iteration see the same normalization."""

    def __init__(self, shape: int | tuple[int, ...], clip: float = 10.0, eps: float = 1e-8):
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.clip, self.eps = clip, eps
        self.register_buffer("mean", torch.zeros(shape))
        self.register_buffer("var", torch.ones(shape))
        self.register_buffer("count", torch.zeros(shape[:-1]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean) / torch.sqrt(self.var + self.eps)).clamp(-self.clip, self.clip)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of a batch ``x`` (N, *shape) (parallel-variance formula)."""
        x = x.reshape(-1, *self.mean.shape).to(self.mean.dtype)
        n = float(x.shape[0])
        if n == 0:
            return
        mean, var = x.mean(0), x.var(0, unbiased=False)
        count = self.count.unsqueeze(-1)
        total = count + n
        delta = mean - self.mean
        self.var.copy_((self.var * count + var * n + delta**2 * count * n / total) / total)
        self.mean.add_(delta * n / total)
        self.count.add_(n)


def _mlp(in_dim: int, out_dim: int, hidden: tuple[int, ...], out_gain: float) -> MLP:
    net = MLP(in_features=in_dim, out_features=out_dim, num_cells=list(hidden), activation_class=nn.LeakyReLU)
    linears = [m for m in net.modules() if isinstance(m, nn.Linear)]
    for i, layer in enumerate(linears):
        nn.init.orthogonal_(layer.weight, gain=out_gain if i == len(linears) - 1 else math.sqrt(2))
        nn.init.zeros_(layer.bias)
    return net


def make_agent(obs_dim: int, act_dim: int, cfg: PPOConfig) -> tuple[TensorDictModule, ProbabilisticActor, ValueOperator]:
    """(normalizer module "observation" → "observation_norm", actor, critic); the collection
    policy is ``TensorDictSequential(normalizer, actor)``, the loss uses actor and critic on
    ``observation_norm`` as collected."""
    norm = TensorDictModule(RunningNorm(obs_dim, cfg.obs_clip), in_keys=[OBS], out_keys=[OBS_NORM])
    # the std is parameterized as exp(θ): θ init ln(init_std), floored at min_std
    scale = AddStateIndependentNormalScale(act_dim, scale_mapping="exp", scale_lb=cfg.min_std,
                                           init_value=math.log(cfg.init_std))
    body = nn.Sequential(_mlp(obs_dim, act_dim, cfg.hidden, 0.01), scale)
    actor = ProbabilisticActor(TensorDictModule(body, in_keys=[OBS_NORM], out_keys=["loc", "scale"]),
                               in_keys=["loc", "scale"], distribution_class=IndependentNormal,
                               return_log_prob=True)
    critic = ValueOperator(_mlp(obs_dim, 1, cfg.hidden, 1.0), in_keys=[OBS_NORM])
    return norm, actor, critic


def collection_policy(norm: TensorDictModule, actor: ProbabilisticActor) -> TensorDictSequential:
    return TensorDictSequential(norm, actor)


def _multi_mlp(in_dim: int, out_dim: int, n_agents: int, centralized: bool, hidden: tuple[int, ...],
               out_gain: float) -> MultiAgentMLP:
    """A MultiAgentMLP of ``n_agents`` nets of their own (share_params=False), each initialized as
    ``_mlp``'s (its input every agent's features with ``centralized``)."""
    net = MultiAgentMLP(n_agent_inputs=in_dim, n_agent_outputs=out_dim, n_agents=n_agents, centralized=centralized,
                        share_params=False, num_cells=list(hidden), activation_class=nn.LeakyReLU)
    nets = [_mlp(in_dim * (n_agents if centralized else 1), out_dim, hidden, out_gain) for _ in range(n_agents)]
    net.params.data.update_(TensorDict.from_modules(*nets).data)
    return net


def make_group_agent(group: str, n_agents: int, obs_dim: int, act_dim: int, cfg: PPOConfig,
                     central_critic: bool) -> tuple[TensorDictModule, ProbabilisticActor, ValueOperator]:
    """``make_agent`` for the ``n_agents`` agents of a TorchRL group ``group`` (keys ``(group,
    "observation")`` (..., A, D), ``(group, "action")`` (..., A, act_dim), ...): the normalizer
    with statistics per agent, independent actors (TorchRL's MultiAgentMLP, ``share_params=False``,
    each agent's net and std its own, initialized as ``make_agent``'s); the critic each agent's own MLP
    → V, on its own normalized observation (IPPO) or on every agent's (``central_critic``: MAPPO's
    centralized critic; for ArtiGrasp's hands that input is ``state()``, normalized)."""
    obs, obs_norm = (group, OBS), (group, OBS_NORM)
    norm = TensorDictModule(RunningNorm((n_agents, obs_dim), cfg.obs_clip), in_keys=[obs], out_keys=[obs_norm])
    scale = AddStateIndependentNormalScale((n_agents, act_dim), scale_mapping="exp", scale_lb=cfg.min_std,
                                           init_value=math.log(cfg.init_std))
    body = nn.Sequential(_multi_mlp(obs_dim, act_dim, n_agents, False, cfg.hidden, 0.01), scale)
    actor = ProbabilisticActor(TensorDictModule(body, in_keys=[obs_norm], out_keys=[(group, "loc"), (group, "scale")]),
                               in_keys={"loc": (group, "loc"), "scale": (group, "scale")}, out_keys=[(group, ACTION)],
                               distribution_class=IndependentNormal, return_log_prob=True)
    critic = ValueOperator(_multi_mlp(obs_dim, 1, n_agents, central_critic, cfg.hidden, 1.0), in_keys=[obs_norm],
                           out_keys=[(group, "state_value")])
    return norm, actor, critic


def _actor_body(actor: ProbabilisticActor) -> nn.Sequential:
    """(MLP or MultiAgentMLP, state-independent scale) of an actor of ``make_agent`` / ``make_group_agent``."""
    return actor.module[0].module


def _agent_slots(norm: TensorDictModule, actor: ProbabilisticActor, agent: int, single_norm: TensorDictModule,
                 single_actor: ProbabilisticActor) -> list[tuple]:
    """(agent ``agent``'s slot of a ``make_group_agent`` normalizer and actor, the same of a
    single-agent ``make_agent`` one) pairs, views of the weights: statistics, MLP weights, std."""
    pairs = [(getattr(norm.module, name)[agent], getattr(single_norm.module, name))
             for name in ("mean", "var", "count")]
    (nets, scale), (net, single_scale) = _actor_body(actor), _actor_body(single_actor)
    return pairs + [(nets.params.data[agent], TensorDict.from_module(net).data),
                    (scale.state_independent_scale[agent], single_scale.state_independent_scale)]


@torch.no_grad()
def copy_into_agent(norm: TensorDictModule, actor: ProbabilisticActor, agent: int, single_norm: TensorDictModule,
                    single_actor: ProbabilisticActor) -> None:
    """Agent ``agent`` of a ``make_group_agent`` normalizer and actor becomes the single-agent
    ``make_agent`` normalizer and actor ``single_norm``, ``single_actor`` (statistics, MLP weights,
    std): what the other agents do is unchanged. The shapes must agree (a RuntimeError otherwise)."""
    for slot, single in _agent_slots(norm, actor, agent, single_norm, single_actor):
        slot.copy_(single)


@torch.no_grad()
def copy_from_agent(norm: TensorDictModule, actor: ProbabilisticActor, agent: int, single_norm: TensorDictModule,
                    single_actor: ProbabilisticActor) -> None:
    """The inverse of :func:`copy_into_agent`: the single-agent ``single_norm``, ``single_actor``
    become agent ``agent`` of the group's ``norm``, ``actor`` (ArtiGrasp's stage-3 hands as policies of their own)."""
    for slot, single in _agent_slots(norm, actor, agent, single_norm, single_actor):
        single.copy_(slot)


class BoundedTanh(nn.Module):
    """(..., A) → centre + width · tanh(x) (width: half the range) inside [low, high] (buffers: they checkpoint with the
    actor); exactly 0 at x = 0 for symmetric bounds."""

    def __init__(self, low: torch.Tensor, high: torch.Tensor):
        super().__init__()
        self.register_buffer("centre", (high + low) / 2)
        self.register_buffer("width", (high - low) / 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.centre + self.width * torch.tanh(x)


def make_td3_agent(obs_dim: int, low: torch.Tensor, high: torch.Tensor,
                   cfg: TD3Config) -> tuple[TensorDictModule, TensorDictModule, list[ValueOperator]]:
    """(normalizer "observation" → "observation_norm", deterministic actor "observation_norm" →
    "action" (A,) in [low, high], twin critics ("observation_norm", "action") → "state_action_value"
    (1,)). Without training the actor outputs exactly ``(low + high) / 2`` (0 for the envs' symmetric
    bounds)."""
    norm = TensorDictModule(RunningNorm(obs_dim, cfg.obs_clip), in_keys=[OBS], out_keys=[OBS_NORM])
    net = MLP(in_features=obs_dim, out_features=low.shape[-1], num_cells=list(cfg.hidden), activation_class=nn.ReLU)
    last = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
    nn.init.zeros_(last.weight)
    nn.init.zeros_(last.bias)
    actor = TensorDictModule(nn.Sequential(net, BoundedTanh(low, high)), in_keys=[OBS_NORM], out_keys=[ACTION])
    critics = [ValueOperator(MLP(in_features=obs_dim + low.shape[-1], out_features=1, num_cells=list(cfg.hidden),
                                 activation_class=nn.ReLU), in_keys=[OBS_NORM, ACTION]) for _ in range(2)]
    return norm, actor, critics
