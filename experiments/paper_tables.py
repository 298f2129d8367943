"""The papers' own tables and figures for a sweep's run folder.

`early_stop` (Sun et al., early stopping in PPO: Tables 1–2, Fig. 1), `kl_penalty` (the PPO
paper's Table 1 normalized score), `code_level` (the ten code-level optimizations switched
off one at a time and on one at a time) and `classic` (PPO at CleanRL's settings beside
CleanRL's published returns) each take (folder, runs, metrics) as
`report.write_run_folder` passes them, write CSV and PNG files into `folder` and return the
markdown appended to summary.md. A run's result is its mean return over its last 50 episodes
(`last_episodes_return`); runs that diverged (`report.divergence`) are left out of every
mean and listed.
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import NamedTuple

import numpy as np

from experiments.report import _colors, _figure, _fmt, divergence, final_stats, forward_fill, nanmean, t_critical
from experiments.sweeps import MODES

LAST_EPISODES = 50
EPOCHS_CUTOFF = 500_000  # Table 2 counts the applied epochs of the first 500k env steps

# Schulman et al. (2017) Table 1, keyed by the kl_penalty sweep's variant labels. The stored
# text of the paper is a summary without the table; the figures are those quoted in the
# project's anchors (shared/anchors/README.md), and None where they quote none.
PPO_TABLE1: dict[str, float | None] = {
    "no clipping or penalty": -0.39,
    "clip ε=0.1": 0.76, "clip ε=0.2": 0.82, "clip ε=0.3": 0.70,
    "adaptive KL d_targ=0.003": None, "adaptive KL d_targ=0.01": 0.74, "adaptive KL d_targ=0.03": None,
    "fixed KL β=0.3": None, "fixed KL β=1": None, "fixed KL β=3": 0.72, "fixed KL β=10": None,
}

_MODE_STYLE = {0: "-", 1: "--", 2: ":"}


class _Runs(NamedTuple):
    envs: list[str]  # tasks in order of first appearance
    env: np.ndarray  # str [R]
    label: np.ndarray  # str [R] variant labels
    diverged: np.ndarray  # bool [R]
    final: np.ndarray  # float [R] last-50-episodes return; NaN for diverged runs


def last_episodes_return(episode_return: np.ndarray, episodes: np.ndarray,
                         n: int = LAST_EPISODES) -> np.ndarray:
    """Mean return over each run's last ≥ n finished episodes; float [R, I] × [R, I] -> [R].

    Walks back from the last iteration, taking whole iterations until their `episodes` add up
    to at least n (every iteration if the run finished fewer), and weights each taken
    iteration's mean return by its episode count, which gives the exact mean of the
    episodes finished there. NaN for a run that finished no episode.
    """
    ret = np.asarray(episode_return, dtype=float)
    count = np.asarray(episodes, dtype=float)
    ok = np.isfinite(ret) & (count > 0)
    count = np.where(ok, count, 0.0)
    later = np.cumsum(count[:, ::-1], axis=1)[:, ::-1] - count
    weight = np.where(ok & (later < n), count, 0.0)
    total = weight.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, (weight * np.where(ok, ret, 0.0)).sum(axis=1) / total, np.nan)


def _require(metrics, names):
    missing = [m for m in names if m not in metrics]
    if missing:
        raise ValueError(f"metrics lacks {missing}; these tables need {list(names)}")


def _prepare(runs, metrics) -> _Runs:
    _require(metrics, ("env_steps", "episode_return", "episodes", "policy_loss", "value_loss",
                       "approx_kl_k3", "entropy"))
    if len(runs) != np.shape(metrics["episode_return"])[0]:
        raise ValueError(f"{len(runs)} runs but metrics have {np.shape(metrics['episode_return'])[0]} rows")
    env = np.array([str(r["env"]) for r in runs])
    diverged, _ = divergence(metrics)
    final = last_episodes_return(metrics["episode_return"], metrics["episodes"])
    return _Runs(list(dict.fromkeys(env.tolist())), env, np.array([str(r["variant"]) for r in runs]),
                 diverged, np.where(diverged, np.nan, final))


def _task_mean(values, member, d: _Runs) -> tuple[float, int]:
    """(mean over tasks of the mean over seeds, runs counted) of values [R] where member [R]."""
    per_task = [nanmean(values[member & (d.env == e)]) for e in d.envs]
    used = int((member & np.isfinite(values)).sum())
    return float(nanmean(per_task)), used


def _cell_text(x, n, n_full):
    if n == 0:
        return "—"
    return _fmt(x) + (f" (n={n})" if n != n_full else "")


def _md_table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header),
            *("| " + " | ".join(r) + " |" for r in rows)]


def _write_csv(path: Path, header, rows):
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def _num(x) -> str:
    return "" if x is None else repr(float(x))


def _diverged_lines(runs, d: _Runs) -> list[str]:
    if not d.diverged.any():
        return ["No run diverged.", ""]
    listed = ", ".join(f"run {int(runs[i]['run'])} ({d.env[i]}, {d.label[i]}, seed {int(runs[i]['seed'])})"
                       for i in np.flatnonzero(d.diverged))
    return [f"Diverged runs, left out of every mean above: {listed}.", ""]


def _curve(metrics, name, index):
    """(mean env steps, mean of `name` over the runs index) [I]; NaNs skipped per iteration."""
    steps = np.asarray(metrics["env_steps"], dtype=float)[index]
    return nanmean(steps, axis=0), nanmean(np.asarray(metrics[name], dtype=float)[index], axis=0)


# ---------------------------------------------------------------------------------------------
# early_stop: Sun et al., Tables 1-2 and Fig. 1


def _es_key(run) -> tuple[int, float | None, int]:
    mode = int(round(float(run["kl_mode"])))
    d_target = float(f"{float(run['kl_target']):.6g}") if mode else None
    return mode, d_target, int(round(float(run["epochs"])))


def _es_row_label(row) -> str:
    mode, d_target = row
    name = MODES.get(mode, f"kl_mode={mode}")
    return name if d_target is None else f"{name} ({d_target:g})"


def _ner(final, d: _Runs) -> np.ndarray:
    """(r − min_E)/(max_E − min_E) per run over the non-diverged runs of its task E; [R]."""
    out = np.full(final.shape, np.nan)
    for e in d.envs:
        here = d.env == e
        vals = final[here]
        if np.isfinite(vals).any():
            lo, hi = np.nanmin(vals), np.nanmax(vals)
            if hi > lo:
                out[here] = (vals - lo) / (hi - lo)
    return out


def _es_table(values, keys, rows, ks, d: _Runs):
    """{(row, K): (mean over tasks and seeds, n runs)} and the most runs any cell has."""
    cells = {}
    key_rows = [(m, t) for m, t, _ in keys]
    key_ks = np.array([k for _, _, k in keys])
    for row in rows:
        in_row = np.array([kr == row for kr in key_rows])
        for k in ks:
            cells[row, k] = _task_mean(values, in_row & (key_ks == k), d)
    return cells, max((n for _, n in cells.values()), default=0)


def _es_markdown_and_csv(path, title, cells, n_full, rows, ks, note):
    header = ["", *(f"K={k}" for k in ks)]
    body = [[_es_row_label(r), *(_cell_text(*cells[r, k], n_full) for k in ks)] for r in rows]
    _write_csv(path, ["method", "d_target", *(f"K={k}" for k in ks)],
               [[MODES.get(r[0], f"kl_mode={r[0]}"), "" if r[1] is None else _num(r[1]),
                 *(_num(cells[r, k][0]) if cells[r, k][1] else "" for k in ks)] for r in rows])
    return [title, "", *_md_table(header, body), "", note, ""]


def _es_lines(keys, d: _Runs, first_env, k_max):
    """Fig. 1 (b)-(d) lines on first_env: PPO at each K, the early-stopping rows at k_max.

    Each line is (label, run indices, color, kl_mode); diverged runs are left out.
    """
    lines = []
    ppo_ks = sorted({k for m, _, k in keys if m == 0})
    es_rows = sorted({(m, t) for m, t, k in keys if m != 0 and k == k_max})
    wanted = [((0, None), k) for k in ppo_ks] + [(row, k_max) for row in es_rows]
    for (row, k), color in zip(wanted, _colors(len(wanted))):
        index = np.array([i for i, (m, t, kk) in enumerate(keys)
                          if (m, t) == row and kk == k and d.env[i] == first_env and not d.diverged[i]],
                         dtype=int)
        if index.size:
            lines.append((f"{_es_row_label(row)} K={k} (n={index.size})", index, color, row[0]))
    return lines


def _plot_lines(ax, metrics, name, lines, fill=False):
    values = {name: forward_fill(metrics[name]) if fill else metrics[name],
              "env_steps": metrics["env_steps"]}
    for label, index, color, mode in lines:
        x, y = _curve(values, name, index)
        ax.plot(x, y, _MODE_STYLE.get(mode, "-."), color=color, label=label)
    ax.set_xlabel("environment steps")
    ax.grid(alpha=0.3)


def _fig1a(path, cells, rows, ks):
    fig = _figure(7, 4.5)
    ax = fig.add_subplot()
    for mode in sorted({m for m, _ in rows}):
        mode_rows = [r for r in rows if r[0] == mode]
        per_d = np.array([[cells[r, k][0] if cells[r, k][1] else np.nan for k in ks] for r in mode_rows])
        mean = nanmean(per_d, axis=0)
        name = MODES.get(mode, f"kl_mode={mode}")
        if mode == 0:
            ax.plot(ks, mean, "o-", color="k", label=name)
            continue
        color = _colors(3)[mode % 3]
        ds = ", ".join(f"{r[1]:g}" for r in mode_rows)
        ax.plot(ks, mean, "o" + _MODE_STYLE.get(mode, "-"), color=color,
                label=f"{name}: mean over d ∈ {{{ds}}}")
        if len(mode_rows) > 1:
            lo = np.nanmin(np.where(np.isfinite(per_d), per_d, np.inf), axis=0)
            hi = np.nanmax(np.where(np.isfinite(per_d), per_d, -np.inf), axis=0)
            band = np.isfinite(lo) & np.isfinite(hi)
            ax.fill_between(ks, np.where(band, lo, mean), np.where(band, hi, mean), where=band,
                            color=color, alpha=0.2, linewidth=0, label=f"{name}: min–max over d")
    ax.set_xscale("log")
    ax.set_xticks(ks, [str(k) for k in ks])
    ax.minorticks_off()
    ax.set_xlabel("K (policy epochs per iteration)")
    ax.set_ylabel("NER (mean over tasks and seeds)")
    ax.set_title("Fig. 1a: normalized episode reward (last 50 episodes) vs K")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=110)


def _fig_lines(path, metrics, name, lines, title, ylabel, fill=False, log=False):
    fig = _figure(8, 4.8)
    ax = fig.add_subplot()
    _plot_lines(ax, metrics, name, lines, fill)
    if log and lines:
        vals = np.concatenate([np.ravel(np.asarray(metrics[name], dtype=float)[ln[1]]) for ln in lines])
        if (vals[np.isfinite(vals)] > 0).all() and np.isfinite(vals).any():
            ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    fig.suptitle(title, fontsize="medium")
    if lines:
        fig.legend(loc="outside right center", fontsize="x-small")
    fig.savefig(path, dpi=110)


def _fig1d(path, metrics, lines, k_max, first_env):
    modes = sorted({ln[3] for ln in lines if ln[3] != 0}) or [1, 2]
    fig = _figure(5.5 * len(modes), 4.5)
    axes = fig.subplots(1, len(modes), sharey=True, squeeze=False)[0]
    steps_max = np.nanmax(np.asarray(metrics["env_steps"], dtype=float))
    for ax, mode in zip(axes, modes):
        mine = [ln for ln in lines if ln[3] == mode]
        _plot_lines(ax, metrics, "epochs_applied", mine)
        ax.axhline(k_max, color="gray", linewidth=0.8, linestyle="-.", label=f"K={k_max}")
        if steps_max > EPOCHS_CUTOFF:
            ax.axvline(EPOCHS_CUTOFF, color="gray", linewidth=0.8, linestyle=":",
                       label="Table 2 cut (500k steps)")
        name = MODES.get(mode, f"kl_mode={mode}")
        ax.set_title(f"{name}, K={k_max}" + ("" if mine else ": no runs"), fontsize="medium")
        ax.set_ylabel("policy epochs applied")
        if mine:
            ax.legend(fontsize="x-small")
    fig.suptitle(f"Fig. 1d: applied epochs per iteration on {first_env}, mean over seeds, one line per d",
                 fontsize="medium")
    fig.savefig(path, dpi=110)


def early_stop(folder: Path, runs: list[dict], metrics: dict[str, np.ndarray]) -> str:
    """Sun et al.'s Table 1 (NER), Table 2 (applied epochs) and Fig. 1 for the early_stop sweep.

    runs: R dicts with env, variant, seed, epochs (K), kl_mode (0 PPO, 1 KLE-Stop,
    2 KLE-Rollback), kl_target; metrics: name -> float [R, I] with env_steps, episode_return,
    episodes, epochs_applied, batch_kl and report.LOSS_METRICS. A run's NER is
    (r − min_E)/(max_E − min_E), r its last-50-episodes return, min/max over the non-diverged
    runs of its task E; a cell is the mean over tasks of the mean over seeds. Writes
    table1_ner.csv, table2_epochs.csv, fig1a_ner_vs_k.png, fig1b_return.png, fig1c_kl.png,
    fig1d_epochs.png; returns their markdown. Any subset of K and d_target works.
    """
    folder = Path(folder)
    _require(metrics, ("epochs_applied", "batch_kl"))
    d = _prepare(runs, metrics)
    keys = [_es_key(r) for r in runs]
    ks = sorted({k for *_, k in keys})
    rows = sorted({(m, t) for m, t, _ in keys}, key=lambda r: (r[0], -1.0 if r[1] is None else r[1]))
    ner = _ner(d.final, d)
    t1, n1 = _es_table(ner, keys, rows, ks, d)
    tasks = f"{len(d.envs)} task{'s' * (len(d.envs) > 1)} ({', '.join(d.envs)})"
    lines = ["## Early stopping (Sun et al.): Tables 1–2 and Fig. 1", ""]
    lines += _es_markdown_and_csv(
        folder / "table1_ner.csv",
        f"### Table 1: normalized episode reward over the last {LAST_EPISODES} episodes, "
        f"averaged over seeds and {tasks}", t1, n1, rows, ks,
        f"NER = (r − r_min^E)/(r_max^E − r_min^E): r is a run's mean return over its last "
        f"{LAST_EPISODES} finished episodes (whole iterations, walking back until ≥ {LAST_EPISODES} "
        "are covered); min and max over every non-diverged run of task E. Each cell is the mean "
        "over tasks of the mean over seeds; (n=…) marks a cell with fewer runs than the others. "
        "File: `table1_ner.csv`.")

    steps = np.asarray(metrics["env_steps"], dtype=float)
    early = steps <= EPOCHS_CUTOFF
    early[:, 0] |= ~early.any(axis=1)
    per_run = nanmean(np.where(early, np.asarray(metrics["epochs_applied"], dtype=float), np.nan), axis=1)
    per_run = np.where(d.diverged, np.nan, per_run)
    es_rows = [r for r in rows if r[0] != 0]
    short = int((steps[:, -1] <= EPOCHS_CUTOFF).sum())
    if short == len(runs):
        cut_note = (f"Every run here is at most {EPOCHS_CUTOFF:,} env steps long "
                    f"({_fmt(np.nanmax(steps[:, -1]))}), so this averages over all iterations.")
    else:
        cut_note = (f"Iterations with env_steps ≤ {EPOCHS_CUTOFF:,}, as in the paper (learning-rate "
                    "annealing shrinks the KL late in training and inflates the count)"
                    + (f"; {short} of {len(runs)} runs are that short, so all their iterations count."
                       if short else "."))
    if es_rows:
        t2, n2 = _es_table(per_run, keys, es_rows, ks, d)
        lines += _es_markdown_and_csv(
            folder / "table2_epochs.csv",
            f"### Table 2: policy epochs actually applied per iteration (≤ K), averaged over seeds "
            f"and {tasks}", t2, n2, es_rows, ks,
            f"{cut_note} Per run: the mean of `epochs_applied` over those iterations; then as in "
            "Table 1. File: `table2_epochs.csv`.")
    else:
        lines += ["### Table 2", "", "No KLE-Stop or KLE-Rollback runs: no table.", ""]

    _fig1a(folder / "fig1a_ner_vs_k.png", t1, rows, ks)
    first_env = next((e for e in d.envs if (~d.diverged & (d.env == e)).any()), d.envs[0])
    k_max = max((k for m, _, k in keys if m != 0), default=max(ks))
    curves = _es_lines(keys, d, first_env, k_max)
    _fig_lines(folder / "fig1b_return.png", metrics, "episode_return", curves,
               f"Fig. 1b: episode return on {first_env}, mean over seeds\n"
               f"(PPO at each K; early stopping at K={k_max})", "episode return", fill=True)
    _fig_lines(folder / "fig1c_kl.png", metrics, "batch_kl", curves,
               f"Fig. 1c: KL(old ‖ new) of each iteration's update on {first_env}, mean over seeds\n"
               f"(PPO at each K; early stopping at K={k_max})", "batch_kl", log=True)
    _fig1d(folder / "fig1d_epochs.png", metrics, curves, k_max, first_env)
    lines += ["Figures: `fig1a_ner_vs_k.png` (NER vs K; early-stopping lines are the mean over "
              "d_target, the shaded band is the min–max over d_target of the Table 1 cells), "
              f"`fig1b_return.png`, `fig1c_kl.png` (`batch_kl`, log scale when positive) and "
              f"`fig1d_epochs.png` (`epochs_applied`) on {first_env}, the first task with a "
              "non-diverged run, for PPO at "
              f"each K and KLE-Stop/KLE-Rollback at K={k_max}; diverged runs excluded.", ""]
    return "\n".join(lines + _diverged_lines(runs, d))


# ---------------------------------------------------------------------------------------------
# kl_penalty: the PPO paper's Table 1 normalized score


def kl_penalty(folder: Path, runs: list[dict], metrics: dict[str, np.ndarray]) -> str:
    """The PPO paper's normalized score per variant: 0 = random policy, 1 = best variant.

    Per task E: random_E is the mean over the non-diverged runs of E of the first finite
    logged episode_return (the earliest episodes, played by the initial policy); best_E is the
    highest variant mean (over non-diverged seeds) of the last-50-episodes return r. A run
    scores (r − random_E)/(best_E − random_E); a variant's score on E is its seeds' mean, and
    its overall score the mean over tasks. Writes table_normalized_score.csv and
    fig_normalized_score.png; returns the markdown.
    """
    folder = Path(folder)
    d = _prepare(runs, metrics)
    variants = list(dict.fromkeys(d.label.tolist()))
    ret = np.asarray(metrics["episode_return"], dtype=float)
    finite = np.isfinite(ret)
    first_iter = np.where(finite.any(axis=1) & ~d.diverged, finite.argmax(axis=1), -1)
    at_first = (np.arange(len(runs)), np.maximum(first_iter, 0))
    first = np.where(first_iter >= 0, ret[at_first], np.nan)
    first_steps = np.asarray(metrics["env_steps"], dtype=float)[at_first]

    score = np.full(len(runs), np.nan)
    per_task = {}  # (variant, env) -> mean score over seeds
    notes = []
    for e in d.envs:
        here = d.env == e
        random_e = float(nanmean(first[here]))
        means = {v: float(nanmean(d.final[here & (d.label == v)])) for v in variants}
        ranked = [v for v in variants if np.isfinite(means[v])]
        best = max(ranked, key=means.get) if ranked else None
        best_e = means[best] if best else np.nan
        if best and best_e > random_e:
            score[here] = (d.final[here] - random_e) / (best_e - random_e)
        for v in variants:
            per_task[v, e] = float(nanmean(score[here & (d.label == v)]))
        used = first_iter[here & (first_iter >= 0)]
        if used.size:
            span = (f"iteration {used.min()}" if used.min() == used.max()
                    else f"iterations {used.min()}–{used.max()}")
            at = f"{span}, at most {_fmt(np.nanmax(first_steps[here & (first_iter >= 0)]))} env steps"
        else:
            at = "none finished"
        warn = "" if best and best_e > random_e else " — no better than random: no scores"
        notes.append(f"- {e}: random-policy score {_fmt(random_e)} (first finished episodes, "
                     f"{at}); best: {best or '—'}, {_fmt(best_e)}{warn}")

    overall = {v: float(nanmean([per_task[v, e] for e in d.envs])) for v in variants}
    counts = {v: int(((d.label == v) & np.isfinite(score)).sum()) for v in variants}
    n_full = max(counts.values(), default=0)
    task_cols = d.envs if len(d.envs) > 1 else []

    def ref(v):
        if v not in PPO_TABLE1:
            return ""
        return "not quoted" if PPO_TABLE1[v] is None else _fmt(PPO_TABLE1[v])

    body = [[v, _cell_text(overall[v], counts[v], n_full), *(_fmt(per_task[v, e]) for e in task_cols),
             ref(v)] for v in variants]
    _write_csv(folder / "table_normalized_score.csv",
               ["variant", "mean_normalized_score", *(f"score_{e}" for e in d.envs),
                *(f"final_return_{e}" for e in d.envs), "n_runs", "ppo_paper_table1"],
               [[v, _num(overall[v]), *(_num(per_task[v, e]) for e in d.envs),
                 *(_num((nanmean(d.final[(d.env == e) & (d.label == v)]))) for e in d.envs),
                 str(counts[v]), _num(PPO_TABLE1.get(v))] for v in variants])
    _fig_normalized(folder / "fig_normalized_score.png", variants, overall, score, d)

    tasks = ", ".join(d.envs)
    lines = ["## PPO paper Table 1: normalized score", "",
             *_md_table(["variant", f"normalized score (mean over {tasks})",
                         *(f"{e}" for e in task_cols), "PPO paper Table 1"], body), "",
             f"Score = (r − random)/(best − random) per task: r is a run's mean return over its "
             f"last {LAST_EPISODES} finished episodes; best is the highest variant mean of r on that "
             "task (it scores 1); random is the mean return of the first logged iteration with "
             "finished episodes, averaged over all non-diverged runs of the task. There is no "
             "random-policy run: the initial policy stands in for one, since its output head is "
             "near zero (the mean action with log-std 0; near-uniform logits for discrete "
             "actions); where episodes outlast a rollout, those first finished episodes also hold "
             "steps of an updated policy. Each variant's score is the mean over seeds, then over "
             "tasks; (n=…) marks fewer runs than the others.", "",
             *notes, "",
             "The PPO paper column: Schulman et al. (2017) Table 1 as quoted in the project's "
             "anchors (`shared/anchors/README.md`); 'not quoted' where the anchors give no figure, "
             "blank where the paper has no such variant. The paper averaged the last 100 episodes "
             "of 7 MuJoCo tasks × 3 seeds at 1M steps.", "",
             "Files: `table_normalized_score.csv`, `fig_normalized_score.png`.", ""]
    return "\n".join(lines + _diverged_lines(runs, d))


def _fig_normalized(path, variants, overall, score, d: _Runs):
    n = len(variants)
    fig = _figure(8, max(3.5, 0.42 * n + 1.5))
    ax = fig.add_subplot()
    y = np.arange(n)[::-1]
    ax.barh(y, [overall[v] if np.isfinite(overall[v]) else 0.0 for v in variants], color="tab:blue",
            alpha=0.6, label="ours: mean over tasks")
    colors = _colors(len(d.envs))
    for e, color in zip(d.envs, colors):
        here = (d.env == e) & np.isfinite(score)
        rows = [(yi, score[here & (d.label == v)]) for yi, v in zip(y, variants)]
        xs = np.concatenate([pts for _, pts in rows])
        ys = np.concatenate([np.full(pts.size, yi) for yi, pts in rows])
        ax.plot(xs, ys, "o", color=color, markersize=3.5, label=f"one run ({e})")
    refs = [(yi, PPO_TABLE1[v]) for yi, v in zip(y, variants) if PPO_TABLE1.get(v) is not None]
    if refs:
        ax.plot([r for _, r in refs], [yi for yi, _ in refs], "D", color="k", markersize=5,
                label="PPO paper Table 1")
    ax.axvline(0, color="gray", linewidth=0.8)
    ax.axvline(1, color="gray", linewidth=0.8, linestyle="--")
    ax.set_yticks(y, variants, fontsize="small")
    ax.set_xlabel("normalized score (0 = initial policy, 1 = best variant)")
    ax.set_title(f"Normalized score, last {LAST_EPISODES} episodes; diverged runs excluded",
                 fontsize="medium")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize="x-small", loc="best")
    fig.savefig(path, dpi=110)


# ---------------------------------------------------------------------------------------------
# code_level: the ten code-level optimizations


def _reference(label: str) -> str | None:
    if label.startswith("all but "):
        return "all on"
    if label.startswith("only "):
        return "none"
    return None


def _welch(a, b) -> tuple[float, float, float]:
    """(mean(a) − mean(b), 95% Welch interval low, high); NaN interval when a side has n < 2."""
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size == 0 or b.size == 0:
        return np.nan, np.nan, np.nan
    diff = float(a.mean() - b.mean())
    if a.size < 2 or b.size < 2:
        return diff, np.nan, np.nan
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = np.sqrt(va + vb)
    if se == 0:
        return diff, diff, diff
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = float(t_critical(int(np.floor(df)))) * se
    return diff, diff - half, diff + half


def _interval(mean, low, high) -> str:
    if not np.isfinite(mean):
        return "—"
    return _fmt(mean) + (f" [{_fmt(low)}, {_fmt(high)}]" if np.isfinite(low) else "")


def code_level(folder: Path, runs: list[dict], metrics: dict[str, np.ndarray]) -> str:
    """Final return per variant and task, and its change from the matching reference.

    A run's final return is its last-50-episodes return; per variant and task: mean and 95%
    Student-t interval over non-diverged seeds. "all but X" is compared with "all on", "only
    X" with "none": the difference of means with a 95% Welch interval. Writes
    table_code_level.csv and fig_code_level.png; returns the markdown.
    """
    folder = Path(folder)
    d = _prepare(runs, metrics)
    variants = list(dict.fromkeys(d.label.tolist()))
    stats, diffs = {}, {}
    for e in d.envs:
        for v in variants:
            vals = d.final[(d.env == e) & (d.label == v)]
            stats[v, e] = final_stats(vals)
            ref = _reference(v)
            diffs[v, e] = (_welch(vals, d.final[(d.env == e) & (d.label == ref)])
                           if ref in variants else (np.nan, np.nan, np.nan))

    csv_rows, lines = [], ["## Code-level optimizations: final return and change from the reference", ""]
    for e in d.envs:
        body = []
        for v in variants:
            mean, low, high, n = stats[v, e]
            ref = _reference(v) if _reference(v) in variants else None
            diff = diffs[v, e]
            body.append([v, str(n), _interval(mean, low, high),
                         f"{_interval(*diff)} vs {ref}" if ref else ""])
            csv_rows.append([e, v, ref or "", str(n), *map(_num, (mean, low, high, *diff))])
        lines += [f"### {e}", "", *_md_table(["variant", "n seeds", "final return [95% CI]",
                                             "difference [95% Welch CI]"], body), ""]
    lines += [f"Final return: a run's mean over its last {LAST_EPISODES} finished episodes; mean "
              "and 95% Student-t interval over seeds. Difference: mean of the variant minus mean "
              "of its reference (\"all but X\" − \"all on\", \"only X\" − \"none\") with a 95% "
              "Welch interval. Files: `table_code_level.csv`, `fig_code_level.png`.", ""]
    _write_csv(folder / "table_code_level.csv",
               ["env", "variant", "reference", "n", "final_return", "ci_low", "ci_high", "difference",
                "difference_low", "difference_high"], csv_rows)
    _fig_code_level(folder / "fig_code_level.png", variants, stats, d)
    return "\n".join(lines + _diverged_lines(runs, d))


def _fig_code_level(path, variants, stats, d: _Runs):
    n = len(variants)
    fig = _figure(4.5 + 3.5 * len(d.envs), max(3.5, 0.3 * n + 1.5))
    axes = fig.subplots(1, len(d.envs), sharey=True, squeeze=False)[0]
    y = np.arange(n)[::-1]
    palette = _colors(3)
    color = [palette[0] if v == "all on" or v.startswith("all but ")
             else palette[1] if v == "none" or v.startswith("only ") else palette[2] for v in variants]
    for ax, e in zip(axes, d.envs):
        mean = np.array([stats[v, e][0] for v in variants])
        low = np.array([stats[v, e][1] for v in variants])
        high = np.array([stats[v, e][2] for v in variants])
        shown = np.isfinite(mean)
        err = np.where(np.isfinite(low), [mean - low, high - mean], 0.0)
        ax.barh(y[shown], mean[shown], xerr=err[:, shown], color=[c for c, ok in zip(color, shown) if ok],
                alpha=0.75, error_kw={"linewidth": 0.8, "capsize": 2})
        for ref, style in (("all on", "--"), ("none", ":")):
            if ref in variants and np.isfinite(stats[ref, e][0]):
                ax.axvline(stats[ref, e][0], color="k", linewidth=0.8, linestyle=style, label=ref)
                ax.legend(fontsize="x-small")
        ax.set_title(e, fontsize="medium")
        ax.set_xlabel(f"final return (last {LAST_EPISODES} episodes)")
        ax.grid(alpha=0.3, axis="x")
    axes[0].set_yticks(y, variants, fontsize="small")
    fig.suptitle("Code-level optimizations: mean and 95% t-interval over seeds, diverged runs excluded",
                 fontsize="medium")
    fig.savefig(path, dpi=110)


# ---------------------------------------------------------------------------------------------
# classic: PPO at CleanRL's settings against CleanRL's published returns

# CleanRL ppo_continuous_action, Gymnasium v4 MuJoCo tasks, 1M steps, 3 seeds, mean ± std of the
# final episodic return, as quoted in the project's anchors (shared/anchors/README.md).
CLEANRL_1M: dict[str, tuple[float, float]] = {
    "halfcheetah": (1443.0, 46.0), "walker2d": (2288.0, 572.0), "hopper": (2383.0, 272.0),
    "inverted_pendulum": (963.0, 22.0), "humanoid": (716.0, 49.0), "pusher": (-40.0, 7.0),
}


def classic(folder: Path, runs: list[dict], metrics: dict[str, np.ndarray]) -> str:
    """Final return per task beside CleanRL's published 1M-step figure, and its curve.

    A run's final return is its mean over its last 50 finished episodes; per task: mean with a
    95% Student-t interval, and mean ± std over non-diverged seeds (CleanRL's form). Writes
    table_classic.csv and fig_classic.png (mean return over seeds with a min–max band, CleanRL's
    mean ± std as a point with an error bar at 1M steps); returns the markdown.
    """
    folder = Path(folder)
    d = _prepare(runs, metrics)
    steps = np.asarray(metrics["env_steps"], dtype=float)
    body, csv_rows = [], []
    for e in d.envs:
        vals = d.final[d.env == e]
        mean, low, high, n = final_stats(vals)
        ok = vals[np.isfinite(vals)]
        std = float(ok.std(ddof=1)) if ok.size > 1 else np.nan
        reached = float(np.nanmax(steps[d.env == e]))
        ref = CLEANRL_1M.get(e)
        body.append([e, str(n), _fmt(reached), _interval(mean, low, high),
                     f"{_fmt(mean)} ± {_fmt(std)}" if np.isfinite(std) else _fmt(mean),
                     f"{_fmt(ref[0])} ± {_fmt(ref[1])}" if ref else "—"])
        csv_rows.append([e, str(n), _num(reached), *map(_num, (mean, low, high, std)),
                         *(map(_num, ref) if ref else ("", ""))])
    _write_csv(folder / "table_classic.csv", ["env", "n", "env_steps", "final_return", "ci_low",
                                              "ci_high", "std", "cleanrl_1m_mean", "cleanrl_1m_std"],
               csv_rows)
    _fig_classic(folder / "fig_classic.png", metrics, d)
    lines = ["## PPO at CleanRL's settings, beside CleanRL's published returns", "",
             *_md_table(["task", "n seeds", "env steps per run", "final return [95% CI]",
                         "mean ± std", "CleanRL, 1M steps (mean ± std, 3 seeds)"], body), "",
             f"Final return: a run's mean over its last {LAST_EPISODES} finished training episodes "
             "(stochastic policy). CleanRL's figures are for Gymnasium's v4 tasks and 1 env × "
             "2048 steps per batch, as quoted in the project's anchors (`shared/anchors/README.md`); "
             "these runs' tasks (the v5 versions in `envs/`) and batch shape are in config.json. "
             "Files: `table_classic.csv`, `fig_classic.png`.", ""]
    return "\n".join(lines + _diverged_lines(runs, d))


def _fig_classic(path, metrics, d: _Runs):
    fig = _figure(4.5 * len(d.envs) + 1, 3.8)
    axes = fig.subplots(1, len(d.envs), squeeze=False)[0]
    ret = forward_fill(metrics["episode_return"])
    for ax, e in zip(axes, d.envs):
        index = np.flatnonzero((d.env == e) & ~d.diverged)
        x, y = _curve({"env_steps": metrics["env_steps"], "episode_return": ret}, "episode_return", index)
        ax.plot(x, y, color="C0", label=f"ppo_jax, mean of {index.size} seeds")
        if index.size > 1:
            r = ret[index]
            ok = np.isfinite(r)
            lo = np.where(ok.any(axis=0), np.where(ok, r, np.inf).min(axis=0), np.nan)
            hi = np.where(ok.any(axis=0), np.where(ok, r, -np.inf).max(axis=0), np.nan)
            ax.fill_between(x, lo, hi, color="C0", alpha=0.2, linewidth=0, label="min–max over seeds")
        if e in CLEANRL_1M:
            m, s = CLEANRL_1M[e]
            ax.errorbar([1e6], [m], yerr=[s], fmt="s", color="k", capsize=4, label="CleanRL, 1M (± std)")
        ax.set_title(e)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("episode return (training)")
    axes[0].legend(fontsize="x-small")
    fig.savefig(path, dpi=110)
