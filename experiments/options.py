"""Option kinds: every value-taking option of the ``ncgrasp`` command line says what it is,
once, where it is declared.

A subcommand declares its options with these helpers instead of ``parser.add_argument``
when the value is one of the kinds below; each helper attaches its check as the option's
argparse ``type`` / ``action`` (so a bad value is one line ``ncgrasp CMD: error: argument
--X: ...`` and exit status 2 while the arguments are parsed, before any work) and records
the kind on the argparse action (:func:`kind_of`):

``path_option``
    a file or directory (:class:`PathKind`): an input (must exist and be readable: a
    regular file, or a directory), an output (must not be a directory for a file, a file
    for a directory, a device or a symbolic link; its nearest existing directory must be
    writable; nothing is created by the check) or an ``update`` (a file read, then
    rewritten: both rules).  ``holds`` names what it holds (:data:`CONTENTS`), which the
    command checks before any work.  ``nargs="+"`` makes it a list too.
``count_option``
    an integer with bounds (:class:`CountKind`), stated in ``--help``.
``seed_option`` / ``seeds_option``
    a seed, an integer in [0, 2^32) (:data:`ncgrasp.experiments.errors.SEED_LIMIT`); a list
    of seeds ``0,3,7`` or ranges ``0-49``, at most :data:`MAX_SEEDS`, none twice.
``list_option``
    a list (:class:`ListKind`): ``nargs="+"`` items or one comma-separated value; an item
    may not be given twice, at most ``max_items`` of them.

``tests/test_cli_bad_inputs.py`` walks the parser of every subcommand and generates its
bad-input cases from these kinds, so a new subcommand is covered when it declares its
options with them; :func:`bounds_markdown` is the bounds table of docs/reliability.md.
"""
from __future__ import annotations

import argparse
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

from ncgrasp.experiments.errors import (SEED_LIMIT, UsageError, check_output_dir, check_output_file,
                                        check_seed)

__all__ = ["MAX_GRASPS", "MAX_REPEATS", "MAX_WORKERS", "PathKind", "CountKind", "SeedKind", "ListKind", "OptionKind", "CONTENTS", "MAX_SEEDS", "MAX_LIST",
           "path_option", "count_option", "seed_option", "seeds_option", "list_option", "kind_of",
           "iter_options", "bounds_markdown", "check_input_file", "check_input_dir", "check_input_file_or_dir"]

#: the most seeds a seed list may name (one trial or estimate each)
MAX_SEEDS = 10_000
#: the most grasps a planner run or a database may hold (as ``selection.database_grasps``)
MAX_GRASPS = 10_000
#: the most repeats of a timing and the most worker processes
MAX_REPEATS = 100
MAX_WORKERS = 256
#: the most items of any other list option
MAX_LIST = 1000

#: what a path holds -> (the file inside a directory that holds it, or None; its format).
#: Formats: ``jsonl``, ``json``, ``yaml``, ``markdown``, ``results-md`` (a results file and
#: its ``.md.json`` sidecar), ``mesh``, ``html``, ``any`` (an output directory of reports).
CONTENTS: dict[str, tuple[str | None, str]] = {
    "grasps": (None, "jsonl"),                       # ncgrasp quality --input
    "grasp-db": (None, "json"),                      # a grasp database file
    "grasp-db-dir": ("{object}-{planner}.json", "json"),  # table2 --grasp-db-dir
    "campaign": ("trials.jsonl", "jsonl"),           # a table2 --out directory (its log)
    "campaign-summary": ("summary.json", "json"),    # a table2 --out directory (its summary)
    "hold-run": ("hold.jsonl", "jsonl"),             # a hold-test --out directory
    "lift-run": ("lift.jsonl", "jsonl"),             # a lift-test --out directory
    "results-md": (None, "results-md"),              # OUT/NAME.md + NAME.md.json
    "markdown": (None, "markdown"),                  # a docs page
    "scenario": (None, "yaml"),                      # a partial scenario YAML
    "mesh": (None, "mesh"),                          # a mesh file (or a shipped object's name)
    "json": (None, "json"),                          # any JSON output file
    "html": (None, "html"),
    "reports": (None, "any"),                        # an output directory of reports
}


@dataclass(frozen=True)
class PathKind:
    """A path option. ``role``: ``"input"``, ``"output"`` or ``"update"``; ``node``: ``"file"``,
    ``"dir"`` or, for an input, ``"any"`` (a directory or the file it holds); ``holds``: a :data:`CONTENTS` key; ``objects``: a shipped object's name is
    accepted instead of a path (``plan --object``)."""

    role: str
    node: str
    holds: str
    objects: bool = False


