"""Workspace scans: forward displacement by continuation over a grid of actuator values.

For a grid over one or more actuated joints, the loops are closed for the passive
joints at every point (every actuated joint held: the varied ones at the grid
value, the others at their nominal value), by continuation, so that the scan stays
on the assembly mode of the nominal pose:

* a grid line (along the last varied joint) is walked from the point nearest the
  nominal pose outward, rightward then leftward, through *anchors* no more than
  :data:`ANCHOR_STEP` apart (in radians, or characteristic lengths for prismatic
  joints; every point of a line of at most :data:`SEQUENTIAL_LINE_POINTS`), all grid
  lines together; the points between anchors are then filled by bisection, all at
  once (numpy batches of the whole level);
* each point's Newton solve starts from a prediction made from the line's closed
  points: an anchor by extrapolation from up to :data:`PREDICTOR_POINTS` points
  behind it, a point between anchors by interpolation of its interval's ends and the
  nearest known point beyond each. The order (secant or linear interpolation, up to
  quintic) is raised only while each added correction is small against the step
  (:attr:`Tolerances.predictor_bend`) and shrinking, so near a fold or a singular pose the
  prediction is the secant's; with it most points close in one Newton step;
* the first points of the grid lines (the *spine*) are a grid of one dimension
  less, solved the same way from the nominal pose;
* points that fail to close are retried from any closed grid neighbour.

At every point the counts of the paper's analysis are computed in batch
(:mod:`cdof.batch_analysis`): M, d, controlled, CDOF, the singularity kinds and a
scale-free distance to the nearest singularity.

Singular points and mode transitions located between grid points are rows of the CSV
too, after the grid's: ``located = 1`` (0 on grid rows), ``index`` numbered on from
the number of grid points (singular points first, then transitions), every column
computed by the engine at their closed joint values as for a grid row.

Results are streamed to a CSV file block by block (a block = consecutive grid
lines, or a segment of a 1-D scan); a scan interrupted keeps its complete blocks
and ``resume=True`` finishes it, giving the same file as an uninterrupted run
(each block depends only on the spine, recomputed identically, or on the last
point of the previous block, written with 17 significant digits).

Memory stays flat with ``out``: a block is closed, analysed, written and located
(singular points and transitions along its lines) with only a window of the points
before it (the neighbours along the first axis, and for a 1-D scan the last two
points); the grid's values are computed from the axes on demand. Only the spine and
the located points are kept; the per-point arrays only without ``out`` or for small
grids (``keep`` of :func:`scan`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from . import scan_files
from .analysis import engine_for, screw_scale
from .api import LoadedMechanism, assemble, load
from .batch_analysis import ranks_of
from .batch_kinematics import closure_residual_and_jacobian, forward, joint_values_from_q, solve_closure, tree_layout
from .errors import InputError, UnknownName
from .joint_limits import values_outside_limits
from .kinematics import kinematics_at
from .operation_modes import ModeBook, ModeKey, keys_of
from .pose_engine import PoseBatch
from .tolerances import Tolerances

#: Points per block, about (the unit of streaming and of resuming).
BLOCK_POINTS = 8192
#: Grid points whose lines are closed together at most (a block's lines and the next
#: blocks', closed in one batch and kept until their blocks come: see :meth:`_Scanner.close_block`).
LOOKAHEAD_POINTS = 32768
#: Largest continuation step between anchors [rad, or characteristic lengths].
ANCHOR_STEP = 0.02
#: Known points an anchor's predictor reads at most (6: up to a quintic through them).
PREDICTOR_POINTS = 6
#: Grid lines of at most this many points are walked point by point.
SEQUENTIAL_LINE_POINTS = 64
#: Walks from the nominal pose to a point no neighbour reaches, per retry (see
#: :meth:`_Scanner.retry_from_neighbours`).
NOMINAL_WALKS = 2
#: A point whose largest closure error (relative) stays above this has failed to close
#: (the default :attr:`Tolerances.scan_closed_rtol`; each scan uses its own ``tol``).
FAIL_RESIDUAL = Tolerances().scan_closed_rtol
#: Gauss-Newton iterations of one closure at most (:meth:`_Scanner._solve`, :class:`_Rounds`).
NEWTON_ITERATIONS = 25
#: Iterations a round of :class:`_Rounds` (the closures of independent searches iterated
#: together, each request leaving as soon as it is done).
ROUND_ITERATIONS = 3
#: The least fraction of the gap to the estimated fold a boundary search's try stays short
#: of (see :class:`_BoundarySearch`).
MARGIN_MIN = 1e-3
#: A boundary search closing again at the same value goes on while each such closure
#: lowers the fold measure below this fraction of what it was (see :class:`_BoundarySearch`).
CREEP_RATIO = 0.99
#: The fold's extended system (:meth:`_Scanner.solve_fold`): iterations at most, the
#: forward-difference step [scaled units] and the largest step [scaled units] (how small
#: ``|J_f v|`` must be: :attr:`Tolerances.fold_null_rtol`).
FOLD_ITERATIONS = 8
FOLD_FD_STEP = 1e-7
FOLD_MAX_STEP = 0.05
#: Largest magnitude of a scanned joint value [rad or m] (as for numbers in the model files).
MAX_JOINT_VALUE = 1e9
#: Largest number of grid points of a scan (one axis or all together).
MAX_POINTS = 100_000_000
#: A scan written to a file keeps its per-point arrays in the result up to this many grid
#: points (by default; see ``keep`` of :func:`scan`), so a large one runs in flat memory.
KEEP_POINTS = 20_000


@dataclass(frozen=True)
class ScanAxis:
    """One varied joint: ``n`` values from ``lo`` to ``hi`` [rad or m]."""

    joint: str
    lo: float
    hi: float
    n: int

    def __post_init__(self):
        if not isinstance(self.joint, str) or not self.joint:
            raise InputError(f"ScanAxis: joint must be a joint name, got {self.joint!r}")
        for name in ("lo", "hi"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or \
                    not math.isfinite(v) or abs(v) > MAX_JOINT_VALUE:
                raise InputError(f"--vary {self.joint}: {name.upper()} must be a finite number of magnitude "
                                 f"at most {MAX_JOINT_VALUE:g} (rad or m), got {v!r}")
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or not 1 <= self.n <= MAX_POINTS:
            raise InputError(f"--vary {self.joint}: N must be a whole number from 1 to {MAX_POINTS:,}, "
                             f"got {self.n!r}")

    @property
    def values(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.n)


def parse_vary(text: str) -> ScanAxis:
    """``"J=LO:HI:N"`` -> :class:`ScanAxis`.

    Example:
        >>> parse_vary("P1=0.1:0.3:5")
        ScanAxis(joint='P1', lo=0.1, hi=0.3, n=5)
    """
    if "=" not in text or text.count(":") != 2:
        raise InputError(f"--vary: '{text}' is not J=LO:HI:N (e.g. P1=0.10:0.30:101)")
    name, rng = text.split("=", 1)
    lo, hi, n = rng.split(":")
    try:
        lo_f, hi_f, n_i = float(lo), float(hi), int(n)
    except ValueError:
        raise InputError(f"--vary: '{text}': LO and HI must be numbers and N an integer") from None
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)) or n_i < 1:
        raise InputError(f"--vary: '{text}': LO and HI must be finite and N at least 1")
    if not name.strip():
        raise InputError(f"--vary: '{text}': no joint name before '='")
    return ScanAxis(name.strip(), lo_f, hi_f, n_i)


@dataclass
class ScanResult:
    """Everything a scan computed, one entry per grid point (C order over the axes).

    Attributes:
        axes: the varied joints.
        values: (P, k) actuator values of each point [rad or m].
        closed: (P,) the loops closed there.
        residual: (P,) largest closure error left (dimensionless: metres / length scale).
        mobility, ee_dof, constraint_rank, uncontrolled, cdof, ik_motions: (P,) counts
            (-1 where the point did not close).
        controlled, singular: (P,) bool.
        singularity: (P,) kinds joined by "+", "" when regular, "no-closure" on failure.
        distance: (P,) scale-free distance to the nearest singularity (0 = singular).
        joint_values: (P, nv) the closed configurations (joint values, Pinocchio order).
        joints: names of the movable joints (columns of ``joint_values``).
        generic: the generic counts the singularity kinds compare with.
        axis_is_prismatic: per varied joint, True when it is prismatic (unit m, else rad).
        singular_points: singular configurations located between grid points along
            the last varied joint (see :func:`refine_singular_points`): each a dict
            with ``values`` {joint: value}, ``kinds``, ``distance``, ``joint_values``
            (nv,) and ``where`` ("workspace boundary" or "interior minimum").
        transitions: mode changes located between grid points (see :meth:`_Scanner.transitions`).
        located: the located rows (``singular_points`` then ``transitions``, in that
            order), as a :class:`ScanResult` of their own: entry ``j`` of its arrays is
            the CSV row ``located = 1`` with ``index = len(values) + j``, every column
            computed by the engine as for the grid rows; its ``values`` are the varied
            joints' values there. None on a located result itself.
    """

    axes: list[ScanAxis]
    values: np.ndarray
    closed: np.ndarray
    residual: np.ndarray
    mobility: np.ndarray
    ee_dof: np.ndarray
    constraint_rank: np.ndarray
    controlled: np.ndarray
    uncontrolled: np.ndarray
    cdof: np.ndarray
    ik_motions: np.ndarray
    singular: np.ndarray
    singularity: np.ndarray
    distance: np.ndarray
    joint_values: np.ndarray
    joints: list[str]
    generic: dict = field(default_factory=dict)
    axis_is_prismatic: list[bool] = field(default_factory=list)
    singular_points: list[dict] = field(default_factory=list)
    within_limits: np.ndarray | None = None
    finite_mobility: np.ndarray | None = None
    motion_pattern: np.ndarray | None = None
    operation_mode: np.ndarray | None = None
    modes: list[dict] = field(default_factory=list)
    transitions: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    located: "ScanResult | None" = None
    counts: "ScanCounts | None" = None

    def points_per_mode(self) -> dict[int, int]:
        """Closed points per operation mode index."""
        if self.operation_mode is None:
            return {}
        v, c = np.unique(self.operation_mode[self.closed], return_counts=True)
        return {int(a): int(b) for a, b in zip(v, c)}


@dataclass
class ScanCounts:
    """The summary of a scan's grid rows, counted block by block (so it exists when the
    per-point arrays are not kept).

    Attributes:
        points: grid points; closed, controlled, singular: how many of them are.
        kinds: the singularity kinds met at grid points.
        cdof, ee_dof: (smallest, largest) over the closed points, or None.
        distance: smallest distance to singularity over the closed points (inf: none closed).
        per_mode: closed points per operation mode index.
        outside_limits: closed points that leave the joint limits.
        per_mode_names: motion pattern of each mode index.
    """

    points: int = 0
    closed: int = 0
    controlled: int = 0
    singular: int = 0
    kinds: set = field(default_factory=set)
    cdof: tuple[int, int] | None = None
    ee_dof: tuple[int, int] | None = None
    distance: float = math.inf
    per_mode: dict = field(default_factory=dict)
    outside_limits: int = 0
    per_mode_names: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready (see :meth:`from_dict`)."""
        d = dataclasses.asdict(self)
        d["kinds"] = sorted(self.kinds)
        d["per_mode"] = {str(k): v for k, v in self.per_mode.items()}
        d["per_mode_names"] = {str(k): v for k, v in self.per_mode_names.items()}
        d["distance"] = None if math.isinf(self.distance) else self.distance
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ScanCounts":
        return cls(points=int(d["points"]), closed=int(d["closed"]), controlled=int(d["controlled"]),
                   singular=int(d["singular"]), kinds=set(d["kinds"]),
                   cdof=None if d["cdof"] is None else (int(d["cdof"][0]), int(d["cdof"][1])),
                   ee_dof=None if d["ee_dof"] is None else (int(d["ee_dof"][0]), int(d["ee_dof"][1])),
                   distance=math.inf if d["distance"] is None else float(d["distance"]),
                   per_mode={int(k): int(v) for k, v in d["per_mode"].items()},
                   outside_limits=int(d["outside_limits"]),
                   per_mode_names={int(k): v for k, v in d.get("per_mode_names", {}).items()})

    @classmethod
    def of_result(cls, res: "ScanResult") -> "ScanCounts":
        """The counts of a result's kept arrays (its grid points)."""
        c = cls(points=len(res.closed))
        cols = {"closed": res.closed.astype(int), "controlled": res.controlled.astype(int),
                "singular": res.singular.astype(int), "singularity": res.singularity, "cdof": res.cdof,
                "ee_dof": res.ee_dof, "distance": res.distance,
                "operation_mode": res.operation_mode if res.operation_mode is not None else np.zeros(len(res.closed), int),
                "within_limits": (res.within_limits if res.within_limits is not None
                                  else np.ones(len(res.closed), bool)).astype(int)}
        c.add(cols)
        return c

    def merge(self, other: "ScanCounts", mapping: dict[int, int] | None = None) -> None:
        """Add the counts of another part of the grid, its mode indices renumbered by ``mapping``."""
        mapping = mapping or {}
        self.points += other.points
        self.closed += other.closed
        self.controlled += other.controlled
        self.singular += other.singular
        self.kinds |= other.kinds
        for name in ("cdof", "ee_dof"):
            a, b = getattr(self, name), getattr(other, name)
            if b is not None:
                setattr(self, name, b if a is None else (min(a[0], b[0]), max(a[1], b[1])))
        self.distance = min(self.distance, other.distance)
        for k, v in other.per_mode.items():
            g = mapping.get(k, k)
            self.per_mode[g] = self.per_mode.get(g, 0) + v
        self.outside_limits += other.outside_limits

    def add(self, cols: dict[str, np.ndarray]) -> None:
        """Count one block's rows (the columns of :func:`_block_columns`)."""
        ok = cols["closed"] > 0
        self.closed += int(ok.sum())
        self.controlled += int((cols["controlled"] > 0).sum())
        sing = cols["singular"] > 0
        self.singular += int(sing.sum())
        self.kinds |= {k for v in cols["singularity"][sing] for k in str(v).split("+") if k}
        if ok.any():
            for name in ("cdof", "ee_dof"):
                lo, hi = int(cols[name][ok].min()), int(cols[name][ok].max())
                old = getattr(self, name)
                setattr(self, name, (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi)))
            self.distance = min(self.distance, float(cols["distance"][ok].min()))
            v, c = np.unique(cols["operation_mode"][ok], return_counts=True)
            for a, b in zip(v.tolist(), c.tolist()):
                self.per_mode[a] = self.per_mode.get(a, 0) + b
            self.outside_limits += int((ok & (cols["within_limits"] == 0)).sum())


