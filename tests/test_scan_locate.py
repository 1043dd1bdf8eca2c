"""Workspace boundaries located between grid points, against folds computed here without
cdof, and the number of closures their search takes.

* The planar four-bar (robots/planar_four_bar.urdf) is a crank-rocker: driven at the
  rocker D, its forward displacement folds where crank and coupler are collinear,
  ``|AC| = AB + BC`` or ``BC - AB``; the rocker angles of those poses follow from the
  law of cosines (link lengths from Pinocchio's placements of the URDF tree and the
  loop element's two frames).
* Tsai's 3-UPU (robots/three_upu.urdf) along P1 with P2 = P3 = 0: the translational
  branch folds into the planar one (platform in the base plane turning about z, a
  planar 3-RPR), whose slider P1 then reaches a least value and the loops stop closing:
  that least value of P1 along the planar branch is found here by scipy (legs 2 and 3
  held, the platform position by least squares at each angle).

The located value must be the fold's, to 1e-11, and its row singular (distance to
singularity near zero). The search must not take the 48 bisection steps it once did: the
count of its dense closures is bounded.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import brentq, least_squares, minimize_scalar

import cdof.scanning as scanning
from cdof.scanning import scan

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
FOUR_BAR = ROBOTS / "planar_four_bar.urdf"
UPU = ROBOTS / "three_upu.urdf"
#: Most dense closures one boundary search may take (bisection to the last digit took 48).
MAX_BOUNDARY_CLOSURES = 8
#: How far a located fold may lie from the true one [rad or m] (the search ends on the fold
#: itself, solved for; the bisection it replaced stopped up to ~1e-9 beyond it, where a pose
#: still closes within the scan's closure threshold).
FOLD_ATOL = 1e-11


def _rocker_limits() -> list[float]:
    """The rocker D's values (rad from the URDF's zero) where crank AB and coupler BC are
    collinear, on the assembly of the zero pose: ``[extended, folded]``."""
    model = pin.buildModelFromUrdf(str(FOUR_BAR))
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    frame = {model.names[i]: data.oMi[i] for i in range(1, model.njoints)}
    loop = ET.parse(FOUR_BAR).getroot().find("loop")
    assert loop is not None

    def offset(side: str) -> np.ndarray:
        el = loop.find(side)
        assert el is not None and el.get("name") in ("rocker", "coupler")
        origin = el.find("origin")
        assert origin is not None
        return np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])

    joint_of = {"rocker": "D", "coupler": "B"}
    C = frame[joint_of[loop.find("predecessor").get("name")]].act(offset("predecessor"))
    C2 = frame[joint_of[loop.find("successor").get("name")]].act(offset("successor"))
    assert np.allclose(C, C2, atol=1e-12)  # the zero pose is assembled
    A, B, D = frame["A"].translation, frame["B"].translation, frame["D"].translation
    assert np.allclose(frame["D"].rotation[:, 2], [0, 0, 1])  # D turns about +z
    ab, bc, dc = np.linalg.norm(B - A), np.linalg.norm(C - B), np.linalg.norm(C - D)
    w = D - A
    alpha = math.atan2(w[1], w[0])
    phi0 = math.atan2(C[1] - D[1], C[0] - D[0])
    # |w + dc u(phi)| = L  <=>  cos(phi - alpha) = (L^2 - |w|^2 - dc^2) / (2 dc |w|)
    out = []
    for L in (ab + bc, bc - ab):
        c = (L ** 2 - w @ w - dc ** 2) / (2 * dc * np.linalg.norm(w))
        cands = [(alpha + s * math.acos(c) - phi0 + math.pi) % (2 * math.pi) - math.pi for s in (1, -1)]
        out.append(min(cands, key=abs))  # the limit of the zero pose's swing (the nearer one)
    return out


def _planar_upu_least_p1() -> float:
    """The least P1 on the 3-UPU's planar branch with P2 = P3 = 0 (robots/generate.py
    three_upu(): base radius 0.3, platform radius 0.12, legs at 90/210/330 deg, platform
    centre at (0.025, -0.015, 0.35) when every slider is at 0)."""
    th = np.radians([90.0, 210.0, 330.0])
    base = 0.3 * np.stack([np.cos(th), np.sin(th)], axis=1)
    plat = 0.12 * np.stack([np.cos(th), np.sin(th)], axis=1)
    l0 = np.linalg.norm(np.array([0.025, -0.015]) + plat - base, axis=1)
    l0 = np.sqrt(l0 ** 2 + 0.35 ** 2)
    guess = [np.array([0.025, -0.015])]

    def p1(theta: float) -> float:
        R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])

        def legs23(u):
            return np.linalg.norm(u + plat[1:] @ R.T - base[1:], axis=1) - l0[1:]

        s = least_squares(legs23, guess[0], xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert np.abs(s.fun).max() < 1e-12
        guess[0] = s.x
        return float(np.linalg.norm(s.x + R @ plat[0] - base[0]) - l0[0])

    for t in np.linspace(0.0, 0.6, 13):  # follow the branch from the fold (theta = 0) to near its end
        p1(t)
    best = minimize_scalar(p1, bounds=(0.6, 0.9), method="bounded", options={"xatol": 1e-12})
    return float(best.fun)


def _translational_fold_p1() -> list[float]:
    """The P1 values (P2 = P3 = 0) where the 3-UPU's translational solution reaches the base
    plane (z = 0 by trilateration of the three spheres about the base joints: the
    translational branch folds there, and the planar one meets it)."""
    th = np.radians([90.0, 210.0, 330.0])
    base = 0.3 * np.stack([np.cos(th), np.sin(th), 0 * th], axis=1)
    plat = 0.12 * np.stack([np.cos(th), np.sin(th), 0 * th], axis=1)
    l0 = np.linalg.norm(np.array([0.025, -0.015, 0.35]) + plat - base, axis=1)
    c = base - plat  # the sphere centres for the platform centre

    def z2(p1: float) -> float:
        r = l0 + np.array([p1, 0.0, 0.0])
        A = 2 * (c[1:, :2] - c[0, :2])
        b = r[0] ** 2 - r[1:] ** 2 + (c[1:, :2] ** 2).sum(axis=1) - (c[0, :2] ** 2).sum()
        xy = np.linalg.solve(A, b)
        return float(r[0] ** 2 - ((xy - c[0, :2]) ** 2).sum())

    grid = np.linspace(-0.45, 0.3, 301)
    vals = [z2(v) for v in grid]
    return [brentq(z2, a, b, xtol=1e-15) for a, b, fa, fb in zip(grid, grid[1:], vals, vals[1:]) if fa * fb < 0]


def test_three_upu_translational_fold_is_a_located_boundary():
    """Along P1 (P2 = P3 = 0) the translational branch's upper fold (the platform reaching
    the base plane) is where the loops stop closing on that side: a singular boundary row
    there, on the trilateration's fold (the bisection it replaced stopped short of it at a
    pose it did not count singular, and wrote no row)."""
    folds = _translational_fold_p1()
    assert len(folds) == 2
    res = scan(str(UPU), ["P1=0.1:0.3:41"], progress=False)
    (p,) = [q for q in res.singular_points if q["where"] == "workspace boundary"]
    assert p["values"]["P1"] == pytest.approx(folds[1], abs=FOLD_ATOL)
    assert "bifurcation" in p["kinds"] and p["distance"] < 1e-7


@pytest.fixture
def dense_closures(monkeypatch):
    """Counts the rows of the scan's dense closures (the located points' searches)."""
    count = [0]
    real = scanning.solve_closure

    def counted(layout, x0, free, length_scale_m, tol=1e-12, max_iterations=20, dense=False):
        if dense:
            count[0] += len(x0)
        return real(layout, x0, free, length_scale_m, tol=tol, max_iterations=max_iterations, dense=dense)

    monkeypatch.setattr(scanning, "solve_closure", counted)
    return count


@pytest.mark.parametrize("line, which", [("D=0:-0.3:31", 0), ("D=0.9:1.2:31", 1), ("D=0.95:1.1:7", 1)])
def test_four_bar_rocker_limit_located_where_crank_and_coupler_align(line, which, dense_closures):
    limit = _rocker_limits()[which]
    res = scan(str(FOUR_BAR), [line], actuated=["D"], progress=False)
    assert not res.transitions
    (p,) = res.singular_points
    assert p["where"] == "workspace boundary" and "actuation" in p["kinds"]
    assert p["values"]["D"] == pytest.approx(limit, abs=FOLD_ATOL)
    # between the last closed grid point and the first that does not close
    (a,) = [i for i in range(len(res.closed) - 1) if res.closed[i] != res.closed[i + 1]]
    lo, hi = sorted(res.values[a:a + 2, 0])
    assert lo <= p["values"]["D"] <= hi
    # its row: closed, singular, as the engine says there
    row = res.located
    assert row is not None and bool(row.closed[0]) and bool(row.singular[0]) and row.distance[0] < 1e-7
    assert 2 <= dense_closures[0] <= MAX_BOUNDARY_CLOSURES


def test_four_bar_boundary_is_the_same_from_either_side_of_the_grid():
    """The two grid points around the limit, the scan started on either side: the located
    value is the fold's both ways (the search runs from the closed side)."""
    limit = _rocker_limits()[0]
    up = scan(str(FOUR_BAR), ["D=0.05:-0.25:16"], actuated=["D"], progress=False)
    down = scan(str(FOUR_BAR), ["D=-0.25:0.05:16"], actuated=["D"], progress=False)
    for res in (up, down):
        (p,) = res.singular_points
        assert p["values"]["D"] == pytest.approx(limit, abs=FOLD_ATOL)


