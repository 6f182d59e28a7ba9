"""Obstacle geometry: shape measures of ``pipeline.core.geometry``."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pipeline.core.geometry import Circle, Polygon


def test_obstacle_width_is_the_smallest_extent_over_directions(rng):
    assert Circle(np.zeros(2), 0.3).width() == pytest.approx(0.6)
    theta = np.linspace(0.0, np.pi, 20_001)
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    for _ in range(20):
        pts = rng.normal(size=(12, 2)) * rng.uniform(0.1, 3.0, size=2)
        hull = pts[ConvexHull(pts).vertices]                    # counter-clockwise
        extent = (hull @ d.T).max(axis=0) - (hull @ d.T).min(axis=0)
        # the smallest extent is attained normal to a face; a fine scan of directions comes close from above
        assert Polygon(hull).width() == pytest.approx(extent.min(), rel=1e-3)
        assert Polygon(hull).width() <= extent.min() + 1e-12