@dataclass(frozen=True)
class CountKind:
    """An integer in ``[low, high]`` (``words``: other accepted values, e.g. ``auto``)."""

    low: int
    high: int
    words: tuple[str, ...] = ()


@dataclass(frozen=True)
class SeedKind:
    """A seed: an integer in [0, 2^32)."""

    low: int = 0
    high: int = SEED_LIMIT - 1


@dataclass(frozen=True)
class ListKind:
    """A list: ``sep`` None for ``nargs="+"`` items, else one value split at ``sep``; ``item``
    names what an item is (``object``, ``planner``, ``seed``, ``path``, ``count``, ``name``)."""

    item: str
    sep: str | None = None
    max_items: int = MAX_LIST
    example: str | None = None


@dataclass(frozen=True)
class OptionKind:
    """Everything declared about one option (a list of paths has ``path`` and ``items``)."""

    path: PathKind | None = None
    count: CountKind | None = None
    seed: SeedKind | None = None
    items: ListKind | None = None


_ATTR = "ncgrasp_kind"


def kind_of(action: argparse.Action) -> OptionKind | None:
    """The kind an option was declared with (None for a plain ``add_argument``)."""
    return getattr(action, _ATTR, None)


def _declare(action: argparse.Action, kind: OptionKind) -> argparse.Action:
    setattr(action, _ATTR, kind)
    return action


def _with_bounds(help_text: str | None, bounds: str) -> str:
    return bounds if not help_text else f"{help_text.rstrip()} ({bounds})"


# ------------------------------------------------------------------ paths

def _lmode(path: Path) -> int | None:
    try:
        return os.lstat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None


def check_input_file(value, what: str = "input") -> Path:
    """An existing, readable regular file (a symbolic link to one is fine), else :class:`UsageError`."""
    path = Path(value)
    if str(value) == "":
        raise UsageError(f"{what}: an empty path")
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        broken = _lmode(path) is not None
        raise UsageError(f"{path}: {'a broken symbolic link' if broken else 'no such file'}") from None
    except NotADirectoryError:
        raise UsageError(f"{path}: no such file (a parent is not a directory)") from None
    if stat.S_ISDIR(mode):
        raise UsageError(f"{path} is a directory, not a file")
    if not stat.S_ISREG(mode):
        raise UsageError(f"{path} is not a regular file (a device or pipe?)")
    if not os.access(path, os.R_OK):
        raise UsageError(f"{path}: not readable")
    return path


def check_input_dir(value, what: str = "input") -> Path:
    """An existing, readable directory, else :class:`UsageError`."""
    path = Path(value)
    if str(value) == "":
        raise UsageError(f"{what}: an empty path")
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        broken = _lmode(path) is not None
        raise UsageError(f"{path}: {'a broken symbolic link' if broken else 'no such directory'}") from None
    except NotADirectoryError:
        raise UsageError(f"{path}: no such directory (a parent is not a directory)") from None
    if not stat.S_ISDIR(mode):
        raise UsageError(f"{path} is not a directory")
    if not os.access(path, os.R_OK | os.X_OK):
        raise UsageError(f"{path}: not readable")
    return path


def check_input_file_or_dir(value, what: str = "input") -> Path:
    """An existing regular file or directory (e.g. a campaign directory or its log), else :class:`UsageError`."""
    path = Path(value)
    if path.is_dir():
        return check_input_dir(path, what)
    if not path.exists() and not path.is_symlink():
        raise UsageError(f"{path}: no such file or directory")
    return check_input_file(path, what)


def _check_update_file(value, what: str) -> Path:
    """A file read, then rewritten (a docs page): absent, or a readable regular file (not a
    symbolic link), in a directory it can be written in."""
    path = Path(value)
    if path.exists() and not path.is_symlink():
        check_input_file(path, what)
    return check_output_file(path, what)


def _path_checker(kind: PathKind, what: str) -> Callable[[str], object]:
    checks = {("input", "file"): check_input_file, ("input", "dir"): check_input_dir,
              ("output", "file"): check_output_file, ("output", "dir"): check_output_dir,
              ("update", "file"): _check_update_file, ("update", "dir"): check_output_dir,
              ("input", "any"): check_input_file_or_dir}
    check = checks[(kind.role, kind.node)]

    def parse(text: str):
        if kind.objects and _is_object_name(text):
            return text
        try:
            path = check(text, what)
        except UsageError as exc:  # argparse names the option itself ("argument --out: ...")
            msg = str(exc)
            for prefix in (f"{what} ", f"{what}: "):
                msg = msg[len(prefix):] if msg.startswith(prefix) else msg
            raise argparse.ArgumentTypeError(msg) from None
        return str(path) if kind.objects else path
    return parse