def test_three_upu_boundary_is_the_planar_branch_least_slider(dense_closures):
    least = _planar_upu_least_p1()
    assert -0.39 < least < -0.37
    res = scan(str(UPU), ["P1=0:-0.39:100"], progress=False)
    bounds = [p for p in res.singular_points if p["where"] == "workspace boundary"]
    (p,) = bounds
    assert "actuation" in p["kinds"] and p["distance"] < 1e-7
    assert p["values"]["P1"] == pytest.approx(least, abs=FOLD_ATOL)
    # the closures: at most MAX_BOUNDARY_CLOSURES for the boundary, the transitions' bisection
    # (3T -> planar at the translational fold) its fixed steps, the minima their golden-section ones
    minima = [q for q in res.singular_points if q["where"] == "interior minimum"]
    budget = MAX_BOUNDARY_CLOSURES + 30 * len(res.transitions) + (2 * 48 + 1) * len(minima)
    assert dense_closures[0] <= budget


def test_boundary_search_takes_a_few_steps_on_a_wide_scan(dense_closures):
    """A 2-D scan across the 3-UPU's boundary on many lines: the boundary searches take a
    few closures each, not 48, and the located boundaries are singular."""
    n = 12
    res = scan(str(UPU), ["P1=-0.45:0.3:12", "P2=-0.45:0.3:12"], progress=False)
    bounds = [p for p in res.singular_points if p["where"] == "workspace boundary"]
    assert len(bounds) >= 8
    singular = [p for p in bounds if p["kinds"] != ["near-singular"]]
    assert len(singular) >= 0.8 * len(bounds) and all(p["distance"] < 1e-7 for p in singular)
    ok, mode = res.closed, res.operation_mode
    pairs = [(i - 1, i) for i in range(len(ok)) if i % n]
    n_boundary = sum(1 for a, b in pairs if ok[a] != ok[b])
    n_transition = sum(1 for a, b in pairs if ok[a] and ok[b] and mode[a] != mode[b])
    n_minima = sum(1 for q in res.singular_points if q["where"] == "interior minimum")
    others = 30 * n_transition + (2 * 48 + 1) * n_minima  # their fixed steps
    # a fold takes a few closures; a boundary that is no fold (not singular where the loops
    # stop closing) is bisected, 48 steps at most
    n_fold = len(singular)
    assert n_fold >= 0.8 * n_boundary
    assert dense_closures[0] - others <= MAX_BOUNDARY_CLOSURES * n_fold + 48 * (n_boundary - n_fold)
    assert dense_closures[0] - others < 0.5 * 48 * n_boundary  # the bisection's count, halved
