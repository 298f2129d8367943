"""A sweep's metrics [R, I] -> a run folder (metrics.csv, summary.md, config.json, plots).

`write_run_folder` builds the folder next to its destination and renames it into place only
once every file is written; `load_run_folder` reads it back without pandas.
"""
from __future__ import annotations

import csv
import gzip
import json
import os
import shutil
from pathlib import Path
from typing import NamedTuple

import numpy as np

from experiments import compare, plots
from experiments.files import fsync_tree, replace_folder
from experiments.preflight import strict_json
from experiments.stats import diverged_metrics, divergence, final_stats, final_values, final_window, last_finite
from experiments.tables import fmt, fmt_steps

ID_COLUMNS = ("run", "seed", "variant", "env")
LEAD_METRICS = ("env_steps", "episode_return")
REQUIRED_METRICS = ("env_steps", "episode_return", "policy_loss", "approx_kl_k3", "approx_kl_k1",
                    "mean_reward", "value_loss", "entropy", "clip_frac", "explained_variance",
                    "outer_lr", "outer_update_norm")
REPORTED = {"episode_return": "final return", "policy_loss": "policy loss",
            "mean_reward": "mean reward", "approx_kl_k3": "approx KL (k3)"}
EVAL_METRIC = "eval_return"  # the in-program evaluation's, where Config.eval_every is set
HP_PREFIX = "hp_"  # swept hyperparameter columns: hp_outer_lr (σ0) vs the metric outer_lr (σ_k)
INT_COLUMNS = ("run", "seed", "diverged")
STR_COLUMNS = ("variant", "env")

class Group(NamedTuple):
    """Runs that differ only by seed: one env, one variant label, one swept point."""

    env: str
    variant: str
    point: tuple[float, ...]
    label: str
    index: np.ndarray  # int [n] run positions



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
            parts += [f"{swept[i]}={fmt(k[2][i])}" for i in varying]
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
    text = f"{fmt(mean)} [{fmt(low)}, {fmt(high)}]" if n >= 2 else fmt(mean)
    return text + (f" (n={n})" if n != n_expected else "")


def _env_summary(env, groups, steps, returns, finals, diverged, num_seeds) -> tuple[str, str]:
    """(headline, comparison section) of one env's groups; the section is "" where one variant
    or one seed leaves nothing to test. env: "" for a single-env sweep."""
    kept = {g.label: g.index[~diverged[g.index]] for g in groups}
    labels = [g.label for g in groups if kept[g.label].size]
    final = {label: finals[kept[label]] for label in labels}
    means = {label: final_stats(final[label]) for label in labels}
    labels = [label for label in labels if means[label][3] > 0]
    where = f" on {env}" if env else ""
    if not labels:
        return f"No run{where} both finished an episode and kept finite losses.", ""
    best = max(labels, key=lambda label: means[label][0])
    mean, low, high, n = means[best]
    head = f"Highest mean final return{where}: **{best}**, {_cell(mean, low, high, n, n)}, n={n}"
    if len(labels) < 2:
        return head + "; one variant, nothing compared.", ""
    if num_seeds < 2:
        return head + "; one seed per variant, so no difference is tested.", ""
    baseline = labels[0]
    tests = {c.label: c for c in compare.compare_to_reference(labels, final, "final")}
    if best == baseline:
        lower = sum(c.resolved and c.test.difference < 0 for c in tests.values())
        head += (f", the baseline; other variants resolved lower: {lower} of {len(tests)} "
                 "(Holm-corrected Welch test at 5%).")
    else:
        c = tests[best]
        verdict = ("not tested (too few finite values or no spread)" if not np.isfinite(c.p_holm)
                   else f"{'resolved' if c.resolved else 'not resolved'} (Holm-corrected Welch "
                        f"test at 5%, p = {c.p_holm:.2g})")
        head += (f"; its difference to the baseline {baseline}, {c.test.difference:+.4g}, is "
                 f"{verdict}.")
    curves = {label: (steps[kept[label]], returns[kept[label]]) for label in labels}
    return head, compare.comparison_markdown(labels, final, curves, env=env)


