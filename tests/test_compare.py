import math
import sys

import numpy as np
import pytest

from experiments import compare


def test_welch_hand_numbers_and_scipy():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0, 7.0])
    w = compare.welch(a, b)
    # var(a)/3 = 1/3, var(b)/4 = 5/12, se² = 3/4
    df = 0.75**2 / ((1 / 3) ** 2 / 2 + (5 / 12) ** 2 / 3)
    assert w.difference == pytest.approx(-3.5)
    assert w.df == pytest.approx(df)
    assert (w.n_a, w.n_b) == (3, 4)
    stats = pytest.importorskip("scipy.stats")
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert w.p_value == pytest.approx(ref.pvalue, rel=1e-10)
    half = stats.t.ppf(0.975, df) * math.sqrt(0.75)
    assert (w.low, w.high) == pytest.approx((-3.5 - half, -3.5 + half))


def test_welch_random_against_scipy():
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    for na, nb in [(8, 8), (5, 12), (2, 3)]:
        a, b = rng.normal(0, 1, na), rng.normal(0.5, 3, nb)
        assert compare.welch(a, b).p_value == pytest.approx(
            stats.ttest_ind(a, b, equal_var=False).pvalue, rel=1e-9)


def test_t_distribution_without_scipy(monkeypatch):
    stats = pytest.importorskip("scipy.stats")
    expected_p = [2 * stats.t.sf(x, df) for x, df in [(0.3, 2.5), (2.1, 7.0), (4.5, 13.2)]]
    expected_q = [stats.t.ppf(0.975, df) for df in (1.0, 4.96, 30.0)]
    monkeypatch.setitem(sys.modules, "scipy.stats", None)  # import now raises ImportError
    with pytest.raises(ImportError):
        from scipy.stats import t  # noqa: F401
    got_p = [compare.t_two_sided_p(x, df) for x, df in [(0.3, 2.5), (2.1, 7.0), (4.5, 13.2)]]
    got_q = [compare.t_quantile(0.975, df) for df in (1.0, 4.96, 30.0)]
    assert got_p == pytest.approx(expected_p, rel=1e-8)
    assert got_q == pytest.approx(expected_q, rel=1e-8)


def test_welch_too_few_values_is_nan():
    w = compare.welch([1.0, np.nan], [2.0, 3.0, 4.0])
    assert w.difference == pytest.approx(-2.0)
    assert math.isnan(w.p_value) and math.isnan(w.low)


def test_paired_hand_numbers_and_scipy():
    a, b = np.array([3.0, 5.0, 4.0, np.nan]), np.array([1.0, 2.0, 3.0, 9.0])
    t = compare.paired(a, b)  # pairs 0-2: differences 2, 3, 1; mean 2, sd 1, se 1/√3
    assert (t.difference, t.n) == (pytest.approx(2.0), 3)
    stats = pytest.importorskip("scipy.stats")
    assert t.p_value == pytest.approx(stats.ttest_rel(a[:3], b[:3]).pvalue, rel=1e-10)
    half = stats.t.ppf(0.975, 2) / math.sqrt(3)
    assert (t.low, t.high) == pytest.approx((2.0 - half, 2.0 + half))
    # correlated pairs: the paired interval is narrower than Welch's over the same values
    rng = np.random.default_rng(0)
    base = rng.normal(0, 10, 8)
    x, y = base + rng.normal(0, 1, 8), base + rng.normal(0, 1, 8)
    t, w = compare.paired(x, y), compare.welch(x, y)
    assert t.high - t.low < (w.high - w.low) / 3


def test_paired_edge_cases():
    same_shift = compare.paired([2.0, 3.0, 4.0], [1.0, 2.0, 3.0])  # every pair differs by 1: no interval
    assert same_shift.difference == 1.0 and math.isnan(same_shift.low) and math.isnan(same_shift.p_value)
    one = compare.paired([1.0, np.nan], [0.0, 5.0])
    assert (one.difference, one.n) == (1.0, 1) and math.isnan(one.high)
    with pytest.raises(ValueError, match="3 values against 2"):
        compare.paired([1.0, 2.0, 3.0], [1.0, 2.0])


def test_holm_known_p_values():
    assert compare.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    out = compare.holm([0.02, np.nan, 0.04])
    assert out[[0, 2]] == pytest.approx([0.04, 0.04]) and math.isnan(out[1])
    assert compare.holm([0.6, 0.7]) == pytest.approx([1.0, 1.0])


def test_bootstrap_is_seeded_and_covers_the_shift():
    b = np.random.default_rng(0).normal(0.0, 2.0, 8)
    a = b + 5.0
    low, high = compare.bootstrap_difference(a, b, seed=1)
    assert low < 5.0 < high and high - low < 6.0
    assert compare.bootstrap_difference(a, b, seed=1) == (low, high)
    assert compare.bootstrap_difference(a, b, seed=2) != (low, high)


