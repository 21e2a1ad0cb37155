"""Ground-truth reachability: numerical IK on the three arm joints plus collision checks.

`reachable(base_pose)`: with the base fixed, is there a collision-free configuration within the
joint limits that puts the fingertip midpoint within 0.1 m of the goal? Solved by projected
Levenberg-Marquardt from 27 starts spread over the joint box (vectorised over starts and poses),
then collision-checking the converged solutions in order of error.

`path_reachable(base_pose)`: the same, with a collision-free path from the stowed arm made of the
environment's own arm actions (so the path is one the agent could execute), of at most
MAX_ARM_STEPS steps. `plan_arm` returns that path as action indices (the expert's arm stage).

`reachability_map` evaluates both over a grid of base positions, with the best of a few yaws
around the one that aims the arm's plane at the goal.
"""
from __future__ import annotations

import itertools
from collections import deque

import numpy as np

from mmdirector.sim import actions, robot

TOLERANCE = 0.1
_A, _B = robot.UPPER_ARM[0], robot.UPPER_ARM[2]
_H1, _H2 = robot.HAND[0], robot.HAND[2]


def _planar_fk_and_jacobian(q):
    """In-plane fingertip (x, z) and its Jacobian wrt (lift, flex, wrist). q: (N, 3)."""
    t1 = -q[:, 1]
    psi = -(q[:, 1] + q[:, 2])
    c1, s1, cp, sp = np.cos(t1), np.sin(t1), np.cos(psi), np.sin(psi)
    fx = robot.FLEX_OFFSET[0] + _A * c1 + _B * s1 + _H1 * cp + _H2 * sp
    fz = robot.LIFT_Z + q[:, 0] + (-_A * s1 + _B * c1) + (-_H1 * sp + _H2 * cp)
    d1 = np.stack([-_A * s1 + _B * c1, -_A * c1 - _B * s1], -1)  # dF/dtheta1
    dp = np.stack([-_H1 * sp + _H2 * cp, -_H1 * cp - _H2 * sp], -1)  # dF/dpsi
    jac = np.stack([np.broadcast_to([0.0, 1.0], d1.shape), -(d1 + dp), -dp], -1)  # (N, 2, 3)
    return np.stack([fx, fz], -1), jac


def _ik_starts():
    grid = [np.linspace(lo + 0.15 * (hi - lo), hi - 0.15 * (hi - lo), 3)
            for lo, hi in zip(robot.JOINT_LOW, robot.JOINT_HIGH)]
    return np.array(list(itertools.product(*grid)))  # (27, 3)


IK_STARTS = _ik_starts()


def solve_ik(targets, iterations=40):
    """Projected Levenberg-Marquardt for in-plane targets.

    targets: (P, 2) fingertip (x, z) in the base frame's sagittal plane.
    Returns q (P, S, 3) and in-plane error (P, S) for the S = 27 starts.
    """
    targets = np.asarray(targets, dtype=np.float64)
    P, S = len(targets), len(IK_STARTS)
    q = np.tile(IK_STARTS, (P, 1))  # (P*S, 3)
    tgt = np.repeat(targets, S, axis=0)
    lam = np.full(P * S, 1e-2)
    eye = np.eye(3)
    f, jac = _planar_fk_and_jacobian(q)
    err = np.linalg.norm(f - tgt, axis=-1)
    for _ in range(iterations):
        r = f - tgt  # (N, 2)
        jt = np.swapaxes(jac, 1, 2)
        lhs = jt @ jac + lam[:, None, None] * eye
        step = -np.linalg.solve(lhs, (jt @ r[..., None]))[..., 0]
        q_new = np.clip(q + step, robot.JOINT_LOW, robot.JOINT_HIGH)
        f_new, jac_new = _planar_fk_and_jacobian(q_new)
        err_new = np.linalg.norm(f_new - tgt, axis=-1)
        better = err_new < err
        q = np.where(better[:, None], q_new, q)
        f = np.where(better[:, None], f_new, f)
        jac = np.where(better[:, None, None], jac_new, jac)
        err = np.where(better, err_new, err)
        lam = np.where(better, lam * 0.3, lam * 4.0).clip(1e-6, 1e3)
    return q.reshape(P, S, 3), err.reshape(P, S)


def aim_yaw(position, goal):
    """The yaw that puts the goal in the arm's sagittal plane (y = 0.078 in the base frame)."""
    d = np.hypot(goal[0] - position[0], goal[1] - position[1])
    bearing = np.arctan2(goal[1] - position[1], goal[0] - position[0])
    return bearing - np.arcsin(np.clip(robot.FLEX_OFFSET[1] / np.maximum(d, 1e-6), -1, 1))


def aim_error(pose, goal):
    """The base's yaw minus aim_yaw, wrapped to [-pi, pi) (radians; positive: turned left of the
    aim). pose: (..., 3) base poses (x, y, yaw)."""
    pose = np.asarray(pose, dtype=float)
    return robot.wrap_angle(pose[..., 2] - aim_yaw(np.moveaxis(pose[..., :2], -1, 0), goal))


