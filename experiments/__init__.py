"""The `ncgrasp` command line and what its subcommands run, in sub-packages by role.

``cli``
    The one entry point (``ncgrasp COMMAND``); imports only the subcommand that runs.
``errors``, ``results_md``
    What every subcommand shares: validation at the boundary (:class:`~.errors.UsageError`,
    seeds, object names, output paths) and the results Markdown files with their sidecars.
``paper``
    The paper's reproductions: Fig. 8/9, Table I, Fig. 10, Table II, and the NC planner's
    studies behind them (best-of-K sweep, edge choice).
``bench``
    Benchmarks: metric, κ, planners, trials, perception, campaign throughput.
``labs``
    The hold-test and lift-rig lab commands with their reports, and the piece-fill probe.
``campaign``
    The campaign engine: trial specs and seeds, the trial-function seam, executors and
    their worker processes, the results log, statistics, resume, reports.
``tools``
    One-shot commands (quality, plan, db, show-grasp, show-models, perceive, trial,
    diagnose-ik) and the comparison and docs tools (compare-runs, compare-tables, docs-sync).
"""
