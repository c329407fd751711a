"""The geofence: no target the companion sends ever lies outside it.

Targets outside are moved to the nearest point inside (a small margin in
from the fence), and the runner counts and reports each such clamp.

>>> from companion.config import CircleFence
>>> fence = Geofence.from_config(CircleFence(center_m=(0.0, 0.0), radius_m=10.0))
>>> fence.contains((3.0, 4.0)), fence.contains((30.0, 0.0))
(True, False)
>>> [round(v, 3) for v in fence.clamp((20.0, 0.0))]
[9.9, 0.0]
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from companion.config import CircleFence, PolygonFence

__all__ = ["Geofence", "fence_ring_m"]

_MARGIN_M = 0.1  # clamped targets sit this far inside the fence [m]


def fence_ring_m(cfg: CircleFence | PolygonFence | None) -> np.ndarray | None:
    """A mission's geofence as a closed ring [m] for a map, or None without one."""
    return None if cfg is None else Geofence.from_config(cfg).ring_m()


class Geofence:
    """A circle or polygon in the mission's local frame [m]."""

    def __init__(self, config: CircleFence | PolygonFence) -> None:
        self._config = config
        self.center_m: tuple[float, float] | None = None
        self.radius_m: float | None = None
        self.vertices: np.ndarray | None = None
        if isinstance(config, CircleFence):
            self.center_m, self.radius_m = config.center_m, config.radius_m
        else:
            self.vertices = np.asarray(config.vertices_m, dtype=float)

    @classmethod
    def from_config(cls, cfg: CircleFence | PolygonFence) -> Geofence:
        return cls(cfg)

    def ring_m(self, samples: int = 180) -> np.ndarray:
        """The fence as a closed ring (K, 2) [m], first point repeated last: for a map."""
        if self.center_m is not None and self.radius_m is not None:
            t = np.linspace(0.0, 2.0 * math.pi, samples + 1)
            cx, cy = self.center_m
            return np.c_[cx + self.radius_m * np.cos(t), cy + self.radius_m * np.sin(t)]
        assert self.vertices is not None
        return np.vstack([self.vertices, self.vertices[:1]])

    def contains(self, xy_m: tuple[float, float]) -> bool:
        """Whether ``xy_m`` is inside the fence."""
        return self._config.contains(xy_m)

    def clamp(self, xy_m: tuple[float, float]) -> tuple[float, float]:
        """``xy_m`` itself if inside, else the nearest point just inside the fence."""
        if self.contains(xy_m):
            return xy_m
        if self.center_m is not None and self.radius_m is not None:
            cx, cy = self.center_m
            d = math.dist(xy_m, self.center_m)
            scale = (self.radius_m - _MARGIN_M) / d
            return (cx + (xy_m[0] - cx) * scale, cy + (xy_m[1] - cy) * scale)
        assert self.vertices is not None
        p = np.asarray(xy_m, dtype=float)
        best, best_d = p, math.inf
        ring = np.vstack([self.vertices, self.vertices[:1]])
        centroid = self.vertices.mean(axis=0)
        for a, b in itertools.pairwise(ring):
            ab = b - a
            f = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
            q = a + f * ab
            d = float(np.hypot(*(p - q)))
            if d < best_d:
                best, best_d = q, d
        inward = centroid - best
        inward /= max(float(np.hypot(*inward)), 1e-12)
        x, y = best + _MARGIN_M * inward
        return (float(x), float(y))
