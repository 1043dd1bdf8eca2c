"""The scan's predictors: each point closes from a prediction that needs one Newton step,
and the predictions stay on the branch being followed.

Oracles (no cdof): a per-point Newton solve of the loop closures written here on a
Pinocchio tree built by ``tests/pin_reference.py`` (from the nominal pose q = 0,
the held joints at the grid values), the 3-UPU's closed-form translational branch
(``tests/test_kinematotropic_upu.py``), and exact polynomials for the predictor itself.
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from cdof import batch_kinematics, scanning
from cdof.api import load
from cdof.scanning import ScanAxis, _behind, _lagrange_weights, scan
from cdof.tolerances import Tolerances

sys.path.insert(0, str(Path(__file__).parent))
from conftest import robot  # noqa: E402
from pin_reference import Reference  # noqa: E402

GS = robot("gough_stewart")
UPU = robot("three_upu")


# ------------------------------------------------------------------ independent Newton
class PointClosure:
    """The 6-UPS's spherical loops on a Pinocchio tree of the URDF (tests/pin_reference.py):
    each loop's two points (predecessor and successor frames) must coincide."""

    def __init__(self, path: Path):
        self.ref = Reference(path)
        self.loops = []
        for lp in ET.parse(path).getroot().findall("loop"):
            assert lp.get("type") == "spherical"
            ends = []
            for side in ("predecessor", "successor"):
                el = lp.find(side)
                xyz = np.array([float(v) for v in el.find("origin").get("xyz").split()])
                ends.append(self.ref.frame((el.get("name"), pin.SE3(np.eye(3), xyz).homogeneous)))
            self.loops.append(tuple(ends))
        self.model = self.ref.model
        self.data = self.model.createData()
        self.index = {name: self.model.joints[ids[0]].idx_q for name, ids in self.ref.joint_ids.items()}

    def residual_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        r, J = [], []
        for a, b in self.loops:
            r.append(self.data.oMf[a].translation - self.data.oMf[b].translation)
            J.append(pin.getFrameJacobian(self.model, self.data, a, pin.LOCAL_WORLD_ALIGNED)[:3]
                     - pin.getFrameJacobian(self.model, self.data, b, pin.LOCAL_WORLD_ALIGNED)[:3])
        return np.concatenate(r), np.vstack(J)

    def solve(self, held: dict[str, float], iterations: int = 60) -> tuple[np.ndarray, float]:
        """Joint values {name: value} closed from q = 0 with ``held`` fixed (Newton, least norm)."""
        q = pin.neutral(self.model)
        fixed = np.zeros(self.model.nv, dtype=bool)
        for name, v in held.items():
            q[self.index[name]] = v
            fixed[self.index[name]] = True
        for _ in range(iterations):
            r, J = self.residual_and_jacobian(q)
            if np.abs(r).max() < 1e-15:
                break
            dq = np.zeros(self.model.nv)
            dq[~fixed] = -np.linalg.lstsq(J[:, ~fixed], r, rcond=None)[0]
            q = q + dq
        return q, float(np.abs(self.residual_and_jacobian(q)[0]).max())


@pytest.mark.parametrize("vary", [["P1=-0.05:0.05:6", "P2=-0.05:0.05:6", "P3=-0.05:0.05:6"],  # lines point by point
                                  ["P1=-0.05:0.05:3", "P2=-0.06:0.06:101"]])  # anchors and bisection
def test_interior_scan_equals_an_independent_newton_per_point(vary):
    tol = Tolerances()
    res = scan(str(GS), vary, progress=False)
    assert res.closed.all()
    assert (res.residual <= tol.closure_rtol).all()  # closed by the solver's own test, not the scan's looser one
    oracle = PointClosure(GS)
    held = {f"P{k}": 0.0 for k in range(1, 7)}  # the sliders not varied: at their nominal value
    for i in range(len(res.closed)):
        q, r = oracle.solve({**held, **{a.joint: float(res.values[i, j]) for j, a in enumerate(res.axes)}})
        assert r < 1e-14
        mine = np.array([q[oracle.index[n]] for n in res.joints])
        assert np.abs(mine - res.joint_values[i]).max() < 1e-9, (i, res.values[i])


# ------------------------------------------------------------------ branch through folds
def _upu():
    from test_kinematotropic_upu import _folds, _platform_poses, _translational, \
        test_scan_along_p1_stays_on_the_followed_branch
    return _folds, _platform_poses, _translational, test_scan_along_p1_stays_on_the_followed_branch


@pytest.mark.parametrize("n", [151, 301])
def test_long_scan_through_the_folds_stays_on_the_branch(n):
    """The 3-UPU along P1 through both folds of its translational branch, in lines long enough
    for anchors and bisection (the higher-order predictors): every row on the followed
    branch, by the closed-form oracle of tests/test_kinematotropic_upu.py."""
    _upu()[3](n)


