"""Where nothing can be touched: the clearance of an arena and the robot's outline against it.

Two parts, used by :class:`nxtsim.sim.world.World` and its free-space solver
(:mod:`nxtsim.sim.freesolver`):

* :class:`Clearance`: how far (cm) each point of an arena is from the nearest solid surface (the
  enclosure's edges with their collision radius, the obstacles and free walls), on a grid built
  once per arena geometry and shared by every world in the process. Looked up at the nearest grid
  point minus half the grid's diagonal, it is a lower bound (a distance changes by at most the
  distance moved).
* :func:`outline_samples`: points along every edge of the robot's shapes, each with the distance
  it must keep from any solid for its shape to touch none (the shape's radius plus half the
  spacing of the samples).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from nxtsim.arena.model import Arena

__all__ = ["Clearance", "outline_samples", "GRID_CM", "OUTLINE_SPACING_CM"]

GRID_CM = 1.0  # spacing of the clearance grid, cm
OUTLINE_SPACING_CM = 0.5  # the most between two samples of the robot's outline, cm
_CACHE_SIZE = 16  # arena geometries whose grids are kept per process
_cache: dict[tuple, Clearance] = {}


def _segment_distances(px: np.ndarray, py: np.ndarray, a, b) -> np.ndarray:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length2 = dx * dx + dy * dy
    if length2 == 0.0:
        return np.hypot(px - ax, py - ay)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / length2, 0.0, 1.0)
    return np.hypot(px - ax - t * dx, py - ay - t * dy)


def _inside(px: np.ndarray, py: np.ndarray, poly) -> np.ndarray:
    """Even-odd rule over a grid (as :func:`nxtsim.arena.geometry.point_in_polygon`)."""
    inside = np.zeros(px.shape, dtype=bool)
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (y1 > py) != (y2 > py)
        xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (xc > px)
    return inside


class Clearance:
    """Distance (cm) from any point of an arena to its nearest solid surface, 0 outside the floor."""

    def __init__(self, arena: Arena, wall_radius_cm: float):
        x0, y0, x1, y1 = arena.bounds
        self.x0, self.y0 = x0, y0
        self.nx = int(math.ceil((x1 - x0) / GRID_CM)) + 1
        self.ny = int(math.ceil((y1 - y0) / GRID_CM)) + 1
        gx, gy = np.meshgrid(
            x0 + GRID_CM * np.arange(self.nx), y0 + GRID_CM * np.arange(self.ny), indexing="ij"
        )
        enc = arena.enclosure
        dist = np.full(gx.shape, np.inf)
        for i in range(len(enc)):
            d = _segment_distances(gx, gy, enc[i], enc[(i + 1) % len(enc)]) - wall_radius_cm
            np.minimum(dist, d, out=dist)
        free = _inside(gx, gy, enc)
        for poly in arena.solid_polygons():
            for i in range(len(poly)):
                np.minimum(dist, _segment_distances(gx, gy, poly[i], poly[(i + 1) % len(poly)]),
                           out=dist)  # fmt: skip
            free &= ~_inside(gx, gy, poly)
        # a lower bound anywhere in a grid cell: the nearest grid point is at most half a diagonal off
        bound = np.where(free, dist - GRID_CM * math.sqrt(0.5), 0.0)
        #: the lower bounds, row i (x) by column j (y), flattened
        self.grid = np.ascontiguousarray(np.maximum(bound, 0.0).ravel())
        self.cells: list[float] = self.grid.tolist()
        #: (x0, y0, nx, ny, spacing) for the compiled look-up
        self.frame = np.array([x0, y0, self.nx, self.ny, GRID_CM], dtype=np.float64)

    @classmethod
    def of(cls, arena: Arena, wall_radius_cm: float) -> Clearance:
        """The clearance grid of ``arena``'s geometry, built once per process."""
        key = (
            wall_radius_cm,
            tuple(map(tuple, arena.enclosure)),
            tuple(tuple(map(tuple, p)) for p in arena.solid_polygons()),
        )
        grid = _cache.get(key)
        if grid is None:
            if len(_cache) >= _CACHE_SIZE:
                _cache.pop(next(iter(_cache)))
            grid = _cache[key] = cls(arena, wall_radius_cm)
        return grid

    def at(self, x: float, y: float) -> float:
        """A lower bound of the clearance (cm) at (x, y); 0 off the grid."""
        i = int((x - self.x0) / GRID_CM + 0.5)
        j = int((y - self.y0) / GRID_CM + 0.5)
        if 0 <= i < self.nx and 0 <= j < self.ny and x >= self.x0 and y >= self.y0:
            return self.cells[i * self.ny + j]
        return 0.0




def _edge_samples(a, b, radius: float) -> list[tuple[float, float, float]]:
    """Points from ``a`` to ``b`` (both included) at most :data:`OUTLINE_SPACING_CM` apart."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    pieces = max(1, math.ceil(length / OUTLINE_SPACING_CM))
    keep = radius + 0.5 * length / pieces  # any point of the edge is this near a sample
    return [
        (a[0] + (b[0] - a[0]) * k / pieces, a[1] + (b[1] - a[1]) * k / pieces, keep)
        for k in range(pieces + 1)
    ]


def outline_samples(shapes) -> tuple[np.ndarray, np.ndarray]:
    """Points along the edges of convex ``shapes``: (samples, edges).

    ``samples``: (x, y, keep) rows, cm in the body frame. ``edges``: one row per edge, (x, y,
    radius, first, stop): its midpoint, the radius about it that covers its samples with their
    keeps, and its rows of ``samples``.

    A shape (a polygon or a segment, with its radius) touches a solid only where a point of its
    edge comes within its radius of it. Every point of an edge lies within half the samples'
    spacing of a sample, and a distance changes by at most the distance moved, so a shape is
    clear of every solid by ``d`` if each of its samples is clear by ``keep + d`` (and an edge is
    if its midpoint is clear by ``radius + d``). A solid reaching the edge's interior between two
    samples (an arena's corner, concave from inside) is covered the same way. A solid wholly
    inside a shape touches no edge: it would have had to cross one while the shape moved, and the
    solver checks the samples after every substep against the most any point moved in it
    (:mod:`nxtsim.sim.freesolver`).
    """
    rows: list[tuple[float, float, float]] = []
    edges: list[tuple[float, float, float, int, int]] = []
    for shape in shapes:
        if isinstance(shape, pymunk.Segment):
            ends = [(tuple(shape.a), tuple(shape.b))]
        else:
            corners = [tuple(v) for v in shape.get_vertices()]
            ends = [(c, corners[(i + 1) % len(corners)]) for i, c in enumerate(corners)]
        for a, b in ends:
            samples = _edge_samples(a, b, shape.radius)
            mx, my = 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])
            cover = max(math.hypot(x - mx, y - my) + keep for x, y, keep in samples)
            edges.append((mx, my, cover, len(rows), len(rows) + len(samples)))
            rows += samples
    return np.array(rows, dtype=np.float64), np.array(edges, dtype=np.float64)
