"""The paper's reproductions: ``ncgrasp fig8`` (Fig. 8/9), ``table1``, ``fig10``, ``table2``
(the Monte Carlo campaign of Table II), and the NC planner's studies ``k-sweep`` and ``edge-choice``."""