def _summary(title, runs, metrics, swept, groups, diverged, first_bad) -> str:
    num_iters = np.shape(metrics["env_steps"])[1]
    finals = {m: final_values(metrics[m]) for m in REPORTED}
    reported = dict(REPORTED)
    if EVAL_METRIC in metrics:  # the last evaluation, not a mean over the last iterations
        finals[EVAL_METRIC] = last_finite(metrics[EVAL_METRIC])
        reported[EVAL_METRIC] = "final eval return"
    envs = list(dict.fromkeys(str(r["env"]) for r in runs))
    seeds = {int(r["seed"]) for r in runs}
    last_steps = np.asarray(metrics["env_steps"], dtype=float)[:, -1]
    lines = [f"# {title or 'PPO sweep'}", "",
             f"- env: {', '.join(envs)}",
             f"- seeds: {len(seeds)}; runs: {len(runs)} in {len(groups)} groups; "
             f"diverged: {int(diverged.sum())}",
             f"- logged iterations: {num_iters}; "
             f"env steps per run: {fmt_steps(np.nanmax(last_steps))}",
             f"- final values: per-run mean over the last {final_window(num_iters)} logged "
             "iterations (last 10%, NaN returns ignored)",
             *(["- final eval return: the mean return of the last in-program evaluation (the "
                "policy's mean action or argmax, a full episode on each of Config.eval_envs fresh envs)"]
               if EVAL_METRIC in metrics else []),
             "- intervals: 95% Student-t over seeds; diverged runs excluded",
             f"- swept: {', '.join(swept) if swept else 'nothing'}", ""]

    stats = {g.label: {m: final_stats(finals[m][g.index[~diverged[g.index]]]) for m in reported}
             for g in groups}
    steps = np.asarray(metrics["env_steps"], dtype=float)
    returns = np.asarray(metrics["episode_return"], dtype=float)
    sections = []
    for env in envs:
        head, section = _env_summary(env if len(envs) > 1 else "", [g for g in groups if g.env == env],
                                     steps, returns, finals["episode_return"], diverged, len(seeds))
        lines.append(head)
        sections += [section] if section else []
    lines.append("")
    for variant in dict.fromkeys(g.variant for g in groups):
        members = [g for g in groups if g.variant == variant]
        env_col = ["env"] if len(envs) > 1 else []
        head = [*env_col, *swept, "n seeds", "diverged", *reported.values()]
        lines += [f"## {variant}", "", "| " + " | ".join(head) + " |",
                  "|" + "---|" * len(head)]
        for g in members:
            n = int((~diverged[g.index]).sum())
            cells = [*([g.env] if env_col else []), *(fmt(v) for v in g.point),
                     str(n), str(len(g.index) - n),
                     *(_cell(*stats[g.label][m], n) for m in reported)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")

    lines += sections
    lines += ["## Diverged runs", ""]
    if diverged.any():
        head = ["run", "seed", "variant", *swept, "first non-finite iteration", "env_steps",
                "non-finite metrics"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        steps = np.asarray(metrics["env_steps"])
        for i in np.flatnonzero(diverged):
            r = runs[i]
            bad = diverged_metrics(metrics, i)
            cells = [str(int(r["run"])), str(int(r["seed"])), str(r["variant"]),
                     *(fmt(float(r[s])) for s in swept), str(int(first_bad[i])),
                     fmt_steps(float(steps[i, first_bad[i]])), ", ".join(bad)]
            lines.append("| " + " | ".join(cells) + " |")
    else:
        lines.append("None.")
    lines += ["", "Files: `metrics.csv` (one row per run × logged iteration), `config.json`, "
              "`plot_*.png`. Load with `experiments.report.load_run_folder`.", ""]
    return "\n".join(lines)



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
    config_text = strict_json(config, indent=2, sort_keys=True)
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
        plots.write_plots(tmp, title, metrics, groups, diverged)
        fsync_tree(tmp)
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
