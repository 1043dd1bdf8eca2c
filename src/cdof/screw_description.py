"""Canonical bases of screw systems and their description in words.

Pure math (numpy only). A screw system (the free motions of an end-effector, or
the constraints on it) is a linear space; any basis of it is correct but few are
readable. The canonical basis lists, in this order:

1. the pure screws of infinite pitch it contains: translations ``(0 ; v)`` for
   twists, couples ``(0 ; m)`` for wrenches, along world-aligned directions;
2. pure rotations (pure forces) wherever the space contains them, with their axes
   (lines of action) as near the reference point (the end-effector's origin) as
   the space allows;
3. the remaining screws of finite non-zero pitch (principal screws).

The motion pattern ``"3T1R"`` counts 1. (T) and 2. (R); the screws of 3. are
counted apart as H (helical): Bennett's coupler reads ``"1H"``, never as a rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .screws import ScrewScale, null_space_basis, row_space_basis, screws_at_point

#: Kind names of the three classes, for twists and for wrenches.
TWIST_KINDS = ("translation", "rotation", "screw")
WRENCH_KINDS = ("couple", "force", "wrench")

# Directions closer than this (relative) to zero are treated as absent when
# orthogonalising world axes onto a subspace; a geometric, not a rank, threshold.
_AXIS_PROJECTION_FLOOR = 1e-6


@dataclass(frozen=True)
class ScrewEntry:
    """One screw described physically.

    Attributes:
        screw: (6,) world screw ``(s ; s0)`` at the world origin; the angular (force)
            part has unit norm, or for pure translations (couples) the linear part.
        kind: "rotation" | "translation" | "screw" for twists,
            "force" | "couple" | "wrench" for wrenches.
        direction: (3,) unit direction of the axis (of the translation / couple).
        point: (3,) the axis point nearest the world origin [m], None for
            translations and couples.
        pitch: pitch [m/rad] (0 for rotations and forces), None for translations
            and couples.
    """

    screw: np.ndarray
    kind: str
    direction: np.ndarray
    point: np.ndarray | None
    pitch: float | None


def canonical_sign(vector: np.ndarray) -> np.ndarray:
    """The vector with its largest-magnitude component made positive (first one on ties).

    Example:
        >>> canonical_sign(np.array([0.0, -1.0, 0.5])).tolist()
        [0.0, 1.0, -0.5]
    """
    v: np.ndarray = np.asarray(vector, dtype=float)
    mags = np.abs(v)
    if mags.max(initial=0.0) == 0.0:
        same: np.ndarray = v.copy()
        return same
    i = int(np.argmax(mags > mags.max() * (1 - 1e-9)))
    out: np.ndarray = (-v if v[i] < 0 else v.copy()) + 0.0
    return out


def world_aligned_basis(span_rows: np.ndarray) -> np.ndarray:
    """An orthonormal basis of a subspace of R^3 made of world axes where possible.

    The world axes x, y, z are projected onto the subspace, taken in order of
    decreasing projected length (x before y before z on ties), and orthogonalised.

    Args:
        span_rows: (u, 3) rows spanning the subspace (any basis).

    Returns:
        (u', 3) orthonormal rows, u' = dimension of the span.

    Example:
        >>> (world_aligned_basis(np.array([[1.0, 1.0, 0.0], [1.0, -1.0, 0.0]])).round(12) + 0.0).tolist()
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    span_rows = np.atleast_2d(np.asarray(span_rows, dtype=float))
    if span_rows.size == 0:
        return np.zeros((0, 3))
    basis, d = row_space_basis(span_rows, 1e-9)
    if d.rank == 0:
        return np.zeros((0, 3))
    proj = basis.T @ basis
    cands = [proj[:, i] for i in range(3)]
    order = sorted(range(3), key=lambda i: (-round(np.linalg.norm(cands[i]), 12), i))
    out: list[np.ndarray] = []
    for i in order:
        v = cands[i].copy()
        for b in out:
            v -= b * (b @ v)
        n = np.linalg.norm(v)
        if n > _AXIS_PROJECTION_FLOOR:
            out.append(canonical_sign(v / n))
        if len(out) == d.rank:
            break
    return np.array(out) + 0.0


def _null_directions_of_form(form: np.ndarray, zero: float) -> tuple[list[np.ndarray], list[tuple[np.ndarray, float]]]:
    """Split an r x r symmetric form into a basis of zero directions plus principal ones.

    Returns:
        (null_vectors, [(vector, value), ...]) in the form's coordinates: as many
        independent vectors with ``v^T form v = 0`` as exist in a basis, completed by
        eigenvectors of non-zero value.
    """
    r = form.shape[0]
    if r == 0:
        return [], []
    vals, vecs = np.linalg.eigh(0.5 * (form + form.T))
    zeros = [vecs[:, i] for i in range(r) if abs(vals[i]) <= zero]
    pos = [(vecs[:, i], vals[i]) for i in range(r) if vals[i] > zero]
    neg = [(vecs[:, i], vals[i]) for i in range(r) if vals[i] < -zero]
    nulls = list(zeros)
    rest: list[tuple[np.ndarray, float]] = []
    if pos and neg:
        # Indefinite: every direction of span(pos, neg) is covered by null vectors.
        p0, lp0 = pos[0]
        n0, ln0 = neg[0]
        nulls.append(np.sqrt(-ln0) * p0 + np.sqrt(lp0) * n0)
        nulls.append(np.sqrt(-ln0) * p0 - np.sqrt(lp0) * n0)
        for p, lp in pos[1:]:
            nulls.append(np.sqrt(-ln0) * p + np.sqrt(lp) * n0)
        for n_, ln in neg[1:]:
            nulls.append(np.sqrt(-ln) * p0 + np.sqrt(lp0) * n_)
    else:
        rest = pos + neg
    nulls = [v / np.linalg.norm(v) for v in nulls]
    return nulls, rest


def canonical_screw_basis(
    screws_in_world: np.ndarray,
    reference_point_m: np.ndarray,
    length_scale_m: float,
    pitch_rtol: float,
    rank_rtol: float,
) -> tuple[np.ndarray, int, int]:
    """Canonical basis of the screw system spanned by ``screws_in_world``.

    Args:
        screws_in_world: (k, 6) rows spanning the system, world frame, at the origin.
        reference_point_m: (3,) point the axes are placed nearest to [m] (the
            end-effector's origin), world frame.
        length_scale_m: characteristic length [m] used to compare pitches and ranks.
        pitch_rtol: pitch / length below which a screw counts as pitch 0.
        rank_rtol: relative rank threshold for the (already decided) system.

    Returns:
        (basis (k', 6) world rows in canonical order, n_infinite_pitch, n_zero_pitch):
        the first ``n_infinite_pitch`` rows are translations (couples), the next
        ``n_zero_pitch`` rotations (forces), the rest screws (wrenches).

    Example:
        Rotation about z through (1, 0, 0) plus translation along x: the canonical
        basis is the translation along x, then the rotation about z whose axis passes
        nearest the reference point (the origin); translating along x only moves
        the axis along y, so it stays through (1, 0, 0):

        >>> b, nt, nr = canonical_screw_basis(
        ...     np.array([[0, 0, 1, 0, -1, 0.], [0, 0, 0, 1, 0, 0.]]), np.zeros(3), 1.0, 1e-9, 1e-9)
        >>> nt, nr, b.round(12).tolist()
        (1, 1, [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, -1.0, 0.0]])
    """
    S = np.atleast_2d(np.asarray(screws_in_world, dtype=float))
    if S.size == 0:
        return np.zeros((0, 6)), 0, 0
    p = np.asarray(reference_point_m, dtype=float)
    scale = ScrewScale(p, float(length_scale_m))
    Q, d = row_space_basis(scale.scale(S), rank_rtol)
    k = d.rank
    if k == 0:
        return np.zeros((0, 6)), 0, 0
    Qa = Q[:, :3]
    # Q has orthonormal rows, so the singular values of its angular part are the
    # cosines of the angles between the system and the pure translations: in [0, 1],
    # compared with the threshold directly.
    Uq, sq, Vq = np.linalg.svd(Qa, full_matrices=True)
    # an angular part below the pitch threshold as well is rounding, not a rotation
    r = int(np.count_nonzero(sq > max(rank_rtol, pitch_rtol)))
    # 1. pure screws of infinite pitch: combinations with no angular part.
    t_vectors = (Uq[:, r:].T @ Q)[:, 3:]
    Td = world_aligned_basis(t_vectors) if len(t_vectors) else np.zeros((0, 3))
    PT = Td.T @ Td
    # 2. angular space Omega (orthonormal rows E) and the map omega -> v (v ⟂ T).
    E = Vq[:r]
    V = np.zeros((r, 3))
    for i in range(r):
        v = (Uq[:, i] @ Q[:, 3:]) / sq[i]
        V[i] = v - PT @ v
    A = V.T @ E  # v = A @ omega for omega in Omega
    # Omega splits into U (⟂ T: pitch fixed) and W (pitch adjustable by translations).
    if Td.shape[0]:
        a_null, _ = null_space_basis(Td @ E.T, 1e-9)
        U = (E.T @ a_null).T
    else:
        U = E
    if U.shape[0] and U.shape[0] < r:
        W_coef, _ = null_space_basis(U @ E.T, 1e-9)
        W = (E.T @ W_coef).T
    elif U.shape[0] == 0:
        W = E
    else:
        W = np.zeros((0, 3))
    rotations: list[np.ndarray] = []
    screws: list[tuple[np.ndarray, float]] = []

    def pure_rotation(w: np.ndarray) -> np.ndarray:
        """(w ; v) with the least translation along T that cancels the pitch (w not ⟂ T)."""
        v = A @ w
        pw = PT @ w
        return np.concatenate([w, v - (w @ v) / (pw @ pw) * pw])

    for w in (world_aligned_basis(W) if W.shape[0] else []):
        rotations.append(pure_rotation(w))
    if U.shape[0]:
        form = U @ (0.5 * (A + A.T)) @ U.T
        nulls, rest = _null_directions_of_form(form, pitch_rtol)
        null_dirs = [U.T @ n for n in nulls]
        if len(null_dirs) == U.shape[0] and np.allclose(form, 0.0, atol=pitch_rtol):
            null_dirs = list(world_aligned_basis(U))
        for w in null_dirs:
            w = canonical_sign(w)
            rotations.append(np.concatenate([w, A @ w]))
        w_tilt = world_aligned_basis(W)[0] if W.shape[0] else None
        for vec, val in rest:
            w = canonical_sign(U.T @ vec)
            if w_tilt is None:
                screws.append((np.concatenate([w, A @ w]), val))
                continue
            # The space also holds rotations whose axis has a component along a
            # translation: tilting this direction by one of them lets a translation
            # cancel its pitch, so the space contains a pure rotation here too.
            w = w + w_tilt
            rotations.append(pure_rotation(w / np.linalg.norm(w)))
    rows = [np.concatenate([np.zeros(3), t]) for t in Td]
    rows += rotations + [s for s, _ in screws]
    out = scale.unscale(np.array(rows)) if rows else np.zeros((0, 6))
    # Normalise: unit angular part, or unit linear part for pure translations.
    for i in range(len(out)):
        n = np.linalg.norm(out[i, :3])
        out[i] /= n if n > 0 else np.linalg.norm(out[i, 3:])
    return out, len(Td), len(rotations)


def pattern_counts(scaled_bases: np.ndarray, rank_rtol: float, pitch_rtol: float, zero_floor: float = 1e-12,
                   angular_svd: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Counts (translations, pure rotations, screws) of the canonical bases of many twist systems.

    The counting part of :func:`canonical_screw_basis`, for a batch of systems of one
    dimension at once, with no basis built: the same decisions, so
    ``motion_pattern(describe_system(...))`` reads these counts.

    Args:
        scaled_bases: (B, M, 6) orthonormal rows spanning each system, dimensionless
            (:class:`cdof.screws.ScrewScale` coordinates), M >= 1.
        rank_rtol: rank threshold of the angular parts (compared with 1: rows are unit;
            the larger of it and ``pitch_rtol``, as :func:`canonical_screw_basis`).
        pitch_rtol: scaled pitch below which a screw counts as pitch 0.
        zero_floor: absolute floor under which a coupling of rotations and
            translations counts as absent (:data:`cdof.screws.ZERO_FLOOR`).
        angular_svd: the full SVD ``(U (B, M, M), s (B, min(M, 3)), Vt (B, 3, 3))`` of
            the angular parts ``scaled_bases[:, :, :3]`` when the caller has it.

    Returns:
        (B, 3) integer counts ``(T, R, H)`` adding up to M.

    Example:
        Planar motions (two translations, a rotation) and a screw of pitch 0.1 along z:

        >>> planar = np.array([[[0, 0, 1, 0, 0, 0.], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]]])
        >>> pattern_counts(planar, 1e-5, 1e-6).tolist()
        [[2, 1, 0]]
        >>> helix = np.array([[[0, 0, 1, 0, 0, 0.1]]]) / np.sqrt(1.01)
        >>> pattern_counts(helix, 1e-5, 1e-6).tolist()
        [[0, 0, 1]]
    """
    Q = np.asarray(scaled_bases, dtype=float)
    B, M, _ = Q.shape
    out = np.zeros((B, 3), dtype=int)
    if B == 0 or M == 0:
        return out
    Uq, sq, Vq = (np.linalg.svd(Q[:, :, :3], full_matrices=True) if angular_svd is None
                  else angular_svd)  # (B, M, M), (B, min(M, 3)), (B, 3, 3)
    r_all = np.count_nonzero(sq > max(rank_rtol, pitch_rtol), axis=1)  # as canonical_screw_basis
    for r in np.unique(r_all):
        r = int(r)
        rows = np.nonzero(r_all == r)[0]
        T = M - r
        if r == 0:
            out[rows] = (T, 0, 0)
            continue
        U, sv, Vr, Qr = Uq[rows], sq[rows], Vq[rows], Q[rows]
        E = Vr[:, :r]  # (b, r, 3) orthonormal angular directions
        V = np.einsum("bmi,bmj->bij", U[:, :, :r], Qr[:, :, 3:]) / sv[:, :r, None]  # (b, r, 3)
        if T:
            t_vectors = np.einsum("bmi,bmj->bij", U[:, :, r:], Qr[:, :, 3:])  # (b, T, 3)
            if T == 1:  # one translation (unit: a pure translation of the orthonormal rows): its direction
                Td = t_vectors / np.linalg.norm(t_vectors, axis=2, keepdims=True)
            else:
                Td = np.linalg.svd(t_vectors, full_matrices=False)[2]  # (b, T, 3) orthonormal
            V = V - np.einsum("bij,bkj,bkl->bil", V, Td, Td)
            TE = np.einsum("bti,bri->btr", Td, E)
            # (b, min(T, r)) singular values; of one row or one column, its norm
            K = (np.linalg.norm(TE, axis=2) if T == 1 else np.linalg.norm(TE, axis=1) if r == 1
                 else np.linalg.svd(TE, compute_uv=False))
            coupled = np.any((K > 1e-9 * K[:, :1]) & (K > zero_floor), axis=1)
        else:
            coupled = np.zeros(rows.size, dtype=bool)
        form = np.einsum("bri,bsi->brs", E, V)
        vals = np.linalg.eigvalsh(0.5 * (form + form.transpose(0, 2, 1)))  # (b, r)
        zero = np.count_nonzero(np.abs(vals) <= pitch_rtol, axis=1)
        pos = np.count_nonzero(vals > pitch_rtol, axis=1)
        neg = np.count_nonzero(vals < -pitch_rtol, axis=1)
        # an indefinite form has null directions spanning its positive and negative parts
        R = np.where(coupled, r, zero + np.where((pos > 0) & (neg > 0), pos + neg, 0))
        out[rows, 0] = T
        out[rows, 1] = R
        out[rows, 2] = r - R
    return out


def pattern_string(T: int, R: int, H: int) -> str:
    """``aTbRcH`` from the three counts (``"0"`` for none), as :func:`motion_pattern`.

    Example:
        >>> pattern_string(2, 1, 0), pattern_string(0, 0, 1), pattern_string(0, 0, 0)
        ('2T1R', '1H', '0')
    """
    if T + R + H == 0:
        return "0"
    return (f"{T}T" if T else "") + (f"{R}R" if R else "") + (f"{H}H" if H else "")


def describe_screw(screw: np.ndarray, infinite_pitch: bool, kinds: tuple[str, str, str],
                   length_scale_m: float, pitch_rtol: float) -> ScrewEntry:
    """Describe one world screw: kind, axis direction, nearest point, pitch.

    Args:
        screw: (6,) world screw at the origin.
        infinite_pitch: True for a pure translation / couple.
        kinds: :data:`TWIST_KINDS` or :data:`WRENCH_KINDS`.
        length_scale_m: characteristic length [m]; pitches below ``pitch_rtol`` times
            it are reported as the zero-pitch kind.
        pitch_rtol: relative pitch threshold.

    Example:
        >>> e = describe_screw(np.array([0, 0, 1, 0, -1, 0.]), False, TWIST_KINDS, 1.0, 1e-9)
        >>> e.kind, e.direction.tolist(), e.point.tolist(), e.pitch
        ('rotation', [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0)
    """
    s = np.asarray(screw, dtype=float)
    w, v = s[:3], s[3:]
    nw = np.linalg.norm(w)
    if infinite_pitch or nw == 0.0:
        return ScrewEntry(s, kinds[0], v / np.linalg.norm(v) + 0.0, None, None)
    pitch = float(w @ v / nw**2) + 0.0
    point = np.cross(w, v) / nw**2 + 0.0
    if abs(pitch) <= pitch_rtol * length_scale_m:
        return ScrewEntry(s, kinds[1], w / nw + 0.0, point, 0.0)
    return ScrewEntry(s, kinds[2], w / nw + 0.0, point, pitch)


def describe_system(screws_in_world: np.ndarray, kinds: tuple[str, str, str],
                    reference_point_m: np.ndarray, length_scale_m: float,
                    pitch_rtol: float, rank_rtol: float) -> list[ScrewEntry]:
    """Canonical basis of a screw system, each element described (see module docstring).

    Example:
        The planar motions: translations along x and y, rotation about z through the
        reference point (here (1, 2, 0)):

        >>> S = np.array([[0, 0, 1, 0, 0, 0.], [0, 0, 0, 1, 0, 0.], [0, 0, 0, 0, 1, 0.]])
        >>> [e.kind for e in describe_system(S, TWIST_KINDS, np.array([1, 2, 0.]), 1.0, 1e-9, 1e-9)]
        ['translation', 'translation', 'rotation']
    """
    basis, nt, nr = canonical_screw_basis(screws_in_world, reference_point_m, length_scale_m,
                                          pitch_rtol, rank_rtol)
    return [describe_screw(b, i < nt, kinds, length_scale_m, pitch_rtol)
            for i, b in enumerate(basis)]


def motion_pattern(entries: list[ScrewEntry]) -> str:
    """Motion pattern string: ``aTbRcH``, counts of the canonical basis's three classes.

    ``T`` translations, ``R`` pure rotations, ``H`` screws of finite non-zero pitch
    (helical motions: a rotation coupled to a translation along its axis, one
    freedom, not a rotation); a class with no member is left out, and ``"0"`` means
    no motion. The counts add up to M. For constraint systems the same letters count
    couples, pure forces and wrenches. The pattern is this one string in the JSON,
    the scan's CSV and the page.

    Example:
        >>> motion_pattern([])
        '0'
        >>> e = lambda kind: ScrewEntry(np.zeros(6), kind, np.zeros(3), None, None)
        >>> motion_pattern([e("translation")] * 3 + [e("rotation")])
        '3T1R'
        >>> motion_pattern([e("screw")])
        '1H'
    """
    t = sum(e.kind in ("translation", "couple") for e in entries)
    h = sum(e.kind in ("screw", "wrench") for e in entries)
    return pattern_string(t, len(entries) - t - h, h)


__all__ = [
    "ScrewEntry",
    "TWIST_KINDS",
    "WRENCH_KINDS",
    "canonical_screw_basis",
    "canonical_sign",
    "describe_screw",
    "describe_system",
    "motion_pattern",
    "world_aligned_basis",
    "screws_at_point",
]
