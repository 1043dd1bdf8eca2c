"""The analysis counts for many configurations at once, as nullities of fixed-shape matrices.

Every count of :mod:`cdof.analysis` is a difference of nullities, so a batch of
configurations needs only singular values of stacked matrices of one shape each,
not bases of varying size:

* ``F`` = nullity of the closure equations ``A``;
* end-effector freedom ``M = F - nullity([A ; B_E])`` (``B_E`` maps edge
  velocities to the end-effector twist) and ``d = 6 - M``;
* chain twist rank ``= nullity(A_i) - nullity([A_i ; B_i])``;
* motions left by the actuators ``= nullity(A') - nullity([A' ; B_E'])`` with the
  actuated columns removed (') ;
* inverse-kinematic degeneracy: end-effector-fixed motions that move an actuator,
  ``nullity([A ; B_E]) - nullity([A ; B_E ; E_act])``.

Singular values come from the eigenvalues of the smaller Gram matrix; the relative
threshold ``rtol`` (>> 1e-8) survives the squaring. Every singularity is a rank
*drop* of one of these matrices, so the distance to the nearest singularity is
``min_X sigma_{r_X}(X) / sigma_1(X)`` with ``r_X`` the generic rank of ``X``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .joints.coupling import normalised_coupling_rows
from .screws import ZERO_FLOOR, ScrewScale
from .topology import MechanismGraph, Subgraph


def relative_singular_values(X: np.ndarray) -> np.ndarray:
    """(B, m, n) -> (B, min(m, n)) singular values, descending, divided by the largest.

    Example:
        >>> relative_singular_values(np.array([[[2.0, 0], [0, 1.0]]])).tolist()
        [[1.0, 0.5]]
    """
    B, m, n = X.shape
    if m == 0 or n == 0:
        return np.zeros((B, 0))
    G = X @ X.transpose(0, 2, 1) if m <= n else X.transpose(0, 2, 1) @ X
    ev = np.linalg.eigvalsh(G)[:, ::-1]
    sv = np.sqrt(np.clip(ev, 0.0, None))
    top = sv[:, :1]
    return np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)


def ranks_of(rel: np.ndarray, rtol: float) -> np.ndarray:
    """(B, k) relative singular values -> (B,) ranks."""
    return np.count_nonzero((rel > rtol) & (rel > ZERO_FLOOR), axis=1)


@dataclass(frozen=True)
class CountPlan:
    """What to build for one end-effector and actuator set (precomputed once).

    Attributes:
        n_lambda: number of edge velocities.
        whole: every edge; ``ee_node``: the end-effector body.
        chains: the chains of that end-effector.
        locked: actuated edge-velocity columns.
        scale: reference point and length for the scaled screws (nominal pose).
    """

    n_lambda: int
    whole: Subgraph
    ee_node: int
    chains: tuple[Subgraph, ...]
    locked: tuple[int, ...]
    scale: ScrewScale


#: Names of the matrices whose spectra are kept (distance to singularity).
MATRICES = ("closure", "ee_fixed", "closure_locked", "ee_fixed_locked", "ik")


@dataclass(frozen=True)
class BatchScale:
    """Per-configuration reference points and lengths of the scaled screws.

    Attributes:
        reference_point_m: (B, 3) centroid of the joints of each configuration [m], world.
        length_scale_m: (B,) RMS distance of the joints from it [m] (1 m when zero).
    """

    reference_point_m: np.ndarray
    length_scale_m: np.ndarray

    def row(self, b: int) -> ScrewScale:
        """The :class:`ScrewScale` of configuration ``b``."""
        return ScrewScale(np.array(self.reference_point_m[b]), float(self.length_scale_m[b]))


def scaled_rows(S_world: np.ndarray, scale: "ScrewScale | BatchScale", with_norms: bool = False):
    """(B, n, 6) world screws -> dimensionless unit rows at the reference point
    (and, ``with_norms``, the (B, n) scaled norms they were divided by).

    Example:
        >>> sc = ScrewScale(np.array([1., 0, 0]), 2.0)
        >>> scaled_rows(np.array([[[0, 0, 1, 0, -1, 0.]]]), sc).tolist()
        [[[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]]
    """
    S = np.array(S_world, dtype=float, copy=True)
    ref: np.ndarray
    L: np.ndarray | float
    if isinstance(scale, BatchScale):
        ref = scale.reference_point_m[:, None, :]
        L = scale.length_scale_m[:, None, None]
    else:
        ref, L = scale.reference_point_m, scale.length_scale_m
    S[..., 3:] = (S[..., 3:] + np.cross(S[..., :3], ref)) / L
    n = np.linalg.norm(S, axis=-1, keepdims=True)
    n = np.where(n > 0, n, 1.0)
    return (S / n, n[..., 0]) if with_norms else S / n


def closure_rows(S: np.ndarray, sg: Subgraph, keep: np.ndarray, C: np.ndarray | None = None) -> np.ndarray:
    """(B, 6 * n_cycles + n_couplings, n_keep) closure equations of the subgraph's cycles over
    the kept edge-velocity columns, from scaled unit edge screws ``S`` (B, n_lambda, 6),
    then its couplings' rows from ``C`` (B, nc, n_lambda), the normalised coupling rows."""
    St = S[:, sg.cols[keep]].transpose(0, 2, 1)  # (B, 6, n)
    parts = []
    if sg.n_cycles:
        blocks = St[:, None, :, :] * sg.cycle_signs[None, :, None, keep]
        parts.append(blocks.reshape(S.shape[0], -1, St.shape[2]))
    if sg.couplings and C is not None:
        parts.append(C[:, list(sg.couplings)][:, :, sg.cols[keep]])
    if not parts:
        return np.zeros((S.shape[0], 0, St.shape[2]))
    return np.concatenate(parts, axis=1) if len(parts) > 1 else parts[0]


def path_rows(S: np.ndarray, sg: Subgraph, node: int, keep: np.ndarray) -> np.ndarray:
    """(B, 6, n_keep): scaled twist of ``node`` as a function of the kept edge velocities."""
    St = S[:, sg.cols[keep]].transpose(0, 2, 1)
    return St * sg.node_path_signs[node][None, None, keep]


@dataclass
class BatchCounts:
    """Counts for a batch of configurations (all arrays of shape (B,) unless said).

    Attributes:
        mobility: F.
        ee_dof: M; ``constraint_rank`` = 6 - M.
        chain_ranks: (B, n_chains) twist ranks.
        uncontrolled: end-effector motions left by the actuators.
        ik_motions: end-effector-fixed motions that move an actuator.
        cdof: F_conf, ``(F - F_locked) + uncontrolled``.
        spectra: matrix name -> (B, k) relative singular values (see :data:`MATRICES`),
            plus ``"chain<i>"`` for each chain's twist map.
    """

    mobility: np.ndarray
    ee_dof: np.ndarray
    constraint_rank: np.ndarray
    chain_ranks: np.ndarray
    uncontrolled: np.ndarray
    ik_motions: np.ndarray
    cdof: np.ndarray
    spectra: dict
    free_twists: np.ndarray | None = None


def count_plan(graph: MechanismGraph, n_lambda: int, ee_node: int, locked, scale: ScrewScale) -> CountPlan:
    """Precompute the subgraphs of one end-effector."""
    return CountPlan(n_lambda, graph.whole(), ee_node, tuple(graph.chains(ee_node)), tuple(sorted(locked)), scale)


def _chains_cover_everything(plan: CountPlan) -> bool:
    covered = set()
    if plan.whole.couplings:
        return False
    for ch in plan.chains:
        covered |= set(ch.edges)
    return covered == set(plan.whole.edges) and bool(plan.chains)


def _null_svd(TP: np.ndarray, rtol: float):
    B, k, _ = TP.shape
    if k < 6:
        TP = np.concatenate([TP, np.zeros((B, 6 - k, 6))], axis=1)
    _, sv, vt = np.linalg.svd(TP, full_matrices=True)
    sv = sv[:, :6]
    top = sv[:, :1]
    rel = np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)
    zero = (sv <= rtol * top) | (sv <= ZERO_FLOOR)
    return rel, vt * zero[:, :, None], 6 - zero.sum(axis=1)