COLUMNS = ["index", "closed", "residual", "within_limits", "mobility", "finite_mobility", "ee_dof",
           "motion_pattern", "operation_mode", "constraint_rank", "controlled",
           "uncontrolled", "cdof", "ik_motions", "singular", "singularity", "distance"]
#: The columns before the varied joints: ``index`` (grid points 0..P-1 in C order, then
#: the located rows P, P+1, ...) and ``located`` (0 on a grid row, 1 on a located one).
LEAD_COLUMNS = ["index", "located"]
#: Columns holding text (the others are numbers).
TEXT_COLUMNS = ("motion_pattern", "singularity")
#: Columns holding floats.
FLOAT_COLUMNS = ("residual", "distance")


class GridValues:
    """The varied joints' values at grid points, computed on demand from the axes (the
    grid is never stored: a 1e7-point grid of three axes would hold 240 MB).

    ``values[i]`` for flat C-order indices ``i`` (an int or an int array of any shape)
    is the array ``i.shape + (k,)`` of the k axes' values there, the same floats as
    ``np.meshgrid(..., indexing="ij")`` raveled.
    """

    def __init__(self, axis_values: Sequence[np.ndarray]):
        self.axis_values = [np.asarray(v, dtype=float) for v in axis_values]
        self.shape = tuple(len(v) for v in self.axis_values)

    def __len__(self) -> int:
        return math.prod(self.shape)

    def __getitem__(self, flat) -> np.ndarray:
        flat = np.asarray(flat, dtype=np.int64)
        if flat.size and (flat.min() < 0 or flat.max() >= len(self)):
            raise IndexError("grid index out of range")
        ii = np.unravel_index(flat, self.shape)
        return np.stack([v[i] for v, i in zip(self.axis_values, ii)], axis=-1)


def _lagrange_weights(nodes: np.ndarray, t: float) -> np.ndarray:
    """Weights ``w`` (m,) of the polynomial through the ``m`` points at positions ``nodes``,
    at ``t``: its value there is ``sum_i w_i y_i``.

    Example:
        >>> _lagrange_weights(np.array([0.0, -1.0]), 1.0).tolist()  # the secant: 2 y0 - y1
        [2.0, -1.0]
    """
    w = np.ones(len(nodes))
    for i in range(len(nodes)):
        for j in range(len(nodes)):
            if i != j:
                w[i] *= (t - nodes[j]) / (nodes[i] - nodes[j])
    return w


def _behind(known: np.ndarray, col: int, spacing: int) -> np.ndarray:
    """The nodes of an extrapolation from column ``col`` onward by ``spacing`` columns:
    ``col`` then up to ``PREDICTOR_POINTS - 1`` known columns before it, nearest first,
    about ``spacing`` apart (each within half a spacing of ``col - q * spacing``); where
    there is none such, the nearest known column before ``col`` (the secant's) alone.

    Example:
        >>> _behind(np.array([True] * 6), 5, 1).tolist()
        [5, 4, 3, 2, 1, 0]
        >>> _behind(np.array([True, False, False, True, False, True]), 5, 1).tolist()
        [5, 3]
    """
    before = np.nonzero(known[:col])[0]
    nodes = [col]
    for q in range(1, PREDICTOR_POINTS):
        cand = before[before < nodes[-1]]
        if cand.size == 0:
            break
        c = int(cand[np.argmin(np.abs(cand - (col - q * spacing)))])
        if abs(c - (col - q * spacing)) * 2 > spacing:
            if q == 1:
                nodes.append(int(cand[-1]))
            break
        nodes.append(c)
    return np.array(nodes)


