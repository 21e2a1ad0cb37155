"""Base path planning for the expert: a clearance grid of the scene and A* on it.

The robot's body (base, torso, head and the folded upper arm) fits in a vertical cylinder of
radius robot.BASE_RADIUS, so the planner works in (x, y): the clearance of a point is its distance
to the nearest obstacle footprint minus the base radius (negative inside the inflated obstacle).
Only the stowed hand sticks out of that cylinder (0.38 m forward at 0.65-0.69 m height); the
expert checks every step with the world's exact collision query, so the grid need not model it.

Footprints are the convex hulls of the obstacles' shapes projected on the floor (exact for boxes,
the hull of the two end discs for a leaning cylinder such as the stick).
"""
from __future__ import annotations

import heapq
import math

import numpy as np

from mmdirector.sim import robot

ROBOT_TOP = 1.10  # [m] the head's top; obstacles entirely above it cannot touch the robot
HARD_CLEARANCE = 0.04  # [m] a path never comes closer to an obstacle than this
SOFT_CLEARANCE = 0.25  # [m] below this a path pays a penalty, so it keeps a comfortable distance
CLEARANCE_WEIGHT = 3.0


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _shape_points(obstacle):
    """Points (P, 3) in the world whose convex hull is the obstacle."""
    if obstacle.kind == "box":
        local = np.array(np.meshgrid(*[(-s, s) for s in obstacle.size])).reshape(3, -1).T
    elif obstacle.kind == "cylinder":
        radius, length = obstacle.size
        a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([radius * np.cos(a), radius * np.sin(a)], -1)
        local = np.concatenate([np.c_[ring, np.full(24, -length / 2)], np.c_[ring, np.full(24, length / 2)]])
    else:
        raise ValueError(f"planner: unknown obstacle kind {obstacle.kind!r}")
    return local @ _quat_matrix(obstacle.quaternion).T + np.asarray(obstacle.position)


def _convex_hull(points):
    """Counter-clockwise convex hull (K, 2) of 2-D points (monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))

    def turns_left(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]) > 0

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and not turns_left(out[-2], out[-1], p):
                out.pop()
            out.append(p)
        return out[:-1]
    return np.array(half(pts) + half(pts[::-1]))


def footprints(scene):
    """Floor footprints of the scene's obstacles that can touch the robot: list of (K, 2) CCW polygons."""
    polys = []
    for o in scene.obstacles:
        pts = _shape_points(o)
        if pts[:, 2].min() < ROBOT_TOP:
            polys.append(_convex_hull(pts[:, :2]))
    return polys


