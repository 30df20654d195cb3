"""Meshcat replays of chosen campaign trials (``ncgrasp table2 --record SPEC``).

SPEC
----
Comma-separated selectors ``WHAT:K``: ``WHAT`` is ``first`` or an outcome
(:data:`SPEC_OUTCOMES`), ``K`` a positive integer or ``all``.  Per cell
(object, planner), independently, ``first:K`` picks the trials of index
``0 .. K-1`` and ``OUTCOME:K`` the first ``K`` trials, in index (= trial-id)
order, whose outcome is ``OUTCOME``.  A trial gets a replay when any
selector picks it.  Example: ``first:2,fail_sliding:3,error:all``.

Determinism
-----------
The chosen set is a function of the cells' outcomes in index order only
(:func:`select`), so it is the same for any worker count, executor, order of
completion and for an interrupted-then-resumed campaign.  Outcomes are known
only after a trial ran, so the mechanics are:

1. at dispatch, the parent asks :meth:`Recorder.path_for`: a trial that can
   no longer be picked (every selector is already filled by earlier indices
   of its cell) is run without recording; any other is recorded by its
   worker into ``replays/.pending/<trial_id>.html`` (written atomically);
2. when a row arrives, :meth:`Recorder.on_row` settles every pending replay
   of that cell whose earlier indices all have outcomes: kept (renamed to
   ``replays/<trial_id>.html``) or deleted, so at most the undecided ones
   wait on disk;
3. at the end, :meth:`Recorder.missing` names the picked trials without a
   replay (for example trials logged by an earlier, interrupted run): the
   campaign runs them again with recording — the same seed gives the same
   trial, which :meth:`Recorder.check_rerun` verifies against the logged
   row — and :meth:`Recorder.finalize` removes every replay the selection
   does not name and the pending directory.

Trials whose worker died (``crash``, ``timeout``, ``lost`` rows) have no
replay and are not run again (they would die again); the report says so.
Replays never change outcomes: the trial function runs the same trial with
a Meshcat visualizer attached (``tests/test_campaign_record.py`` compares
recorded and unrecorded campaigns row by row).
"""
from __future__ import annotations

import inspect
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from ncgrasp.experiments.campaign.rows import OUTCOMES, resolve_trial_function, row_key
from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.models.fileio import move_into_place

#: Outcomes a selector may name: the engine's taxonomy plus ``fail_perception``
#: (DESIGN.md's taxonomy; produced once perception can fail).
SPEC_OUTCOMES: tuple[str, ...] = tuple(dict.fromkeys(OUTCOMES + ("fail_perception",)))

#: Engine errors whose worker died: no replay can exist, none is re-recorded.
DEAD_WORKER_KINDS = ("crash", "timeout", "lost")

REPLAY_DIR = "replays"
PENDING_DIR = ".pending"


@dataclass(frozen=True)
class Selector:
    """One ``WHAT:K`` of a SPEC; ``k is None`` means ``all``."""

    what: str
    k: int | None

    def text(self) -> str:
        return f"{self.what}:{'all' if self.k is None else self.k}"


@dataclass(frozen=True)
class RecordSpec:
    """A parsed ``--record`` SPEC (see the module docstring)."""

    selectors: tuple[Selector, ...]

    def text(self) -> str:
        return ",".join(s.text() for s in self.selectors)


