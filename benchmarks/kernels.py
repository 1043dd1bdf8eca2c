#!/usr/bin/env python3
"""Per-pose cost of the batched kinematics kernels, against the previous implementation.

Run from the repository (it puts ``src/`` first on ``sys.path``)::

    python benchmarks/kernels.py                   # B = 150 and 5000, four robots
    python benchmarks/kernels.py --sizes 1 150 --robots three_upu delta

For each robot and batch size ``B`` it prints the microseconds per pose (best of
``--repeat`` rounds of at least 50 ms, one BLAS thread, process time: CPU time of this
single-threaded process, less disturbed than wall time by other work on the machine) of

* ``forward``: :func:`cdof.batch_kinematics.forward`, with the joint twists (which the new
  code makes only when first read: here they are read, as the old code always made them);
* ``res+jac``: :func:`cdof.batch_kinematics.closure_residual_and_jacobian` with the
  compact Jacobian (:func:`cdof.batch_kinematics.loop_columns`), as the Newton solver
  and the tangent spaces call it;
* ``newton``: one iteration of :func:`cdof.batch_kinematics.solve_closure` (every joint
  but the actuated ones free, as a scan solves): the time of ``max_iterations=1``
  less that of ``max_iterations=0``, i.e. one forward pass, residual, Jacobian and step;

for the current code (``new``) and for **the baseline**: the implementation before
issue 12's kernel work, copied below verbatim in the ``BASELINE`` section (``old``).
It then checks that the two agree on random joint values around the assembled pose
of every robot under ``robots/``: body frames, twists, loop frames, residuals and
Jacobians (full and compact) to 1e-13 relative, one Newton iteration's result to
1e-12 (the step solves a linear system; its rounding is the system's condition
number times 1e-16), and exits 1 when they do not.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "src"))

import numpy as np  # noqa: E402

from cdof import batch_kinematics as bk  # noqa: E402
from cdof.api import assemble, load  # noqa: E402
from cdof.joints import cross as _cross  # noqa: E402
from cdof.joints.rotations import jlog3, log3, skew3  # noqa: E402

ROBOTS = ["three_upu", "gough_stewart", "delta", "planar_3rrr"]


# ============================================================================ BASELINE
# The batched kernels as they were before issue 12 (cdof commit 0a5bfc6,
# src/cdof/batch_kinematics.py and src/cdof/joints/{__init__,base}.py): the code
# unchanged, docstrings and comments left out, ``old_`` in front of the names and the
# loop parts looked up by name. They read the same TreeLayout fields as then (still there).

@dataclass
class OldBatchState:
    R: np.ndarray
    p: np.ndarray
    twists: np.ndarray
    pred_R: np.ndarray
    pred_p: np.ndarray
    succ_R: np.ndarray
    succ_p: np.ndarray
    x: np.ndarray | None = None


def old_forward(layout, x):
    x = np.atleast_2d(np.asarray(x, dtype=float))
    B = x.shape[0]
    nj = layout.parent.shape[0]
    R = np.empty((B, nj, 3, 3))
    p = np.empty((B, nj, 3))
    R[:, 0] = np.eye(3)
    p[:, 0] = 0.0
    pri = layout.prismatic[1:].astype(float)
    rev = 1.0 - pri
    ang = x * rev
    sin, one_minus_cos = np.sin(ang)[..., None, None], (1.0 - np.cos(ang))[..., None, None]
    disp = (x * pri)[..., None]
    offsets = np.stack([layout.placement_p, layout.local_axis], axis=-1)
    origin = np.empty((B, layout.nv, 3))
    a_world = np.empty((B, layout.nv, 3))
    for idx in layout.levels:
        k = idx - 1
        Rpar = R[:, layout.parent[idx]]
        R[:, idx] = Rpar @ (layout.placement_R[idx] + sin[:, k] * layout.local_K[idx]
                            + one_minus_cos[:, k] * layout.local_K2[idx])
        oa = Rpar @ offsets[idx]
        origin[:, k] = p[:, layout.parent[idx]] + oa[..., 0]
        a_world[:, k] = oa[..., 1]
        p[:, idx] = origin[:, k] + a_world[:, k] * disp[:, k]
    tw = np.empty((B, layout.nv, 6))
    tw[:, :, :3] = a_world * rev[None, :, None]
    tw[:, :, 3:] = _cross(origin, a_world) * rev[None, :, None] + a_world * pri[None, :, None]
    pb, sb = layout.loop_pred_body, layout.loop_succ_body
    pred_R = R[:, pb] @ layout.loop_pred_R
    pred_p = p[:, pb] + np.einsum("bnij,nj->bni", R[:, pb], layout.loop_pred_p)
    succ_R = R[:, sb] @ layout.loop_succ_R
    succ_p = p[:, sb] + np.einsum("bnij,nj->bni", R[:, sb], layout.loop_succ_p)
    return OldBatchState(R, p, tw, pred_R, pred_p, succ_R, succ_p, x)


def old_frame_jacobians(layout, st, bodies, points, cols=None):
    if cols is None:
        mask = layout.ancestors[bodies].astype(float)
        tw = st.twists[:, None, :, :]
    else:
        anc = np.concatenate([layout.ancestors, np.zeros((layout.ancestors.shape[0], 1), dtype=bool)], axis=1)
        mask = np.take_along_axis(anc[bodies], cols, axis=1).astype(float)
        tw_ext = np.concatenate([st.twists, np.zeros((st.twists.shape[0], 1, 6))], axis=1)
        tw = tw_ext[:, cols]
    w = tw[..., :3] * mask[None, :, :, None]
    v = tw[..., 3:] * mask[None, :, :, None] + _cross(w, points[:, :, None, :])
    return np.concatenate([v, w], axis=-1).transpose(0, 1, 3, 2)


@dataclass(frozen=True)
class OldLoopGroup:
    Ra: np.ndarray
    pa: np.ndarray
    Rb: np.ndarray
    pb: np.ndarray
    Ja: np.ndarray
    Jb: np.ndarray
    axis: np.ndarray
    axis2: np.ndarray
    perp: np.ndarray


def old_point(g, L, jac):
    r = (g.pb - g.pa) / L
    J = (g.Jb[:, :, :3] - g.Ja[:, :, :3]) / L if jac else None
    return r, J


def old_in_loop_frame(g, dirs, L, jac):
    d = g.pb - g.pa
    RaT = np.swapaxes(g.Ra, -1, -2)
    local = np.einsum("bnij,bnj->bni", RaT, d)
    r = np.einsum("nki,bni->bnk", dirs, local) / L
    if not jac:
        return r, None
    wa = g.Ja[:, :, 3:]
    dlocal = RaT @ (g.Jb[:, :, :3] - g.Ja[:, :, :3] + skew3(d) @ wa)
    return r, np.einsum("nki,bnij->bnkj", dirs, dlocal) / L


def old_line(g, L, jac):
    return old_in_loop_frame(g, np.swapaxes(g.perp, -1, -2), L, jac)


def old_plane(g, L, jac):
    return old_in_loop_frame(g, g.axis[:, None, :], L, jac)


def old_frame(g, L, jac):
    Rrel = np.swapaxes(g.Ra, -1, -2) @ g.Rb
    w = log3(Rrel)
    if not jac:
        return w, None
    dw = np.swapaxes(g.Rb, -1, -2) @ (g.Jb[:, :, 3:] - g.Ja[:, :, 3:])
    return w, jlog3(Rrel, w) @ dw


def old_axis(g, L, jac):
    aA = np.einsum("bnij,nj->bni", g.Ra, g.axis)
    aB = np.einsum("bnij,nj->bni", g.Rb, g.axis)
    c = _cross(aA, aB)
    RaT = np.swapaxes(g.Ra, -1, -2)
    U = np.swapaxes(g.perp, -1, -2)
    r = np.einsum("nki,bni->bnk", U, np.einsum("bnij,bnj->bni", RaT, c))
    if not jac:
        return r, None
    wa, wb = g.Ja[:, :, 3:], g.Jb[:, :, 3:]
    SA, SB = skew3(aA), skew3(aB)
    dc = SB @ SA @ wa - SA @ SB @ wb
    return r, np.einsum("nki,bnij->bnkj", U, RaT @ (dc + skew3(c) @ wa))


def old_perpendicular(g, L, jac):
    a1 = np.einsum("bnij,nj->bni", g.Ra, g.axis)
    a2 = np.einsum("bnij,nj->bni", g.Rb, g.axis2)
    r = np.einsum("bni,bni->bn", a1, a2)[..., None]
    if not jac:
        return r, None
    return r, np.einsum("bni,bnij->bnj", _cross(a1, a2), g.Ja[:, :, 3:] - g.Jb[:, :, 3:])[:, :, None, :]


OLD_PARTS = {"point": old_point, "line": old_line, "plane": old_plane, "frame": old_frame, "axis": old_axis,
             "perpendicular": old_perpendicular}


def old_type_closure(t, g, L, with_jacobian=True):
    out = [OLD_PARTS[p.name](g, L, with_jacobian) for p in t.parts]
    r = np.concatenate([o[0] for o in out], axis=2)
    J = np.concatenate([o[1] for o in out], axis=2) if with_jacobian else None
    return r, J


def old_closure_rows(groups, Ra, pa, Rb, pb, Ja, Jb, axis, axis2, perp, length_scale_m, with_jacobian=True):
    nl = len(axis)
    res: list = [None] * nl
    jac: list = [None] * nl
    for t, ids in groups:
        g = OldLoopGroup(Ra[:, ids], pa[:, ids], Rb[:, ids], pb[:, ids],
                         Ja[:, ids] if with_jacobian else None, Jb[:, ids] if with_jacobian else None,
                         axis[ids], axis2[ids], perp[ids])
        r, J = old_type_closure(t, g, length_scale_m, with_jacobian)
        for k, li in enumerate(ids):
            res[li] = r[:, k]
            if with_jacobian:
                jac[li] = J[:, k]
    B = Ra.shape[0]
    if nl == 0:
        return np.zeros((B, 0)), (np.zeros((B, 0, 0)) if with_jacobian else None)
    return np.concatenate(res, axis=1), (np.concatenate(jac, axis=1) if with_jacobian else None)


def old_coupling_rows(layout, x, length_scale_m, with_jacobian, compact):
    from cdof import joints
    cj, cl = layout.coupling_joint, layout.coupling_leader
    scale = np.where(layout.coupling_prismatic, length_scale_m, 1.0)
    r, dj, dl = joints.COUPLING.residual_and_slopes(x[:, cj], x[:, cl], layout.coupling_table,
                                                     layout.coupling_wrap, scale)
    if not with_jacobian:
        return r, None
    B, nc = r.shape
    if compact is None:
        J = np.zeros((B, nc, layout.nv))
        rows = np.arange(nc)
        J[:, rows, cj] += dj
        J[:, rows, cl] += dl
        return r, J
    cols = compact[len(layout.loop_types):]
    J = np.zeros((B, nc, cols.shape[1]))
    rows = np.arange(nc)
    J[:, rows, np.argmax(cols == cj[:, None], axis=1)] += dj
    J[:, rows, np.argmax(cols == cl[:, None], axis=1)] += dl
    return r, J


def old_closure_residual_and_jacobian(layout, st, length_scale_m, with_jacobian=True, compact=None):
    L = length_scale_m
    B = st.p.shape[0]
    nl = len(layout.loop_types)
    Ja = Jb = None
    if with_jacobian and nl:
        lc = None if compact is None else compact[:nl]
        Ja = old_frame_jacobians(layout, st, layout.loop_pred_body, st.pred_p, lc)
        Jb = old_frame_jacobians(layout, st, layout.loop_succ_body, st.succ_p, lc)
    r, J = old_closure_rows(layout.loop_groups, st.pred_R, st.pred_p, st.succ_R, st.succ_p, Ja, Jb,
                            layout.loop_axis, layout.loop_axis2, layout.loop_perp, L, with_jacobian)
    if nl == 0 and with_jacobian:
        J = np.zeros((B, 0, layout.nv if compact is None else compact.shape[1]))
    if len(layout.coupling_joint):
        rc, Jc = old_coupling_rows(layout, st.x, L, with_jacobian, compact)
        r = np.concatenate([r, rc], axis=1)
        if with_jacobian:
            J = np.concatenate([J, Jc], axis=1)
    return r, (J if with_jacobian else None)


def old_batch_subset(st, rows):
    return OldBatchState(st.R[rows], st.p[rows], st.twists[rows], st.pred_R[rows], st.pred_p[rows],
                         st.succ_R[rows], st.succ_p[rows], None if st.x is None else st.x[rows])


class OldArrowSolver:
    def __init__(self, shared, groups, n):
        self.shared, self.groups, self.n = shared, groups, n

    def solve(self, Jc, r, damping=1e-12):
        B = Jc.shape[0]
        nS = len(self.shared)
        HSS = np.zeros((B, nS, nS))
        gS = np.zeros((B, nS))
        scale = np.abs(Jc).max(axis=(1, 2))[:, None, None] ** 2
        parts = []
        for rows, posS, posP, privfree in self.groups:
            JS = Jc[:, rows[:, :, None], posS[:, None, :]]
            JP = Jc[:, rows[:, :, None], posP[:, None, :]]
            rk = r[:, rows]
            HSS = HSS + np.einsum("bgmi,bgmj->bij", JS, JS)
            gS = gS + np.einsum("bgmi,bgm->bi", JS, rk)
            p = posP.shape[1]
            if p == 0:
                continue
            Hkk = np.einsum("bgmi,bgmj->bgij", JP, JP) + (damping * scale[:, :, :, None] + 1e-14) * np.eye(p)
            HkS = np.einsum("bgmi,bgmj->bgij", JP, JS)
            gk = np.einsum("bgmi,bgm->bgi", JP, rk)
            K = np.linalg.solve(Hkk, np.concatenate([HkS, gk[..., None]], axis=-1))
            KH, Kg = K[..., :-1], K[..., -1]
            HSS = HSS - np.einsum("bgik,bgij->bkj", HkS, KH)
            gS = gS - np.einsum("bgik,bgi->bk", HkS, Kg)
            parts.append((privfree, KH, Kg))
        HSS = HSS + (damping * scale + 1e-14) * np.eye(nS)
        dS = np.linalg.solve(HSS, gS[:, :, None])[:, :, 0] if nS else np.zeros((B, 0))
        step = np.zeros((B, self.n))
        step[:, self.shared] = dS
        for privfree, KH, Kg in parts:
            step[:, privfree] = Kg - np.einsum("bgij,bj->bgi", KH, dS)
        return step


def old_loop_columns(layout):
    # the same columns as now (the old code rebuilt them at each solve_closure call, some
    # tens of microseconds a call, which this baseline leaves out)
    return bk.loop_columns(layout)


def old_row_columns(layout, cols):
    nl = len(layout.constraint_rows)
    if not nl:
        return np.zeros((0, cols.shape[1]), dtype=int)
    return np.concatenate([np.repeat(cols[li:li + 1], m, axis=0) for li, m in enumerate(layout.constraint_rows)])


def old_arrow_structure(layout, free, cols):
    # the loops' split into shared and private columns is unchanged: only its grouping
    # (and the solver) is the old one
    if len(layout.constraint_rows) < 3:
        return None
    shared, loops = bk.arrow_partition(layout, free, cols)
    groups: dict = {}
    for rows, posS, posP, priv in loops:
        groups.setdefault((len(rows), len(priv)), []).append((rows, posS, posP, priv))
    out = []
    for v in groups.values():
        G = len(v)
        out.append((np.array([g[0] for g in v]), np.array([g[1] for g in v], dtype=int).reshape(G, len(shared)),
                    np.array([g[2] for g in v], dtype=int).reshape(G, -1),
                    np.array([g[3] for g in v], dtype=int).reshape(G, -1)))
    return OldArrowSolver(shared, out, int(free.sum()))


def old_solve_closure(layout, x0, free, length_scale_m, tol=1e-12, max_iterations=20, dense=False):
    x = np.array(x0, dtype=float, copy=True)
    B = x.shape[0]
    prism = layout.prismatic[1:]
    col_scale = np.where(prism, length_scale_m, 1.0)[free]
    limit = np.where(prism[free], length_scale_m, 1.0)
    eye = np.eye(int(free.sum()))
    cols = old_loop_columns(layout)
    structure = None if dense else old_arrow_structure(layout, free, cols)
    row_cols = old_row_columns(layout, cols)
    scale_ext = np.concatenate([np.where(prism, length_scale_m, 1.0) * free, [0.0]])
    err = np.full(B, np.inf)
    active = np.arange(B)
    for it in range(max_iterations + 1):
        st = old_forward(layout, x[active])
        r, _ = old_closure_residual_and_jacobian(layout, st, length_scale_m, with_jacobian=False)
        if r.shape[1] == 0:
            return x, np.zeros(B)
        e = np.abs(r).max(axis=1)
        err[active] = e
        todo = e > tol
        if not todo.any() or it == max_iterations:
            break
        active = active[todo]
        r, Jc = old_closure_residual_and_jacobian(layout, old_batch_subset(st, todo), length_scale_m, compact=cols)
        Jc = Jc * scale_ext[row_cols]
        if structure is not None:
            Jc = np.concatenate([Jc, np.zeros(Jc.shape[:2] + (1,))], axis=2)
            step = -structure.solve(Jc, r) * col_scale
        else:
            J = np.zeros((Jc.shape[0], Jc.shape[1], layout.nv + 1))
            np.put_along_axis(J, np.broadcast_to(row_cols, Jc.shape), Jc, axis=2)
            Jf = J[:, :, :-1][:, :, free]
            g = np.einsum("bmi,bm->bi", Jf, r)
            H = np.einsum("bmi,bmj->bij", Jf, Jf)
            damp = 1e-10 * np.trace(H, axis1=1, axis2=2)[:, None, None] + 1e-14
            step = -np.linalg.solve(H + damp * eye, g[:, :, None])[:, :, 0] * col_scale
        big = np.abs(step / limit).max(axis=1)
        factor = np.minimum(1.0, 0.3 / np.maximum(big, 1e-300))
        xa = x[active]
        xa[:, free] += step * factor[:, None]
        x[active] = xa
    return x, err

# ======================================================================== END BASELINE


@dataclass
class Case:
    """One robot: its layout, length scale, assembled joint values and the scan's free joints."""

    name: str
    layout: bk.TreeLayout
    L: float
    x0: np.ndarray
    free: np.ndarray


