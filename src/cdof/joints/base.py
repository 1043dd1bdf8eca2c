"""What a constraint type is: its rows, its residual and Jacobian, its motions, its marker.

A loop joint closes the tree between two *loop frames*, the predecessor's
``A = (Ra, pa)`` and the successor's ``B = (Rb, pb)`` (world frame, metres). Its
residual is zero exactly when B is reached from A by a motion the joint allows;
it stacks a *position part* and an *orientation part* (:class:`Part`), each a few
rows. Every function here works on a group of ``n`` loops of one type over a batch
of ``B`` configurations at once (the single-pose engine is a batch of one):

    Ra, Rb  (B, n, 3, 3)      pa, pb  (B, n, 3) [m]
    axis, axis2 (n, 3), perp (n, 3, 2)   in the loop frames (see :class:`cdof.model.LoopModel`)

Besides the residual, each type gives its *rate rows* ``G`` (B, n, rows, 12): the
residual's derivatives along ``(va ; wa ; vb ; wb)``, the world velocities of the two
loop points and the world angular velocities of the two loop frames. A Jacobian over
any velocities follows by one product with the frame Jacobians (rows ``(v ; omega)``,
world-aligned): ``G[..., :6] @ Ja + G[..., 6:] @ Jb`` (:func:`cdof.joints.closure_rows`),
and the batched engine multiplies ``G`` directly with the joint twists
(:func:`cdof.batch_kinematics.closure_residual_and_jacobian`), never forming ``Ja``, ``Jb``.

Residual rows are dimensionless: positions divided by the characteristic length
``L`` [m], angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .rotations import jlog3, log3


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products over the last axis (broadcasting), faster than ``np.cross`` on small batches."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


@dataclass(frozen=True)
class LoopGroup:
    """World data of ``n`` loops of one type over ``B`` configurations (shapes in the module docstring)."""

    Ra: np.ndarray
    pa: np.ndarray
    Rb: np.ndarray
    pb: np.ndarray
    axis: np.ndarray
    axis2: np.ndarray
    perp: np.ndarray


#: A part: (group, L, G) -> residual (B, n, k); fills the rate rows G (B, n, k, 12) when not None.
PartFunction = Callable[[LoopGroup, float, "np.ndarray | None"], np.ndarray]


@dataclass(frozen=True)
class Part:
    """A block of rows of a loop's residual.

    Attributes:
        name: what it holds ("point", "line", "plane", "frame", "axis", "perpendicular").
        rows: number of rows.
        is_position: True when the rows are lengths (divided by L), False for angles.
        evaluate: the :data:`PartFunction`. Its rate rows ``G`` (B, n, k, 12), given zeroed,
            are the residual's derivatives along ``(va ; wa ; vb ; wb)``: the world velocities
            of the two loop points and the angular velocities of the two loop frames, so
            ``d residual = G[..., :6] @ (va ; wa) + G[..., 6:] @ (vb ; wb)``.
    """

    name: str
    rows: int
    is_position: bool
    evaluate: PartFunction


def _rotate(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R @ v`` for R (B, n, 3, 3) and constant vectors v (n, 3) -> (B, n, 3)."""
    return np.matmul(R, v[:, :, None])[..., 0]