def _is_object_name(text: str) -> bool:
    import ncgrasp.models.objects as mo  # the shipped objects' list reads a JSON file: only when asked

    return text in mo.names()


_ROLES = {("input", "file"), ("input", "dir"), ("input", "any"), ("output", "file"), ("output", "dir"),
          ("update", "file")}


def path_option(parser, *flags: str, role: str, node: str, holds: str, objects: bool = False,
                **kw) -> argparse.Action:
    """``parser.add_argument(*flags, **kw)`` for a path of :class:`PathKind` (``role``,
    ``node``, ``holds``); the value is a :class:`~pathlib.Path` (a ``str`` with ``objects``).
    ``nargs="+"`` also makes it a list whose items must differ (as resolved paths)."""
    if (role, node) not in _ROLES or holds not in CONTENTS:
        raise ValueError(f"bad path kind {role!r}, {node!r}, {holds!r}")
    kind = PathKind(role, node, holds, objects)
    what = flags[0] if flags[0].startswith("-") else kw.get("metavar", flags[0])
    items = None
    if kw.get("nargs") in ("+", "*"):
        items = ListKind("path", None, kw.pop("max_items", MAX_LIST))
        kw["action"] = _unique_action(items, key=_path_key)
    action = parser.add_argument(*flags, type=_path_checker(kind, what), **kw)
    return _declare(action, OptionKind(path=kind, items=items))


def _path_key(value) -> str:
    return os.path.realpath(str(value))


# ------------------------------------------------------------------ numbers

def _count_type(kind: CountKind) -> Callable[[str], object]:
    alt = "".join(f" or {w!r}" for w in kind.words)

    def parse(text: str):
        if text in kind.words:
            return text
        try:
            value = int(str(text).strip(), 10)
        except ValueError:
            value = None
        if value is None or not kind.low <= value <= kind.high:
            raise argparse.ArgumentTypeError(f"must be an integer in [{kind.low}, {kind.high}]{alt}, got {text!r}")
        return value
    return parse


def count_option(parser, *flags: str, low: int, high: int, words: Sequence[str] = (), **kw) -> argparse.Action:
    """An integer option in ``[low, high]`` (``words``: other accepted strings); the bounds
    are appended to its help.  With ``nargs``, every item is bounded and none may repeat."""
    kind = CountKind(int(low), int(high), tuple(words))
    kw["help"] = _with_bounds(kw.get("help"), f"{low} to {high}" + "".join(f" or {w}" for w in words))
    items = None
    if kw.get("nargs") in ("+", "*"):
        items = ListKind("count", None, kw.pop("max_items", MAX_LIST))
        kw["action"] = _unique_action(items)
    action = parser.add_argument(*flags, type=_count_type(kind), **kw)
    return _declare(action, OptionKind(count=kind, items=items))


def _seed_type(text: str) -> int:
    try:
        return check_seed(text, "a seed")
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def seed_option(parser, *flags: str, **kw) -> argparse.Action:
    """A seed option: an integer in [0, 2^32)."""
    action = parser.add_argument(*flags, type=_seed_type, **kw)
    return _declare(action, OptionKind(seed=SeedKind()))


def parse_seeds(text: str, max_items: int = MAX_SEEDS) -> list[int]:
    """``"0-49"``, ``"0,3,7"`` or a mix (``"0-9,20"``) -> the seeds in the given order.

    Raises :class:`UsageError` for a malformed item, a seed outside [0, 2^32), a seed given
    twice (also by overlapping ranges) or more than ``max_items`` seeds."""
    seeds: list[int] = []
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        lo_text, dash, hi_text = part.partition("-")
        if dash and lo_text.strip():
            lo, hi = check_seed(lo_text, "a seed"), check_seed(hi_text, "a seed")
            if hi < lo:
                raise UsageError(f"the range {part!r} ends before it starts")
            if len(seeds) + hi - lo + 1 > max_items:
                raise UsageError(f"at most {max_items} seeds, got more in {text!r}")
            seeds.extend(range(lo, hi + 1))
        else:
            seeds.append(check_seed(part, "a seed"))
        if len(seeds) > max_items:
            raise UsageError(f"at most {max_items} seeds, got more in {text!r}")
    if not seeds:
        raise UsageError(f"no seed in {text!r}")
    seen: set[int] = set()
    for s in seeds:
        if s in seen:
            raise UsageError(f"seed {s} is given twice")
        seen.add(s)
    return seeds


