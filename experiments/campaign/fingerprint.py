"""A campaign's fingerprint: everything that determines its trials' results.

A fingerprint is a JSON-able dict with these parts (docs/reliability.md):

``scenario``
    the station scenario with every ``--set`` override applied
    (``ncgrasp.station.scenario.load_scenario``), without the keys a campaign sets
    per trial (``object_name``, ``planner``, ``seed``, ``grasp_db``);
``trial_function``
    its ``module:function`` path and the sha256 of its module's source file;
``databases``
    per cell ``"object/planner"``: the grasp database's object, planner,
    mesh sha256, grasp count, the sha256 of its grasps (the payload
    checksum stored in the file, independent of timing statistics) and its
    rule (:func:`database_rule`: the NC planner's per-point selection and
    approach-direction bins, from the header);
``code``
    the package version and ``source_sha256``: the sha256 of the installed package's own
    source files, computed at run time from the files that run (:func:`source_digest`:
    every ``.py``, ``.yaml``, ``.sdf``, ``.urdf``, ``.obj``, ``.json`` and ``.xml`` under the
    ``ncgrasp`` package directories, ``__pycache__`` and hidden files aside, their sorted
    relative paths and contents), so it knows the code in a regular (wheel) install as in a
    checkout; plus, where the package runs from a git checkout, the commit (``git_commit``,
    recorded for information: it is not part of the identity, :data:`INFO_KEYS`);
``master_seed``.

:func:`digest` hashes the fingerprint's identity (:func:`identity`: without the
:data:`INFO_KEYS`), so the resume rule keys on ``source_sha256``: a commit that changes no
file keeps the campaign resumable, any edited, added or removed source file does not.

Not part of it: the number of trials (a campaign may be extended with
``--resume``), the workers, executor and time limit (they do not change a
trial's result).  The objects and planners are part of it, through the
``databases`` part, which holds every cell: ``--resume`` must name the same
``--objects`` and ``--planners`` as the run it continues (:func:`cell_mismatch`
words the refusal).

:func:`digest` is the short hash every results-log row carries;
``OUT/campaign.json`` stores the whole fingerprint, so that a refused
``--resume`` can name what differs (:func:`describe_differences`).
"""
from __future__ import annotations

import hashlib
import importlib.util
import inspect
import json
import os
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping, Sequence

from ncgrasp.station.scenario import load_scenario

#: bumped when the fingerprint's layout changes (2: the code part hashes the installed sources)
FINGERPRINT_VERSION = 2

#: the file beside trials.jsonl holding the whole fingerprint
FINGERPRINT_FILE = "campaign.json"

#: hex digits of the hash carried by every row (64 bits)
DIGEST_HEX = 16

#: scenario keys a campaign sets per trial (not part of the fingerprint's scenario)
PER_TRIAL_KEYS = ("object_name", "planner", "seed", "grasp_db")

#: the sub-packages whose directories hold the sources (the root package's own directory
#: contributes only its top-level files: in an editable install it is the tiny namespace/ folder)
_PACKAGES = ("ncgrasp.models", "ncgrasp.planning", "ncgrasp.station", "ncgrasp.experiments")
#: the files that make up the code: what runs, and the models and scenarios it reads
SOURCE_SUFFIXES = (".py", ".yaml", ".sdf", ".urdf", ".obj", ".json", ".xml")
#: fingerprint leaves recorded for information only (not in :func:`identity`, so not in the digest)
INFO_KEYS = {"code": ("git_commit", "source_files")}


def canonical(obj: Any) -> str:
    """The canonical JSON text of ``obj`` (sorted keys, no spaces)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def identity(fingerprint: Mapping[str, Any]) -> dict[str, Any]:
    """The fingerprint without its :data:`INFO_KEYS` (what decides whether two campaigns are one)."""
    out = dict(fingerprint)
    for part, keys in INFO_KEYS.items():
        if isinstance(out.get(part), Mapping):
            out[part] = {k: v for k, v in out[part].items() if k not in keys}
    return out


def digest(fingerprint: Mapping[str, Any]) -> str:
    """The short hash (``DIGEST_HEX`` hex digits of sha256) of a fingerprint's :func:`identity`."""
    return hashlib.sha256(canonical(identity(fingerprint)).encode("utf-8")).hexdigest()[:DIGEST_HEX]


