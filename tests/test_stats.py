"""Wilson intervals, Fisher exact tests and ROC AUC / DeLong against known
values and independent brute-force computations."""
import math

import numpy as np
import pytest

from ncgrasp.experiments.campaign.stats import StatStatus, fisher_2x2, roc_auc, wilson


@pytest.mark.parametrize("k,n,low,high", [
    (8, 10, 0.4901625, 0.9433178),   # standard textbook value for 8/10
    (0, 10, 0.0, 0.2775328),
    (10, 10, 0.7224672, 1.0),
    (1, 2, 0.0945312, 0.9054688),
])
def test_wilson_known_values(k, n, low, high):
    p = wilson(k, n)
    assert p.rate == pytest.approx(k / n)
    assert p.low == pytest.approx(low, abs=1e-6)
    assert p.high == pytest.approx(high, abs=1e-6)


@pytest.mark.parametrize("k,n", [(3, 7), (12, 40), (99, 100), (1, 1000)])
def test_wilson_bounds_invert_the_score_test(k, n):
    """Each interior bound p0 solves (k/n - p0)^2 = z^2 p0 (1 - p0) / n."""
    z = 1.959963984540054
    p = wilson(k, n)
    for b in (p.low, p.high):
        if 0.0 < b < 1.0:
            assert (k / n - b) ** 2 == pytest.approx(z * z * b * (1 - b) / n, rel=1e-9)
    assert p.low <= k / n <= p.high


def test_wilson_wider_at_higher_confidence_and_empty_cell():
    a, b = wilson(5, 10, 0.90), wilson(5, 10, 0.99)
    assert b.low < a.low and b.high > a.high
    e = wilson(0, 0)
    assert math.isnan(e.rate) and e.to_dict()["ci_low"] is None
    with pytest.raises(ValueError):
        wilson(11, 10)


def _fisher_brute(a, b, c, d):
    """Two-sided Fisher p by enumerating the hypergeometric tables."""
    r1, r2, c1 = a + b, c + d, a + c
    n = r1 + r2
    def pr(x):
        return math.comb(r1, x) * math.comb(r2, c1 - x) / math.comb(n, c1)
    p0 = pr(a)
    lo, hi = max(0, c1 - r2), min(r1, c1)
    return sum(pr(x) for x in range(lo, hi + 1) if pr(x) <= p0 * (1 + 1e-7))


def test_fisher_lady_tasting_tea():
    f = fisher_2x2(3, 1, 1, 3)
    assert f.status is StatStatus.OK
    assert f.p_value == pytest.approx(34 / 70)
    assert f.odds_ratio == pytest.approx(9.0)


@pytest.mark.parametrize("t", [(9, 1, 5, 5), (7, 3, 4, 6), (10, 0, 2, 8), (1, 9, 1, 9), (60, 40, 45, 55)])
def test_fisher_matches_enumeration(t):
    assert fisher_2x2(*t).p_value == pytest.approx(_fisher_brute(*t), rel=1e-9)


def test_fisher_degenerate_is_na_with_reason():
    f = fisher_2x2(0, 10, 0, 10)
    assert f.status is StatStatus.NOT_AVAILABLE and "never" in f.reason
    assert fisher_2x2(0, 0, 3, 4).status is StatStatus.NOT_AVAILABLE


def test_auc_hand_computed_and_ties():
    r = roc_auc([0.9, 0.8, 0.4, 0.5, 0.3], [True, True, True, False, False])
    assert r.auc == pytest.approx(5 / 6)
    tie = roc_auc([1.0, 1.0, 1.0, 1.0], [True, False, True, False])
    assert tie.auc == pytest.approx(0.5)
    flipped = roc_auc([-0.9, -0.8, -0.4, -0.5, -0.3], [True, True, True, False, False])
    assert flipped.auc == pytest.approx(1 / 6)


def test_delong_variance_matches_explicit_double_loop():
    rng = np.random.default_rng(4)
    pos, neg = rng.normal(1, 1, 7).round(1), rng.normal(0, 1, 9).round(1)
    r = roc_auc(list(pos) + list(neg), [True] * 7 + [False] * 9)
    def psi(x, y):
        return 1.0 if x > y else 0.5 if x == y else 0.0
    v10 = [sum(psi(x, y) for y in neg) / len(neg) for x in pos]
    v01 = [sum(psi(x, y) for x in pos) / len(pos) for y in neg]
    auc = sum(v10) / len(v10)
    s10 = sum((v - auc) ** 2 for v in v10) / (len(v10) - 1)
    s01 = sum((v - auc) ** 2 for v in v01) / (len(v01) - 1)
    half = 1.959963984540054 * math.sqrt(s10 / 7 + s01 / 9)
    assert r.auc == pytest.approx(auc)
    assert r.low == pytest.approx(max(0.0, auc - half))
    assert r.high == pytest.approx(min(1.0, auc + half))


def test_delong_interval_covers_the_true_auc():
    """Binormal model, true AUC = Phi(d / sqrt 2); 95% intervals cover it
    in roughly 95% of 300 seeded replications."""
    from scipy.stats import norm
    d = 1.0
    true_auc = norm.cdf(d / math.sqrt(2))
    rng = np.random.default_rng(11)
    cover = 0
    for _ in range(300):
        s = np.concatenate([rng.normal(d, 1, 40), rng.normal(0, 1, 40)])
        r = roc_auc(s, [True] * 40 + [False] * 40)
        cover += r.low <= true_auc <= r.high
    assert 0.90 <= cover / 300 <= 0.99


def test_auc_degenerate_cases_are_na_with_reason():
    one = roc_auc([0.1, 0.2, 0.3], [True, True, True])
    assert one.status is StatStatus.NOT_AVAILABLE and "one class" in one.reason
    assert one.to_dict()["auc"] is None
    missing = roc_auc([None, None, 0.3, float("nan")], [True, False, True, False])
    assert missing.status is StatStatus.NOT_AVAILABLE and missing.n_pos == 1 and missing.n_neg == 0
    small = roc_auc([0.9, 0.1, 0.2], [True, False, False])
    assert small.auc == pytest.approx(1.0) and math.isnan(small.low) and "fewer than 2" in small.reason
    with pytest.raises(ValueError):
        roc_auc([0.1], [True, False])
