"""Best-of-K selection, the fast (screened) evaluation, the equal-budget random planner, and the old planner.

- ``selection="first"`` with λ = 1 m reproduces the pinned v5 databases (the real hand) bit for bit;
- best-of-K returns, for each edge point, the maximum of the NC ranking key over that point's
  scored configurations, checked by brute force (reference κ and full evaluation per config);
- the screened fast path gives the reference path's grasps and metrics bit for bit;
- ``random_topk`` keeps the top n of K·n random-planner grasps by the NC key.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from ncgrasp.planning.metric import curvature
from ncgrasp.planning.grasp.kinematic_closing import close_fingers
from ncgrasp.planning.grasp.database_cache import build, make_planner, resolve_object
from ncgrasp.planning.grasp.random_planner import RandomParams, RandomPlanner
from ncgrasp.planning.grasp.database import DatabaseError, GraspDatabase
from ncgrasp.planning.grasp.nc_planner import NCParams, NCPlanner, approach_bin, approach_bin_directions
from ncgrasp.planning.metric.quality import evaluate, ranking_hull
from ncgrasp.planning.grasp.sampler import PlannerParams, contact_directions
from ncgrasp.planning.grasp.selection import SelectionRecord, best_index, screened_best

GOLDEN_V5 = Path(__file__).resolve().parent / "golden" / "planner_v5_payloads.json"
OBJECTS = ("duck", "bottle", "doralogo", "box", "cylinder")
#: the databases pinned by GOLDEN_V5
V5_KEYS = ("bottle/nc", "bottle/random", "duck/nc", "duck/random")


def _first_selection_db(key: str, n_grasps: int = 60, seed: int = 0):
    """NC with selection='first' (fingertip-line touch only) or the random planner with the v5
    planner's 0-6 cm standoff (the default follows the hand's reach since), both at λ = 1 m."""
    name, planner = key.split("/")
    nc = NCParams(selection="first", touch=("tip",)) if planner == "nc" else None
    # the metric's reference implementation: the fast one agrees with it to round-off only
    # (tests/test_fast_evaluator.py), and these payloads hash every bit
    obj = resolve_object(name)
    params = PlannerParams(object_torque_scale=False)
    if planner == "random":
        sampler = RandomPlanner(obj.mesh, params=params, com=obj.com, rand=RandomParams(standoff=(0.0, 0.06)))
    else:
        sampler = make_planner(planner, obj, params, nc=nc)
    sampler.reference_metric = True
    return GraspDatabase.from_plan(sampler.plan(n_grasps, seed), sampler, seed, obj.name, sampler.obj.sha256)


@pytest.mark.parametrize("key", V5_KEYS)
def test_first_selection_with_unit_lambda_reproduces_the_v5_databases(key):
    """NC with selection='first' and the random planner at λ = 1 m: the grasp payload of the databases
    built on the manufacturer's hand (cache version 6, the metric's reference implementation; sha256 over every pose, contact, κ and metric),
    bit for bit. (The v3 payloads of commit 8e9b9a3 were built on the invented hand, which is gone.)"""
    ref = json.loads(GOLDEN_V5.read_text())["databases"][key]
    db = _first_selection_db(key, ref["n_grasps"], ref["seed"])
    assert db.header.mesh_sha256 == ref["mesh_sha256"]
    assert db.header.metric_params["torque_scale"] == 1.0
    # the hash covers floats: on another kind of CPU numpy/OpenBLAS kernels round differently, so each
    # kind may have its own reference (the golden file's description)
    refs = _v5_references(ref)
    got = db.to_json()["header"]["payload_sha256"]
    assert got in refs, (f"{key}: payload {got[:12]} is none of the v5 references {sorted(h[:12] for h in refs)} "
                         "(a code change, or a new kind of CPU: see the golden file)")


def _v5_references(ref: dict) -> dict[str, str]:
    """A GOLDEN_V5 entry's accepted payload hashes -> the machine each was recorded on."""
    refs = {ref["payload_sha256"]: "the machine the golden file was generated on"}
    refs.update({m["payload_sha256"]: m["cpu"] for m in ref.get("other_machines", [])})
    return refs


