"""The handover agent's learning step (SPEC §3 "Agent"): TorchRL's ``TD3Loss`` (twin critics, smooth-L1
Bellman error, clipped target-policy noise, min over the target twins) with behaviour cloning and
the auxiliary goal term added to its actor loss, ``λ L_BC + (1 − λ) L_DDPG + w L_AUX``;
``SoftUpdate`` for the targets, policy delay.

L_BC (GA-DDPG's, SPEC: "BC as L1 between predicted and expert actions on 6 gripper control
points"): each action (a delta end-effector pose, :func:`hoi_gym.robot.action_to_delta`) moves the
gripper's control points from the current end-effector frame; the loss is the L1 distance of the
two moved point sets (summed over x, y, z, averaged over the points), averaged over the batch rows
that carry an expert label (``expert_mask``: expert steps and DAgger relabels).
L_AUX (GA-DDPG's goal auxiliary, the actor's part): the same distance between the gripper placed at
the actor's predicted grasp goal pose (``goal_pose``) and at the expert's (``expert_goal``: the
standoff pose of the expert's plan, in the end-effector frame), over the rows that have one
(``goal_mask``). The critics' part (GA-DDPG's critic auxiliary): each twin critic's goal head on
(s, a) of the batch, the same distance, averaged over the twins, added to TD3's value loss with the
same weight (TD3Loss does not return the heads' outputs, so they run once more here).
"""

from __future__ import annotations

import math
import warnings

import torch
from tensordict import TensorDictBase
from torchrl.objectives import SoftUpdate, TD3Loss

from hoi_agents.handover_models import ACTION, ACTOR_GOAL, CRITIC_GOAL
from hoi_gym.robot.ik import MAX_ROTATION, MAX_TRANSLATION
from hoi_gym.robot.layout import FINGER_OPEN
from hoi_gym.robot.panda import HAND_TO_FINGER, TCP_OFFSET

EXPERT_ACTION, EXPERT_MASK = "expert_action", "expert_mask"
EXPERT_GOAL, GOAL_MASK = "expert_goal", "goal_mask"
# GA-DDPG's six gripper points at our Panda's sizes, fingers open, in the end-effector (hand) frame [m]:
# the hand's origin twice, the two finger bases, the two fingertips (the fingers open along y)
GRIPPER_POINTS = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                               [0.0, FINGER_OPEN, HAND_TO_FINGER], [0.0, -FINGER_OPEN, HAND_TO_FINGER],
                               [0.0, FINGER_OPEN, TCP_OFFSET], [0.0, -FINGER_OPEN, TCP_OFFSET]])


