"""The per-user grasp-database cache used by the station and the campaign.

``get_or_build(object_or_mesh, planner)`` returns the database of one object
and planner, building it on first use and afterwards only loading it.  The
file name carries a key hashed from everything that determines the grasps:
the mesh's sha256, the hand's sha256 (its SDF and the collision meshes the SDF names:
the planner samples its hand from those), the planner, every planner/closing/
metric parameter, the number of grasps, the seed, the schema version and the
planners' :data:`ALGORITHM_VERSION` — so a
changed mesh or parameter gets a new database and a cached one is never
re-planned.  Builds write to a temporary file and ``os.replace`` it into place,
and hold an exclusive lock on ``<file>.lock`` (POSIX ``flock``) while they plan:
a second process that wants the same database waits for the first one's build and
loads its file instead of planning it again.

Location: ``$NCGRASP_CACHE_DIR``, else ``$XDG_CACHE_HOME/ncgrasp``, else
``~/.cache/ncgrasp``.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from ncgrasp import models
import ncgrasp.models.objects as mo
from ncgrasp.planning.grasp.database import SCHEMA_VERSION, DatabaseError, GraspDatabase
from ncgrasp.planning.grasp.mesh_checks import MeshError, check_graspable_size, load_mesh, mesh_sha256
from ncgrasp.planning.grasp import nc_planner
from ncgrasp.planning.grasp.nc_planner import NCPlanner
from ncgrasp.planning.grasp.random_planner import RandomParams, RandomPlanner, RandomTopKPlanner
from ncgrasp.planning.grasp.sampler import PlannerParams

__all__ = ["PLANNERS", "DEFAULT_N_GRASPS", "DEFAULT_SEED", "ResolvedObject", "resolve_object",
           "make_planner", "cache_dir", "cache_key", "get_or_build"]

#: planner names: the paper's two, and the equal-budget random baseline (top n of K x n random grasps)
PLANNERS = ("nc", "random", "random_topk")
#: grasps per cached database
DEFAULT_N_GRASPS = 100
#: seed of cached databases
DEFAULT_SEED = 0
#: bumped whenever a change of the planners' code changes the grasps a seed gives,
#: so cached databases of older code are not reused (4: the metric's torque scale λ is
#: the object's largest centre-of-mass-to-vertex distance instead of 1 m; 5: the NC planner keeps
#: the best configuration per point and approach-direction bin, NCParams.approach_bins, and
#: the manufacturer's Dora Hand (8 joints, held spins, finger 1's joint space from the open
#: pre-shape); 6: both of 5's changes together, and the real hand's collision pieces without
#: sliver faces (models/real_hand_hull.py): the branches that each used 5 built other grasps;
#: 7: the fast evaluator, metrics equal to the reference to round-off instead of bit for bit)
ALGORITHM_VERSION = 7


@dataclass(frozen=True)
class ResolvedObject:
    """An object to plan on: its name, validated mesh (in O) and centre of mass (in O)."""

    name: str
    mesh: trimesh.Trimesh
    com: np.ndarray
    mesh_path: Path


def resolve_object(object_or_mesh: str | os.PathLike, scale: float = 1.0) -> ResolvedObject:
    """A shipped object's name (``ncgrasp.models.objects.names()``) or a mesh file path.

    Parameters
    ----------
    object_or_mesh : a shipped object's name or a mesh file
    scale : float
        For a mesh file: multiply its coordinates by this (``0.001`` for millimetres).
        Shipped objects have their fixed size (``scale`` must be 1).

    Raises
    ------
    ncgrasp.planning.grasp.mesh_checks.MeshError
        Unknown name / missing file / bad mesh / a size the hand cannot grasp
        (outside ``mesh_checks.MIN_EXTENT_M``..``MAX_EXTENT_M``).
    """
    s = str(object_or_mesh)
    if s in mo.names():
        if scale != 1.0:
            raise MeshError(f"{s}: --scale applies to mesh files; a shipped object has its fixed size")
        path = Path(mo.mesh_path(s))
        mesh = load_mesh(path)
        return ResolvedObject(s, mesh, np.asarray(mo.info(s).com, dtype=float), path)
    path = Path(s)
    if not path.suffix:
        raise MeshError(f"{s!r} is neither a shipped object ({', '.join(mo.names())}) nor a mesh file")
    mesh = check_graspable_size(load_mesh(path, scale=scale), str(path))
    return ResolvedObject(path.stem, mesh, np.asarray(mesh.center_mass, dtype=float), path)


def make_planner(planner: str, obj: ResolvedObject, params: PlannerParams | None = None, nc=None):
    """The sampler of a planner name for an object (``nc``: NCParams of the NC planner)."""
    if planner == "nc":
        return NCPlanner(obj.mesh, params=params, com=obj.com, nc=nc)
    if nc is not None:
        raise ValueError(f"NC parameters given for the {planner!r} planner")
    if planner == "random":
        return RandomPlanner(obj.mesh, params=params, com=obj.com)
    if planner == "random_topk":
        return RandomTopKPlanner(obj.mesh, params=params, com=obj.com)
    raise ValueError(f"unknown planner {planner!r} (choose from {', '.join(PLANNERS)})")


def cache_dir(override: str | os.PathLike | None = None) -> Path:
    """The cache directory (created if missing)."""
    if override is not None:
        d = Path(override)
    elif os.environ.get("NCGRASP_CACHE_DIR"):
        d = Path(os.environ["NCGRASP_CACHE_DIR"])
    elif os.environ.get("XDG_CACHE_HOME"):
        d = Path(os.environ["XDG_CACHE_HOME"]) / "ncgrasp"
    else:
        d = Path.home() / ".cache" / "ncgrasp"
    d.mkdir(parents=True, exist_ok=True)
    return d


_cache_dir = cache_dir  # get_or_build's parameter of the same name shadows the function


def hand_sha(sdf_path: str | os.PathLike | None = None) -> str:
    """sha256 of the hand as the planner reads it: the SDF's bytes, then the name and bytes of
    every collision mesh it names (in document order, URIs relative to the SDF's folder, as
    :mod:`ncgrasp.models.real_hand_sdf` writes them). The pieces are separate files, so a
    changed piece with an unchanged SDF gets a new key too.

    sdf_path : path, optional — default :func:`ncgrasp.models.hand_sdf_path`
    Raises FileNotFoundError if a named mesh is missing, ValueError for a URI with a scheme."""
    import xml.etree.ElementTree as ET

    sdf = Path(sdf_path) if sdf_path is not None else models.hand_sdf_path()
    h = hashlib.sha256(sdf.read_bytes())
    for uri in ET.parse(sdf).getroot().iterfind(".//collision/geometry/mesh/uri"):
        text = uri.text.strip()
        if "://" in text:
            raise ValueError(f"hand SDF {sdf}: collision mesh {text!r} is not relative to the SDF's folder")
        h.update(b"\0" + text.encode() + b"\0" + (sdf.parent / text).read_bytes())
    return h.hexdigest()


def planner_defaults(planner: str) -> dict:
    """The planner-specific parameters a cached database of ``planner`` is built with (the
    defaults :func:`make_planner` uses): part of the cache key, so a changed default (e.g. the NC
    planner's K or touch rule) never reuses a database built with the old one."""
    # read at call time (the module's attribute), as the import inside this function did before
    if planner == "nc":
        return {"nc": asdict(nc_planner.NCParams())}
    if planner == "random_topk":
        return {"random": asdict(RandomParams()), "budget": nc_planner.NCParams().placement_tries}
    return {"random": asdict(RandomParams())}


def cache_key(mesh_sha: str, planner: str, params: PlannerParams, n_grasps: int, seed: int) -> str:
    """Hex key of a database: mesh + hand + planner + parameters (shared and the planner's own)
    + count + seed + schema + algorithm version."""
    pp = params.to_dict()
    pp.pop("time_budget_s")  # how long we may wait does not change the grasps
    if pp.get("support", 0) is None:   # free-space planning: the key it had before the option
        pp.pop("support")
    blob = json.dumps({"mesh": mesh_sha, "hand": hand_sha(), "planner": planner,
                       "params": pp, "planner_params": planner_defaults(planner), "n_grasps": int(n_grasps),
                       "seed": int(seed), "schema": SCHEMA_VERSION, "algorithm": ALGORITHM_VERSION},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def build(obj: ResolvedObject, planner: str, params: PlannerParams | None = None,
          n_grasps: int = DEFAULT_N_GRASPS, seed: int = DEFAULT_SEED, nc=None) -> GraspDatabase:
    """Plan and return a database (not cached). On a mesh where the planner cannot
    run (NC on a convex object) the database is empty and its status says why."""
    params = params if params is not None else PlannerParams()
    sampler = make_planner(planner, obj, params, nc=nc)
    result = sampler.plan(n_grasps, seed)
    return GraspDatabase.from_plan(result, sampler, seed, obj.name, sampler.obj.sha256)


def get_or_build(object_name_or_mesh_path, planner: str, params: PlannerParams | None = None,
                 cache_dir: str | os.PathLike | None = None, n_grasps: int = DEFAULT_N_GRASPS,
                 seed: int = DEFAULT_SEED, scale: float = 1.0) -> GraspDatabase:
    """The cached database of an object and planner, built on first use.

    Parameters
    ----------
    object_name_or_mesh_path : str or path — a shipped object's name or a mesh file
    planner : "nc" or "random"
    params : PlannerParams, optional — default ``PlannerParams()``
    cache_dir : path, optional — default :func:`cache_dir`
    n_grasps, seed : int — size and seed of the database
    scale : float — for a mesh file, multiply its coordinates by this (see :func:`resolve_object`)

    Returns
    -------
    GraspDatabase — validated against the mesh's hash
    """
    if planner not in PLANNERS:
        raise ValueError(f"unknown planner {planner!r} (choose from {', '.join(PLANNERS)})")
    params = params if params is not None else PlannerParams()
    obj = resolve_object(object_name_or_mesh_path, scale=scale)
    sha = mesh_sha256(obj.mesh)
    key = cache_key(sha, planner, params, n_grasps, seed)
    path = _cache_dir(cache_dir) / f"{obj.name}-{planner}-{key[:20]}.json"
    db = _load_cached(path, sha)
    if db is not None:
        return db
    with _build_lock(path):
        db = _load_cached(path, sha)  # another process may have built it while this one waited
        if db is not None:
            return db
        return _build_and_save(obj, planner, params, n_grasps, seed, path)


def _load_cached(path: Path, sha: str) -> GraspDatabase | None:
    """The database at ``path`` if it is there and valid for the mesh hash ``sha``, else None."""
    if not path.exists():
        return None
    try:
        return GraspDatabase.load(path, expected_mesh_sha256=sha)
    except DatabaseError as exc:
        print(f"ncgrasp: rebuilding the cached grasp database ({exc})", file=sys.stderr)
        return None


@contextlib.contextmanager
def _build_lock(path: Path):
    """An exclusive ``flock`` on ``<path>.lock`` for the duration of one build (released
    when the process dies, so a killed build never blocks the next one). Where the file
    system cannot lock, builds run unlocked, as before."""
    lock_path = path.with_name(path.name + ".lock")
    try:
        handle = open(lock_path, "a+")
    except OSError:
        yield
        return
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
        except OSError:
            pass
        yield


def _build_and_save(obj: ResolvedObject, planner: str, params: PlannerParams, n_grasps: int, seed: int,
                    path: Path) -> GraspDatabase:
    # first use: say so (it takes seconds to minutes, and later runs only load the file)
    print(f"ncgrasp: building the {obj.name}/{planner} grasp database ({n_grasps} grasps, seed {seed}) "
          f"-> {path} (once; later runs load it)", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    db = build(obj, planner, params, n_grasps, seed)
    db.save(path)  # atomic: tmp file + os.replace
    print(f"ncgrasp: {obj.name}/{planner}: {len(db.grasps)} grasps in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr, flush=True)
    return db
