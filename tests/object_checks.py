"""Checks shared by the object tests."""

import numpy as np
import pytest

from hoi_gym.objects import shapes


def coverage(asset, n=20000, seed=0):
    """(recall, precision) of the collision pieces against the visual solid, by uniform samples
    in the bounding box: recall = share of the solid inside the pieces, precision = share of the
    pieces inside the solid."""
    lo, hi = asset.visual.bounds
    points = np.random.default_rng(seed).uniform(lo - 0.002, hi + 0.002, (n, 3))
    solid = asset.visual.contains(points)
    pieces = shapes.contains(asset.collision, points)
    both = np.sum(solid & pieces)
    return both / solid.sum(), both / pieces.sum()


def assert_object_frame(asset):
    lo, hi = asset.visual.bounds
    assert lo[2] == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0, atol=1e-9)
    assert asset.visual.is_volume
    np.testing.assert_allclose(asset.inertia, asset.inertia.T, atol=1e-15)
    eig = np.linalg.eigvalsh(asset.inertia)
    assert eig.min() > 0 and 2 * eig.max() <= eig.sum() * (1 + 1e-9)  # triangle inequality
    assert np.all(asset.com >= lo) and np.all(asset.com <= hi)
