"""Statistics of a sweep's metrics: means and Student-t intervals over seeds, final values,
forward fill and divergence. Every array is float [R, I] (runs × logged iterations) unless said."""
from __future__ import annotations

import math

import numpy as np

LOSS_METRICS = ("policy_loss", "value_loss", "approx_kl_k3", "entropy")
# NaN by design: no episode ended in the iteration, no evaluation was due, or a heavy-tail
# diagnostic off its schedule
MAY_BE_NAN = ("episode_return", "episode_length", "eval_return", "eval_length")
MAY_BE_NAN_PREFIX = "tail_"

# Two-sided 95% Student-t critical values t(0.975, df), df = 1..30.
_T975 = (12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004,
         2.262157, 2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905,
         2.109816, 2.100922, 2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899,
         2.059539, 2.055529, 2.051831, 2.048407, 2.045230, 2.042272)
_Z975 = 1.959963984540054


def t_critical(df, level: float = 0.95):
    """Two-sided Student-t critical value t((1 + level)/2, df); df int or int array, NaN if df < 1.

    Uses scipy when importable; otherwise a table for df ≤ 30 and the Cornish–Fisher
    expansion beyond (error < 2e-6), which supports level=0.95 only.
    """
    df_arr = np.asarray(df, dtype=float)
    try:
        from scipy.stats import t as student_t
    except ImportError:
        student_t = None
    if student_t is not None:
        with np.errstate(invalid="ignore"):
            out = student_t.ppf(0.5 + level / 2.0, np.maximum(df_arr, 1.0))
    else:
        if not math.isclose(level, 0.95):
            raise ValueError(f"level={level} needs scipy; without it only level=0.95 is tabulated")
        d = np.maximum(df_arr, 1.0)
        z = _Z975
        series = (z + (z**3 + z) / (4 * d) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * d**2)
                  + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * d**3))
        table = np.asarray(_T975)[np.clip(d.astype(int), 1, 30) - 1]
        out = np.where(d <= 30, table, series)
    out = np.where(df_arr >= 1, out, np.nan)
    return float(out) if out.ndim == 0 else out


def nanmean(x, axis=None):
    """Mean of the finite entries along `axis`; NaN, without numpy's empty-slice warning, where
    there are none."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(ok.any(axis=axis), np.where(ok, x, 0.0).sum(axis=axis) / ok.sum(axis=axis), np.nan)


def mean_ci(values: np.ndarray, level: float = 0.95, axis: int = 0):
    """Mean, CI low, CI high (Student-t) and n along `axis`, ignoring non-finite entries.

    values float [..., n, ...]; each result has `axis` removed. CI is NaN where n < 2.
    """
    x = np.asarray(values, dtype=float)
    ok = np.isfinite(x)
    n = ok.sum(axis=axis)
    mean = nanmean(x, axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        dev = np.where(ok, x - np.expand_dims(mean, axis), 0.0)
        sd = np.sqrt((dev**2).sum(axis=axis) / np.maximum(n - 1, 1))
        half = np.where(n >= 2, t_critical(n - 1, level) * sd / np.sqrt(np.maximum(n, 1)), np.nan)
    return mean, mean - half, mean + half, n


def final_stats(values: np.ndarray) -> tuple[float, float, float, int]:
    """(mean, ci_low, ci_high, n) of values float [n] with a 95% t-interval; non-finite ignored."""
    mean, low, high, n = mean_ci(np.ravel(values))
    return float(mean), float(low), float(high), int(n)


def final_window(num_iterations: int) -> int:
    """How many of the last logged iterations make a run's final value: ⌈10%⌉, at least 1."""
    return max(1, -(-num_iterations // 10))


def final_values(x: np.ndarray) -> np.ndarray:
    """Per-run NaN-mean over the last `final_window(I)` iterations; x float [R, I] -> [R]."""
    x = np.asarray(x, dtype=float)
    tail = x[:, -final_window(x.shape[1]):]
    return mean_ci(tail, axis=1)[0]


def must_be_finite(name: str) -> bool:
    """Whether a logged metric is finite in every iteration of a healthy run: all but
    MAY_BE_NAN and the `tail_*` diagnostics (NaN off their schedule or beyond the epoch budget)."""
    return name not in MAY_BE_NAN and not name.startswith(MAY_BE_NAN_PREFIX)


def _nonfinite(metrics: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: ~np.isfinite(np.asarray(v, dtype=float)) for k, v in sorted(metrics.items()) if must_be_finite(k)}


def divergence(metrics: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(diverged bool [R], first non-finite logged iteration int [R], −1 where none).

    A run diverged if any metric that `must_be_finite` is non-finite at any iteration.
    """
    bad = np.zeros(np.shape(metrics["env_steps"]), bool)
    for b in _nonfinite(metrics).values():
        bad |= b
    diverged = bad.any(axis=1)
    return diverged, np.where(diverged, bad.argmax(axis=1), -1)


def diverged_metrics(metrics: dict[str, np.ndarray], run: int) -> list[str]:
    """The metrics that turned non-finite in run `run`, the first to do so first (then by name)."""
    first = {k: int(b[run].argmax()) for k, b in _nonfinite(metrics).items() if b[run].any()}
    return sorted(first, key=lambda k: (first[k], k))


def last_finite(x: np.ndarray) -> np.ndarray:
    """Each row's last finite value, NaN where it has none; x float [R, I] -> [R]."""
    return forward_fill(x)[:, -1]


def forward_fill(x: np.ndarray) -> np.ndarray:
    """Fill each NaN with the last finite value before it in its row; leading NaNs stay. [R, I]."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    idx = np.where(ok, np.arange(x.shape[1]), 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    filled = np.take_along_axis(x, idx, axis=1)
    seen = np.maximum.accumulate(ok, axis=1)
    return np.where(seen, filled, np.nan)