class ReachabilityOracle:
    def __init__(self, world, tolerance=TOLERANCE):
        self.world = world
        self.goal = world.goal
        self.tolerance = float(tolerance)
        k = [np.arange(np.ceil((lo - s) / st - 1e-9), np.floor((hi - s) / st + 1e-9) + 1)
             for lo, hi, s, st in zip(robot.JOINT_LOW, robot.JOINT_HIGH, robot.STOWED, actions.ARM_STEP)]
        lattice = np.array(list(itertools.product(*k)), dtype=np.int64)  # (L, 3) lattice offsets
        q = robot.STOWED + lattice * actions.ARM_STEP
        _, elbow, tip = robot.arm_points(q)
        ok = np.minimum(elbow[:, 2], tip[:, 2]) >= robot.MIN_HAND_Z
        self.lattice, self.lattice_q, self.lattice_tip = lattice[ok], q[ok], tip[ok]
        self._index = {tuple(v): i for i, v in enumerate(self.lattice)}

    def on_lattice(self, offset) -> bool:
        """Is the lattice offset (3,) from the stowed arm one of the oracle's configurations (inside
        the joint limits, elbow and fingertips above the floor limit)?"""
        return tuple(np.asarray(offset, dtype=np.int64).tolist()) in self._index

    # ------------------------------------------------------------------------ single poses
    def ik(self, base_pose, collision_free=True):
        """IK solutions from base_pose, best first: (q (S, 3), error to the goal (S,) in metres).

        With collision_free, only configurations that do not touch the scene are returned.
        """
        q, err = self._solve(np.asarray(base_pose, dtype=np.float64)[None])
        q, err = q[0], err[0]
        order = np.argsort(err)
        q, err = q[order], err[order]
        if collision_free and self.world.scene_body is not None:
            keep = [i for i in range(len(q)) if err[i] <= self.tolerance and not self.world.collides(base_pose, q[i])]
            q, err = q[keep], err[keep]
        return q, err

    def _solve(self, poses):
        """IK from base poses (N, 3) for the goal: q (N, S, 3) and the fingertip's 3-D error to the
        goal (N, S) for the S starts (the in-plane error with the goal's offset from the arm's plane)."""
        g = robot.world_to_base(poses, self.goal)
        q, err = solve_ik(np.stack([g[:, 0], g[:, 2]], -1))
        return q, np.sqrt(err ** 2 + (g[:, 1] - robot.FLEX_OFFSET[1])[:, None] ** 2)

    def reachable(self, base_pose) -> bool:
        """Is there a collision-free IK solution within tolerance from base_pose?"""
        return bool(self.reachable_many(base_pose)[0])

    def reachable_many(self, base_poses, chunk=4096) -> np.ndarray:
        """`reachable` for many base poses, (N, 3) -> (N,) bool: one vectorised IK over all of
        them, collision checks only where a solution is in tolerance, best first, until one is
        free (12x faster than `ik` one pose at a time: benchmarks/oracle_batch.py)."""
        poses = np.asarray(base_poses, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(poses), bool)
        free = self.world.scene_body is None
        for lo in range(0, len(poses), chunk):
            part = poses[lo:lo + chunk]
            q, err = self._solve(part)
            for n in np.flatnonzero((err <= self.tolerance).any(-1)):
                ok = np.flatnonzero(err[n] <= self.tolerance)
                out[lo + n] = free or any(not self.world.collides(part[n], q[n, i])
                                          for i in ok[np.argsort(err[n, ok])])
        return out

    def plan_arm(self, base_pose, max_steps=actions.MAX_ARM_STEPS, margin=0.0, start=None):
        """Shortest collision-free path of arm actions from the stowed pose (or from `start`, a
        lattice offset from it, (3,) integers: `actions.lattice_offset(q)`) to a lattice
        configuration within tolerance - margin of the goal; action indices ([] if start is
        one), or None."""
        base_pose = np.asarray(base_pose, dtype=np.float64)
        origin = np.zeros(3, np.int64) if start is None else np.asarray(start, dtype=np.int64)
        if not self.on_lattice(origin):
            raise ValueError(f"start {origin.tolist()} is not a lattice configuration (joint limits, floor limit)")
        first = self._index[tuple(origin.tolist())]
        g = robot.world_to_base(base_pose, self.goal)
        err = np.linalg.norm(self.lattice_tip - g, axis=-1)
        goals = np.flatnonzero(err <= self.tolerance - margin)
        if not len(goals):
            return None
        steps = np.abs(self.lattice[goals] - origin).max(-1)
        goals = goals[np.lexsort((err[goals], steps))]
        free = self.world.scene_body is None
        if not free and self._node_collides(base_pose, first):
            return None
        # Straight (Chebyshev) paths first: every joint moves towards its target each step.
        for gi in goals[:40]:
            if abs(self.lattice[gi] - origin).max() > max_steps:
                break
            path = self.straight_path(gi, origin)
            if path is not None and (free or self._path_free(base_pose, path)):
                return self._to_actions(path)
        return None if free else self._bfs(base_pose, set(goals.tolist()), max_steps, first)

    def path_reachable(self, base_pose, max_steps=actions.MAX_ARM_STEPS) -> bool:
        return self.plan_arm(base_pose, max_steps) is not None

    def straight_path(self, goal_index, origin=None):
        """Lattice node indices of the straight (Chebyshev) path, every joint stepping towards its
        target, from `origin` (a lattice offset, default the stowed arm) to lattice node
        `goal_index`; None if it passes below the hand's floor limit. Collisions unchecked."""
        cur = np.zeros(3, np.int64) if origin is None else np.array(origin, dtype=np.int64)
        target = self.lattice[goal_index]
        path = [self._index[tuple(cur)]]
        while np.any(cur != target):
            cur = cur + np.sign(target - cur)
            node = self._index.get(tuple(cur))
            if node is None:  # passes below the floor limit
                return None
            path.append(node)
        return path

    def _node_collides(self, base_pose, node):
        return self.world.collides(base_pose, self.lattice_q[node])

    def _edge_collides(self, base_pose, a, b):
        qa, qb = self.lattice_q[a], self.lattice_q[b]
        n = 3  # as the environment's ARM_SUBSTEPS
        return any(self.world.collides(base_pose, qa + f * (qb - qa)) for f in np.linspace(0, 1, n + 1)[1:])

    def _path_free(self, base_pose, path):
        return not any(self._edge_collides(base_pose, a, b) for a, b in zip(path[:-1], path[1:]))

    def _bfs(self, base_pose, goals, max_steps, first):
        moves = actions.LATTICE[actions.GROUP == actions.ARM]
        moves = moves[np.any(moves != 0, axis=1)]
        parent = {first: None}
        frontier = deque([(first, 0)])
        while frontier:
            node, depth = frontier.popleft()
            if node in goals:
                path = [node]
                while parent[path[-1]] is not None:
                    path.append(parent[path[-1]])
                return self._to_actions(path[::-1])
            if depth == max_steps:
                continue
            for m in moves:
                nxt = self._index.get(tuple(self.lattice[node] + m))
                if nxt is None or nxt in parent or self._edge_collides(base_pose, node, nxt):
                    continue
                parent[nxt] = node
                frontier.append((nxt, depth + 1))
        return None

    def _to_actions(self, path):
        return [actions.arm_action_for(self.lattice[b] - self.lattice[a]) for a, b in zip(path[:-1], path[1:])]

    # ------------------------------------------------------------------------------- maps
    def reachability_map(self, resolution=0.05, yaw_offsets=(-0.16, -0.08, 0.0, 0.08, 0.16), path=True,
                         progress=False):
        """Reachability over a grid of base positions (best of a few yaws per cell).

        Returns a dict: xs (X,), ys (Y,), free (Y, X) bool (base with stowed arm collision-free),
        reachable (Y, X) bool, path_reachable (Y, X) bool, yaw (Y, X) the best yaw found.
        """
        (x0, x1), (y0, y1) = self.world.scene.bounds
        xs = np.arange(x0, x1 + 1e-9, resolution)
        ys = np.arange(y0, y1 + 1e-9, resolution)
        X, Y = np.meshgrid(xs, ys)
        free = np.ones(X.shape, bool)
        reach = np.zeros(X.shape, bool)
        preach = np.zeros(X.shape, bool)
        best_yaw = np.full(X.shape, np.nan)
        near = np.hypot(X - self.goal[0], Y - self.goal[1]) < 0.9
        cells = list(zip(*np.nonzero(near)))
        if self.world.scene_body is not None:
            for i, j in np.ndindex(X.shape):
                yaw = aim_yaw((X[i, j], Y[i, j]), self.goal)
                free[i, j] = not self.world.collides((X[i, j], Y[i, j], yaw), robot.STOWED)
        # every (cell, yaw) near the goal through the vectorised oracle; paths planned per reachable pose
        poses = np.array([(X[i, j], Y[i, j], aim_yaw((X[i, j], Y[i, j]), self.goal) + o)
                          for i, j in cells for o in yaw_offsets]).reshape(-1, 3)
        if len(poses):
            ok = self.reachable_many(poses)
            it = range(len(cells))
            if progress:
                from tqdm import tqdm
                it = tqdm(it, desc=f"reachability map {self.world.scene.name}", leave=False)
            no = len(yaw_offsets)
            for c in it:
                i, j = cells[c]
                for k in range(no):
                    pose = poses[c * no + k]
                    if not ok[c * no + k]:
                        continue
                    reach[i, j] = True
                    if not path or self.path_reachable(pose):
                        preach[i, j] = True
                        best_yaw[i, j] = pose[2]
                        break
                    if np.isnan(best_yaw[i, j]):
                        best_yaw[i, j] = pose[2]
        return {"xs": xs, "ys": ys, "free": free, "reachable": reach & free,
                "path_reachable": preach & free, "yaw": best_yaw}
