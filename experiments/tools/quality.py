"""``ncgrasp quality --input FILE``: standard and NC (expanded-cone) metrics of grasps.

Input: JSON Lines (one grasp object per line; blank lines are skipped) or a
file holding one JSON object (may span several lines)::

    {"contacts": [{"point": [x, y, z], "normal": [outward unit normal],
                   "tangent": [optional u], "curvature": [optional kappa_0..kappa_{m-1}]}, ...],
     "mu": 0.5, "k": 0.005, "edges": 8, "torque_scale": 1.0, "com": [x, y, z]}

``mu``, ``k``, ``edges``, ``torque_scale`` and ``com`` are optional per grasp
and fall back to the command-line flags (per-grasp values win).
``--object NAME|MESH`` takes the centre of mass and the torque scale λ from a
shipped object or a mesh file: λ = its largest centre-of-mass-to-vertex
distance (:func:`ncgrasp.planning.metric.quality.object_torque_scale`, what the planners
use); without it λ is ``--torque-scale`` (default 1 m, the paper's 2-D examples). 2D grasps use
2-vectors and two curvature values (edge +u, edge -u). A normal within 1 % of
unit length is normalized; anything else is an error. Unknown keys are errors.

Output: one JSON line per grasp, in input order, to stdout or ``--output``::

    {"standard": {"ferrari_canny_l1", "ferrari_canny_linf", "gws_volume", "force_closure", "status"},
     "expanded": {...same keys}, "torque_scale": lambda (m) the grasp was evaluated with}

``--workers N`` evaluates with N processes (``auto``, the default, uses every
core once the input has at least :data:`AUTO_PARALLEL_MIN` grasps, else 1).
Bad input (unreadable file, empty file, invalid JSON, missing field, NaN,
wrong vector length, a number outside its range, ...) is reported as one line
naming the problem and its line number, exit status 2; nothing is written to
``--output`` then (it is checked before the input is read, and written
atomically).  Ranges: every number's magnitude at most :data:`MAX_MAGNITUDE`
(SI units), ``mu`` in [0, :data:`MAX_MU`], ``torque_scale`` at least
:data:`MIN_TORQUE_SCALE`, ``edges`` in [3, 64]; and a grasp whose L-infinity
metric would examine more than ``ncgrasp.planning.metric.wrench_space.MAX_LINF_CANDIDATES``
face combinations (e.g. 4 contacts x 32 edges) is refused with its estimate.
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from ncgrasp.experiments.errors import UsageError, check_output_file
from ncgrasp.experiments.options import count_option, path_option
from ncgrasp.models.fileio import write_atomic
from ncgrasp.planning.grasp.database_cache import resolve_object
from ncgrasp.planning.grasp.mesh_checks import MeshError
from ncgrasp.planning.metric.friction import DEFAULT_EDGES_3D, MAX_EDGES_3D, MIN_EDGES_3D
from ncgrasp.planning.metric.quality import Contact, DEFAULT_K, DEFAULT_MU, DEFAULT_TORQUE_SCALE, Grasp, MetricParams, evaluate_batch, object_torque_scale
from ncgrasp.planning.metric.wrench_space import MAX_LINF_CANDIDATES, linf_candidates

#: grasps from which ``--workers auto`` starts a process pool
AUTO_PARALLEL_MIN = 200
#: largest accepted ``--workers``
MAX_WORKERS = 256
_GRASP_KEYS = {"contacts", "mu", "k", "edges", "torque_scale", "com"}
_CONTACT_KEYS = {"point", "normal", "tangent", "curvature"}
_NORMAL_SLACK = 0.01
#: largest accepted magnitude of any number in a grasp (m, 1/m, ...): far beyond any
#: graspable object, far below where squares and determinants overflow
MAX_MAGNITUDE = 1e6
#: friction coefficients above this are not physical
MAX_MU = 5.0
#: smallest torque scale lambda (m): torques / lambda must not overflow
MIN_TORQUE_SCALE = 1e-6


def add_arguments(parser) -> None:
    path_option(parser, "--input", role="input", node="file", holds="grasps", required=True, metavar="FILE",
                help="grasps as JSON Lines or one JSON object")
    path_option(parser, "--output", role="output", node="file", holds="grasps", metavar="FILE",
                help="write the JSON lines here instead of stdout")
    parser.add_argument("--mu", type=float, default=DEFAULT_MU, help=f"friction coefficient (default {DEFAULT_MU})")
    parser.add_argument("--k", type=float, default=DEFAULT_K,
                        help=f"cone expansion gain k, m: zeta = k max(kappa, 0) (default {DEFAULT_K})")
    count_option(parser, "--edges", low=MIN_EDGES_3D, high=MAX_EDGES_3D, default=DEFAULT_EDGES_3D,
                 help=f"friction pyramid edges in 3D (default {DEFAULT_EDGES_3D}; 2D always uses 2)")
    parser.add_argument("--torque-scale", type=float, default=DEFAULT_TORQUE_SCALE,
                        help=f"torque scale lambda, m: torque / lambda (default {DEFAULT_TORQUE_SCALE})")
    parser.add_argument("--com", type=float, nargs="+", metavar="X",
                        help="centre of mass (torque reference), 2 or 3 numbers (default: origin)")
    path_option(parser, "--object", role="input", node="file", holds="mesh", objects=True, metavar="NAME|MESH",
                        help="take the centre of mass and lambda (its largest centre-of-mass-to-vertex distance) "
                             "from a shipped object or a mesh file (overrides --com and --torque-scale)")
    count_option(parser, "--workers", low=1, high=MAX_WORKERS, words=("auto",), default="auto",
                 help=f"processes, or 'auto' (all cores from {AUTO_PARALLEL_MIN} grasps)")


# ------------------------------------------------------------------ parsing

class _Bad(Exception):
    """A problem in one grasp; the caller adds the line number."""


def _number(x, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _Bad(f"{what} must be a number, got {json.dumps(x)}")
    if not math.isfinite(x):
        raise _Bad(f"{what} must be finite, got {x}")
    if abs(x) > MAX_MAGNITUDE:
        raise _Bad(f"{what} = {x:g} is out of range (magnitude at most {MAX_MAGNITUDE:g})")
    return float(x)


def _vector(x, what: str, length: int | None = None, lengths=(2, 3)) -> list[float]:
    if not isinstance(x, list):
        raise _Bad(f"{what} must be a list of numbers, got {json.dumps(x)}")
    v = [_number(e, f"{what}[{i}]") for i, e in enumerate(x)]
    if length is not None and len(v) != length:
        raise _Bad(f"{what} must have {length} numbers (like the contact points), got {len(v)}")
    if length is None and len(v) not in lengths:
        raise _Bad(f"{what} must have 2 or 3 numbers, got {len(v)}")
    return v


def _check_keys(obj: dict, allowed: set, what: str) -> None:
    extra = sorted(set(obj) - allowed)
    if extra:
        raise _Bad(f"{what}: unknown key {extra[0]!r} (allowed: {', '.join(sorted(allowed))})")


def parse_grasp(obj, defaults: dict):
    """Build (Grasp, MetricParams) from one decoded JSON object; raises _Bad."""
    if not isinstance(obj, dict):
        raise _Bad(f"a grasp must be a JSON object, got {type(obj).__name__}")
    _check_keys(obj, _GRASP_KEYS, "grasp")
    if "contacts" not in obj:
        raise _Bad("missing field 'contacts'")
    contacts_in = obj["contacts"]
    if not isinstance(contacts_in, list):
        raise _Bad("'contacts' must be a list")
    params = _grasp_params(obj, defaults)
    dim = None  # set by the first contact's point: every vector has its length
    contacts = []
    for i, c in enumerate(contacts_in):
        contact, dim = _parse_contact(c, f"contact {i}", dim, params)
        contacts.append(contact)
    com = obj.get("com", defaults.get("com"))
    if com is not None:
        com = _vector(com, "'com'", length=dim)
    try:
        grasp = Grasp(tuple(contacts), com=com if com is not None or dim is None else [0.0] * dim)
    except ValueError as exc:
        raise _Bad(str(exc)) from None
    _check_cost(len(contacts), dim, params)
    return grasp, params


def _grasp_params(obj: dict, defaults: dict):
    """The grasp's MetricParams: ``defaults`` with the grasp's own mu, k, torque_scale, edges."""
    settings = dict(defaults)
    for key in ("mu", "k", "torque_scale"):
        if key in obj:
            settings[key] = _number(obj[key], f"'{key}'")
    if "edges" in obj:
        e = obj["edges"]
        if isinstance(e, bool) or not isinstance(e, int):
            raise _Bad(f"'edges' must be an integer, got {json.dumps(e)}")
        settings["edges"] = e
    try:
        return checked_params(settings)
    except ValueError as exc:
        raise _Bad(str(exc)) from None


def _parse_contact(c, what: str, dim: int | None, params):
    """(Contact, its dimension) from one decoded contact; ``dim``: the previous contacts' (or None)."""
    if not isinstance(c, dict):
        raise _Bad(f"{what} must be a JSON object")
    _check_keys(c, _CONTACT_KEYS, what)
    for key in ("point", "normal"):
        if key not in c:
            raise _Bad(f"{what}: missing field '{key}'")
    p = _vector(c["point"], f"{what} 'point'", length=dim)
    dim = len(p)
    n = _vector(c["normal"], f"{what} 'normal'", length=dim)
    norm = math.sqrt(sum(x * x for x in n))
    if abs(norm - 1.0) > _NORMAL_SLACK:
        raise _Bad(f"{what} 'normal' must be a unit vector, got norm {norm:.6g}")
    n = [x / norm for x in n]
    u = _vector(c["tangent"], f"{what} 'tangent'", length=dim) if c.get("tangent") is not None else None
    kap = None
    if c.get("curvature") is not None:
        kap = _vector(c["curvature"], f"{what} 'curvature'", lengths=range(0, 10**9))
        m = params.edges_for(dim)
        if len(kap) != m:
            raise _Bad(f"{what} 'curvature' must have {m} values (one per cone edge), got {len(kap)}")
    try:
        return Contact(p, n, tangent=u, curvature=kap), dim
    except ValueError as exc:
        raise _Bad(f"{what}: {exc}") from None


