"""Monte Carlo bin-picking campaigns (Table II): trial specs and seeds, the
trial-function seam, worker processes, and the campaign's reports.

Modules
-------
specs
    :class:`TrialSpec`, trial ids (``duck/nc/0003``) and per-trial seeds drawn
    from the master seed with :class:`numpy.random.SeedSequence`.
rows
    The trial-function seam: how one trial is executed and turned into one
    results-log row (exceptions and invalid outputs become ``error`` rows).
executors, worker
    Where trials run: :class:`~.executors.LocalExecutor` (worker processes, crash-isolated,
    per-trial timeout) and :class:`~.executors.DaskExecutor`; the child process that runs
    trials for an executor (``python -m ncgrasp.experiments.campaign.worker MODULE:FUNCTION``).
pool
    Any command's jobs in the local executor's pool (``ncgrasp hold-test``, ``lift-test``).
results_log
    The append-only results log ``trials.jsonl``: durable appends, scan, repair, row removal.
stats
    Wilson intervals, Fisher's exact test, ROC AUC (the reports' and the labs' statistics).
station_adapter
    The default trial function: builds the station scenario for
    (object, planner) and calls ``ncgrasp.station.trial.run_trial``.
config, inputs, resume, outputs
    The steps of ``ncgrasp table2`` (:mod:`ncgrasp.experiments.paper.table2`): the
    campaign's configuration and its validation; its inputs validated and
    fingerprinted; ``--resume`` of an existing log; the reports and
    ``--report-only``.
report, plot, metric_outcome
    ``table2.md/.csv``, ``summary.json``, ``table2.png`` and
    ``metric_vs_outcome.md``.
"""
