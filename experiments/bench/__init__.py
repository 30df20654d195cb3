"""Benchmarks: ``ncgrasp bench-quality``, ``bench-kappa``, ``bench-planners``, ``bench-trial``,
``bench-perception`` and ``bench-campaign`` (each writes its results Markdown under ``--out``)."""