def case(name: str) -> Case:
    loaded = load(REPO / "robots" / f"{name}.urdf")
    mech = loaded.mechanism
    asm = assemble(loaded, None)
    lay = bk.tree_layout(mech)
    free = np.ones(lay.nv, dtype=bool)
    for n in loaded.spec.actuated:
        free[mech.movable_joints.index(n)] = False
    return Case(name, lay, float(loaded.length_scale_m), bk.joint_values_from_q(mech, asm.q), free)


def poses(c: Case, B: int, spread: float, seed: int = 0) -> np.ndarray:
    """(B, nv) joint values: the assembled pose plus Gaussian noise of ``spread`` [rad or L]."""
    unit = np.where(c.layout.prismatic[1:], c.L, 1.0)
    return c.x0 + spread * unit * np.random.default_rng(seed).standard_normal((B, c.layout.nv))


def best_us_per_pose(f, B: int, repeat: int) -> float:
    """Best process time of ``f()`` over ``repeat`` rounds (each round long enough to time), per pose [us]."""
    f()
    t0 = time.process_time()
    f()
    n = max(1, int(0.05 / max(time.process_time() - t0, 1e-6)))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(n):
            f()
        best = min(best, (time.process_time() - t0) / n)
    return best / B * 1e6


def timings(c: Case, B: int, repeat: int) -> dict[str, tuple[float, float]]:
    """{kernel: (old, new) us per pose} at batch size ``B``."""
    lay, L = c.layout, c.L
    X = poses(c, B, 0.01)
    Xs = np.where(c.free, X, c.x0)  # the actuated joints held at the nominal pose, the rest perturbed
    cols_old, cols_new = old_loop_columns(lay), bk.loop_columns(lay)
    st_old, st_new = old_forward(lay, X), bk.forward(lay, X)
    out = {}
    out["forward"] = (best_us_per_pose(lambda: old_forward(lay, X), B, repeat),
                      best_us_per_pose(lambda: bk.forward(lay, X).twist_rows, B, repeat))  # twists too
    out["res+jac"] = (best_us_per_pose(lambda: old_closure_residual_and_jacobian(lay, st_old, L, compact=cols_old),
                                       B, repeat),
                      best_us_per_pose(lambda: bk.closure_residual_and_jacobian(lay, st_new, L, compact=cols_new),
                                       B, repeat))
    newton = []
    for solve in (old_solve_closure, bk.solve_closure):
        one = best_us_per_pose(lambda: solve(lay, Xs, c.free, L, tol=0.0, max_iterations=1), B, repeat)
        zero = best_us_per_pose(lambda: solve(lay, Xs, c.free, L, tol=0.0, max_iterations=0), B, repeat)
        newton.append(one - zero)
    out["newton"] = (newton[0], newton[1])
    return out


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference relative to the largest magnitude (0 for empty arrays)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return float("inf")
    if a.size == 0:
        return 0.0
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def agreement(c: Case, B: int = 64) -> dict[str, float]:
    """Relative differences new against old, at random joint values around the assembled pose."""
    lay, L = c.layout, c.L
    out: dict[str, float] = {}
    for spread in (0.01, 0.5):
        X = poses(c, B, spread, seed=1)
        so, sn = old_forward(lay, X), bk.forward(lay, X)
        for key in ("R", "p", "twists", "pred_R", "pred_p", "succ_R", "succ_p"):
            out[key] = max(out.get(key, 0.0), _rel(getattr(sn, key), getattr(so, key)))
        for label, compact in (("full", None), ("compact", True)):
            co = None if compact is None else old_loop_columns(lay)
            cn = None if compact is None else bk.loop_columns(lay)
            ro, Jo = old_closure_residual_and_jacobian(lay, so, L, compact=co)
            rn, Jn = bk.closure_residual_and_jacobian(lay, sn, L, compact=cn)
            out["residual"] = max(out.get("residual", 0.0), _rel(rn, ro))
            out[f"jacobian {label}"] = max(out.get(f"jacobian {label}", 0.0), _rel(Jn, Jo))
        ro, _ = old_closure_residual_and_jacobian(lay, so, L, with_jacobian=False)
        rn, _ = bk.closure_residual_and_jacobian(lay, sn, L, with_jacobian=False)
        out["residual"] = max(out["residual"], _rel(rn, ro))
    Xs = np.where(c.free, poses(c, B, 0.01, seed=2), c.x0)
    _, J = bk.closure_residual_and_jacobian(lay, bk.forward(lay, Xs), L)
    for dense in (False, True):
        xo, eo = old_solve_closure(lay, Xs, c.free, L, tol=0.0, max_iterations=1, dense=dense)
        xn, en = bk.solve_closure(lay, Xs, c.free, L, tol=0.0, max_iterations=1, dense=dense)
        # the steps as the constraints see them, J dx: directions J does not see (an S-P-S leg's
        # spin) get rounding divided by the damping, in the old code as in the new
        seen_diff = np.einsum("bmi,bi->bm", J, xn - xo)
        seen_step = np.einsum("bmi,bi->bm", J, xo - Xs)
        out["newton step"] = max(out.get("newton step", 0.0),
                                 float(np.abs(seen_diff).max(initial=0.0) / max(np.abs(seen_step).max(initial=0.0),
                                                                                1e-300)))
        # the closure error left, against the old code's own sensitivity: the same old step from
        # joint values moved by rounding, 1e-15 (a leg's free spin makes it large on gough_stewart_sps)
        Xu = Xs + 1e-15 * np.random.default_rng(3).standard_normal(Xs.shape) * c.free
        _, eu = old_solve_closure(lay, Xu, c.free, L, tol=0.0, max_iterations=1, dense=dense)
        bound = max(10.0 * _rel(eu, eo), 1e-9)
        out["error after a step"] = max(out.get("error after a step", 0.0), _rel(en, eo) / bound * 1e-9)
    return out


