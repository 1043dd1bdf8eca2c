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


def _rows(path) -> list[str]:
    return [line for line in Path(path).read_text().splitlines() if not line.startswith("#")]


def test_a_block_scan_writes_the_rows_of_the_whole_grid_scan(tmp_path):
    """Every block continues its lines from the whole grid's spine (closed once per process),
    so the rows are those of one whole-grid scan, whatever the blocks; also on a symmetric
    grid, where two spine columns are equally near the nominal pose."""
    from cdof.scan_blocks import plan_blocks, scan_in_blocks

    for vary in (["P1=-0.04:0.04:9", "P2=-0.04:0.04:6", "P3=-0.04:0.04:8"], ["P1=-0.03:0.03:5", "P2=-0.03:0.03:40"]):
        axes = [scanning.parse_vary(v) for v in vary]
        assert len(plan_blocks(axes, 60)) >= 3
        scan_in_blocks(ROBOT, vary, jobs=1, out=tmp_path / "blocks.csv", keep=False, target_points=60, force=True)
        scanning.scan(load(ROBOT), vary, out=tmp_path / "whole.csv", progress=False, force=True)
        assert _rows(tmp_path / "blocks.csv") == _rows(tmp_path / "whole.csv")


def test_a_grid_of_very_many_lines_closes_each_blocks_spine_on_its_own(tmp_path, monkeypatch):
    from cdof import scan_blocks

    monkeypatch.setattr(scan_blocks, "SPINE_MAX_LINES", 10)  # this grid has 54 lines
    scan_blocks._SPINES.clear()
    vary = ["P1=-0.04:0.04:9", "P2=-0.04:0.04:6", "P3=-0.04:0.04:8"]
    got = scan_blocks.scan_in_blocks(ROBOT, vary, jobs=1, out=tmp_path / "blocks.csv", keep=True, target_points=60,
                                     force=True)
    assert not scan_blocks._SPINES  # no whole-grid spine was closed
    assert got.result is not None and got.result.closed.all() and len(got.result.closed) == 9 * 6 * 8
