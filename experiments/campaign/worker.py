"""The child process that runs trials for an executor.

Usage (started by :mod:`ncgrasp.experiments.campaign.executors`, not by hand)::

    python -m ncgrasp.experiments.campaign.worker package.module:function

Protocol: one JSON :class:`TrialSpec` per line on stdin (optionally with a
``"record"`` key: the path where the trial function writes the trial's Meshcat
replay, see :mod:`ncgrasp.experiments.campaign.record`); one JSON row per line on the
*original* stdout.  File descriptor 1 is re-pointed to stderr before
the trial function is imported, so stray prints (Python or C++) cannot corrupt
the protocol.  ``faulthandler`` dumps a traceback to stderr on a fatal signal
(the executor keeps the tail of stderr in the ``crash`` row).

The process is long-lived: the trial function's module-level caches (for
example Drake diagrams in the station adapter) are reused across trials.
"""
from __future__ import annotations

import faulthandler
import json
import os
import sys
import traceback

from ncgrasp.experiments.campaign.rows import error_row, execute_trial, resolve_trial_function
from ncgrasp.experiments.campaign.specs import TrialSpec


def _die_with_parent() -> None:
    """On Linux, get SIGKILL when the executor process dies (even by kill -9),
    so no orphaned worker outlives a killed campaign."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m ncgrasp.experiments.campaign.worker MODULE:FUNCTION", file=sys.stderr)
        return 2
    _die_with_parent()
    proto = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)
    faulthandler.enable(file=sys.stderr)
    try:
        fn = resolve_trial_function(argv[0])
        load_error = None
    except Exception as exc:  # noqa: BLE001 - reported per trial below
        fn = None
        load_error = (f"cannot load trial function {argv[0]!r}: {type(exc).__name__}: {exc}",
                      traceback.format_exc())
    for line in sys.stdin:
        if not line.strip():
            continue
        msg = json.loads(line)
        spec = TrialSpec.from_dict(msg)
        if fn is None:
            row = error_row(spec, "exception", load_error[0], detail=load_error[1])
        else:
            row = execute_trial(fn, spec, record=msg.get("record"))
        proto.write(json.dumps(row) + "\n")
        proto.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
