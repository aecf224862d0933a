"""What the ArtiGrasp envs draw their episodes from: the references by (object, hand, kind)
(:class:`ReferencePool`) and the object's start those references imply (:func:`episode_start`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from hoi_gym import checks, frames
from hoi_gym.envs.artigrasp_core import reference_base_pose
from hoi_gym.grasps import GraspReference, load_reference_set
from hoi_gym.grasps.reference import KINDS
from hoi_gym.objects import ArticulatedAsset, load_articulated

BASE_POSE_TOLERANCE = 1e-3  # references of one episode must imply one base pose: within this [m] and [rad]


class ReferencePool:
    """The references an env draws from, by (object name, side, kind), and the env's assets.

    references: the references to use (None: the ``split`` of the bundled 'arctic' sets of the
    ``needs`` sides), kept for ``objects`` only; those of one object must imply one base pose
    (:func:`episode_start`).
    needs: side -> the kinds an episode may ask of that hand; each (object, side, kind) needed must
    have a reference. ValueError naming the object otherwise.
    """

    def __init__(self, objects: Sequence[str], needs: Mapping[str, Iterable[str]],
                 references: Sequence[GraspReference] | None = None, split: str = "train"):
        self.assets = {name: load_articulated(name) for name in objects}  # ValueError for an unknown name
        self.split = split
        if references is None:
            references = [r for side in needs for r in load_reference_set("arctic", side, split)]
        references = checks.check_instances("references", references, GraspReference)
        self._by_key: dict[tuple[str, str, str], list[GraspReference]] = {}
        for ref in references:
            if ref.object_name in self.assets and ref.part is not None:
                self._by_key.setdefault((ref.object_name, ref.side, ref.kind), []).append(ref)
        for name in objects:  # one base pose per object, so that any two references pair up
            of_object = [r for (n, _, _), refs in self._by_key.items() if n == name for r in refs]
            if of_object:
                common_base_pose(self.assets[name], of_object)
            for side, kinds in needs.items():
                for kind in kinds:
                    if not self._by_key.get((name, side, kind)):
                        raise ValueError(f"no {kind!r} reference of the {side} hand on {name!r}: pass references "
                                         f"(hoi_gym.synthesis.generate_articulated) or choose other objects")

    def references(self, name: str, side: str, kind: str) -> list[GraspReference]:
        """The references of (object ``name``, hand ``side``, ``kind``) (maybe none)."""
        return self._by_key.get((name, side, checks.check_choice("kind", kind, KINDS)), [])

    def draw(self, rng: np.random.Generator, name: str, side: str, kind: str) -> GraspReference:
        refs = self.references(name, side, kind)
        if not refs:
            raise ValueError(f"no {kind!r} reference of the {side} hand on {name!r}")
        return refs[int(rng.integers(len(refs)))]


def common_base_pose(asset: ArticulatedAsset, references: Sequence[GraspReference]) -> tuple[np.ndarray, np.ndarray]:
    """The base pose (pos (3,), quat (4,) WORLD) the ``references`` (at least one) on ``asset``
    imply; ValueError if they disagree by more than ``BASE_POSE_TOLERANCE`` (m, rad)."""
    poses = [reference_base_pose(asset, ref) for ref in references]
    for ref, (pos, quat) in zip(references[1:], poses[1:]):
        if (np.linalg.norm(pos - poses[0][0]) > BASE_POSE_TOLERANCE
                or frames.geodesic_angle(quat, poses[0][1]) > BASE_POSE_TOLERANCE):
            raise ValueError(f"references of the {references[0].side} and {ref.side} hands imply different base "
                             f"poses of {asset.name!r}: the references of one object must share its base pose")
    return poses[0]


def episode_start(asset: ArticulatedAsset, references: Sequence[GraspReference]) -> tuple[np.ndarray, np.ndarray,
                                                                                          float, bool]:
    """The object's start for an episode on ``references`` (one per hand): the base pose
    (:func:`common_base_pose`), the hinge angle (that of the references on the top, which must
    agree; else the first's), and whether one of them was made without the table
    (``quality["table"] == 0``)."""
    pos, quat = common_base_pose(asset, references)
    on_top = sorted({ref.angle for ref in references if ref.part == "top"})
    if len(on_top) > 1:
        raise ValueError(f"references on the top of {asset.name!r} at different angles {on_top}")
    angle = on_top[0] if on_top else references[0].angle
    table_free = any(ref.quality.get("table", 1.0) == 0 for ref in references)
    return pos, quat, float(angle), table_free