class _Rounds:
    """Closure requests of independent sequential searches (grid lines walked anchor by
    anchor, ...), iterated together in rounds of :data:`ROUND_ITERATIONS` Gauss-Newton
    iterations: a request leaves as soon as it has closed to ``tol.closure_rtol`` or used
    :data:`NEWTON_ITERATIONS`, so its search can make its next request while the slow ones
    (a pose beyond a fold takes every iteration) are still iterating. Each request gets
    exactly the iterations of one :meth:`_Scanner._solve` of it alone (a round goes on from
    where the last stopped; a row's steps depend on that row alone), so the results are
    those of solving the requests one search step at a time.
    """

    def __init__(self, sc: "_Scanner", dense: bool = False):
        self.sc, self.dense = sc, dense
        nv = sc.layout.nv
        self.x = np.zeros((0, nv))
        self.owner = np.zeros(0, dtype=int)
        self.used = np.zeros(0, dtype=int)

    def __len__(self) -> int:
        return len(self.owner)

    def add(self, x_start: np.ndarray, targets: np.ndarray, owner: np.ndarray) -> None:
        """Requests: close from ``x_start`` (B, nv) at held values ``targets`` (B, k); ``owner`` (B,)
        says whose they are (returned with the result)."""
        x = np.array(x_start, dtype=float, copy=True)
        x[:, self.sc.varied_idx] = targets
        self.x = np.concatenate([self.x, x])
        self.owner = np.concatenate([self.owner, np.asarray(owner, dtype=int)])
        self.used = np.concatenate([self.used, np.zeros(len(x), dtype=int)])

    def round(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One round; returns the requests done in it: (owner (D,), x (D, nv), residual (D,))."""
        sc = self.sc
        n = np.minimum(ROUND_ITERATIONS, NEWTON_ITERATIONS - self.used)
        done = np.zeros(len(n), dtype=bool)
        err = np.zeros(len(n))
        for budget in np.unique(n):
            rows = np.nonzero(n == budget)[0]
            x, e = solve_closure(sc.layout, self.x[rows], sc.free, sc.scale.length_scale_m, tol=sc.tol.closure_rtol,
                                 max_iterations=int(budget), dense=self.dense)
            self.x[rows], err[rows] = x, e
            self.used[rows] += budget
            done[rows] = (e <= sc.tol.closure_rtol) | (self.used[rows] >= NEWTON_ITERATIONS)
        out = (self.owner[done], self.x[done], err[done])
        keep = ~done
        self.x, self.owner, self.used = self.x[keep], self.owner[keep], self.used[keep]
        return out


class _BoundarySearch:
    """The workspace boundary on S segments of a grid line at once: between a closed grid
    point and a neighbour that does not close, the last value ``s`` of the last varied
    joint where the loops still close, every pose closed from the last closed one (the
    branch followed); at a fold of the forward displacement, the fold itself.

    Where the forward displacement folds (the free joints' closure Jacobian ``J_f`` loses
    rank) the squared smallest relative singular value ``f = (sigma_min / sigma_max)^2`` of
    ``J_f`` (columns scaled: rad, characteristic lengths; :meth:`_Scanner.fold_measure`) falls
    to zero linearly in ``s``: ``s = s* + c2 f + c3 f^(3/2) + ...``. So each step fits that
    through the search's closed points (the segment's closed grid point, the one behind it
    on the line, and the tries that closed: the secant in ``f`` from two, the three-term fit
    from three), extrapolates the value where ``f`` is a quarter of ``f_stop``, and tries a
    value short of it by a margin (1e-3 of the gap at first; ten times more after a try that
    did not close, up to the half that is the bisection's; a third less after one that did).
    A try that does not close shrinks the bracket from the far side. Where there is no fit
    pointing into the bracket (a boundary that is no fold; a mechanism whose held joints
    leave a self-motion, ``model=False``) the step bisects the bracket.

    Once the closed pose is near the fold (``f <= tol.fold_start``) the fold is solved for
    (:meth:`_Scanner.solve_fold`: the extended system, quadratic convergence where plain
    closure converges slowly); a solution that closes, lies within the segment and is
    singular by the engine (distance below ``d_stop``) ends the search there. Otherwise the
    search ends at a closed pose with distance below ``d_stop``, when the bracket is four
    units in the last place wide and closing again at its closed end no longer lowers ``f``
    by :data:`CREEP_RATIO` (the progress test), or after ``cap`` steps (the bisection's
    count, a guard only).

    Every row's steps depend on that row alone (the results do not depend on the batch).
    """

    def __init__(self, sc: "_Scanner", t_lo: np.ndarray, t_hi: np.ndarray, x_lo: np.ndarray, cap: int,
                 behind: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        self.sc, self.cap = sc, cap
        self.k = len(sc.axes) - 1
        self.base = t_lo.copy()
        self.s_lo, self.s_hi = t_lo[:, self.k].copy(), t_hi[:, self.k].copy()
        self.x_lo = x_lo.copy()
        S = len(self.s_lo)
        self.model = bool(sc.determined)
        self.f = sc.fold_measure(x_lo) if self.model else np.full(S, np.nan)
        self.hist_s = np.full((S, 2), np.nan)  # the closed points before lo, nearest first
        self.hist_f = np.full((S, 2), np.nan)
        if behind is not None and self.model:  # the closed grid point before lo, where there is one
            have, t_b, x_b = behind
            if have.any():
                self.hist_s[have, 0] = t_b[have, self.k]
                self.hist_f[have, 0] = sc.fold_measure(x_b[have])
        #: the search of a row ends at a closed pose whose distance to singularity (the
        #: engine's, against the ranks of the segment's closed grid point, a regular pose:
        #: were it not, the ranks would be too low and the distance too large, and the
        #: search would only go on) is below ``rank_rtol / uncertain_gap``: singular by the
        #: engine's rank test, clear of the band where its rank decisions are flagged
        #: uncertain. It is checked where ``f`` has fallen below ``f_stop`` (first
        #: ``d_stop^2``; a hundred times lower each time the distance is not yet that small)
        self.d_stop = sc.tol.rank_rtol / sc.tol.uncertain_gap
        self.fold_start = sc.tol.fold_start
        self.f_stop = np.full(S, self.d_stop ** 2)
        self.ref: list[dict[str, int]] = []
        if self.model and S:
            c = sc.engine.raw_counts(x_lo)[0][0]
            ranks = {k: ranks_of(v, sc.tol.rank_rtol) for k, v in c.spectra.items()}
            self.ref = [{k: int(v[b]) for k, v in ranks.items()} for b in range(S)]
        #: the fraction of the gap to the fold estimate a try stays short of: ten times more
        #: after each try that did not close (at most a half: the bisection's), a third less after one that did
        self.margin = np.full(S, MARGIN_MIN)
        self.f_before = np.full(S, np.inf)  # f before the row's last try
        self.fold_tried = np.full(S, np.inf)  # f where the fold was last solved for (again at a hundredth)
        self.s_a, self.s_b = self.s_lo.copy(), self.s_hi.copy()  # the segment's grid values
        self.failed_last = np.zeros(S, dtype=bool)
        self.steps = np.zeros(S, dtype=int)
        self.active = np.ones(S, dtype=bool)
        self.rows = np.zeros(0, dtype=int)
        self.tried = np.zeros(0)

    def _aim(self, rows: np.ndarray, f_target: np.ndarray) -> np.ndarray:
        """Per row, the held value where the fit through its closed points (nearest first:
        lo, then up to two before it) gives ``f = f_target`` (NaN where there is no fit)."""
        s0, f0 = self.s_lo[rows], self.f[rows]
        s1, f1 = self.hist_s[rows, 0], self.hist_f[rows, 0]
        s2, f2 = self.hist_s[rows, 1], self.hist_f[rows, 1]
        with np.errstate(all="ignore"):
            est = np.where((f1 > f0) & (f0 > 0), s0 + (f_target - f0) * (s0 - s1) / (f0 - f1), np.nan)
            three = np.isfinite(est) & (f2 > f1)
            if three.any():
                F = np.stack([f0, f1, f2], axis=1)[three]
                A = np.stack([np.ones_like(F), F, F ** 1.5], axis=2)
                Sv = np.stack([s0, s1, s2], axis=1)[three]
                ok = np.isfinite(np.linalg.cond(A)) & (np.linalg.cond(A) < 1e14)
                e3 = np.full(len(F), np.nan)
                if ok.any():
                    c = np.linalg.solve(A[ok], Sv[ok][:, :, None])[:, :, 0]
                    ft = f_target[three][ok]
                    e3[ok] = c[:, 0] + c[:, 1] * ft + c[:, 2] * ft ** 1.5
                good = np.isfinite(e3) & ((e3 - s0[three]) * (est[three] - s0[three]) > 0)
                est[np.nonzero(three)[0][good]] = e3[good]
        return est

    def propose(self) -> tuple[np.ndarray, np.ndarray]:
        """(start poses (R, nv), held values (R, k)) of this step's tries (the active rows)."""
        rows = np.nonzero(self.active)[0]
        s_lo, s_hi = self.s_lo[rows], self.s_hi[rows]
        width = s_hi - s_lo
        ulp = np.spacing(np.maximum(np.abs(s_lo), np.abs(s_hi)))
        t = s_lo + 0.5 * width
        done = np.zeros(len(rows), dtype=bool)
        if self.model:
            done |= self._fold(rows)
            near = np.nonzero(~done & (self.f[rows] <= self.f_stop[rows]))[0]
            if near.size:
                d = self.sc.engine.distance_given(self.x_lo[rows[near]], [self.ref[i] for i in rows[near]])
                done[near] = d <= self.d_stop
                self.f_stop[rows[near[~done[near]]]] *= 1e-2
            est = self._aim(rows, 0.25 * self.f_stop[rows])
            gap = est - s_lo
            ahead = np.isfinite(est) & (gap * width > 0)  # the fold estimated on the bracket's side
            aim = np.where(ahead & (np.abs(gap) < np.abs(width)), gap, width)  # the estimate, or the bracket's end
            t = np.where(ahead, s_lo + aim * (1 - self.margin[rows]), t)
        tight = (np.abs(width) <= 4 * ulp) | (t == s_lo) | (t == s_hi)
        if self.model:
            # the bracket closed on the fold but the pose is not yet singular: Gauss-Newton
            # converges slowly there, so close again at lo from the last pose, while that
            # lowers f by a tenth at least (the progress test)
            creep = tight & ~done & (self.f[rows] <= CREEP_RATIO * self.f_before[rows])
            t = np.where(creep, s_lo, t)
            tight &= ~creep
        done |= tight | (self.steps[rows] >= self.cap)
        self.active[rows[done]] = False
        self.rows, self.tried = rows[~done], t[~done]
        self.f_before[self.rows] = self.f[self.rows]
        targets = self.base[self.rows].copy()
        targets[:, self.k] = self.tried
        return self.x_lo[self.rows], targets

    def _fold(self, rows: np.ndarray) -> np.ndarray:
        """Solve for the fold itself (:meth:`_Scanner.solve_fold`) on the rows whose closed pose
        has come near one (``f <= tol.fold_start``; again where ``f`` has fallen a hundredfold since
        the last try); where it converges to a closed pose
        within the segment, singular by the engine (distance below ``d_stop``), that is the
        row's result. Returns, per row of ``rows``, whether it is done so."""
        done = np.zeros(len(rows), dtype=bool)
        try_ = np.nonzero(self.f[rows] <= np.minimum(self.fold_start, 1e-2 * self.fold_tried[rows]))[0]
        if try_.size == 0:
            return done
        r = rows[try_]
        self.fold_tried[r] = self.f[r]
        x, ok = self.sc.solve_fold(self.x_lo[r])
        t = x[:, self.sc.varied_idx[-1]]
        lo, hi = np.minimum(self.s_a[r], self.s_b[r]), np.maximum(self.s_a[r], self.s_b[r])
        ok &= (t >= lo) & (t <= hi)
        ok &= self.sc.residual(x) <= self.sc.closed_rtol
        if ok.any():
            d = self.sc.engine.distance_given(x[ok], [self.ref[i] for i in r[ok]])
            ok[np.nonzero(ok)[0][d > self.d_stop]] = False
        a = r[ok]
        self.s_lo[a], self.x_lo[a] = t[ok], x[ok]
        self.f[a] = self.sc.fold_measure(x[ok])
        done[try_[ok]] = True
        return done

    def update(self, x: np.ndarray, closed: np.ndarray) -> None:
        """The tries' closed poses (R, nv) and whether each closed."""
        rows, t = self.rows, self.tried
        self.steps[rows] += 1
        moved = closed & (t != self.s_lo[rows])  # a new closed value (else the same value closed again)
        c = rows[moved]
        if c.size:
            self.hist_s[c, 1], self.hist_f[c, 1] = self.hist_s[c, 0], self.hist_f[c, 0]
            self.hist_s[c, 0], self.hist_f[c, 0] = self.s_lo[c], self.f[c]
        c = rows[closed]
        if c.size:
            self.s_lo[c], self.x_lo[c] = t[closed], x[closed]
            if self.model:
                self.f[c] = self.sc.fold_measure(x[closed])
        self.s_hi[rows[~closed]] = t[~closed]
        self.failed_last[rows] = ~closed
        self.margin[rows] = np.where(closed, np.maximum(self.margin[rows] / 3, MARGIN_MIN),
                                     np.minimum(self.margin[rows] * 10, 0.5))

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """(the last closed poses (S, nv), their held values (S, k))."""
        t = self.base.copy()
        t[:, self.k] = self.s_lo
        return self.x_lo, t


class _Scanner:
    """The state of one scan (mechanism, layout, plan, grid)."""

    def __init__(self, loaded: LoadedMechanism, axes: list[ScanAxis], end_effector: str | None,
                 at: dict[str, float], tol: Tolerances, use_limits: bool = True):
        self.loaded, self.axes, self.tol = loaded, axes, tol
        mech = loaded.mechanism
        self.mech = mech
        spec = loaded.spec
        movable = mech.movable_joints
        for ax in axes:
            if ax.joint not in movable:
                raise UnknownName("joint", ax.joint, movable, where="--vary")
        if len({a.joint for a in axes}) != len(axes):
            raise InputError("--vary: a joint is varied twice")
        ees = [end_effector] if end_effector else list(spec.end_effectors)
        if not ees:
            raise InputError("scan needs an end-effector: give --end-effector LINK (or end_effector in the sidecar)")
        self.ee = ees[0]
        if self.ee not in mech.link_body:
            raise UnknownName("link", self.ee, mech.link_body, where="--end-effector")
        asm = assemble(loaded, at, tol)
        self.x_nominal = joint_values_from_q(mech, asm.q)
        #: closed when the relative residual is below this (the nominal pose's own floor)
        self.closed_rtol = tol.closed_threshold(max(asm.residual_m / loaded.length_scale_m, asm.residual_rad))
        self.scale = screw_scale(mech, kinematics_at(mech, asm.q))
        self.layout = tree_layout(mech)
        held = set(spec.actuated) | set(at) | {a.joint for a in axes}
        for name in held:
            if name not in movable:
                raise InputError(f"scan: actuated joint '{name}' is not a movable tree joint; it cannot be held")
        self.free = np.array([n not in held for n in movable], dtype=bool)
        self.varied_idx = [movable.index(a.joint) for a in axes]
        self.determined = self._determined_at(self.x_nominal)
        self.engine = engine_for(mech, [self.ee], spec.actuated, tol, use_limits)
        nominal = self.engine.evaluate(self.x_nominal[None])
        self.modes = ModeBook(keys_of(nominal)[0])
        self.warnings: list[str] = []
        if use_limits:
            self.warnings += values_outside_limits(mech, at, "--at", tol.limit_rtol, self.scale.length_scale_m)
            for a in axes:
                for v in (a.lo, a.hi):
                    self.warnings += values_outside_limits(mech, {a.joint: v}, "--vary", tol.limit_rtol,
                                                           self.scale.length_scale_m)
        self.shape = tuple(a.n for a in axes)
        self.values = GridValues([a.values for a in axes])
        #: the spine (:meth:`spine`): its column along the last axis and its closed poses
        self._spine_column: int | None = None
        self._spine: dict | None = None
        self.grid_size = len(self.values)
        self.joints = movable

    # ---------------------------------------------------------------- closing
    def _determined_at(self, x: np.ndarray) -> bool:
        """Whether the held joints fix the free ones near ``x`` (nv,): the closure Jacobian's
        free columns (scaled: rad, characteristic lengths) have full column rank (relative
        threshold ``tol.rank_rtol``). Where they do not, the closed configurations of a
        line form a continuum (a self-motion) and a higher-order predictor would drift along
        it: the scan then predicts with the secant only (see :meth:`_predict`)."""
        r, J = closure_residual_and_jacobian(self.layout, forward(self.layout, x[None]), self.scale.length_scale_m)
        Jf = (J[0] * self._joint_units())[:, self.free]
        if Jf.shape[1] == 0:
            return True
        if Jf.shape[0] < Jf.shape[1]:
            return False
        sv = np.linalg.svd(Jf, compute_uv=False)
        return bool(sv[-1] > self.tol.rank_rtol * max(sv[0], 1e-300))

    def fold_measure(self, X: np.ndarray) -> np.ndarray:
        """(B,) ``(sigma_min / sigma_max)^2`` of the closure Jacobian's free columns (scaled as
        in :meth:`_determined_at`) at the poses ``X`` (B, nv): zero where the held joints'
        forward displacement folds, and there linear in the held values to first order."""
        if len(X) == 0:
            return np.zeros(0)
        _, J = closure_residual_and_jacobian(self.layout, forward(self.layout, X), self.scale.length_scale_m)
        Jf = (J * self._joint_units())[:, :, self.free]
        if Jf.shape[2] == 0 or Jf.shape[1] < Jf.shape[2]:
            return np.zeros(len(X))
        sv = np.linalg.svd(Jf, compute_uv=False)
        return (sv[:, -1] / np.maximum(sv[:, 0], 1e-300)) ** 2

    def solve_fold(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fold nearest each pose of ``X`` (B, nv) (closed poses near a fold of the forward
        displacement along the last varied joint): Gauss-Newton on the extended system

            r(x, t) = 0,   J_f(x, t) v = 0,   c . v = 1

        in the free joints x, the last varied joint's value t and a null vector v of the
        free columns' Jacobian J_f (scaled columns: rad, characteristic lengths; ``c``, the
        start's v, the smallest right singular vector of J_f at ``X``). A simple fold is a
        regular solution of it, so the iterations converge quadratically where the plain
        closure converges slowly (J_f singular). The derivatives of ``J_f v`` are forward
        differences of the Jacobian (step :data:`FOLD_FD_STEP` scaled units), one batch of
        ``B (nf + 1)`` poses an iteration.

        Returns (x (B, nv) the poses, ok (B,) bool: converged, the closure residual below
        ``tol.closure_rtol`` and ``|J_f v|`` below ``tol.fold_null_rtol`` times J_f's largest
        singular value). A step moves no joint by more than :data:`FOLD_MAX_STEP` (scaled), so
        a pose ends within ``FOLD_ITERATIONS * FOLD_MAX_STEP`` of its start: the fold of its
        branch (near a fold the branch moves as the square root of the held value's change,
        so the fold pose may lie farther from the start than the held values suggest).
        """
        B, nv = X.shape
        free = np.nonzero(self.free)[0]
        nf = len(free)
        jt = self.varied_idx[-1]
        units = self._joint_units()
        L = self.scale.length_scale_m
        x = X.copy()
        ok = np.zeros(B, dtype=bool)
        if B == 0 or nf == 0:
            return x, ok
        cols = np.concatenate([free, [jt]])
        _, J = closure_residual_and_jacobian(self.layout, forward(self.layout, x), L)
        Jf = (J * units)[:, :, free]
        m = Jf.shape[1]
        if m < nf:
            return x, ok
        _, sv, vt = np.linalg.svd(Jf)
        c = vt[:, -1, :]  # (B, nf)
        v = c.copy()
        live = np.arange(B)
        h = FOLD_FD_STEP
        for _ in range(FOLD_ITERATIONS):
            xl, vl, cl = x[live], v[live], c[live]
            b = len(live)
            # the poses and the nf + 1 perturbed ones, in one batch
            P = np.repeat(xl[:, None, :], nf + 2, axis=1)
            P[:, np.arange(1, nf + 2), cols] += h * units[cols]
            r_all, J_all = closure_residual_and_jacobian(self.layout, forward(self.layout, P.reshape(-1, nv)), L)
            r = r_all.reshape(b, nf + 2, m)[:, 0]
            Js = (J_all * units).reshape(b, nf + 2, m, nv)
            Jf0 = Js[:, 0][:, :, free]
            F2 = np.einsum("bmf,bf->bm", Jf0, vl)
            H = (np.einsum("bkmf,bf->bkm", Js[:, 1:][:, :, :, free], vl) - F2[:, None, :]) / h  # (b, nf+1, m)
            A = np.zeros((b, 2 * m + 1, 2 * nf + 1))
            A[:, :m, :nf] = Jf0
            A[:, :m, nf] = Js[:, 0][:, :, jt]
            A[:, m:2 * m, :nf + 1] = H.transpose(0, 2, 1)
            A[:, m:2 * m, nf + 1:] = Jf0
            A[:, 2 * m, nf + 1:] = cl
            F = np.concatenate([r, F2, (np.einsum("bf,bf->b", cl, vl) - 1.0)[:, None]], axis=1)
            smax = np.linalg.norm(Jf0, ord=2, axis=(1, 2))
            good = (np.abs(r).max(axis=1) <= self.tol.closure_rtol) & \
                (np.abs(F2).max(axis=1) <= self.tol.fold_null_rtol * smax)
            ok[live[good]] = True
            step = np.zeros((b, 2 * nf + 1))
            for i in np.nonzero(~good)[0]:
                step[i] = -np.linalg.lstsq(A[i], F[i], rcond=None)[0]
            big = np.abs(step[:, :nf + 1]).max(axis=1)
            step *= np.minimum(1.0, FOLD_MAX_STEP / np.maximum(big, 1e-300))[:, None]
            upd = ~good
            x[live[upd][:, None], cols] += step[upd, :nf + 1] * units[cols]
            v[live[upd]] += step[upd, nf + 1:]
            live = live[~good]
            if live.size == 0:
                break
        return x, ok

    def _solve(self, x_start: np.ndarray, targets: np.ndarray, dense: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Close the loops at held values ``targets`` (B, k) from ``x_start`` (B, nv)."""
        x = np.array(x_start, dtype=float, copy=True)
        x[:, self.varied_idx] = targets
        return solve_closure(self.layout, x, self.free, self.scale.length_scale_m,
                             tol=self.tol.closure_rtol, max_iterations=NEWTON_ITERATIONS, dense=dense)

    def _units(self) -> np.ndarray:
        """Per varied joint, its unit for step sizes: 1 rad, or the characteristic length."""
        return np.array([self.scale.length_scale_m if self.layout.prismatic[1 + i] else 1.0
                         for i in self.varied_idx])

    def walk(self, x_from: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, float]:
        """Continuation from one closed configuration to one held value, in small steps."""
        start = x_from[self.varied_idx]
        dist = np.abs((target - start) / self._units()).max(initial=0.0)
        n = max(1, int(math.ceil(dist / ANCHOR_STEP)))
        x = x_from[None, :].copy()
        for s in range(1, n + 1):
            x, err = self._solve(x, (start + (target - start) * s / n)[None, :])
            if err[0] > self.closed_rtol:
                return x_from.copy(), float("inf")
        return x[0], float(err[0])

    def walk_many(self, X_from: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`walk` for B rows at once: (X_from (B, nv), targets (B, k)) -> (X (B, nv), err (B,)),
        each row with its own steps, as :meth:`walk` gives it alone (a row that fails a
        step stops there: its start back and ``err = inf``)."""
        B = len(X_from)
        start = X_from[:, self.varied_idx]
        dist = np.abs((targets - start) / self._units()).max(axis=1, initial=0.0)
        n = np.maximum(1, np.ceil(dist / ANCHOR_STEP)).astype(int)
        X = X_from.copy()
        err = np.zeros(B)
        live = np.ones(B, dtype=bool)
        for step in range(1, int(n.max(initial=0)) + 1):
            rows = np.nonzero(live & (step <= n))[0]
            if rows.size == 0:
                break
            t = start[rows] + (targets[rows] - start[rows]) * step / n[rows, None]
            x, e = self._solve(X[rows], t)
            X[rows], err[rows] = x, e
            failed = rows[e > self.closed_rtol]
            live[failed] = False
        X[~live], err[~live] = X_from[~live], np.inf
        return X, err

    def _joint_units(self) -> np.ndarray:
        """(nv,) per joint, its unit for comparing joint values: 1 rad, or the characteristic length."""
        return np.where(self.layout.prismatic[1:], self.scale.length_scale_m, 1.0)

    def _predict(self, Xn: np.ndarray, okn: np.ndarray, pos: np.ndarray, t: float, base: int) -> np.ndarray:
        """Predicted joint values at line position ``t`` from known closed points of the line.

        Args:
            Xn: (B, m, nv) the joint values at ``m`` known points (nodes) of each of B lines,
                in the order they are taken in (nearest first).
            okn: (B, m) whether each node closed; node 0 must have.
            pos: (m,) the nodes' positions along the line (grid steps; the same for every line).
            t: the position predicted.
            base: the nodes ``0..base-1`` give the safe predictor: the polynomial through them
                (2: the secant from the two nearest points, or the linear interpolation of an
                interval's ends), or node 0 alone where one of them did not close.

        Each further closed node (taken in order, up to the first that did not close) raises
        the order by one, line by line, while the corrections stay small: each order's
        correction to the safe prediction at most :attr:`Tolerances.predictor_bend` times the safe
        prediction's distance from node 0, and each order's own change no larger than the
        previous one's (scaled joint values, max-norm). So where the line bends fast (near
        a fold, a singular pose, another branch) the prediction stays the safe one. Only
        where the held joints fix the free ones at the nominal pose (:meth:`_determined_at`):
        along a self-motion a higher order would drift.

        Returns:
            (B, nv) predictions (the held joints are set by the solver).
        """
        pred = Xn[:, 0].copy()
        if base < 2:
            return pred
        depth = np.cumprod(okn, axis=1).sum(axis=1)  # the leading closed nodes
        if not self.determined:
            depth = np.minimum(depth, base)
        going = depth >= base
        if not going.any():
            return pred
        units = self._joint_units()
        safe = np.einsum("m,bmv->bv", _lagrange_weights(pos[:base], t), Xn[:, :base])
        pred[going] = safe[going]
        reach = np.abs((safe - Xn[:, 0]) / units).max(axis=1)
        last, change = safe, np.full(len(pred), np.inf)
        for o in range(base, Xn.shape[1]):
            going &= depth > o
            if not going.any():
                break
            p = np.einsum("m,bmv->bv", _lagrange_weights(pos[:o + 1], t), Xn[:, :o + 1])
            step = np.abs((p - last) / units).max(axis=1)
            bend = np.abs((p - safe) / units).max(axis=1)
            going &= (bend <= self.tol.predictor_bend * reach) & (step <= change)
            pred[going] = p[going]
            last, change = p, step
        return pred

    def solve_lines(self, X0: np.ndarray, ok0: np.ndarray, targets: np.ndarray, err0: np.ndarray | None = None,
                    history: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Close R grid lines of n points together.

        Args:
            X0: (R, nv) closed configurations near each line's first point.
            ok0: (R,) whether X0 is usable.
            targets: (R, n, k) held values along each line.
            err0: (R,) residuals of ``X0`` when they are closed exactly at the first points
                (held values ``targets[:, 0]``): those are kept, not solved again.
            history: (X (R, h, nv), err (R, h)) the line's points before its first, nearest
                first (positions -1, -2, ... in grid steps), already closed: the
                predictors read them, they are not solved.

        Each point starts from a prediction (:meth:`_predict`): an anchor from up to four
        known points behind it, about an anchor step apart (the secant of the two nearest,
        up to quintic from six where the line bends slowly), a point between anchors from its
        interval's ends and the nearest known point beyond each (linear interpolation, up
        to cubic). An anchor that fails is walked to in small steps from the previous one.

        Returns:
            (X (R, n, nv), err (R, n)).
        """
        R, n, _ = targets.shape
        nv = self.layout.nv
        h = 0 if history is None else history[0].shape[1]
        # the extended line: history (positions -h..-1) then the line; column = position + h
        X = np.zeros((R, h + n, nv))
        err = np.full((R, h + n), np.inf)
        if history is not None and h:
            X[:, :h], err[:, :h] = history[0][:, ::-1], history[1][:, ::-1]
        known = np.zeros(h + n, dtype=bool)
        known[:h] = True
        step = np.abs(np.diff(targets, axis=1) / self._units()).max(axis=(0, 2)) if n > 1 else np.zeros(0)
        # anchors: consecutive ones at most ANCHOR_STEP apart; a short line is walked
        # point by point (each from its predecessors: safest near singular poses)
        anchors = [0]
        acc = 0.0
        if n <= SEQUENTIAL_LINE_POINTS:
            anchors = list(range(n))
        for i in range(1, n if n > SEQUENTIAL_LINE_POINTS else 0):
            acc += step[i - 1]
            if acc > ANCHOR_STEP or i == n - 1:
                if acc > ANCHOR_STEP and i - 1 > anchors[-1]:
                    anchors.append(i - 1)
                    acc = step[i - 1]
                if i == n - 1 or acc > ANCHOR_STEP:
                    anchors.append(i)
                    acc = 0.0
        anchors = sorted(set(anchors))
        rows = np.nonzero(ok0)[0]
        if err0 is not None and rows.size:  # closed there already: kept as they are
            same = (err0[rows] <= self.closed_rtol) & (X0[rows][:, self.varied_idx] == targets[rows, 0]).all(axis=1)
            X[rows[same], h], err[rows[same], h] = X0[rows[same]], err0[rows[same]]
            rows = rows[~same]
        if rows.size:
            x, e = self._solve(X0[rows], targets[rows, 0])
            X[rows, h], err[rows, h] = x, e
        known[h] = True
        self._walk_anchors(X, err, known, targets, anchors, h)
        # bisection between anchors, every level at once
        intervals = [(anchors[j], anchors[j + 1]) for j in range(len(anchors) - 1) if anchors[j + 1] - anchors[j] > 1]
        while intervals:
            I = np.array([i for i, _ in intervals]) + h
            J = np.array([j for _, j in intervals]) + h
            Mi = (I + J) // 2
            cols = known.nonzero()[0]
            Lo = cols[np.maximum(np.searchsorted(cols, I) - 1, 0)]  # nearest known before I (or I itself)
            Hi = cols[np.minimum(np.searchsorted(cols, J, side="right"), len(cols) - 1)]  # after J (or J)
            near_lo = (Lo < I) & (I - Lo <= 2 * (J - I))
            near_hi = (Hi > J) & (Hi - J <= 2 * (J - I))
            okI, okJ = err[:, I] <= self.closed_rtol, err[:, J] <= self.closed_rtol
            rr, cc = np.nonzero(okI | okJ)
            if rr.size:
                # nodes: the closed end first (I where it closed), the other end, the outer points
                first = np.where(okI[rr, cc], I[cc], J[cc])
                other = np.where(okI[rr, cc], J[cc], I[cc])
                node_cols = np.stack([first, other, Lo[cc], Hi[cc]], axis=1)
                okn = err[rr[:, None], node_cols] <= self.closed_rtol
                okn[:, 1] &= okI[rr, cc] & okJ[rr, cc]  # one end only: start from the closed one
                okn[:, 2] &= near_lo[cc]
                okn[:, 3] &= near_hi[cc]
                swap = okn[:, 3] & ~okn[:, 2]  # the usable outer point first (the order is raised node by node)
                node_cols[swap] = node_cols[swap][:, [0, 1, 3, 2]]
                okn[swap] = okn[swap][:, [0, 1, 3, 2]]
                # the nodes' positions relative to the midpoint: one pattern per interval shape
                rel = node_cols - Mi[cc][:, None]
                pats, which = np.unique(rel, axis=0, return_inverse=True)
                which = np.asarray(which).reshape(-1)
                x0 = np.empty((len(rr), nv))
                for g, pat in enumerate(pats):
                    sel = np.nonzero(which == g)[0]
                    x0[sel] = self._predict(X[rr[sel][:, None], node_cols[sel]], okn[sel], pat.astype(float), 0.0, 2)
                x, e = self._solve(x0, targets[rr, Mi[cc] - h])
                X[rr, Mi[cc]], err[rr, Mi[cc]] = x, e
            known[Mi] = True
            intervals = [iv for i, j in intervals for iv in ((i, (i + j) // 2), ((i + j) // 2, j)) if iv[1] - iv[0] > 1]
        return X[:, h:], err[:, h:]

    def _walk_anchors(self, X: np.ndarray, err: np.ndarray, known: np.ndarray, targets: np.ndarray,
                      anchors: list[int], h: int) -> None:
        """The anchors of :meth:`solve_lines` (into ``X``, ``err`` at columns ``h + anchor``; ``known``
        marked), each line on its own: an anchor is predicted from the line's anchors behind it
        (:func:`_behind`, :meth:`_predict`: nodes the same for every line) and closed; one that
        fails is walked to from the previous anchor in steps of at most :data:`ANCHOR_STEP`
        (:meth:`walk_many`'s steps; a failed step leaves the anchor unclosed and ends the line).
        The lines' closures run together in :class:`_Rounds`, a line making its next request as
        soon as its last is done: the same poses as anchor by anchor for all lines at once,
        without every line waiting for the slowest."""
        R = X.shape[0]
        A = len(anchors)
        nodes = [np.zeros(0, dtype=int)]
        for j in range(1, A):
            nodes.append(_behind(known, h + anchors[j - 1], anchors[j] - anchors[j - 1]))
            known[h + anchors[j]] = True
        pos = np.ones(R, dtype=int)  # the anchor each line closes next
        walking = np.zeros(R, dtype=bool)
        w_from = np.zeros_like(X[:, 0])
        w_start = np.zeros((R, len(self.varied_idx)))
        w_n = np.zeros(R, dtype=int)
        w_step = np.zeros(R, dtype=int)
        ready = (err[:, h + anchors[0]] <= self.closed_rtol) & (A > 1)
        rounds = _Rounds(self)
        units = self._units()
        while True:
            for j in np.unique(pos[ready]):
                rows = np.nonzero(ready & (pos == j))[0]
                a, nd = anchors[j], nodes[j]
                x0 = self._predict(X[rows][:, nd], err[rows][:, nd] <= self.closed_rtol, (nd - h).astype(float),
                                   float(a), 2)
                rounds.add(x0, targets[rows, a], rows)
            ready[:] = False
            if not len(rounds):
                return
            rows, x, e = rounds.round()
            if rows.size == 0:
                continue
            a = np.array(anchors)[pos[rows]]
            prev = np.array(anchors)[pos[rows] - 1]
            ok = e <= self.closed_rtol
            w = walking[rows]
            # closed on the way: the anchor (a prediction's, or a walk's last step), or a walk's step
            last = ok & (~w | (w_step[rows] >= w_n[rows]))
            X[rows[last], h + a[last]], err[rows[last], h + a[last]] = x[last], e[last]
            walking[rows[last]] = False
            pos[rows[last]] += 1
            ready[rows[last]] = pos[rows[last]] < A
            on = ok & w & (w_step[rows] < w_n[rows])
            if on.any():
                r = rows[on]
                w_step[r] += 1
                tgt = targets[r, a[on]]
                rounds.add(x[on], w_start[r] + (tgt - w_start[r]) * w_step[r, None] / w_n[r, None], r)
            # a walk's step failed: the anchor stays unclosed (its start kept), the line ends
            stop = ~ok & w
            X[rows[stop], h + a[stop]], err[rows[stop], h + a[stop]] = w_from[rows[stop]], np.inf
            walking[rows[stop]] = False
            # a prediction failed: walk to the anchor from the previous one, as walk_many does
            new = ~ok & ~w
            if new.any():
                r = rows[new]
                xf = X[r, h + prev[new]]
                tgt = targets[r, a[new]]
                st = xf[:, self.varied_idx]
                dist = np.abs((tgt - st) / units).max(axis=1, initial=0.0)
                w_n[r] = np.maximum(1, np.ceil(dist / ANCHOR_STEP)).astype(int)
                w_step[r] = 1
                w_from[r], w_start[r] = xf, st
                walking[r] = True
                rounds.add(xf, st + (tgt - st) * 1 / w_n[r, None], r)

    def solve_grid(self, flat: np.ndarray, shape: tuple[int, ...], x_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Close the points ``flat`` (C-ordered sub-grid of ``shape``) from ``x_start``.

        Returns (X (P, nv), err (P,)) in the order of ``flat``.
        """
        grid = flat.reshape(shape)
        lines = grid.reshape(-1, shape[-1])
        k = self._nearest(self.values[lines[0]], x_start)
        if len(shape) == 1:
            x0, e0 = self.walk(x_start, self.values[grid[k]])
            X, err = self.solve_lines_from(x0[None], np.array([e0 <= self.closed_rtol]), self.values[grid][None], k,
                                           np.array([e0]))
            return X[0], err[0]
        spine = grid[..., k].ravel()
        Xs, es = self.solve_grid(spine, shape[:-1], x_start)
        X, err = self.solve_lines_from(Xs, es <= self.closed_rtol, self.values[lines], k, es)
        return X.reshape(-1, X.shape[-1]), err.reshape(-1)

    def _nearest(self, held: np.ndarray, x: np.ndarray) -> int:
        """Index of the row of ``held`` (n, k) nearest the varied joints' values in ``x`` (nv,)
        (in units of :meth:`_units`): where a line's continuation starts."""
        return int(np.argmin(np.linalg.norm((held - x[self.varied_idx]) / self._units(), axis=1)))

    def solve_lines_from(self, X0: np.ndarray, ok0: np.ndarray, targets: np.ndarray, k: int,
                         err0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`solve_lines` with ``X0`` closed near column ``k`` of ``targets`` (R, n, k)
        (``err0``: its residuals where it is closed exactly there), continued outward both
        ways (a line whose first point lies off the branch of the start is still followed
        from the start), rightward first: the leftward lines' predictors read those points."""
        Xr, er = self.solve_lines(X0, ok0, targets[:, k:], err0)
        if k == 0:
            return Xr, er
        # leftward from column k, as closed going right: those points are its history
        Xl, el = self.solve_lines(Xr[:, 0], er[:, 0] <= self.closed_rtol, targets[:, :k + 1][:, ::-1], er[:, 0],
                                  history=(Xr[:, 1:], er[:, 1:]))
        return np.concatenate([Xl[:, ::-1][:, :-1], Xr], axis=1), np.concatenate([el[:, ::-1][:, :-1], er], axis=1)

    def _neighbours(self, flat: np.ndarray) -> np.ndarray:
        """(F, 2k) the grid neighbours of the points ``flat`` (F,): per axis the one before and
        the one after, in that order (-1 where the grid ends)."""
        idx = np.unravel_index(flat, self.shape)
        out = np.full((len(flat), 2 * len(self.shape)), -1, dtype=np.int64)
        strides = np.array([math.prod(self.shape[ax + 1:]) for ax in range(len(self.shape))], dtype=np.int64)
        for ax in range(len(self.shape)):
            for k, dlt in enumerate((-1, 1)):
                j = idx[ax] + dlt
                inside = (j >= 0) & (j < self.shape[ax])
                out[inside, 2 * ax + k] = flat[inside] + dlt * strides[ax]
        return out

    def retry_from_neighbours(self, idx: np.ndarray, win: "_Window") -> None:
        """Retry failed points of ``idx`` (the window's block) from closed grid neighbours
        (neighbours outside the window count as not closed: they are in later blocks, not
        solved yet), round after round, while some point still has a start to try.

        Each round, every failed point tries its first closed neighbour not tried yet (in
        the order of :meth:`_neighbours`; the lookup is vectorised over the failed points).
        Only when no failed point has a closed neighbour left to try, the one nearest the
        nominal pose's held values is walked to from the nominal pose (continuation in
        steps, :meth:`walk`; at most :data:`NOMINAL_WALKS` per call): a point solved in one
        jump from the nominal pose can land on another branch (the 3-UPU's mirror
        assembly or its 3R mode), a continuation stays on the nominal one. The rounds stop
        when no point has a start left (the progress test: every round marks the starts
        it used).
        """
        X_all, err_all, off = win.X, win.err, win.offset
        n_win = len(err_all)
        failed = idx[err_all[idx - off] > self.closed_rtol]
        if failed.size == 0:
            return
        nbr = self._neighbours(failed)  # (F, 2k)
        nbr_local = np.where((nbr >= off) & (nbr - off < n_win), nbr - off, -1)
        tried = np.zeros(nbr.shape, dtype=bool)
        F = np.arange(len(failed))
        walks = 0
        while True:
            open_ = err_all[failed - off] > self.closed_rtol
            nb_ok = (nbr_local >= 0) & (err_all[np.maximum(nbr_local, 0)] <= self.closed_rtol) & ~tried
            first = np.argmax(nb_ok, axis=1)
            use_nb = open_ & nb_ok.any(axis=1)
            if not use_nb.any():
                if walks >= NOMINAL_WALKS or not open_.any():
                    return
                walks += 1
                held = self.x_nominal[self.varied_idx]
                cand = failed[open_]
                vals = self.values[cand]
                g = int(cand[np.argmin(np.abs((vals - held) / self._units()).max(axis=1))])
                x1, e1 = self.walk(self.x_nominal, self.values[np.array([g])][0])
                if e1 > self.closed_rtol:
                    return
                X_all[g - off], err_all[g - off] = x1, e1
                continue
            rows = F[use_nb]
            tried[rows, first[rows]] = True
            x, e = self._solve(X_all[nbr_local[rows, first[rows]]], self.values[failed[rows]])
            good = e <= self.closed_rtol
            w_local = failed[rows[good]] - off
            X_all[w_local] = x[good]
            err_all[w_local] = e[good]

    def blocks(self) -> list[range]:
        """Consecutive flat-index ranges, each a whole number of grid lines (or a 1-D segment)."""
        P = len(self.values)
        line = self.shape[-1]
        if len(self.shape) == 1:
            size = BLOCK_POINTS
        else:
            size = max(1, BLOCK_POINTS // line) * line
        return [range(i, min(P, i + size)) for i in range(0, P, size)]

    def context_points(self) -> int:
        """Points before a block that its closing and locating read: the neighbours along the
        first axis (``prod(shape[1:])`` back), and for a 1-D scan the last two points."""
        return max(2, math.prod(self.shape[1:])) if len(self.shape) == 1 else math.prod(self.shape[1:])

    def spine(self) -> tuple[int, dict]:
        """``(k, points)``: the spine of a grid of two or more axes, the column ``k`` of grid
        lines nearest the nominal pose along the last axis and one closed pose a line
        there, keyed by its flat grid index (closed once, from the nominal pose, unless
        given: ``scan(spine=)``)."""
        if self._spine_column is None:
            self._spine_column = self._nearest(self.values[np.arange(self.shape[-1])], self.x_nominal)
        if self._spine is None:
            spine_flat = np.arange(self._spine_column, len(self.values), self.shape[-1])  # column k of every line
            self._spine = dict(zip(spine_flat.tolist(), zip(*self.solve_grid(spine_flat, self.shape[:-1],
                                                                             self.x_nominal))))
        return self._spine_column, self._spine

    def close_block(self, block: np.ndarray, win: "_Window") -> None:
        """Close every point of a block (results into the window's last ``len(block)`` rows)."""
        if len(self.shape) == 1:
            x_start = self.x_nominal if int(block[0]) == 0 or win.last_closed is None else win.last_closed
            X, err = self.solve_grid(block, (len(block),), x_start)
        else:
            k, spine = self.spine()
            n_line = self.shape[-1]
            first = int(block[0]) // n_line
            need = range(first, first + len(block) // n_line)
            ahead: dict[int, tuple[np.ndarray, np.ndarray]] = getattr(self, "_ahead", {})
            missing = [i for i in need if i not in ahead]
            if missing:
                # this block's lines not yet closed and the next ones', up to LOOKAHEAD_POINTS:
                # every line goes on from its own spine point alone, so solving more lines
                # together (fewer, larger batches) gives the same poses
                start = missing[0]
                n_lines = max(need.stop - start, LOOKAHEAD_POINTS // n_line)
                todo = np.arange(start, min(start + n_lines, len(self.values) // n_line))
                lines = todo[:, None] * n_line + np.arange(n_line)
                starts = [spine[int(l[k])] for l in lines]
                X0 = np.array([s[0] for s in starts])
                e0 = np.array([s[1] for s in starts])
                Xl, el = self.solve_lines_from(X0, e0 <= self.closed_rtol, self.values[lines], k, e0)
                ahead.update({int(i): (Xl[j], el[j]) for j, i in enumerate(todo)})
            self._ahead = ahead
            mine = [ahead.pop(i) for i in need]
            X = np.concatenate([m[0] for m in mine])
            err = np.concatenate([m[1] for m in mine])
        n = len(block)
        win.X[-n:], win.err[-n:] = X, err
        self.retry_from_neighbours(block, win)

    def _segments(self, win: "_Window", n_block: int) -> tuple[np.ndarray, int]:
        """The lines of the window's block in window positions, and the first pair owned.

        A 2-D+ block is whole lines (pairs from 0); a 1-D block continues the window's
        context points, so its lines are one line through them, and the pairs owned are
        those ending in the block."""
        n_win = len(win.err)
        if len(self.shape) == 1:
            return np.arange(n_win)[None, :], n_win - n_block
        base = n_win - n_block
        return base + np.arange(n_block).reshape(-1, self.shape[-1]), 0

    def locate(self, win: "_Window", n_block: int, iterations: int = 48,
               transition_iterations: int = 30) -> tuple[list[dict], list[dict], list[dict]]:
        """Locate, along the last varied joint on the lines of the window's last ``n_block``
        points, the singular configurations and the mode changes between grid points.

        * workspace boundaries: between a closed point and a neighbour that does not
          close, continuing from the closed side (:class:`_BoundarySearch`): the loops stop
          closing where the forward displacement folds, a singular pose, extrapolated from
          the closed poses met and then solved for;
        * interior minima of the distance to singularity (below ``tol.refine_distance`` and ten times
          below both neighbours): golden-section search between the neighbours;
        * mode transitions: between closed neighbours of different operation modes,
          bisection continuing from the first point's side (see
          :func:`cdof.operation_modes.locate_transitions`, the same steps).

        The three searches run in lockstep: one batched closure a step for every segment
        of every kind still searching (each row's Newton steps depend on that row alone, so
        the results are those of separate searches). Returns (boundary points, interior minima,
        transitions), each point's ``operation_mode`` still to be numbered
        (:meth:`number_modes`).
        """
        X_all, err_all, distance, G = win.X, win.err, win.distance, win.index
        ok = err_all <= self.closed_rtol
        mode = np.where(ok, win.mode, -1)
        lines, first_pair = self._segments(win, n_block)
        k_last = len(self.axes) - 1
        segs_b, segs_m, segs_t = [], [], []
        behind_b = []  # per boundary segment, the grid point before its closed end (-1: none closed)
        for line in lines:
            for j in range(max(first_pair, 1), len(line)):
                a, b = line[j - 1], line[j]
                if ok[a] != ok[b]:
                    segs_b.append((a, b) if ok[a] else (b, a))
                    c = j - 2 if ok[a] else j + 1
                    behind_b.append(int(line[c]) if 0 <= c < len(line) and ok[line[c]] else -1)
            for j in range(max(first_pair - 1, 1), len(line) - 1):
                i = line[j]
                if ok[line[j - 1]] and ok[i] and ok[line[j + 1]] and distance[i] < self.tol.refine_distance and \
                        distance[i] * 10 < min(distance[line[j - 1]], distance[line[j + 1]]):
                    segs_m.append((line[j - 1], i, line[j + 1]))
        segs_t = [(line[j - 1], line[j]) for line in lines for j in range(max(first_pair, 1), len(line))
                  if ok[line[j - 1]] and ok[line[j]] and mode[line[j - 1]] != mode[line[j]]]
        nb, nm, nt = len(segs_b), len(segs_m), len(segs_t)
        if nb:
            good = np.array([a for a, _ in segs_b])
            bad = np.array([b for _, b in segs_b])
            bh = np.array(behind_b)
            fold = _BoundarySearch(self, self.values[G[good]], self.values[G[bad]], X_all[good], iterations,
                                   (bh >= 0, self.values[G[np.maximum(bh, 0)]], X_all[np.maximum(bh, 0)]))
        if nm:
            A = np.array([a for a, _, _ in segs_m])
            C = np.array([c for _, _, c in segs_m])
            lo, hi = self.values[G[A]][:, k_last].copy(), self.values[G[C]][:, k_last].copy()
            base = self.values[G[A]].copy()
            xa = X_all[np.array([m for _, m, _ in segs_m])].copy()
            gold = (math.sqrt(5) - 1) / 2
            e0 = self.engine.evaluate(xa, with_actuation_completion=False).end_effectors[0]
            ref = [e0.generic_ranks_at(b) for b in range(len(xa))]
        if nt:
            TA = np.array([a for a, _ in segs_t])
            TB = np.array([b for _, b in segs_t])
            key_a = [self.modes.keys[int(m)] for m in mode[TA]]  # the grid rows' own mode keys
            tt_lo, tx_lo = self.values[G[TA]].copy(), X_all[TA].copy()
            tt_hi = self.values[G[TB]].copy()

        def with_last(t):
            targets = base.copy()
            targets[:, k_last] = t
            return targets

        for it in range(max(iterations if nb or nm else 0, transition_iterations if nt else 0) + 1):
            starts, targets = [], []
            run_m, run_t = nm and it < iterations, nt and it < transition_iterations
            run_b = bool(nb) and bool(fold.active.any())
            if run_b:
                xb, tb = fold.propose()
                run_b = len(xb) > 0
            if not (run_b or run_m or run_t):
                break
            if run_b:
                nb_run = len(xb)
                starts.append(xb)
                targets.append(tb)
            if run_m:
                c1, c2 = hi - gold * (hi - lo), lo + gold * (hi - lo)
                starts += [xa, xa]
                targets += [with_last(c1), with_last(c2)]
            if run_t:
                t_mid = 0.5 * (tt_lo + tt_hi)
                starts.append(tx_lo)
                targets.append(t_mid)
            x, e = self._solve(np.concatenate(starts), np.concatenate(targets), dense=True)
            closed = e <= self.closed_rtol
            k = 0
            if run_b:
                fold.update(x[k:k + nb_run], closed[k:k + nb_run])
                k += nb_run
            if run_m:
                x1, x2 = x[k:k + nm], x[k + nm:k + 2 * nm]
                d12 = self.engine.distance_given(x[k:k + 2 * nm], ref + ref)
                d12 = np.where(closed[k:k + 2 * nm], d12, np.inf)
                left = d12[:nm] < d12[nm:]
                hi = np.where(left, c2, hi)
                lo = np.where(left, lo, c1)
                xa = np.where(left[:, None], x1, x2)
                k += 2 * nm
            if run_t:
                xt, ct = x[k:k + nt], closed[k:k + nt]
                same = np.zeros(nt, dtype=bool)  # closed in the first point's mode (only closed poses classified)
                c_i = np.nonzero(ct)[0]
                if c_i.size:
                    keys = [ModeKey(p, d) for p, d in self.engine.mode_keys(xt[c_i])]
                    same[c_i] = [kk == key_a[j] for kk, j in zip(keys, c_i)]
                tt_lo[same], tx_lo[same] = t_mid[same], xt[same]
                other = ~same & ct
                tt_hi[other] = t_mid[other]
                tt_hi[~ct] = t_mid[~ct]
        bounds = self._describe_points(*fold.result(), "workspace boundary") if nb else []
        minima: list[dict] = []
        if nm:
            targets = with_last(0.5 * (lo + hi))
            x, _ = self._solve(xa, targets, dense=True)
            minima = self._describe_points(x, targets, "interior minimum")
        transitions: list[dict] = []
        if nt:
            pb = self.engine.evaluate(tx_lo)
            res = self.residual(pb.x)
            found = _engine_columns(self, pb)
            for j, (a, b) in enumerate(segs_t):
                if not res[j] <= self.closed_rtol:
                    continue
                p = self._point(pb, j, tt_lo[j], "mode transition", found, res[j])
                p.update(from_mode=int(mode[a]), to_mode=int(mode[b]), between=[int(G[a]), int(G[b])],
                         values_after={ax.joint: float(tt_hi[j][i]) for i, ax in enumerate(self.axes)})
                transitions.append(p)
        return bounds, minima, transitions

    def residual(self, X: np.ndarray) -> np.ndarray:
        """(B,) largest closure error (dimensionless) at the joint values ``X`` (B, nv), as
        the grid rows' ``residual`` (no iteration: ``X`` is not moved)."""
        if len(X) == 0:
            return np.zeros(0)
        return solve_closure(self.layout, X, self.free, self.scale.length_scale_m, tol=self.tol.closure_rtol,
                             max_iterations=0)[1]

    def _describe_points(self, X: np.ndarray, targets: np.ndarray, where: str) -> list[dict]:
        pb = self.engine.evaluate(X)
        res = self.residual(pb.x)
        found = _engine_columns(self, pb)
        out = []
        for j in range(len(X)):
            if not res[j] <= self.closed_rtol or (pb.distance[j] > self.tol.refine_distance and not pb.kinds[j]):
                continue  # not closed (no row), or a boundary that is not singular
            out.append(self._point(pb, j, targets[j], where, found, res[j]))
        return out

    def _point(self, pb: PoseBatch, j: int, target: np.ndarray, where: str,
               found: tuple[dict[str, np.ndarray], list[ModeKey]], residual: float) -> dict:
        """A located point; its ``operation_mode`` is numbered later (:meth:`number_modes`),
        in the order the points are written, its mode key kept until then under ``_key``, and
        its row's columns (``found`` of the batch ``pb``, see :func:`_engine_columns`; its
        ``residual``) under ``_row`` (the located rows are written from them, not evaluated again)."""
        e = pb.end_effectors[0]
        cols, keys = found
        key = keys[j]
        row = {name: arr[j] for name, arr in cols.items()}
        row["residual"] = float(residual)
        return {"values": {a.joint: float(target[i]) for i, a in enumerate(self.axes)},
                "kinds": pb.kinds[j] or ["near-singular"], "distance": float(pb.distance[j]),
                "joint_values": pb.x[j].copy(), "where": where,
                "ee_dof": int(e.counts.ee_dof[j]), "uncontrolled": int(pb.uncontrolled[j]),
                "motion_pattern": key.motion_pattern, "operation_mode": -1, "_key": key, "_row": row}

    def number_modes(self, points: list[dict]) -> None:
        """Number the operation modes of located points, in this order (modes numbered as met)."""
        for p in points:
            key = p.pop("_key", None)
            if key is not None:
                p["operation_mode"] = self.modes.index(key)

    def located_columns(self, points: list[dict]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(residual (L,), every column of :data:`COLUMNS` but ``index``) of the located rows
        ``points`` (their modes numbered, :meth:`number_modes`), from the columns each kept
        when it was located (``_row``, dropped here): the same as :func:`_block_columns` at
        their joint values (the engine's numbers of a pose do not depend on its batch)."""
        rows = [p.pop("_row") for p in points]
        err = np.array([r["residual"] for r in rows], dtype=float)
        if not rows:
            return err, _placed_columns(self, err, np.zeros(0, dtype=bool), None)
        names = [k for k in rows[0] if k != "residual"]
        got = {k: np.array([r[k] for r in rows] + [None], dtype=object)[:-1] if k in TEXT_COLUMNS
               else np.array([r[k] for r in rows]) for k in names}
        keys = [ModeKey(p["motion_pattern"], int(r["constraint_rank"])) for p, r in zip(points, rows)]
        valid = err <= self.closed_rtol  # every located point closed (only those are kept)
        return err, _placed_columns(self, err, valid, ({k: v[valid] for k, v in got.items()},
                                                       [k for k, v in zip(keys, valid) if v]))


class _Window:
    """The points a block needs: the last :meth:`_Scanner.context_points` points before it
    (closed configurations, residuals, distances, modes) and the block itself.

    Attributes:
        index: (W,) flat grid indices of the rows (consecutive).
        X: (W, nv) closed configurations; err: (W,) residuals; distance, mode: (W,).
        last_closed: the last closed configuration before the block (the 1-D walk's start), or None.
    """

    def __init__(self, nv: int, context: int):
        self.context = context
        self.index = np.zeros(0, dtype=int)
        self.X = np.zeros((0, nv))
        self.err = np.zeros(0)
        self.distance = np.zeros(0)
        self.mode = np.zeros(0, dtype=int)
        self.last_closed: np.ndarray | None = None
        self._tail_closed: np.ndarray | None = None

    @property
    def offset(self) -> int:
        return int(self.index[0]) if len(self.index) else 0

    def open_block(self, block: np.ndarray) -> None:
        """Keep the context before ``block`` and make room for it (unsolved: err = inf)."""
        keep = slice(max(0, len(self.index) - self.context), None)
        n = len(block)
        self.index = np.concatenate([self.index[keep], block])
        self.X = np.concatenate([self.X[keep], np.zeros((n, self.X.shape[1]))])
        self.err = np.concatenate([self.err[keep], np.full(n, np.inf)])
        self.distance = np.concatenate([self.distance[keep], np.zeros(n)])
        self.mode = np.concatenate([self.mode[keep], np.full(n, -1, dtype=int)])

    def set_block(self, X: np.ndarray, err: np.ndarray, distance: np.ndarray, mode: np.ndarray,
                  closed_rtol: float) -> None:
        """The block's final rows (its last ``len(X)`` entries)."""
        n = len(X)
        self.X[-n:], self.err[-n:], self.distance[-n:], self.mode[-n:] = X, err, distance, mode
        done = np.nonzero(err <= closed_rtol)[0]
        if done.size:
            self.last_closed = X[done[-1]].copy()


def scan_header(axes: Sequence[ScanAxis], joints: Sequence[str]) -> list[str]:
    """The column names of a scan file of ``axes`` over a mechanism of movable ``joints``."""
    return LEAD_COLUMNS + [a.joint for a in axes] + COLUMNS[1:] + [f"x_{j}" for j in joints]


def scan_options(loaded: LoadedMechanism, axes: Sequence[ScanAxis], at: dict | None, end_effector: str,
                 header: Sequence[str], use_limits: bool, tol: Tolerances) -> dict:
    """The ``# options:`` record of a scan file (what ``--resume`` compares)."""
    return {"vary": [[a.joint, a.lo, a.hi, a.n] for a in axes], "at": dict(sorted((at or {}).items())),
            "actuated": list(loaded.spec.actuated), "end_effector": end_effector, "columns": list(header),
            "use_limits": bool(use_limits),
            "tolerances": {k: v for k, v in dataclasses.asdict(tol).items() if k != "expect_rtol"}}


def _progress(done: int, total: int, started: float, stream) -> None:
    frac = done / max(total, 1)
    bar = "#" * int(30 * frac)
    rate = done / max(time.perf_counter() - started, 1e-9)
    stream.write(f"\rscan [{bar:<30}] {done}/{total} points ({100 * frac:.0f}%), {rate:,.0f}/s")
    stream.flush()


@dataclass(frozen=True)
class GridSpine:
    """The closed spine of a grid of two or more axes: along the last axis, the column ``k``
    nearest the nominal pose; on it, one closed point per grid line (lines numbered in C
    order over the other axes), as a scan of the whole grid closes them.

    Attributes:
        column: ``k``.
        points: line number -> (closed joint values (nv,), residual).
    """

    column: int
    points: dict

    def for_rows(self, first_row: int, n_rows: int, lines_per_row: int, n_last: int) -> tuple[int, dict]:
        """``(k, points)``: the spine points of the lines of the ``n_rows`` rows from
        ``first_row`` of the first axis (``lines_per_row`` lines each, ``n_last`` points a
        line), keyed by the flat grid index within those rows of each line's point in
        column ``k`` (the whole grid's column: on a symmetric grid two columns may be
        equally near the nominal pose, and the block must take the grid's)."""
        base = first_row * lines_per_row
        return self.column, {local * n_last + self.column: self.points[base + local]
                             for local in range(n_rows * lines_per_row)}


def close_spine(loaded: LoadedMechanism, axes: Sequence[ScanAxis], end_effector: str | None = None,
                at: dict[str, float] | None = None, tol: Tolerances | None = None,
                use_limits: bool = True) -> GridSpine:
    """The :class:`GridSpine` of the grid of ``axes`` (two or more), closed from the nominal
    pose as :func:`scan` closes it for the whole grid: a block of rows scanned with it
    (``scan(..., spine=)``) continues its lines from the same points, wherever it runs."""
    sc = _Scanner(loaded, list(axes), end_effector, dict(at or {}), tol or Tolerances(), use_limits)
    k, points = sc.spine()
    n_last = sc.shape[-1]
    return GridSpine(k, {flat // n_last: point for flat, point in points.items()})


def scan(model, vary: Sequence[ScanAxis | str], *, loops=None, end_effector: str | None = None,
         actuated: Sequence[str] | None = None, at: dict[str, float] | None = None,
         tol: Tolerances | None = None, out: "str | os.PathLike | scan_files.MemoryOutput | None" = None,
         resume: bool = False,
         progress: bool | None = None, on_block: Callable[[int, int], None] | None = None,
         use_limits: bool = True, strict: bool = False, force: bool = False,
         keep: bool | None = None, spine: tuple[int, dict] | None = None) -> ScanResult:
    """Scan a grid of actuator values; return every point's counts as numpy arrays.

    Args:
        model: a URDF path or a :class:`cdof.api.LoadedMechanism`.
        vary: the varied joints, :class:`ScanAxis` or ``"J=LO:HI:N"`` strings.
        loops, actuated: as for :func:`cdof.api.load`.
        end_effector: the link analysed (default: the sidecar's first).
        at: joints held at other values than q = 0 while closing the nominal pose.
        tol: thresholds.
        out: CSV file the points are written to, block by block, as they are computed (or a
            :class:`cdof.scan_files.MemoryOutput`: the file's text kept in memory).
        resume: finish an interrupted scan in ``out`` (its complete blocks are kept);
            refused when ``out`` was written for another model, grid or option set.
        force: overwrite an existing ``out`` that is not a scan of these options.
        progress: draw a progress bar on stderr (default: when stderr is a terminal).
        on_block: called with (points done, points in all) after each block.
        use_limits: honour the URDF joint limits (False: ``--ignore-limits``).
        strict: a value of ``at`` or ``vary`` outside a limit is an error, not a warning.
        keep: keep every grid point's arrays in the result. Default: yes without ``out``
            (the arrays are the result: about 300 bytes a point), and with ``out`` only
            for grids of at most :data:`KEEP_POINTS` points. Otherwise the points are
            streamed to ``out`` block by block and not kept: memory stays flat (a few
            blocks' worth) however large the grid; the result's per-point arrays are
            then empty and :attr:`ScanResult.counts` holds the summary.
        spine: for a grid of two or more axes that is a run of rows of the first axis of
            a larger grid (a block of a block scan), ``(k, points)``: that grid's spine column
            and the closed spine points of this grid's lines (:meth:`GridSpine.for_rows` of
            :func:`close_spine`); the lines continue from them instead of from a spine closed
            for this grid alone.

    Every number of a row comes from :class:`cdof.pose_engine.PoseEngine` at the row's
    closed joint values, as ``cdof check --at`` computes it there. Continuation follows
    the branch of the nominal pose; a point whose motion pattern or constraint rank
    differs from the nominal pose's carries another ``operation_mode`` (numbered as
    met), and each change between neighbours along the last varied joint is located
    by bisection (:attr:`ScanResult.transitions`).

    Returns:
        The :class:`ScanResult`.
    """
    tol = tol or Tolerances()
    axes = [parse_vary(v) if isinstance(v, str) else v for v in vary]
    if not axes:
        raise InputError("scan: give at least one --vary J=LO:HI:N")
    if not all(isinstance(a, ScanAxis) for a in axes):
        raise InputError("scan: vary must hold ScanAxis values or 'J=LO:HI:N' strings")
    if math.prod(a.n for a in axes) > MAX_POINTS:
        raise InputError(f"--vary: {' x '.join(str(a.n) for a in axes)} grid points are more than "
                         f"{MAX_POINTS:,}; scan a coarser grid")
    loaded = model if isinstance(model, LoadedMechanism) else load(model, loops, actuated, None)
    sc = _Scanner(loaded, axes, end_effector, dict(at or {}), tol, use_limits)
    if spine is not None and len(axes) > 1:
        sc._spine_column, sc._spine = int(spine[0]), dict(spine[1])
    if strict and sc.warnings:
        raise InputError(sc.warnings[0] + " (--strict)")
    P = len(sc.values)
    nv = sc.layout.nv
    keep_arrays = (out is None or P <= KEEP_POINTS) if keep is None else bool(keep)
    header = scan_header(axes, sc.joints)
    show = sys.stderr.isatty() if progress is None else progress
    started = time.perf_counter()

    Pk = P if keep_arrays else 0
    X_all = np.zeros((Pk, nv))
    store: dict[str, np.ndarray] = {
        name: (np.empty(Pk, dtype=object) if name in TEXT_COLUMNS else
               np.zeros(Pk, dtype=float if name in FLOAT_COLUMNS else int)) for name in COLUMNS[1:]}
    counts = ScanCounts(points=P)
    written: list[list[str]] = []
    blocks = sc.blocks()
    nominal = {"nominal_mode": sc.modes.nominal.as_dict(0)}
    output: scan_files.ScanOutput | None = None
    resumed_generic = None
    if out is not None:
        title = (f"cdof scan of {loaded.spec.name}: end-effector {sc.ee}; "
                 + "; ".join(f"{a.joint} = {a.lo}:{a.hi}:{a.n}" for a in axes))
        options = scan_options(loaded, axes, at, sc.ee, header, use_limits, tol)
        if isinstance(out, scan_files.MemoryOutput):  # a block of a block scan: the file's text in memory
            output = out.start(scan_files.ScanIdentity(scan_files.model_fingerprint(loaded.spec, loops), options),
                               header, title)
        else:
            output = scan_files.ScanOutput.open(out, spec=loaded.spec, loops_path=loops, options=options,
                                                header=header, title=title, resume=resume, force=force)
        written, resumed_generic = output.kept_rows([len(b) for b in blocks], range(P))
    win = _Window(nv, sc.context_points())
    bounds: list[dict] = []
    minima: list[dict] = []
    transitions: list[dict] = []

    def finish_block(idx: np.ndarray, X: np.ndarray, err: np.ndarray, cols: dict[str, np.ndarray]) -> None:
        """A block's rows are final: keep them (or count them), move the window, locate along its lines."""
        if keep_arrays:
            X_all[idx] = X
            for name, arr in cols.items():
                store[name][idx] = arr
        counts.add(cols)
        win.set_block(X, err, cols["distance"], cols["operation_mode"], sc.closed_rtol)
        b, m, t = sc.locate(win, len(idx))
        bounds.extend(b)
        minima.extend(m)
        transitions.extend(t)

    try:
        done = 0
        first_block = 0
        if written:  # the kept blocks: their rows as read back (17 digits: the same doubles)
            pos = {name: i for i, name in enumerate(header)}
            while first_block < len(blocks) and done + len(blocks[first_block]) <= len(written):
                idx = np.arange(blocks[first_block].start, blocks[first_block].stop)
                rows = written[done:done + len(idx)]
                try:
                    X = np.array([[float(v) for v in row[len(header) - nv:]] for row in rows]).reshape(len(idx), nv)
                    cols = {name: (np.array([row[pos[name]] for row in rows], dtype=object) if name in TEXT_COLUMNS
                                   else np.array([float(row[pos[name]]) for row in rows]).astype(
                                       float if name in FLOAT_COLUMNS else int)) for name in COLUMNS[1:]}
                except ValueError:
                    raise InputError(f"--resume: {out}: a kept row holds a value that is not a number (the file "
                                     "was edited or is corrupt): drop --resume and add --force") from None
                for row in rows:
                    if int(float(row[pos["closed"]])):
                        sc.modes.index(ModeKey(row[pos["motion_pattern"]], int(float(row[pos["constraint_rank"]]))))
                win.open_block(idx)
                finish_block(idx, X, cols["residual"], cols)
                done += len(idx)
                first_block += 1
            del written
        if output:
            output.begin()
            if resumed_generic is None:  # a fresh file: the record and the column names
                output.generic(nominal)
        for rng in blocks[first_block:]:
            idx = np.arange(rng.start, rng.stop)
            win.open_block(idx)
            sc.close_block(idx, win)
            X, err = win.X[-len(idx):].copy(), win.err[-len(idx):].copy()
            valid = err <= sc.closed_rtol
            cols = _block_columns(sc, X, err, valid)
            if output:
                output.block([idx, np.zeros(len(idx), dtype=int), sc.values[idx]]
                             + [cols[name] for name in COLUMNS[1:]] + [X])
            finish_block(idx, X, err, cols)
            done += len(idx)
            if show:
                _progress(done, P, started, sys.stderr)
            if on_block:
                on_block(done, P)
        points = bounds + minima
        located = points + transitions
        sc.number_modes(located)  # as met: after every grid row, in the order the located rows are written
        LX = np.array([p["joint_values"] for p in located]).reshape(len(located), nv)
        LT = np.array([[p["values"][a.joint] for a in axes] for p in located]).reshape(len(located), len(axes))
        lerr, lcols = sc.located_columns(located)
        if output:
            output.block([P + np.arange(len(located)), np.ones(len(located), dtype=int), LT]
                         + [lcols[name] for name in COLUMNS[1:]] + [LX])
            for sp in points:
                vals = ", ".join(f"{k} = {v:.17g}" for k, v in sp["values"].items())
                output.comment(f"singular point ({sp['where']}): {vals}: {'+'.join(sp['kinds'])}, "
                               f"distance {sp['distance']:.3g}")
            for tr in transitions:
                vals = ", ".join(f"{k} = {v:.17g}" for k, v in tr["values"].items())
                output.comment(f"mode transition: {vals}: mode {tr['from_mode']} -> {tr['to_mode']} "
                               f"({'+'.join(tr['kinds'])})")
            output.finish()
    finally:
        if output:
            output.close()
        if show:
            sys.stderr.write("\n")
    counts.per_mode_names = {m["index"]: m["motion_pattern"] for m in sc.modes.modes()}
    grid = _result(sc, axes, sc.values[np.arange(Pk)], store, X_all, nominal)
    return dataclasses.replace(grid, singular_points=points, transitions=transitions, warnings=list(sc.warnings),
                               located=_result(sc, axes, LT, lcols, LX, nominal), counts=counts)


def _result(sc: "_Scanner", axes: list[ScanAxis], values: np.ndarray, store: dict[str, np.ndarray],
            X: np.ndarray, nominal: dict) -> ScanResult:
    """A :class:`ScanResult` of rows: ``values`` (P, k), every column in ``store`` (P,), ``X`` (P, nv)."""
    return ScanResult(
        axes=list(axes), values=values, closed=store["closed"].astype(bool), residual=store["residual"],
        mobility=store["mobility"], ee_dof=store["ee_dof"], constraint_rank=store["constraint_rank"],
        controlled=store["controlled"].astype(bool), uncontrolled=store["uncontrolled"], cdof=store["cdof"],
        ik_motions=store["ik_motions"], singular=store["singular"].astype(bool),
        singularity=store["singularity"], distance=store["distance"], joint_values=X,
        joints=list(sc.joints), generic=nominal,
        axis_is_prismatic=[bool(sc.layout.prismatic[1 + i]) for i in sc.varied_idx],
        within_limits=store["within_limits"].astype(bool),
        finite_mobility=store["finite_mobility"], motion_pattern=store["motion_pattern"],
        operation_mode=store["operation_mode"], modes=sc.modes.modes())


def _block_columns(sc: "_Scanner", X: np.ndarray, err: np.ndarray, valid: np.ndarray) -> dict[str, np.ndarray]:
    """Every column of a block's rows (see :data:`COLUMNS`), from the engine at the closed points."""
    rows = np.nonzero(valid)[0]
    found = _engine_columns(sc, sc.engine.evaluate(X[rows])) if rows.size else None
    return _placed_columns(sc, err, valid, found)


def _engine_columns(sc: "_Scanner", pb: PoseBatch) -> tuple[dict[str, np.ndarray], list[ModeKey]]:
    """The engine's columns of closed rows from their :class:`PoseBatch` (every column of
    :data:`COLUMNS` but ``closed``, ``residual`` and ``operation_mode``), and their mode keys."""
    e = pb.end_effectors[0]
    cols: dict[str, np.ndarray] = {
        "within_limits": pb.within_limits.astype(int), "mobility": pb.mobility, "finite_mobility": pb.finite_mobility,
        "ee_dof": e.counts.ee_dof, "constraint_rank": e.counts.constraint_rank, "uncontrolled": pb.uncontrolled,
        "cdof": pb.cdof, "ik_motions": e.counts.ik_motions, "controlled": pb.controlled.astype(int),
        "singular": pb.singular.astype(int), "distance": pb.distance}
    keys = keys_of(pb)
    cols["motion_pattern"] = np.array([k.motion_pattern for k in keys] + [None], dtype=object)[:-1]
    cols["singularity"] = np.array(["+".join(k) for k in pb.kinds] + [None], dtype=object)[:-1]
    return cols, keys


def _placed_columns(sc: "_Scanner", err: np.ndarray, valid: np.ndarray,
                    found: tuple[dict[str, np.ndarray], list[ModeKey]] | None) -> dict[str, np.ndarray]:
    """Every column of :data:`COLUMNS` (but ``index``) of ``n`` rows, ``found`` (from
    :func:`_engine_columns`) holding the closed ones' (``valid``, in order); the others
    are the failed rows' (-1, "no-closure"). Operation modes numbered by ``sc.modes`` in row order."""
    n = len(err)
    rows = np.nonzero(valid)[0]
    cols: dict[str, np.ndarray] = {
        "closed": valid.astype(int), "residual": err, "within_limits": np.zeros(n, dtype=int),
        "motion_pattern": np.array([""] * n, dtype=object), "singularity": np.array(["no-closure"] * n, dtype=object),
        "distance": np.zeros(n)}
    for name in ("mobility", "finite_mobility", "ee_dof", "operation_mode", "constraint_rank", "uncontrolled",
                 "cdof", "ik_motions"):
        cols[name] = np.full(n, -1, dtype=int)
    cols["controlled"] = np.zeros(n, dtype=int)
    cols["singular"] = np.zeros(n, dtype=int)
    if rows.size == 0 or found is None:
        return cols
    got, keys = found
    for name, arr in got.items():
        cols[name][rows] = arr
    cols["operation_mode"][rows] = [sc.modes.index(k) for k in keys]
    return cols


__all__ = ["KEEP_POINTS", "ScanAxis", "ScanCounts", "ScanResult", "scan_header", "scan_options", "parse_vary", "scan"]