def checked_params(settings: dict):
    """:class:`MetricParams` from ``settings`` with this command's ranges; raises ValueError."""
    if not 0.0 <= settings["mu"] <= MAX_MU:
        raise ValueError(f"mu must be in [0, {MAX_MU:g}], got {settings['mu']}")
    if not MIN_TORQUE_SCALE <= settings["torque_scale"] <= MAX_MAGNITUDE:
        raise ValueError(f"torque_scale must be in [{MIN_TORQUE_SCALE:g}, {MAX_MAGNITUDE:g}] m, "
                         f"got {settings['torque_scale']}")
    if not 0.0 <= settings["k"] <= MAX_MAGNITUDE:
        raise ValueError(f"k must be in [0, {MAX_MAGNITUDE:g}] m, got {settings['k']}")
    return MetricParams(mu=settings["mu"], k=settings["k"], edges=settings["edges"],
                        torque_scale=settings["torque_scale"])


def _check_cost(n_contacts: int, dim: int | None, params) -> None:
    """Refuse a grasp whose L-infinity facet enumeration would take minutes."""
    if dim is None or n_contacts == 0:
        return
    m = params.edges_for(dim)
    cost = linf_candidates([m] * n_contacts, planar=dim == 2)
    if cost > MAX_LINF_CANDIDATES:
        raise _Bad(f"{n_contacts} contacts x {m} edges: the L-infinity metric would examine {cost:,} "
                   f"face combinations (limit {MAX_LINF_CANDIDATES:,}, about 3 contacts x 64 edges); use fewer edges")


