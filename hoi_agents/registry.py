"""The tasks and algorithms of ``hoi train <task> [--algo <algorithm>]`` and ``hoi eval <task>``.

A task names its env config class (a dataclass: the run config's ``env``, its fields the
``--env.*`` flags; it makes its env with ``env_id()`` / ``env_kwargs()`` and checks itself with
``validate(spell)``), the Gymnasium ids it trains on and, if it has one, its evaluation. An algorithm
names its run config class (a dataclass with an ``env`` field for the task's config, ``iterations``
and ``validate(spell)``; its other fields are the flags, a nested dataclass's as ``--<field>.<name>``)
and its trainer, and may name presets (``--preset``: a new run's defaults before the flags). A task
may restrict itself to some algorithms (the first its default). Registering one adds its subcommand
or ``--algo`` choice, with its flags, to ``hoi``.
"""

from __future__ import annotations

import argparse
import importlib
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from hoi_agents import evaluate, evaluate_artigrasp, evaluate_handover
from hoi_agents.artigrasp_config import HAND_ENV, ArtiGraspRun, ArtiGraspTask
from hoi_agents.config import PRESETS as PPO_PRESETS
from hoi_agents.config import TD3_PRESETS, DGraspTask, TD3RunConfig, TrainConfig
from hoi_agents.handover_config import PRESETS, BCConfig, GraspPredictorConfig, HandoverTask, TD3BCConfig


@dataclass(frozen=True)
class Evaluation:
    """``hoi eval <task>``: ``arguments(parser)`` adds its flags; ``prepare(args)`` checks every input
    before any work (ValueError / OSError: bad input, reported as one line) and returns what
    ``run(args, prepared)`` evaluates."""

    summary: str
    arguments: Callable[[argparse.ArgumentParser], None]
    prepare: Callable[[argparse.Namespace], Any]
    run: Callable[[argparse.Namespace, Any], None]


@dataclass(frozen=True)
class Task:
    """A task of ``hoi train`` (with a ``config``) and ``hoi eval`` (with an ``evaluation``)."""

    name: str                        # the subcommand: hoi train <name>, hoi eval <name>
    summary: str                     # one line for --help
    config: type | None              # its env config class, nested as the run config's env (None: eval only)
    gym_ids: tuple[str, ...]         # the Gymnasium ids it trains on
    evaluation: Evaluation | None = None
    algorithms: tuple[str, ...] = ()  # the algorithms that train it, the first its default (empty: every one)

    def default_algorithm(self) -> str:
        return self.algorithms[0] if self.algorithms else DEFAULT_ALGORITHM

    def trains_with(self, algorithm: str) -> bool:
        return not self.algorithms or algorithm in self.algorithms


@dataclass(frozen=True)
class Algorithm:
    """An algorithm of ``hoi train <task> --algo``. ``trainer``: "module:Class", imported on use (it pulls in torch); built as
    ``Trainer(cfg, run_dir, resume=)``, a context manager with ``train(progress=)``, ``iteration``,
    ``frames``, ``saved_iteration``, ``checkpoint_path`` and ``cfg``; class attributes ``RESUMABLE``
    (the fields a resumed run may change) and ``saved_config(run_dir)``."""

    name: str                        # hoi train <task> --algo <name>
    summary: str                     # one line for --help
    config: type                     # its run config class
    trainer: str
    presets: Mapping[str, Callable[[Any], Any]] = field(default_factory=dict)  # --preset NAME: run config -> run config

    def trainer_class(self) -> type:
        module, _, name = self.trainer.partition(":")
        return getattr(importlib.import_module(module), name)


TASKS: dict[str, Task] = {}
ALGORITHMS: dict[str, Algorithm] = {}
DEFAULT_ALGORITHM = "ppo"


def register_task(task: Task) -> Task:
    """Add ``task`` (ValueError if its name is taken)."""
    return _register(TASKS, task)


def register_algorithm(algorithm: Algorithm) -> Algorithm:
    """Add ``algorithm`` (ValueError if its name is taken)."""
    return _register(ALGORITHMS, algorithm)


def _register(table: dict, entry):
    if entry.name in table:
        raise ValueError(f"{entry.name!r} is registered already")
    table[entry.name] = entry
    return entry


def task_of(env_config: Any) -> str:
    """The name of the registered task whose env config class ``env_config`` is (ValueError if none),
    what a checkpoint records as the task its run trained."""
    names = [t.name for t in TASKS.values() if t.config is not None and type(env_config) is t.config]
    if not names:
        raise ValueError(f"no registered task trains on a {type(env_config).__name__}")
    return names[0]


def run_config(task: Task, algorithm: Algorithm, preset: str | None = None) -> Any:
    """The default run config of ``algorithm`` on ``task``, with ``preset`` (one of the algorithm's
    presets) applied."""
    cfg = algorithm.config(env=task.config())
    return cfg if preset is None else algorithm.presets[preset](cfg)


register_task(Task(
    "dgrasp", "D-Grasp grasping", DGraspTask, tuple(DGraspTask.ENVS),
    Evaluation("the D-Grasp evaluation table (success, SimDist, interpenetration; MPE, geodesic)",
               evaluate.add_arguments, evaluate.prepare_args, evaluate.run_args),
    algorithms=("ppo", "td3")))
register_algorithm(Algorithm("ppo", "PPO, the D-Grasp reference's", TrainConfig,
                             "hoi_agents.ppo:PPOTrainer", PPO_PRESETS))
register_algorithm(Algorithm("td3", "TD3 (+ BC towards the base controller with --td3.bc-weight)", TD3RunConfig,
                             "hoi_agents.td3:TD3Trainer", TD3_PRESETS))
register_algorithm(Algorithm("td3bc", "TD3 + BC, the handover agent's (--stage 1, or 2 with --init RUN)",
                             TD3BCConfig, "hoi_agents.td3bc:TD3BCTrainer", PRESETS))
register_algorithm(Algorithm("bc", "the handover agent's offline behaviour-cloning warm start (expert episodes, "
                             "DAgger rounds; a TD3 + BC run continues with --init RUN)", BCConfig,
                             "hoi_agents.handover_bc:BCTrainer"))
register_algorithm(Algorithm("grasp-predictor", "the handover agent's grasp predictor (offline, BCE)", GraspPredictorConfig,
                             "hoi_agents.grasp_training:GraspPredictorTrainer"))
register_task(Task(
    "handover", "human-to-robot handover", HandoverTask, (HandoverTask.GYM_ID,),
    Evaluation("the handover benchmark (HandoverSim's table: success, contact / drop / timeout, times)",
               evaluate_handover.add_arguments, evaluate_handover.prepare_args, evaluate_handover.run_args),
    algorithms=("td3bc", "bc", "grasp-predictor")))
register_algorithm(Algorithm("mappo", "PPO per hand: --stage 1 (right) or 2 (left) alone, --stage 3 both hands "
                             "(multi-agent PPO, --init-right / --init-left the stage runs)", ArtiGraspRun,
                             "hoi_agents.mappo:MAPPOTrainer"))
register_task(Task(
    "artigrasp", "ArtiGrasp's curriculum, one hand (stages 1-2) or both (stage 3)", ArtiGraspTask,
    (HAND_ENV, "artigrasp_v0.parallel_env"),
    Evaluation("the ArtiGrasp table (Suc.G, PE, AE; Suc.A, AAE, SD; Suc.T) of the scripted baselines",
               evaluate_artigrasp.add_arguments, evaluate_artigrasp.prepare_args, evaluate_artigrasp.run_args),
    algorithms=("mappo",)))