#: Agreement limits (relative): the kernels to rounding; one Newton step (J times the step) to
#: its linear solve's rounding, and the closure error it leaves to 1e-9 or, where larger, ten
#: times the old code's own change when the joint values move by 1e-15 (reported scaled to 1e-9).
LIMITS = {"newton step": 1e-11, "error after a step": 1e-9}
DEFAULT_LIMIT = 1e-13


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=ROBOTS)
    ap.add_argument("--sizes", nargs="+", type=int, default=[150, 5000])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    print("us per pose, best of %d; old = the baseline (before issue 12), new = src/cdof" % args.repeat)
    print(f"{'robot':<15}{'B':>6}  {'kernel':<9}{'old':>9}{'new':>9}{'speed-up':>10}")
    for name in args.robots:
        c = case(name)
        for B in args.sizes:
            for kernel, (o, n) in timings(c, B, args.repeat).items():
                print(f"{name:<15}{B:>6}  {kernel:<9}{o:>9.2f}{n:>9.2f}{o / n:>9.1f}x")
    print("\nagreement, new against old (largest relative difference over every shipped robot):")
    worst: dict[str, tuple[float, str]] = {}
    for path in sorted((REPO / "robots").glob("*.urdf")):
        try:
            c = case(path.stem)
        except Exception as err:  # noqa: BLE001  (a robot the batched engine does not take)
            print(f"  {path.stem}: skipped ({err})")
            continue
        for key, v in agreement(c).items():
            if v >= worst.get(key, (-1.0, ""))[0]:
                worst[key] = (v, path.stem)
    ok = True
    for key, (v, where) in worst.items():
        limit = LIMITS.get(key, DEFAULT_LIMIT)
        ok &= v <= limit
        print(f"  {key:<18}{v:10.2e}  (limit {limit:.0e}, worst on {where}){'' if v <= limit else '  FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
