"""``ncgrasp show-grasp --db FILE --rank R --out FILE.html``: one grasp in Meshcat.

Shows the object (its mesh, from the shipped object of the database's name or
``--mesh``), the Dora Hand at the grasp (palm at ``X_OH``, joints at
``q_hand``, from the same SDF the station loads), the contacts, each
contact's standard friction pyramid (grey) and expanded NC pyramid (red),
drawn outside the object around the outward normal.  ``--rank R`` is the
R-th best grasp (0 = best) by the planner's own ranking.  Writes a standalone
HTML (Meshcat's static export; Meshcat listens on localhost only).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ncgrasp import models
from ncgrasp.experiments.errors import UsageError, check_output_file
from ncgrasp.experiments.options import MAX_GRASPS, count_option, path_option
from ncgrasp.models.fileio import write_atomic
from ncgrasp.planning.grasp.database import DatabaseError, GraspDatabase
from ncgrasp.planning.grasp.database_cache import resolve_object
from ncgrasp.planning.grasp.mesh_checks import MeshError, mesh_sha256
from ncgrasp.planning.metric import friction

#: length of a drawn cone edge (m)
CONE_LENGTH = 0.03


def add_arguments(parser: argparse.ArgumentParser) -> None:
    path_option(parser, "--db", role="input", node="file", holds="grasp-db", required=True,
                help="grasp database (.json)")
    count_option(parser, "--rank", low=0, high=MAX_GRASPS - 1, default=0,
                 help="rank by the planner's ranking (0 = best)")
    path_option(parser, "--mesh", role="input", node="file", holds="mesh", default=None,
                help="mesh file (default: the shipped object of the database)")
    path_option(parser, "--out", role="output", node="file", holds="html", required=True, help="output HTML file")


def _cone_segments(p, n, kappa, mu, k, expanded):
    t, u, w = friction.contact_frame(n)
    z = friction.zeta(kappa, k) if expanded else np.zeros(len(kappa))
    f = friction.edge_directions(t, u, w, mu, z)
    d = -f / np.linalg.norm(f, axis=1, keepdims=True)  # mirrored out of the object, around +n
    ends = p + CONE_LENGTH * d
    rim_a, rim_b = ends, np.roll(ends, -1, axis=0)
    start = np.vstack([np.repeat(p[None], len(d), 0), rim_a])
    end = np.vstack([ends, rim_b])
    return start.T.copy(order="F"), end.T.copy(order="F")


def render_html(db, grasp, mesh) -> str:
    """Standalone Meshcat HTML of one grasp of a database."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    models.register_package(parser)
    parser.AddModels(str(models.hand_sdf_path()))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm"), RigidTransform(grasp.X_OH))
    plant.Finalize()
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyContextFromRoot(ctx)
    for name, q in zip(db.header.joint_names, grasp.q_hand):
        plant.GetJointByName(name).set_angle(pctx, float(q))
    meshcat.SetTriangleMesh("object", np.asarray(mesh.vertices, float).T.copy(order="F"),
                            np.asarray(mesh.faces, np.int32).T.copy(order="F"), Rgba(0.9, 0.8, 0.3, 0.8))
    mp = db.header.metric_params
    for i, (c, kap) in enumerate(zip(grasp.contacts, grasp.kappa)):
        meshcat.SetObject(f"contacts/{i}", Sphere(0.003), Rgba(0.1, 0.2, 0.9, 1))
        meshcat.SetTransform(f"contacts/{i}", RigidTransform(c.p_OC))
        s, e = _cone_segments(c.p_OC, c.n_O, kap, mp["mu"], mp["k"], expanded=False)
        meshcat.SetLineSegments(f"cones/standard/{i}", s, e, 2.0, Rgba(0.3, 0.3, 0.3, 1))
        s, e = _cone_segments(c.p_OC, c.n_O, kap, mp["mu"], mp["k"], expanded=True)
        meshcat.SetLineSegments(f"cones/expanded/{i}", s, e, 2.0, Rgba(0.9, 0.1, 0.1, 1))
    diagram.ForcedPublish(ctx)
    target = np.asarray(mesh.bounds, float).mean(axis=0)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetCameraPose(target + np.array([0.22, -0.22, 0.18]), target)
    return meshcat.StaticHtml()


def run(args: argparse.Namespace) -> int:
    check_output_file(args.out, "--out")
    try:
        db = GraspDatabase.load(args.db)
    except DatabaseError as exc:
        raise UsageError(str(exc)) from None
    if len(db) == 0:
        raise UsageError(f"{args.db}: the database holds no grasps ({db.header.status})")
    if not 0 <= args.rank < len(db):
        raise UsageError(f"--rank must lie in 0..{len(db) - 1}, got {args.rank}")
    try:
        obj = resolve_object(args.mesh or db.header.object)
    except MeshError as exc:
        raise UsageError(f"{exc} (give the mesh with --mesh)") from None

    if mesh_sha256(obj.mesh) != db.header.mesh_sha256:
        raise UsageError(f"{args.db}: built for a different mesh than {obj.mesh_path}")
    grasp = db.ranked()[args.rank]
    html = render_html(db, grasp, obj.mesh)
    out = Path(args.out)
    try:
        write_atomic(out, html)
    except OSError as exc:
        raise UsageError(f"cannot write {out}: {exc.strerror or exc}") from None
    print(f"grasp {grasp.id} (rank {args.rank}) of {args.db} -> {out}")
    return 0
