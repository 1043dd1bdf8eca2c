#!/usr/bin/env python3
"""Benchmark of ``cdof.scan``: workspace scans against a straightforward per-point baseline.

Run by hand from the repository (it puts ``src/`` first on ``sys.path``)::

    python benchmarks/scan.py                 # the full run (a few minutes)
    python benchmarks/scan.py --quick         # a smaller one (a minute or two)
    python benchmarks/scan.py --full          # the issue's sizes for the whole-process figures
    python benchmarks/scan.py --full --rss-1e7   # and the peak RSS of a 1e7-point scan
    python benchmarks/scan.py --points 20000 --baseline-points 1000

What it measures, on one core (the process is pinned to CPU 0 and the BLAS /
OpenMP thread counts are set to 1 before numpy is imported):

1. ``cdof.scan`` on the 3-UPU (robots/three_upu.urdf) and the 6-UPS
   (robots/gough_stewart.urdf), ``--points`` points each (default 20,000), as a
   2-D grid of two sliders (P1 x P2, 100 x 200) and as a 1-D line of one slider
   (P1), +-0.05 m around the nominal pose (every point closes there: checked).
   Only the ``scan`` call is timed (best of ``--repeat``); loading is timed apart.
2. A straightforward per-point implementation written here, independent of
   cdof's batch code: per point a fresh Newton solve of the loop closures from
   the nominal configuration (q = 0) with Pinocchio frame Jacobians, then the
   counts from joint screws (``computeJointJacobians``) with scipy SVD null
   spaces: per chain the twist rank and the terminal constraints (null space of
   ``twists @ PI``), their union rank d, M = 6 - d, the same with the actuated
   joints removed (controlled iff the union has rank 6), F and F_locked from the
   whole loop-closure matrix, CDOF = (F - F_locked) + uncontrolled. It runs on
   ``--baseline-points`` points taken evenly from the same grid; its rate is
   extrapolated, and its answers (M, d, controlled, CDOF, the closed joint
   values to 1e-8) are compared with the scan's. ``cdof.analysis.analyse``
   (``check_generic=False``) is a second reference on ``--reference-points``.
3. An n-leg U-P-U translational family (Tsai's axis arrangement, legs on a
   circle, n = 3..24, three sliders actuated), written to a temporary directory
   as URDFs with inline ``<loop>`` elements (no sidecar): microseconds per
   configuration against n, the ratio to n and a least-squares line.

4. Whole-process figures (``cdof`` run as a subprocess, as a user runs it; skip with
   ``--no-process``): the start-up (user+sys time of ``cdof check robots/three_upu.urdf``,
   best of 5), the 3-UPU and 6-UPS rates of ``cdof scan --out`` on an interior grid of
   three sliders (50^3 = 125,000 points with ``--full``) against the per-point
   baseline's rate measured above, the wide 3-UPU scan of the README (P1, P2 over
   -0.45..0.3) against an interior one of as many points, ``--jobs 2`` against
   ``--jobs 1`` (every core given back to those two; the files must be identical)
   and the peak RSS of a scan written to a file (1e6 points with ``--full``, 1e7 with
   ``--rss-1e7``).

Each scan's time is also split into cdof's batch counting alone (forward
kinematics + edge screws + ``batch_counts`` on the scan's closed configurations)
and the rest (mostly loop closing). The targets (3-UPU >= 10,000 configurations/s,
>= 10x the baseline) are marked PASS / FAIL in the final table; the exit status
is 1 only for correctness problems (a point that does not close, a mismatch).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS"):
    os.environ[_var] = "1"
try:
    ALL_CPUS = set(os.sched_getaffinity(0))  # for the --jobs runs, which get every core back
    os.sched_setaffinity(0, {0})
    PINNED = f"pinned to CPU {sorted(os.sched_getaffinity(0))}"
except (AttributeError, OSError) as exc:  # not Linux, or not allowed
    ALL_CPUS = set()
    PINNED = f"not pinned ({exc.__class__.__name__})"

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "src"))

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg as sla  # noqa: E402
from lxml import etree  # noqa: E402

import cdof  # noqa: E402
from cdof.analysis import analyse, mechanism_graph, screw_scale  # noqa: E402
from cdof.api import assemble, load  # noqa: E402
from cdof.batch_analysis import batch_counts, count_plan  # noqa: E402
from cdof.batch_kinematics import edge_screws, forward, tree_layout  # noqa: E402
from cdof.kinematics import update_kinematics  # noqa: E402
from cdof.scanning import BLOCK_POINTS, scan  # noqa: E402

BASELINE_NAME = "straightforward per-point: fresh LM/Newton per point + scipy SVD null spaces"
RANK_RTOL = 1e-6  # relative singular-value threshold (cdof's default rank_rtol)
NEWTON_TOL = 1e-13  # closure: |position error| / L and |angle error| [rad]
SPAN = 0.05  # +- metres around the nominal slider value
ROBOTS = {"3-UPU": ("robots/three_upu.urdf", "platform", ["P1", "P2", "P3"]),
          "6-UPS": ("robots/gough_stewart.urdf", "platform", [f"P{i}" for i in range(1, 7)])}
FAMILY_N = (3, 4, 6, 8, 12, 16, 24)
PI_SWAP = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


# =============================================================================
# the straightforward per-point implementation (Pinocchio + scipy, no cdof)
# =============================================================================
def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _origin(elem) -> pin.SE3:
    o = elem.find("origin")
    xyz = np.zeros(3) if o is None else np.array([float(v) for v in o.get("xyz", "0 0 0").split()])
    rpy = np.zeros(3) if o is None else np.array([float(v) for v in o.get("rpy", "0 0 0").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


class Straightforward:
    """One configuration at a time: Newton closure + SVD counts.

    The tree comes from Pinocchio's URDF parser (which ignores ``<loop>``); the
    loops (universal and spherical only: what the benchmarked robots use) are
    read here with lxml. Chains: the tree path base -> end-effector, and for each
    loop into the end-effector, the tree path to its other link plus the loop
    joint (the benchmarked robots have no other loops).
    """

    def __init__(self, urdf_path: str | Path, end_effector: str, actuated: list[str]):
        text = Path(urdf_path).read_text()
        self.model = pin.buildModelFromXML(text)
        self.data = self.model.createData()
        m = self.model
        for i in range(1, m.njoints):
            if m.joints[i].nq != 1 or m.joints[i].nv != 1:
                raise NotImplementedError(f"joint {m.names[i]}: only 1-dof joints are handled")
        self.names = [m.names[i] for i in range(1, m.njoints)]  # velocity order = joint order here
        self.idx_v = {m.names[i]: m.joints[i].idx_v for i in range(1, m.njoints)}
        self.prismatic = np.array(["Prismatic" in m.joints[i].shortname() for i in range(1, m.njoints)])
        self.held = np.array([self.idx_v[a] for a in actuated])
        self.free = np.ones(m.nv, dtype=bool)
        self.free[self.held] = False
        root = etree.fromstring(text.encode())
        self.loops = []
        for lp in root.findall("loop"):
            kind = lp.get("type")
            if kind not in ("universal", "spherical"):
                raise NotImplementedError(f"loop {lp.get('name')}: type {kind}")
            pe, se = lp.find("predecessor"), lp.find("successor")
            ax = lp.find("axis")
            ax2 = lp.find("axis2")
            self.loops.append(dict(
                name=lp.get("name"), kind=kind,
                pred=m.getFrameId(pe.get("name")), succ=m.getFrameId(se.get("name")),
                pred_link=pe.get("name"), succ_link=se.get("name"),
                o_pred=_origin(pe), o_succ=_origin(se),
                axis=None if ax is None else np.array([float(v) for v in ax.get("xyz").split()]),
                axis2=None if ax2 is None else np.array([float(v) for v in ax2.get("xyz").split()])))
        self.n_loop_cols = sum(2 if lp["kind"] == "universal" else 3 for lp in self.loops)
        self.n_cols = m.nv + self.n_loop_cols
        loop_cols, c = [], m.nv
        for lp in self.loops:
            k = 2 if lp["kind"] == "universal" else 3
            loop_cols.append(list(range(c, c + k)))
            c += k
        self.loop_cols = loop_cols
        self.ee_frame = m.getFrameId(end_effector)
        # chains (columns of the edge screws: tree velocity indices, then loop columns)
        chains = [self._tree_path(end_effector)]
        for lp, cols in zip(self.loops, loop_cols):
            if lp["succ_link"] == end_effector:
                chains.append(self._tree_path(lp["pred_link"]) + cols)
            elif lp["pred_link"] == end_effector:
                chains.append(self._tree_path(lp["succ_link"]) + cols)
            else:
                raise NotImplementedError(f"loop {lp['name']} does not end on {end_effector}")
        flat = sorted(c for ch in chains for c in ch)
        if flat != list(range(self.n_cols)):
            raise NotImplementedError("the chains do not partition the joints")
        self.chains = [np.array(ch) for ch in chains]
        self.locked = set(int(h) for h in self.held)
        # closure cycles: +path(pred) +loop -path(succ), as signed column lists
        self.cycles = []
        for lp, cols in zip(self.loops, loop_cols):
            sign = np.zeros(self.n_cols)
            sign[self._tree_path(lp["pred_link"])] += 1.0
            sign[self._tree_path(lp["succ_link"])] -= 1.0
            sign[cols] = 1.0
            self.cycles.append(sign)
        self.q0 = pin.neutral(m)
        self.L, self.centre = self._scale(self.q0)
        r, _ = self.residual_jacobian(self.q0)
        if np.abs(r).max(initial=0.0) > 1e-9:
            raise ValueError(f"{urdf_path}: the loops are not closed at q = 0 ({np.abs(r).max():.2e})")

    def _tree_path(self, link: str) -> list[int]:
        j = self.model.frames[self.model.getFrameId(link)].parentJoint
        out = []
        while j > 0:
            out.append(self.model.joints[j].idx_v)
            j = self.model.parents[j]
        return out[::-1]

    def _scale(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """Characteristic length (RMS distance of the joint points from their centroid) and centroid."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pts = [self.data.oMi[i].translation for i in range(1, self.model.njoints)]
        pts += [(self.data.oMf[lp["pred"]] * lp["o_pred"]).translation for lp in self.loops]
        pts = np.array(pts)
        c = pts.mean(axis=0)
        L = float(np.sqrt(((pts - c) ** 2).sum(axis=1).mean()))
        return (L if L > 0 else 1.0), c

    # ------------------------------------------------------------- closure
    def residual_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dimensionless closure residual (positions / L, U-joint perpendicularity) and its Jacobian."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        res, jac = [], []
        for lp in self.loops:
            Mp, Ms = d.oMf[lp["pred"]], d.oMf[lp["succ"]]
            Jp = pin.getFrameJacobian(m, d, lp["pred"], pin.LOCAL_WORLD_ALIGNED)
            Js = pin.getFrameJacobian(m, d, lp["succ"], pin.LOCAL_WORLD_ALIGNED)
            rp, rs = Mp.rotation @ lp["o_pred"].translation, Ms.rotation @ lp["o_succ"].translation
            res.append((Mp.translation + rp - Ms.translation - rs) / self.L)
            jac.append(((Jp[:3] - _skew(rp) @ Jp[3:]) - (Js[:3] - _skew(rs) @ Js[3:])) / self.L)
            if lp["kind"] == "universal":
                a = Mp.rotation @ lp["o_pred"].rotation @ lp["axis"]
                b = Ms.rotation @ lp["o_succ"].rotation @ lp["axis2"]
                res.append(np.array([a @ b]))
                jac.append((np.cross(a, b) @ (Jp[3:] - Js[3:]))[None, :])
        return np.concatenate(res), np.concatenate(jac, axis=0)

    def close(self, held_values: np.ndarray, max_iterations: int = 50) -> tuple[np.ndarray, float, int]:
        """Fresh Newton from the nominal q = 0 with the actuated joints held at ``held_values``."""
        q = self.q0.copy()
        q[self.held] = held_values
        for it in range(max_iterations + 1):
            r, J = self.residual_jacobian(q)
            err = float(np.abs(r).max())
            if err <= NEWTON_TOL or it == max_iterations:
                break
            dq = np.zeros(self.model.nv)
            dq[self.free] = np.linalg.lstsq(J[:, self.free], -r, rcond=None)[0]
            q = pin.integrate(self.model, q, dq)
        return q, err, it

    # ------------------------------------------------------------- counts
    def screws(self, q: np.ndarray) -> np.ndarray:
        """(n_cols, 6) unit scaled screws (omega; v at the centroid / L) of every joint."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        S = np.zeros((self.n_cols, 6))
        S[:m.nv, :3] = d.J[3:].T  # Pinocchio's (v; omega) in the world frame -> (omega; v_O)
        S[:m.nv, 3:] = d.J[:3].T
        for lp, cols in zip(self.loops, self.loop_cols):
            Mp = d.oMf[lp["pred"]] * lp["o_pred"]
            p = Mp.translation
            if lp["kind"] == "universal":
                Ms = d.oMf[lp["succ"]] * lp["o_succ"]
                axes = [Mp.rotation @ lp["axis"], Ms.rotation @ lp["axis2"]]
            else:
                axes = list(np.eye(3))
            for c, w in zip(cols, axes):
                S[c, :3], S[c, 3:] = w, np.cross(p, w)
        S[:, 3:] = (S[:, 3:] + np.cross(S[:, :3], self.centre)) / self.L
        return S / np.linalg.norm(S, axis=1, keepdims=True)

    @staticmethod
    def rank(A: np.ndarray) -> int:
        if A.size == 0:
            return 0
        s = sla.svdvals(A)
        return int(np.count_nonzero(s > RANK_RTOL * s[0])) if s[0] > 1e-300 else 0

    def _union_rank(self, S: np.ndarray, lock: bool) -> int:
        wrenches = []
        for ch in self.chains:
            cols = [c for c in ch if not (lock and c in self.locked)]
            T = S[cols]  # twists (k, 6)
            wrenches.append(sla.null_space(T @ PI_SWAP, rcond=RANK_RTOL))  # (6, 6 - rank)
        return self.rank(np.concatenate(wrenches, axis=1).T)

    def _mobility(self, S: np.ndarray, lock: bool) -> int:
        cols = np.array([c for c in range(self.n_cols) if not (lock and c in self.locked)])
        A = np.concatenate([(S[cols] * sign[cols, None]).T for sign in self.cycles], axis=0)
        return len(cols) - self.rank(A)

    def counts(self, q: np.ndarray) -> dict:
        S = self.screws(q)
        chain_ranks = [self.rank(S[ch]) for ch in self.chains]
        d = self._union_rank(S, lock=False)
        d_locked = self._union_rank(S, lock=True)
        F, F_locked = self._mobility(S, False), self._mobility(S, True)
        unc = 6 - d_locked
        return {"ee_dof": 6 - d, "constraint_rank": d, "controlled": d_locked == 6, "uncontrolled": unc,
                "mobility": F, "cdof": (F - F_locked) + unc, "chain_ranks": chain_ranks}


# =============================================================================
# helpers
# =============================================================================
def machine() -> str:
    cpu = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"CPU {cpu} ({os.cpu_count()} logical CPUs, {PINNED}); Python {platform.python_version()}; "
            f"numpy {np.__version__}; scipy {scipy.__version__}; pinocchio {pin.__version__}; "
            f"BLAS threads 1")


def timed_scan(loaded, vary, repeat: int, **kw):
    best, res, times = math.inf, None, []
    for _ in range(repeat):
        t = time.perf_counter()
        res = scan(loaded, vary, progress=False, **kw)
        times.append(time.perf_counter() - t)
        best = min(best, times[-1])
    return res, best, times


def counts_only_time(loaded, ee: str, X: np.ndarray, repeat: int) -> float:
    """Seconds cdof's batch counting alone (forward kinematics, edge screws, counts;
    no loop closing, no singularity post-processing) takes on the closed joint values
    ``X``, in blocks of BLOCK_POINTS as the scan does: the scan's time minus this is
    about its forward-displacement (loop-closing) time. Mirrors cdof.scan's setup."""
    mech = loaded.mechanism
    update_kinematics(mech, assemble(loaded).q)
    layout = tree_layout(mech)
    locked = [mech.velocity_index(n) for n in loaded.spec.actuated]
    plan = count_plan(mechanism_graph(mech), mech.n_lambda, mech.link_body[ee], locked, screw_scale(mech))
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for i in range(0, len(X), BLOCK_POINTS):
            batch_counts(plan, edge_screws(layout, forward(layout, X[i:i + BLOCK_POINTS])), 1e-6)
        best = min(best, time.perf_counter() - t)
    return best


