"""One-shot commands (``ncgrasp quality``, ``plan``, ``db``, ``show-grasp``, ``show-models``,
``perceive``, ``trial``, ``diagnose-ik``) and the comparison and docs tools (``compare-runs``,
``compare-tables``, ``docs-sync``)."""