def write_v5_golden() -> None:
    """Regenerate GOLDEN_V5 from the current code (only on purpose: it pins the planners' grasps)."""
    import platform

    out = {}
    for key in V5_KEYS:
        db = _first_selection_db(key)
        out[key] = {"mesh_sha256": db.header.mesh_sha256, "n_grasps": 60, "seed": 0,
                    "payload_sha256": db.to_json()["header"]["payload_sha256"]}
    doc = {"description": ("payload sha256 of grasp databases built on the manufacturer's Dora Hand (cache "
                           "ALGORITHM_VERSION 6) with selection='first', touch=('tip',), object_torque_scale=False, "
                           "n_grasps=60, seed=0 (tests/test_selection.py::_first_selection_db); the test rebuilds "
                           "them and requires the same grasps bit for bit. The payload hashes floats, so another "
                           "kind of CPU may need its own 'other_machines' entry. Regenerate only on purpose: "
                           "python tests/test_selection.py --update-golden"),
           "generated_on": platform.machine(), "databases": out}
    GOLDEN_V5.write_text(json.dumps(doc, indent=1) + "\n")


def _reference_kappa(planner, contacts):
    """κ of each contact by the single-contact reference path (mesh_kappa, one contact at a time)."""
    m = planner.metric.edges
    return np.array([curvature.mesh_kappa(planner.mesh, c.p_OC, c.n_O, contact_directions(c.n_O, m)[1],
                                          h=planner.params.kappa_h) for c in contacts])


def _brute_force_groups(planner, batch):
    """Per group of a best-of-K batch: [(try index, contacts, q, kappa, GraspQuality)] of every
    configuration closed ONE AT A TIME that yields three contacts, evaluated by the reference path."""
    out = {}
    for b in np.flatnonzero(~batch.no_placement):
        r = close_fingers(planner.hand, planner.obj, batch.X_OH[b:b + 1], batch.q_open[b:b + 1], batch.close,
                          planner.params.closing, skip_clearance_finger=0, required_fingers=batch.close)[0]
        contacts = planner._finger_contacts(r.contacts, batch.fixed[b]) if r.status.name == "OK" else None
        if contacts is None:
            continue
        kappa = _reference_kappa(planner, contacts)
        q = evaluate(planner.quality_grasp(contacts, kappa), planner.metric)
        out.setdefault(int(batch.group[b]), []).append((int(batch.tries[b]), contacts, r.q, kappa, q, b))
    return out