def test_resolved_and_unresolved():
    rng = np.random.default_rng(0)
    base = rng.normal(0.0, 1.0, 8)
    values = {"base": base, "far": rng.normal(5.0, 1.0, 8), "near": base + rng.normal(0.1, 1.0, 8)}
    far, near = compare.compare_to_reference(["base", "far", "near"], values, "final")
    assert (far.label, far.reference, far.comparisons) == ("far", "base", 2)
    assert far.resolved and far.p_holm < 1e-4 and far.test.low > 0
    assert not near.resolved and near.test.low < 0 < near.test.high
    assert near.p_holm == pytest.approx(min(1.0, near.test.p_value))  # Holm: the larger p × 1


def test_mean_return_over_training_forward_fills():
    steps = np.array([[100.0, 200, 300, 400], [100, 200, 300, 400]])
    returns = np.array([[np.nan, -10, np.nan, -4], [np.nan, np.nan, np.nan, np.nan]])
    auc = compare.mean_return_over_training(steps, returns)
    assert auc[0] == pytest.approx(-8.5)  # -10, -10, -10, -4
    assert math.isnan(auc[1])
    assert compare.mean_return_over_training(np.array([[100.0, 300]]), np.array([[2.0, 4]])) \
        == pytest.approx([(2 * 100 + 4 * 200) / 300])


def test_steps_to_threshold():
    steps = np.array([[100.0, 200, 300, 400], [100, 200, 300, 400]])
    returns = np.array([[np.nan, -10, np.nan, -4], [-20, -20, np.nan, -20]])
    assert compare.steps_to_threshold(steps, returns, -10.0)[0] == 200
    got = compare.steps_to_threshold(steps, returns, -5.0)
    assert got[0] == 400 and math.isnan(got[1])


def _curves(rng, start, end, seeds=8, iters=20):
    steps = np.tile(np.arange(1, iters + 1) * 1000.0, (seeds, 1))
    returns = start + (end - start) * np.linspace(0, 1, iters) + rng.normal(0, 1, (seeds, iters))
    returns[:, 1::3] = np.nan  # iterations in which no episode ended
    return steps, returns


def test_comparison_markdown():
    rng = np.random.default_rng(1)
    curves = {"base PPO": _curves(rng, -100, -50), "fast": _curves(rng, -100, -20),
              "same": _curves(rng, -100, -50)}
    labels = list(curves)
    final = {k: compare.final_values(r) for k, (_, r) in curves.items()}
    text = compare.comparison_markdown(labels, final, curves)
    assert text.startswith("## Does a variant differ from base PPO?")
    assert compare.comparison_markdown(labels, final, curves, env="hopper").startswith(
        "## Does a variant differ from base PPO on hopper?")
    threshold = compare.default_threshold(final, curves)
    assert -64 < threshold < -58  # halfway from about -100 to about -22
    assert f"env steps to return ≥ {threshold:.4g}" in text
    assert "| fast | 8 |" in text and "| 8/8 |" in text
    fast = [line for line in text.splitlines() if line.startswith("- fast vs base PPO: final return")]
    same = [line for line in text.splitlines() if line.startswith("- same vs base PPO: final return")]
    assert len(fast) == len(same) == 1
    assert " resolved at 5%" in fast[0] and "over 2 comparisons, 8 seeds each" in fast[0]
    assert "not resolved at 5%" in same[0]
    assert "- fast: final return higher" in text and "- same: final return" not in text
    assert "Holm–Bonferroni" in text and "not across the three measures" in text


def test_comparison_markdown_refuses_missing_labels():
    with pytest.raises(ValueError, match="need entries"):
        compare.comparison_markdown(["a", "b"], {"a": np.zeros(2)}, {"a": (np.ones((2, 1)),) * 2})


def test_inputs_from_rows_groups_by_variant_and_drops_diverged():
    iters = 3
    variants = ["base", "base", "x", "x"]
    rows = {"run": np.repeat(np.arange(4), iters), "seed": np.repeat([0, 1, 0, 1], iters),
            "variant": np.repeat(variants, iters), "env": np.repeat(["pendulum"] * 4, iters),
            "env_steps": np.tile([10.0, 20, 30], 4),
            "episode_return": np.arange(12, dtype=float),
            "diverged": np.repeat([0, 0, 0, 1], iters)}
    rows = {k: np.concatenate([v, v[:iters]]) for k, v in rows.items()}  # a run on another env
    rows["run"][-iters:], rows["env"][-iters:] = 4, "hopper"
    labels, final, curves = compare.inputs_from_rows(rows, "pendulum")
    assert labels == ["base", "x"]
    assert compare.inputs_from_rows(rows, "hopper")[0] == ["base"]
    assert final["base"] == pytest.approx([2.0, 5.0]) and final["x"] == pytest.approx([8.0])
    assert curves["base"][1].shape == (2, 3) and curves["x"][0].shape == (1, 3)
