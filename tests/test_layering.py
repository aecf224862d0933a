"""The package's layers (DESIGN.md): imports only go downward, hoi_gym never imports torch, and no
module reads another module's underscore names or an object's underscore attributes."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# rank of each layer; a module may import from its own rank or below
RANKS = {
    "frames": 0, "io": 0, "checks": 0,
    "hand": 1, "objects": 1, "grasps": 1, "metrics": 1, "robot": 1, "human": 1,
    "sim": 2,
    "synthesis": 3, "tasks": 3, "approach_close": 3,  # the scripted controller, also the envs' base controller
    "envs": 4,
    "evaluation": 5, "experts": 5, "handover_benchmark": 5,
    "artigrasp_controllers": 5, "artigrasp_evaluation": 5, "artigrasp_sequence": 5,
    "hoi_gym": 6,  # the package root registers the env ids
    "hoi_agents": 7,
}
TORCH = ("torch", "torchrl", "tensordict")


def _modules(*packages: str) -> dict[str, Path]:
    out = {}
    for package in packages:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules("hoi_gym", "hoi_agents")


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[0] if parts[0] == "hoi_agents" or len(parts) == 1 else parts[1]


def _imports(tree: ast.Module) -> list[tuple[str, str, int]]:
    """(module imported, name or '', line) of every import statement."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, "", node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [(node.module, a.name, node.lineno) for a in node.names]
    return found


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("hoi_gym")))
def test_hoi_gym_imports_only_downward_and_never_torch(module):
    tree = ast.parse(MODULES[module].read_text())
    rank = RANKS[_layer(module)]
    for imported, name, line in _imports(tree):
        assert imported.split(".")[0] not in TORCH, f"{module}:{line} imports {imported}"
        if not imported.startswith("hoi_gym"):
            continue
        target = f"{imported}.{name}" if f"{imported}.{name}" in MODULES else imported
        layer = _layer(target)
        if layer == "hoi_gym":  # `from hoi_gym import frames`: the submodule's layer
            continue
        assert RANKS[layer] <= rank, f"{module}:{line} imports {target} ({layer} is above {_layer(module)})"


def _private_reads(path: Path) -> list[str]:
    """``x._name`` reads whose root is not self / cls / super(), and ``from m import _name``."""
    tree = ast.parse(path.read_text())
    found = [f"{path.name}:{n.lineno}: from {n.module} import {a.name}" for n in ast.walk(tree)
             if isinstance(n, ast.ImportFrom) for a in n.names if a.name.startswith("_") and not a.name.startswith("__")]
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            root = node.value
            while isinstance(root, ast.Attribute):
                root = root.value
            if isinstance(root, ast.Call) and isinstance(root.func, ast.Name) and root.func.id == "super":
                continue
            if not (isinstance(root, ast.Name) and root.id in ("self", "cls")):
                found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize("folder", ["hoi_gym", "hoi_agents", "benchmarks", "examples", "scripts"])
def test_no_module_reads_another_ones_private_names(folder):
    reads = [r for path in sorted((ROOT / folder).rglob("*.py")) for r in _private_reads(path)]
    assert not reads, "underscore names read from outside their module:\n" + "\n".join(reads)