@pytest.mark.parametrize("name", ["duck", "bottle"])
def test_best_of_k_is_the_maximum_over_each_points_configurations(name):
    """Fixed seed: each stored grasp is the configuration with the largest (NC ε, NC V_GWS) among
    its group's configurations (a point's within one approach bin; first in draw order among
    equals), found by closing and evaluating every admissible configuration separately with the
    reference κ and metrics."""
    obj = resolve_object(name)
    params = PlannerParams(batch_size=8)
    planner = NCPlanner(obj.mesh, com=obj.com, params=params, nc=NCParams(placement_tries=16))
    res = planner.plan(8, seed=21)     # the groups of the first batch's 8 points (6 approach bins each), then more
    # replay the first batch: a fresh planner's propose on a fresh generator draws the same points
    replay = NCPlanner(obj.mesh, com=obj.com, params=params, nc=NCParams(placement_tries=16))
    batch = replay.propose(np.random.default_rng(21), 8)
    brute = _brute_force_groups(replay, batch)
    groups = sorted(brute)
    first = [g for g in res.grasps if g.candidate < 8]   # the plan's grasps of the first batch, in order
    assert len(first) >= 4 and len(res.grasps) == 8
    assert [g.candidate for g in first] == [x // batch.groups_per_point for x in groups]
    n_multi = 0
    for g, got in zip(groups, first):
        configs = brute[g]
        keys = [(q.expanded.ferrari_canny_l1, q.expanded.gws_volume) for _, _, _, _, q, _ in configs]
        j = best_index(keys)
        tries, contacts, q_hand, kappa, quality, b = configs[j]
        assert keys[j] == max(keys) and all(keys[j] >= k for k in keys)
        assert got.quality == quality                        # both cones, all values, bit for bit
        np.testing.assert_array_equal(got.X_OH, batch.X_OH[b])
        np.testing.assert_array_equal(got.q, q_hand)
        np.testing.assert_array_equal(got.kappa, kappa)
        rec = got.selection
        assert rec.chosen == tries and rec.n_evaluated == len(configs) and rec.n_tries == 16
        assert rec.n_admissible == int(np.count_nonzero((batch.group == g) & ~batch.no_placement))
        assert rec.epsilon[1] == max(k[0] for k in keys) and rec.epsilon[0] >= min(k[0] for k in keys)
        n_multi += len(configs) > 1
    # the selection had a choice (the real hand admits fewer configurations per point: at seed 21
    # one of the duck's first 4 points has more than one scored configuration, 1 to 2 at seeds 21-26)
    assert n_multi >= 1


@pytest.mark.parametrize("name", ["duck", "bottle"])
def test_best_of_k_beats_or_equals_the_first_admissible_configuration(name):
    """For the same points, the best key is >= the first admissible configuration's key (the
    'first' rule's pick, when it yields three contacts)."""
    obj = resolve_object(name)
    planner = NCPlanner(obj.mesh, com=obj.com, nc=NCParams(placement_tries=16))
    batch = planner.propose(np.random.default_rng(5), 16)
    brute = _brute_force_groups(planner, batch)
    better = 0
    for configs in brute.values():
        keys = [(q.expanded.ferrari_canny_l1, q.expanded.gws_volume) for _, _, _, _, q, _ in configs]
        assert max(keys) >= keys[0]
        better += max(keys) > keys[0]
    assert better >= 1


@pytest.mark.parametrize("name", ["duck", "bottle", "doralogo"])
def test_fast_selection_equals_the_reference_selection(name):
    """The screened path (κ of distinct contacts in one call, NC L1 hull per configuration with
    bounds, full evaluation of the winner only) stores the grasps the reference path stores (κ and
    the full two-cone evaluation of every configuration, the metric's reference implementation):
    identical poses, κ and records' picks, metrics equal to 1e-12 relative (to max(|value|, 1), the wrench scale)."""
    obj = resolve_object(name)
    # one group per point (approach_bins=1): the most configurations per group, so the screen has
    # work to skip; the per-bin groups are checked by the brute-force and approach-bin tests
    one_bin = NCParams(approach_bins=1)
    fast = make_planner("nc", obj, nc=one_bin).plan(15, seed=2)
    ref_planner = make_planner("nc", obj, nc=one_bin)
    ref_planner.reference_selection = True
    ref = ref_planner.plan(15, seed=2)
    assert len(fast.grasps) == len(ref.grasps) == 15
    for a, b in zip(fast.grasps, ref.grasps):
        assert a.candidate == b.candidate and a.quality.max_rel_diff(b.quality, floor=1.0) <= 1e-12
        np.testing.assert_array_equal(a.X_OH, b.X_OH)
        np.testing.assert_array_equal(a.kappa, b.kappa)
        assert (a.selection.chosen, a.selection.n_evaluated) == (b.selection.chosen, b.selection.n_evaluated)
        assert abs(a.selection.epsilon[1] - b.selection.epsilon[1]) <= 1e-12 * abs(b.selection.epsilon[1]) \
            and b.selection.n_screened == 0
    assert fast.n_evaluated == ref.n_evaluated and sum(g.selection.n_screened for g in fast.grasps) >= 1 \
        or name == "doralogo"


@pytest.fixture(scope="module")
def random_grasps():
    """40 random-planner grasps (with κ) per shipped object: 200 in all."""
    out = {}
    for name in OBJECTS:
        planner = make_planner("random", resolve_object(name))
        res = planner.plan(40, seed=7)
        out[name] = (planner, [planner.quality_grasp(g.contacts, g.kappa) for g in res.grasps], res)
    return out


def test_fast_evaluation_equals_the_reference_on_200_grasps(random_grasps):
    """evaluate(g, ranking=ranking_hull(g)) (the fast path's reuse of the NC hull) == evaluate(g), and the
    ranking key == the full evaluation's (NC ε, NC V_GWS), on 200 random grasps of all five objects."""
    n = n_fc = 0
    for name, (planner, grasps, res) in random_grasps.items():
        for g, planned in zip(grasps, res.grasps):
            ref = evaluate(g, planner.metric)
            hull = ranking_hull(g, planner.metric)
            assert evaluate(g, planner.metric, ranking=hull) == ref == planned.quality
            assert hull.key() == (ref.expanded.ferrari_canny_l1, ref.expanded.gws_volume)
            n += 1
            n_fc += ref.expanded.force_closure
    assert n == 200 and n_fc >= 20


def test_screened_best_equals_the_best_of_full_keys(random_grasps):
    """Groups of 1-8 grasps: screened_best's winner and exact keys are those of the full evaluations;
    screened-out grasps have an NC ε below the winner's."""
    rng = np.random.default_rng(0)
    n_screened = 0
    for name, (planner, grasps, _) in random_grasps.items():
        i = 0
        while i < len(grasps):
            size = int(rng.integers(1, 9))
            group = grasps[i:i + size]
            i += size
            full = [evaluate(g, planner.metric) for g in group]
            keys = [(q.expanded.ferrari_canny_l1, q.expanded.gws_volume) for q in full]
            best, got, hull = screened_best(group, planner.metric)
            assert best == best_index(keys)
            assert evaluate(group[best], planner.metric, ranking=hull) == full[best]
            for k_got, k_ref in zip(got, keys):
                if k_got is None:
                    n_screened += 1
                    assert k_ref[0] < keys[best][0]
                else:
                    assert k_got == k_ref
    assert n_screened >= 5


def test_random_topk_keeps_the_best_of_k_times_n_random_grasps():
    """random_topk = the top n by the NC key of the random planner's first K·n grasps (same seed),
    fully evaluated, in candidate order."""
    from ncgrasp.planning.grasp.random_planner import RandomPlanner, RandomTopKPlanner

    obj = resolve_object("bottle")
    topk = RandomTopKPlanner(obj.mesh, com=obj.com, budget=8).plan(5, seed=3)
    pool_planner = RandomPlanner(obj.mesh, com=obj.com)
    pool = pool_planner.plan(40, seed=3)
    keys = [(g.quality.expanded.ferrari_canny_l1, g.quality.expanded.gws_volume) for g in pool.grasps]
    order = sorted(range(len(keys)), key=lambda i: (tuple(-k for k in keys[i]), i))[:5]
    want = [pool.grasps[i] for i in sorted(order)]
    assert [g.candidate for g in topk.grasps] == [g.candidate for g in want]
    for a, b in zip(topk.grasps, want):
        assert a.quality == b.quality
        np.testing.assert_array_equal(a.kappa, b.kappa)
    assert topk.n_evaluated == 40 and topk.planner == "random_topk"


def test_database_stores_and_validates_selection_records(tmp_path):
    obj = resolve_object("bottle")
    db = build(obj, "nc", n_grasps=3, seed=1)
    assert all(isinstance(g.selection, SelectionRecord) for g in db.grasps)
    assert db.header.planner_params["planner"]["selection"] == "best"
    assert db.header.stats["n_evaluated"] >= 3
    back = GraspDatabase.load(db.save(tmp_path / "db.json"))
    assert [g.selection for g in back.grasps] == [g.selection for g in db.grasps]
    data = json.loads((tmp_path / "db.json").read_text())
    data["grasps"][0]["selection"]["n_evaluated"] = 0
    from ncgrasp.planning.grasp.database import _payload_sha
    data["header"]["payload_sha256"] = _payload_sha(data["grasps"])
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(DatabaseError, match="selection"):
        GraspDatabase.load(tmp_path / "bad.json")


def test_selection_params_validation():
    with pytest.raises(ValueError, match="selection"):
        NCParams(selection="greedy")
    with pytest.raises(ValueError, match="K >= 8"):
        NCParams(selection="best", placement_tries=4)
    assert NCParams(selection="first", placement_tries=4).placement_tries == 4
    with pytest.raises(ValueError):
        best_index([])


def test_best_of_k_per_approach_bin():
    """approach_bins = 6: a batch's groups are (point, bin) pairs, every row of a group has its
    group's bin, and the plan keeps at most one grasp per point and bin; approach_bins = 1 keeps
    one per point (the rule before issue 23)."""
    obj = resolve_object("duck")
    params = PlannerParams(batch_size=8)
    dirs = approach_bin_directions(6)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0)
    batch = NCPlanner(obj.mesh, com=obj.com, params=params, nc=NCParams()).propose(np.random.default_rng(3), 8)
    assert batch.groups_per_point == 6 and np.all(np.diff(batch.group) >= 0)
    placed = ~batch.no_placement
    np.testing.assert_array_equal(approach_bin(batch.X_OH[placed], dirs), batch.group[placed] % 6)
    res = NCPlanner(obj.mesh, com=obj.com, params=params, nc=NCParams()).plan(12, seed=3)
    keys = [(g.candidate, int(approach_bin(g.X_OH[None], dirs)[0])) for g in res.grasps]
    assert len(set(keys)) == len(keys) and len({c for c, _ in keys}) < len(keys)   # several bins of a point
    one = NCPlanner(obj.mesh, com=obj.com, params=params, nc=NCParams(approach_bins=1)).plan(12, seed=3)
    assert len({g.candidate for g in one.grasps}) == len(one.grasps)
    with pytest.raises(ValueError, match="approach_bins"):
        NCParams(approach_bins=0)