def grid_vary(names: list[str], nominal: dict[str, float], points: int, kind: str) -> list[str]:
    a, b = names[0], names[1]
    if kind == "line":
        return [f"{a}={nominal[a] - SPAN}:{nominal[a] + SPAN}:{points}"]
    n1 = max(1, int(round(math.sqrt(points / 2))))
    n2 = max(1, points // n1)
    return [f"{a}={nominal[a] - SPAN}:{nominal[a] + SPAN}:{n1}", f"{b}={nominal[b] - SPAN}:{nominal[b] + SPAN}:{n2}"]


def compare(res, bl: Straightforward, actuated: list[str], idx: np.ndarray, loaded, ee: str,
            n_reference: int) -> dict:
    """Run the baseline on the points ``idx`` of a scan result and compare."""
    varied = [ax.joint for ax in res.axes]
    col_of = [res.joints.index(n) for n in bl.names]  # scan columns in the baseline's joint order
    mismatches = []
    max_dx, max_newton_err, newton_its = 0.0, 0.0, []
    qs = []
    t0 = time.perf_counter()
    for i in idx:
        held = np.zeros(len(actuated))  # nominal: q = 0
        for k, a in enumerate(actuated):
            if a in varied:
                held[k] = res.values[i, varied.index(a)]
        q, err, its = bl.close(held)
        c = bl.counts(q)
        qs.append((i, q, c, err, its))
    t_baseline = time.perf_counter() - t0
    for i, q, c, err, its in qs:
        max_newton_err = max(max_newton_err, err)
        newton_its.append(its)
        dx = float(np.abs(res.joint_values[i, col_of] - q).max())
        max_dx = max(max_dx, dx)
        problems = []
        if err > 1e-10:
            problems.append(f"baseline Newton residual {err:.1e}")
        if not res.closed[i]:
            problems.append("scan did not close")
        if dx > 1e-8:
            problems.append(f"joint values differ by {dx:.2e}")
        if bool(c["controlled"]) != bool(res.controlled[i]):
            problems.append(f"controlled: baseline {c['controlled']}, scan {bool(res.controlled[i])}")
        for key in ("ee_dof", "constraint_rank", "cdof"):
            if int(c[key]) != int(getattr(res, key)[i]):
                problems.append(f"{key}: baseline {c[key]}, scan {int(getattr(res, key)[i])}")
        if problems:
            mismatches.append((int(i), problems))
    # second reference: cdof's full per-point analysis on a subset
    mech = loaded.mechanism
    ref_idx = qs[:: max(1, len(qs) // max(1, n_reference))][:n_reference]
    ref_bad = []
    t0 = time.perf_counter()
    for i, q, c, _, _ in ref_idx:
        qc = mech.with_joint_values(mech.neutral(), {n: float(q[bl.idx_v[n]]) for n in bl.names})
        rep = analyse(mech, qc, [ee], loaded.spec.actuated, check_generic=False)
        e0 = rep.end_effectors[0]
        got = (e0.dof, e0.constraint_rank, rep.actuation.controlled, rep.actuation.cdof)
        want = (c["ee_dof"], c["constraint_rank"], c["controlled"], c["cdof"])
        if tuple(map(int, got)) != tuple(map(int, want)):
            ref_bad.append((int(i), got, want))
    t_ref = time.perf_counter() - t0
    return {"n": len(idx), "time": t_baseline, "rate": len(idx) / t_baseline,
            "mismatches": mismatches, "max_dx": max_dx, "max_newton_err": max_newton_err,
            "newton_its": (min(newton_its), float(np.mean(newton_its)), max(newton_its)),
            "ref_n": len(ref_idx), "ref_rate": len(ref_idx) / t_ref if ref_idx else float("nan"),
            "ref_bad": ref_bad,
            "summary": {k: sorted({int(c[k]) for _, _, c, _, _ in qs})
                        for k in ("ee_dof", "constraint_rank", "cdof", "mobility")}}


def counts_summary(res) -> str:
    return (f"M {sorted(set(res.ee_dof.tolist()))}, d {sorted(set(res.constraint_rank.tolist()))}, "
            f"controlled {int(res.controlled.sum())}/{len(res.controlled)}, CDOF {sorted(set(res.cdof.tolist()))}, "
            f"F {sorted(set(res.mobility.tolist()))}, singular {int(res.singular.sum())}")


# =============================================================================
# the n-leg U-P-U family (Tsai's translational arrangement)
# =============================================================================
def upu_family_urdf(n: int) -> tuple[str, list[str]]:
    """URDF text of an n-leg U-P-U translational platform, and its actuated sliders.

    Like robots/generate.py's three_upu (Fig. 8): base points B_i on a circle
    (radius 0.3), platform points M_i = c + 0.12 radial_i, the base-fixed U axis
    u_i tangent to the circle, the leg-carried axis v_i = u_i x d_i; at the
    platform the leg-fixed axis v_i and the platform-fixed axis u_i again, so
    the platform only translates. Leg 1 carries the platform in the tree, legs
    2..n close with a universal ``<loop>``. Three sliders are actuated (legs
    spread around the circle; the others are passive: with every slider held
    the closure would be over-determined). Assembled at q = 0, link frames
    world-aligned (the robots/ convention).
    """
    R_base, R_plat = 0.3, 0.12
    c = np.array([0.025, -0.015, 0.35])
    act_legs = sorted({1, 1 + n // 3, 1 + (2 * n) // 3})
    out = ['<?xml version="1.0"?>', f'<robot name="upu_{n}">', '  <link name="base"/>']
    joints, loops = [], []
    inertial = ('<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/>'
                '<inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>')
    links = {"base": np.zeros(3)}

    def v3(x):
        return " ".join(repr(float(t)) for t in x)

    def joint(name, jtype, parent, child, origin, axis, massless=False):
        links[child] = np.asarray(origin, float)
        out.append(f'  <link name="{child}">{"" if massless else inertial}</link>')
        lim = ('<limit lower="-3.141592653589793" upper="3.141592653589793" effort="10" velocity="5"/>'
               if jtype == "revolute" else '<limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>')
        joints.append(f'  <joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
                      f'<origin xyz="{v3(links[child] - links[parent])}" rpy="0 0 0"/>'
                      f'<axis xyz="{v3(axis / np.linalg.norm(axis))}"/>{lim}</joint>')

    for i in range(1, n + 1):
        th = math.radians(90.0 + 360.0 * (i - 1) / n)
        radial = np.array([math.cos(th), math.sin(th), 0.0])
        u = np.array([-math.sin(th), math.cos(th), 0.0])
        B, M = R_base * radial, c + R_plat * radial
        dvec = (M - B) / np.linalg.norm(M - B)
        v = np.cross(u, dvec)
        v /= np.linalg.norm(v)
        mid = B + 0.5 * (M - B)
        joint(f"U{i}_1", "revolute", "base", f"lower{i}_cross", B, u, massless=True)
        joint(f"U{i}_2", "revolute", f"lower{i}_cross", f"lower{i}", B, v)
        joint(f"P{i}", "prismatic", f"lower{i}", f"upper{i}", mid, dvec)
        if i == 1:
            joint("W1_1", "revolute", "upper1", "upper1_cross", M, v, massless=True)
            joint("W1_2", "revolute", "upper1_cross", "platform", M, u)
        else:
            loops.append((i, M, v, u))
    out += joints
    for i, M, v, u in loops:
        out.append(f'  <loop name="W{i}" type="universal">'
                   f'<predecessor name="upper{i}"><origin xyz="{v3(M - links[f"upper{i}"])}" rpy="0 0 0"/></predecessor>'
                   f'<successor name="platform"><origin xyz="{v3(M - links["platform"])}" rpy="0 0 0"/></successor>'
                   f'<axis xyz="{v3(v)}"/><axis2 xyz="{v3(u)}"/></loop>')
    for i in act_legs:
        out.append(f'  <transmission name="t_P{i}"><type>transmission_interface/SimpleTransmission</type>'
                   f'<joint name="P{i}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
                   f'<actuator name="m_P{i}"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>')
    out.append("</robot>")
    return "\n".join(out) + "\n", [f"P{i}" for i in act_legs]


# =============================================================================
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20000, help="points per scan of the 3-UPU and 6-UPS (20000)")
    ap.add_argument("--baseline-points", type=int, default=1000,
                    help="points of each scan the per-point baseline runs on (1000)")
    ap.add_argument("--reference-points", type=int, default=50,
                    help="of those, points also analysed by cdof.analysis.analyse (50)")
    ap.add_argument("--family-points", type=int, default=5000, help="points per scan of the n-leg family (5000)")
    ap.add_argument("--family-check-points", type=int, default=20,
                    help="points of each family scan checked with the baseline (20)")
    ap.add_argument("--repeat", type=int, default=2, help="timed runs of each scan; the best counts (2)")
    ap.add_argument("--shapes", default="grid,line", help="scan shapes: grid (2 sliders), line (1 slider)")
    ap.add_argument("--quick", action="store_true",
                    help="4000 points, 200 baseline points, 1000 family points, one repeat; small whole-process runs")
    ap.add_argument("--full", action="store_true",
                    help="whole-process figures at the issue's sizes: 125,000-point scans, the 151 x 151 wide scan, "
                         "peak RSS at 1e6 points (several minutes)")
    ap.add_argument("--rss-1e7", action="store_true", help="also the peak RSS of a 1e7-point scan (long)")
    ap.add_argument("--no-process", action="store_true", help="skip the whole-process figures")
    ap.add_argument("--pipeline-only", action="store_true",
                    help="only the scan pipeline's whole-process figures: wide against interior, --jobs 2 against "
                         "--jobs 1, peak RSS (no baseline, no start-up, no rates)")
    args = ap.parse_args(argv)
    if args.pipeline_only:
        os.chdir(REPO)
        print(f"cdof scan benchmark, pipeline figures ({cdof.__file__})")
        print(machine())
        failures: list = []
        fig = process_figures(args, {}, failures)
        print_process_table(fig)
        for f in failures:
            print(f"PROBLEM: {f}")
        return 1 if failures else 0
    if args.quick:
        args.points, args.baseline_points, args.family_points, args.repeat = 4000, 200, 1000, 1
        args.reference_points = min(args.reference_points, 20)
    shapes = [s.strip() for s in args.shapes.split(",") if s.strip()]
    os.chdir(REPO)
    print(f"cdof scan benchmark ({cdof.__file__})")
    print(machine())
    print(f"baseline: {BASELINE_NAME}")
    print()

    # warm-up (imports, first numpy calls), not timed
    scan(load(ROBOTS["3-UPU"][0]), ["P1=-0.01:0.01:64"], progress=False)

    rows, failures = [], []
    for robot, (path, ee, actuated) in ROBOTS.items():
        t = time.perf_counter()
        loaded = load(path)
        t_load = time.perf_counter() - t
        bl = Straightforward(path, ee, actuated)
        nominal = {a: 0.0 for a in actuated}
        for shape in shapes:
            vary = grid_vary(actuated, nominal, args.points, shape)
            t = time.perf_counter()
            res, best, times = timed_scan(loaded, vary, args.repeat)
            P = len(res.closed)
            label = f"{robot} {shape} " + " x ".join(f"{ax.joint}[{ax.n}]" for ax in res.axes)
            print(f"== {label}: {P} points, {' '.join(vary)}")
            print(f"   scan {', '.join(f'{x:.3f}' for x in times)} s (best {best:.3f} s), load {t_load * 1e3:.1f} ms"
                  f" -> {P / best:,.0f} configurations/s ({P / (best + t_load):,.0f}/s with loading)")
            t_counts = counts_only_time(loaded, ee, res.joint_values, args.repeat)
            print(f"   of which batch counting alone {t_counts:.3f} s ({t_counts / P * 1e6:.1f} us/configuration), "
                  f"the rest (loop closing, singularity kinds, bookkeeping) {best - t_counts:.3f} s "
                  f"({(best - t_counts) / P * 1e6:.1f} us/configuration)")
            print(f"   closed {int(res.closed.sum())}/{P}; {counts_summary(res)}")
            if not res.closed.all():
                failures.append(f"{label}: {P - int(res.closed.sum())} points did not close")
            nb = min(args.baseline_points, P)
            idx = np.unique(np.linspace(0, P - 1, nb).round().astype(int))
            cmp = compare(res, bl, actuated, idx, loaded, ee, args.reference_points)
            speedup = (P / best) / cmp["rate"]
            its = cmp["newton_its"]
            print(f"   baseline on {cmp['n']} points: {cmp['time']:.2f} s -> {cmp['rate']:,.0f} configurations/s"
                  f" (extrapolated to {P} points: {P / cmp['rate']:.1f} s); speed-up {speedup:.1f}x")
            print(f"   baseline Newton iterations min/mean/max {its[0]}/{its[1]:.1f}/{its[2]}, residual <= "
                  f"{cmp['max_newton_err']:.1e}; max |joint values scan - baseline| {cmp['max_dx']:.1e}; "
                  f"baseline counts {cmp['summary']}")
            if cmp["mismatches"]:
                print(f"   MISMATCH scan vs baseline at {len(cmp['mismatches'])} points, e.g.:")
                for i, probs in cmp["mismatches"][:5]:
                    print(f"     point {i} {res.values[i].tolist()}: {'; '.join(probs)}")
                failures.append(f"{label}: {len(cmp['mismatches'])} baseline mismatches")
            else:
                print(f"   scan and baseline agree on all {cmp['n']} points (M, d, controlled, CDOF, joint values 1e-8)")
            print(f"   cdof.analysis.analyse on {cmp['ref_n']} of them: {cmp['ref_rate']:,.0f} configurations/s, "
                  + (f"{len(cmp['ref_bad'])} DISAGREE with the baseline, e.g. {cmp['ref_bad'][:3]}"
                     if cmp["ref_bad"] else "agrees with the baseline"))
            if cmp["ref_bad"]:
                failures.append(f"{label}: analyse disagrees with the baseline at {len(cmp['ref_bad'])} points")
            rows.append(dict(label=label, P=P, scan=best, load=t_load, rate=P / best, rate_load=P / (best + t_load),
                             bl_n=cmp["n"], bl_rate=cmp["rate"], speedup=speedup,
                             agree="yes" if not cmp["mismatches"] else f"NO ({len(cmp['mismatches'])})",
                             robot=robot))
            print()

    # ---------------------------------------------------------------- n-leg family
    fam = []
    print(f"== n-leg U-P-U family (Tsai's arrangement, three sliders actuated), {args.family_points} points "
          f"each, 1-D line of P1 +-{SPAN} m")
    with tempfile.TemporaryDirectory(prefix="cdof_bench_") as tmp:
        for n in FAMILY_N:
            text, act = upu_family_urdf(n)
            path = Path(tmp) / f"upu_{n}.urdf"
            path.write_text(text)
            t = time.perf_counter()
            loaded = load(path, actuated=act)
            t_load = time.perf_counter() - t
            vary = [f"P1={-SPAN}:{SPAN}:{args.family_points}"]
            res, best, times = timed_scan(loaded, vary, args.repeat, end_effector="platform", actuated=act)
            P = len(res.closed)
            bl = Straightforward(path, "platform", act)
            k = min(args.family_check_points, P)
            idx = np.unique(np.linspace(0, P - 1, k).round().astype(int)) if k else np.zeros(0, int)
            cmp = compare(res, bl, act, idx, loaded, "platform", 0) if k else None
            us = best / P * 1e6
            us_counts = counts_only_time(loaded, "platform", res.joint_values, args.repeat) / P * 1e6
            ok = res.closed.all() and (cmp is None or not cmp["mismatches"])
            fam.append(dict(n=n, us=us, us_counts=us_counts, P=P, load=t_load, nv=len(res.joints), loops=n - 1, ok=ok,
                            summary=counts_summary(res), bl_rate=cmp["rate"] if cmp else float("nan"),
                            mism=len(cmp["mismatches"]) if cmp else 0))
            print(f"   n = {n:2d}: {len(res.joints):3d} tree joints, {n - 1:2d} loops, actuated {','.join(act)}: "
                  f"scan {best:.3f} s -> {us:7.1f} us/configuration ({P / best:,.0f}/s), us/n {us / n:5.1f} "
                  f"(counting alone {us_counts:.1f} us, the rest {us - us_counts:.1f} us); "
                  f"closed {int(res.closed.sum())}/{P}; {counts_summary(res)}; "
                  + (f"baseline on {cmp['n']} points {cmp['rate']:,.0f}/s, "
                     + ("agrees" if not cmp["mismatches"] else f"MISMATCH {cmp['mismatches'][:2]}") if cmp else ""))
            if not ok:
                failures.append(f"upu_{n}: not all closed or baseline mismatch")
    ns = np.array([f["n"] for f in fam], dtype=float)
    ts = np.array([f["us"] for f in fam])
    slope, intercept = np.polyfit(ns, ts, 1)
    pred = slope * ns + intercept
    r2 = 1.0 - ((ts - pred) ** 2).sum() / max(((ts - ts.mean()) ** 2).sum(), 1e-300)
    b_ll = np.polyfit(np.log(ns), np.log(ts), 1)[0]
    tc = np.array([f["us_counts"] for f in fam])
    tr = ts - tc
    slope_c, icpt_c = np.polyfit(ns, tc, 1)
    b_c = np.polyfit(np.log(ns), np.log(tc), 1)[0]
    b_r = np.polyfit(np.log(ns), np.log(np.maximum(tr, 1e-3)), 1)[0]
    print(f"   least squares: t(n) = {intercept:.1f} us + {slope:.2f} us * n  (R^2 = {r2:.4f}); "
          f"log-log exponent {b_ll:.2f} (1 = linear)")
    print(f"   counting alone: t(n) = {icpt_c:.1f} us + {slope_c:.2f} us * n, log-log exponent {b_c:.2f}; "
          f"the rest (loop closing ...): log-log exponent {b_r:.2f}")
    print()

    process = None if args.no_process else process_figures(args, {r["robot"]: r["bl_rate"] for r in rows}, failures)

    # ---------------------------------------------------------------- table
    print("=" * 118)
    print(f"{'scan':<34} {'points':>7} {'scan s':>7} {'conf/s':>9} {'w/ load':>9} {'baseline/s':>10} "
          f"{'(on pts)':>8} {'speed-up':>8} {'agree':>6}  targets")
    for r in rows:
        tgt = ""
        if r["robot"] == "3-UPU":
            tgt = (f">=10k {'PASS' if r['rate'] >= 10000 else 'FAIL'}, 25k {'yes' if r['rate'] >= 25000 else 'no'}; "
                   f">=10x {'PASS' if r['speedup'] >= 10 else 'FAIL'}")
        else:
            tgt = f">=10x {'PASS' if r['speedup'] >= 10 else 'FAIL'}"
        print(f"{r['label']:<34} {r['P']:>7} {r['scan']:>7.3f} {r['rate']:>9,.0f} {r['rate_load']:>9,.0f} "
              f"{r['bl_rate']:>10,.0f} {r['bl_n']:>8} {r['speedup']:>7.1f}x {r['agree']:>6}  {tgt}")
    print("-" * 118)
    print(f"{'n-leg UPU':<10} {'joints':>6} {'loops':>5} {'us/conf':>8} {'conf/s':>9} {'us/n':>6} {'fit us':>7} "
          f"{'counting':>8} {'rest':>7} {'baseline/s':>10}  ok")
    for f, p in zip(fam, pred):
        print(f"{f['n']:<10} {f['nv']:>6} {f['loops']:>5} {f['us']:>8.1f} {1e6 / f['us']:>9,.0f} "
              f"{f['us'] / f['n']:>6.1f} {p:>7.1f} {f['us_counts']:>8.1f} {f['us'] - f['us_counts']:>7.1f} "
              f"{f['bl_rate']:>10,.0f}  {'yes' if f['ok'] else 'NO'}")
    print(f"fit: t(n) = {intercept:.1f} + {slope:.2f} n us per configuration, R^2 = {r2:.4f}, "
          f"log-log exponent {b_ll:.2f}; counting alone exponent {b_c:.2f}, the rest {b_r:.2f}")
    if process:
        print("-" * 118)
        print_process_table(process)
    print("-" * 118)
    print(machine())
    print(f"baseline: {BASELINE_NAME} (on --baseline-points points taken evenly from each scan, "
          f"rate extrapolated); second reference: cdof.analysis.analyse(check_generic=False)")
    print(f"scan: cdof.scan(LoadedMechanism, vary, progress=False), timed without loading, best of "
          f"{args.repeat}; slider ranges +-{SPAN} m around the nominal (q = 0)")
    if failures:
        print("PROBLEMS:")
        for f in failures:
            print(f"  - {f}")
        return 1
    print("all scans closed everywhere; scan, baseline and analyse agree")
    return 0


# =============================================================================
# whole-process figures: `cdof scan` / `cdof check` as a user runs them
# =============================================================================
def run_process(cmd: list[str], all_cpus: bool = False) -> dict:
    """Run ``cmd`` (its output to a temporary file); wall time, user+sys time and peak RSS of that process.

    The child inherits this process's pinning to CPU 0 unless ``all_cpus``.
    """
    env = {**os.environ, "PYTHONPATH": str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as installed: the modules' bytecode kept (see _compiled)
    pre = (lambda: os.sched_setaffinity(0, ALL_CPUS)) if all_cpus and ALL_CPUS else None
    with tempfile.TemporaryFile() as out:
        t = time.perf_counter()
        p = __import__("subprocess").Popen(cmd, stdout=out, stderr=out, env=env, preexec_fn=pre)
        _, status, ru = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode("utf-8", "replace")
    # ru_maxrss of a child carries the high-water mark of the process it was forked from
    # (this one, big after its in-process scans) across exec: the child's own peak is the
    # VmHWM its wrapper reads from /proc at exit (Linux); ru_maxrss elsewhere. The
    # children of the child (the --jobs workers) are in neither.
    marks = [ln for ln in text.splitlines() if ln.startswith(_HWM_MARK)]
    if marks:
        rss_mb = float(marks[-1].split()[1]) / 1024.0
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(_HWM_MARK))
    else:
        rss_mb = ru.ru_maxrss / (1024.0 if sys.platform != "darwin" else 1024.0 ** 2)
    return {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "rss_mb": rss_mb, "rc": p.returncode, "out": text}


def _checked(r: dict, what: str, failures: list) -> dict:
    """``r`` when its process exited 0, else a failure noted (and its figures are not used)."""
    if r["rc"] != 0:
        failures.append(f"{what} exited {r['rc']}: {r['out'][-300:]}")
        raise RuntimeError(what)
    return r


_HWM_MARK = "CDOF_BENCH_VMHWM_KB"
#: ``python -c`` wrapper: runs ``cdof`` in this interpreter, then prints the process's own
#: peak resident set (VmHWM, reset by exec) on stderr.
_HWM_WRAPPER = (
    "import os, runpy, sys\n"
    "sys.argv = ['cdof'] + sys.argv[1:]\n"
    "def _hwm():\n"
    "    try:\n"
    "        for ln in open('/proc/self/status'):\n"
    "            if ln.startswith('VmHWM:'):\n"
    f"                sys.stderr.write('{_HWM_MARK} ' + ln.split()[1] + '\\n'); sys.stderr.flush()\n"
    "    except OSError:\n"
    "        pass\n"
    "try:\n"
    "    runpy.run_module('cdof', run_name='__main__', alter_sys=True)\n"
    "finally:\n"
    "    _hwm()\n"
)


def _cdof(*args: str) -> list[str]:
    return [sys.executable, "-m", "cdof", *args]


def _with_hwm(cmd: list[str]) -> list[str]:
    """``cmd`` (``python -m cdof ...`` or ``python -c CODE ...``) made to print its own peak RSS."""
    if cmd[1:3] == ["-m", "cdof"]:
        return [cmd[0], "-c", _HWM_WRAPPER, *cmd[3:]]
    code = _HWM_WRAPPER.split("try:\n    runpy")[0] + "try:\n" + "".join(
        "    " + ln + "\n" for ln in cmd[2].splitlines()) + "finally:\n    _hwm()\n"
    return [cmd[0], "-c", code, *cmd[3:]]


def _cube(names: list[str], n: int, span: float = SPAN) -> list[str]:
    return [a for name in names for a in ("--vary", f"{name}={-span}:{span}:{n}")]


def _compiled() -> None:
    """Write the bytecode of src/ (an install keeps it; without it every run recompiles
    the modules it imports, some 50 ms, which a start-up figure must not count)."""
    import compileall

    compileall.compile_dir(str(REPO / "src"), quiet=1)


def process_figures(args, baseline_rates: dict, failures: list) -> dict:
    """The issue's whole-process figures, printed as they come; returns them for the table."""
    _compiled()
    full = args.full and not args.quick
    n_rate = 50 if full else (16 if args.quick else 30)  # 125,000 / 4,096 / 27,000 points
    n_wide = 151 if full else (40 if args.quick else 80)
    n_rss = 100 if full else (30 if args.quick else 60)  # 1e6 / 27,000 / 216,000 points
    fig: dict = {"rates": [], "startup": None, "wide": [], "jobs": None, "rss": []}
    print(f"== whole process (`cdof ...` subprocesses, pinned to CPU 0 unless said; {'--full' if full else 'small'} "
          "sizes)")
    try:
        _process_runs(args, baseline_rates, failures, fig, full, n_rate, n_wide, n_rss)
    except RuntimeError as exc:
        print(f"   stopped: {exc} failed (see PROBLEMS)")
    print()
    return fig


def _process_runs(args, baseline_rates: dict, failures: list, fig: dict, full: bool, n_rate: int, n_wide: int,
                  n_rss: int) -> None:
    with tempfile.TemporaryDirectory(prefix="cdof_proc_") as tmp:
        if not getattr(args, "pipeline_only", False):
            _startup_and_rates(args, baseline_rates, failures, fig, n_rate, tmp)
        _pipeline_runs(args, failures, fig, full, n_rate, n_wide, n_rss, tmp)


def _startup_and_rates(args, baseline_rates: dict, failures: list, fig: dict, n_rate: int, tmp: str) -> None:
    # start-up
    runs = [_checked(run_process(_cdof("check", "robots/three_upu.urdf")), "cdof check", failures)
            for _ in range(6)][1:]  # the first warms the caches
    cpu = min(r["cpu"] for r in runs)
    fig["startup"] = {"cpu": cpu, "wall": min(r["wall"] for r in runs),
                      "bytecode": "written" if not sys.flags.dont_write_bytecode else "not written (PYTHONDONTWRITEBYTECODE)"}
    print(f"   start-up: cdof check robots/three_upu.urdf: {cpu:.3f} s user+sys (best of 5), "
          f"wall {fig['startup']['wall']:.3f} s; bytecode of src/ {fig['startup']['bytecode']}; "
          f"target < 0.2 s {'PASS' if cpu < 0.2 else 'FAIL'}")
    # rates on interior grids of three sliders
    for robot, target in (("3-UPU", 60000), ("6-UPS", 30000)):
        path, _, act = ROBOTS[robot]
        csv = Path(tmp) / f"rate_{robot}.csv"
        r = run_process(_cdof("scan", path, *_cube(act[:3], n_rate), "--out", str(csv)))
        P = n_rate ** 3
        if r["rc"] != 0:
            failures.append(f"cdof scan {robot} exited {r['rc']}: {r['out'][-300:]}")
            continue
        rate = P / r["wall"]
        bl = baseline_rates.get(robot, float("nan"))
        fig["rates"].append(dict(robot=robot, P=P, wall=r["wall"], cpu=r["cpu"], rate=rate, target=target,
                                 baseline=bl))
        print(f"   {robot}: cdof scan of {n_rate}^3 = {P:,} interior points ({' x '.join(act[:3])} +-{SPAN} m) "
              f"with --out: {r['wall']:.2f} s wall, {r['cpu']:.2f} s user+sys -> {rate:,.0f} configurations/s "
              f"({P / r['cpu']:,.0f} per CPU second) "
              f"(target {target:,}: {'PASS' if rate >= target else 'FAIL'}); per-point baseline {bl:,.0f}/s "
              f"in this run -> {rate / bl:.1f}x")


def _pipeline_runs(args, failures: list, fig: dict, full: bool, n_rate: int, n_wide: int, n_rss: int,
                   tmp: str) -> None:
    # wide against interior, the README's 3-UPU scan (40 x 40) and a finer one
    path, _, act = ROBOTS["3-UPU"]
    fig["wide"] = []
    for n_w in sorted({40, n_wide}):
        wide = ["--vary", f"P1=-0.45:0.3:{n_w}", "--vary", f"P2=-0.45:0.3:{n_w}"]
        r_w = _checked(run_process(_cdof("scan", path, *wide, "--out", str(Path(tmp) / f"wide_{n_w}.csv"))),
                       "wide scan", failures)
        r_i = _checked(run_process(_cdof("scan", path, *_cube(act[:2], n_w), "--out",
                                         str(Path(tmp) / f"interior_{n_w}.csv"))), "interior scan", failures)
        P = n_w ** 2
        ratio = r_w["wall"] / r_i["wall"]
        fig["wide"].append(dict(P=P, wide=r_w["wall"], interior=r_i["wall"], ratio=ratio))
        print(f"   3-UPU wide (P1, P2 over -0.45..0.3) against interior (+-{SPAN} m), {n_w} x {n_w} = {P:,} "
              f"points, whole process: {r_w['wall']:.2f} against {r_i['wall']:.2f} s "
              f"({r_w['wall'] / P * 1e6:.0f} against {r_i['wall'] / P * 1e6:.0f} us/point) -> {ratio:.2f}x "
              f"(target <= 1.5: {'PASS' if ratio <= 1.5 else 'FAIL'})")
    # --jobs 2 against --jobs 1 (the same file)
    n_j = 40 if args.quick else n_rate
    grid = ["--vary", f"P1={-SPAN}:{SPAN}:{n_j}"] + _cube(act[1:3], 20 if args.quick else n_j)
    Pj = n_j * (20 if args.quick else n_j) ** 2
    j1, j2, jd = Path(tmp) / "j1.csv", Path(tmp) / "j2.csv", Path(tmp) / "jdefault.csv"
    load_before = os.getloadavg()
    r1 = _checked(run_process(_cdof("scan", path, *grid, "--jobs", "1", "--out", str(j1)), all_cpus=True),
                  "cdof scan --jobs 1", failures)
    r2 = _checked(run_process(_cdof("scan", path, *grid, "--jobs", "2", "--out", str(j2)), all_cpus=True),
                  "cdof scan --jobs 2", failures)
    rd = _checked(run_process(_cdof("scan", path, *grid, "--out", str(jd)), all_cpus=True),
                  "cdof scan (every core, no --jobs)", failures)
    load_after = os.getloadavg()
    same = j1.exists() and j2.exists() and jd.exists() and j1.read_bytes() == j2.read_bytes() == jd.read_bytes()
    if not same:
        failures.append("cdof scan --jobs 1, --jobs 2 and no --jobs wrote different files")
    speed = r1["wall"] / r2["wall"]
    fig["jobs"] = dict(P=Pj, j1=r1["wall"], j2=r2["wall"], jd=rd["wall"], speed=speed, same=same,
                       cores=len(ALL_CPUS) or os.cpu_count(), load=(load_before[0], load_after[0]))
    print(f"   3-UPU {Pj:,} points, --jobs 1 {r1['wall']:.2f} s, --jobs 2 {r2['wall']:.2f} s, no --jobs (every "
          f"core) {rd['wall']:.2f} s -> {speed:.2f}x on {fig['jobs']['cores']} cores (target >= 1.7: "
          f"{'PASS' if speed >= 1.7 else 'FAIL'}); files {'byte-identical' if same else 'DIFFER'}; load average "
          f"{load_before[0]:.2f} before, {load_after[0]:.2f} after (other processes share the machine)")
    # peak RSS of a scan written to a file
    sizes = sorted({max(22, n_rss // 2), n_rss} | ({216} if args.rss_1e7 else set()))
    for n in sizes:
        lib = [sys.executable, "-c", "import sys, cdof; cdof.scan(sys.argv[1], sys.argv[2:-1], out=sys.argv[-1], "
               "progress=False)", path] + [f"{a}={-SPAN}:{SPAN}:{n}" for a in act[:3]]
        for how, cmd in (("cdof scan (blocks, 1 process)", None), ("cdof.scan(out=...) streamed", lib)):
            csv = Path(tmp) / "rss.csv"
            cmd = (cmd + [str(csv)]) if cmd else _cdof("scan", path, *_cube(act[:3], n), "--out", str(csv))
            r = _checked(run_process(_with_hwm(cmd)), how, failures)
            P = n ** 3
            fig["rss"].append(dict(P=P, how=how, rss=r["rss_mb"], wall=r["wall"],
                                   bytes_per_point=r["rss_mb"] * 2 ** 20 / P))
            size = csv.stat().st_size / 2 ** 20 if csv.exists() else float("nan")
            print(f"   peak RSS, {how}, 3-UPU {n}^3 = {P:,} points to --out: {r['rss_mb']:.0f} MB "
                  f"({r['wall']:.1f} s wall, {size:.0f} MB of CSV)"
                  + (f"; target < 300 MB at 1e7: {'PASS' if r['rss_mb'] < 300 else 'FAIL'}" if P >= 10 ** 7 else ""))
            csv.unlink(missing_ok=True)


def print_process_table(fig: dict) -> None:
    """The whole-process figures as table rows."""
    print(f"{'whole process':<48} {'figure':>22}  target")
    s = fig["startup"]
    if s:
        print(f"{'start-up, cdof check three_upu (user+sys)':<48} {s['cpu']:>20.3f} s  < 0.2 s "
              f"{'PASS' if s['cpu'] < 0.2 else 'FAIL'}")
    for r in fig["rates"]:
        label = f"{r['robot']} scan, {r['P']:,} interior points"
        print(f"{label:<48} {r['rate']:>16,.0f} /s    >= {r['target']:,} "
              f"{'PASS' if r['rate'] >= r['target'] else 'FAIL'}; {r['rate'] / r['baseline']:.1f}x the baseline "
              f"({r['baseline']:,.0f}/s)")
    for w in fig["wide"] or []:
        print(f"{'wide / interior cost per point, ' + format(w['P'], ',') + ' pts':<48} {w['ratio']:>20.2f} x  <= 1.5 "
              f"{'PASS' if w['ratio'] <= 1.5 else 'FAIL'}")
    if fig["jobs"]:
        j = fig["jobs"]
        print(f"{'--jobs 2 / --jobs 1, ' + format(j['P'], ',') + ' pts':<48} {j['speed']:>20.2f} x  >= 1.7 "
              f"{'PASS' if j['speed'] >= 1.7 else 'FAIL'}; files {'identical' if j['same'] else 'DIFFER'}; "
              f"load average {j['load'][0]:.1f} -> {j['load'][1]:.1f}")
    for r in fig["rss"]:
        print(f"{'peak RSS, ' + format(r['P'], ',') + ' pts, ' + r['how']:<48} {r['rss']:>19.0f} MB  "
              + ("< 300 MB " + ("PASS" if r["rss"] < 300 else "FAIL") if r["P"] >= 10 ** 7 else
                 f"({r['bytes_per_point']:.0f} bytes/point)"))


if __name__ == "__main__":
    sys.exit(main())