def parse_record_spec(text: str) -> RecordSpec:
    """Parse ``"first:2,fail_sliding:3,error:all"``.

    Raises
    ------
    ValueError
        With a one-line message naming the bad selector.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError("--record: empty SPEC; expected e.g. first:2,fail_sliding:3,error:all")
    selectors: list[Selector] = []
    seen: set[str] = set()
    for part in text.split(","):
        item = part.strip()
        what, sep, count = item.partition(":")
        what, count = what.strip(), count.strip()
        if not sep or not what or not count:
            raise ValueError(f"--record: selector {item!r} is not WHAT:K (K a positive integer or 'all')")
        if what != "first" and what not in SPEC_OUTCOMES:
            raise ValueError(f"--record: unknown selector {what!r} in {item!r}; choose first or one of "
                             f"{', '.join(SPEC_OUTCOMES)}")
        if what in seen:
            raise ValueError(f"--record: selector {what!r} given twice")
        seen.add(what)
        if count == "all":
            k = None
        else:
            try:
                k = int(count)
            except ValueError:
                k = 0
            if k <= 0 or str(k) != count.lstrip("+"):
                raise ValueError(f"--record: count {count!r} in {item!r} must be a positive integer or 'all'")
        selectors.append(Selector(what, k))
    return RecordSpec(tuple(selectors))


def trial_fn_can_record(path: str) -> str | None:
    """None if the trial function ``"module:function"`` takes ``record=``;
    otherwise the reason (one line)."""
    try:
        fn = resolve_trial_function(path)
        params = inspect.signature(fn).parameters
    except Exception as exc:  # noqa: BLE001 - reported as one line
        return f"cannot load trial function {path!r}: {type(exc).__name__}: {exc}"
    if "record" in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None
    return f"trial function {path!r} cannot record replays (it takes no record= argument)"


def _cell(row_or_spec: Any) -> tuple[str, str]:
    if isinstance(row_or_spec, TrialSpec):
        return row_or_spec.object_name, row_or_spec.planner
    return row_or_spec["object_name"], row_or_spec["planner"]


def select(rows: Iterable[Mapping[str, Any]], spec: RecordSpec) -> set[str]:
    """Trial ids the SPEC picks among *rows* (per cell, in index order).

    With a partial campaign (indices missing) a pick counts the finished
    earlier trials only; it is final once every earlier index has finished.
    """
    by_cell: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        by_cell.setdefault(_cell(r), []).append(r)
    chosen: set[str] = set()
    for cell_rows in by_cell.values():
        cell_rows.sort(key=lambda r: int(r["index"]))
        for sel in spec.selectors:
            taken = 0
            for r in cell_rows:
                if sel.k is not None and taken >= sel.k:
                    break
                if sel.what == "first":
                    if int(r["index"]) < (sel.k if sel.k is not None else 1 << 62):
                        chosen.add(r["trial_id"])
                    continue
                if r["outcome"] == sel.what:
                    chosen.add(r["trial_id"])
                    taken += 1
    return chosen


class ReplayStore:
    """The files under ``OUT/replays``: ``<trial_id>.html`` (kept) and
    ``.pending/<trial_id>.html`` (recorded, not yet decided)."""

    def __init__(self, out: Path):
        self.root = Path(out) / REPLAY_DIR
        self.pending_root = self.root / PENDING_DIR

    def final(self, trial_id: str) -> Path:
        return self.root / f"{trial_id}.html"

    def pending(self, trial_id: str) -> Path:
        return self.pending_root / f"{trial_id}.html"

    def kept_ids(self) -> set[str]:
        """Trial ids with a kept replay on disk."""
        if not self.root.is_dir():
            return set()
        out = set()
        for p in self.root.rglob("*.html"):
            rel = p.relative_to(self.root)
            if rel.parts[0] == PENDING_DIR or p.name.startswith("."):  # .name.*.tmp.html: being written
                continue
            out.add(rel.with_suffix("").as_posix())
        return out

    def pending_ids(self) -> set[str]:
        if not self.pending_root.is_dir():
            return set()
        return {p.relative_to(self.pending_root).with_suffix("").as_posix()
                for p in self.pending_root.rglob("*.html") if not p.name.startswith(".")}

    def keep(self, trial_id: str) -> bool:
        """Move a pending replay to its final place; False if there is none."""
        src = self.pending(trial_id)
        if not src.is_file():
            return False
        dst = self.final(trial_id)
        move_into_place(src, dst)
        return True

    def drop(self, trial_id: str) -> None:
        for p in (self.pending(trial_id), self.final(trial_id)):
            try:
                p.unlink()
            except FileNotFoundError:
                pass

    def prune_empty_dirs(self) -> None:
        if not self.root.is_dir():
            return
        for d in sorted((p for p in self.root.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
            try:
                d.rmdir()
            except OSError:
                pass


def replay_links(out: Path, rows: Iterable[Mapping[str, Any]]) -> dict[str, str]:
    """``{trial_id: "replays/<trial_id>.html"}`` for the rows with a kept replay
    (paths relative to *out*, where ``report.html`` lives)."""
    store = ReplayStore(out)
    kept = store.kept_ids()
    return {r["trial_id"]: f"{REPLAY_DIR}/{r['trial_id']}.html" for r in rows if r["trial_id"] in kept}


class Recorder:
    """The parent's side of ``--record`` for one campaign run.

    Parameters
    ----------
    spec : RecordSpec
    out : Path
        The campaign's output directory.
    done_rows : rows already in the log (``--resume``).
    """

    def __init__(self, spec: RecordSpec, out: Path, done_rows: Iterable[Mapping[str, Any]] = ()):
        self.spec = spec
        self.store = ReplayStore(out)
        self.outcomes: dict[tuple[str, str], dict[int, str]] = {}
        self.rows: dict[str, Mapping[str, Any]] = {}
        self.recorded = 0
        for r in done_rows:
            self._learn(r)
        self.store.pending_root.mkdir(parents=True, exist_ok=True)
        # pending replays of logged trials are complete (atomic writes, row logged after);
        # settle them now; those of unlogged trials are rewritten when their trial reruns
        for tid in self.store.pending_ids():
            if tid not in self.rows:
                self.store.drop(tid)
        for cell in list(self.outcomes):
            self._settle(cell)

    def _learn(self, row: Mapping[str, Any]) -> None:
        self.rows[row["trial_id"]] = row
        self.outcomes.setdefault(_cell(row), {})[int(row["index"])] = row["outcome"]

    def may_pick(self, spec: TrialSpec) -> bool:
        """False only if no selector can pick this trial whatever the outcomes
        still unknown are (every selector filled by earlier indices)."""
        known = self.outcomes.get(_cell(spec), {})
        for sel in self.spec.selectors:
            if sel.what == "first":
                if sel.k is None or spec.index < sel.k:
                    return True
                continue
            if sel.k is None:
                return True
            earlier = sum(1 for i, o in known.items() if i < spec.index and o == sel.what)
            if earlier < sel.k:
                return True
        return False

    def path_for(self, spec: TrialSpec) -> str | None:
        """Where the worker writes this trial's replay, or None (no recording)."""
        if not self.may_pick(spec):
            return None
        p = self.store.pending(spec.trial_id)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.recorded += 1
        return str(p)

    def _decided(self, cell: tuple[str, str], index: int) -> bool | None:
        """Whether trial *index* of *cell* is picked; None while undecidable."""
        known = self.outcomes.get(cell, {})
        if index not in known or any(i not in known for i in range(index)):
            return None
        rows = [{"trial_id": str(i), "index": i, "outcome": o, "object_name": cell[0], "planner": cell[1]}
                for i, o in known.items() if i <= index]
        return str(index) in select(rows, self.spec)

    def _settle(self, cell: tuple[str, str]) -> None:
        for tid in self.store.pending_ids():
            row = self.rows.get(tid)
            if row is None or _cell(row) != cell:
                continue
            picked = self._decided(cell, int(row["index"]))
            if picked is True:
                self.store.keep(tid)
            elif picked is False:
                self.store.drop(tid)

    def on_row(self, row: Mapping[str, Any]) -> None:
        """A trial finished (its row is logged): settle what can be settled."""
        self._learn(row)
        self._settle(_cell(row))

    def missing(self, specs: Sequence[TrialSpec]) -> list[TrialSpec]:
        """Picked trials (among the logged ones) that have no replay and can get one."""
        picked = select(self.rows.values(), self.spec)
        for tid in picked:
            self.store.keep(tid)
        have = self.store.kept_ids()
        out = []
        for s in specs:
            row = self.rows.get(s.trial_id)
            if s.trial_id not in picked or s.trial_id in have or row is None:
                continue
            kind = (row.get("engine_error") or {}).get("kind")
            if kind in DEAD_WORKER_KINDS:
                continue
            out.append(s)
        return out

    def check_rerun(self, row: Mapping[str, Any], warn: Callable[[str], None] | None = None) -> bool:
        """The re-recorded trial's row must equal the logged one (same seed, same trial)."""
        logged = self.rows.get(row["trial_id"])
        same = logged is not None and row_key(logged) == row_key(row)
        if not same:
            (warn or (lambda m: print(m, file=sys.stderr)))(
                f"ncgrasp table2: warning: re-recorded trial {row['trial_id']} gave outcome "
                f"{row.get('outcome')!r}, the log has {None if logged is None else logged.get('outcome')!r}; "
                "its replay shows the re-run")
        return same

    def picked(self) -> set[str]:
        """The trial ids the SPEC picks among the rows known so far."""
        return select(self.rows.values(), self.spec)

    def finalize(self) -> set[str]:
        """Keep exactly the picked replays; remove the rest and the pending directory.

        Returns the trial ids with a kept replay.
        """
        picked = select(self.rows.values(), self.spec)
        for tid in picked:
            self.store.keep(tid)
        for tid in self.store.kept_ids() - picked:
            self.store.drop(tid)
        shutil.rmtree(self.store.pending_root, ignore_errors=True)
        self.store.prune_empty_dirs()
        return self.store.kept_ids()
