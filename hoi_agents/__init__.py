"""hoi_agents: TorchRL agents, training and evaluation for the hoi-gym environments.

Depends on ``hoi_gym`` only through the Gymnasium / PettingZoo APIs and public helpers.
"""

__version__ = "0.1.0"
