#!/usr/bin/env python3
"""Newton iterations per grid point of a workspace scan (the predictors' figure of merit).

Run by hand from the repository (it puts ``src/`` first on ``sys.path``)::

    python benchmarks/scan_iterations.py            # 3-UPU and 6-UPS interior grids, the README's wide 3-UPU scan
    python benchmarks/scan_iterations.py --quick    # smaller grids
    python benchmarks/scan_iterations.py --repeat 3 # CPU time: the least of 3 runs

For each scan it counts, by wrapping the closure solver the scanner calls
(``cdof.scanning.solve_closure``) and the batched forward kinematics inside it
(``cdof.batch_kinematics.forward``):

* the solver calls, the points entering them (summed over calls), and the
  point-forward evaluations inside them (one per point per residual evaluation:
  the predictor's, one after each Gauss-Newton step; the analysis's own closing
  of nearby moves is not counted);
* the point-forwards per grid point (the iterations: about 1 + 2 per point when
  every point closes in one step and its check);
* the histogram of the residual at the first evaluation of each solve (the
  predictor's error, log10 of the largest dimensionless closure error);

and, in separate runs without the counting wrappers, the scan's CPU time and the
part of it spent in the scanner's closure solves (``time.process_time``, the least
over ``--repeat`` runs: the machine is shared).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

from cdof import batch_kinematics, scanning  # noqa: E402
from cdof.api import load  # noqa: E402


class Counter:
    """Wraps ``scanning.solve_closure`` and ``batch_kinematics.forward``, counting their work."""

    def __init__(self):
        self.calls = 0
        self.points_in = 0
        self.forwards = 0
        self.first_err: list[np.ndarray] = []
        self._inside = False
        self._solve = scanning.solve_closure
        self._forward = batch_kinematics.forward

    def __enter__(self):
        counter = self

        def forward(layout, x):
            if counter._inside:
                counter.forwards += len(x)
            return counter._forward(layout, x)

        def solve(layout, x0, free, length_scale_m, tol=1e-12, max_iterations=20, dense=False):
            counter.calls += 1
            counter.points_in += len(x0)
            counter._inside = True
            try:
                x, err = counter._solve(layout, x0, free, length_scale_m, tol=tol, max_iterations=max_iterations,
                                        dense=dense)
            finally:
                counter._inside = False
            if max_iterations > 0:  # the predictor's error (not counted as work)
                batch_kinematics.forward = counter._forward
                try:
                    counter.first_err.append(counter._solve(layout, x0, free, length_scale_m, tol=tol,
                                                            max_iterations=0)[1])
                finally:
                    batch_kinematics.forward = forward
            return x, err

        scanning.solve_closure = solve
        batch_kinematics.forward = forward
        return self

    def __exit__(self, *exc):
        scanning.solve_closure = self._solve
        batch_kinematics.forward = self._forward

    def histogram(self) -> str:
        e = np.concatenate(self.first_err) if self.first_err else np.zeros(0)
        edges = [-np.inf, -15, -12, -10, -8, -6, -4, 0, np.inf]
        lg = np.log10(np.maximum(e, 1e-300))
        counts = np.histogram(lg, bins=edges)[0]
        names = ["<1e-15", "1e-15..1e-12", "1e-12..1e-10", "1e-10..1e-8", "1e-8..1e-6", "1e-6..1e-4",
                 "1e-4..1", ">1"]
        return ", ".join(f"{n}: {c}" for n, c in zip(names, counts) if c)


SCANS = {
    "three_upu interior": ("three_upu.urdf", ["P1=-0.05:0.05:{n}", "P2=-0.05:0.05:{n}", "P3=-0.05:0.05:{n}"]),
    "gough_stewart interior": ("gough_stewart.urdf", ["P1=-0.05:0.05:{n}", "P2=-0.05:0.05:{n}",
                                                      "P3=-0.05:0.05:{n}"]),
    "three_upu wide (README)": ("three_upu.urdf", ["P1=-0.45:0.3:{m}", "P2=-0.45:0.3:{m}"]),
    "three_upu interior 2-D": ("three_upu.urdf", ["P1=-0.05:0.05:{m}", "P2=-0.05:0.05:{m}"]),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="grids of 12^3 and 40^2 instead of 30^3 and 151^2")
    ap.add_argument("--repeat", type=int, default=1, help="timed runs per scan (the least CPU time is kept)")
    ap.add_argument("--only", default=None, help="run the scans whose name contains this text")
    args = ap.parse_args(argv)
    n, m = (12, 40) if args.quick else (30, 151)
    for name, (robot, vary) in SCANS.items():
        if args.only and args.only not in name:
            continue
        loaded = load(str(ROOT / "robots" / robot), None, None, None)
        axes = [v.format(n=n, m=m) for v in vary]
        with Counter() as c:
            res = scanning.scan(loaded, axes, progress=False)
        P = len(res.closed)
        cpu, closing = [], []
        for _ in range(args.repeat):
            spent = [0.0]
            solve = scanning.solve_closure

            def timed(*a, **k):
                t = time.process_time()
                try:
                    return solve(*a, **k)
                finally:
                    spent[0] += time.process_time() - t
            scanning.solve_closure = timed
            try:
                t0 = time.process_time()
                scanning.scan(loaded, axes, progress=False)
                cpu.append(time.process_time() - t0)
            finally:
                scanning.solve_closure = solve
            closing.append(spent[0])
        print(f"{name}: {' '.join(axes)}: {P} points, {int(res.closed.sum())} closed")
        print(f"  solver calls {c.calls}, points in {c.points_in}, point-forwards {c.forwards} "
              f"({c.forwards / P:.3f} per grid point)")
        print(f"  CPU {min(cpu):.2f} s ({1e6 * min(cpu) / P:.1f} us/point), of which in the scanner's closure solves "
              f"{min(closing):.2f} s ({1e6 * min(closing) / P:.1f} us/point)")
        print(f"  predictor residuals: {c.histogram()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
