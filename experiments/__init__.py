"""Reproduced results (Fig. 8/9, Table I, Fig. 10, Table II) and the `ncgrasp` CLI."""
