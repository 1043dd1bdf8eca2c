#!/usr/bin/env python3
"""Whole-process scans of mechanisms that are not in robots/, against the per-point baseline.

Run by hand from the repository::

    python benchmarks/unseen.py            # 3-RPS, 3-PRS, 6-RUS; 20^3 grids; 150 baseline points each
    python benchmarks/unseen.py --n 30 --baseline-points 300

The mechanisms are written here as URDFs with inline ``<loop>`` elements (spherical
loop joints at the platform, one leg carrying the platform in the tree), the kind a
design study generates:

* 3-RPS: base revolutes tangent to a circle, sliders along the legs, spherical joints
  at the platform (2R1T, Hunt's classic);
* 3-PRS: vertical base sliders, revolutes, spherical joints at the platform;
* 6-RUS: six base cranks (the actuators, three varied, three held), universal joints
  at the crank ends, rods, spherical joints at the platform (a 6-DOF platform).

For each, ``cdof scan --out`` runs as a user runs it (a subprocess, start-up and CSV
included), once on one process (``--jobs 1``) and once with the default (every core),
over an n^3 grid of three actuators around the nominal pose; the baseline of
``benchmarks/scan.py`` (a fresh Newton solve from the nominal pose per point with
Pinocchio Jacobians, then scipy SVD null spaces for the counts) runs in this process on
points drawn from the same grid and its answers (M, d, controlled, CDOF, joint values)
are compared with the file's rows. Figures: configurations per second of each, and the
ratio. Exit status 1 only when a point disagrees or does not close.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "src"))

from scan import ALL_CPUS, Straightforward, _compiled  # noqa: E402  (importing scan pins this process to one CPU)

INERTIAL = ('<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.1"/>'
            '<inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>')


class _Writer:
    """A URDF being written: links at world positions, frames world-aligned at q = 0."""

    def __init__(self, name: str):
        self.out = ['<?xml version="1.0"?>', f'<robot name="{name}">', '  <link name="base"/>']
        self.joints: list[str] = []
        self.tail: list[str] = []
        self.at = {"base": np.zeros(3)}

    @staticmethod
    def v3(x) -> str:
        return " ".join(repr(float(t)) for t in x)

    def joint(self, name: str, jtype: str, parent: str, child: str, origin, axis) -> None:
        self.at[child] = np.asarray(origin, float)
        self.out.append(f'  <link name="{child}">{INERTIAL}</link>')
        lim = ('<limit lower="-3.14159" upper="3.14159" effort="10" velocity="5"/>' if jtype == "revolute"
               else '<limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>')
        axis = np.asarray(axis, float)
        self.joints.append(f'  <joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
                           f'<origin xyz="{self.v3(self.at[child] - self.at[parent])}" rpy="0 0 0"/>'
                           f'<axis xyz="{self.v3(axis / np.linalg.norm(axis))}"/>{lim}</joint>')

    def spherical_in_tree(self, name: str, parent: str, child: str, point) -> None:
        self.joint(f"{name}_x", "revolute", parent, f"{name}_a", point, (1, 0, 0))
        self.joint(f"{name}_y", "revolute", f"{name}_a", f"{name}_b", point, (0, 1, 0))
        self.joint(f"{name}_z", "revolute", f"{name}_b", child, point, (0, 0, 1))

    def spherical_loop(self, name: str, pred: str, succ: str, point) -> None:
        self.tail.append(f'  <loop name="{name}" type="spherical">'
                         f'<predecessor name="{pred}"><origin xyz="{self.v3(point - self.at[pred])}" rpy="0 0 0"/>'
                         f'</predecessor><successor name="{succ}"><origin xyz="{self.v3(point - self.at[succ])}" '
                         'rpy="0 0 0"/></successor></loop>')

    def actuate(self, joint: str) -> None:
        self.tail.append(f'  <transmission name="t_{joint}"><type>transmission_interface/SimpleTransmission</type>'
                         f'<joint name="{joint}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
                         f'<actuator name="m_{joint}"><mechanicalReduction>1</mechanicalReduction></actuator>'
                         '</transmission>')

    def text(self) -> str:
        return "\n".join(self.out + self.joints + self.tail + ["</robot>"]) + "\n"


def _circle(radius: float, angle_deg: float, z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    th = math.radians(angle_deg)
    return (np.array([radius * math.cos(th), radius * math.sin(th), z]),
            np.array([-math.sin(th), math.cos(th), 0.0]))


def _three_legs_with_spheres(name: str, base_r: float, base_z: float, plat_r: float, plat_z: float,
                             legs: "list[tuple[str, str, object]]", actuated: str) -> tuple[str, list[str]]:
    """Three legs on a circle, two joints each then a spherical joint at the platform.

    ``legs``: the two joints, (name prefix, type, axis) with axis ``"tangent"`` (to the
    base circle), ``"leg"`` (from the base point to the platform point) or a vector;
    the first at the base point, the second at the base point too (revolute) or half way
    (prismatic along the leg). ``actuated``: the prefix of the actuated joint.
    """
    w = _Writer(name)
    for i in range(1, 4):
        B, u = _circle(base_r, 90 + 120 * (i - 1), base_z)
        M, _ = _circle(plat_r, 90 + 120 * (i - 1), plat_z)
        parent = "base"
        for k, (prefix, jtype, axis) in enumerate(legs):
            a = u if axis == "tangent" else (M - B if axis == "leg" else axis)
            at = 0.5 * (B + M) if jtype == "prismatic" and axis == "leg" else B
            child = f"{prefix.lower()}{i}_{k}"
            w.joint(f"{prefix}{i}", jtype, parent, child, at, a)
            parent = child
        if i == 1:
            w.spherical_in_tree("S1", parent, "platform", M)
        else:
            w.spherical_loop(f"S{i}", parent, "platform", M)
        w.actuate(f"{actuated}{i}")
    return w.text(), [f"{actuated}{i}" for i in range(1, 4)]


def rps_3() -> tuple[str, list[str]]:
    """3-RPS: base revolutes tangent to a circle, sliders along the legs (the actuators)."""
    return _three_legs_with_spheres("rps_3", 0.30, 0.0, 0.15, 0.40,
                                    [("R", "revolute", "tangent"), ("P", "prismatic", "leg")], "P")


def prs_3() -> tuple[str, list[str]]:
    """3-PRS: vertical sliders on a circle (the actuators), revolutes, spherical joints."""
    return _three_legs_with_spheres("prs_3", 0.30, 0.10, 0.12, 0.45,
                                    [("P", "prismatic", (0.0, 0.0, 1.0)), ("R", "revolute", "tangent")], "P")


def rus_6() -> tuple[str, list[str]]:
    """6-RUS: six cranks (actuated revolutes), universal joints, spherical joints."""
    w = _Writer("rus_6")
    for i in range(1, 7):
        pair = (i - 1) // 2
        side = -1 if i % 2 else 1
        A, t = _circle(0.25, 90 + 120 * pair + side * 15)
        M, _ = _circle(0.12, 90 + 120 * pair + side * 45, 0.30)
        C = A + 0.10 * t * side  # crank end
        w.joint(f"A{i}", "revolute", "base", f"crank{i}", A, np.cross(t, (0, 0, 1.0)))
        rod = M - C
        u1 = np.cross(rod, (0, 0, 1.0))
        w.joint(f"U{i}_1", "revolute", f"crank{i}", f"cross{i}", C, u1)
        w.joint(f"U{i}_2", "revolute", f"cross{i}", f"rod{i}", C, np.cross(u1, rod))
        if i == 1:
            w.spherical_in_tree("S1", "rod1", "platform", M)
        else:
            w.spherical_loop(f"S{i}", f"rod{i}", "platform", M)
        w.actuate(f"A{i}")
    return w.text(), [f"A{i}" for i in range(1, 7)]


MECHANISMS = {"3-RPS": (rps_3, 0.03), "3-PRS": (prs_3, 0.03), "6-RUS": (rus_6, 0.05)}


def run_scan(path: Path, varied: list[str], n: int, span: float, out: Path, jobs: str | None) -> dict:
    cmd = [sys.executable, "-m", "cdof", "scan", str(path), "--end-effector", "platform", "--out", str(out),
           "--force"]
    for a in varied:
        cmd += ["--vary", f"{a}={-span}:{span}:{n}"]
    if jobs is not None:
        cmd += ["--jobs", jobs]
    env = {**os.environ, "PYTHONPATH": str(REPO / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as installed: bytecode kept
    # the default run gets every core back (this process is pinned to one by benchmarks/scan.py)
    every_core = (lambda: os.sched_setaffinity(0, ALL_CPUS)) if jobs is None and ALL_CPUS else None
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, preexec_fn=every_core)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    text = p.stdout.read().decode() if p.stdout else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{text}")
    return {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "out": text.strip().splitlines()[0]}


def read_rows(out: Path) -> tuple[list[str], list[list[str]]]:
    with open(out, newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    return rows[0], [r for r in rows[1:] if r[1] == "0"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=20, help="grid points per varied actuator (20: 8,000 points)")
    ap.add_argument("--baseline-points", type=int, default=150)
    args = ap.parse_args(argv)
    failures: list[str] = []
    table = []
    _compiled()  # as installed: the start-up not recompiling
    with tempfile.TemporaryDirectory() as tmp:
        for name, (make, span) in MECHANISMS.items():
            text, actuated = make()
            path = Path(tmp) / f"{name}.urdf"
            path.write_text(text)
            varied = actuated[:3]
            out = Path(tmp) / f"{name}.csv"
            one = run_scan(path, varied, args.n, span, out, "1")
            every = run_scan(path, varied, args.n, span, Path(tmp) / f"{name}_all.csv", None)
            P = args.n ** 3
            header, rows = read_rows(out)
            bl = Straightforward(path, "platform", actuated)
            rng = np.random.default_rng(0)
            pick = rng.choice(P, size=min(args.baseline_points, P), replace=False)
            col = {h: k for k, h in enumerate(header)}
            t = time.process_time()
            answers = []
            for i in pick:
                r = rows[int(i)]
                held = np.array([float(r[col[a]]) if a in varied else 0.0 for a in actuated])
                q, err, _ = bl.close(held)
                answers.append((r, q, err, bl.counts(q)))
            rate_bl = len(pick) / (time.process_time() - t)
            bad = 0
            for r, q, err, c in answers:
                x = np.array([float(r[col[f"x_{j}"]]) for j in bl.names])
                same = (err <= 1e-10 and r[col["closed"]] == "1" and np.abs(x - q).max() <= 1e-8
                        and int(r[col["ee_dof"]]) == c["ee_dof"] and int(r[col["constraint_rank"]]) == c["constraint_rank"]
                        and (r[col["controlled"]] == "1") == bool(c["controlled"]) and int(r[col["cdof"]]) == c["cdof"])
                bad += not same
            if bad:
                failures.append(f"{name}: {bad} of {len(answers)} baseline points disagree")
            if open(out).read() != open(Path(tmp) / f"{name}_all.csv").read():
                failures.append(f"{name}: --jobs 1 and the default wrote different files")
            r1, ra = P / one["cpu"], P / every["wall"]
            print(f"{name}: {one['out']}")
            print(f"  cdof scan --jobs 1: {one['wall']:.2f} s wall, {one['cpu']:.2f} s CPU -> {r1:,.0f} /s of CPU; "
                  f"every core: {every['wall']:.2f} s wall -> {ra:,.0f} /s; baseline {rate_bl:,.0f} /s of CPU "
                  f"({len(answers)} points, {len(answers) - bad} agree)")
            table.append((name, P, r1, ra, rate_bl))
    print()
    print(f"{'mechanism':<8} {'points':>7} {'cdof 1 core':>12} {'every core':>11} {'baseline':>9} "
          f"{'x (1 core)':>10} {'x (all)':>8}")
    for name, P, r1, ra, rb in table:
        print(f"{name:<8} {P:>7,} {r1:>10,.0f}/s {ra:>9,.0f}/s {rb:>7,.0f}/s {r1 / rb:>9.1f}x {ra / rb:>7.1f}x")
    print("(cdof: the whole `cdof scan --out` process, start-up and CSV included; 1 core: per second of its CPU "
          "time; every core: per second of wall time. Baseline: per second of its CPU time.)")
    for f in failures:
        print("FAIL", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
