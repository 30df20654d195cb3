"""Grasp database round trip, validation, ranking, and the per-user cache."""
import json
import subprocess
import sys

import numpy as np
import pytest

from ncgrasp.models.hand_names import HAND_JOINTS
from ncgrasp.planning.grasp import database_cache
from ncgrasp.planning.grasp.database import DatabaseError, GraspDatabase, Metric, metric_value


@pytest.fixture(scope="module")
def db():
    obj = database_cache.resolve_object("bottle")
    return database_cache.build(obj, "nc", n_grasps=4, seed=3)


def test_round_trip_is_exact(db, tmp_path):
    path = db.save(tmp_path / "db.json")
    back = GraspDatabase.load(path, expected_mesh_sha256=db.header.mesh_sha256)
    assert back.to_json() == db.to_json()
    for a, b in zip(db.grasps, back.grasps):
        assert np.array_equal(a.X_OH, b.X_OH) and np.array_equal(a.q_hand, b.q_hand)
        assert np.array_equal(a.kappa, b.kappa) and a.expanded == b.expanded and a.standard == b.standard
    assert tuple(back.header.joint_names) == HAND_JOINTS and len(back.grasps[0].q_hand) == 8
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left behind


def test_header_records_the_object_torque_scale(db):
    """λ = the bottle's largest centre-of-mass-to-vertex distance, recorded with its rule; the grasps' metrics
    are the ones of that λ."""
    from ncgrasp.planning.metric.quality import Contact, Grasp, MetricParams, evaluate
    from ncgrasp.planning.grasp.sampler import contact_directions

    obj = database_cache.resolve_object("bottle")
    lam = float(np.max(np.linalg.norm(obj.mesh.vertices - obj.com, axis=1)))
    mp = db.header.metric_params
    assert mp["torque_scale"] == pytest.approx(lam, rel=1e-12) and mp["torque_scale_rule"] == "max_com_vertex_distance"
    assert db.header.planner_params["object_torque_scale"] is True
    g = db.grasps[0]
    qc = [Contact(c.p_OC, c.n_O, tangent=contact_directions(c.n_O, 8)[0], curvature=k)
          for c, k in zip(g.contacts, g.kappa)]
    q = evaluate(Grasp(tuple(qc), com=obj.com), MetricParams(torque_scale=mp["torque_scale"]))
    assert (q.standard, q.expanded) == (g.standard, g.expanded)