def add_v5_machine(cpu: str) -> list[str]:
    """Record this machine's payloads in GOLDEN_V5 as ``other_machines`` entries described by ``cpu``,
    for the keys whose payload is none of the recorded ones -> those keys.

    Only for a new kind of CPU with the code unchanged: first check that the primary references are
    reproduced with this machine's SIMD paths turned off (the golden file's ``reproduce_primary``)."""
    doc = json.loads(GOLDEN_V5.read_text())
    added = []
    for key in V5_KEYS:
        ref = doc["databases"][key]
        got = _first_selection_db(key, ref["n_grasps"], ref["seed"]).to_json()["header"]["payload_sha256"]
        if got not in _v5_references(ref):
            ref.setdefault("other_machines", []).append({"cpu": cpu, "payload_sha256": got})
            added.append(key)
    GOLDEN_V5.write_text(json.dumps(doc, indent=1) + "\n")
    return added


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--update-golden"]:
        write_v5_golden()
        print(f"wrote {GOLDEN_V5}")
    elif len(sys.argv) == 3 and sys.argv[1] == "--add-machine":
        print(f"added {add_v5_machine(sys.argv[2]) or 'nothing'} to {GOLDEN_V5}")
    else:
        print(f"usage: python {__file__} --update-golden | --add-machine 'CPU DESCRIPTION'", file=sys.stderr)
        sys.exit(2)