def euler_xyz_matrix(angles: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrices of Euler angles (..., 3) [rad] about the fixed x, y, z axes in
    that order, R = Rz Ry Rx (the env's action convention: scipy's ``from_euler("xyz")``)."""
    c, s = angles.cos(), angles.sin()
    (ca, cb, cc), (sa, sb, sc) = c.unbind(-1), s.unbind(-1)
    rows = [[cb * cc, sa * sb * cc - ca * sc, ca * sb * cc + sa * sc],
            [cb * sc, sa * sb * sc + ca * cc, ca * sb * sc - sa * cc],
            [-sb, sa * cb, ca * cb]]
    return torch.stack([torch.stack(row, -1) for row in rows], -2)


def control_points(action: torch.Tensor) -> torch.Tensor:
    """(..., 6, 3): ``GRIPPER_POINTS`` moved by the delta pose of each action (..., 6) in [-1, 1]
    (translation × ``MAX_TRANSLATION``, Euler angles × ``MAX_ROTATION``), in the current
    end-effector frame [m]: p' = R p + t."""
    points = GRIPPER_POINTS.to(action)
    rot = euler_xyz_matrix(action[..., 3:] * MAX_ROTATION)
    return points @ rot.transpose(-1, -2) + (action[..., None, :3] * MAX_TRANSLATION)


def quat_matrix(quat: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotation matrices of unit wxyz quaternions (..., 4)."""
    w, x, y, z = quat.unbind(-1)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return torch.stack([torch.stack(row, -1) for row in rows], -2)


def pose_control_points(pose: torch.Tensor) -> torch.Tensor:
    """(..., 6, 3): ``GRIPPER_POINTS`` placed at poses (..., 7: position [m], unit wxyz quaternion)
    given in the current end-effector frame."""
    return GRIPPER_POINTS.to(pose) @ quat_matrix(pose[..., 3:]).transpose(-1, -2) + pose[..., None, :3]


def _masked_l1(points: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The L1 distance of point sets (B, 6, 3) (summed over xyz, mean over the points), averaged
    over the rows where ``mask`` (B,) or (B, 1) is true (0 where none is)."""
    error = (points - target).abs().sum(-1).mean(-1)
    mask = mask.reshape(error.shape).to(error.dtype)
    return (error * mask).sum() / mask.sum().clamp(min=1.0)


def bc_loss(action: torch.Tensor, expert_action: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Scalar L_BC between ``action`` and ``expert_action`` (B, 6) on the rows of ``mask`` (module docstring)."""
    return _masked_l1(control_points(action), control_points(expert_action), mask)


def aux_loss(goal: torch.Tensor, expert_goal: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Scalar L_AUX between the predicted and the expert's goal poses (B, 7) on the rows of ``mask``."""
    return _masked_l1(pose_control_points(goal), pose_control_points(expert_goal), mask)


def imitation_losses(out: TensorDictBase, batch: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
    """L_BC and L_AUX of the actor's output ``out`` (``action``, ``goal_pose``) against ``batch``'s
    labels (``expert_action``, ``expert_mask``, ``expert_goal``, ``goal_mask``)."""
    return (bc_loss(out[ACTION], batch[EXPERT_ACTION], batch[EXPERT_MASK]),
            aux_loss(out[ACTOR_GOAL], batch[EXPERT_GOAL], batch[GOAL_MASK]))


def param_groups(named, lr: float, encoder_lr: float) -> list[dict]:
    """Adam parameter groups of ``named`` ((dotted name, parameter) pairs): the PointNet++ encoder's
    at ``encoder_lr``, the rest at ``lr``."""
    named = list(named)
    encoder = [p for k, p in named if ".encoder." in f".{k}."]
    rest = [p for k, p in named if ".encoder." not in f".{k}."]
    return [{"params": encoder, "lr": encoder_lr}, {"params": rest, "lr": lr}]


def _groups(params: TensorDictBase, lr: float, encoder_lr: float) -> list[dict]:
    """:func:`param_groups` of a loss' parameter TensorDict."""
    return param_groups(params.flatten_keys(".").items(), lr, encoder_lr)


class TD3BCLearner:
    """TD3 + BC updates of ``actor`` and the twin ``critics`` (hoi_agents.handover_models).

    ``update(batch)``: one critic step on TD3's value loss + ``aux_weight`` · the critics' L_AUX; every ``policy_delay``-th call also an
    actor step on ``bc_weight · L_BC + (1 − bc_weight) · L_DDPG + aux_weight · L_AUX`` and a soft
    target update (``tau``). The batch holds the actor's and critics' input keys, ``action``,
    ``expert_action`` (B, 6), ``expert_mask`` (B, 1), ``expert_goal`` (B, 7), ``goal_mask`` (B, 1)
    and TorchRL's ``next`` entries (reward, done, terminated, observation)."""

    def __init__(self, actor, critics, gamma: float, tau: float, lr: float, encoder_lr: float, policy_delay: int,
                 bc_weight: float, policy_noise: float, noise_clip: float, aux_weight: float = 1.0):
        self.loss = TD3Loss(actor, critics, num_qvalue_nets=len(critics), action_spec=actor.spec,
                            policy_noise=policy_noise, noise_clip=noise_clip, loss_function="smooth_l1")
        self.loss.make_value_estimator(gamma=gamma)
        self.target = SoftUpdate(self.loss, tau=tau)
        self.actor_optim = torch.optim.Adam(_groups(self.loss.actor_network_params, lr, encoder_lr))
        self.critic_optim = torch.optim.Adam(_groups(self.loss.qvalue_network_params, lr, encoder_lr))
        self.policy_delay, self.bc_weight, self.aux_weight = policy_delay, bc_weight, aux_weight
        self.updates = 0

    def imitation(self, batch: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """L_BC and L_AUX of the actor (the loss' parameters) on ``batch``."""
        loss = self.loss
        with loss.actor_network_params.to_module(loss.actor_network):
            out = loss.actor_network(batch.select(*loss.actor_network.in_keys).clone())
        return imitation_losses(out, batch)

    def critic_aux(self, batch: TensorDictBase) -> torch.Tensor:
        """L_AUX of the twin critics' goal heads (the loss' parameters) on ``batch``'s (s, a), mean over the twins."""
        loss, losses = self.loss, []
        inputs = batch.select(*loss.qvalue_network.in_keys)
        for i in range(loss.num_qvalue_nets):
            with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
                goal = loss.qvalue_network(inputs.clone())[CRITIC_GOAL]
            losses.append(aux_loss(goal, batch[EXPERT_GOAL], batch[GOAL_MASK]))
        return torch.stack(losses).mean()

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One update (class docstring); returns its losses (the actor's NaN on a critic-only step)."""
        loss_q, meta = self.loss.value_loss(batch)
        loss_critic_aux = self.critic_aux(batch) if self.aux_weight > 0 else torch.zeros(())
        self.critic_optim.zero_grad()
        (loss_q + self.aux_weight * loss_critic_aux).backward()
        self.critic_optim.step()
        logs = {"loss_qvalue": float(loss_q.detach()), "q": float(meta["pred_value"].mean()),
                "loss_critic_aux": float(loss_critic_aux.detach()),
                "loss_bc": math.nan, "loss_ddpg": math.nan, "loss_aux": math.nan}
        if self.updates % self.policy_delay == 0:
            loss_bc, loss_aux = self.imitation(batch)
            # bc_weight 1 (BC alone): the critics' forward for L_DDPG is skipped
            loss_ddpg = self.loss.actor_loss(batch)[0] if self.bc_weight < 1 else torch.zeros(())
            total = self.bc_weight * loss_bc + (1.0 - self.bc_weight) * loss_ddpg + self.aux_weight * loss_aux
            self.actor_optim.zero_grad()
            total.backward()
            self.actor_optim.step()
            self.target.step()
            logs.update(loss_bc=float(loss_bc.detach()), loss_ddpg=float(loss_ddpg.detach()),
                        loss_aux=float(loss_aux.detach()))
        self.updates += 1
        return logs

    def state_dict(self) -> dict:
        return {"loss": self.loss.state_dict(), "actor_optim": self.actor_optim.state_dict(),
                "critic_optim": self.critic_optim.state_dict(), "updates": self.updates}

    def load_actor(self, actor_state: dict) -> None:
        """The actor's weights from ``actor_state`` (a warm start's), the targets reset to the networks
        (the critics' stay as initialized)."""
        self.loss.actor_network.load_state_dict(actor_state)
        with warnings.catch_warnings():  # TorchRL warns that the targets were initialized before: they are again
            warnings.simplefilter("ignore", UserWarning)
            self.target.init_()

    def load_networks(self, state: dict) -> None:
        """The actor, critics and their targets of a ``state_dict()`` (another run's: stage 2 starts from
        stage 1's), not its optimizers or update count."""
        self.loss.load_state_dict(state["loss"])

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.updates = state["updates"]