def _point(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """The two loop points coincide: ``(pb - pa) / L`` (3 rows)."""
    if G is not None:
        i = np.arange(3)
        G[:, :, i, i] = -1.0 / L
        G[:, :, i, 6 + i] = 1.0 / L
    return (g.pb - g.pa) / L


def _in_loop_frame(g: LoopGroup, dirs: np.ndarray, L: float, G: np.ndarray | None) -> np.ndarray:
    """Components of ``pb - pa`` along directions ``dirs`` (n, 3, k) fixed in the predecessor's frame.

    With ``u = Ra dirs`` (world) and ``d = pb - pa``: ``r = u . d / L``, and since ``u``
    turns with the predecessor, ``dr = u . (vb - va) / L + (u x d) . wa / L``.
    """
    d = g.pb - g.pa
    u = np.swapaxes(np.matmul(g.Ra, dirs), -1, -2)  # (B, n, k, 3) world directions
    r = np.matmul(u, d[..., None])[..., 0] / L
    if G is not None:
        u_L = u / L
        G[..., 0:3] = -u_L
        G[..., 3:6] = cross(u_L, d[:, :, None, :])
        G[..., 6:9] = u_L
    return r


def _line(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """The successor's point stays on the axis line: offsets along the two perpendiculars (2 rows)."""
    return _in_loop_frame(g, g.perp, L, G)


def _plane(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """The successor's point stays in the plane normal to the axis (1 row)."""
    return _in_loop_frame(g, g.axis[:, :, None], L, G)


def _frame(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """Equal orientations: ``log3(Ra^T Rb)`` [rad] (3 rows), well defined up to pi.

    The successor-side angular velocity of ``Ra^T Rb`` is ``Rb^T (wb - wa)``, so
    ``dw = Jlog3 Rb^T (wb - wa)``.
    """
    RbT = np.swapaxes(g.Rb, -1, -2)
    Rrel = np.swapaxes(g.Ra, -1, -2) @ g.Rb
    w = log3(Rrel)
    if G is not None:
        M = jlog3(Rrel, w) @ RbT
        G[..., 3:6] = -M
        G[..., 9:12] = M
    return w


def _axis(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """The axis is the same line direction on both sides: ``aA x aB`` along the two
    perpendiculars ``uA`` of the predecessor's frame (2 rows).

    ``(uA_1, uA_2, aA)`` is an orthonormal frame of handedness ``h = det(perp_1, perp_2, axis)``,
    so ``r_1 = uA_1 . (aA x aB) = -h uA_2 . aB`` and ``r_2 = h uA_1 . aB``. Both sides turn:
    ``dr_k = (t_k aA - s uA_k) . (wa - wb)`` with ``t_k = uA_k . aB``, ``s = aA . aB``
    (from ``d(uA_k . (aA x aB))`` and ``u x (a x b) = a (u . b) - b (u . a)``, ``uA_k . aA = 0``).
    """
    frame = np.concatenate([g.perp, g.axis[:, :, None]], axis=2)  # (n, 3, 3): perp_1, perp_2, axis
    h = np.sign(np.linalg.det(frame))  # (n,)
    F = np.matmul(g.Ra, frame)  # (B, n, 3, 3): uA_1, uA_2, aA in the world
    aB = _rotate(g.Rb, g.axis)
    t = np.matmul(aB[:, :, None, :], F)[:, :, 0]  # (B, n, 3): uA_1 . aB, uA_2 . aB, aA . aB
    r = np.empty(t.shape[:2] + (2,))
    np.multiply(t[..., 1], -h, out=r[..., 0])
    np.multiply(t[..., 0], h, out=r[..., 1])
    if G is not None:
        U = np.swapaxes(F[..., :2], -1, -2)  # (B, n, 2, 3)
        ga = t[..., :2, None] * F[:, :, None, :, 2] - t[..., 2:3, None] * U
        G[..., 3:6] = ga
        G[..., 9:12] = -ga
    return r


def _perpendicular(g: LoopGroup, L: float, G: np.ndarray | None) -> np.ndarray:
    """The universal's two axes stay perpendicular: ``a1 . a2`` (1 row), ``d(a1 . a2) = (a1 x a2) . (wa - wb)``."""
    a1 = _rotate(g.Ra, g.axis)
    a2 = _rotate(g.Rb, g.axis2)
    if G is not None:
        n = cross(a1, a2)
        G[:, :, 0, 3:6] = n
        G[:, :, 0, 9:12] = -n
    return np.einsum("bni,bni->bn", a1, a2)[..., None]


POINT = Part("point", 3, True, _point)
LINE = Part("line", 2, True, _line)
PLANE = Part("plane", 1, True, _plane)
FRAME = Part("frame", 3, False, _frame)
AXIS = Part("axis", 2, False, _axis)
PERPENDICULAR = Part("perpendicular", 1, False, _perpendicular)


def rotation_screw(s: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(..., 3) unit direction, (..., 3) point [m] -> (..., 6) twist ``(s ; p x s)``."""
    return np.concatenate([s, cross(p, s)], axis=-1)


def translation_screw(s: np.ndarray) -> np.ndarray:
    """(..., 3) unit direction -> (..., 6) twist ``(0 ; s)``."""
    return np.concatenate([np.zeros_like(s), s], axis=-1)


@dataclass(frozen=True)
class Marker:
    """What the viewer draws for one side of a loop joint.

    Attributes:
        kind: "axis" (a short cylinder along ``direction``) or "ball".
        direction: (3,) in the side's loop frame, or None for a ball.
    """

    kind: str
    direction: np.ndarray | None = None


class LoopType:
    """One loop-joint type. Subclasses set the class attributes and :meth:`motion_screws`.

    Attributes:
        name: the type's name in files (``revolute``...).
        parts: the blocks of its residual, position part first.
        uses_axis: ``axis`` matters (else it is ignored).
        needs_axis2: a second axis is required (universal).
    """

    name: str = ""
    parts: tuple[Part, ...] = ()
    uses_axis: bool = True
    needs_axis2: bool = False

    @property
    def rows(self) -> int:
        """Number of constraints it imposes (rows of its residual)."""
        return sum(p.rows for p in self.parts)

    @property
    def dof(self) -> int:
        """Relative freedoms it allows, ``6 - rows``."""
        return 6 - self.rows

    @property
    def position_rows(self) -> tuple[bool, ...]:
        """Per row, True when it is a length (divided by L)."""
        return tuple(flag for p in self.parts for flag in (p.is_position,) * p.rows)

    def closure(self, g: LoopGroup, length_scale_m: float, with_jacobian: bool = True):
        """Residual (B, n, rows) and rate rows G (B, n, rows, 12) (None without ``with_jacobian``).

        ``G`` holds the derivatives of the residual along ``(va ; wa ; vb ; wb)``, the world
        velocities of the two loop points and angular velocities of the two loop frames
        (see :class:`Part`); a Jacobian over joint velocities is ``G[..., :6] @ Ja + G[..., 6:] @ Jb``.
        """
        B, n = g.pa.shape[:2]
        G = np.zeros((B, n, self.rows, 12)) if with_jacobian else None
        if len(self.parts) == 1:
            return self.parts[0].evaluate(g, length_scale_m, G), G
        r = np.empty((B, n, self.rows))
        k = 0
        for p in self.parts:
            r[:, :, k:k + p.rows] = p.evaluate(g, length_scale_m, None if G is None else G[:, :, k:k + p.rows])
            k += p.rows
        return r, G

    def motion_screws(self, Ra: np.ndarray, p: np.ndarray, Rb: np.ndarray, axis: np.ndarray,
                      axis2: np.ndarray, perp: np.ndarray) -> np.ndarray:
        """(B, n, dof, 6) world twists of the successor relative to the predecessor.

        Args:
            Ra, Rb: (B, n, 3, 3) loop-frame orientations; p: (B, n, 3) the loop point
                (midway between the two sides) [m]; axis, axis2 (n, 3), perp (n, 3, 2)
                in the loop frames.
        """
        raise NotImplementedError

    def marker(self, successor_side: bool, axis: np.ndarray, axis2: np.ndarray | None) -> Marker | None:
        """What the viewer draws on one side (directions in that side's loop frame), or None."""
        return Marker("axis", np.asarray(axis, dtype=float))

    def __repr__(self) -> str:
        return f"<loop type {self.name}: {self.rows} rows>"
