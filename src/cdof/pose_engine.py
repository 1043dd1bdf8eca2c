"""The one engine behind every configuration-dependent number of ``check``, ``scan`` and ``view``.

A batch of joint values ``X`` (B, nv) [rad or m, Pinocchio velocity order] goes in;
every count the reports and scan rows give comes out (:class:`PoseBatch`), computed
the same way whatever the batch size (``check`` is a batch of one):

* the counts of the paper's analysis (:func:`cdof.batch_analysis.batch_counts`) on
  screws scaled at each configuration's own reference point and length;
* the *nearby assembled poses*: moves of :attr:`Tolerances.nearby_step` along
  tangent directions of the closure equations at the pose (random combinations
  from a fixed seed, so they depend only on the pose and the model), re-closed with
  every joint free. Their most common ranks are the generic ranks the singularity
  kinds and the distance to singularity compare with;
* the finite mobility (:mod:`cdof.finite_mobility`): the local dimension of the set
  of assembled poses, from the nearby poses that did not snap back, with branches
  at a change point and a second-order test where it differs from ``F``;
* actuation: the motions the actuators leave and Eq. 30's CDOF, adding actuators
  greedily (same rule for every pose) when they do not control the end-effector;
* the motion pattern of the end-effector and the joint limits.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .batch_analysis import (BatchCounts, BatchScale, CountPlan, at_rank_bounds, closure_rows,
                             count_plan, counts_of_scaled, path_rows, ranks_of, relative_singular_values, scaled_rows)
from .batch_kinematics import (BatchState, batch_subset, coupling_velocity_rows, edge_screws, forward, solve_closure,
                               tree_layout)
from .errors import InputError, UnknownName
from .joints.coupling import normalised_coupling_rows
from .model import Mechanism
from .screw_description import pattern_counts, pattern_string
from .screw_systems import characteristic_length, mechanism_graph
from .tangent_spaces import TangentSpaces
from .tolerances import Tolerances
from .topology import MechanismGraph

#: Seed of the random tangent combinations (fixed: the nearby poses depend on the pose only).
NEARBY_SEED = 2006
#: Seed of the random joint values behind :meth:`PoseEngine.ambient_ranks`.
AMBIENT_SEED = 2007
#: Poses evaluated together at most (a larger batch is cut into pieces of this size: the
#: results are the same, every pose's numbers depend on that pose only, and the memory of
#: the Jacobians and decompositions stays bounded whatever the batch).
EVALUATE_CHUNK = 4096


@dataclass(frozen=True)
class AmbientRanks:
    """The largest rank of every matrix of the analysis over all joint values (assembled
    or not), read at random joint values: the bounds of the regular-pose certificate.

    Attributes:
        closure_jacobian: rank of the closure equations' Jacobian d residual / d x (nv columns).
        spectra: per end-effector, spectrum name -> rank of that matrix.
    """

    closure_jacobian: int
    spectra: tuple[dict[str, int], ...]


@dataclass(frozen=True)
class JointLimits:
    """URDF position limits of the movable joints (Pinocchio velocity order).

    Attributes:
        lower, upper: (nv,) limits [rad or m]; -inf / +inf where there is none.
        unit: (nv,) 1 for angles, the characteristic length [m] for prismatic joints.
    """

    lower: np.ndarray
    upper: np.ndarray
    unit: np.ndarray
    revolute: np.ndarray | None = None

    def wrapped(self, X: np.ndarray, rtol: float) -> np.ndarray:
        """``X`` with every revolute angle moved by whole turns to the value nearest its
        limit range (the same pose: a revolute joint at 3.8 rad is at -2.48 rad)."""
        if self.revolute is None or not self.revolute.any():
            return X
        lo = np.where(np.isfinite(self.lower), self.lower, 0.0)
        two_pi = 2.0 * np.pi
        shifted = lo + np.mod(X - lo + rtol, two_pi) - rtol  # in [lo - rtol, lo + 2 pi - rtol)
        # the equivalent just below lo may be nearer the range than the one above hi
        below = shifted - two_pi
        hi = self.upper
        better = (shifted > hi + rtol) & ((lo - below) < (shifted - hi))
        shifted = np.where(better, below, shifted)
        use = self.revolute & np.isfinite(self.lower)
        return np.where(use, shifted, X)

    def within(self, X: np.ndarray, rtol: float) -> np.ndarray:
        """(B,) True where every joint lies within its limits (to ``rtol`` units)."""
        slack = rtol * self.unit
        Xw = self.wrapped(X, rtol)
        return np.all((Xw >= self.lower - slack) & (Xw <= self.upper + slack), axis=1)

    def on_limit(self, X: np.ndarray, rtol: float) -> np.ndarray:
        """(B, nv) True where a joint sits on one of its limits."""
        slack = rtol * self.unit
        Xw = self.wrapped(X, rtol)
        return (np.abs(Xw - self.lower) <= slack) | (np.abs(Xw - self.upper) <= slack)


@dataclass(frozen=True)
class EndEffectorBatch:
    """Per end-effector counts of a batch (arrays (B,) unless said).

    Attributes:
        link: the end-effector link.
        counts: the raw :class:`BatchCounts` (spectra, chain ranks...).
        motion_pattern: (B,) list of patterns such as ``"3T"``.
        generic_ranks: spectrum name -> (B,) generic rank of that matrix.
        generic_counts: count name (constraint rank, motions left by the actuators,
            inverse-kinematic motions, ``chain_rank<i>``) -> (B,) generic value.
    """

    link: str
    counts: BatchCounts
    motion_pattern: list[str]
    generic_ranks: dict[str, np.ndarray]
    generic_counts: dict[str, np.ndarray]

    def generic_ranks_at(self, b: int) -> dict[str, int]:
        """The generic ranks of pose ``b``."""
        return {k: int(v[b]) for k, v in self.generic_ranks.items()}

    def generic_counts_at(self, b: int) -> dict[str, int]:
        """The generic counts of pose ``b``."""
        return {k: int(v[b]) for k, v in self.generic_counts.items()}


@dataclass(frozen=True)
class PoseBatch:
    """Every number of a batch of configurations (arrays (B,) unless said).

    Attributes:
        x: (B, nv) joint values.
        mobility: F, instantaneous mobility.
        finite_mobility: local dimension of the set of assembled poses.
        branches: per configuration, the branches through it at a change point
            (``[]`` elsewhere): ``{mobility, end_effectors: [{link, dof, motion_pattern}]}``.
        second_order: per configuration, ``None`` or the second-order test's result.
        end_effectors: one :class:`EndEffectorBatch` per end-effector.
        uncontrolled: end-effector motions the actuators leave (summed over end-effectors).
        controlled: bool.
        cdof: F_conf (Eq. 30).
        suggested: per configuration, the joints added until controlled (names).
        rounds: per configuration, Rank(F^{nj}) of each round of Eq. 30.
        kinds: per configuration, the singularity kinds (``[]`` when regular).
        singular: bool.
        distance: scale-free distance to the nearest singularity (0 = singular).
        within_limits: bool, every joint within its URDF limits.
        on_limit: per configuration, the joints sitting on a limit.
        scale: the per-configuration screw scale.
    """

    x: np.ndarray
    mobility: np.ndarray
    finite_mobility: np.ndarray
    branches: list[list[dict]]
    second_order: list[dict | None]
    end_effectors: list[EndEffectorBatch]
    uncontrolled: np.ndarray
    controlled: np.ndarray
    cdof: np.ndarray
    suggested: list[tuple[str, ...]]
    rounds: list[tuple[int, ...]]
    kinds: list[list[str]]
    singular: np.ndarray
    distance: np.ndarray
    within_limits: np.ndarray
    on_limit: list[tuple[str, ...]]
    scale: BatchScale
    notes: list[list[str]] = field(default_factory=list)
    nearby_x: list[np.ndarray | None] = field(default_factory=list)


def _mode(values: list[int], fallback: int) -> int:
    """Most common value (the smallest among ties); ``fallback`` when empty."""
    if not values:
        return int(fallback)
    v, c = np.unique(np.asarray(values), return_counts=True)
    return int(v[np.argmax(c)])


def complete_greedily(lock: set[int], cur: tuple[int, int], candidates: Sequence[tuple[str, int]],
                      remaining_many: Callable[[list[set[int]]], Sequence[tuple[int, int]]],
                      chunk: int | None = None) -> tuple[set[int], tuple[int, int], list[str], list[int]]:
    """Eq. 30's completion: add candidate joints until no end-effector motion is free.

    Each round adds the first candidate (in ``candidates`` order) that removes a free
    end-effector motion; when none does, the one that removes most mechanism motions
    (ties: the first). The per-pose analysis and the batched engine both complete here.

    Args:
        lock: the locked edge columns to start from.
        cur: ``(free end-effector motions, mobility)`` with ``lock`` locked.
        candidates: ``(joint name, column)`` in the order they are tried.
        remaining_many: ``(free, mobility)`` for each of a list of lock sets.
        chunk: candidates evaluated per call (None: all of a round at once, for a batched
            evaluator; 1: one at a time, stopping at the first that helps).

    Returns:
        (final lock, its (free, mobility), joints added, the free counts at the start of
        each of the paper's rounds).

    Example:
        >>> complete_greedily({0}, (1, 2), [("B", 1), ("C", 2)],
        ...                   lambda locks: [(0, 1) if 2 in l else (1, 2) for l in locks])
        ({0, 2}, (0, 1), ['C'], [1])
    """
    lock = set(lock)
    added: list[str] = []
    rounds = [cur[0]] if cur[0] > 0 else []
    budget, in_round = cur[0], 0
    while cur[0] > 0:
        todo = [(n, c) for n, c in candidates if c not in lock]
        if not todo:
            break
        best: tuple[tuple[int, int], str, int] | None = None
        step = chunk or len(todo)
        for i in range(0, len(todo), step):
            part = todo[i:i + step]
            helped = False
            for (name, c), r in zip(part, remaining_many([lock | {c} for _, c in part])):
                r = (int(r[0]), int(r[1]))
                if r[0] < cur[0]:
                    best, helped = (r, name, c), True
                    break
                if r[0] == cur[0] and r[1] < cur[1] and (best is None or r < best[0]):
                    best = (r, name, c)
            if helped:
                break
        if best is None:
            break
        lock.add(best[2])
        added.append(best[1])
        cur = best[0]
        in_round += 1
        if in_round == budget and cur[0] > 0:  # the paper's next round: Rank(F^{n,j+1})
            rounds.append(cur[0])
            budget, in_round = cur[0], 0
    return lock, cur, added, rounds


def candidate_columns(mech: Mechanism, graph: MechanismGraph) -> list[tuple[str, int]]:
    """1-dof joints that could be actuated, as (name, edge-velocity column): joints
    mounted on the base first, then the others (the order Eq. 30's additions follow)."""
    first: list[tuple[str, int]] = []
    rest: list[tuple[str, int]] = []
    for e in graph.edges:
        if e.dof != 1:
            continue
        (first if (e.a == 0 and not e.is_loop) else rest).append((e.name, e.cols[0]))
    return first + rest


class PoseEngine:
    """The analysis of one mechanism, end-effector set and actuator set, for any batch of poses.

    Args:
        mech: the mechanism (every movable tree joint 1-dof).
        end_effectors: end-effector links (at least one).
        actuated: actuated joints (tree or 1-dof loop joints).
        tol: thresholds.
        use_limits: honour the URDF joint limits (``--ignore-limits`` turns this off).
        certify: skip the nearby poses where the ranks provably cannot change
            (:meth:`regular`); False samples them at every pose (the slower reference
            path the certificate is tested against).
        tangent_method: how the nearby moves are projected on the tangent spaces
            (:class:`cdof.tangent_spaces.TangentSpaces`: "auto", "svd" or "arrow").
    """

    def __init__(self, mech: Mechanism, end_effectors: Sequence[str], actuated: Sequence[str],
                 tol: Tolerances | None = None, use_limits: bool = True, certify: bool = True,
                 tangent_method: str = "auto"):
        self.mech = mech
        self.tol = tol or Tolerances()
        self.layout = tree_layout(mech)
        self.graph = mechanism_graph(mech)
        self.closure_length_m = characteristic_length(mech, mech.neutral())
        if not end_effectors:
            raise InputError("the analysis needs an end-effector: give --end-effector LINK")
        self.ees: list[tuple[str, int]] = []
        for name in end_effectors:
            if name not in mech.link_body:
                raise UnknownName("link", name, mech.link_body, where="end-effector")
            self.ees.append((name, mech.link_body[name]))
        self.actuated = tuple(actuated)
        self.locked = tuple(sorted(mech.velocity_index(a) for a in self.actuated))
        from .screws import ScrewScale

        nominal = ScrewScale(np.zeros(3), 1.0)  # replaced per configuration
        self.plans: list[CountPlan] = [count_plan(self.graph, mech.n_lambda, node, self.locked, nominal)
                                       for _, node in self.ees]
        self.candidates = candidate_columns(mech, self.graph)
        self.use_limits = use_limits
        names = mech.movable_joints
        lo = np.full(len(names), -np.inf)
        hi = np.full(len(names), np.inf)
        by_name = {j.name: j for j in mech.spec.joints}
        for i, n in enumerate(names):
            j = by_name.get(n)
            if j is not None and j.type not in ("continuous",):
                if j.lower is not None:
                    lo[i] = j.lower
                if j.upper is not None:
                    hi[i] = j.upper
        self.unit = np.where(self.layout.prismatic[1:], self.closure_length_m, 1.0)
        self.limits = JointLimits(lo, hi, self.unit, ~self.layout.prismatic[1:])
        self._coef: np.ndarray | None = None
        self._ambient: AmbientRanks | None = None
        self.certify = certify
        self.tangent_method = tangent_method

    # ---------------------------------------------------------------- building blocks
    @property
    def _rng_coef(self) -> np.ndarray:
        """(nearby_samples, nv) the fixed random joint-space directions of the nearby moves
        (made on first use: a pose certainly regular needs none)."""
        if self._coef is None:
            self._coef = np.random.default_rng(NEARBY_SEED).standard_normal((max(self.tol.nearby_samples, 1),
                                                                             max(self.layout.nv, 1)))
        return self._coef

    def state(self, X: np.ndarray) -> BatchState:
        """Forward kinematics of a batch."""
        return forward(self.layout, np.atleast_2d(X))

    def batch_scale(self, st: BatchState) -> BatchScale:
        """Per configuration: centroid and RMS radius of the joint origins and loop points."""
        pts = np.concatenate([st.p[:, 1:], st.pred_p], axis=1)
        if pts.shape[1] == 0:
            B = st.p.shape[0]
            return BatchScale(np.zeros((B, 3)), np.ones(B))
        c = pts.mean(axis=1)
        L = np.sqrt(((pts - c[:, None]) ** 2).sum(axis=2).mean(axis=1))
        L = np.where(np.isfinite(L) & (L > 0), L, 1.0)
        return BatchScale(c, L)

    def raw_counts(self, X: np.ndarray, st: BatchState | None = None, free: bool = True
                   ) -> tuple[list[BatchCounts], BatchScale, np.ndarray, np.ndarray | None]:
        """Counts of every end-effector at ``X`` with no reference to nearby poses.

        ``st``: the forward kinematics of ``X`` when already computed; ``free``: with the
        free end-effector twists (the motion patterns need them; the nearby poses not).

        Returns (counts per end-effector, scale, scaled edge screws (B, n_lambda, 6), the
        couplings' normalised rows (B, nc, n_lambda) or None).
        """
        st = self.state(X) if st is None else st
        sc = self.batch_scale(st)
        S_world = edge_screws(self.layout, st)
        rows = coupling_velocity_rows(self.layout, X) if len(self.layout.coupling_joint) else None
        S, norms = scaled_rows(S_world, sc, with_norms=True)
        counts = [counts_of_scaled(plan, S, norms, self.tol.rank_rtol, coupling_rows=rows, free=free)
                  for plan in self.plans]
        C = normalised_coupling_rows(rows, norms) if rows is not None else None
        return counts, sc, S, C

    def tangent_basis(self, X: np.ndarray, st: BatchState | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The closure's tangent spaces in dimensionless joint coordinates (prismatic joints
        in characteristic lengths), by the SVD (:class:`cdof.tangent_spaces.TangentSpaces`).

        Returns:
            (vt (B, nv, nv) right singular vectors of the dimensionless closure Jacobian (rows),
            rank (B,): rows ``vt[b, rank[b]:]`` span pose b's tangent space,
            Jd (B, m, nv) the dimensionless closure Jacobians,
            closed_rtol (B,) the closure error below which a pose near each counts as closed
            (:meth:`Tolerances.closed_threshold` of its own residual)).
        """
        X = np.atleast_2d(X)
        tangents = TangentSpaces(self, X, self.state(X) if st is None else st, "svd")
        vt, rank, Jd = tangents.svd()
        return vt, rank, Jd, tangents.closed

    def ambient_ranks(self) -> AmbientRanks:
        """The largest rank of each matrix over all joint values (computed on first use).

        A matrix whose entries are analytic in the joint values has its largest rank on an
        open dense set of joint values, so :attr:`Tolerances.ambient_samples` random joint
        values (angles uniform over a turn, prismatic joints normal with the characteristic
        length as deviation, a fixed seed) find it; the loops need not close there. Joint
        values where a screw is not finite (a coupling's table ends) are left out; with
        none left, no bound is lowered (the certificate keeps the matrices' shapes).
        """
        if self._ambient is None:
            lay = self.layout
            k = max(1, self.tol.ambient_samples)
            rng = np.random.default_rng(AMBIENT_SEED)
            X = np.where(lay.prismatic[1:], rng.standard_normal((k, lay.nv)) * self.closure_length_m,
                         rng.uniform(-np.pi, np.pi, (k, lay.nv)))
            m = int(sum(lay.constraint_rows))
            none = AmbientRanks(m, tuple({} for _ in self.plans))  # no bound below the matrices' shapes
            st = self.state(X)
            fine = np.isfinite(edge_screws(lay, st)).all(axis=(1, 2))
            if len(lay.coupling_joint):  # a coupling's table may not extend to any joint value
                fine &= np.isfinite(coupling_velocity_rows(lay, X)).all(axis=(1, 2))
            if not fine.any():
                self._ambient = none
                return none
            X, st = X[fine], batch_subset(st, fine)
            try:
                counts, _, _, _ = self.raw_counts(X, st, free=False)
                rank_J = int(TangentSpaces(self, X, st, "svd").svd()[1].max(initial=0)) if m else 0
            except np.linalg.LinAlgError:
                self._ambient = none
                return none
            self._ambient = AmbientRanks(rank_J, tuple(
                {key: int(ranks_of(spec, self.tol.rank_rtol).max(initial=0)) for key, spec in c.spectra.items()}
                for c in counts))
        return self._ambient

    def regular(self, counts: list[BatchCounts]) -> np.ndarray:
        """(B,) poses certainly regular without sampling nearby poses.

        Every spectrum has the largest rank its matrix can have (the bounds of
        :func:`cdof.batch_analysis.at_rank_bounds`, or the largest rank the matrix has at
        any joint values, :meth:`ambient_ranks`), and ranks can only rise nearby, so no
        rank changes nearby; and ``F = nv - r``, ``r`` the largest rank of the closure
        Jacobian: the Jacobian has that rank at every nearby joint value, and by the
        constant-rank theorem the assembled poses form a manifold of dimension ``F``
        (the finite mobility is ``F``). Independent equations (``r = m``, the number of
        equations) are the common case; redundant ones (a planar linkage, a
        parallelogram) are certified the same way where their redundancy is structural.
        A paradoxical pose (a Bennett linkage: its equations drop rank only where the
        loop closes) is not certified: there the nearby poses decide.
        """
        B = counts[0].mobility.shape[0]
        m = int(sum(self.layout.constraint_rows))
        nv = self.layout.nv
        ok = np.full(B, m <= nv) & (counts[0].mobility == nv - m)
        for plan, c in zip(self.plans, counts):
            if ok.any():
                ok &= at_rank_bounds(plan, c, self.tol.rank_rtol)
        if ok.all():
            return ok
        amb = self.ambient_ranks()
        rest = np.nonzero(~ok)[0]
        sub = counts[0].mobility[rest] == nv - amb.closure_jacobian
        for plan, c, largest in zip(self.plans, counts, amb.spectra):
            if sub.any():
                sub &= at_rank_bounds(plan, _take(c, rest), self.tol.rank_rtol, largest)
        ok[rest] = sub
        return ok

    @staticmethod
    def basis_of(vt: np.ndarray, rank: np.ndarray, b: int) -> np.ndarray:
        """(nv, k) tangent basis of pose ``b`` from :meth:`tangent_basis`."""
        return vt[b, int(rank[b]):].T

    def reclose(self, X: np.ndarray, dense: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Close the loops from ``X`` (B, nv) with every joint free (``dense``: the dense
        normal equations, most accurate near singular poses; else loop by loop)."""
        free = np.ones(self.layout.nv, dtype=bool)
        return solve_closure(self.layout, X, free, self.closure_length_m, tol=self.tol.closure_rtol,
                             max_iterations=self.tol.nearby_iterations, dense=dense)

    def random_moves(self, X: np.ndarray, tangents: TangentSpaces, which: int, rows: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Re-closed moves of :attr:`Tolerances.nearby_step` along random tangent direction
        number ``which`` (fixed coefficients) of poses ``X`` (b, nv), which are the poses
        ``rows`` of ``tangents`` (all: None).

        Returns (X_moved (b, nv), moved (b,) bool: the loops closed and the move did not
        snap back, has (b,) bool: the pose has a tangent direction that way).
        """
        B, nv = X.shape
        h = self.tol.nearby_step
        # a fixed joint-space direction projected on each tangent space: the projector does not
        # depend on a basis, so neither does the move (nor on the world frame)
        t, ok = tangents.directions(self._rng_coef[which], rows)
        closed = tangents.closed if rows is None else tangents.closed[rows]
        Xs = X.copy()
        moved = np.zeros(B, dtype=bool)
        if ok.any():
            # the first move of every pose loop by loop (fast); the others, made only where
            # it disagrees with the pose, densely
            x1, err = self.reclose(X[ok] + h * t[ok] * self.unit, dense=which > 0)
            Xs[ok] = x1
            dist = np.linalg.norm((x1 - X[ok]) / self.unit, axis=1)
            moved[ok] = (err <= closed[ok]) & (dist > self.tol.moved_fraction * h)
        return Xs, moved, ok

    def axis_moves(self, X: np.ndarray, bases: list[np.ndarray], closed: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Re-closed moves along plus and minus every tangent basis vector and the random
        directions (the thorough test of :mod:`cdof.finite_mobility`).

        Returns (owner (S,) pose of each move, X_moved (S, nv), moved (S,) bool).
        """
        h = self.tol.nearby_step
        owner, starts = [], []
        for b, N in enumerate(bases):
            k = N.shape[1]
            if k == 0:
                continue
            dirs = []
            for j in range(k):
                dirs += [N[:, j], -N[:, j]]
            for c in self._rng_coef:
                t = N @ (N.T @ c)  # the fixed direction projected on the tangent space (basis-free)
                n = np.linalg.norm(t)
                if n > 0:
                    dirs.append(t / n)
            for t in dirs:
                owner.append(b)
                starts.append(X[b] + h * t * self.unit)
        if not starts:
            nv = self.layout.nv
            return np.zeros(0, dtype=int), np.zeros((0, nv)), np.zeros(0, dtype=bool)
        owner_a = np.array(owner)
        Xs, err = self.reclose(np.array(starts))
        dist = np.linalg.norm((Xs - X[owner_a]) / self.unit, axis=1)
        moved = (err <= closed[owner_a]) & (dist > self.tol.moved_fraction * h)
        return owner_a, Xs, moved

    def patterns(self, counts: BatchCounts, sc: BatchScale) -> list[str]:
        """Motion pattern of each configuration from the free twists the counts carry.

        The number of translations is ``M`` minus the rank of the angular parts; where the
        free motions have no rotation, or contain every translation (so that every
        rotation is a pure one), the pattern follows from the counts; otherwise from the
        canonical basis's counts (:func:`cdof.screw_description.pattern_counts`, given
        the same SVD of the angular parts). Poses of one ``M`` are decomposed together.
        """
        free = counts.free_twists
        B = counts.ee_dof.shape[0]
        if free is None or not B:
            return ["0"] * B
        M_all = counts.ee_dof
        # a rotation part smaller than the pitch threshold is rounding (a CAD file's
        # translations tilt by its noise), as in the canonical basis
        thr = max(self.tol.rank_rtol, self.tol.pitch_rtol)
        out = ["0"] * B
        names: dict[tuple[int, int, int], str] = {}
        for M in sorted(set(M_all[M_all > 0].tolist())):
            rows = np.nonzero(M_all == M)[0]
            Q = free[rows, :M]  # orthonormal (unit) scaled twists: compare with 1
            ang = Q[:, :, :3]
            R = np.zeros(rows.size, dtype=int)
            # every singular value is at most the Frobenius norm: below the threshold, no rotation
            some = np.nonzero(np.sqrt(np.einsum("bij,bij->b", ang, ang)) > thr)[0]
            if some.size:
                U, sv, Vt = np.linalg.svd(ang[some], full_matrices=True)
                R[some] = np.count_nonzero(sv > thr, axis=1)
            T = M - R
            trio = np.stack([T, R, np.zeros_like(R)], axis=1)
            # the pattern follows from the counts unless the motions mix rotations and translations
            mixed = (R > 0) & (T < 3)
            if mixed.any():
                at = np.nonzero(mixed[some])[0]  # the mixed poses among those decomposed
                trio[some[at]] = pattern_counts(Q[some[at]], self.tol.rank_rtol, self.tol.pitch_rtol,
                                                angular_svd=(U[at], sv[at], Vt[at]))
            for b, (t, r, h) in zip(rows.tolist(), trio.tolist()):
                key = (t, r, h)
                name = names.get(key)
                if name is None:
                    name = names[key] = pattern_string(t, r, h)
                out[b] = name
        return out

    def distance_given(self, X: np.ndarray, generic_ranks: list[dict[str, int]]) -> np.ndarray:
        """(B,) distance to singularity at ``X`` against given generic ranks (one dict per pose,
        first end-effector), without sampling nearby poses (a search along a short segment)."""
        c = self.raw_counts(X)[0][0]
        return _distance(c, {k: np.array([g.get(k, 0) for g in generic_ranks], dtype=int) for k in c.spectra})

    def mode_keys(self, X: np.ndarray) -> list[tuple[str, int]]:
        """(motion pattern, constraint rank) of the first end-effector at each pose: the
        operation-mode label (no nearby poses needed)."""
        counts, sc, _, _ = self.raw_counts(X)
        c = counts[0]
        return list(zip(self.patterns(c, sc), (int(v) for v in c.constraint_rank)))

    # ---------------------------------------------------------------- actuation (Eq. 30)
    def _remaining(self, S: np.ndarray, locks: list[set[int]], C: np.ndarray | None = None) -> list[tuple[int, int]]:
        """(free end-effector motions summed over end-effectors, mobility) for each lock set,
        at one configuration's scaled edge screws ``S`` (n_lambda, 6). Lock sets that keep
        as many columns (a round's candidates) are decomposed in one batch."""
        sg = self.plans[0].whole
        out: list[tuple[int, int]] = [(0, 0)] * len(locks)
        keeps = [np.array([c not in lock for c in sg.cols], dtype=bool) for lock in locks]
        C1 = None if C is None else C[None]
        for n in sorted({int(k.sum()) for k in keeps}):
            group = [i for i, k in enumerate(keeps) if int(k.sum()) == n]
            A = np.concatenate([closure_rows(S[None], sg, keeps[i], C1) for i in group])  # (g, m, n)
            F = n - ranks_of(relative_singular_values(A), self.tol.rank_rtol) if A.shape[1] else np.full(len(group), n)
            free = np.zeros(len(group), dtype=int)
            for _, node in self.ees:
                E = np.concatenate([A, np.concatenate([path_rows(S[None], sg, node, keeps[i]) for i in group])], axis=1)
                free += F - (n - ranks_of(relative_singular_values(E), self.tol.rank_rtol))
            for g, i in enumerate(group):
                out[i] = (int(free[g]), int(F[g]))
        return out

    def complete_actuation(self, S: np.ndarray, C: np.ndarray | None = None) -> tuple[int, tuple[str, ...], tuple[int, ...]]:
        """Eq. 30 at one configuration: add joints until the end-effectors are controlled.

        The first candidate (in :func:`candidate_columns` order) that removes a free
        end-effector motion is added; when none does, the one that removes most
        mechanism motions (ties: the first). Columns that move only in motions that
        leave every end-effector fixed are never candidates.

        Returns (cdof, added joint names, rounds).
        """
        lock = set(self.locked)
        cur = self._remaining(S, [lock], C)[0]
        F0 = self._remaining(S, [set()], C)[0][1]
        fixed_only = self._ee_fixed_only(S, C)
        cands = [(n, c) for n, c in self.candidates if c not in lock and not fixed_only(c)]
        _, cur, added, rounds = complete_greedily(lock, cur, cands, lambda locks: self._remaining(S, locks, C))
        return F0 - cur[1], tuple(added), tuple(rounds)

    def _ee_fixed_only(self, S: np.ndarray, C: np.ndarray | None = None) -> Callable[[int], bool]:
        """At one configuration's scaled edge screws ``S`` (n_lambda, 6): a test of an edge
        column, True when that joint moves only in motions that fix every end-effector
        (the motions that move an end-effector are decomposed once, for every column)."""
        sg = self.plans[0].whole
        keep = np.ones(len(sg.cols), dtype=bool)
        A = closure_rows(S[None], sg, keep, None if C is None else C[None])[0]
        n = A.shape[1]
        if A.shape[0]:
            _, sv, vt = np.linalg.svd(A)
            r = int(np.count_nonzero(sv > self.tol.rank_rtol * (sv[0] if sv.size else 0.0)))
            N = vt[r:].T
        else:
            N = np.eye(n)
        if N.shape[1] == 0:
            return lambda col: True
        E = np.concatenate([path_rows(S[None], sg, node, keep)[0] for _, node in self.ees], axis=0) @ N
        _, sv, vt = np.linalg.svd(E, full_matrices=True)
        r = int(np.count_nonzero(sv > self.tol.rank_rtol * (sv[0] if sv.size else 0.0)))
        moving = np.abs(N @ vt[:r].T).max(axis=1, initial=0.0)  # per column: its largest share in them
        position = {int(c): j for j, c in reversed(list(enumerate(sg.cols)))}  # a column's first place
        return lambda col: bool(moving[position[col]] <= self.tol.rank_rtol)

    # ---------------------------------------------------------------- everything
    def evaluate(self, X: np.ndarray, with_actuation_completion: bool = True) -> PoseBatch:
        """Every number at the assembled poses ``X`` (B, nv).

        The generic counts of a pose come from its nearby assembled poses: one random
        tangent move first; where it moved and every rank there equals the pose's own,
        the pose is regular and its own ranks are the generic ones; elsewhere two more
        random moves are made and the most common value over the moves that moved is
        the generic one (a pose with no moving move keeps its own values).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[0] > EVALUATE_CHUNK:
            return concatenate_batches([self._evaluate(X[i:i + EVALUATE_CHUNK], with_actuation_completion)
                                        for i in range(0, X.shape[0], EVALUATE_CHUNK)])
        return self._evaluate(X, with_actuation_completion)

    def _evaluate(self, X: np.ndarray, with_actuation_completion: bool) -> PoseBatch:
        """:meth:`evaluate` of at most :data:`EVALUATE_CHUNK` poses."""
        from .finite_mobility import FiniteMobility, finite_mobility_of

        B, nv = X.shape
        st = self.state(X)
        counts, sc, S, C = self.raw_counts(X, st)
        F = counts[0].mobility
        regular = self.regular(counts) if self.certify else np.zeros(B, dtype=bool)
        srows = np.nonzero(~regular)[0]  # the poses whose nearby poses decide
        tangents = TangentSpaces(self, X[srows], st if srows.size == B else batch_subset(st, srows),
                                 self.tangent_method) if srows.size else None
        del st
        n_samp = max(1, self.tol.nearby_samples)
        # stage 1: one move per pose that is not certainly regular
        X1, moved1 = X.copy(), np.zeros(B, dtype=bool)
        has_tangent = np.zeros(B, dtype=bool)
        if tangents is not None:
            X1[srows], moved1[srows], has_tangent[srows] = self.random_moves(X[srows], tangents, 0)
        samples_x = [X1]
        samples_ok = [moved1]
        c1 = self._counts_where(X1, moved1)
        sample_counts = [c1]
        agree = moved1 & self._same_counts(counts, c1, moved1)
        need = has_tangent & ~agree
        for w in range(1, n_samp):
            if not need.any():
                break
            assert tangents is not None
            rows = np.nonzero(need)[0]
            Xw, mw = X.copy(), np.zeros(B, dtype=bool)
            Xw[rows], mw[rows], _ = self.random_moves(X[rows], tangents, w, np.searchsorted(srows, rows))
            samples_x.append(Xw)
            samples_ok.append(mw)
            sample_counts.append(self._counts_where(Xw, mw))
        ees: list[EndEffectorBatch] = []
        for e, (link, _) in enumerate(self.ees):
            c = counts[e]
            g_ranks: dict[str, np.ndarray] = {}
            for key, spec in c.spectra.items():
                here = ranks_of(spec, self.tol.rank_rtol)
                vals = [np.where(ok, ranks_of(sc_[e].spectra[key], self.tol.rank_rtol), -1) if sc_ else
                        np.full(B, -1) for sc_, ok in zip(sample_counts, samples_ok)]
                g_ranks[key] = _row_mode(np.stack(vals, axis=1), here)
            g_counts: dict[str, np.ndarray] = {}
            fields = {"constraint_rank": lambda k: k.constraint_rank, "uncontrolled": lambda k: k.uncontrolled,
                      "ik_motions": lambda k: k.ik_motions}
            for i in range(c.chain_ranks.shape[1]):
                fields[f"chain_rank{i}"] = (lambda i: lambda k: k.chain_ranks[:, i])(i)
            for name, get in fields.items():
                vals = [np.where(ok, get(sc_[e]), -1) if sc_ else np.full(B, -1)
                        for sc_, ok in zip(sample_counts, samples_ok)]
                g_counts[name] = _row_mode(np.stack(vals, axis=1), get(c))
            ees.append(EndEffectorBatch(link, c, self.patterns(c, sc), g_ranks, g_counts))
        # finite mobility: the thorough test where a move snapped back or F changed
        mob_diff = np.zeros(B, dtype=bool)
        not_moved = np.zeros(B, dtype=bool)
        for sc_, ok, w in zip(sample_counts, samples_ok, range(len(samples_ok))):
            tried = has_tangent if w == 0 else need
            not_moved |= tried & ~ok
            if sc_:
                mob_diff |= ok & (sc_[0].mobility != F)
        suspicious = has_tangent & (not_moved | mob_diff)
        fin = FiniteMobility(np.array(F, dtype=int, copy=True), ["" for _ in range(B)], [[] for _ in range(B)],
                             [None for _ in range(B)])
        if suspicious.any():  # the thorough test, on the bases of an SVD of these poses only
            assert tangents is not None
            rows = np.nonzero(suspicious)[0]
            pos = np.searchsorted(srows, rows)
            vt, rank, Jd = tangents.svd(pos)
            sub = finite_mobility_of(self, X[rows], F[rows], vt, rank, Jd, np.ones(rows.size, dtype=bool),
                                     tangents.closed[pos])
            for i, b in enumerate(rows):
                fin.finite[b], fin.kind[b] = sub.finite[i], sub.kind[i]
                fin.branches[b], fin.second_order[b] = sub.branches[i], sub.second_order[i]
        # actuation
        unc: np.ndarray = np.sum([c.uncontrolled for c in counts], axis=0)
        controlled: np.ndarray = unc == 0
        cdof = np.where(controlled, counts[0].cdof - counts[0].uncontrolled, counts[0].cdof)
        suggested: list[tuple[str, ...]] = [() for _ in range(B)]
        rounds: list[tuple[int, ...]] = [() for _ in range(B)]
        notes: list[list[str]] = [[] for _ in range(B)]
        if with_actuation_completion:
            for b in np.nonzero(~controlled)[0]:
                cd, add, rd = self.complete_actuation(S[b], None if C is None else C[b])
                cdof[b] = cd
                rounds[b] = rd
                if fin.finite[b] == 0 and int(F[b]) > 0:
                    notes[b].append("the motions left by the actuators are instantaneous only (no finite motion "
                                    "here): no actuator is suggested for them")
                else:
                    suggested[b] = add
        # singularity kinds and distance
        flags: dict[str, np.ndarray] = {k: np.zeros(B, dtype=bool)
                                        for k in ("chain", "constraint", "actuation", "inverse-kinematic")}
        distance = np.ones(B)
        for eb in ees:
            c = eb.counts
            g_ranks, g_counts = eb.generic_ranks, eb.generic_counts
            for i in range(c.chain_ranks.shape[1]):
                flags["chain"] |= c.chain_ranks[:, i] != g_counts[f"chain_rank{i}"]
            flags["constraint"] |= c.constraint_rank != g_counts["constraint_rank"]
            flags["actuation"] |= c.uncontrolled > g_counts["uncontrolled"]
            flags["inverse-kinematic"] |= c.ik_motions > g_counts["ik_motions"]
            distance = np.minimum(distance, _distance(c, g_ranks))
        within: np.ndarray = self.limits.within(X, self.tol.limit_rtol) if self.use_limits else \
            np.ones(B, dtype=bool)
        on: np.ndarray = self.limits.on_limit(X, self.tol.limit_rtol) if self.use_limits else \
            np.zeros(X.shape, dtype=bool)
        names = self.mech.movable_joints
        any_on: np.ndarray = np.any(on, axis=1)
        on_limit = [tuple(names[i] for i in np.nonzero(on[b])[0]) if any_on[b] else () for b in range(B)]
        any_flag = np.zeros(B, dtype=bool)
        for v in flags.values():
            any_flag |= v
        any_flag |= any_on | np.array([bool(k) for k in fin.kind], dtype=bool)
        kinds: list[list[str]] = [[] for _ in range(B)]
        for b in np.nonzero(any_flag)[0]:
            ks = [k for k, v in flags.items() if v[b]]
            if fin.kind[b]:
                ks.append(fin.kind[b])
            if any_on[b]:
                ks.append("limit")
            kinds[b] = ks
        singular = any_flag
        nearby: list[np.ndarray | None] = [None] * B
        for xs_, ok in zip(samples_x[::-1], samples_ok[::-1]):
            for b in np.nonzero(ok)[0]:
                nearby[b] = xs_[b]
        return PoseBatch(X, F, fin.finite, fin.branches, fin.second_order, ees, unc, controlled, cdof, suggested,
                         rounds, kinds, singular, distance, within, on_limit, sc, notes, nearby)

    def _counts_where(self, X: np.ndarray, ok: np.ndarray) -> list[BatchCounts] | None:
        """Counts of every end-effector at the poses where ``ok`` (full-size arrays; rows
        where not ok are copies of the first computed row, masked by the callers)."""
        if not ok.any():
            return None
        rows = np.nonzero(ok)[0]
        sub, _, _, _ = self.raw_counts(X[rows], free=False)
        fill = np.zeros(X.shape[0], dtype=int)
        fill[rows] = np.arange(rows.size)
        return [_take(c, fill) for c in sub]

    def _same_counts(self, here: list[BatchCounts], there: list[BatchCounts] | None, ok: np.ndarray) -> np.ndarray:
        """(B,) every rank and count of ``there`` equals ``here``'s (where ``ok``)."""
        B = ok.shape[0]
        if there is None:
            return np.zeros(B, dtype=bool)
        same = ok.copy()
        for h, t in zip(here, there):
            same &= (h.mobility == t.mobility) & (h.ee_dof == t.ee_dof) & (h.uncontrolled == t.uncontrolled)
            same &= (h.ik_motions == t.ik_motions) & np.all(h.chain_ranks == t.chain_ranks, axis=1)
            for key, spec in h.spectra.items():
                same &= ranks_of(spec, self.tol.rank_rtol) == ranks_of(t.spectra[key], self.tol.rank_rtol)
        return same


def _joined(values: list) -> Any:
    """Arrays joined along the batch axis, lists concatenated, dicts of arrays key by key,
    dataclasses field by field; None and plain values (an end-effector's link) kept, every
    piece alike."""
    first = values[0]
    if first is None or isinstance(first, (str, int, float)):
        return first
    if isinstance(first, np.ndarray):
        return np.concatenate(values, axis=0)
    if isinstance(first, list):
        return [v for part in values for v in part]
    if isinstance(first, dict):
        return {k: _joined([v[k] for v in values]) for k in first}
    if dataclasses.is_dataclass(first) and not isinstance(first, type):
        cls: Any = type(first)
        return cls(**{f.name: _joined([getattr(v, f.name) for v in values]) for f in dataclasses.fields(first)})
    raise TypeError(f"cannot join {type(first).__name__}")


def concatenate_batches(parts: Sequence[PoseBatch]) -> PoseBatch:
    """One :class:`PoseBatch` of the poses of ``parts`` (the same engine), in order.

    Example:
        >>> a = BatchScale(np.zeros((1, 3)), np.ones(1))
        >>> _joined([a, BatchScale(np.ones((2, 3)), np.full(2, 2.0))]).length_scale_m.tolist()
        [1.0, 2.0, 2.0]
    """
    fields: dict[str, Any] = {f.name: _joined([getattr(p, f.name) for p in parts]) for f in dataclasses.fields(PoseBatch)
                              if f.name != "end_effectors"}
    fields["end_effectors"] = [_joined(list(ees)) for ees in zip(*(p.end_effectors for p in parts))]
    return PoseBatch(**fields)


def _take(c: BatchCounts, rows: np.ndarray) -> BatchCounts:
    """The counts of rows ``rows`` of a batch."""
    return BatchCounts(c.mobility[rows], c.ee_dof[rows], c.constraint_rank[rows], c.chain_ranks[rows],
                       c.uncontrolled[rows], c.ik_motions[rows], c.cdof[rows],
                       {k: v[rows] for k, v in c.spectra.items()},
                       None if c.free_twists is None else c.free_twists[rows])


def _row_mode(vals: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Per row, the most common value of ``vals`` (B, k) ignoring -1 (the smallest among
    ties); ``fallback`` (B,) where a row has no value.

    Example:
        >>> _row_mode(np.array([[2, 3, 3], [5, -1, -1], [-1, -1, -1], [4, 2, -1]]), np.array([0, 0, 7, 0])).tolist()
        [3, 5, 7, 2]
    """
    valid = vals >= 0
    eq = (vals[:, :, None] == vals[:, None, :]) & valid[:, None, :] & valid[:, :, None]
    cnt = eq.sum(axis=2)
    big = int(vals.max(initial=0)) + 2
    score = np.where(valid, cnt * big - vals, -1)
    best = np.take_along_axis(vals, np.argmax(score, axis=1)[:, None], axis=1)[:, 0]
    return np.where(valid.any(axis=1), best, fallback).astype(int)


def _distance(c: BatchCounts, generic: dict[str, np.ndarray]) -> np.ndarray:
    """(B,) ``min_X sigma_{r_X} / sigma_1`` over the spectra, ``r_X`` the generic rank (B,) of each."""
    B = c.mobility.shape[0]
    d = np.ones(B)
    for key, spec in c.spectra.items():
        r = generic.get(key)
        if r is None or spec.shape[1] == 0:
            continue
        use = (r > 0) & (r <= spec.shape[1])
        val = np.take_along_axis(spec, np.clip(r - 1, 0, spec.shape[1] - 1)[:, None], axis=1)[:, 0]
        d = np.where(use, np.minimum(d, val), d)
    return d


__all__ = ["EndEffectorBatch", "JointLimits", "PoseBatch", "PoseEngine", "candidate_columns"]