def read_grasps(path: str, defaults: dict):
    """Parse FILE into lists of grasps and params; raises UsageError naming the problem."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UsageError(f"cannot read {path}: no such file") from None
    except IsADirectoryError:
        raise UsageError(f"cannot read {path}: is a directory") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"cannot read {path}: {getattr(exc, 'strerror', None) or exc}") from None
    if not text.strip():
        raise UsageError(f"{path} is empty (expected JSON Lines or one JSON object)")
    records: list[tuple[int, object]] = []
    try:
        whole = json.loads(text)
    except json.JSONDecodeError:
        whole = None
    single = isinstance(whole, dict) and len(text.strip().splitlines()) > 1
    if single:
        records = [(0, whole)]
    else:
        for i, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                records.append((i, json.loads(line)))
            except json.JSONDecodeError as exc:
                raise UsageError(f"{path} line {i}: invalid JSON: {exc.msg} (column {exc.colno})") from None
    grasps, params = [], []
    for line_no, obj in records:
        try:
            g, p = parse_grasp(obj, defaults)
        except _Bad as exc:
            where = "(the grasp)" if single else f"line {line_no}"
            raise UsageError(f"{path} {where}: {exc}") from None
        grasps.append(g)
        params.append(p)
    return grasps, params


def _workers(value: str, n: int) -> int:
    if value == "auto":
        return (os.cpu_count() or 1) if n >= AUTO_PARALLEL_MIN else 1
    try:
        w = int(value)
    except ValueError:
        raise UsageError(f"--workers must be an integer >= 1 or 'auto', got {value!r}") from None
    if not 1 <= w <= MAX_WORKERS:
        raise UsageError(f"--workers must be in [1, {MAX_WORKERS}], got {w}")
    return w


def check_workers(value: str) -> str:
    """Validate a ``--workers`` value (``auto`` or an integer in [1, MAX_WORKERS]); returns it."""
    _workers(value, 0)
    return value


def _object_defaults(object_or_mesh: str) -> dict:
    """``{"com", "torque_scale"}`` of a shipped object or a mesh file (UsageError if bad)."""
    try:
        obj = resolve_object(object_or_mesh)
    except MeshError as exc:
        raise UsageError(f"--object: {exc}") from None
    return {"com": [float(x) for x in obj.com],
            "torque_scale": object_torque_scale(obj.mesh.vertices, obj.com)}


def run(args) -> int:
    for name in ("mu", "k", "torque_scale"):
        v = getattr(args, name)
        if not math.isfinite(v):
            raise UsageError(f"--{name.replace('_', '-')} must be finite, got {v}")
    if args.com is not None and len(args.com) not in (2, 3):
        raise UsageError(f"--com needs 2 or 3 numbers, got {len(args.com)}")
    if args.com is not None and not all(math.isfinite(x) for x in args.com):
        raise UsageError("--com must be finite")
    if args.com is not None and not all(abs(x) <= MAX_MAGNITUDE for x in args.com):
        raise UsageError(f"--com: coordinates must have magnitude at most {MAX_MAGNITUDE:g}")
    defaults = {"mu": args.mu, "k": args.k, "edges": args.edges, "torque_scale": args.torque_scale,
                "com": None if args.com is None else list(args.com)}
    if getattr(args, "object", None) is not None:
        defaults.update(_object_defaults(args.object))
    try:
        checked_params(defaults)
    except ValueError as exc:
        raise UsageError(f"bad option: {exc}") from None
    check_workers(args.workers)
    if args.output is not None:
        check_output_file(args.output, "--output")
    grasps, params = read_grasps(args.input, defaults)
    workers = _workers(args.workers, len(grasps))
    try:
        results = evaluate_batch(grasps, params, workers=workers)
    except ValueError as exc:  # e.g. a dimension mismatch between a grasp and --com
        raise UsageError(str(exc)) from None
    text = "".join(json.dumps({**r.to_dict(), "torque_scale": p.torque_scale}) + "\n"
                   for r, p in zip(results, params))
    if args.output is None:
        sys.stdout.write(text)
    else:
        write_atomic(Path(args.output), text)
    return 0
