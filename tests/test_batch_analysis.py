"""The batched counts agree with the full analysis on every shipped robot."""

import pytest

from analysed import analysed
from cdof.analysis import mechanism_graph, screw_scale
from cdof.batch_analysis import batch_counts, count_plan
from cdof.batch_kinematics import edge_screws, forward, joint_values_from_q, tree_layout
from cdof.kinematics import update_kinematics
from conftest import ROBOTS

NAMES = sorted(p.stem for p in ROBOTS.glob("*.urdf"))


@pytest.mark.parametrize("method", ["auto", "nullity"])
@pytest.mark.parametrize("name", NAMES)
def test_counts_match_analysis(name, method):
    a = analysed(ROBOTS / f"{name}.urdf")
    r = a.report
    if not r.end_effectors:
        pytest.skip("no end-effector")
    mech = a.loaded.mechanism
    update_kinematics(mech, a.q)
    scale = screw_scale(mech)
    ee = r.end_effectors[0]
    locked = [mech.velocity_index(n) for n in r.actuation.actuated]
    plan = count_plan(mechanism_graph(mech), mech.n_lambda, mech.link_body[ee.link], locked, scale)
    lay = tree_layout(mech)
    x = joint_values_from_q(mech, a.q)[None, :]
    c = batch_counts(plan, edge_screws(lay, forward(lay, x)), 1e-6, method=method)
    assert c.mobility[0] == r.mobility
    assert c.ee_dof[0] == ee.dof and c.constraint_rank[0] == ee.constraint_rank
    assert c.chain_ranks[0].tolist() == [ch.twist_rank for ch in ee.chains]
    assert c.uncontrolled[0] == r.actuation.free_after_actuation
    if r.actuation.controlled or len(r.actuation.actuated) == ee.dof:
        assert c.cdof[0] == r.actuation.cdof


# Real exports whose legs have loops of their own (knee and ankle linkages), with the
# end-effectors chosen so that a chain with loops meets the others only at the base
# and the end-effector: the chains' path with a null-space reduction per chain
# (:func:`cdof.batch_analysis._null_twists`) against the full per-pose analysis.
REAL = ROBOTS.parent / "tests" / "data" / "real"
LOOPED_LEGS = [("gepetto/talos_like/robot.urdf", ("ankle", "ankle_int2_1", "rod_1")),
               ("gepetto/cassie_like/robot.urdf", None),
               ("gepetto/digit_like/robot.urdf", ("tarsus_int2_5", "toe_a_1/2", "toe_b_1/2_2")),
               ("urdf_plus/planar_leg_linkage.urdf", ("shank_driver", "shank_support", "foot"))]


@pytest.mark.parametrize("rel,links", LOOPED_LEGS, ids=[r.split("/")[-2] for r, _ in LOOPED_LEGS])
def test_chains_with_loops_of_their_own_match_analysis(rel, links):
    from cdof.analysis import analyse
    from cdof.api import assemble, load
    from cdof.batch_analysis import _chains_cover_everything

    path = REAL / rel
    loaded = load(path)
    mech = loaded.mechanism
    if links is None:  # every third body
        bodies: dict[int, str] = {}
        for n, b in mech.link_body.items():
            if b:
                bodies.setdefault(b, n)
        links = tuple(bodies[b] for b in sorted(bodies)[2::3])
    graph = mechanism_graph(mech)
    q = assemble(loaded).q
    tried = 0
    for link in links:
        # the per-pose screw analysis alone (check_generic=False: no engine number in it)
        r = analyse(mech, q, [link], [], check_generic=False)
        ee = r.end_effectors[0]
        update_kinematics(mech, q)
        plan = count_plan(graph, mech.n_lambda, mech.link_body[link], [], screw_scale(mech))
        if not (_chains_cover_everything(plan) and any(ch.n_cycles for ch in plan.chains)):
            continue
        tried += 1
        lay = tree_layout(mech)
        x = joint_values_from_q(mech, q)[None, :]
        c = batch_counts(plan, edge_screws(lay, forward(lay, x)), 1e-6)
        assert any(k.endswith("_closure") for k in c.spectra)  # the reduction was used
        assert c.mobility[0] == r.mobility, link
        assert c.ee_dof[0] == ee.dof and c.constraint_rank[0] == ee.constraint_rank, link
        assert c.chain_ranks[0].tolist() == [ch.twist_rank for ch in ee.chains], link
    assert tried, "no end-effector gave chains with loops of their own"