# --------------------------------------------------------------------- parts

def scenario_part(overrides: Sequence[str]) -> dict[str, Any]:
    """The resolved scenario (defaults + overrides) without the per-trial keys.

    Raises
    ------
    ncgrasp.station.scenario.ScenarioError
        For an unknown key, a wrong type or a value outside its range.
    """
    tree = load_scenario(None, list(overrides)).to_dict()
    for key in PER_TRIAL_KEYS:
        tree.pop(key, None)
    return tree


def trial_function_part(path: str, fn: Any) -> dict[str, Any]:
    """``{"path", "source_sha256"}`` of a resolved trial function."""
    sha = None
    try:
        source = inspect.getsourcefile(inspect.unwrap(fn))
    except TypeError:
        source = None
    if source is not None and Path(source).is_file():
        sha = hashlib.sha256(Path(source).read_bytes()).hexdigest()
    return {"path": path, "source_sha256": sha}


def database_part(db: Any) -> dict[str, Any]:
    """Identity of one ``ncgrasp.planning.grasp.database.GraspDatabase`` (content hashes, no timings)."""
    header = db.to_json()["header"]
    return {"object": header["object"], "planner": header["planner"], "mesh_sha256": header["mesh_sha256"],
            "n_grasps": header["n_grasps"], "payload_sha256": header["payload_sha256"],
            "rule": database_rule(header)}


def database_rule(header: Mapping[str, Any]) -> dict[str, Any]:
    """How a database chose its grasps, from its header's planner parameters: the planner and, for
    the NC planner, the per-point selection and its approach-direction bins (1 = one grasp per point)."""
    pp = (header.get("planner_params") or {}).get("planner") or {}
    rule = {"planner": header.get("planner")}
    if "selection" in pp:
        rule.update(selection=pp["selection"], approach_bins=int(pp.get("approach_bins", 1)),
                    placement_tries=pp.get("placement_tries"))
    return rule


