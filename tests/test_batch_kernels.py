"""The batched kernels (:mod:`cdof.batch_kinematics`) against independent oracles.

* Forward kinematics: every body frame, loop frame and joint twist against a fresh
  Pinocchio ``forwardKinematics`` / ``updateFramePlacements`` / ``computeJointJacobians``
  on its own ``pin.Data``, the configuration made here from the joint values.
* Closure residual: each loop type's rows written here from the Pinocchio loop frames
  (``pin.log3`` for equal orientations), the couplings' rows by hand.
* Closure Jacobian, full and compact: central finite differences of the residual.
* Newton: poses it closes satisfy the Pinocchio residual above.

On shipped robots (prismatic joints: three_upu, gough_stewart, four_puu_generic), on
shipped robots with couplings added (none ships one: a prismatic follower on the 3-UPU,
a quadratic gear on the 3-RRR), and on random trees that reach the kernels' other paths
(several loop types in one mechanism, levels whose parents are not consecutive,
continuous and fixed joints).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from cdof.api import LoadedMechanism, load
from cdof.batch_kinematics import (closure_residual_and_jacobian, forward, joint_values_from_q, loop_columns,
                                   solve_closure, tree_layout)
from cdof.mechanism_spec import CouplingSpec, JointSpec, LoopSpec, MechanismSpec
from cdof.model import build_mechanism
from cdof.screw_systems import characteristic_length
from conftest import robot

SHIPPED = ["three_upu", "gough_stewart", "delta", "planar_3rrr", "four_puu_generic", "bennett", "sarrus",
           "rsrs_kite", "spatial_four_bar", "planar_four_bar_gepetto"]


# ----------------------------------------------------------------------------- oracles
def pin_configuration(model: pin.Model, x: np.ndarray) -> np.ndarray:
    """Pinocchio configuration from joint values (velocity order): (cos, sin) for continuous joints."""
    q = pin.neutral(model)
    for i in range(1, model.njoints):
        j = model.joints[i]
        v = x[j.idx_v]
        if j.nq == 1:
            q[j.idx_q] = v
        else:  # continuous: unit complex number
            q[j.idx_q:j.idx_q + 2] = np.cos(v), np.sin(v)
    return q


def pin_state(mech, x: np.ndarray) -> pin.Data:
    """A fresh pin.Data with frames and joint Jacobians at joint values ``x``."""
    data = mech.model.createData()
    q = pin_configuration(mech.model, x)
    pin.forwardKinematics(mech.model, data, q)
    pin.updateFramePlacements(mech.model, data)
    pin.computeJointJacobians(mech.model, data, q)
    return data


def oracle_loop_rows(lp, Ma: pin.SE3, Mb: pin.SE3, L: float) -> np.ndarray:
    """A loop's residual from its two world frames, each type's definition written out."""
    Ra, pa, Rb, pb = Ma.rotation, Ma.translation, Mb.rotation, Mb.translation
    axis = np.asarray(lp.axis, dtype=float)
    perp = np.asarray(lp.perp, dtype=float)  # (3, 2) in the loop frame
    d_local = Ra.T @ (pb - pa)
    point = (pb - pa) / L
    line = perp.T @ d_local / L
    plane = np.array([axis @ d_local / L])
    frame = pin.log3(Ra.T @ Rb)
    along = perp.T @ (Ra.T @ np.cross(Ra @ axis, Rb @ axis))  # axis directions equal
    rows = {"fixed": [point, frame], "revolute": [point, along], "continuous": [point, along],
            "prismatic": [line, frame], "cylindrical": [line, along], "spherical": [point],
            "planar": [plane, along]}
    if lp.type == "universal":
        rows["universal"] = [point, np.array([(Ra @ axis) @ (Rb @ np.asarray(lp.axis2, dtype=float))])]
    return np.concatenate(rows[lp.type])


def oracle_residual(mech, data: pin.Data, x: np.ndarray, L: float) -> np.ndarray:
    """Every loop's rows, then every coupling's ``(x_joint - p(x_leader)) / s``."""
    rows = [oracle_loop_rows(lp, data.oMf[lp.pred_frame], data.oMf[lp.succ_frame], L) for lp in mech.loops]
    for c in mech.couplings:
        p = np.polynomial.polynomial.polyval(x[c.leader_v], np.asarray(c.polynomial, dtype=float))
        r = x[c.joint_v] - p
        if c.joint_continuous:
            r = (r + np.pi) % (2 * np.pi) - np.pi
        rows.append(np.array([r / (L if c.joint_prismatic else 1.0)]))
    return np.concatenate(rows) if rows else np.zeros(0)


def dense_from_compact(Jc: np.ndarray, layout, cols: np.ndarray) -> np.ndarray:
    """(B, m, c) compact Jacobian -> (B, m, nv), by hand."""
    B, m, _ = Jc.shape
    J = np.zeros((B, m, layout.nv + 1))
    rc = np.repeat(cols, layout.constraint_rows, axis=0)
    for i in range(m):
        for k in range(cols.shape[1]):
            J[:, i, rc[i, k]] += Jc[:, i, k]
    return J[:, :, :-1]


# ----------------------------------------------------------------------------- mechanisms
@dataclasses.dataclass
class Case:
    mech: object
    L: float
    x0: np.ndarray
    free: np.ndarray


def shipped(name: str) -> Case:
    loaded = load(robot(name))
    mech = loaded.mechanism
    from cdof.api import assemble
    asm = assemble(loaded, None)
    free = np.ones(mech.model.nv, dtype=bool)
    for n in loaded.spec.actuated:
        if n in mech.movable_joints:
            free[mech.movable_joints.index(n)] = False
    return Case(mech, float(loaded.length_scale_m), joint_values_from_q(mech, asm.q), free)


def with_couplings(name: str, couplings) -> Case:
    loaded = load(robot(name))
    spec = dataclasses.replace(loaded.spec, couplings=tuple(couplings))
    mech = build_mechanism(spec)
    loaded = LoadedMechanism(spec, mech, characteristic_length(mech, mech.neutral()))
    from cdof.api import assemble
    asm = assemble(loaded, None)
    return Case(mech, float(loaded.length_scale_m), joint_values_from_q(mech, asm.q), np.ones(mech.model.nv, bool))


def _frame(rng) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = pin.exp3(rng.standard_normal(3))
    M[:3, 3] = 0.3 * rng.standard_normal(3)
    return M


def _unit(rng) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def random_tree(seed: int, n_links: int = 14) -> Case:
    """A random tree (revolute, prismatic, continuous and fixed joints, bushy levels) with
    loops of several types between random links, closed or not (the kernels do not care)."""
    rng = np.random.default_rng(seed)
    links = ["base"] + [f"l{i}" for i in range(1, n_links)]
    joints = []
    for i in range(1, n_links):
        parent = links[int(rng.integers(0, max(1, (i + 1) // 2)))]  # bushy: several children per link
        kind = ["revolute", "prismatic", "continuous", "revolute", "fixed"][int(rng.integers(0, 5))]
        joints.append(JointSpec(f"j{i}", kind, parent, links[i], _frame(rng), _unit(rng),
                                None if kind in ("continuous", "fixed") else -3.0,
                                None if kind in ("continuous", "fixed") else 3.0))
    types = ["spherical", "revolute", "universal", "prismatic", "fixed", "cylindrical", "planar", "spherical"]
    loops = []
    for k, t in enumerate(types):
        a, b = rng.choice(n_links, size=2, replace=False)
        axis = _unit(rng)
        axis2 = np.cross(axis, _unit(rng)) if t == "universal" else None
        loops.append(LoopSpec(f"loop{k}", t, links[a], links[b], _frame(rng), _frame(rng), axis,
                              None if axis2 is None else axis2 / np.linalg.norm(axis2)))
    spec = MechanismSpec(f"random{seed}", "base", tuple(links), tuple(joints), tuple(loops))
    mech = build_mechanism(spec)
    return Case(mech, 0.5, 0.5 * rng.standard_normal(mech.model.nv), np.ones(mech.model.nv, bool))


CASES = {name: (lambda n=name: shipped(n)) for name in SHIPPED}
CASES["three_upu+prismatic coupling"] = lambda: with_couplings(
    "three_upu", [CouplingSpec("c1", "P2", "P1", (0.001, 0.8, 2.0))])
CASES["planar_3rrr+gear"] = lambda: with_couplings(
    "planar_3rrr", [CouplingSpec("g1", "A2", "A1", (0.01, -1.5, 0.3))])
CASES["random tree 1"] = lambda: random_tree(1)
CASES["random tree 2"] = lambda: random_tree(2, 20)
CASES["random tree 3"] = lambda: random_tree(3, 9)


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request) -> Case:
    return CASES[request.param]()


def _sample(c: Case, B: int, spread: float, seed: int) -> np.ndarray:
    return c.x0 + spread * np.random.default_rng(seed).standard_normal((B, c.mech.model.nv))


# ----------------------------------------------------------------------------- tests
def test_random_trees_reach_the_gathered_levels_and_several_loop_types():
    """The random trees are not all shipped shapes: some level gathers its parents, loop types mix."""
    plans = [tree_layout(random_tree(s, n).mech).plan for s, n in ((1, 14), (2, 20), (3, 9))]
    assert any(isinstance(par, np.ndarray) for p in plans for _, _, par in p.steps)
    assert all(len(p.group_rows) > 3 for p in plans)


def test_forward_matches_pinocchio(case):
    mech = case.mech
    lay = tree_layout(mech)
    xs = _sample(case, 5, 0.3, 0)
    st = forward(lay, xs)
    scale = max(1.0, float(np.abs(st.p).max()))
    for b in range(len(xs)):
        data = pin_state(mech, xs[b])
        for i in range(mech.model.njoints):
            assert np.allclose(st.R[b, i], data.oMi[i].rotation, atol=1e-13)
            assert np.allclose(st.p[b, i], data.oMi[i].translation, atol=1e-13 * scale)
        for k, lp in enumerate(mech.loops):
            assert np.allclose(st.pred_R[b, k], data.oMf[lp.pred_frame].rotation, atol=1e-13)
            assert np.allclose(st.pred_p[b, k], data.oMf[lp.pred_frame].translation, atol=1e-13 * scale)
            assert np.allclose(st.succ_R[b, k], data.oMf[lp.succ_frame].rotation, atol=1e-13)
            assert np.allclose(st.succ_p[b, k], data.oMf[lp.succ_frame].translation, atol=1e-13 * scale)
        for i in range(1, mech.model.njoints):
            k = mech.model.joints[i].idx_v
            J = pin.getJointJacobian(mech.model, data, i, pin.ReferenceFrame.WORLD)  # (v_O ; omega)
            assert np.allclose(st.twists[b, k], np.concatenate([J[3:, k], J[:3, k]]), atol=1e-13 * scale)


def test_residual_matches_the_loop_definitions(case):
    mech = case.mech
    lay = tree_layout(mech)
    xs = _sample(case, 4, 0.2, 1)
    r, _ = closure_residual_and_jacobian(lay, forward(lay, xs), case.L, with_jacobian=False)
    r2, _ = closure_residual_and_jacobian(lay, forward(lay, xs), case.L)
    for b in range(len(xs)):
        want = oracle_residual(mech, pin_state(mech, xs[b]), xs[b], case.L)
        assert np.allclose(r[b], want, atol=1e-12)
        assert np.allclose(r2[b], want, atol=1e-12)


def test_jacobian_matches_finite_differences(case):
    """Full and compact Jacobians against central differences of the residual (step 1e-6)."""
    mech = case.mech
    lay = tree_layout(mech)
    xs = _sample(case, 3, 0.2, 2)
    L = case.L
    _, J = closure_residual_and_jacobian(lay, forward(lay, xs), L)
    cols = loop_columns(lay)
    _, Jc = closure_residual_and_jacobian(lay, forward(lay, xs), L, compact=cols)
    eps = 1e-6
    fd = np.zeros_like(J)
    for k in range(lay.nv):
        dx = np.zeros(lay.nv)
        dx[k] = eps
        rp, _ = closure_residual_and_jacobian(lay, forward(lay, xs + dx), L, with_jacobian=False)
        rm, _ = closure_residual_and_jacobian(lay, forward(lay, xs - dx), L, with_jacobian=False)
        fd[:, :, k] = (rp - rm) / (2 * eps)
    tol = 1e-7 * max(1.0, float(np.abs(fd).max()))
    assert np.abs(J - fd).max() < tol
    assert np.abs(dense_from_compact(Jc, lay, cols) - fd).max() < tol


@pytest.mark.parametrize("name", ["three_upu", "gough_stewart", "delta", "planar_3rrr+gear",
                                  "three_upu+prismatic coupling"])
def test_newton_closes_poses_by_the_oracle(name):
    c = CASES[name]()
    lay = tree_layout(c.mech)
    unit = np.where(lay.prismatic[1:], c.L, 1.0)
    x0 = c.x0 + 0.01 * unit * np.random.default_rng(3).standard_normal((6, lay.nv)) * c.free
    for dense in (False, True):
        x, err = solve_closure(lay, x0, c.free, c.L, dense=dense)
        assert (err < 1e-12).all()
        assert np.array_equal(x[:, ~c.free], x0[:, ~c.free])
        for b in range(len(x)):
            assert np.abs(oracle_residual(c.mech, pin_state(c.mech, x[b]), x[b], c.L)).max() < 1e-11


def test_batches_of_one_and_of_none():
    c = CASES["three_upu"]()
    lay = tree_layout(c.mech)
    st = forward(lay, c.x0)  # one pose, (nv,)
    r, J = closure_residual_and_jacobian(lay, st, c.L)
    assert r.shape == (1, sum(lay.constraint_rows)) and J.shape == (1, r.shape[1], lay.nv)
    st0 = forward(lay, np.zeros((0, lay.nv)))
    r0, J0 = closure_residual_and_jacobian(lay, st0, c.L, compact=loop_columns(lay))
    assert r0.shape == (0, r.shape[1]) and J0.shape[:2] == (0, r.shape[1])
    x, err = solve_closure(lay, np.zeros((0, lay.nv)), c.free, c.L)
    assert x.shape == (0, lay.nv) and err.shape == (0,)
