"""Operation modes: the motion pattern (and constraint rank) that labels each assembled pose.

Some mechanisms have several finite motion types on different components of their
configuration set (the 3-UPU's translational, rotational and mixed modes). The
label of a pose is its end-effector's motion pattern and constraint rank; index 0
is the mode of the nominal assembled pose, the others are numbered in the order a
scan (or a viewer session) meets them. A change of label along a continuation path
is a *transition*; :func:`locate_transitions` brackets it by bisection.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np


@dataclass(frozen=True)
class ModeKey:
    """What labels an operation mode: the first end-effector's motion pattern and constraint rank."""

    motion_pattern: str
    constraint_rank: int

    def as_dict(self, index: int) -> dict:
        """``{index, motion_pattern, constraint_rank}`` (the JSON ``operation_mode``)."""
        return {"index": int(index), "motion_pattern": self.motion_pattern, "constraint_rank": self.constraint_rank}


@dataclass
class ModeBook:
    """Mode numbering: the nominal pose's mode is 0, the others numbered as met.

    Example:
        >>> book = ModeBook(ModeKey("3T", 3))
        >>> book.index(ModeKey("3R", 3)), book.index(ModeKey("3T", 3)), book.index(ModeKey("2T1R", 3))
        (1, 0, 2)
    """

    nominal: ModeKey
    keys: list[ModeKey] = field(default_factory=list)
    _where: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.keys:
            self.keys.append(self.nominal)

    def index(self, key: ModeKey) -> int:
        """The index of ``key``, numbering it if it is new (keys are only ever appended, so
        an index once given stays)."""
        i = self._where.get(key)
        if i is None:
            if key not in self.keys:
                self.keys.append(key)
            i = self._where[key] = self.keys.index(key)
        return i

    def modes(self) -> list[dict]:
        """Every mode met, in index order."""
        return [k.as_dict(i) for i, k in enumerate(self.keys)]


def keys_of(pb) -> list[ModeKey]:
    """Mode keys of every pose of an engine batch (:class:`cdof.pose_engine.PoseBatch`)."""
    e = pb.end_effectors[0]
    made: dict[tuple[str, int], ModeKey] = {}
    out = []
    for pair in zip(e.motion_pattern, e.counts.constraint_rank.tolist()):
        key = made.get(pair)
        if key is None:
            key = made[pair] = ModeKey(pair[0], int(pair[1]))
        out.append(key)
    return out


def locate_transitions(solve: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
                       classify: Callable[[np.ndarray], Sequence[ModeKey | None]], t_a: np.ndarray,
                       x_a: np.ndarray, key_a: Sequence[ModeKey | None], t_b: np.ndarray, closed_rtol: float,
                       iterations: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bracket mode changes between held values ``t_a`` and ``t_b`` by bisection, all segments at once.

    Each step re-closes the midpoint from the last pose on ``a``'s side (following the
    branch) and keeps the half where the label changes.

    Args:
        solve: (x_start (S, nv), held values (S, k)) -> (x (S, nv), residual (S,)).
        classify: poses (S, nv) -> their mode keys.
        t_a, x_a, key_a: held values (S, k), poses (S, nv) and keys at the start of each segment.
        t_b: (S, k) held values at the end (where the key differs).
        closed_rtol: residual below which a midpoint counts as closed.

    Returns:
        (t_lo, x_lo, t_hi, x_hi): the last held values and poses with ``a``'s key, and
        the first with another key (``x_hi`` NaN where none closed), per segment.
    """
    t_lo, x_lo = t_a.copy(), x_a.copy()
    t_hi = t_b.copy()
    x_hi = np.full_like(x_a, np.nan)
    for _ in range(iterations):
        mid = 0.5 * (t_lo + t_hi)
        x, err = solve(x_lo, mid)
        closed = err <= closed_rtol
        keys = classify(x)
        same = np.array([bool(c) and k == ka for c, k, ka in zip(closed, keys, key_a)])
        t_lo[same], x_lo[same] = mid[same], x[same]
        other = ~same & closed
        t_hi[other], x_hi[other] = mid[other], x[other]
        t_hi[~closed] = mid[~closed]
    return t_lo, x_lo, t_hi, x_hi


__all__ = ["ModeBook", "ModeKey", "keys_of", "locate_transitions"]
