"""References the behaviour tests rely on, kept in tests/data/pinned_references.npz so that a
regenerated bundled set changes nothing: a bowl the scripted approach+close holds from its start,
and a master chef can whose closing hand pushes it away."""

from pathlib import Path

from hoi_gym.grasps import load_references

FILE = Path(__file__).parent / "data" / "pinned_references.npz"


def bowl():
    return load_references(FILE)[0]


def chef_can():
    return load_references(FILE)[1]
