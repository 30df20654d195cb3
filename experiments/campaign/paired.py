"""Paired comparison of two planners on common random numbers (``ncgrasp sweep``).

Trials of NC and of the baseline with the same object and index share their
seed (:mod:`ncgrasp.experiments.campaign.specs`): the same drop pose,
friction, mass and perception noise.  Their outcomes form *pairs*, and the
difference of the two success rates is estimated from the paired 2×2 table

=================  ==================  ===================
..                 baseline succeeds   baseline fails
=================  ==================  ===================
NC succeeds        ``n11``             ``n12``
NC fails           ``n21``             ``n22``
=================  ==================  ===================

with ``Δ = (n12 − n21) / n``.  The test is McNemar's exact (conditional
binomial) test: under "no difference" each discordant pair is NC's with
probability 1/2, so ``p = min(1, 2 · P(X ≤ min(n12, n21)))`` for
``X ~ Binomial(n12 + n21, 1/2)``.  The interval is Newcombe's hybrid score
interval for paired proportions (Newcombe 1998, *Stat. Med.* 17:2635, method
10, "square-and-add"): the two marginal Wilson intervals ``[l1, u1]`` (NC)
and ``[l2, u2]`` (baseline) combined with the pairs' correlation, Newcombe's
continuity-adjusted ``φ = C / sqrt((n11+n12)(n21+n22)(n11+n21)(n12+n22))``
with ``A = n11 n22 − n12 n21`` and ``C = A − n/2`` if ``A > n/2``, ``C = 0`` if
``0 <= A <= n/2``, ``C = A`` if ``A < 0`` (``φ = 0`` when a margin is empty)::

    L = Δ − sqrt((p1 − l1)² − 2φ (p1 − l1)(u2 − p2) + (u2 − p2)²)
    U = Δ + sqrt((u1 − p1)² − 2φ (u1 − p1)(p2 − l2) + (p2 − l2)²)

Both use the pairing (an unpaired Fisher test ignores that the same scene is
shared and is conservative when outcomes correlate), need no resampling seed
and behave at small N (the interval stays inside [−1, 1]).  Pure scipy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from scipy import stats as _st

from ncgrasp.experiments.campaign.stats import StatStatus, wilson


@dataclass(frozen=True)
class PairedDifference:
    """NC − baseline success rate over paired trials.

    Attributes
    ----------
    n11, n12, n21, n22 : int
        Pairs where both succeed / only NC / only the baseline / neither.
    rate_a, rate_b : float
        NC's and the baseline's success rate over the pairs (nan when ``n == 0``).
    diff, low, high : float
        ``rate_a − rate_b`` and its Newcombe interval (nan when ``n == 0``).
    p_value : float
        Two-sided exact McNemar p-value (1 when there is no discordant pair).
    confidence : float
    status, reason : n/a when there is no pair.
    """

    n11: int
    n12: int
    n21: int
    n22: int
    rate_a: float
    rate_b: float
    diff: float
    low: float
    high: float
    p_value: float
    confidence: float
    status: StatStatus
    reason: str = ""

    @property
    def n(self) -> int:
        return self.n11 + self.n12 + self.n21 + self.n22

    def to_dict(self) -> dict:
        def f(x: float) -> float | None:
            return None if math.isnan(x) else x
        return {"n": self.n, "n11": self.n11, "n12": self.n12, "n21": self.n21, "n22": self.n22,
                "rate_a": f(self.rate_a), "rate_b": f(self.rate_b), "diff": f(self.diff),
                "ci_low": f(self.low), "ci_high": f(self.high), "p_value": f(self.p_value),
                "confidence": self.confidence, "status": self.status.value, "reason": self.reason}


def mcnemar_exact(n12: int, n21: int) -> float:
    """Two-sided exact McNemar p-value of ``n12`` against ``n21`` discordant pairs."""
    if min(n12, n21) < 0:
        raise ValueError(f"counts must be >= 0, got {n12}, {n21}")
    m = n12 + n21
    if m == 0:
        return 1.0
    return float(min(1.0, 2.0 * _st.binom.cdf(min(n12, n21), m, 0.5)))


def phi_coefficient(n11: int, n12: int, n21: int, n22: int) -> float:
    """Newcombe's continuity-adjusted correlation of the pairs (module docstring); 0 when a margin is empty."""
    den = (n11 + n12) * (n21 + n22) * (n11 + n21) * (n12 + n22)
    if den == 0:
        return 0.0
    n = n11 + n12 + n21 + n22
    a = n11 * n22 - n12 * n21
    c = a - n / 2 if a > n / 2 else (0.0 if a >= 0 else a)
    return c / math.sqrt(den)


def newcombe_interval(n11: int, n12: int, n21: int, n22: int,
                      confidence: float = 0.95) -> tuple[float, float]:
    """Newcombe's hybrid score interval of ``p1 − p2`` for paired proportions (module docstring)."""
    n = n11 + n12 + n21 + n22
    if n == 0:
        return math.nan, math.nan
    w1, w2 = wilson(n11 + n12, n, confidence), wilson(n11 + n21, n, confidence)
    p1, p2 = w1.rate, w2.rate
    phi = phi_coefficient(n11, n12, n21, n22)
    d = p1 - p2
    dl1, du1, dl2, du2 = p1 - w1.low, w1.high - p1, p2 - w2.low, w2.high - p2
    low = d - math.sqrt(max(0.0, dl1 ** 2 - 2 * phi * dl1 * du2 + du2 ** 2))
    high = d + math.sqrt(max(0.0, du1 ** 2 - 2 * phi * du1 * dl2 + dl2 ** 2))
    return max(-1.0, low), min(1.0, high)


def paired_table(a: Sequence[bool], b: Sequence[bool]) -> tuple[int, int, int, int]:
    """``(n11, n12, n21, n22)`` of paired outcomes ``a[i]``, ``b[i]`` (True = success)."""
    if len(a) != len(b):
        raise ValueError(f"paired outcomes differ in length: {len(a)} vs {len(b)}")
    n11 = sum(1 for x, y in zip(a, b) if x and y)
    n12 = sum(1 for x, y in zip(a, b) if x and not y)
    n21 = sum(1 for x, y in zip(a, b) if not x and y)
    return n11, n12, n21, len(a) - n11 - n12 - n21


def paired_difference(a: Sequence[bool], b: Sequence[bool], confidence: float = 0.95) -> PairedDifference:
    """The paired difference ``rate(a) − rate(b)`` with its interval and McNemar's exact p."""
    n11, n12, n21, n22 = paired_table(a, b)
    n = len(a)
    if n == 0:
        nan = math.nan
        return PairedDifference(0, 0, 0, 0, nan, nan, nan, nan, nan, nan, confidence,
                                StatStatus.NOT_AVAILABLE, "no paired trials")
    low, high = newcombe_interval(n11, n12, n21, n22, confidence)
    ra, rb = (n11 + n12) / n, (n11 + n21) / n
    return PairedDifference(n11, n12, n21, n22, ra, rb, ra - rb, low, high, mcnemar_exact(n12, n21),
                            confidence, StatStatus.OK)
