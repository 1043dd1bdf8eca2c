"""The constraint types in one place: loop joints and couplings, and their registry.

A new loop type is one class in :mod:`cdof.joints.loop_types` and one line in
:data:`LOOP_TYPES`; everything else (the loaders' validation, the constraint
counts, the single-pose and batched closure, the edge screws, the viewer's
markers) reads it from here.

Example:
    >>> LOOP_TYPES["universal"].rows, LOOP_TYPES["universal"].dof
    (4, 2)
    >>> [name for name, t in LOOP_TYPES.items() if not t.uses_axis]
    ['fixed', 'spherical']
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .base import LoopGroup, LoopType, Marker, Part, cross
from .coupling import COUPLING, Coupling, polynomial_table, polyval
from .loop_types import Continuous, Cylindrical, Fixed, Planar, Prismatic, Revolute, Spherical, Universal

#: Loop-joint type name -> its type object, in the order the docs list them.
LOOP_TYPES: Mapping[str, LoopType] = {t.name: t for t in (
    Fixed(), Revolute(), Continuous(), Prismatic(), Cylindrical(), Universal(), Spherical(), Planar())}

#: Every constraint type: the loop types and the coupling.
CONSTRAINT_TYPES: Mapping[str, object] = {**LOOP_TYPES, COUPLING.name: COUPLING}

__all__ = ["COUPLING", "CONSTRAINT_TYPES", "Coupling", "LOOP_TYPES", "LoopGroup", "LoopType", "Marker", "Part",
           "closure_groups", "closure_rows", "cross", "loop_type", "motion_screws", "polynomial_table", "polyval", "type_groups"]


def loop_type(name: str) -> LoopType:
    """The loop type called ``name`` (KeyError when unknown)."""
    return LOOP_TYPES[name]


def type_groups(types: Sequence[str]) -> list[tuple[LoopType, np.ndarray]]:
    """Loops grouped by type: [(type, indices of the loops of that type)], first-seen order."""
    groups: dict[str, list[int]] = {}
    for i, t in enumerate(types):
        groups.setdefault(t, []).append(i)
    return [(LOOP_TYPES[t], np.array(v, dtype=int)) for t, v in groups.items()]


def closure_groups(groups, Ra, pa, Rb, pb, axis, axis2, perp, length_scale_m: float, with_jacobian: bool = True
                   ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """Residual and rate rows of every loop type, each evaluated once for its loops.

    Args:
        groups: :func:`type_groups` of the loops.
        Ra, pa, Rb, pb: (B, nl, 3, 3), (B, nl, 3) loop frames in the world [m].
        axis, axis2: (nl, 3); perp: (nl, 3, 2), in the loop frames.
        length_scale_m: L [m].

    Returns:
        Per group, ``(ids (n,), residual (B, n, rows), G (B, n, rows, 12) or None)``: the
        rate rows along ``(va ; wa ; vb ; wb)`` of :meth:`LoopType.closure`.
    """
    nl = len(axis)
    out = []
    for t, ids in groups:
        sel = slice(None) if len(ids) == nl else ids  # one type for every loop: views, no copies
        g = LoopGroup(Ra[:, sel], pa[:, sel], Rb[:, sel], pb[:, sel], axis[sel], axis2[sel], perp[sel])
        r, G = t.closure(g, length_scale_m, with_jacobian)
        out.append((ids, r, G))
    return out


def closure_rows(groups, Ra, pa, Rb, pb, Ja, Jb, axis, axis2, perp, length_scale_m: float,
                 with_jacobian: bool = True):
    """Residual rows of every loop, in loop order, each type evaluated once for its loops.

    Args:
        groups: :func:`type_groups` of the loops.
        Ra, pa, Rb, pb: (B, nl, 3, 3), (B, nl, 3) loop frames in the world [m].
        Ja, Jb: (B, nl, 6, c) frame Jacobians (rows (v ; omega), world-aligned, v of the
            loop point), or None.
        axis, axis2: (nl, 3); perp: (nl, 3, 2), in the loop frames.
        length_scale_m: L [m].

    Returns:
        (residual (B, m), Jacobian (B, m, c) or None), rows grouped loop by loop.
    """
    nl = len(axis)
    res: list = [None] * nl
    jac: list = [None] * nl
    for ids, r, G in closure_groups(groups, Ra, pa, Rb, pb, axis, axis2, perp, length_scale_m, with_jacobian):
        J = G[..., :6] @ Ja[:, ids] + G[..., 6:] @ Jb[:, ids] if G is not None else None
        for k, li in enumerate(ids):
            res[li] = r[:, k]
            if J is not None:
                jac[li] = J[:, k]
    B = Ra.shape[0]
    if nl == 0:
        return np.zeros((B, 0)), (np.zeros((B, 0, 0)) if with_jacobian else None)
    return np.concatenate(res, axis=1), (np.concatenate(jac, axis=1) if with_jacobian else None)


def motion_screws(groups, Ra, p, Rb, axis, axis2, perp) -> np.ndarray:
    """(B, sum of dof, 6) every loop's motion screws in loop order (see ``LoopType.motion_screws``)."""
    nl = len(axis)
    parts: list = [None] * nl
    for t, ids in groups:
        S = t.motion_screws(Ra[:, ids], p[:, ids], Rb[:, ids], axis[ids], axis2[ids], perp[ids])
        for k, li in enumerate(ids):
            parts[li] = S[:, k]
    if nl == 0:
        return np.zeros((Ra.shape[0], 0, 6))
    return np.concatenate(parts, axis=1)
