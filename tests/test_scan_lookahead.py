"""A scan's grid lines closed ahead of their blocks (``scanning.LOOKAHEAD_POINTS``) give the
poses a block-by-block closing gives, also where a block straddles the end of what was
closed ahead."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cdof import scanning
from cdof.api import load

ROBOT = Path(__file__).resolve().parent.parent / "robots" / "three_upu.urdf"
VARY = ["P1=-0.05:0.05:7", "P2=-0.05:0.05:6", "P3=-0.05:0.05:5"]  # lines of 5 points, 42 lines


def _scan(monkeypatch, block_points: int, lookahead_points: int):
    monkeypatch.setattr(scanning, "BLOCK_POINTS", block_points)
    monkeypatch.setattr(scanning, "LOOKAHEAD_POINTS", lookahead_points)
    return scanning.scan(load(ROBOT), VARY, progress=False)


def test_lines_closed_ahead_give_the_same_poses(monkeypatch):
    plain = _scan(monkeypatch, 15, 15)  # three lines a block, none ahead
    # blocks of 3 lines, 8 lines closed at a time: blocks 2, 5, ... straddle what was closed ahead
    ahead = _scan(monkeypatch, 15, 40)
    assert plain.closed.all() and len(plain.closed) == 7 * 6 * 5
    np.testing.assert_array_equal(ahead.joint_values, plain.joint_values)
    for name in ("mobility", "ee_dof", "cdof", "controlled", "distance", "residual"):
        np.testing.assert_array_equal(getattr(ahead, name), getattr(plain, name))