def test_wide_grid_keeps_the_translational_side():
    """Lines along P1 through the folds at three values of P2: every translational row is the
    trilateration's z > 0 solution, and every point strictly between the folds closes."""
    _folds, _platform_poses, _translational, _ = _upu()
    res = scan(str(UPU), ["P2=-0.03:0.03:3", "P1=-0.45:0.3:121"], progress=False)
    poses = _platform_poses(res)
    for P2 in (-0.03, 0.0, 0.03):
        rows = np.nonzero(np.abs(res.values[:, 0] - P2) < 1e-12)[0]
        folds = _folds(np.array([P2, 0.0]))
        assert len(folds) == 2
        for i in rows:
            P1 = float(res.values[i, 1])
            if folds[0] + 1e-9 < P1 < folds[1] - 1e-9:
                assert res.closed[i], (P1, P2)
            if not res.closed[i]:
                continue
            R, p = poses[i]
            if np.linalg.norm(pin.log3(R)) < 1e-6:
                xy, z2 = _translational(np.array([P1, P2, 0.0]))
                assert np.allclose(p, [xy[0], xy[1], math.sqrt(max(z2, 0.0))], atol=1e-8), (P1, P2, p)
                assert res.operation_mode[i] == 0
            else:  # the planar mode, from a fold: in the base plane
                assert abs(p[2]) < 1e-9 and res.operation_mode[i] != 0


@pytest.mark.parametrize("n", [41, 401])
@pytest.mark.parametrize("start", [0.3, -0.3])
def test_parallelogram_scan_through_its_change_point(tmp_path, n, start):
    """The 1-2-1-2 parallelogram of tests/test_branch_following.py, scanned across its change
    point (J0 = 0, where the anti-parallelogram branch crosses) from a nominal pose on the
    parallelogram branch: every row on that branch (t1 = -t0, t2 = t0, closed-form), on
    both sides, point by point and with anchors and bisection."""
    from test_branch_following import parallelogram_urdf, planar_closure

    path = tmp_path / "parallelogram.urdf"
    path.write_text(parallelogram_urdf())
    res = scan(load(str(path), None, ["J0"], None), [f"J0=-0.4:0.4:{n}"], at={"J0": start}, end_effector="l1",
               progress=False)
    assert res.closed.all()
    t0 = res.values[:, 0]
    X = res.joint_values[:, [res.joints.index(j) for j in ("J0", "J1", "J2")]]
    assert np.abs(X - np.stack([t0, -t0, t0], axis=1)).max() < 1e-9
    assert max(np.abs(planar_closure(x)).max() for x in X) < 1e-11
    assert set(res.motion_pattern[np.abs(t0) > 1e-9]) == {"1T"}


# ------------------------------------------------------------------ the predictor itself
@pytest.fixture(scope="module")
def upu_scanner():
    return scanning._Scanner(load(str(UPU)), [ScanAxis("P1", -0.05, 0.05, 5)], None, {}, Tolerances())


def _line(f, positions, nv=11):
    return np.stack([np.full(nv, f(t)) for t in positions])[None]


def test_predictor_is_exact_on_polynomials(upu_scanner):
    """Nodes on a quintic: six of them predict the next point exactly (to rounding); the
    secant alone would be off by the curve's bend."""
    def f(t):
        return 0.3 + 0.01 * t + 1e-4 * t ** 2 - 2e-6 * t ** 3 + 1e-7 * t ** 4 - 3e-9 * t ** 5
    pos = np.arange(-1.0, -7.0, -1.0)
    Xn = _line(f, pos)
    pred = upu_scanner._predict(Xn, np.ones((1, 6), dtype=bool), pos, 0.0, 2)
    assert abs(pred[0, 0] - f(0.0)) < 1e-14
    secant = upu_scanner._predict(Xn, np.array([[True, True, False, True, True, True]]), pos, 0.0, 2)
    assert abs(secant[0, 0] - (2 * f(-1.0) - f(-2.0))) < 1e-15  # a node that did not close ends the order
    # interpolation: the interval's ends and an outer point on each side (cubic)
    pos_i = np.array([-1.0, 1.0, -3.0, 3.0])
    mid = upu_scanner._predict(_line(f, pos_i), np.ones((1, 4), dtype=bool), pos_i, 0.0, 2)
    g = np.polynomial.polynomial.Polynomial.fit(pos_i, [f(t) for t in pos_i], 3)
    assert abs(mid[0, 0] - g(0.0)) < 1e-13