def polygon_distance(points, poly):
    """Distance (P,) from points (P, 2) to a CCW convex polygon (K, 2); 0 inside."""
    a, b = poly, np.roll(poly, -1, axis=0)  # (K, 2) edges a -> b
    ab = b - a
    ap = points[:, None, :] - a[None]  # (P, K, 2)
    t = np.clip((ap * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)  # (P, K)
    d = np.linalg.norm(ap - t[..., None] * ab, axis=-1).min(-1)
    inside = (ab[None, :, 0] * ap[..., 1] - ab[None, :, 1] * ap[..., 0] >= 0).all(-1)
    return np.where(inside, 0.0, d)


def nearest_obstacle_point(polys, point):
    """The closest point (2,) on any footprint to `point` (2,), or None without obstacles."""
    best, best_d = None, np.inf
    p = np.asarray(point, dtype=np.float64)
    for poly in polys:
        a, b = poly, np.roll(poly, -1, axis=0)
        ab = b - a
        t = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        q = a + t[:, None] * ab  # (K, 2) closest point on each edge
        d = np.linalg.norm(q - p, axis=-1)
        if d.min() < best_d:
            best, best_d = q[d.argmin()], d.min()
    return best


class ClearanceGrid:
    """Base clearance over the scene's bounds.

    xs (X,), ys (Y,) cell centres; clearance (Y, X) [m] = distance to the nearest footprint minus
    the base radius (+inf in a scene without obstacles). Cells outside the bounds do not exist.
    """

    def __init__(self, scene, resolution=0.05):
        self.scene = scene
        self.resolution = float(resolution)
        self.polygons = footprints(scene)
        (x0, x1), (y0, y1) = scene.bounds
        self.xs = np.arange(x0, x1 + 1e-9, self.resolution)
        self.ys = np.arange(y0, y1 + 1e-9, self.resolution)
        X, Y = np.meshgrid(self.xs, self.ys)
        self.clearance = self.clearance_at(np.stack([X.ravel(), Y.ravel()], -1)).reshape(X.shape)

    def clearance_at(self, points):
        """Clearance (P,) [m] of base positions (P, 2), computed exactly from the footprints."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        if not self.polygons:
            return np.full(len(points), np.inf)
        d = np.min([polygon_distance(points, poly) for poly in self.polygons], axis=0)
        return d - robot.BASE_RADIUS

    def in_bounds(self, points):
        points = np.atleast_2d(points)
        (x0, x1), (y0, y1) = self.scene.bounds
        return (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0) & (points[:, 1] <= y1)

    def cells(self, points):
        """Rows (P,) and columns (P,) of the cells containing points (P, 2), clipped to the grid."""
        points = np.atleast_2d(points)
        i = np.clip(np.rint((points[:, 1] - self.ys[0]) / self.resolution), 0, len(self.ys) - 1).astype(int)
        j = np.clip(np.rint((points[:, 0] - self.xs[0]) / self.resolution), 0, len(self.xs) - 1).astype(int)
        return i, j

    def cell(self, point):
        """(row, column) of the cell containing a point (2,)."""
        i, j = self.cells(point)
        return int(i[0]), int(j[0])

    def centre(self, i, j):
        return np.array([self.xs[j], self.ys[i]])

    def cost_field(self, rng=None, noise=0.0, noise_scale=0.6):
        """Per-cell cost multiplier (Y, X) >= 1: clearance penalty plus, with `rng`, a smooth
        random field of amplitude `noise` and length scale `noise_scale` [m] (path variety)."""
        c = np.clip((SOFT_CLEARANCE - self.clearance) / SOFT_CLEARANCE, 0.0, 1.0)
        cost = 1.0 + CLEARANCE_WEIGHT * c ** 2
        if rng is not None and noise > 0:
            cost = cost + noise * smooth_noise(rng, self.xs, self.ys, noise_scale)
        return cost


def smooth_noise(rng, xs, ys, scale):
    """Values in [0, 1] (Y, X): uniform noise on a coarse lattice of spacing `scale`, bilinearly
    interpolated to the cell centres xs (X,), ys (Y,)."""
    gx = np.arange(xs[0], xs[-1] + scale, scale)
    gy = np.arange(ys[0], ys[-1] + scale, scale)
    coarse = rng.uniform(0.0, 1.0, (len(gy), len(gx)))
    fx = np.clip((xs - gx[0]) / scale, 0, len(gx) - 1.000001)
    fy = np.clip((ys - gy[0]) / scale, 0, len(gy) - 1.000001)
    jx, iy = fx.astype(int), fy.astype(int)
    tx, ty = (fx - jx)[None, :], (fy - iy)[:, None]
    c00, c01 = coarse[iy][:, jx], coarse[iy][:, jx + 1]
    c10, c11 = coarse[iy + 1][:, jx], coarse[iy + 1][:, jx + 1]
    return (c00 * (1 - tx) + c01 * tx) * (1 - ty) + (c10 * (1 - tx) + c11 * tx) * ty


def astar(grid: ClearanceGrid, start, goal, cost=None):
    """Cheapest 8-connected cell path from the cell of `start` (2,) to that of `goal` (2,).

    A move into a cell costs its length times the cell's cost (>= 1, so the Euclidean heuristic is
    admissible); cells with clearance below HARD_CLEARANCE are blocked, except the start cell
    (the robot may begin close to an obstacle). Returns cell centres (N, 2), or None.
    """
    cost = grid.cost_field() if cost is None else cost
    rows, cols = cost.shape
    blocked = grid.clearance < HARD_CLEARANCE
    s, g = grid.cell(start), grid.cell(goal)
    if blocked[g]:
        return None
    res = grid.resolution
    moves = [(di, dj, res * math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    cost_l, blocked_l = cost.tolist(), blocked.tolist()
    gi, gj = g

    def h(i, j):
        return res * math.hypot(i - gi, j - gj)

    best = {s: 0.0}
    parent = {s: None}
    frontier = [(h(*s), 0.0, s)]
    while frontier:
        _, d, node = heapq.heappop(frontier)
        if node == g:
            path = [node]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return np.array([grid.centre(i, j) for i, j in path[::-1]])
        if d > best[node]:
            continue
        i, j = node
        for di, dj, length in moves:
            ni, nj = i + di, j + dj
            if not (0 <= ni < rows and 0 <= nj < cols) or blocked_l[ni][nj]:
                continue
            nd = d + length * cost_l[ni][nj]
            if nd < best.get((ni, nj), np.inf):
                best[(ni, nj)] = nd
                parent[(ni, nj)] = node
                heapq.heappush(frontier, (nd + h(ni, nj), nd, (ni, nj)))
    return None


def segment_cost(grid: ClearanceGrid, cost, a, b):
    """Cost of the straight segment a -> b (2,) under `cost` (Y, X); inf if it leaves the free space."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (grid.resolution / 2))) + 1)
    i, j = grid.cells(a + np.linspace(0, 1, n)[1:, None] * (b - a))  # samples after a
    if (grid.clearance[i, j] < HARD_CLEARANCE).any():
        return np.inf
    return np.linalg.norm(b - a) / (n - 1) * float(cost[i, j].sum())


def shortcut(grid: ClearanceGrid, path, cost):
    """Waypoints (M, 2) from a cell path (N, 2): greedily replace stretches of the path by straight
    segments that stay in free space and cost no more than the stretch they replace."""
    along = [0.0]
    for a, b in zip(path[:-1], path[1:]):
        along.append(along[-1] + segment_cost(grid, cost, a, b))
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and segment_cost(grid, cost, path[i], path[j]) > along[j] - along[i] + 1e-9:
            j -= 1
        out.append(path[j])
        i = j
    return np.array(out)
