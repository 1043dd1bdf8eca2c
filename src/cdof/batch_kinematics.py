"""Kinematics of many configurations at once, in numpy (the scan's hot path).

:mod:`cdof.kinematics` evaluates one configuration through Pinocchio; a workspace
scan needs tens of thousands, so this module copies the tree's constant data out
of the Pinocchio model once (:class:`TreeLayout`) and then evaluates forward
kinematics, joint screws, loop frames and closure errors for a whole batch of
configurations with array operations, with no per-joint Python objects per
configuration. It agrees with :mod:`cdof.kinematics` to rounding (tested).

Configurations here are *joint values* ``x`` of shape (B, nv): one angle [rad] or
displacement [m] per movable joint, in Pinocchio's velocity order (a continuous
joint's angle instead of its (cos, sin) pair).

How the work is laid out (the cost is numpy's per-call overhead and temporaries,
not arithmetic, so every step is a few large operations):

* the bodies are renumbered *level by level* (all bodies at depth 1, then depth 2...,
  siblings apart so that a level's parents are consecutive), and the frames are
  stored joint-major, ``(nj, B, 3, 5)``: rotation, origin and joint axis in the world;
* each joint's local transform is *linear* in ``(1, sin q, 1 - cos q, d)``, so all of
  them are one matrix product of those coefficients with a constant table;
* a level is then one product ``parent frame (3x4) @ local transform (4x5)``, written
  in place; the loop frames are one more product;
* the closure Jacobian multiplies each loop type's rate rows
  (:meth:`cdof.joints.LoopType.closure`, 12 per row) with the twists of the joints
  the loop depends on, gathered in one indexing operation (:func:`closure_residual_and_jacobian`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import joints
from .kinematics import kinematics_at, skew
from .model import Mechanism

#: The twist components ``(v_O ; omega)`` in the order of the rate rows' ``(v ; omega)``
#: (twists are stored ``(omega ; v_O)``).
_RATE_COMPONENTS = np.array([3, 4, 5, 0, 1, 2])
#: Flat positions of a skew matrix's six entries and the components (and signs) that fill them.
_SKEW_AT, _SKEW_FROM, _SKEW_SIGN = (np.array([1, 2, 3, 5, 6, 7]), np.array([2, 1, 2, 0, 1, 0]),
                                    np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0]))


@dataclass(frozen=True)
class KernelPlan:
    """Index and coefficient tables of :func:`forward` and :func:`closure_residual_and_jacobian`.

    Attributes:
        order: (nj,) the body at each position of the level order (``order[0] = 0``, the base).
        position: (nj,) each body's position in the level order.
        vpos: (nv,) each velocity index's twist row (its body's position - 1).
        table: (nv, 4, 20) per joint (level order), the local transform ``[M | t | a ; 0 0 0 1 0]``
            (4x5, rows of the parent frame) as the combination with coefficients
            ``(1, sin q, 1 - cos q, d)`` of four constant matrices.
        first: positions ``1..first-1`` are the depth-1 joints (their parent is the base).
        steps: per deeper level, ``(start, stop, parents)``: positions ``start..stop-1`` and
            their parents' positions, a slice where consecutive, else an index array.
        twist_table: (nv, 12, 6) per joint, its unit twist ``(omega ; v_O)`` from ``(a ; o a^T)``,
            its world axis ``a`` and the outer product of its body origin ``o`` with it.
        revolute, prismatic: (nv,) floats in level order; revolute_only: no prismatic joint.
        loop_pos: (2 nl,) positions of the predecessor bodies, then of the successor bodies.
        loop_H: (2 nl, 4, 4) homogeneous loop frames in their bodies.
        compact: (nl + nc, c) :func:`loop_columns`.
        gather_full, gather_compact: (nl, 12, nv), (nl, 12, c) flat indices into the twist
            buffer (B, (nv + 1) * 6) that give each loop's columns of ``(v_O ; omega)`` on its
            predecessor side, then its successor side, zero where the joint is not on that
            side's path (:func:`_twist_gather`).
        coupling_full, coupling_compact: (2, nc) the columns of each coupling's joint and leader.
        group_rows: per loop group, the residual rows of its loops (a slice when consecutive).
        position_rows: per loop group, how many leading rows of its type are lengths (the
            only rows that depend on the loop points' velocities).
    """

    order: np.ndarray
    position: np.ndarray
    vpos: np.ndarray
    table: np.ndarray
    first: int
    steps: tuple
    twist_table: np.ndarray
    revolute: np.ndarray
    prismatic: np.ndarray
    revolute_only: bool
    loop_pos: np.ndarray
    loop_H: np.ndarray
    compact: np.ndarray
    gather_full: np.ndarray
    gather_compact: np.ndarray
    coupling_full: np.ndarray
    coupling_compact: np.ndarray
    group_rows: tuple
    position_rows: tuple


@dataclass(frozen=True)
class TreeLayout:
    """Constant data of a mechanism's tree and loops, copied from Pinocchio once.

    Attributes:
        nv: number of movable joints (= velocity dimension).
        parent: (nj,) parent body of each body (body 0 = base), Pinocchio order.
        placement_R, placement_p: (nj, 3, 3), (nj, 3): joint placement in the parent body frame.
        axis: (nj, 3) joint axis in its own frame.
        prismatic: (nj,) bool.
        ancestors: (nj, nv) bool, True where joint k lies on the path from the base to body i.
        loop_pred_body, loop_succ_body: (nl,) bodies of each loop side.
        loop_pred_R, loop_pred_p, loop_succ_R, loop_succ_p: loop frames in their bodies.
        loop_types, loop_axis, loop_axis2, loop_perp: per-loop type and axes (loop frames).
        loop_offsets: first edge-velocity column of each loop.
        n_lambda: number of edge velocities.
        link_body, link_R, link_p: each link's body and its frame in that body.
        local_K, local_K2: (nj, 3, 3) ``placement_R [axis]x`` and ``placement_R [axis]x^2``;
        local_axis: (nj, 3) the axis in the parent frame; levels: joints by tree depth.
        loop_groups: the loops grouped by type (:func:`cdof.joints.type_groups`).
        coupling_joint, coupling_leader: (nc,) joint-value indices of each coupling's two joints.
        coupling_table: (nc, K) polynomial coefficients; coupling_wrap: (nc,) continuous followers;
        coupling_prismatic: (nc,) prismatic followers (their rows are lengths).
        constraint_rows: rows of each constraint, the loops then the couplings.
        plan: the kernels' index tables (:class:`KernelPlan`).
        cache: per free set, the Newton solver's set-up (:func:`solve_closure`).
    """

    nv: int
    parent: np.ndarray
    placement_R: np.ndarray
    placement_p: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    ancestors: np.ndarray
    loop_pred_body: np.ndarray
    loop_succ_body: np.ndarray
    loop_pred_R: np.ndarray
    loop_pred_p: np.ndarray
    loop_succ_R: np.ndarray
    loop_succ_p: np.ndarray
    loop_types: tuple[str, ...]
    loop_axis: np.ndarray
    loop_axis2: np.ndarray
    loop_perp: np.ndarray
    loop_offsets: np.ndarray
    n_lambda: int
    link_body: dict
    link_R: dict
    link_p: dict
    local_K: np.ndarray | None = None
    local_K2: np.ndarray | None = None
    local_axis: np.ndarray | None = None
    levels: tuple = ()
    loop_groups: tuple = ()
    coupling_joint: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    coupling_leader: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    coupling_table: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    coupling_wrap: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    coupling_prismatic: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    constraint_rows: tuple[int, ...] = ()
    plan: KernelPlan | None = field(default=None, repr=False, compare=False)
    cache: dict = field(default_factory=dict, repr=False, compare=False)


def tree_layout(mech: Mechanism) -> TreeLayout:
    """Copy the constant kinematic data of ``mech`` (every joint is 1-dof)."""
    model = mech.model
    nj = model.njoints
    if any(model.joints[i].nv != 1 for i in range(1, nj)):
        raise ValueError("tree_layout: every movable joint must have one degree of freedom")
    kin = kinematics_at(mech, mech.neutral())
    tw0 = kin.joint_twists  # (nv, 6) (omega ; v_O) in the world
    parent = np.array([int(model.parents[i]) for i in range(nj)])
    PR = np.zeros((nj, 3, 3))
    Pp = np.zeros((nj, 3))
    axis = np.zeros((nj, 3))
    prismatic = np.zeros(nj, dtype=bool)
    anc = np.zeros((nj, model.nv), dtype=bool)
    PR[0] = np.eye(3)
    for i in range(1, nj):
        jm = model.joints[i]
        M = model.jointPlacements[i]
        PR[i], Pp[i] = np.array(M.rotation), np.array(M.translation)
        k = jm.idx_v
        R = kin.joint_rotations[i]
        is_p = "Prismatic" in jm.shortname()
        prismatic[i] = is_p
        axis[i] = R.T @ (tw0[k, 3:] if is_p else tw0[k, :3])
        anc[i] = anc[parent[i]]
        anc[i, k] = True
    loops = mech.loops
    fr = mech.model.frames

    def frame_data(fid):
        f = fr[fid]
        return np.array(f.placement.rotation), np.array(f.placement.translation)

    pr, pp, sr, sp = [], [], [], []
    for lp in loops:
        a, b = frame_data(lp.pred_frame)
        c, d = frame_data(lp.succ_frame)
        pr.append(a)
        pp.append(b)
        sr.append(c)
        sp.append(d)
    nl = len(loops)
    cs = mech.couplings
    link_R = {n: np.array(fr[f].placement.rotation) for n, f in mech.link_frame.items()}
    link_p = {n: np.array(fr[f].placement.translation) for n, f in mech.link_frame.items()}
    lay = TreeLayout(
        nv=model.nv, parent=parent, placement_R=PR, placement_p=Pp, axis=axis, prismatic=prismatic,
        ancestors=anc,
        loop_pred_body=np.array([lp.pred_body for lp in loops], dtype=int),
        loop_succ_body=np.array([lp.succ_body for lp in loops], dtype=int),
        loop_pred_R=np.array(pr).reshape(nl, 3, 3), loop_pred_p=np.array(pp).reshape(nl, 3),
        loop_succ_R=np.array(sr).reshape(nl, 3, 3), loop_succ_p=np.array(sp).reshape(nl, 3),
        loop_types=tuple(lp.type for lp in loops),
        loop_axis=np.array([lp.axis for lp in loops]).reshape(nl, 3),
        loop_axis2=np.array([lp.axis2 if lp.axis2 is not None else np.zeros(3) for lp in loops]).reshape(nl, 3),
        loop_perp=np.array([lp.perp for lp in loops]).reshape(nl, 3, 2),
        loop_offsets=np.array([lp.lambda_offset for lp in loops], dtype=int),
        n_lambda=mech.n_lambda, link_body=dict(mech.link_body), link_R=link_R, link_p=link_p,
        levels=tuple(_levels(parent)), local_K=PR @ skew(axis), local_K2=PR @ skew(axis) @ skew(axis),
        local_axis=np.einsum("nij,nj->ni", PR, axis),
        loop_groups=tuple(joints.type_groups([lp.type for lp in loops])),
        coupling_joint=np.array([c.joint_v for c in cs], dtype=int),
        coupling_leader=np.array([c.leader_v for c in cs], dtype=int),
        coupling_table=joints.polynomial_table([c.polynomial for c in cs]),
        coupling_wrap=np.array([c.joint_continuous for c in cs], dtype=bool),
        coupling_prismatic=np.array([c.joint_prismatic for c in cs], dtype=bool),
        constraint_rows=tuple(lp.kind.rows for lp in loops) + (1,) * len(cs),
    )
    object.__setattr__(lay, "plan", _kernel_plan(lay))
    return lay


def _levels(parent: np.ndarray) -> list[np.ndarray]:
    """Joint indices grouped by depth in the tree (parents always in an earlier group)."""
    depth = np.zeros(len(parent), dtype=int)
    for i in range(1, len(parent)):
        depth[i] = depth[parent[i]] + 1
    return [np.nonzero(depth == d)[0] for d in range(1, depth.max(initial=0) + 1)]


#: A level whose parents split into more consecutive runs than this gathers them instead.
_MAX_RUNS = 3


def _kernel_plan(lay: TreeLayout) -> KernelPlan:
    """The level order, the local-transform table and the Jacobian's gather indices of ``lay``."""
    nj, nv = len(lay.parent), lay.nv
    assert lay.local_K is not None and lay.local_K2 is not None and lay.local_axis is not None
    order, position = [0], np.zeros(nj, dtype=int)
    first, steps = 1, []  # type: tuple[int, list[tuple]]
    for d, idx in enumerate(lay.levels):
        # siblings apart: every parent's first child, then every second child...: parents consecutive
        rank = {}
        seen: dict[int, int] = {}
        for i in idx:
            rank[int(i)] = seen.get(int(lay.parent[i]), 0)
            seen[int(lay.parent[i])] = rank[int(i)] + 1
        level = sorted((int(i) for i in idx), key=lambda i: (rank[i], position[lay.parent[i]], i))
        start = len(order)
        for i in level:
            position[i] = len(order)
            order.append(i)
        if d == 0:
            first = len(order)
            continue
        par = [int(position[lay.parent[i]]) for i in level]
        runs = [0] + [k for k in range(1, len(par)) if par[k] != par[k - 1] + 1] + [len(par)]
        if len(runs) - 1 <= _MAX_RUNS:
            for a, b in zip(runs[:-1], runs[1:]):
                steps.append((start + a, start + b, slice(par[a], par[a] + b - a)))
        else:
            steps.append((start, len(order), np.array(par)))
    order_a = np.array(order, dtype=int)
    body = order_a[1:]  # level positions 1..nv
    table = np.zeros((nv, 4, 4, 5))
    PR, pp, la = lay.placement_R[body], lay.placement_p[body], lay.local_axis[body]
    table[:, 0, :3, :3] = PR
    table[:, 0, :3, 3] = pp
    table[:, 0, :3, 4] = la
    table[:, 0, 3, 3] = 1.0
    table[:, 1, :3, :3] = lay.local_K[body]
    table[:, 2, :3, :3] = lay.local_K2[body]
    table[:, 3, :3, 3] = la
    pri = lay.prismatic[body].astype(float)
    twist_table = np.zeros((nv, 4, 3, 6))  # rows: a, then o_j a_k; columns: omega, v_O
    i3 = np.arange(3)
    twist_table[:, 0, i3, i3] = (1.0 - pri)[:, None]
    twist_table[:, 0, i3, 3 + i3] = pri[:, None]
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # (o x a)_i = o_j a_k - o_k a_j
        twist_table[:, 1 + j, k, 3 + i] = 1.0 - pri
        twist_table[:, 1 + k, j, 3 + i] = pri - 1.0
    nl = len(lay.loop_types)
    loop_H = np.zeros((2 * nl, 4, 4))
    loop_H[:, :3, :3] = np.concatenate([lay.loop_pred_R, lay.loop_succ_R])
    loop_H[:, :3, 3] = np.concatenate([lay.loop_pred_p, lay.loop_succ_p])
    loop_H[:, 3, 3] = 1.0
    vpos = position[1:] - 1  # velocity index k belongs to body k + 1
    compact = _loop_columns(lay)
    full = np.broadcast_to(np.arange(nv), (nl, nv))
    cj, cl = lay.coupling_joint, lay.coupling_leader
    ccols = compact[nl:]
    group_rows = []
    row0 = np.cumsum((0,) + lay.constraint_rows[:nl])
    for _, ids in lay.loop_groups:
        rows = np.concatenate([np.arange(row0[i], row0[i + 1]) for i in ids])
        consecutive = rows.size and np.array_equal(rows, np.arange(rows[0], rows[0] + rows.size))
        group_rows.append(slice(int(rows[0]), int(rows[0]) + rows.size) if consecutive else rows)
    return KernelPlan(
        order=order_a, position=position, vpos=vpos, table=table.reshape(nv, 4, 20), first=first,
        steps=tuple(steps), twist_table=twist_table.reshape(nv, 12, 6), revolute=1.0 - pri, prismatic=pri,
        revolute_only=not pri.any(), loop_pos=position[np.concatenate([lay.loop_pred_body, lay.loop_succ_body])],
        loop_H=loop_H, compact=compact, gather_full=_twist_gather(lay, full, vpos),
        gather_compact=_twist_gather(lay, compact[:nl], vpos),
        coupling_full=np.array([cj, cl], dtype=int).reshape(2, -1),
        coupling_compact=np.array([np.argmax(ccols == cj[:, None], axis=1), np.argmax(ccols == cl[:, None], axis=1)],
                                  dtype=int).reshape(2, -1),
        group_rows=tuple(group_rows), position_rows=tuple(_leading_position_rows(t) for t, _ in lay.loop_groups))


def _leading_position_rows(t) -> int:
    """Number of leading position rows of loop type ``t`` (its other rows must not be lengths)."""
    flags = t.position_rows
    k = flags.index(False) if False in flags else len(flags)
    if any(flags[k:]):
        raise ValueError(f"loop type {t.name}: its position part must come first")
    return k


def _twist_gather(lay: TreeLayout, cols: np.ndarray, vpos: np.ndarray) -> np.ndarray:
    """(nl, 12, c) flat indices into the twist buffer (B, (nv + 1) * 6) of each loop's columns
    ``cols`` (nl, c) (index ``nv``: padding): rows ``(v_O ; omega)`` of the joints on the
    predecessor's path, then on the successor's; the zero row ``nv`` elsewhere."""
    nv = lay.nv
    anc = np.concatenate([lay.ancestors, np.zeros((len(lay.parent), 1), dtype=bool)], axis=1)
    row = np.concatenate([vpos, [nv]])[cols]  # (nl, c) twist rows of the columns
    out = []
    for bodies in (lay.loop_pred_body, lay.loop_succ_body):
        on_path = np.take_along_axis(anc[bodies], cols, axis=1)  # (nl, c)
        r = np.where(on_path, row, nv)
        out.append(r[:, None, :] * 6 + _RATE_COMPONENTS[None, :, None])
    return np.concatenate(out, axis=1).reshape(len(cols), 12, cols.shape[1])


def joint_values_from_q(mech: Mechanism, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration (nq,) -> joint values (nv,) [rad or m]."""
    vals = mech.joint_values(q)
    return np.array([vals[n] for n in mech.movable_joints])


def q_from_joint_values(mech: Mechanism, x: np.ndarray) -> np.ndarray:
    """Joint values (nv,) -> Pinocchio configuration (nq,)."""
    return mech.with_joint_values(mech.neutral(), dict(zip(mech.movable_joints, map(float, x))))


class BatchState:
    """World data of a batch of configurations.

    Attributes (read-only; ``R``, ``p`` and ``twists`` made on first use):
        R, p: (B, nj, 3, 3), (B, nj, 3) body frames in the world [m], Pinocchio body order.
        twists: (B, nv, 6) unit joint twists ``(omega ; v_O)`` in the world, velocity order.
        pred_R, pred_p, succ_R, succ_p: (B, nl, 3, 3), (B, nl, 3) loop frames in the world.
        x: (B, nv) the joint values themselves (for the couplings), or None.

    Internally: ``frames`` (nj, B, 3, 5) rotation, origin and joint axis of every body in
    the level order of :class:`KernelPlan`; ``loop_frames`` (B, 2 nl, 3, 4) the predecessor
    then successor loop frames ``[R | p]``; ``twist_rows`` (B, nv + 1, 6) the twists in level
    order and a zero row, made when first read (a closure residual alone needs none).
    """

    def __init__(self, plan: KernelPlan, frames: np.ndarray, loop_frames: np.ndarray, x: np.ndarray | None,
                 twist_rows: np.ndarray | None = None):
        self.plan, self.frames, self.loop_frames, self.x = plan, frames, loop_frames, x
        self.nl = loop_frames.shape[1] // 2
        if twist_rows is not None:
            self.__dict__["twist_rows"] = twist_rows

    @cached_property
    def twist_rows(self) -> np.ndarray:
        return _twist_rows(self.plan, self.frames)

    @property
    def size(self) -> int:
        """Number of configurations B."""
        return int(self.loop_frames.shape[0])

    @cached_property
    def _world_frames(self) -> np.ndarray:
        return np.take(self.frames, self.plan.position, axis=0).transpose(1, 0, 2, 3)

    @property
    def R(self) -> np.ndarray:
        return self._world_frames[..., :3]

    @property
    def p(self) -> np.ndarray:
        return self._world_frames[..., 3]

    @cached_property
    def twists(self) -> np.ndarray:
        return np.take(self.twist_rows, self.plan.vpos, axis=1)

    @property
    def pred_R(self) -> np.ndarray:
        return self.loop_frames[:, :self.nl, :, :3]

    @property
    def pred_p(self) -> np.ndarray:
        return self.loop_frames[:, :self.nl, :, 3]

    @property
    def succ_R(self) -> np.ndarray:
        return self.loop_frames[:, self.nl:, :, :3]

    @property
    def succ_p(self) -> np.ndarray:
        return self.loop_frames[:, self.nl:, :, 3]


def forward(layout: TreeLayout, x: np.ndarray) -> BatchState:
    """Forward kinematics of a batch of joint values ``x`` (B, nv).

    Joints at the same depth of the tree are evaluated together, so the Python
    work grows with the depth of the tree, not with its number of joints: per level
    one stacked product ``[R | p] (3x4) @ [M | t | a ; 0 0 0 1 0] (4x5)`` of the parents'
    frames with the joints' local transforms, which are all made at once beforehand
    (:class:`KernelPlan`). A joint's axis in the world, ``R_parent @ a``, comes out of the
    same product, and with the body origin gives its twist.
    """
    plan = layout.plan
    assert plan is not None
    x = np.atleast_2d(np.asarray(x, dtype=float))
    B, nv = x.shape[0], layout.nv
    nj = nv + 1
    # the coefficients (1, sin q, 1 - cos q, d) of every joint, joint-major in level order
    xl = np.take(x.T, plan.order[1:] - 1, axis=0)  # (nv, B)
    C = np.empty((nv, B, 4))
    C[..., 0] = 1.0
    if plan.revolute_only:
        np.sin(xl, out=C[..., 1])
        np.cos(xl, out=C[..., 2])
        C[..., 3] = 0.0
    else:
        ang = xl * plan.revolute[:, None]
        np.sin(ang, out=C[..., 1])
        np.cos(ang, out=C[..., 2])
        np.multiply(xl, plan.prismatic[:, None], out=C[..., 3])
    np.subtract(1.0, C[..., 2], out=C[..., 2])
    H = np.matmul(C, plan.table).reshape(nv, B, 4, 5)  # local transforms, in the parent frames
    T = np.empty((nj, B, 3, 5))
    T[0] = _BASE_FRAME
    T[1:plan.first] = H[:plan.first - 1, :, :3]
    for start, stop, par in plan.steps:
        np.matmul(T[par, :, :, :4], H[start - 1:stop - 1], out=T[start:stop])
    nl2 = len(plan.loop_pos)
    LF = np.empty((B, nl2, 3, 4))
    if nl2:
        np.matmul(T[plan.loop_pos, :, :, :4], plan.loop_H[:, None], out=LF.transpose(1, 0, 2, 3))
    return BatchState(plan, T, LF, x)


def _twist_rows(plan: KernelPlan, T: np.ndarray) -> np.ndarray:
    """(B, nv + 1, 6) unit twists ``(omega ; v_O)`` in level order, then a zero row (the
    Jacobian's padding), from the frames ``T`` (nj, B, 3, 5) of :func:`forward`.

    Revolute ``(a ; o x a)``, prismatic ``(0 ; a)``, ``a`` the joint's world axis and ``o``
    its body's origin: both linear in ``(a ; o a^T)`` (12 numbers), one product with a
    constant (12, 6) table per joint.
    """
    nv, B = T.shape[0] - 1, T.shape[1]
    a, o = T[1:, :, :, 4], T[1:, :, :, 3]
    Q = np.empty((nv, B, 4, 3))
    Q[:, :, 0] = a
    np.matmul(o[..., :, None], a[..., None, :], out=Q[:, :, 1:])  # o a^T, faster than a broadcast here
    tw = np.empty((B, nv + 1, 6))
    tw[:, nv] = 0.0
    np.matmul(Q.reshape(nv, B, 12), plan.twist_table, out=tw.transpose(1, 0, 2)[:nv])
    return tw


_BASE_FRAME = np.concatenate([np.eye(3), np.zeros((3, 2))], axis=1)  # [R | p | a] of the base


def loop_motion_screws(layout: TreeLayout, st: BatchState) -> np.ndarray:
    """(B, n_lambda - nv, 6) world twists each loop joint allows (same bases as
    :func:`cdof.kinematics.loop_motion_screws_in_world`: each type's, :mod:`cdof.joints`)."""
    p = 0.5 * (st.pred_p + st.succ_p)
    return joints.motion_screws(layout.loop_groups, st.pred_R, p, st.succ_R, layout.loop_axis, layout.loop_axis2,
                                layout.loop_perp)


def edge_screws(layout: TreeLayout, st: BatchState) -> np.ndarray:
    """(B, n_lambda, 6): tree joint twists then loop motion screws."""
    return np.concatenate([st.twists, loop_motion_screws(layout, st)], axis=1)


def _loop_columns(layout: TreeLayout) -> np.ndarray:
    nl = len(layout.loop_types)
    used = [np.nonzero(layout.ancestors[layout.loop_pred_body[i]] | layout.ancestors[layout.loop_succ_body[i]])[0]
            for i in range(nl)]
    used += [np.array(sorted({int(j), int(k)})) for j, k in zip(layout.coupling_joint, layout.coupling_leader)]
    c = max((len(u) for u in used), default=0)
    out = np.full((len(used), max(c, 1)), layout.nv, dtype=int)
    for i, u in enumerate(used):
        out[i, :len(u)] = u
    out.flags.writeable = False
    return out


def loop_columns(layout: TreeLayout) -> np.ndarray:
    """(nl + nc, c) the tree joints each constraint depends on (padded with ``nv``): each
    loop's ancestors of its two sides, then each coupling's two joints (read-only, made once)."""
    return layout.plan.compact if layout.plan is not None else _loop_columns(layout)


def row_columns(layout: TreeLayout, cols: np.ndarray) -> np.ndarray:
    """(m, c) the compact columns (:func:`loop_columns`) of every closure row."""
    nl = len(layout.constraint_rows)
    if not nl:
        return np.zeros((0, cols.shape[1]), dtype=int)
    return np.repeat(cols, layout.constraint_rows, axis=0)


def coupling_velocity_rows(layout: TreeLayout, x: np.ndarray) -> np.ndarray:
    """(B, nc, n_lambda) the couplings' velocity rows ``e_joint - p'(x_leader) e_leader`` at ``x`` (B, nv)."""
    x = np.atleast_2d(x)
    cj, cl = layout.coupling_joint, layout.coupling_leader
    nc = len(cj)
    out = np.zeros((x.shape[0], nc, layout.n_lambda))
    if nc:
        _, dj, dl = joints.COUPLING.residual_and_slopes(x[:, cj], x[:, cl], layout.coupling_table,
                                                         layout.coupling_wrap, np.ones(nc))
        rows = np.arange(nc)
        out[:, rows, cj] += dj
        out[:, rows, cl] += dl
    return out


def _coupling_rows(layout: TreeLayout, x: np.ndarray, length_scale_m: float, r_out: np.ndarray,
                   J_out: np.ndarray | None, columns: np.ndarray) -> None:
    """Coupling residuals into ``r_out`` (B, nc) and, with ``J_out`` (B, nc, c) (zeroed), their
    Jacobian rows at the columns ``columns`` (2, nc) of each coupling's joint and leader."""
    cj, cl = layout.coupling_joint, layout.coupling_leader
    scale = np.where(layout.coupling_prismatic, length_scale_m, 1.0)
    r, dj, dl = joints.COUPLING.residual_and_slopes(x[:, cj], x[:, cl], layout.coupling_table,
                                                     layout.coupling_wrap, scale)
    r_out[...] = r
    if J_out is not None:
        rows = np.arange(len(cj))
        J_out[:, rows, columns[0]] += dj
        J_out[:, rows, columns[1]] += dl


def _skew_rows(p: np.ndarray) -> np.ndarray:
    """(B, n, 3) -> (B, n, 3, 3) cross-product matrices ``[p]x``."""
    S = np.zeros(p.shape[:-1] + (9,))
    S[..., _SKEW_AT] = p[..., _SKEW_FROM] * _SKEW_SIGN
    return S.reshape(p.shape[:-1] + (3, 3))


def closure_residual_and_jacobian(layout: TreeLayout, st: BatchState, length_scale_m: float,
                                  with_jacobian: bool = True, compact: np.ndarray | None = None):
    """Batched closure errors (B, m) and Jacobians (B, m, nv) d error / d x.

    The same residual as :func:`cdof.kinematics.closure_evaluation` (each loop
    type's rows from :mod:`cdof.joints`, then one row per coupling). Rows are
    grouped loop by loop in loop order; loops of one type are evaluated together.
    With ``compact`` (:func:`loop_columns`) the Jacobian is (B, m, c) over each
    constraint's own columns.

    The Jacobian is each type's rate rows ``G`` (B, n, rows, 12) along the loop points'
    velocities and the loop frames' angular velocities, moved to the joint twists'
    reference point (the world origin: ``v_p = v_O + omega x p``, so the rows along
    ``omega`` gain ``- G_v [p]x``), times the twists ``(v_O ; omega)`` of the joints on each
    side's path (B, n, 12, c), gathered in one step (:class:`KernelPlan`).
    """
    plan = layout.plan
    assert plan is not None
    L = length_scale_m
    B = st.size
    nl = len(layout.loop_types)
    nc = len(layout.coupling_joint)
    if compact is None:
        gather, ncol, ccols = plan.gather_full, layout.nv, plan.coupling_full
    elif compact is plan.compact or np.array_equal(compact, plan.compact):
        gather, ncol, ccols = plan.gather_compact, compact.shape[1], plan.coupling_compact
    else:
        gather, ncol = _twist_gather(layout, compact[:nl], plan.vpos), compact.shape[1]
        cc = compact[nl:]
        ccols = np.array([np.argmax(cc == layout.coupling_joint[:, None], axis=1),
                          np.argmax(cc == layout.coupling_leader[:, None], axis=1)], dtype=int).reshape(2, -1)
    groups = joints.closure_groups(layout.loop_groups, st.pred_R, st.pred_p, st.succ_R, st.succ_p, layout.loop_axis,
                                   layout.loop_axis2, layout.loop_perp, L, with_jacobian)
    m_loops = int(sum(layout.constraint_rows[:nl]))
    W = S = np.zeros(0)
    if with_jacobian and nl:
        W = np.take(st.twist_rows.reshape(B, (layout.nv + 1) * 6), gather, axis=1)  # (B, nl, 12, c)
        S = _skew_rows(st.loop_frames[..., 3])  # (B, 2 nl, 3, 3)
    if len(groups) == 1 and nc == 0:  # one loop type and no coupling: no copies
        _, r_g, G = groups[0]
        r = r_g.reshape(B, m_loops)
        if G is None:
            return r, None
        return r, _loop_jacobian(G, W, S[:, :nl], S[:, nl:], plan.position_rows[0]).reshape(B, m_loops, ncol)
    r = np.empty((B, m_loops + nc))
    J = np.zeros((B, m_loops + nc, ncol)) if with_jacobian else None
    for (ids, r_g, G), rows, k_pos in zip(groups, plan.group_rows, plan.position_rows):
        r[:, rows] = r_g.reshape(B, r_g.shape[1] * r_g.shape[2])
        if J is not None and G is not None:
            sel = slice(None) if len(ids) == nl else ids
            Jg = _loop_jacobian(G, W[:, sel], S[:, :nl][:, sel], S[:, nl:][:, sel], k_pos)
            J[:, rows] = Jg.reshape(B, Jg.shape[1] * Jg.shape[2], ncol)
    if nc:
        if st.x is None:
            raise ValueError("closure_residual_and_jacobian: couplings need the joint values (BatchState.x)")
        _coupling_rows(layout, st.x, L, r[:, m_loops:], None if J is None else J[:, m_loops:], ccols)
    return r, J


def _loop_jacobian(G: np.ndarray, W: np.ndarray, Sa: np.ndarray, Sb: np.ndarray, k_pos: int) -> np.ndarray:
    """Rate rows ``G`` (B, n, k, 12) along ``(va ; wa ; vb ; wb)`` (loop points), the loop
    points' cross-product matrices ``Sa``, ``Sb`` (B, n, 3, 3) and the gathered twists ``W``
    (B, n, 12, c) -> the Jacobian rows (B, n, k, c). Only the first ``k_pos`` rows (the
    position part) depend on the points' velocities. ``G`` is changed in place."""
    if k_pos:
        Gp = G[:, :, :k_pos]
        Gp[..., 3:6] -= Gp[..., 0:3] @ Sa
        Gp[..., 9:12] -= Gp[..., 6:9] @ Sb
    return np.matmul(G, W)


def batch_subset(st: BatchState, rows: np.ndarray) -> BatchState:
    """The state of the configurations ``rows`` (indices or a (B,) mask) of a batch."""
    tw = st.__dict__.get("twist_rows")
    return BatchState(st.plan, st.frames[:, rows], st.loop_frames[rows], None if st.x is None else st.x[rows],
                      None if tw is None else tw[rows])


class _ArrowSolver:
    """Gauss-Newton steps for closure Jacobians with an arrow structure.

    Each loop's rows involve the *shared* columns (joints on the paths of several
    loops: in a parallel robot, the leg that carries the platform in the tree) and
    *private* ones (its own leg). Eliminating the private blocks loop by loop (Schur
    complement) gives the same step as the dense normal equations at a cost linear
    in the number of loops. Works on compact Jacobians (see :func:`loop_columns`).

    Loops with the same numbers of rows and private joints are eliminated together:
    per such group one gather of ``[J_private | J_shared | r]`` (B, G, m, q), one product
    for its normal equations (B, G, q, q) and one solve for the private block.

    Args:
        shared: (nS,) the shared free joints (indices among the free joints).
        groups: per group ``(rows (G, m), columns (G, q), p, private (G, p))``: each loop's
            rows, its compact columns ``[private | shared | r]`` in the augmented Jacobian
            (column ``c`` the zero padding, ``c + 1`` the residual), the number of private
            joints and their indices among the free joints.
        n: number of free joints.
        c: compact width (padding column index).
    """

    def __init__(self, shared: np.ndarray, groups: list[tuple], n: int, c: int):
        self.shared, self.groups, self.n, self.c = shared, groups, n, c

    def solve(self, Jc: np.ndarray, r: np.ndarray, damping: float = 1e-12) -> np.ndarray:
        """Solve (J^T J + damping) step = J^T r; ``Jc`` (B, m, c + 1) compact and
        column-scaled, its last column zero (padding); ``damping`` relative to the
        largest squared entry of each J."""
        return self.solve_augmented(np.concatenate([Jc, r[:, :, None]], axis=2), damping)

    def solve_augmented(self, A: np.ndarray, damping: float = 1e-12) -> np.ndarray:
        """:meth:`solve` on ``A = [Jc | 0 | r]`` (B, m, c + 2), made by the caller in one piece."""
        B = A.shape[0]
        nS = len(self.shared)
        scale = np.abs(A[:, :, :self.c]).max(axis=(1, 2)) ** 2 if A.shape[1] else np.zeros(B)
        damp = damping * scale + 1e-14  # (B,)
        HS = np.zeros((B, nS + 1, nS + 1))  # [[H_SS, g_S], [g_S^T, .]] after elimination
        parts = []
        for rows, columns, p, private in self.groups:
            Ag = A[:, rows[:, :, None], columns[:, None, :]]  # (B, G, m, q), q = p + nS + 1
            N = np.matmul(Ag.swapaxes(-1, -2), Ag)  # (B, G, q, q)
            if p:
                Hkk = N[:, :, :p, :p] + damp[:, None, None, None] * np.eye(p)
                K = np.linalg.solve(Hkk, N[:, :, :p, p:])  # (B, G, p, nS + 1): one factorisation
                HS += (N[:, :, p:, p:] - np.matmul(N[:, :, :p, p:].swapaxes(-1, -2), K)).sum(axis=1)
                parts.append((private, K))
            else:
                HS += N[:, :, p:, p:].sum(axis=1)
        step = np.zeros((B, self.n))
        if nS:
            HSS = HS[:, :nS, :nS] + damp[:, None, None] * np.eye(nS)
            dS = np.linalg.solve(HSS, HS[:, :nS, nS:])  # (B, nS, 1)
            step[:, self.shared] = dS[:, :, 0]
            for private, K in parts:
                step[:, private] = K[..., nS] - np.matmul(K[..., :nS], dS[:, None])[..., 0]
        else:
            for private, K in parts:
                step[:, private] = K[..., nS]
        return step


def arrow_partition(layout: TreeLayout, free: np.ndarray, cols: np.ndarray
                    ) -> tuple[np.ndarray, list[tuple[np.ndarray, list[int], list[int], list[int]]]]:
    """The free joints shared by several loops, and per loop its rows with where its shared
    and private free joints sit among its compact columns (:func:`loop_columns`).

    Returns (shared (nS,) indices among the free joints, per loop ``(rows (m,), shared
    positions (nS,) (``c``, the zero padding column, where the loop does not use one),
    private positions (p,), private joints (p,) among the free joints)``).
    """
    nl = len(layout.constraint_rows)
    free_idx = -np.ones(layout.nv + 1, dtype=int)
    free_idx[:-1][free] = np.arange(int(free.sum()))
    c = int(cols.shape[1])
    loop_free = [set(int(f) for f in free_idx[cols[li]] if f >= 0) for li in range(nl)]
    count: dict[int, int] = {}
    for u in loop_free:
        for f in u:
            count[f] = count.get(f, 0) + 1
    shared = np.array(sorted(f for f, k in count.items() if k > 1), dtype=int)
    row0 = 0
    loops: list[tuple[np.ndarray, list[int], list[int], list[int]]] = []
    for li, m in enumerate(layout.constraint_rows):
        pos: dict[int, int] = {int(free_idx[cols[li, j]]): j for j in range(c) if free_idx[cols[li, j]] >= 0}
        priv = sorted(f for f in loop_free[li] if count[f] == 1)
        loops.append((np.arange(row0, row0 + m), [pos.get(int(f), c) for f in shared], [pos[f] for f in priv], priv))
        row0 += m
    return shared, loops


def arrow_structure(layout: TreeLayout, free: np.ndarray, cols: np.ndarray) -> _ArrowSolver | None:
    """The arrow solver (:class:`_ArrowSolver`) for this layout, free set and compact
    columns (:func:`loop_columns`); None for fewer than three constraints (dense is as good)."""
    if len(layout.constraint_rows) < 3:
        return None
    c = cols.shape[1]
    shared, loops = arrow_partition(layout, free, cols)
    groups: dict = {}
    for rows, posS, posP, priv in loops:
        groups.setdefault((len(rows), len(priv)), []).append((rows, posP + posS + [c + 1], priv))
    out = []
    for (m, p), v in groups.items():
        G = len(v)
        out.append((np.array([g[0] for g in v]).reshape(G, m), np.array([g[1] for g in v], dtype=int).reshape(G, -1),
                    p, np.array([g[2] for g in v], dtype=int).reshape(G, p)))
    return _ArrowSolver(shared, out, int(free.sum()), c)


#: Below this many free joints the arrow solver's damped system is solved densely: the same
#: step to rounding, and faster (benchmarks/kernels.py, one Newton iteration at B = 150:
#: gough_stewart 15 free joints 13.7 us/pose by elimination, 11.4 dense; delta 13: 21 and 15;
#: the 12-leg U-P-U of benchmarks/scan.py, 35: 24 and 36).
ARROW_MIN_FREE = 24
#: The arrow solver's damping of solve_closure, relative to the largest squared entry of J.
ARROW_DAMPING = 1e-12


@dataclass(frozen=True)
class _NewtonSetup:
    """What :func:`solve_closure` needs for one free set, made once per layout (its ``cache``).

    Attributes:
        n_free: number of free joints; col_scale, limit: (n_free,) their units (L for a
            prismatic joint) and step limits.
        entry_scale: (m, c) the unit of each compact Jacobian entry's joint, 0 for held joints
            and padding.
        structure: the arrow solver, or None (dense).
        scatter: (m * c,) flat positions in the dense system ``[r | J_free | dump]`` (m, n_free + 2)
            of each compact entry (held joints and padding go to the dump column).
        arrow_damping: solve densely the arrow solver's system (its damping, relative to the
            largest squared entry of J), as the arrow solver would but faster below
            :data:`ARROW_MIN_FREE` free joints; else the dense damping (relative to trace(H)).
    """

    n_free: int
    col_scale: np.ndarray
    limit: np.ndarray
    entry_scale: np.ndarray
    structure: _ArrowSolver | None
    scatter: np.ndarray
    arrow_damping: bool


def _newton_setup(layout: TreeLayout, free: np.ndarray, length_scale_m: float, dense: bool) -> _NewtonSetup:
    key = (free.tobytes(), float(length_scale_m), bool(dense))
    hit = layout.cache.get(key)
    if hit is not None:
        return hit
    prism = layout.prismatic[1:]
    nf = int(free.sum())
    cols = loop_columns(layout)
    rc = row_columns(layout, cols)
    scale_ext = np.concatenate([np.where(prism, length_scale_m, 1.0) * free, [0.0]])  # held joints: 0
    free_col = np.full(layout.nv + 1, nf + 1)  # the dump column
    free_col[:-1][free] = 1 + np.arange(nf)
    scatter = (np.arange(rc.shape[0])[:, None] * (nf + 2) + free_col[rc]).ravel()
    structure = None if dense else arrow_structure(layout, free, cols)
    small = structure is not None and nf < ARROW_MIN_FREE
    setup = _NewtonSetup(nf, np.where(prism, length_scale_m, 1.0)[free], np.where(prism[free], length_scale_m, 1.0),
                         scale_ext[rc], None if small else structure, scatter, small)
    layout.cache[key] = setup
    return setup


def solve_closure(layout: TreeLayout, x0: np.ndarray, free: np.ndarray, length_scale_m: float,
                  tol: float = 1e-12, max_iterations: int = 20, dense: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Batched damped Gauss-Newton on the closure residual (loops and couplings), some joints held.

    The step solves the damped normal equations ``(J^T J + lambda I) dx = -J^T r``,
    which is the damped minimum-norm step ``-J^T (J J^T + lambda I)^-1 r`` of
    :mod:`cdof.assembly`; the scan starts every point from a closed neighbour, so the
    restarts of the single-pose solver are not needed here.

    Args:
        layout: the mechanism's layout.
        x0: (B, nv) starting joint values (held joints already at their values).
        free: (nv,) bool, the joints that may move.
        length_scale_m: characteristic length [m] (positions divided by it).
        tol: convergence threshold on the largest dimensionless residual.
        max_iterations: iterations at most.
        dense: always solve the dense normal equations (closest to singular poses,
            where the bisection of the scan needs every digit); otherwise loops with
            an arrow structure are eliminated one by one (linear in the number of loops).

    Returns:
        (x (B, nv), residual (B,) largest dimensionless error left).
    """
    x = np.array(x0, dtype=float, copy=True)
    B = x.shape[0]
    free = np.asarray(free, dtype=bool)
    s = _newton_setup(layout, free, length_scale_m, dense)
    cols = loop_columns(layout)
    nf, c = s.n_free, cols.shape[1]
    err = np.full(B, np.inf)
    active = np.arange(B)
    xa = x
    for it in range(max_iterations + 1):
        st = forward(layout, xa)
        r, _ = closure_residual_and_jacobian(layout, st, length_scale_m, with_jacobian=False)
        if r.shape[1] == 0:
            return x, np.zeros(B)
        e = np.abs(r).max(axis=1)
        err[active] = e
        todo = e > tol
        if not todo.any() or it == max_iterations:
            break
        if not todo.all():
            active, xa, st = active[todo], xa[todo], batch_subset(st, todo)
        r, Jc = closure_residual_and_jacobian(layout, st, length_scale_m, compact=cols)
        b, m = r.shape
        if s.structure is not None:
            A = np.empty((b, m, c + 2))  # [J (scaled) | 0 | r]
            np.multiply(Jc, s.entry_scale, out=A[:, :, :c])
            A[:, :, c] = 0.0
            A[:, :, c + 1] = r
            step = -s.structure.solve_augmented(A, ARROW_DAMPING) * s.col_scale
        else:
            A = np.zeros((b, m, nf + 2))  # [r | J on the free joints | dump]
            A[:, :, 0] = r
            A.reshape(b, -1)[:, s.scatter] = (Jc * s.entry_scale).reshape(b, -1)
            Af = A[:, :, :nf + 1]
            N = np.matmul(Af.swapaxes(1, 2), Af)  # [[r.r, g^T], [g, H]]
            if s.arrow_damping:  # the arrow solver's system, solved densely
                damp = ARROW_DAMPING * np.abs(A[:, :, 1:]).max(axis=(1, 2), initial=0.0) ** 2 + 1e-14
            else:
                damp = 1e-10 * np.trace(N[:, 1:, 1:], axis1=1, axis2=2) + 1e-14
            diag = N.reshape(b, -1)[:, nf + 2::nf + 2]  # H's diagonal, a view
            diag += damp[:, None]
            step = -np.linalg.solve(N[:, 1:, 1:], N[:, 1:, :1])[:, :, 0] * s.col_scale
        # keep steps moderate: at most 0.3 rad (0.3 length scales) per joint
        big = np.abs(step / s.limit).max(axis=1)
        factor = np.minimum(1.0, 0.3 / np.maximum(big, 1e-300))
        xa[:, free] += step * factor[:, None]
        if xa is not x:
            x[active] = xa
    return x, err