def test_predictor_falls_back_to_the_secant_where_the_line_bends(upu_scanner):
    """Nodes approaching a fold (x = sqrt(t_fold - t)): the higher orders' corrections grow
    past Tolerances.predictor_bend of the step, so the prediction is the secant's."""
    t_fold = 0.5

    def f(t):
        return math.sqrt(t_fold - t)
    pos = np.arange(-1.0, -7.0, -1.0)
    Xn = _line(f, pos)
    secant = 2 * f(-1.0) - f(-2.0)
    bends = [abs(np.dot(_lagrange_weights(pos[:o], 0.0), [f(t) for t in pos[:o]]) - secant) for o in (3, 4, 5, 6)]
    assert min(bends) > Tolerances().predictor_bend * abs(secant - f(-1.0))  # the guard's case
    pred = upu_scanner._predict(Xn, np.ones((1, 6), dtype=bool), pos, 0.0, 2)
    assert pred[0, 0] == pytest.approx(secant, abs=1e-15)
    far = np.arange(-1.0, -7.0, -1.0) - 200.0  # the same curve far from its fold: the quintic
    pred = upu_scanner._predict(_line(f, far), np.ones((1, 6), dtype=bool), far, -200.0, 2)
    assert abs(pred[0, 0] - f(-200.0)) < 1e-10 < abs(2 * f(-201.0) - f(-202.0) - f(-200.0))


def test_self_motion_keeps_the_secant():
    """The R-S-R-S kite with only its crank held keeps a self-motion (the dyad's spin about BD):
    no higher order there (it would drift along the spin)."""
    sc = scanning._Scanner(load(str(robot("rsrs_kite"))), [ScanAxis("A", -1.0, -0.9, 3)], None, {}, Tolerances())
    assert not sc.determined
    def f(t):
        return 0.1 * t + 0.01 * t ** 2
    pos = np.arange(-1.0, -7.0, -1.0)
    nv = sc.layout.nv
    pred = sc._predict(_line(f, pos, nv), np.ones((1, 6), dtype=bool), pos, 0.0, 2)
    assert pred[0, 0] == pytest.approx(2 * f(-1.0) - f(-2.0), abs=1e-15)
    upu = scanning._Scanner(load(str(UPU)), [ScanAxis("P1", -0.05, 0.05, 5)], None, {}, Tolerances())
    assert upu.determined


def test_extrapolation_nodes():
    assert _behind(np.ones(20, dtype=bool), 19, 1).tolist() == [19, 18, 17, 16, 15, 14]
    anchors = np.zeros(40, dtype=bool)
    anchors[[0, 8, 16, 24, 32]] = True
    assert _behind(anchors, 32, 8).tolist() == [32, 24, 16, 8, 0]
    assert _behind(anchors, 32, 3).tolist() == [32, 24]  # a short last step: the previous anchor (the secant)


# ------------------------------------------------------------------ the count
def _forwards_per_point(monkeypatch, model: Path, vary: list[str]) -> tuple[float, np.ndarray]:
    """Point-forwards (residual evaluations) inside the scanner's closure solves, per grid
    point, and the residuals of the predictions."""
    solve, forward = scanning.solve_closure, batch_kinematics.forward
    count = {"inside": False, "forwards": 0}
    first = []

    def counting_forward(layout, x):
        if count["inside"]:
            count["forwards"] += len(x)
        return forward(layout, x)

    def counting_solve(layout, x0, free, length_scale_m, tol=1e-12, max_iterations=20, dense=False):
        if max_iterations:
            first.append(solve(layout, x0, free, length_scale_m, tol=tol, max_iterations=0)[1])
        count["inside"] = True
        try:
            return solve(layout, x0, free, length_scale_m, tol=tol, max_iterations=max_iterations, dense=dense)
        finally:
            count["inside"] = False

    monkeypatch.setattr(scanning, "solve_closure", counting_solve)
    monkeypatch.setattr(batch_kinematics, "forward", counting_forward)
    res = scan(str(model), vary, progress=False)
    monkeypatch.undo()
    assert res.closed.all()
    return count["forwards"] / len(res.closed), np.concatenate(first)


@pytest.mark.parametrize("model, vary, bound", [
    # lines walked point by point: 2.46 point-forwards a grid point (3.36 with the secant alone)
    (UPU, ["P1=-0.05:0.05:12", "P2=-0.05:0.05:12", "P3=-0.05:0.05:12"], 2.6),
    (GS, ["P1=-0.05:0.05:12", "P2=-0.05:0.05:12", "P3=-0.05:0.05:12"], 2.6),
    # anchors and bisection: 2.06 (3.03 with the secant and linear interpolation)
    (UPU, ["P1=-0.05:0.05:9", "P2=-0.05:0.05:151"], 2.3),
])
def test_most_points_close_in_one_newton_step(monkeypatch, model, vary, bound):
    """A point closing in one step costs two residual evaluations (the prediction's and the
    check after the step): the interior scans come close to that."""
    per_point, first = _forwards_per_point(monkeypatch, model, vary)
    assert per_point <= bound
    assert np.mean(first <= 1e-5) > 0.6  # most predictions (the secant: none) within about a step of 1e-12
