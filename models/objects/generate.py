"""Deterministic generator of the test objects' meshes, convex pieces and SDFs.

Three stages per object (``python -m ncgrasp.models.objects.generate``):

1. **mesh**: the solid from :mod:`ncgrasp.models.objects.shapes` (manifold3d CSG) is
   written as ``<name>/<name>.obj`` (double precision, watertight, outward
   winding, metres, object frame O);
2. **decomposition** into convex pieces, written as ``collision_XX.obj``
   (the method per object is recorded in ``MANIFEST.json``):

   - ``constructive``: the shape's own convex parts
     (:attr:`ncgrasp.models.objects.shapes.Shape.parts`, e.g. the primitives of a CSG
     union), checked to be convex and to union to exactly the solid. The
     pieces then lie ON the mesh everywhere, concave edges included (no
     filled concavity);
   - ``hull``: a convex object is its own single piece (its convex hull);
   - ``coacd``: otherwise CoACD (fixed seed and parameters,
     :data:`COACD_PARAMS`) splits the concave mesh approximately;

   then every piece is thinned by vertex removal
   (:mod:`ncgrasp.models.objects.simplify`): it lies at most
   :data:`~ncgrasp.models.objects.simplify.PIECE_TOLERANCE` (0.5 mm) inside its
   original anywhere, never outside it, and keeps the vertices it shares with
   another piece;
3. **SDF + info**: mass properties from the mesh and the stated density
   (:data:`ncgrasp.models.objects.shapes.DENSITIES`), the SDF (visual = the mesh,
   collision = the pieces, declared convex) and ``objects.json``.

``MANIFEST.json`` records the sha256 of every output. Stages 1 and 3 are
bit-reproducible; CoACD's output may depend on the platform/threading, so
``--reuse-pieces`` regenerates stages 1 and 3 from the committed pieces
(the test suite checks those hashes exactly and the pieces by volume and
coverage).

Needs the ``models`` extra (manifold3d, coacd) plus trimesh and scipy.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
from importlib.metadata import version
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from ncgrasp.models.objects import names as object_names
from ncgrasp.models.objects import shapes
from ncgrasp.models.objects import simplify
from ncgrasp.models.fileio import write_atomic

DEFAULT_OUT = Path(__file__).resolve().parent

#: CoACD parameters (fixed; ``seed`` makes the search deterministic). The
#: concavity threshold is CoACD's default; the search budget (resolution, MCTS
#: nodes/iterations/depth) is reduced from CoACD's defaults so that the whole
#: decomposition reruns in the test suite (~15 s) with the same coverage.
COACD_PARAMS = {
    "threshold": 0.05,
    "max_convex_hull": -1,
    "preprocess_mode": "auto",
    "preprocess_resolution": 50,
    "resolution": 800,
    "mcts_nodes": 10,
    "mcts_iterations": 40,
    "mcts_max_depth": 2,
    "pca": False,
    "merge": True,
    # each piece's hull is decimated to at most this many vertices (<= 396 faces):
    # contact surfaces against the compliant hand and bin cost in proportion to
    # the rigid piece's triangles (pieces of up to 1664 faces made the duck ~25 %
    # slower to simulate); the pieces' union loses ~2 % of the volume (~0.3 mm)
    "decimate": True,
    "max_ch_vertex": 200,
    "seed": 0,
}

#: Friction of the objects' collision geometry (the station may override).
MU_STATIC, MU_DYNAMIC = 0.7, 0.6


def _fmt(x: float) -> str:
    return f"{float(x):.12g}" if abs(float(x)) > 1e-18 else "0"


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a triangle mesh as a minimal OBJ (``v`` and 1-based ``f`` lines).

    Parameters
    ----------
    path : Path
    vertices : (n, 3) float [m]
    faces : (m, 3) int, counter-clockwise seen from outside
    """
    lines = [f"# ncgrasp models/objects/generate.py: {len(vertices)} vertices, {len(faces)} faces, metres\n"]
    lines += [f"v {_fmt(x)} {_fmt(y)} {_fmt(z)}\n" for x, y, z in np.asarray(vertices, float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in np.asarray(faces, int)]
    write_atomic(path, "".join(lines))


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read an OBJ written by :func:`write_obj` -> (vertices (n, 3), faces (m, 3))."""
    v, f = [], []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.startswith("v "):
            v.append([float(t) for t in line.split()[1:4]])
        elif line.startswith("f "):
            f.append([int(t.split("/")[0]) - 1 for t in line.split()[1:4]])
    return np.array(v, float), np.array(f, int)


def build_mesh(name: str) -> tuple[trimesh.Trimesh, shapes.Shape]:
    """Stage 1: the object's watertight mesh (O frame, metres) and its shape record."""
    shape = shapes.BUILDERS[name]()
    m = shape.solid.to_mesh64()
    mesh = trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3].astype(float),
                           np.asarray(m.tri_verts).astype(np.int64), process=False)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise RuntimeError(f"{name}: CSG did not produce a watertight, outward-wound solid")
    return mesh, shape


