"""``ncgrasp perceive``: one look at the bin with the hand camera, and the pose estimate.

Runs the first phase of the trial of ``--seed`` (drop, settle, arm to the look
pose), renders the hand camera, applies the depth noise, estimates the
object's pose and writes into ``--out``:

``rgb.png``         the colour image
``depth.png``       the noisy depth, colour-mapped (black = no depth)
``cloud.ply``       the whole noisy cloud in W (colours from rgb.png)
``object.ply``      the points left after the crop to the bin's inside (W)
``pose.json``       estimate, truth, errors (modulo symmetry), fitness, points, times
``perceive.html``   a standalone Meshcat page: the cloud, the model at the estimated
                    pose (green) and at the true pose (red)

Example
-------
ncgrasp perceive --object duck --seed 3 --out perceive-duck-3
"""
from __future__ import annotations

import argparse
import io
import json

import numpy as np
from pydrake.geometry import Mesh, Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud

from ncgrasp.experiments.errors import UsageError, check_object_names, check_output_names, make_output_dir
from ncgrasp.experiments.options import path_option, seed_option
from ncgrasp.models.fileio import write_atomic
import ncgrasp.models.objects
from ncgrasp.station.perception.cloud import depth_to_points, transform, write_ply
from ncgrasp.station.scenario import ScenarioError, load_scenario
from ncgrasp.station.trial import settle_for_perception


#: what the command writes in --out
OUTPUT_FILES = ("rgb.png", "depth.png", "cloud.ply", "object.ply", "pose.json", "perceive.html")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", required=True, help="object name (ncgrasp.models.objects.names())")
    seed_option(parser, "--seed", default=0, help="trial seed (default 0)")
    path_option(parser, "--out", role="output", node="dir", holds="reports", required=True,
                help="output directory (created)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override (repeatable)")


def _png(array, **kw) -> bytes:
    import matplotlib  # slow to import: only the figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    plt.imsave(buf, array, format="png", **kw)
    return buf.getvalue()


def _depth_png(depth) -> bytes:
    from matplotlib import colormaps  # slow to import: only the figure needs it

    d = np.asarray(depth, dtype=float)
    ok = np.isfinite(d)
    lo, hi = (np.min(d[ok]), np.max(d[ok])) if np.any(ok) else (0.0, 1.0)
    rgba = colormaps["viridis"]((d - lo) / max(hi - lo, 1e-9))
    rgba[~ok] = (0.0, 0.0, 0.0, 1.0)
    return _png(rgba)


def _meshcat_page(scene_W, colors, X_est, X_true, mesh_path) -> str:
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    cloud = PointCloud(len(scene_W), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = np.asarray(scene_W, dtype=np.float32).T
    cloud.mutable_rgbs()[:] = np.asarray(colors, dtype=np.uint8).T
    meshcat.SetObject("cloud", cloud, point_size=0.002)
    for name, X, rgba in (("estimate", X_est, Rgba(0.1, 0.8, 0.2, 0.6)), ("truth", X_true, Rgba(0.9, 0.1, 0.1, 0.4))):
        if X is None:
            continue
        meshcat.SetObject(f"model/{name}", Mesh(str(mesh_path)), rgba)
        meshcat.SetTransform(f"model/{name}", RigidTransform(np.asarray(X)))
    return meshcat.StaticHtml()


def run(args: argparse.Namespace) -> int:
    (name,) = check_object_names([args.object])  # --seed and --out: checked while parsing
    check_output_names(args.out, OUTPUT_FILES)
    for item in args.overrides:
        if item.partition("=")[0].strip() in ("object_name", "seed"):
            raise UsageError(f"--set {item}: use --object / --seed")
    try:
        scenario = load_scenario(None, [f"object_name={name}", "perception.mode=rgbd", *args.overrides])
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    out = make_output_dir(args.out)

    rig, X_true, depth_seed = settle_for_perception(scenario, args.seed)
    capture = rig.perceiver.capture(rig.context, images=True)
    seen = rig.perceiver.estimate(capture, scenario.perception, np.random.default_rng(depth_seed), X_true)
    p_C, pixels = depth_to_points(seen.depth, rig.perceiver.K)
    cloud_W = transform(capture.X_WC, p_C)
    colors = capture.rgb[pixels[:, 0], pixels[:, 1]]
    write_atomic(out / "rgb.png", _png(capture.rgb))
    write_atomic(out / "depth.png", _depth_png(seen.depth))
    write_ply(out / "cloud.ply", cloud_W, colors)
    write_ply(out / "object.ply", seen.scene_W)
    record = {"object": name, "seed": args.seed, **seen.record, "wall": seen.wall,
              "estimated_X_WO": None if seen.registration.X_WO is None else seen.registration.X_WO.tolist(),
              "true_X_WO": X_true.tolist()}
    write_atomic(out / "pose.json", json.dumps(record, indent=1))
    html = _meshcat_page(cloud_W, colors, seen.registration.X_WO, X_true, ncgrasp.models.objects.mesh_path(name))
    write_atomic(out / "perceive.html", html)
    e_p, e_r = seen.record["position_error"], seen.record["rotation_error_deg"]
    err = "no estimate" if e_p is None else f"error {1000 * e_p:.2f} mm, {e_r:.2f} deg"
    print(f"ncgrasp perceive: {name} seed {args.seed}: {seen.record['status']} ({err}, "
          f"{seen.record['points_seen']} points); wrote {out}/{{rgb.png, depth.png, cloud.ply, object.ply, "
          f"pose.json, perceive.html}}")
    return 0
