"""Does a variant help? Per-seed tests against the sweep's baseline and early-learning measures.

Entry points: `comparison_markdown(labels, final, curves)` returns the summary section;
`inputs_from_rows(rows, env)` builds its arguments from `load_run_folder(path)["rows"]`;
`python -m experiments.compare RUN_FOLDER` prints the section for a written run folder.
Statistics are numpy only; scipy, when importable, gives the Student-t tail and quantile.
"""
from __future__ import annotations

import math
import sys
from typing import NamedTuple

import numpy as np

from experiments.stats import final_values, forward_fill, mean_ci

ALPHA = 0.05
MEASURES = {"final": "final return", "auc": "mean return over training",
            "steps": "env steps to threshold"}


class Welch(NamedTuple):
    """Welch's unequal-variance t-test of mean(a) − mean(b)."""

    difference: float
    low: float  # two-sided interval at `level`
    high: float
    p_value: float  # two-sided
    df: float
    n_a: int
    n_b: int


class Paired(NamedTuple):
    """Student's paired t-test of the mean of a_i − b_i over pairs i (one seed on two settings)."""

    difference: float
    low: float  # two-sided interval at `level`
    high: float
    p_value: float  # two-sided
    n: int  # pairs with both values finite


class Comparison(NamedTuple):
    """One variant against the reference on one measure; p_holm is adjusted within the measure."""

    label: str
    reference: str
    measure: str  # a key of MEASURES
    test: Welch
    boot_low: float  # bootstrap interval of the difference of means
    boot_high: float
    p_holm: float
    comparisons: int  # how many p-values the Holm adjustment ran over

    @property
    def resolved(self) -> bool:
        return bool(self.p_holm < ALPHA)


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the regularized incomplete beta function (modified Lentz)."""
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 500):
        for num in (m * (b - m) * x / ((qam + 2 * m) * (a + 2 * m)),
                    -(a + m) * (qab + m) * x / ((a + 2 * m) * (qap + 2 * m))):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    """Regularized incomplete beta I_x(a, b) for x in [0, 1]."""
    if x <= 0.0 or x >= 1.0:
        return float(x >= 1.0)
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                     + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_two_sided_p(t: float, df: float) -> float:
    """P(|T| ≥ |t|) for Student's T with df > 0 degrees of freedom (df may be fractional)."""
    try:
        from scipy.stats import t as student_t
    except ImportError:
        return _betainc(df / 2.0, 0.5, df / (df + t * t))
    return float(2.0 * student_t.sf(abs(t), df))


def t_quantile(q: float, df: float) -> float:
    """The q-quantile of Student's T with df > 0 (fractional) degrees of freedom, q in (0.5, 1)."""
    try:
        from scipy.stats import t as student_t
    except ImportError:
        lo, hi = 0.0, 1e6
        for _ in range(200):  # bisection on the tail probability
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if t_two_sided_p(mid, df) / 2.0 > 1.0 - q else (lo, mid)
        return 0.5 * (lo + hi)
    return float(student_t.ppf(q, df))


def _finite(x) -> np.ndarray:
    x = np.asarray(x, dtype=float).ravel()
    return x[np.isfinite(x)]


def welch(a, b, level: float = 0.95) -> Welch:
    """Welch's t-test of mean(a) − mean(b); a float [n_a], b float [n_b], non-finite dropped.

    NaN difference/interval/p where either side has fewer than 2 values; p and interval are
    NaN where both variances are 0.
    """
    a, b = _finite(a), _finite(b)
    na, nb = a.size, b.size
    if na < 2 or nb < 2:
        diff = a.mean() - b.mean() if na and nb else math.nan
        return Welch(float(diff), math.nan, math.nan, math.nan, math.nan, na, nb)
    va, vb = a.var(ddof=1) / na, b.var(ddof=1) / nb
    diff, se = float(a.mean() - b.mean()), math.sqrt(va + vb)
    if se == 0.0:
        return Welch(diff, math.nan, math.nan, math.nan, math.nan, na, nb)
    df = (va + vb) ** 2 / (va**2 / (na - 1) + vb**2 / (nb - 1))
    half = t_quantile(0.5 + level / 2.0, df) * se
    return Welch(diff, diff - half, diff + half, t_two_sided_p(diff / se, df), float(df), na, nb)


