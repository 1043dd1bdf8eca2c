"""Every numerical threshold of cdof, in one frozen value passed down.

All thresholds are relative or dimensionless, so that the answers do not depend
on the unit of length: screws are compared after their linear parts are divided
by the mechanism's characteristic length (see :mod:`cdof.screws`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace


@dataclass(frozen=True)
class Tolerances:
    """Thresholds of the analysis.

    Attributes:
        rank_rtol: a singular value counts as zero when it is below ``rank_rtol``
            times the largest singular value of the same (scaled) matrix.
        uncertain_gap: a rank decision is flagged uncertain when a kept or dropped
            singular value lies within this factor of ``rank_rtol`` (no clear gap
            separates what counts from what does not). The defaults keep CAD noise
            (singular values ~1e-7, relative) clearly on the dropped side.
        pitch_rtol: a pitch below ``pitch_rtol`` times the characteristic length
            counts as zero (a pure rotation or a pure force). Axes rounded to 1e-6 (a
            CAD export) give the motions of a planar linkage pitches of up to a few 1e-5
            lengths, which must stay rotations.
        closure_rtol: the loops count as closed when every position error is below
            ``closure_rtol`` times the characteristic length and every angle error
            below ``closure_rtol`` radians.
        closure_max_iterations: Newton / Levenberg-Marquardt iterations before giving up.
        closure_fail_rtol: after the iterations, a residual above this (relative)
            means the loop cannot close; between ``closure_rtol`` and this the
            result is kept and the residual reported (CAD exports of overconstrained
            linkages close only to their rounding).
        closure_note_rtol: above this (relative) the report notes that the loops
            close only approximately.
        closure_max_step: largest change of one joint in one closure step [rad, or
            characteristic lengths for a prismatic joint].
        closure_restart_sizes: when the closure stalls, the sizes of the perturbations
            it restarts from [rad, or characteristic lengths], smallest first.
        closure_restart_iterations: iterations of each restart at most.
        closure_floor_factor, closure_floor_repeats: restarts that end within this
            factor of the best residual, this many times, mean the residual is the
            model's own (CAD rounding): the restarts stop and the best pose is kept.
        expect_rtol: ``--expect KEY~VALUE`` holds when the report's number is within
            this fraction of VALUE (``KEY=VALUE`` is exact up to float rounding).
        pair_meet_rtol: two revolute axes on a cross link meet (a universal pair) when
            they pass within ``pair_meet_rtol`` times the characteristic length
            (:mod:`cdof.pairs`).
        singularity_near: the page's plain-words reading of the distance to singularity
            (``min sigma_r / sigma_1``, scale-free): "singular" where the report says so,
            "near" below this value, "far" at or above it.
        scan_closed_rtol: a scan point, a nearby move or a substep counts as closed when
            its largest relative closure error is below this, or below
            ``closed_floor_factor`` times the error of the pose it starts from (a CAD
            file rounded to 1e-6 closes only to its rounding), never above
            ``closure_fail_rtol`` (see :meth:`closed_threshold`).
        closed_floor_factor: see ``scan_closed_rtol``.
        rank_rtol_min, rank_rtol_max: the range of ``rank_rtol`` the batched engine
            supports (its singular values come from Gram matrices, so a threshold
            below about 1e-7 would sit in the rounding of the squared values).
        nearby_step: length of the moves along tangent directions that give the
            nearby assembled poses (dimensionless: radians, or characteristic lengths).
        nearby_iterations: Gauss-Newton iterations when re-closing a nearby move (a move
            that snaps back converges only linearly, halving its distance each time).
        nearby_samples: number of random tangent moves behind the generic ranks.
        predictor_bend: a scan's higher-order prediction of a point from the points before
            it on its line is used only where its correction to the secant (or linear
            interpolation) is at most this fraction of that safe prediction's step (scaled
            joint values): where the line bends faster (a fold, a singular pose near) the
            safe one is used (:mod:`cdof.scanning`).
        ambient_samples: number of random joint values (assembled or not) whose ranks give
            each matrix's largest rank, the bound of the regular-pose certificate
            (:meth:`cdof.pose_engine.PoseEngine.ambient_ranks`).
        moved_fraction: a re-closed move that ends nearer than this fraction of
            ``nearby_step`` to the pose has snapped back (no finite motion that way).
        branch_angle: two nearby poses lie on different branches when the sine of the
            largest principal angle between their tangent spaces exceeds this.
        branch_read_step: where branches meet, each branch's mobility and motion pattern are read
            at a pose this far along it (dimensionless: radians, or characteristic lengths),
            away from the other branches (:mod:`cdof.finite_mobility`): near where they meet
            the free motions are too ill-conditioned to read.
        second_order_rtol: a second-order obstruction (the part of the closure's
            second derivative outside the Jacobian's range, relative) above this means
            a tangent direction has no curve of assembled poses through the pose.
        refine_distance: a scan refines interior minima of the distance to singularity
            below this, and keeps located points this near to singular.
        limit_rtol: a joint within this (rad, or characteristic lengths) of a URDF
            limit sits on it; a value beyond it by more is outside.
        closure_alone_starts: when the loops cannot close, the failing loop is closed
            alone over the joints of its own cycle from this many starts, to tell a
            loop that cannot close at all from one that conflicts with the others.
        parallel_axes_rtol: joint axes count as parallel (a planar chain) when the
            sine of the angle between them is below this.
        idle_prune_factor: a candidate rod of the idle-motion search is skipped, without
            its null-space computation, when the unit screws of the joints that could move
            it (with everything else held) are independent with a smallest-to-largest
            singular value ratio above ``idle_prune_factor * rank_rtol``: far from any
            rank decision, the rod cannot move alone
            (:meth:`cdof.screw_systems.WholeMotions.idle_dimension`).
        branch_step: longest substep of a continuation (:func:`cdof.branch_following.follow_branch`:
            slider moves, their reachable range) on the held joints [rad, or characteristic lengths].
        branch_long_step: longest substep of a continuation on a straight stretch of the branch
            (where the secant predictor lands within ``branch_straightness`` times the
            substep's length of the closed pose) [rad, or characteristic lengths].
        branch_straightness: see ``branch_long_step``.
        branch_max_jump: a continuation substep that moves some joint by more than this
            [rad, or characteristic lengths] has left the branch (a jump, or a fold): it is halved.
        branch_halvings: successive halvings of a failing substep before a continuation
            stops (the last pose of the branch; the smallest substep is
            ``branch_step / 2**branch_halvings``).
        fold_start: a scan's search for a workspace boundary solves for the fold itself
            (closure plus ``J_f v = 0``) once ``(sigma_min / sigma_max)^2`` of the free
            joints' closure Jacobian at its closed pose is below this.
        fold_null_rtol: the fold's extended system is solved when ``|J_f v|`` is below
            this times the largest singular value of ``J_f`` (and the loops close).
    """

    rank_rtol: float = 1e-5
    uncertain_gap: float = 10.0
    pitch_rtol: float = 1e-4
    closure_rtol: float = 1e-12
    closure_max_iterations: int = 200
    closure_fail_rtol: float = 1e-4
    closure_note_rtol: float = 1e-9
    closure_max_step: float = 0.5
    closure_restart_sizes: tuple[float, ...] = (0.05, 0.3, 1.0)
    closure_restart_iterations: int = 60
    closure_floor_factor: float = 3.0
    closure_floor_repeats: int = 3
    expect_rtol: float = 1e-3
    pair_meet_rtol: float = 1e-6
    singularity_near: float = 0.02
    scan_closed_rtol: float = 1e-9
    closed_floor_factor: float = 10.0
    rank_rtol_min: float = 1e-7
    rank_rtol_max: float = 1e-2
    nearby_step: float = 1e-3
    nearby_samples: int = 3
    predictor_bend: float = 0.1
    ambient_samples: int = 8
    nearby_iterations: int = 40
    moved_fraction: float = 0.05
    branch_angle: float = 0.3
    branch_read_step: float = 1e-2
    second_order_rtol: float = 1e-3
    limit_rtol: float = 1e-9
    refine_distance: float = 1e-3
    closure_alone_starts: int = 8
    parallel_axes_rtol: float = 1e-9
    idle_prune_factor: float = 1e3
    branch_step: float = 0.02
    branch_long_step: float = 0.08
    branch_straightness: float = 0.05
    branch_max_jump: float = 0.25
    branch_halvings: int = 12
    fold_start: float = 1e-6
    fold_null_rtol: float = 1e-10

    def __post_init__(self) -> None:
        from .errors import ArgumentError

        for f in fields(self):
            value = getattr(self, f.name)
            for v in (value if isinstance(value, tuple) else (value,)):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise ArgumentError(f"Tolerances.{f.name} must be a positive finite number, got {value!r}")
        if self.rank_rtol >= 1 or self.closure_rtol >= 1:
            raise ArgumentError("Tolerances.rank_rtol and closure_rtol are fractions: give values below 1")
        if self.closure_max_iterations != int(self.closure_max_iterations):
            raise ArgumentError("Tolerances.closure_max_iterations must be a whole number, got "
                                f"{self.closure_max_iterations!r}")

    def closed_threshold(self, reference_residual: float) -> float:
        """Largest relative closure error of a pose that counts as closed, near a reference
        pose whose loops close to ``reference_residual`` (relative).

        Example:
            >>> Tolerances().closed_threshold(0.0), Tolerances().closed_threshold(0.5)
            (1e-09, 0.0001)
        """
        return float(min(self.closure_fail_rtol, max(self.scan_closed_rtol,
                                                     self.closed_floor_factor * float(reference_residual))))

    def with_rank_rtol(self, rtol: float) -> "Tolerances":
        """A copy with another rank threshold (``--rtol``).

        Raises:
            ArgumentError: ``rtol`` outside ``[rank_rtol_min, rank_rtol_max]``.

        Example:
            >>> Tolerances().with_rank_rtol(1e-6).rank_rtol
            1e-06
        """
        from .errors import ArgumentError

        value = float(rtol)
        if not (self.rank_rtol_min <= value <= self.rank_rtol_max):
            raise ArgumentError(f"--rtol must be between {self.rank_rtol_min:g} and {self.rank_rtol_max:g} "
                             f"(the range the rank decisions support), got {rtol}")
        return replace(self, rank_rtol=value)


DEFAULT_TOLERANCES = Tolerances()