def _hull_piece(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of points as (vertices, outward-wound faces)."""
    hull = ConvexHull(points)
    verts_idx = np.unique(hull.simplices)
    remap = -np.ones(len(points), int)
    remap[verts_idx] = np.arange(len(verts_idx))
    faces = remap[hull.simplices]
    verts = points[verts_idx]
    centre = verts.mean(axis=0)
    for k, (a, b, c) in enumerate(faces):
        n = np.cross(verts[b] - verts[a], verts[c] - verts[a])
        if np.dot(n, verts[a] - centre) < 0:
            faces[k] = (a, c, b)
    return verts, faces


#: relative volume tolerance of the constructive parts' checks (convex; union = solid)
PARTS_VOLUME_RTOL = 1e-6


def constructive_pieces(name: str, shape: shapes.Shape) -> list[tuple[np.ndarray, np.ndarray]]:
    """The convex hulls of a shape's constructive parts, after checking them.

    Each part must be convex (its volume equals its hull's) and the parts'
    union must be the solid (no volume of either outside the other), both to
    :data:`PARTS_VOLUME_RTOL` of the solid's volume.

    Raises
    ------
    RuntimeError
        When a check fails (the shape's parts are wrong).
    """
    from manifold3d import Manifold, OpType  # optional dependency (the models extra): only to regenerate the shipped objects

    tol = PARTS_VOLUME_RTOL * shape.solid.volume()
    pieces = []
    for k, part in enumerate(shape.parts):
        verts = np.asarray(part.to_mesh64().vert_properties)[:, :3].astype(float)
        if abs(ConvexHull(verts).volume - part.volume()) > tol:
            raise RuntimeError(f"{name}: constructive part {k} is not convex")
        pieces.append(_hull_piece(verts))
    union = Manifold.batch_boolean(list(shape.parts), OpType.Add)
    extra, missing = (union - shape.solid).volume(), (shape.solid - union).volume()
    if extra > tol or missing > tol:
        raise RuntimeError(f"{name}: the constructive parts' union differs from the solid "
                           f"(+{extra:.3g} / -{missing:.3g} m^3)")
    return pieces


def decomposition_method(shape: shapes.Shape) -> str:
    """``constructive`` (the shape's parts), ``hull`` (a convex shape) or ``coacd``."""
    if shape.parts:
        return "constructive"
    return "coacd" if shape.concave else "hull"


def decompose(name: str, mesh: trimesh.Trimesh, shape: shapes.Shape) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stage 2: convex pieces (list of (vertices (n, 3), faces (m, 3))), each a convex hull,
    by :func:`decomposition_method`."""
    method = decomposition_method(shape)
    if method == "constructive":
        pieces = constructive_pieces(name, shape)
    elif method == "hull":
        return [_hull_piece(np.asarray(mesh.vertices))]
    else:
        pieces = _coacd_pieces(mesh)
    # Order pieces deterministically (by centroid) so file names are stable.
    pieces.sort(key=lambda p: tuple(np.round(p[0].mean(axis=0), 6)))
    return pieces


def simplified(pieces: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stage 2b: one object's pieces thinned by :func:`ncgrasp.models.objects.simplify.simplify_pieces`
    (:data:`~ncgrasp.models.objects.simplify.PIECE_TOLERANCE`), as (vertices, outward faces)."""
    return [_hull_piece(v) for v in simplify.simplify_pieces([v for v, _ in pieces])]


def _coacd_pieces(mesh: trimesh.Trimesh) -> list[tuple[np.ndarray, np.ndarray]]:
    import coacd  # optional dependency (the models extra): only to regenerate the shipped objects

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)), **COACD_PARAMS)
    return [_hull_piece(np.asarray(v, float)) for v, _ in parts]


def union_volume(pieces: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Volume of the union of convex pieces [m^3] (exact CSG with manifold3d)."""
    from manifold3d import Manifold, OpType  # optional dependency (the models extra): only to regenerate the shipped objects

    solids = [Manifold.hull_points(np.ascontiguousarray(v)) for v, _ in pieces]
    return float(Manifold.batch_boolean(solids, OpType.Add).volume())


def _sdf_text(name: str, info: dict) -> str:
    inertia = info["inertia"]
    collisions = "".join(f"""      <collision name="collision_{k:02d}">
        <geometry>
          <mesh>
            <uri>collision_{k:02d}.obj</uri>
            <drake:declare_convex/>
          </mesh>
        </geometry>
        <drake:proximity_properties>
          <drake:mu_dynamic>{_fmt(MU_DYNAMIC)}</drake:mu_dynamic>
          <drake:mu_static>{_fmt(MU_STATIC)}</drake:mu_static>
        </drake:proximity_properties>
      </collision>
""" for k in range(info["n_pieces"]))
    cx, cy, cz = info["com"]
    return f"""<?xml version="1.0"?>
<!-- Generated by models/objects/generate.py; do not edit by hand.
     density {_fmt(info["density"])} kg/m^3, mass {_fmt(info["mass"])} kg, body frame = mesh frame O. -->
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="{info["model_name"]}">
    <link name="{info["body_name"]}">
      <inertial>
        <pose>{_fmt(cx)} {_fmt(cy)} {_fmt(cz)} 0 0 0</pose>
        <mass>{_fmt(info["mass"])}</mass>
        <inertia>
          <ixx>{_fmt(inertia[0][0])}</ixx><ixy>{_fmt(inertia[0][1])}</ixy><ixz>{_fmt(inertia[0][2])}</ixz>
          <iyy>{_fmt(inertia[1][1])}</iyy><iyz>{_fmt(inertia[1][2])}</iyz>
          <izz>{_fmt(inertia[2][2])}</izz>
        </inertia>
      </inertial>
      <visual name="visual">
        <geometry><mesh><uri>{name}.obj</uri></mesh></geometry>
        <material><diffuse>{_COLORS[name]}</diffuse></material>
      </visual>
{collisions}    </link>
  </model>
</sdf>
"""


_COLORS = {"duck": "0.95 0.8 0.1 1", "bottle": "0.3 0.6 0.9 1", "doralogo": "0.9 0.35 0.2 1",
           "box": "0.7 0.55 0.35 1", "cylinder": "0.5 0.75 0.45 1"}


def _round(x, digits: int = 12):
    """Round floats (nested lists) to `digits` significant digits for stable JSON."""
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_round(v, digits) for v in x]
    return float(f"{float(x):.{digits}g}")


def object_info(name: str, mesh: trimesh.Trimesh, shape: shapes.Shape,
                pieces: list[tuple[np.ndarray, np.ndarray]]) -> dict:
    """Stage 3 data: the object's physical summary (the ``objects.json`` entry)."""
    density = shapes.DENSITIES[name]
    mp = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    mp.density = density
    props = mp.mass_properties
    return {
        "model_name": name,
        "body_name": name,
        "density": density,
        "volume": _round(props.volume),
        "mass": _round(props.mass),
        "com": _round(props.center_mass),
        "inertia": _round(props.inertia),
        "extents": _round(mesh.extents),
        "bounds": _round(mesh.bounds),
        "n_faces": int(len(mesh.faces)),
        "n_pieces": len(pieces),
        "pieces_union_volume": _round(union_volume(pieces)),
        "concave": shape.concave,
        "concavity_probes": _round(shape.probes),
    }


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def generate(out: Path = DEFAULT_OUT, only: list[str] | None = None,
             reuse_pieces_from: Path | None = None) -> dict:
    """Write every object's files under `out` and return the manifest.

    Parameters
    ----------
    out : Path
        Output directory (default: the shipped ``models/objects``).
    only : list of str, optional
        Generate only these objects (``objects.json`` and ``MANIFEST.json``
        keep the other objects' existing entries).
    reuse_pieces_from : Path, optional
        Read the convex pieces from this directory (``<name>/collision_XX.obj``)
        instead of running the decomposition.

    Returns
    -------
    dict
        The manifest written to ``out/MANIFEST.json``.
    """
    out = Path(out)
    selected = list(only) if only else object_names()
    for name in selected:
        if name not in object_names():
            raise ValueError(f"unknown object {name!r}")
    info_path, manifest_path = out / "objects.json", out / "MANIFEST.json"
    infos = json.loads(info_path.read_text()) if (only and info_path.exists()) else {}
    manifest = json.loads(manifest_path.read_text()) if (only and manifest_path.exists()) else {}
    files = manifest.get("files", {})
    methods = manifest.get("decomposition", {})
    for name in selected:
        mesh, shape = build_mesh(name)
        if reuse_pieces_from is not None:
            src = Path(reuse_pieces_from) / name
            pieces = [read_obj(p) for p in sorted(src.glob("collision_*.obj"))]
            if not pieces:
                raise FileNotFoundError(f"no convex pieces in {src}")
        else:
            pieces = simplified(decompose(name, mesh, shape))
        odir = out / name
        tmp = Path(tempfile.mkdtemp(dir=out, prefix=f".{name}."))
        try:
            write_obj(tmp / f"{name}.obj", mesh.vertices, mesh.faces)
            for k, (v, f) in enumerate(pieces):
                write_obj(tmp / f"collision_{k:02d}.obj", v, f)
            # Summaries from the pieces as written (12 significant digits), so
            # that regenerating from committed pieces gives identical bytes.
            pieces = [read_obj(tmp / f"collision_{k:02d}.obj") for k in range(len(pieces))]
            info = object_info(name, mesh, shape, pieces)
            write_atomic(tmp / f"{name}.sdf", _sdf_text(name, info))
            if odir.exists():
                shutil.rmtree(odir)
            os.replace(tmp, odir)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        infos[name] = info
        methods[name] = decomposition_method(shape)
        for key in [k for k in files if k.startswith(f"{name}/")]:
            del files[key]
        for p in sorted(odir.iterdir()):
            files[f"{name}/{p.name}"] = _sha256(p)
    infos = {n: infos[n] for n in object_names() if n in infos}
    write_atomic(info_path, json.dumps(infos, indent=1, sort_keys=True) + "\n")
    manifest = {
        "generator": "models/objects/generate.py",
        "decomposition": {n: methods[n] for n in object_names() if n in methods},
        "coacd_params": COACD_PARAMS,
        "piece_tolerance": simplify.PIECE_TOLERANCE,
        "coacd_version": _version("coacd"),
        "manifold3d_version": _version("manifold3d"),
        "trimesh_version": trimesh.__version__,
        # the thinning's least squares and hulls (stage 2b)
        "scipy_version": _version("scipy"),
        "drake_version": _version("drake"),
        "objects.json": _sha256(info_path),
        "files": dict(sorted(files.items())),
    }
    write_atomic(manifest_path, json.dumps(manifest, indent=1) + "\n")
    return manifest


def _version(dist: str) -> str:
    return version(dist)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Generate the test objects (meshes, convex pieces, SDFs).")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    parser.add_argument("--only", nargs="+", choices=object_names(), help="objects to generate")
    parser.add_argument("--reuse-pieces", type=Path, default=None, metavar="DIR",
                        help="take the convex pieces from DIR/<name>/collision_XX.obj instead of running CoACD")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    manifest = generate(args.out, args.only, args.reuse_pieces)
    print(f"wrote {len(manifest['files'])} files under {args.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