def _git(root: Path, *args: str) -> str | None:
    try:
        proc = subprocess.run(["git", "-C", str(root), *args], capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.decode("utf-8", "replace") if proc.returncode == 0 else None


def _package_dirs() -> list[tuple[str, Path, bool]]:
    """``(relative prefix, directory, recursive)`` of the installed package's source directories."""
    roots = [("ncgrasp", Path(p), False) for p in importlib.util.find_spec("ncgrasp").submodule_search_locations]
    subs = []
    for name in _PACKAGES:
        spec = importlib.util.find_spec(name)  # imports only the root package
        subs += [(name.replace(".", "/"), Path(p), True) for p in spec.submodule_search_locations]
    return roots + subs


def source_files() -> list[tuple[str, Path]]:
    """``(relative path, file)`` of every source file of the installed package, sorted by path.

    Relative paths read ``ncgrasp/<sub-package>/...`` whatever the install (wheel or
    editable), so the same tree gives the same list."""
    found: dict[str, Path] = {}
    for prefix, root, recursive in _package_dirs():
        if not root.is_dir():
            continue
        walk = os.walk(root) if recursive else [(str(root), [], [p.name for p in root.iterdir()])]
        for folder, dirs, names in walk:
            dirs[:] = sorted(d for d in dirs if d != "__pycache__" and not d.startswith("."))
            for name in names:
                path = Path(folder) / name
                if name.startswith(".") or not name.endswith(SOURCE_SUFFIXES) or not path.is_file():
                    continue
                found[f"{prefix}/{path.relative_to(root).as_posix()}"] = path
    return sorted(found.items())


def source_digest() -> tuple[str, int]:
    """(sha256 of the installed package's source files, their number): every relative path
    and content, in sorted order (:func:`source_files`)."""
    h = hashlib.sha256()
    files = source_files()
    for rel, path in files:
        data = path.read_bytes()
        h.update(rel.encode("utf-8") + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest(), len(files)


def _git_commit() -> str | None:
    """The commit of the git checkout the package runs from (its sources tracked there), else None."""
    here = Path(importlib.util.find_spec("ncgrasp.experiments").submodule_search_locations[0]).resolve()
    probe = here / "__init__.py"
    top = _git(here, "rev-parse", "--show-toplevel")
    if top is None or _git(here, "ls-files", "--error-unmatch", str(probe)) is None:
        return None
    return (_git(Path(top.strip()), "rev-parse", "HEAD") or "").strip() or None


def code_part() -> dict[str, Any]:
    """The code that runs: package version, ``source_sha256`` of the installed sources (with
    ``source_files``, their number) and, in a git checkout, ``git_commit`` (information only)."""
    try:
        version = metadata.version("ncgrasp")
    except metadata.PackageNotFoundError:
        version = None
    sha, n = source_digest()
    return {"package": "ncgrasp", "version": version, "source_sha256": sha, "source_files": n,
            "git_commit": _git_commit()}


def make_fingerprint(scenario: Mapping[str, Any], trial_function: Mapping[str, Any],
                     databases: Mapping[str, Any], code: Mapping[str, Any], master_seed: int) -> dict[str, Any]:
    """Assemble a fingerprint from its parts (see the module docstring)."""
    return {"version": FINGERPRINT_VERSION, "scenario": dict(scenario), "trial_function": dict(trial_function),
            "databases": {k: dict(v) for k, v in sorted(databases.items())}, "code": dict(code),
            "master_seed": int(master_seed)}


# --------------------------------------------------------------- comparison

def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(obj, Mapping) and obj:
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): obj}


def _show(v: Any) -> str:
    if v is _ABSENT:
        return "absent"
    s = json.dumps(v) if not isinstance(v, str) else v
    return s if len(s) <= 24 else s[:12] + "..."


_ABSENT = object()


def differences(old: Mapping[str, Any], new: Mapping[str, Any],
                parts: Sequence[str] | None = None) -> list[str]:
    """``"key (old -> new)"`` for every leaf that differs (``parts``: compare only these top keys)."""
    old, new = identity(old), identity(new)
    if parts is not None:
        old = {k: old.get(k) for k in parts}
        new = {k: new.get(k) for k in parts}
    a, b = _flatten(old), _flatten(new)
    out = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key, _ABSENT), b.get(key, _ABSENT)
        if va != vb:
            out.append(f"{key} ({_show(va)} -> {_show(vb)})")
    return out


def cell_mismatch(old: Mapping[str, Any], new: Mapping[str, Any]) -> str | None:
    """When two fingerprints differ only in which cells (``"object/planner"``) their
    ``databases`` part holds, the sentence that says so; otherwise None."""
    old_cells, new_cells = set(old.get("databases") or {}), set(new.get("databases") or {})
    if old_cells == new_cells:
        return None
    common = old_cells & new_cells

    def on_common_cells(fp: Mapping[str, Any]) -> dict[str, Any]:
        return {**fp, "databases": {c: fp["databases"][c] for c in common}}

    if differences(on_common_cells(old), on_common_cells(new)):
        return None
    return (f"its cells are {', '.join(sorted(old_cells))}, this campaign's {', '.join(sorted(new_cells))} "
            "(the fingerprint holds every cell's database): resume with the same --objects and --planners")


def describe_differences(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 3,
                         parts: Sequence[str] | None = None) -> str:
    """The first ``limit`` differences on one line (``"a (1 -> 2), b (x -> y) and 4 more"``)."""
    diffs = differences(old, new, parts)
    if not diffs:
        return "nothing (same fingerprint)"
    text = ", ".join(diffs[:limit])
    return text + (f" and {len(diffs) - limit} more" if len(diffs) > limit else "")
