"""A sweep's metrics [R, I] -> a run folder (metrics.csv, summary.md, config.json, plots).

`write_run_folder` builds the folder next to its destination and renames it into place only
once every file is written; `load_run_folder` reads it back without pandas.
"""
from __future__ import annotations

import csv
import gzip
import json
import math
import os
import shutil
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np

ID_COLUMNS = ("run", "seed", "variant", "env")
LEAD_METRICS = ("env_steps", "episode_return")
REQUIRED_METRICS = ("env_steps", "episode_return", "policy_loss", "approx_kl_k3", "approx_kl_k1",
                    "mean_reward", "value_loss", "entropy", "clip_frac", "explained_variance",
                    "outer_lr", "outer_update_norm")
LOSS_METRICS = ("policy_loss", "value_loss", "approx_kl_k3", "entropy")
REPORTED = {"episode_return": "final return", "policy_loss": "policy loss",
            "mean_reward": "mean reward", "approx_kl_k3": "approx KL (k3)"}
PLOT_TITLES = {"episode_return": "Episode return", "policy_loss": "Policy loss",
               "mean_reward": "Mean reward per step", "approx_kl_k3": "Approximate KL (k3)"}
HP_PREFIX = "hp_"  # swept hyperparameter columns: hp_outer_lr (σ0) vs the metric outer_lr (σ_k)
INT_COLUMNS = ("run", "seed", "diverged")
STR_COLUMNS = ("variant", "env")

# Two-sided 95% Student-t critical values t(0.975, df), df = 1..30.
_T975 = (12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004,
         2.262157, 2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905,
         2.109816, 2.100922, 2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899,
         2.059539, 2.055529, 2.051831, 2.048407, 2.045230, 2.042272)
_Z975 = 1.959963984540054


class Group(NamedTuple):
    """Runs that differ only by seed: one env, one variant label, one swept point."""

    env: str
    variant: str
    point: tuple[float, ...]
    label: str
    index: np.ndarray  # int [n] run positions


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


