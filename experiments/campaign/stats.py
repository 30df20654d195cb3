"""Statistics for campaigns: Wilson intervals, Fisher exact tests, ROC AUC
with DeLong intervals.  Pure numpy/scipy; no Drake.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats as _st


class StatStatus(str, enum.Enum):
    """Whether a statistic could be computed."""

    OK = "ok"
    NOT_AVAILABLE = "n/a"


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    return float(_st.norm.ppf(0.5 + confidence / 2.0))


@dataclass(frozen=True)
class Proportion:
    """k successes out of n with a Wilson score interval.

    Attributes
    ----------
    k, n : int
        Count and number of trials (``0 <= k <= n``).
    rate : float
        ``k / n`` (nan when ``n == 0``).
    low, high : float
        Interval bounds in [0, 1] (nan when ``n == 0``).
    confidence : float
        Nominal coverage, e.g. 0.95.
    """

    k: int
    n: int
    rate: float
    low: float
    high: float
    confidence: float

    def to_dict(self) -> dict:
        def f(x: float) -> float | None:
            return None if math.isnan(x) else x
        return {"k": self.k, "n": self.n, "rate": f(self.rate), "ci_low": f(self.low),
                "ci_high": f(self.high), "confidence": self.confidence}


def wilson(k: int, n: int, confidence: float = 0.95) -> Proportion:
    """Wilson score interval of a binomial proportion.

    ``(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with
    ``p = k/n`` and ``z`` the standard normal quantile of ``(1 + confidence)/2``.

    Raises
    ------
    ValueError
        Unless ``0 <= k <= n``.
    """
    if not (0 <= k <= n) or int(k) != k or int(n) != n:
        raise ValueError(f"need integers 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return Proportion(0, 0, math.nan, math.nan, math.nan, confidence)
    z = _z(confidence)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if k == 0:
        low = 0.0
    if k == n:
        high = 1.0
    return Proportion(int(k), int(n), p, low, high, confidence)


@dataclass(frozen=True)
class FisherResult:
    """Two-sided Fisher exact test of a 2×2 table ``[[a, b], [c, d]]``
    (rows: groups, e.g. NC and random; columns: event, no event).

    ``odds_ratio`` is the sample odds ratio ``a d / (b c)`` (may be inf or nan).
    ``status`` is n/a (with ``reason``) when a row or column is empty, where the
    test carries no information (p = 1 trivially).
    """

    table: tuple[tuple[int, int], tuple[int, int]]
    odds_ratio: float
    p_value: float
    status: StatStatus
    reason: str = ""

    def to_dict(self) -> dict:
        def f(x: float) -> float | str | None:
            if math.isnan(x):
                return None
            return "inf" if math.isinf(x) else x
        return {"table": [list(r) for r in self.table], "odds_ratio": f(self.odds_ratio),
                "p_value": f(self.p_value), "status": self.status.value, "reason": self.reason}


def fisher_2x2(a: int, b: int, c: int, d: int) -> FisherResult:
    """Two-sided Fisher exact test (``scipy.stats.fisher_exact``)."""
    table = ((int(a), int(b)), (int(c), int(d)))
    if min(a, b, c, d) < 0:
        raise ValueError(f"counts must be >= 0, got {table}")
    rows = (a + b, c + d)
    cols = (a + c, b + d)
    if 0 in rows or 0 in cols:
        which = "a group has no trials" if 0 in rows else "the event never (or always) occurred"
        return FisherResult(table, math.nan, math.nan, StatStatus.NOT_AVAILABLE, which)
    res = _st.fisher_exact(np.array(table), alternative="two-sided")
    return FisherResult(table, float(res.statistic), float(res.pvalue), StatStatus.OK)


@dataclass(frozen=True)
class AucResult:
    """ROC AUC of a score for a binary label, with a DeLong interval.

    Attributes
    ----------
    auc : float
        Probability that a random positive scores above a random negative
        (ties count 1/2); nan when n/a.
    low, high : float
        DeLong normal-approximation interval, clipped to [0, 1]; nan when the
        variance cannot be estimated (fewer than 2 of a class).
    n_pos, n_neg : int
        Class sizes used (trials with a missing score are excluded).
    status, reason : the n/a status and why.
    """

    auc: float
    low: float
    high: float
    n_pos: int
    n_neg: int
    confidence: float
    status: StatStatus
    reason: str = ""

    def to_dict(self) -> dict:
        def f(x: float) -> float | None:
            return None if math.isnan(x) else x
        return {"auc": f(self.auc), "ci_low": f(self.low), "ci_high": f(self.high),
                "n_pos": self.n_pos, "n_neg": self.n_neg, "confidence": self.confidence,
                "status": self.status.value, "reason": self.reason}


def _placements(pos: np.ndarray, neg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DeLong structural components V10 (per positive), V01 (per negative)."""
    psi = (pos[:, None] > neg[None, :]).astype(float) + 0.5 * (pos[:, None] == neg[None, :])
    return psi.mean(axis=1), psi.mean(axis=0)


def roc_auc(scores: Sequence[float | None], labels: Sequence[bool],
            confidence: float = 0.95) -> AucResult:
    """ROC AUC (Mann–Whitney) of *scores* for *labels* with a DeLong interval.

    Parameters
    ----------
    scores : (n,) float or None
        Higher = predicted more likely positive; ``None``/nan entries (no
        score, e.g. no grasp chosen) are excluded.
    labels : (n,) bool
        True = positive (success).

    Notes
    -----
    DeLong, DeLong & Clarke-Pearson (1988): ``Var = S10/m + S01/n`` with
    ``S10``, ``S01`` the sample variances of the structural components.
    """
    if len(scores) != len(labels):
        raise ValueError(f"scores and labels differ in length: {len(scores)} vs {len(labels)}")
    s = np.array([math.nan if v is None else float(v) for v in scores], dtype=float)
    y = np.asarray(labels, dtype=bool)
    keep = np.isfinite(s)
    s, y = s[keep], y[keep]
    pos, neg = s[y], s[~y]
    m, n = len(pos), len(neg)
    nan = math.nan
    if m == 0 or n == 0:
        missing = "successes" if m == 0 else "failures"
        return AucResult(nan, nan, nan, m, n, confidence, StatStatus.NOT_AVAILABLE,
                         f"only one class among scored trials (no {missing})")
    v10, v01 = _placements(pos, neg)
    auc = float(v10.mean())
    if m < 2 or n < 2:
        return AucResult(auc, nan, nan, m, n, confidence, StatStatus.OK,
                         "interval n/a: fewer than 2 trials in a class")
    var = float(np.var(v10, ddof=1) / m + np.var(v01, ddof=1) / n)
    half = _z(confidence) * math.sqrt(max(var, 0.0))
    return AucResult(auc, max(0.0, auc - half), min(1.0, auc + half), m, n, confidence,
                     StatStatus.OK)
