"""``python -m ncgrasp.models.objects``: print the shipped objects' sizes and masses (from objects.json)."""
from __future__ import annotations

import sys

from ncgrasp.models.objects import collision_paths, info, names


def _faces(path) -> int:
    """Triangles of an OBJ file (its ``f`` lines)."""
    return sum(1 for line in path.read_text(encoding="utf-8").splitlines() if line.startswith("f "))


def table() -> str:
    """A Markdown table: size (bounding box, mm), volume, density, mass, faces, convex pieces, their
    triangles and their union's volume."""
    rows = ["| object | size x × y × z (mm) | volume (cm³) | density (kg/m³) | mass (g) | faces | convex pieces "
            "| pieces' faces | pieces' volume (cm³) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name in names():
        i = info(name)
        size = " × ".join(f"{1000 * e:.0f}" for e in i.extents)
        rows.append(f"| {name} | {size} | {1e6 * i.volume:.1f} | {i.density:.0f} | {1000 * i.mass:.1f} "
                    f"| {i.n_faces} | {i.n_pieces} | {sum(_faces(p) for p in collision_paths(name))} "
                    f"| {1e6 * i.pieces_union_volume:.1f} |")
    return "\n".join(rows)


if __name__ == "__main__":  # pragma: no cover
    print(table())
    sys.exit(0)
