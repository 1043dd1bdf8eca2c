"""The engine's fast paths against the slower reference paths, on every shipped robot.

1. The regular-pose certificate against sampling nearby poses everywhere.

Where every spectrum has the largest rank its matrix can have (at this pose's
neighbourhood, or at any joint values) and the closure Jacobian has the largest rank
it has at any joint values, :meth:`cdof.pose_engine.PoseEngine.regular` skips the
nearby poses. Over every shipped robot, at the nominal pose and along a line of each
actuated joint, the engine with the certificate and the engine that samples nearby
poses everywhere (``certify=False``) must give the same counts, kinds, finite
mobility and pattern, and distances equal to 1e-9 relative; and the certificate must
actually apply somewhere (independent or structurally redundant equations) and not
everywhere.

2. The nearby moves projected loop by loop (the arrow normal equations of
:mod:`cdof.tangent_spaces`, used for big mechanisms) against the SVD projection: the
same directions to the accuracy the damping allows, and the same counts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdof.api import load
from cdof.pose_engine import PoseEngine
from cdof.scanning import scan
from cdof.tangent_spaces import TangentSpaces
from cdof.tolerances import Tolerances

ROBOTS = sorted((Path(__file__).resolve().parents[1] / "robots").glob("*.urdf"))
CERTIFIED: dict[str, bool] = {}


def _compare(a, b) -> None:
    for name in ("mobility", "finite_mobility", "uncontrolled", "controlled", "cdof", "singular", "within_limits"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.kinds == b.kinds and a.suggested == b.suggested
    for ea, eb in zip(a.end_effectors, b.end_effectors):
        assert np.array_equal(ea.counts.ee_dof, eb.counts.ee_dof)
        assert np.array_equal(ea.counts.constraint_rank, eb.counts.constraint_rank)
        assert ea.motion_pattern == eb.motion_pattern
        for key in ea.generic_ranks:
            assert np.array_equal(ea.generic_ranks[key], eb.generic_ranks[key]), key
    np.testing.assert_allclose(a.distance, b.distance, rtol=1e-9, atol=0)


def _poses(path: Path):
    loaded = load(path, None, None, None)
    X = []
    for a in loaded.spec.actuated or loaded.mechanism.movable_joints[:1]:
        res = scan(loaded, [f"{a}=-0.08:0.08:7"], progress=False)
        X.append(res.joint_values[res.closed])
    return loaded, np.concatenate(X)


@pytest.mark.parametrize("path", ROBOTS, ids=[p.stem for p in ROBOTS])
def test_certified_poses_equal_the_sampled_reference(path):
    loaded, X = _poses(path)
    mech, spec = loaded.mechanism, loaded.spec
    ees = list(spec.end_effectors) or [next(n for n, b in mech.link_body.items() if b != 0)]
    fast = PoseEngine(mech, ees, spec.actuated, Tolerances())
    slow = PoseEngine(mech, ees, spec.actuated, Tolerances(), certify=False)
    _compare(fast.evaluate(X), slow.evaluate(X))
    CERTIFIED[path.stem] = bool(fast.regular(fast.raw_counts(X)[0]).any())


def test_the_certificate_applies_where_ranks_are_structural_only():
    """Independent equations (3-UPU, 6-UPS) and structural redundancy (a planar linkage:
    its axes stay parallel at any joint values) are certified; redundancy that holds only
    where the loops close (Bennett, the Delta's parallelograms closed by loop joints, the
    4-PUU's universal loop joints) is not: the nearby poses decide there."""
    if len(CERTIFIED) < len(ROBOTS):
        pytest.skip("needs the per-robot runs above")
    for name in ("three_upu", "gough_stewart", "planar_four_bar", "planar_3rrr"):
        assert CERTIFIED[name], name
    for name in ("delta", "bennett", "four_puu_generic", "sarrus"):
        assert not CERTIFIED[name], name


@pytest.mark.parametrize("path", ROBOTS, ids=[p.stem for p in ROBOTS])
def test_loop_by_loop_projection_equals_the_svd(path):
    loaded, X = _poses(path)
    mech, spec = loaded.mechanism, loaded.spec
    ees = list(spec.end_effectors) or [next(n for n, b in mech.link_body.items() if b != 0)]
    svd = PoseEngine(mech, ees, spec.actuated, Tolerances(), certify=False, tangent_method="svd")
    arrow = PoseEngine(mech, ees, spec.actuated, Tolerances(), certify=False, tangent_method="arrow")
    _compare(arrow.evaluate(X), svd.evaluate(X))
    st = svd.state(X)
    ts, ta = TangentSpaces(svd, X, st, "svd"), TangentSpaces(arrow, X, st, "arrow")
    if ta.structure is None:
        return  # fewer than three constraints: the SVD either way
    # the damping eps = (rtol max|J|)^2 keeps a part eps / (sigma^2 + eps) of a direction of
    # singular value sigma (bounded by the smallest singular value above the threshold), and
    # normal equations of condition 1 / rtol^2 lose about machine epsilon / rtol^2
    J = ts.dense()
    sv = np.linalg.svd(J, compute_uv=False)
    rtol = Tolerances().rank_rtol
    weakest = np.array([s[s > rtol * s[0]].min() for s in sv])
    bound = 10 * (rtol * np.abs(J).max(axis=(1, 2)) / weakest) ** 2 + 100 * np.finfo(float).eps / rtol ** 2
    # a singular value near the threshold is kept by one and partly removed by the other
    # (a hard and a soft threshold), and near-null ones make the loop blocks ill-conditioned:
    # compare the regular poses, every singular value either rounding-level or well above it
    clear = np.array([not np.any((s > 1e-12 * s[0]) & (s < 100 * rtol * s[0])) for s in sv])
    assert clear.mean() > 0.5
    for w in range(2):
        r = svd._rng_coef[w]
        t1, ok1 = ts.directions(r)
        t2, ok2 = ta.directions(r)
        assert np.array_equal(ok1[clear], ok2[clear])
        err = np.abs(t1 - t2).max(axis=1)
        use = ok1 & clear
        assert (err[use] <= bound[use]).all(), (err[use].max(), bound[use].min())


@pytest.mark.parametrize("name", ["delta", "three_upu", "bennett"])
def test_a_batch_cut_into_pieces_gives_the_same_numbers(name, monkeypatch):
    """A batch larger than EVALUATE_CHUNK is evaluated piece by piece (bounded memory):
    every field of the result equals the whole batch evaluated at once (floats to
    rounding: the small LAPACK and BLAS kernels may round differently with the memory
    layout of a batch, so every pose's counts are exact, its reals equal to 1e-12 and its
    re-closed nearby poses to the closure tolerance)."""
    import dataclasses

    import cdof.pose_engine as pe

    path = next(p for p in ROBOTS if p.stem == name)
    loaded, X = _poses(path)
    mech, spec = loaded.mechanism, loaded.spec
    ees = list(spec.end_effectors) or [next(n for n, b in mech.link_body.items() if b != 0)]
    whole = PoseEngine(mech, ees, spec.actuated, Tolerances()).evaluate(X)
    monkeypatch.setattr(pe, "EVALUATE_CHUNK", 3)
    cut = PoseEngine(mech, ees, spec.actuated, Tolerances()).evaluate(X)
    assert len(X) > 2 * pe.EVALUATE_CHUNK

    def same(a, b, where):
        if isinstance(a, np.ndarray) and a.dtype.kind == "f":
            # a nearby move is re-closed to the closure tolerance: a last-bit difference
            # can take one Newton step more or fewer
            near = where.startswith("batch.nearby_x")
            # relative singular values come from Gram matrices: a zero one is rounding, near
            # sqrt(machine epsilon), whatever the batch
            gram = ".spectra[" in where
            np.testing.assert_allclose(a, b, rtol=1e-9 if near else 1e-12,
                                       atol=1e-11 if near else (1e-7 if gram else 1e-15), err_msg=where)
        elif isinstance(a, np.ndarray):
            assert np.array_equal(a, b), where
        elif dataclasses.is_dataclass(a):
            for f in dataclasses.fields(a):
                same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
        elif isinstance(a, dict):
            assert a.keys() == b.keys(), where
            for k in a:
                same(a[k], b[k], f"{where}[{k}]")
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (u, v) in enumerate(zip(a, b)):
                same(u, v, f"{where}[{i}]")
        else:
            assert a == b, where

    same(whole, cut, "batch")


def test_ambient_ranks_without_finite_samples_lower_no_bound(monkeypatch):
    """Random joint values where the screws are not finite (a coupling's table ending)
    give no ambient bound: the certificate falls back to the matrices' shapes, and the
    answers stay those of the sampled reference."""
    import cdof.pose_engine as pe

    path = next(p for p in ROBOTS if p.stem == "planar_four_bar")
    loaded, X = _poses(path)
    mech, spec = loaded.mechanism, loaded.spec
    ees = list(spec.end_effectors) or [next(n for n, b in mech.link_body.items() if b != 0)]
    real = pe.edge_screws

    def poisoned(layout, st):
        S = real(layout, st)
        if S.shape[0] == Tolerances().ambient_samples:
            S = S * np.nan
        return S

    monkeypatch.setattr(pe, "edge_screws", poisoned)
    eng = PoseEngine(mech, ees, spec.actuated, Tolerances())
    amb = eng.ambient_ranks()
    assert amb.spectra == tuple({} for _ in eng.plans)
    assert amb.closure_jacobian == sum(eng.layout.constraint_rows)
    monkeypatch.setattr(pe, "edge_screws", real)
    assert not eng.regular(eng.raw_counts(X)[0]).any()  # planar redundancy: certified only by ambient ranks
    _compare(eng.evaluate(X), PoseEngine(mech, ees, spec.actuated, Tolerances(), certify=False).evaluate(X))