def test_corrupted_truncated_and_mismatched_files_are_refused(db, tmp_path):
    path = db.save(tmp_path / "db.json")
    text = path.read_text()
    (tmp_path / "trunc.json").write_text(text[: len(text) // 2])
    with pytest.raises(DatabaseError, match="truncated"):
        GraspDatabase.load(tmp_path / "trunc.json")
    data = json.loads(text)
    data["grasps"][0]["q_hand"][2] += 1e-3  # a flipped digit that still parses
    (tmp_path / "flip.json").write_text(json.dumps(data))
    with pytest.raises(DatabaseError, match="checksum"):
        GraspDatabase.load(tmp_path / "flip.json")
    data = json.loads(text)
    data["grasps"].pop()  # a dropped record
    (tmp_path / "short.json").write_text(json.dumps(data))
    with pytest.raises(DatabaseError, match="holds 3"):
        GraspDatabase.load(tmp_path / "short.json")
    data = json.loads(text)
    data["header"]["schema_version"] = 99
    (tmp_path / "schema.json").write_text(json.dumps(data))
    with pytest.raises(DatabaseError, match="schema version"):
        GraspDatabase.load(tmp_path / "schema.json")
    with pytest.raises(DatabaseError, match="different mesh"):
        GraspDatabase.load(path, expected_mesh_sha256="0" * 64)
    with pytest.raises(DatabaseError, match="no such"):
        GraspDatabase.load(tmp_path / "missing.json")


def test_top_k_by_enum_and_key_function(db):
    top = db.top_k(Metric.NC_VOLUME, 2)
    vols = sorted((g.expanded.gws_volume for g in db.grasps), reverse=True)
    assert [g.expanded.gws_volume for g in top] == vols[:2]
    assert metric_value(top[0], Metric.NC_VOLUME) == vols[0]
    by_key = db.top_k(lambda g: g.id, 1)
    assert by_key[0].id == max(g.id for g in db.grasps)
    ranked = db.ranked()
    assert db.header.ranking[0] is Metric.NC_EPSILON_L1
    keys = [(g.expanded.ferrari_canny_l1, g.expanded.gws_volume) for g in ranked]
    assert keys == sorted(keys, reverse=True)
    with pytest.raises(ValueError):
        db.top_k("no_such_metric", 1)


def test_cache_builds_once_then_only_loads(tmp_path, monkeypatch):
    monkeypatch.setenv("NCGRASP_CACHE_DIR", str(tmp_path))
    a = database_cache.get_or_build("bottle", "random", n_grasps=2, seed=1)
    files = list(tmp_path.glob("bottle-random-*.json"))
    assert len(files) == 1 and len(a) == 2

    def no_planning(*args, **kwargs):
        raise AssertionError("a cached database must not be re-planned")

    monkeypatch.setattr(database_cache, "build", no_planning)
    b = database_cache.get_or_build("bottle", "random", n_grasps=2, seed=1)
    assert b.to_json()["grasps"] == a.to_json()["grasps"]
    with pytest.raises(AssertionError):  # another seed is another key
        database_cache.get_or_build("bottle", "random", n_grasps=2, seed=2)


_BUILD = ("import sys; from ncgrasp.planning.grasp import database_cache; "
          "db = database_cache.get_or_build('bottle', 'random', n_grasps=2, seed=4, cache_dir=sys.argv[1]); "
          "print(len(db))")


def test_two_processes_building_at_once(tmp_path):
    """One of them plans (the build lock); the other waits and loads the file."""
    procs = [subprocess.Popen([sys.executable, "-c", _BUILD, str(tmp_path)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    done = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0] and [out.strip() for out, _ in done] == ["2", "2"]
    assert sum("building the bottle/random grasp database" in err for _, err in done) == 1, done
    files = list(tmp_path.glob("*.json"))
    assert len(files) == 1 and not list(tmp_path.glob(".*"))
    assert len(GraspDatabase.load(files[0])) == 2


def test_stored_contacts_lie_on_the_mesh_and_finger1_on_a_concave_edge(db, tmp_path):
    from ncgrasp.planning.metric import curvature
    from ncgrasp.planning.grasp.mesh_geometry import closest_points

    back = GraspDatabase.load(db.save(tmp_path / "db.json"))
    mesh = database_cache.resolve_object("bottle").mesh
    pts = np.array([c.p_OC for g in back.grasps for c in g.contacts])
    _, dist, _, _ = closest_points(mesh, pts)
    assert dist.max() < 1e-9
    seg = curvature.concave_edges(mesh).points
    for g in back.grasps:
        p = g.contacts[0].p_OC
        a, b = seg[:, 0], seg[:, 1]
        t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
        assert np.linalg.norm(a + t[:, None] * (b - a) - p, axis=1).min() < 1e-9


def test_cache_key_changes_with_the_planners_own_defaults(monkeypatch):
    """The NC planner's own parameters (K, selection, touch) are part of the cache key: a changed
    default never reuses a database built with the old one."""
    from ncgrasp.planning.grasp import nc_planner
    from ncgrasp.planning.grasp.sampler import PlannerParams

    a = database_cache.cache_key("0" * 64, "nc", PlannerParams(), 10, 0)
    assert a == database_cache.cache_key("0" * 64, "nc", PlannerParams(), 10, 0)
    assert a != database_cache.cache_key("0" * 64, "random", PlannerParams(), 10, 0)
    orig = nc_planner.NCParams
    monkeypatch.setattr(nc_planner, "NCParams", lambda: orig(placement_tries=24))
    assert database_cache.cache_key("0" * 64, "nc", PlannerParams(), 10, 0) != a


def test_cache_key_changes_with_a_collision_piece_of_the_hand(monkeypatch, tmp_path):
    """The hand's collision pieces are files of their own: editing one (the SDF unchanged) gives
    a new key, editing a visual mesh does not (the planner never reads it)."""
    import shutil

    from ncgrasp import models
    from ncgrasp.planning.grasp.sampler import PlannerParams

    def key():
        return database_cache.cache_key("0" * 64, "nc", PlannerParams(), 10, 0)

    original = key()
    src = models.hand_sdf_path().parent
    shutil.copytree(src, tmp_path / src.name)
    sdf = tmp_path / src.name / models.hand_sdf_path().name
    monkeypatch.setattr(models, "hand_sdf_path", lambda: sdf)
    assert key() == original                      # the same bytes, somewhere else
    pieces = sorted((sdf.parent / "collision").glob("*.obj"))
    assert pieces, "the hand has collision pieces"
    visual = sorted((sdf.parent / "meshes").glob("*.obj"))[0]
    visual.write_text(visual.read_text() + "# edited\n")
    assert key() == original
    pieces[0].write_text(pieces[0].read_text() + "# edited\n")
    assert key() != original
    pieces[0].unlink()
    with pytest.raises(FileNotFoundError):
        key()