def _reciprocal_rows(T: np.ndarray, rtol: float, Q: np.ndarray | None = None):
    """Reciprocal screws of the rows of T (B, k, 6).

    ``Q``: (B, 6, 6) the orthogonal factor of a complete QR of ``(T' PI)^T`` for rows
    ``T'`` that begin with these ``k`` (a chain's rows, the unlocked ones first, serve
    the chain and its locked version with one factorisation); computed when None.

    Singular values from the k x k Gram matrix (values only: accurate enough to
    decide ranks at ``rtol`` >> 1e-8); the reciprocal screws from a complete QR of
    ``(T PI)^T`` where the chain has full rank k (backward stable), and from an SVD
    for the configurations where it has not. (Not eigenvectors of the Gram matrix:
    near a singular pose those mix the null direction with the nearly-null one.)

    Returns (relative singular values (B, 6) descending, masked reciprocal basis
    (B, 6, 6) whose rows are the reciprocal screws, zero rows elsewhere, rank (B,)).
    """
    B, k, _ = T.shape
    TP = np.concatenate([T[..., 3:], T[..., :3]], axis=-1)  # T @ PI
    if k > 6 or k == 0:
        return _null_svd(TP, rtol)
    ev = np.linalg.eigvalsh(TP @ TP.transpose(0, 2, 1))[:, ::-1]
    sv = np.sqrt(np.clip(ev, 0.0, None))
    sv = np.concatenate([sv, np.zeros((B, 6 - k))], axis=1)
    top = sv[:, :1]
    rel = np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)
    zero = (sv <= rtol * top) | (sv <= ZERO_FLOOR)
    rank = 6 - zero.sum(axis=1)
    basis = np.zeros((B, 6, 6))
    if k < 6:  # six independent screws have no reciprocal screw: no factorisation needed
        if Q is None:
            Q, _ = np.linalg.qr(TP.transpose(0, 2, 1), mode="complete")  # (B, 6, 6)
        basis[:, k:, :] = Q[:, :, k:].transpose(0, 2, 1)
    low = rank < k
    if low.any():
        rel_l, basis_l, rank_l = _null_svd(TP[low], rtol)
        rel[low], basis[low], rank[low] = rel_l, basis_l, rank_l
    return rel, basis, rank