def seeds_option(parser, *flags: str, max_items: int = MAX_SEEDS, **kw) -> argparse.Action:
    """A list of seeds in one value (``0,1,2``, ``0-49``, ``0-9,20``): each in [0, 2^32),
    none twice, at most ``max_items``; the value is a ``list[int]``."""
    def parse(text: str) -> list[int]:
        try:
            return parse_seeds(text, max_items)
        except UsageError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    kw["help"] = _with_bounds(kw.get("help"), f"each in [0, 2^32), at most {max_items}, none twice")
    action = parser.add_argument(*flags, type=parse, **kw)
    return _declare(action, OptionKind(seed=SeedKind(), items=ListKind("seed", ",", max_items, "0")))


# ------------------------------------------------------------------ lists

def _first_duplicate(values: Sequence, key: Callable) -> object | None:
    seen = set()
    for v in values:
        k = key(v)
        if k in seen:
            return v
        seen.add(k)
    return None


def _unique_action(kind: ListKind, key: Callable = lambda v: v) -> type:
    """An argparse action storing a list whose items must differ (``key``: what is compared)."""

    class _Unique(argparse.Action):
        def __call__(self, parser, namespace, values, option_string=None):
            values = list(values)
            dup = _first_duplicate(values, key)
            if dup is not None:
                raise argparse.ArgumentError(self, f"{str(dup)!r} is given twice")
            if len(values) > kind.max_items:
                raise argparse.ArgumentError(self, f"at most {kind.max_items} items, got {len(values)}")
            setattr(namespace, self.dest, values)
    return _Unique


def _comma_type(kind: ListKind, item: Callable[[str], object]) -> Callable[[str], list]:
    def parse(text: str) -> list:
        values = [t.strip() for t in str(text).split(kind.sep) if t.strip()]
        if not values:
            raise argparse.ArgumentTypeError(f"no item in {text!r}")
        dup = _first_duplicate(values, lambda v: v)
        if dup is not None:
            raise argparse.ArgumentTypeError(f"{dup!r} is given twice")
        if len(values) > kind.max_items:
            raise argparse.ArgumentTypeError(f"at most {kind.max_items} items, got {len(values)}")
        return [item(v) for v in values]
    return parse


def list_option(parser, *flags: str, item: str = "name", sep: str | None = None, max_items: int = MAX_LIST,
                example: str | None = None, item_type: Callable[[str], object] = str, **kw) -> argparse.Action:
    """A list option whose items must differ: ``nargs="+"`` (default) or, with ``sep``, one
    comma-separated value (a ``list`` either way).  ``item`` names what an item is and
    ``example`` a valid one (for the bad-input tests when there are no ``choices``)."""
    kind = ListKind(item, sep, max_items, example)
    if sep is None:
        kw.setdefault("nargs", "+")
        action = parser.add_argument(*flags, action=_unique_action(kind), type=item_type, **kw)
    else:
        action = parser.add_argument(*flags, type=_comma_type(kind, item_type), **kw)
    return _declare(action, OptionKind(items=kind))


# ------------------------------------------------------------------ the registry

def iter_options(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
                 ) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser, argparse.Action]]:
    """``(command path, its parser, action)`` for every option of ``parser`` and of its
    subcommands, recursively (``("db", "build")`` for nested ones); help actions skipped."""
    for action in parser._actions:  # argparse keeps no public list of a parser's actions
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from iter_options(sub, path + (name,))
        elif not isinstance(action, argparse._HelpAction):
            yield path, parser, action


def _bounds_text(kind: OptionKind) -> str:
    parts = []
    if kind.count is not None:
        parts.append(f"[{kind.count.low}, {kind.count.high}]" + "".join(f" or `{w}`" for w in kind.count.words))
    if kind.seed is not None:
        parts.append("[0, 2^32)")
    if kind.items is not None:
        parts.append(f"at most {kind.items.max_items:,}, none twice")
    if kind.path is not None:
        node = {"any": "dir or file"}.get(kind.path.node, kind.path.node)
        parts.append(f"{kind.path.role} {node} ({kind.path.holds}" + (", or an object's name" if kind.path.objects
                                                                     else "") + ")")
    return "; ".join(parts)


def bounds_markdown(parser: argparse.ArgumentParser) -> str:
    """The table of every declared count, seed, list and path option of every subcommand
    (docs/reliability.md shows it; a test keeps the two equal)."""
    lines = ["| command | option | accepted |", "|---|---|---|"]
    for cmd, _, action in iter_options(parser):
        kind = kind_of(action)
        if kind is None or not cmd:
            continue
        name = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.metavar or action.dest}`"
        lines.append(f"| `{' '.join(cmd)}` | {name} | {_bounds_text(kind)} |")
    return "\n".join(lines)
