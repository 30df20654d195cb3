"""Run a command's jobs in the campaign engine's process pool (``--workers W``).

Shared by ``ncgrasp hold-test`` and ``ncgrasp lift-test``: every job is a
:class:`~ncgrasp.experiments.campaign.specs.TrialSpec` run by a trial function
in :class:`~ncgrasp.experiments.campaign.executors.LocalExecutor`'s worker processes
(crash-isolated; specs travel to the workers as JSON, a job's own data in
``TrialSpec.payload``).  Each finished job becomes one row, in completion order.
"""
from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

from ncgrasp.experiments.campaign.executors import LocalExecutor
from ncgrasp.experiments.campaign.specs import TrialSpec

#: ``make_row(spec, result, error)``: the row of one finished job, from the trial
#: function's ``result`` dict, or (``result`` None) from the engine's ``"kind: message"``
MakeRow = Callable[[TrialSpec, Optional[dict], Optional[str]], dict]


def engine_error_text(out: dict[str, Any]) -> str:
    """``"kind: message"`` of an engine row without a result (crash, timeout, exception)."""
    err = out.get("engine_error") or {}
    return f"{err.get('kind', 'error')}: {err.get('message', '')}"


def run_pool(trial_fn: str, specs: Sequence[TrialSpec], workers: int, make_row: MakeRow, bar,
             on_row: Callable[[dict], None] | None = None) -> list[dict]:
    """Run ``specs`` with ``trial_fn`` (``"module:function"``) on ``workers`` processes.

    Every finished job's row (``make_row``) is passed to ``on_row`` (e.g. a partial
    log) and counted on ``bar`` (a tqdm bar, closed by the caller); returns the rows
    in completion order."""
    by_id = {s.trial_id: s for s in specs}
    rows = []
    for out in LocalExecutor(trial_fn, workers).run(specs):
        spec = by_id[out["trial_id"]]
        if isinstance(out.get("result"), dict):
            row = make_row(spec, out["result"], None)
        else:
            row = make_row(spec, None, engine_error_text(out))
        rows.append(row)
        if on_row is not None:
            on_row(row)
        bar.update(1)
    return rows