def _union_rank(bases: list[np.ndarray], rtol: float, vectors: bool = True):
    """Relative singular values (B, 6), rank (B,) and, with ``vectors``, the right
    singular vectors (B, 6, 6) (columns, descending; None without) of the stacked bases."""
    W = np.concatenate(bases, axis=1)
    G = W.transpose(0, 2, 1) @ W
    if vectors:
        vals, vecs = np.linalg.eigh(G)
        vals, vecs = vals[:, ::-1], vecs[:, :, ::-1]
    else:
        vals, vecs = np.linalg.eigvalsh(G)[:, ::-1], None
    sv = np.sqrt(np.clip(vals, 0.0, None))
    top = sv[:, :1]
    rel = np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)
    return rel, ranks_of(rel, rtol), vecs


def _free_from_union(vecs: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(B, 6, 6) free twists reciprocal to the union: rows 0..5-d (zero rows after).

    ``vecs`` (B, 6, 6) are the union's right singular vectors (columns, descending);
    the wrench space is spanned by the first ``d``, the twists reciprocal to it are
    ``PI`` times the others.
    """
    B = vecs.shape[0]
    out = np.zeros((B, 6, 6))
    W = vecs.transpose(0, 2, 1)  # rows
    WP = np.concatenate([W[..., 3:], W[..., :3]], axis=-1)  # PI w: reciprocal to the span's complement
    for k in range(6):
        sel = k < 6 - d
        out[sel, k] = WP[sel, 5 - k]
    return out


def _union_of_reciprocals(bases: list[np.ndarray], counts: list[int] | None, full: np.ndarray | None,
                          rtol: float, free: bool):
    """The union of the chains' reciprocal screws: (relative singular values (B, 6), rank
    (B,), free end-effector twists (B, 6, 6) (first ``6 - rank`` rows; None without ``free``)).

    ``bases``: per chain (B, 6, 6) reciprocal screws as rows, zero rows elsewhere. Where
    ``full`` (B,) is True, chain ``i``'s are exactly its last ``counts[i]`` rows (a chain
    of full rank): the stacked ``n = sum(counts)`` rows ``W`` (B, n, 6) are decomposed
    through their ``n x n`` Gram matrix ``W W^T`` when ``n < 6`` (the same nonzero singular
    values as ``W^T W``; none at all when ``n = 0``), and the free twists are ``PI`` times
    the complement of the rows' span, from a complete QR of ``W^T`` where ``W`` has full
    rank. Every other pose (or every pose, ``counts`` None) takes the 6 x 6 Gram matrix
    of all the rows and its eigenvectors.

    Example (three chains each with one reciprocal screw, the forces along x, y, z
    through the origin: the three rotations about it are free):
        >>> e = np.eye(6)
        >>> bases = [np.concatenate([np.zeros((1, 5, 6)), e[None, i:i + 1]], axis=1) for i in range(3)]
        >>> rel, rank, tw = _union_of_reciprocals(bases, [1, 1, 1], np.ones(1, dtype=bool), 1e-8, True)
        >>> int(rank[0]), np.round(np.abs(tw[0, :3]).sum(axis=0), 12).tolist()
        (3, [1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    """
    B = bases[0].shape[0] if bases else 0
    rel = np.zeros((B, 6))
    rank = np.zeros(B, dtype=int)
    twists = np.zeros((B, 6, 6)) if free else None
    n = sum(counts) if counts is not None else 6
    compact = np.nonzero(full)[0] if counts is not None and full is not None and n < 6 else np.zeros(0, dtype=int)
    if compact.size:
        assert counts is not None
        W = np.concatenate([b[compact, 6 - c:] for b, c in zip(bases, counts)], axis=1)  # (b, n, 6)
        if n:
            ev = np.linalg.eigvalsh(W @ W.transpose(0, 2, 1))[:, ::-1]
            sv = np.sqrt(np.clip(ev, 0.0, None))
            top = sv[:, :1]
            rel[compact, :n] = np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)
        rank[compact] = ranks_of(rel[compact], rtol)
        if twists is not None:
            ok = rank[compact] == n
            at = compact[ok]
            if at.size:
                if n:
                    Q = np.linalg.qr(W[ok].transpose(0, 2, 1), mode="complete")[0]  # (b, 6, 6)
                    C = Q[:, :, n:].transpose(0, 2, 1)  # (b, 6 - n, 6) the complement, rows
                else:
                    C = np.broadcast_to(np.eye(6), (at.size, 6, 6))
                twists[at, :6 - n] = np.concatenate([C[..., 3:], C[..., :3]], axis=-1)  # PI
            low = compact[~ok]  # the union has lost a rank: its twists from the 6 x 6 eigenvectors
            if low.size:
                vecs = _union_rank([b[low] for b in bases], rtol, vectors=True)[2]
                twists[low] = _free_from_union(vecs, rank[low])
    rest = np.setdiff1d(np.arange(B), compact, assume_unique=True) if compact.size else np.arange(B)
    if rest.size:
        rel_r, rank_r, vecs = _union_rank([b[rest] for b in bases], rtol, vectors=free)
        rel[rest], rank[rest] = rel_r, rank_r
        if twists is not None and vecs is not None:
            twists[rest] = _free_from_union(vecs, rank_r)
    return rel, rank, twists


def _null_twists(S_cols: np.ndarray, cycle_signs: np.ndarray, T: np.ndarray, rtol: float):
    """The twists a chain with loops of its own allows: its path rows ``T`` (B, k, 6)
    combined over the null space of its closure equations.

    ``S_cols`` (B, k, 6) are the chain's scaled edge screws and ``cycle_signs`` (c, k) its
    cycles' signs, in the order of ``T``'s rows. The closure equations ``A`` (B, 6c, k)
    are decomposed by an SVD; their null vectors (the last ``k - rank`` right singular
    vectors, orthonormal) combine the rows of ``T``; the other rows are zero.

    Returns (relative singular values of ``A`` (B, min(6c, k)), twist rows (B, k, 6),
    null-space dimension f (B,)).

    Example (a square planar 4R loop of unit screws, a parallelogram: rank 3, one null
    motion; the coupler, reached through joints 0 and 1, translates along y):
        >>> s = np.array([[[0, 0, 1, y, -x, 0] for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]], float)
        >>> T = s * np.array([1.0, 1, 0, 0])[None, :, None]
        >>> rel, rows, f = _null_twists(s, np.array([[1.0, 1, 1, 1]]), T, 1e-8)
        >>> t = rows[0][np.abs(rows[0]).sum(axis=1) > 1e-12]
        >>> int(f[0]), len(t), np.abs(np.round(t[0] / np.abs(t[0]).max(), 12)).tolist()
        (1, 1, [0.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    """
    B, k, _ = S_cols.shape
    if k == 0:
        return np.zeros((B, 0)), np.zeros((B, 0, 6)), np.zeros(B, dtype=int)
    A = (S_cols.transpose(0, 2, 1)[:, None, :, :] * cycle_signs[None, :, None, :]).reshape(B, -1, k)
    _, sv, vt = np.linalg.svd(A, full_matrices=True)
    top = sv[:, :1]
    rel = np.where(top > ZERO_FLOOR, sv / np.where(top > 0, top, 1.0), sv)
    rank = ranks_of(rel, rtol)
    null = np.arange(k)[None, :] >= rank[:, None]  # (B, k): rows of vt spanning the null space
    return rel, (vt * null[:, :, None]) @ T, k - rank


def _chain_counts(plan: CountPlan, S: np.ndarray, rtol: float, free: bool = True) -> BatchCounts:
    """Counts from the chains' own twist systems, for chains that meet only at the base
    and the end-effector and together make the whole mechanism: two 6 x 6 eigenproblems
    per chain without loops of its own; a chain with loops of its own (a Delta leg's
    parallelogram) first gives its twists over the null space of its closure equations
    (:func:`_null_twists`), and its internal motions are that null space's dimension
    less its twist rank."""
    B = S.shape[0]
    locked = set(plan.locked)
    spectra: dict[str, np.ndarray] = {}
    bases, bases_l = [], []
    internal = np.zeros(B, dtype=int)
    internal_l = np.zeros(B, dtype=int)
    chain_ranks = np.zeros((B, len(plan.chains)), dtype=int)
    ik = np.zeros(B, dtype=int)
    # chains of full rank k <= 6 have exactly 6 - k reciprocal screws, the last rows of their bases
    counts: list[int] | None = []
    counts_l: list[int] | None = []
    full = np.ones(B, dtype=bool)
    full_l = np.ones(B, dtype=bool)
    for i, ch in enumerate(plan.chains):
        signs = ch.node_path_signs[plan.ee_node]
        keep = np.array([c not in locked for c in ch.cols])
        order = np.concatenate([np.nonzero(keep)[0], np.nonzero(~keep)[0]])  # unlocked rows first
        T = S[:, ch.cols[order]] * signs[order][None, :, None]  # (B, k, 6)
        kl = int(keep.sum())
        k = len(ch.cols)
        if ch.n_cycles:  # loops of its own: twists over the closure's null space, then as any chain
            S_cols = S[:, ch.cols[order]]
            signs_c = ch.cycle_signs[:, order]
            rel_c, T_null, k = _null_twists(S_cols, signs_c, T, rtol)
            rel_cl, T_null_l, kl = _null_twists(S_cols[:, :kl], signs_c[:, :kl], T[:, :kl], rtol)
            spectra[f"chain{i}_closure"] = rel_c
            spectra[f"chain{i}_closure_locked"] = rel_cl
            rel, basis, r = _null_svd(np.concatenate([T_null[..., 3:], T_null[..., :3]], axis=-1), rtol)
            rel_l, basis_l, r_l = _null_svd(np.concatenate([T_null_l[..., 3:], T_null_l[..., :3]], axis=-1), rtol)
            counts = counts_l = None  # its number of reciprocal screws varies with the pose
        else:
            Q = None
            if 0 < kl < 6 and len(order) <= 6:  # one QR for the chain and its locked version
                TP = np.concatenate([T[..., 3:], T[..., :3]], axis=-1)
                Q, _ = np.linalg.qr(TP.transpose(0, 2, 1), mode="complete")
            rel, basis, r = _reciprocal_rows(T, rtol, Q)
            rel_l, basis_l, r_l = _reciprocal_rows(T[:, :kl], rtol, Q)
            if counts is not None and counts_l is not None and k <= 6:
                counts.append(6 - k)
                counts_l.append(6 - kl)
                full &= r == k
                full_l &= r_l == kl
            else:
                counts = counts_l = None
        spectra[f"chain{i}"] = rel
        spectra[f"chain{i}_locked"] = rel_l
        bases.append(basis)
        bases_l.append(basis_l)
        chain_ranks[:, i] = r
        internal += k - r
        internal_l += kl - r_l
        ik += (k - r) - (kl - r_l)
    rel_u, d, twists = _union_of_reciprocals(bases, counts, full, rtol, free)
    rel_ul, d_l, _ = _union_of_reciprocals(bases_l, counts_l, full_l, rtol, False)
    spectra["union"] = rel_u
    spectra["union_locked"] = rel_ul
    M = 6 - d
    unc = 6 - d_l
    F = M + internal
    F_lock = unc + internal_l
    return BatchCounts(F, M, d, chain_ranks, unc, ik, (F - F_lock) + unc, spectra, twists)


def _free_from_image(A: np.ndarray, BE: np.ndarray, rank_A: np.ndarray, M: np.ndarray) -> np.ndarray:
    """(B, 6, 6) end-effector twists the motions allow (first ``M`` rows; zero after).

    The motions are the null space of the closure equations ``A`` (B, m, n) (its last
    ``n - rank_A`` right singular vectors); the twists, the leading left singular vectors
    of ``BE`` (B, 6, n) restricted to them. Poses with the same ranks are decomposed
    together.
    """
    B = A.shape[0]
    out = np.zeros((B, 6, 6))
    n = BE.shape[2]
    vt = np.linalg.svd(A, full_matrices=True)[2] if A.shape[1] and B else None
    for r, m in sorted({(int(a), int(b)) for a, b in zip(rank_A, M) if b > 0}):
        rows = np.nonzero((rank_A == r) & (M == m))[0]
        N = vt[rows, r:].transpose(0, 2, 1) if vt is not None else np.broadcast_to(np.eye(n), (rows.size, n, n))
        U = np.linalg.svd(BE[rows] @ N, full_matrices=True)[0]
        out[rows, :m] = U[:, :, :m].transpose(0, 2, 1)
    return out


def batch_counts(plan: CountPlan, S_world: np.ndarray, rtol: float, method: str = "auto",
                 scale: "BatchScale | None" = None, coupling_rows: np.ndarray | None = None,
                 free: bool = True) -> BatchCounts:
    """All counts for a batch of edge screws ``S_world`` (B, n_lambda, 6).

    ``method``: "auto", "chains" (needs loop-free chains covering the mechanism) or
    "nullity" (any topology). ``coupling_rows``: (B, nc, n_lambda) the couplings'
    velocity rows (:func:`cdof.batch_kinematics.coupling_velocity_rows`), needed when
    the mechanism has couplings (they take the nullity path).

    Chains that meet only at the base and the end-effector and make up the whole
    mechanism take the fast path (two 6 x 6 eigenproblems per chain, and an SVD of its
    own closure equations for a chain with loops of its own: time grows linearly with
    the number of legs); any other topology (couplings, chains joined elsewhere) the
    general nullity path. ``free``: also the
    free end-effector twists (:attr:`BatchCounts.free_twists`; None without).
    """
    S, norms = scaled_rows(S_world, scale if scale is not None else plan.scale, with_norms=True)
    return counts_of_scaled(plan, S, norms, rtol, method, coupling_rows, free)


def counts_of_scaled(plan: CountPlan, S: np.ndarray, norms: np.ndarray, rtol: float, method: str = "auto",
                     coupling_rows: np.ndarray | None = None, free: bool = True) -> BatchCounts:
    """:func:`batch_counts` from the scaled unit edge screws ``S`` (B, n_lambda, 6) and the
    scaled norms ``norms`` (B, n_lambda) they were divided by (:func:`scaled_rows`), for
    callers that scale once for several end-effectors."""
    if plan.whole.couplings:
        if coupling_rows is None:
            raise ValueError("batch_counts: the mechanism has couplings: pass coupling_rows")
        C = normalised_coupling_rows(coupling_rows, norms)
        method = "nullity"
    else:
        C = None
    if method == "chains" or (method == "auto" and _chains_cover_everything(plan)):
        return _chain_counts(plan, S, rtol, free)
    B = S.shape[0]
    sg = plan.whole
    keep = np.ones(len(sg.cols), dtype=bool)
    lock = np.array([c not in set(plan.locked) for c in sg.cols], dtype=bool)
    A = closure_rows(S, sg, keep, C)
    BE = path_rows(S, sg, plan.ee_node, keep)
    Al = closure_rows(S, sg, lock, C)
    BEl = path_rows(S, sg, plan.ee_node, lock)
    sel = np.zeros((B, len(plan.locked), len(sg.cols)))
    for r, c in enumerate(plan.locked):
        sel[:, r, int(np.nonzero(sg.cols == c)[0][0])] = 1.0
    mats = {
        "closure": A,
        "ee_fixed": np.concatenate([A, BE], axis=1),
        "closure_locked": Al,
        "ee_fixed_locked": np.concatenate([Al, BEl], axis=1),
        "ik": np.concatenate([A, BE, sel], axis=1),
    }
    spectra = {k: relative_singular_values(v) for k, v in mats.items()}
    n, nl = keep.sum(), lock.sum()
    rk = {k: ranks_of(v, rtol) for k, v in spectra.items()}
    F = n - rk["closure"]
    N2 = n - rk["ee_fixed"]
    F_lock = nl - rk["closure_locked"]
    unc = F_lock - (nl - rk["ee_fixed_locked"])
    ik = N2 - (n - rk["ik"])
    M = F - N2
    chain_ranks = np.zeros((B, len(plan.chains)), dtype=int)
    for i, ch in enumerate(plan.chains):
        kc = np.ones(len(ch.cols), dtype=bool)
        Ac = closure_rows(S, ch, kc, C)
        Bc = path_rows(S, ch, plan.ee_node, kc)
        if not ch.has_constraints:
            s = relative_singular_values(Bc)
            spectra[f"chain{i}"] = s
            chain_ranks[:, i] = ranks_of(s, rtol)
        else:
            s1 = relative_singular_values(Ac)
            s2 = relative_singular_values(np.concatenate([Ac, Bc], axis=1))
            spectra[f"chain{i}_closure"] = s1
            spectra[f"chain{i}"] = s2
            nc = len(ch.cols)
            chain_ranks[:, i] = (nc - ranks_of(s1, rtol)) - (nc - ranks_of(s2, rtol))
    return BatchCounts(F, M, 6 - M, chain_ranks, unc, ik, (F - F_lock) + unc, spectra,
                       _free_from_image(A, BE, rk["closure"], M) if free else None)


def rank_bounds(plan: CountPlan, counts: BatchCounts, rtol: float) -> dict[str, np.ndarray]:
    """Per spectrum of ``counts``, the largest rank its matrix can have near each pose (B,).

    The rank of a matrix can only rise nearby (lower semicontinuity), never above its
    number of rows or columns. The chains' reciprocal screws: chain ``i`` with ``k``
    columns has rank at most ``min(k, 6)`` (with loops of its own, ``k`` is the dimension
    of its closure's null space, constant nearby where the closure has its bound); where
    every chain has that rank, each gives ``6 - k`` reciprocal screws near the pose, and
    their union at most
    ``min(6, sum(6 - k))``. A pose where every spectrum reaches its bound therefore has
    the same ranks at every nearby pose: it is regular, with no need to sample nearby
    poses. (Valid only when every bound is met at once: the union's bound assumes the
    chains'.)

    Example (two chains of 5 joints, the first one's joint 0 actuated; chain 1 has lost
    a rank: its bound stays 5, and the union's bound is that of rank-5 chains):

        >>> from types import SimpleNamespace as NS
        >>> plan = NS(locked=(0,), chains=(NS(cols=[0, 1, 2, 3, 4]), NS(cols=[5, 6, 7, 8, 9])))
        >>> sv = lambda r, n=6: np.array([[1.0] * r + [0.0] * (n - r)])
        >>> c = BatchCounts(*[np.zeros(1)] * 7, {"chain0": sv(5), "chain0_locked": sv(4), "chain1": sv(4),
        ...                                      "chain1_locked": sv(4), "union": sv(2), "union_locked": sv(6)})
        >>> {k: int(v[0]) for k, v in rank_bounds(plan, c, 1e-5).items()}
        {'chain0': 5, 'chain0_locked': 4, 'chain1': 5, 'chain1_locked': 5, 'union': 3, 'union_locked': 4}
    """
    out: dict[str, np.ndarray] = {}
    B = counts.mobility.shape[0]
    if "union" in counts.spectra:  # the chains' path
        locked = set(plan.locked)
        total = np.zeros(B, dtype=int)
        total_l = np.zeros(B, dtype=int)
        for i, ch in enumerate(plan.chains):
            k = np.full(B, len(ch.cols))
            kl = np.full(B, sum(1 for c in ch.cols if c not in locked))
            if f"chain{i}_closure" in counts.spectra:  # loops of its own: the motions its closure leaves
                k = k - ranks_of(counts.spectra[f"chain{i}_closure"], rtol)
                kl = kl - ranks_of(counts.spectra[f"chain{i}_closure_locked"], rtol)
            out[f"chain{i}"] = np.minimum(k, 6)
            out[f"chain{i}_locked"] = np.minimum(kl, 6)
            total += 6 - ranks_of(counts.spectra[f"chain{i}"], rtol)
            total_l += 6 - ranks_of(counts.spectra[f"chain{i}_locked"], rtol)
        out["union"] = np.minimum(6, total)
        out["union_locked"] = np.minimum(6, total_l)
    for key, spec in counts.spectra.items():
        if key not in out:
            out[key] = np.full(B, spec.shape[1])
    return out


def at_rank_bounds(plan: CountPlan, counts: BatchCounts, rtol: float,
                   largest: "dict[str, int] | None" = None) -> np.ndarray:
    """(B,) True where every spectrum of ``counts`` has its largest possible rank
    (:func:`rank_bounds`, or the smaller bound ``largest[key]`` when given: the largest
    rank the matrix has at any joint values): the ranks cannot change near the pose."""
    B = counts.mobility.shape[0]
    ok = np.ones(B, dtype=bool)
    for key, bound in rank_bounds(plan, counts, rtol).items():
        if largest is not None and key in largest:
            bound = np.minimum(bound, largest[key])
        ok &= ranks_of(counts.spectra[key], rtol) == bound
    return ok


def generic_ranks(counts: BatchCounts, rtol: float) -> dict[str, int]:
    """The most common rank of every matrix over the configurations."""
    return {k: _mode(ranks_of(s, rtol)) for k, s in counts.spectra.items() if s.shape[0]}


def _mode(a: np.ndarray) -> int:
    """Most common value of an integer array (0 when empty)."""
    if a.size == 0:
        return 0
    v, c = np.unique(a, return_counts=True)
    return int(v[np.argmax(c)])


def distance_to_singularity(counts: BatchCounts, generic: dict[str, int]) -> np.ndarray:
    """(B,) ``min_X sigma_{r_X} / sigma_1`` over the matrices, ``r_X`` the generic rank.

    0 on a singular configuration, 1 for a perfectly conditioned one; scale-free
    (screws are scaled by the mechanism's length) and unit-free.
    """
    B = counts.mobility.shape[0]
    d = np.ones(B)
    for k, s in counts.spectra.items():
        r = generic.get(k, 0)
        if r > 0 and s.shape[1] >= r:
            d = np.minimum(d, s[:, r - 1])
    return d


def singularity_kinds(counts: BatchCounts, generic_counts: dict[str, int]) -> list[list[str]]:
    """Per configuration, the kinds of singularity (see :mod:`cdof.analysis`)."""
    B = counts.mobility.shape[0]
    chain = np.zeros(B, dtype=bool)
    for i in range(counts.chain_ranks.shape[1]):
        g = generic_counts.get(f"chain_rank{i}")
        if g is not None:
            chain |= counts.chain_ranks[:, i] != g
    flags = {"chain": chain}
    g = generic_counts.get("constraint_rank")
    flags["constraint"] = counts.constraint_rank != g if g is not None else np.zeros(B, dtype=bool)
    g = generic_counts.get("uncontrolled")
    flags["actuation"] = counts.uncontrolled > g if g is not None else np.zeros(B, dtype=bool)
    g = generic_counts.get("ik_motions")
    flags["inverse-kinematic"] = counts.ik_motions > g if g is not None else np.zeros(B, dtype=bool)
    any_flag = np.zeros(B, dtype=bool)
    for v in flags.values():
        any_flag |= v
    kinds: list[list[str]] = [[] for _ in range(B)]
    for b in np.nonzero(any_flag)[0]:
        kinds[b] = [k for k, v in flags.items() if v[b]]
    return kinds


def generic_counts_of(counts: BatchCounts) -> dict[str, int]:
    """Most common value of each count over the configurations."""
    out = {"constraint_rank": _mode(counts.constraint_rank), "uncontrolled": _mode(counts.uncontrolled),
           "ik_motions": _mode(counts.ik_motions), "mobility": _mode(counts.mobility)}
    for i in range(counts.chain_ranks.shape[1]):
        out[f"chain_rank{i}"] = _mode(counts.chain_ranks[:, i])
    return out