def paired(a, b, level: float = 0.95) -> Paired:
    """Paired t-test of mean(a − b); a, b float [n], pair i being a[i] and b[i]; pairs with a
    non-finite side dropped. NaN interval and p with fewer than 2 pairs or where every pair
    differs by the same amount (the difference is then exact)."""
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired: {a.size} values against {b.size}; a pair needs one of each")
    d = (a - b)[np.isfinite(a) & np.isfinite(b)]
    n = d.size
    diff = float(d.mean()) if n else math.nan
    if n < 2 or d.std() == 0.0:
        return Paired(diff, math.nan, math.nan, math.nan, n)
    se = float(d.std(ddof=1)) / math.sqrt(n)
    half = t_quantile(0.5 + level / 2.0, n - 1) * se
    return Paired(diff, diff - half, diff + half, t_two_sided_p(diff / se, n - 1), n)


def bootstrap_difference(a, b, seed: int = 0, resamples: int = 10_000,
                         level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of mean(a) − mean(b), resampling each side with replacement.

    a float [n_a], b float [n_b], non-finite dropped; (NaN, NaN) where either side is empty.
    """
    a, b = _finite(a), _finite(b)
    if not a.size or not b.size:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    da = a[rng.integers(0, a.size, (resamples, a.size))].mean(axis=1)
    db = b[rng.integers(0, b.size, (resamples, b.size))].mean(axis=1)
    low, high = np.quantile(da - db, [0.5 - level / 2.0, 0.5 + level / 2.0])
    return float(low), float(high)


def holm(p_values) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values, float [m] -> [m]; NaN entries stay NaN and are not counted."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    m = order.size
    adjusted = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out[order] = adjusted
    return out


def compare_to_reference(labels: list[str], values: dict[str, np.ndarray], measure: str,
                         reference: str | None = None, seed: int = 0) -> list[Comparison]:
    """Welch and bootstrap of every label against `reference` (default labels[0]), Holm over them.

    values: label -> per-seed values float [r]; returns one Comparison per other label, in order.
    """
    reference = labels[0] if reference is None else reference
    if reference not in values:
        raise ValueError(f"reference {reference!r} is not one of {list(values)}")
    others = [label for label in labels if label != reference]
    tests = [welch(values[label], values[reference]) for label in others]
    boots = [bootstrap_difference(values[label], values[reference], seed=seed + i)
             for i, label in enumerate(others)]
    p = np.array([t.p_value for t in tests])
    adjusted = holm(p)
    m = int(np.isfinite(p).sum())
    return [Comparison(label, reference, measure, t, lo, hi, float(q), m)
            for label, t, (lo, hi), q in zip(others, tests, boots, adjusted)]


def filled_returns(returns: np.ndarray) -> np.ndarray:
    """Episode returns [r, I] with iterations in which no episode ended forward-filled, and the
    iterations before a run's first finished episode given that episode's return."""
    filled = forward_fill(returns)
    seen = np.isfinite(filled)
    first = np.take_along_axis(filled, seen.argmax(axis=1)[:, None], axis=1)
    return np.where(seen, filled, first)


def mean_return_over_training(steps: np.ndarray, returns: np.ndarray) -> np.ndarray:
    """Normalized area under each run's return curve: the env-step-weighted mean of the filled
    return (`filled_returns`) over training. steps, returns float [r, I] -> [r]; NaN where a run
    never finished an episode."""
    steps = np.asarray(steps, dtype=float)
    weights = np.diff(steps, axis=1, prepend=0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (filled_returns(returns) * weights).sum(axis=1) / weights.sum(axis=1)


def steps_to_threshold(steps: np.ndarray, returns: np.ndarray, threshold: float) -> np.ndarray:
    """Env steps at the first iteration whose forward-filled return is ≥ threshold.

    steps, returns float [r, I] -> [r]; NaN for a run that never reaches it.
    """
    steps = np.asarray(steps, dtype=float)
    reached = forward_fill(returns) >= threshold
    first = np.take_along_axis(steps, reached.argmax(axis=1)[:, None], axis=1)[:, 0]
    return np.where(reached.any(axis=1), first, np.nan)


def default_threshold(final: dict[str, np.ndarray], curves: dict[str, tuple]) -> float:
    """Halfway from the mean first finished-episode return over every run to the best variant's
    mean final return."""
    first = np.concatenate([filled_returns(r)[:, 0] for _, r in curves.values()])
    best = max(float(np.nanmean(_finite(v))) if _finite(v).size else -math.inf
               for v in final.values())
    return float(np.nanmean(first) + 0.5 * (best - np.nanmean(first)))


def _num(x: float) -> str:
    return f"{x:.4g}" if np.isfinite(x) else "—"


def steps_text(x: float) -> str:
    """Env steps in short form: 51200 -> '51.2k', 2000000 -> '2M'."""
    if not np.isfinite(x):
        return "—"
    for scale, unit in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= scale:
            return f"{x / scale:.3g}{unit}"
    return f"{x:.3g}"


def _interval(values, fmt=_num) -> str:
    mean, low, high, n = mean_ci(_finite(values))
    if n == 0:
        return "—"
    return f"{fmt(mean)} [{fmt(low)}, {fmt(high)}]" if n >= 2 else fmt(mean)


def _sentence(c: Comparison, seeds: str) -> str:
    fmt = steps_text if c.measure == "steps" else _num
    sign = "+" if c.test.difference > 0 else ""
    diff = f"{sign}{fmt(c.test.difference)} [{fmt(c.test.low)}, {fmt(c.test.high)}]"
    if not np.isfinite(c.p_holm):
        verdict = "not tested (fewer than 2 finite values on a side, or no spread)"
    else:
        verdict = (f"{'resolved' if c.resolved else 'not resolved'} at {ALPHA:.0%} "
                   f"(Welch p = {c.test.p_value:.2g}, Holm-adjusted {c.p_holm:.2g} over "
                   f"{c.comparisons} comparison{'s' * (c.comparisons != 1)}, {seeds})")
    return (f"- {c.label} vs {c.reference}: {MEASURES[c.measure]} {diff}, {verdict}; "
            f"bootstrap [{fmt(c.boot_low)}, {fmt(c.boot_high)}]")


def _claim(c: Comparison) -> str:
    more = c.test.difference > 0
    if c.measure == "steps":
        return (f"reaches the threshold {'later' if more else 'sooner'} "
                f"({steps_text(abs(c.test.difference))} {'more' if more else 'fewer'} env steps)")
    return f"{MEASURES[c.measure]} {'higher' if more else 'lower'} ({c.test.difference:+.4g})"


def _seeds(n_a: int, n_b: int) -> str:
    return f"{n_a} seeds each" if n_a == n_b else f"{n_a} and {n_b} seeds"


def comparison_markdown(labels: list[str], final: dict[str, np.ndarray],
                        curves: dict[str, tuple[np.ndarray, np.ndarray]],
                        threshold: float | None = None, seed: int = 0, env: str = "") -> str:
    """The summary section: per-variant final return, mean return over training and env steps to a
    threshold (each mean [95% t-interval] over seeds), then each variant against labels[0].

    final: label -> per-seed final return float [r]; curves: label -> (env steps [r, I],
    episode return [r, I], NaN where no episode ended). threshold: default `default_threshold`.
    One env per call (a sweep over several writes one section each, naming `env` in the heading).
    """
    missing = [label for label in labels if label not in final or label not in curves]
    if not labels or missing:
        raise ValueError(f"labels {missing or labels} need entries in both final and curves")
    halfway = threshold is None
    if halfway:
        threshold = default_threshold(final, curves)
    values = {"final": {label: _finite(final[label]) for label in labels},
              "auc": {label: mean_return_over_training(*curves[label]) for label in labels},
              "steps": {label: steps_to_threshold(*curves[label], threshold) for label in labels}}
    reference = labels[0]
    comparisons = {m: compare_to_reference(labels, values[m], m, seed=seed) for m in MEASURES}

    lines = [f"## Does a variant differ from {reference}{' on ' + env if env else ''}?", ""]
    resolved = [c for m in MEASURES for c in comparisons[m] if c.resolved]
    if len(labels) < 2:
        lines.append("One variant only: nothing to compare.")
    elif resolved:
        lines += ["Resolved at 5% (Holm-corrected within each measure):", ""]
        lines += [f"- {c.label}: {_claim(c)} than {reference}" for c in resolved]
    else:
        lines.append(f"No difference from {reference} is resolved at 5% on any measure "
                     f"({len(labels) - 1} variant{'s' * (len(labels) > 2)} compared).")
    lines += ["", f"| variant | seeds | final return | mean return over training "
              f"| env steps to return ≥ {_num(threshold)} | reached |",
              "|---|---|---|---|---|---|"]
    for label in labels:
        reached = np.isfinite(values["steps"][label])
        lines.append(f"| {label} | {values['final'][label].size} | {_interval(values['final'][label])} "
                     f"| {_interval(values['auc'][label])} "
                     f"| {_interval(values['steps'][label], steps_text)} "
                     f"| {int(reached.sum())}/{reached.size} |")
    lines.append("")
    for m in MEASURES:
        for c in comparisons[m]:
            lines.append(_sentence(c, _seeds(c.test.n_a, c.test.n_b)))
    lines += ["", "How to read this: each value is a mean over seeds with its 95% Student-t interval. "
              "Final return: the per-run mean over the last 10% of iterations. Mean return over "
              "training: the area under the return curve divided by the env steps, with iterations "
              "in which no episode ended forward-filled (and those before a run's first finished "
              "episode given its return). Env steps to threshold: the first iteration whose "
              f"forward-filled return reaches {_num(threshold)}"
              + (" (halfway from the first return to the best final one)" if halfway else "")
              + "; its mean and test count only the runs that reached it. "
              f"Each comparison is Welch's two-sided t-test of the difference in means against "
              f"{reference}, with a seeded percentile bootstrap interval beside it; p-values are "
              "Holm–Bonferroni adjusted over the comparisons of one measure, which bounds the "
              "chance of any false claim per measure at 5%, not across the three measures, and the "
              "intervals are not adjusted. Not resolved means these seeds cannot tell the variants "
              "apart, not that they are equal.", ""]
    return "\n".join(lines)


def inputs_from_rows(rows: dict[str, np.ndarray], env: str):
    """(labels, final, curves) for `comparison_markdown` from `load_run_folder(path)["rows"]`.

    The runs on `env`, grouped by variant in run order; diverged runs are left out.
    """
    run_ids, first = np.unique(rows["run"], return_index=True)
    order = run_ids[np.argsort(first)]
    labels, members = [], {}
    for run in order:
        at = rows["run"] == run
        if rows["env"][at][0] != env or rows["diverged"][at].any():
            continue
        label = str(rows["variant"][at][0])
        if label not in members:
            labels.append(label)
        members.setdefault(label, []).append(at)
    final, curves = {}, {}
    for label in labels:
        steps = np.stack([rows["env_steps"][at] for at in members[label]])
        returns = np.stack([rows["episode_return"][at] for at in members[label]])
        final[label] = final_values(returns)
        curves[label] = (steps, returns)
    return labels, final, curves


def main(argv=None) -> int:
    """`python -m experiments.compare RUN_FOLDER`: print the comparison section of a run folder."""
    from experiments.report import load_run_folder

    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m experiments.compare RUN_FOLDER", file=sys.stderr)
        return 2
    rows = load_run_folder(argv[0])["rows"]
    envs = list(dict.fromkeys(rows["env"].tolist()))
    for env in envs:
        print(comparison_markdown(*inputs_from_rows(rows, env), env=env if len(envs) > 1 else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