def divergence(metrics: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(diverged bool [R], first non-finite logged iteration int [R], −1 where none).

    A run diverged if any of LOSS_METRICS is non-finite at any iteration.
    """
    bad = np.zeros(np.shape(metrics["policy_loss"]), bool)
    for name in LOSS_METRICS:
        bad |= ~np.isfinite(np.asarray(metrics[name], dtype=float))
    diverged = bad.any(axis=1)
    return diverged, np.where(diverged, bad.argmax(axis=1), -1)


def forward_fill(x: np.ndarray) -> np.ndarray:
    """Fill each NaN with the last finite value before it in its row; leading NaNs stay. [R, I]."""
    x = np.asarray(x, dtype=float)
    ok = np.isfinite(x)
    idx = np.where(ok, np.arange(x.shape[1]), 0)
    np.maximum.accumulate(idx, axis=1, out=idx)
    filled = np.take_along_axis(x, idx, axis=1)
    seen = np.maximum.accumulate(ok, axis=1)
    return np.where(seen, filled, np.nan)


def _fmt(x: float) -> str:
    return f"{x:.4g}" if np.isfinite(x) else str(x)


def _fmt_steps(x: float) -> str:
    return str(int(x)) if np.isfinite(x) and float(x).is_integer() else _fmt(x)


def _groups(runs: list[dict], swept: list[str]) -> list[Group]:
    keys = [(str(r["env"]), str(r["variant"]), tuple(float(r[s]) for s in swept)) for r in runs]
    order = list(dict.fromkeys(keys))
    envs = {k[0] for k in order}
    varying = [i for i, _ in enumerate(swept) if len({k[2][i] for k in order}) > 1]
    per_variant = {}
    for k in order:
        per_variant.setdefault((k[0], k[1]), set()).add(k[2])
    show_point = any(len(points) > 1 for points in per_variant.values())
    groups = []
    for k in order:
        parts = [k[1]] + ([k[0]] if len(envs) > 1 else [])
        if show_point:
            parts += [f"{swept[i]}={_fmt(k[2][i])}" for i in varying]
        index = np.array([j for j, key in enumerate(keys) if key == k], dtype=int)
        groups.append(Group(k[0], k[1], k[2], ", ".join(parts), index))
    return groups


def _validate(runs, metrics, swept):
    missing = [m for m in REQUIRED_METRICS if m not in metrics]
    if missing:
        raise ValueError(f"metrics lacks {missing}; required: {list(REQUIRED_METRICS)}")
    shapes = {k: np.shape(v) for k, v in metrics.items()}
    if len(set(shapes.values())) != 1 or len(shapes["env_steps"]) != 2:
        raise ValueError(f"every metric must be [R, I] with one shape; got {shapes}")
    num_runs, num_iters = shapes["env_steps"]
    if num_runs != len(runs) or num_iters < 1:
        raise ValueError(f"metrics are [{num_runs}, {num_iters}] but runs has {len(runs)} entries"
                         "; need R = len(runs) and I ≥ 1")
    reserved = {*ID_COLUMNS, "diverged"}
    hp_columns = {HP_PREFIX + s for s in swept}
    clash = sorted((set(metrics) | hp_columns) & reserved | set(metrics) & hp_columns)
    if clash:
        raise ValueError(f"column names {clash} are used twice; {sorted(reserved)} and the "
                         f"{HP_PREFIX}<swept name> columns are reserved")
    for r in runs:
        lacking = [k for k in (*ID_COLUMNS, *swept) if k not in r]
        if lacking:
            raise ValueError(f"run {r.get('run', '?')} lacks keys {lacking}")


def _as_text(values) -> np.ndarray:
    """Shortest round-tripping decimal of each entry (float32 stays short); bools as 0/1."""
    a = np.asarray(values)
    return (a.astype(np.int8) if a.dtype == bool else a).astype(str)


def _write_csv(path: Path, runs, metrics, swept, diverged):
    others = sorted(set(metrics) - set(LEAD_METRICS))
    header = [*ID_COLUMNS, *LEAD_METRICS, *(HP_PREFIX + s for s in swept), *others, "diverged"]
    as_str = {k: _as_text(metrics[k]) for k in (*LEAD_METRICS, *others)}
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for i, r in enumerate(runs):
            fixed = [str(int(r["run"])), str(int(r["seed"])), str(r["variant"]), str(r["env"])]
            hp = [repr(float(r[s])) for s in swept]
            cols = [as_str[k][i] for k in (*LEAD_METRICS, *others)]
            flag = "1" if diverged[i] else "0"
            writer.writerows([*fixed, *row[:2], *hp, *row[2:], flag]
                             for row in np.stack(cols, axis=1).tolist())


def _cell(mean, low, high, n, n_expected):
    if n == 0:
        return "—"
    text = f"{_fmt(mean)} [{_fmt(low)}, {_fmt(high)}]" if n >= 2 else _fmt(mean)
    return text + (f" (n={n})" if n != n_expected else "")


def _summary(title, runs, metrics, swept, groups, diverged, first_bad) -> str:
    num_iters = np.shape(metrics["env_steps"])[1]
    finals = {m: final_values(metrics[m]) for m in REPORTED}
    envs = list(dict.fromkeys(str(r["env"]) for r in runs))
    seeds = {int(r["seed"]) for r in runs}
    last_steps = np.asarray(metrics["env_steps"], dtype=float)[:, -1]
    lines = [f"# {title or 'PPO sweep'}", "",
             f"- env: {', '.join(envs)}",
             f"- seeds: {len(seeds)}; runs: {len(runs)} in {len(groups)} groups; "
             f"diverged: {int(diverged.sum())}",
             f"- logged iterations: {num_iters}; "
             f"env steps per run: {_fmt_steps(np.nanmax(last_steps))}",
             f"- final values: per-run mean over the last {final_window(num_iters)} logged "
             "iterations (last 10%, NaN returns ignored)",
             "- intervals: 95% Student-t over seeds; diverged runs excluded",
             f"- swept: {', '.join(swept) if swept else 'nothing'}", ""]

    stats = {g.label: {m: final_stats(finals[m][g.index[~diverged[g.index]]]) for m in REPORTED}
             for g in groups}
    for env in envs:
        ranked = [g for g in groups if g.env == env and stats[g.label]["episode_return"][3] > 0]
        if ranked:
            best = max(ranked, key=lambda g: stats[g.label]["episode_return"][0])
            mean, low, high, n = stats[best.label]["episode_return"]
            lines.append(f"Best final return{' on ' + env if len(envs) > 1 else ''}: "
                         f"**{best.label}**, {_cell(mean, low, high, n, n)}, n={n}")
    lines.append("")

    for variant in dict.fromkeys(g.variant for g in groups):
        members = [g for g in groups if g.variant == variant]
        env_col = ["env"] if len(envs) > 1 else []
        head = [*env_col, *swept, "n seeds", "diverged", *REPORTED.values()]
        lines += [f"## {variant}", "", "| " + " | ".join(head) + " |",
                  "|" + "---|" * len(head)]
        for g in members:
            n = int((~diverged[g.index]).sum())
            cells = [*([g.env] if env_col else []), *(_fmt(v) for v in g.point),
                     str(n), str(len(g.index) - n),
                     *(_cell(*stats[g.label][m], n) for m in REPORTED)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")

    lines += ["## Diverged runs", ""]
    if diverged.any():
        head = ["run", "seed", "variant", *swept, "first non-finite iteration", "env_steps",
                "non-finite metrics"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        steps = np.asarray(metrics["env_steps"])
        for i in np.flatnonzero(diverged):
            r = runs[i]
            bad = [m for m in LOSS_METRICS if not np.isfinite(np.asarray(metrics[m])[i]).all()]
            cells = [str(int(r["run"])), str(int(r["seed"])), str(r["variant"]),
                     *(_fmt(float(r[s])) for s in swept), str(int(first_bad[i])),
                     _fmt_steps(float(steps[i, first_bad[i]])), ", ".join(bad)]
            lines.append("| " + " | ".join(cells) + " |")
    else:
        lines.append("None.")
    lines += ["", "Files: `metrics.csv` (one row per run × logged iteration), `config.json`, "
              "`plot_*.png`. Load with `experiments.report.load_run_folder`.", ""]
    return "\n".join(lines)


def _plot_metric(ax, name, metrics, groups, diverged):
    steps = np.asarray(metrics["env_steps"], dtype=float)
    values = forward_fill(metrics[name])
    colors = _colors(len(groups))
    for g, color in zip(groups, colors):
        keep = g.index[~diverged[g.index]]
        if keep.size == 0:
            continue
        x = np.nanmean(steps[keep], axis=0)
        mean, low, high, _ = mean_ci(values[keep], axis=0)
        ax.plot(x, mean, color=color, label=f"{g.label} (n={keep.size})")
        band = np.isfinite(low) & np.isfinite(high)
        ax.fill_between(x, np.where(band, low, mean), np.where(band, high, mean),
                        where=band, color=color, alpha=0.2 if len(groups) <= 6 else 0.1,
                        linewidth=0)
    ax.set_title(PLOT_TITLES[name])
    ax.set_xlabel("environment steps")
    ax.set_ylabel(name)
    ax.grid(alpha=0.3)


def _colors(n):
    import matplotlib

    if n > 20:
        return [matplotlib.colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i) for i in range(n)]


def _figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _write_plots(folder: Path, title, metrics, groups, diverged):
    n = len(groups)
    font = "small" if n <= 10 else "x-small"
    heading = (title or "PPO sweep") + " — mean and 95% t-interval over seeds, diverged excluded"
    legend_cols = -(-n // 24)
    for name in PLOT_TITLES:
        fig = _figure(7 + 2.5 * legend_cols * (n > 6), max(4.5, 0.2 * min(n, 24) + 1))
        ax = fig.add_subplot()
        _plot_metric(ax, name, metrics, groups, diverged)
        if n <= 6:
            ax.legend(fontsize=font)
        else:
            fig.legend(loc="outside right upper", fontsize=font, ncols=legend_cols)
        fig.suptitle(heading, fontsize="medium")
        fig.savefig(folder / f"plot_{name}.png", dpi=110)
    fig = _figure(12, 8 + 0.2 * -(-n // 4))
    axes = fig.subplots(2, 2)
    for ax, name in zip(axes.flat, PLOT_TITLES):
        _plot_metric(ax, name, metrics, groups, diverged)
    fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(n, 4), fontsize=font)
    fig.suptitle(heading, fontsize="medium")
    fig.savefig(folder / "plot_overview.png", dpi=110)


def library_versions() -> dict[str, str | None]:
    """Installed versions of the libraries a run's numbers depend on (None: not installed);
    a run resumed elsewhere records each piece's in `earlier`."""
    from importlib import metadata

    out = {}
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "brax", "gymnax"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def write_atomic(path: Path, text: str) -> None:
    """Write `text` to a temporary file beside `path`, then rename it over `path`: a crash
    leaves either the old file or the new one, never a half-written one."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def replace_folder(new, dst) -> Path:
    """Move the whole folder `new` to `dst`, replacing any folder there: the old one is moved
    aside to `<dst>.old-<pid>` and removed only once the new one is in place (and moved back if
    that move fails), so that a kill leaves dst, or the old folder beside it, never neither.
    Once the new folder is in place, an old one that cannot be removed is left with a warning
    rather than an error: the results are written either way."""
    new, dst = Path(new), Path(dst)
    if not dst.exists():
        os.replace(new, dst)
        return dst
    old = dst.with_name(f"{dst.name}.old-{os.getpid()}")
    os.replace(dst, old)
    try:
        os.replace(new, dst)
    except BaseException:
        os.replace(old, dst)
        raise
    shutil.rmtree(old, ignore_errors=True)
    if old.exists():
        warnings.warn(f"{dst} is written, but the folder it replaced could not be removed; "
                      f"delete {old} by hand", stacklevel=2)
    return dst


def _fsync_tree(folder: Path):
    for path in folder.iterdir():
        if path.is_dir():
            _fsync_tree(path)
            continue
        with open(path, "rb") as f:
            os.fsync(f.fileno())
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_run_folder(out_dir, config: dict, runs: list[dict], metrics: dict[str, np.ndarray],
                     swept: list[str], title: str = "", *, overwrite: bool = False,
                     extra=None) -> Path:
    """Write metrics.csv, summary.md, config.json and plot_*.png into out_dir; return its path.

    runs: R dicts in run order with run, seed, variant, env and every name in `swept`;
    metrics: name -> float [R, I] holding at least REQUIRED_METRICS. metrics.csv has a row per
    run × logged iteration: run, seed, variant, env, env_steps, episode_return, hp_<swept>,
    the other metrics by name, diverged (see `divergence`; such runs stay in the CSV and are
    left out of means and intervals). The folder is built as `<out_dir>.partial-<pid>` and
    renamed into place once complete; an existing out_dir is refused unless overwrite=True.
    extra(folder, runs, metrics) -> str, if given, writes a sweep's own tables and figures
    into the partial folder; the markdown it returns is appended to summary.md.
    """
    out = Path(out_dir)
    swept = list(swept)
    if out.exists() and not (overwrite and out.is_dir()):
        raise FileExistsError(f"{out} exists; pass overwrite=True to replace it"
                              if out.is_dir() else f"{out} exists and is not a folder")
    _validate(runs, metrics, swept)
    config_text = json.dumps(config, indent=2, sort_keys=True)
    diverged, first_bad = divergence(metrics)
    groups = _groups(runs, swept)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.partial-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        (tmp / "config.json").write_text(config_text + "\n")
        _write_csv(tmp / "metrics.csv", runs, metrics, swept, diverged)
        summary = _summary(title, runs, metrics, swept, groups, diverged, first_bad)
        if extra is not None:
            summary += "\n" + extra(tmp, runs, metrics)
        (tmp / "summary.md").write_text(summary)
        _write_plots(tmp, title, metrics, groups, diverged)
        _fsync_tree(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return replace_folder(tmp, out)


def load_run_folder(path) -> dict:
    """{"config": dict, "rows": column -> array [R·I]} from a folder written by write_run_folder.

    run, seed, diverged are int arrays; variant, env str arrays; every other column float.
    `pandas.read_csv(path / "metrics.csv")` reads the same table. A folder whose metrics.csv
    was gzipped to metrics.csv.gz (as the committed GPU results are) reads the same.
    """
    folder = Path(path)
    config = json.loads((folder / "config.json").read_text())
    plain, packed = folder / "metrics.csv", folder / "metrics.csv.gz"
    with (gzip.open(packed, "rt", newline="") if packed.exists() and not plain.exists()
          else open(plain, newline="")) as f:
        reader = csv.reader(f)
        header = next(reader)
        columns = list(zip(*reader)) or [()] * len(header)
    rows = {}
    for name, col in zip(header, columns):
        if name in INT_COLUMNS:
            rows[name] = np.array(col, dtype=np.int64)
        elif name in STR_COLUMNS:
            rows[name] = np.array(col, dtype=str)
        else:
            rows[name] = np.array(col, dtype=float)
    return {"config": config, "rows": rows}
