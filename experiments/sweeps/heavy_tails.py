"""heavy_tails: Garg et al. (ICML 2021; docs/papers.md), "On Proximal Policy Optimization's
Heavy-tailed Gradients": PPO, PPO-NOCLIP, ROBUST-PPO-NOCLIP (GMOM), PPO with advantage clipping
and A2C at its Table 1 settings, with the heavy-tail diagnostics on; its Figs. 2, 3, 5, 8, 11, 12, 18.

The variants differ in traced hyperparameters, in three programs of the same batch, so that their
iterations match: ROBUST-PPO-NOCLIP's has the per-sample gradients that GMOM needs at every step
(`Config.robust_grads`), which no other variant pays for; A2C's takes one minibatch; the rest share
one. docs/heavy_tails.md has the rest.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments.files import write_csv
from experiments.plots import colors, figure
from experiments.stats import forward_fill, mean_ci, nanmean
from experiments.sweeps.base import Preset, Sweep, Variant
from experiments.sweeps.common import QUICK_CONFIG
from experiments.tables import LAST_EPISODES, diverged_lines, fmt, interval, md_table, num, prepare, require

PAPER_LRS = (2.5e-5, 5e-5, 7.5e-5, 8e-5, 9e-5, 1e-4, 3e-4, 4e-4)  # Table 1's sweep
PAPER_VF_COEFS = (0.1, 0.5, 1.0, 2.0, 10.0)
ADV_CLIPS = (1.0, 2.0, 3.0, 5.0)  # in standard deviations of the normalized advantages
ADV_CLIP = 3.0  # the default: for Gaussian advantages 0.27% are clipped, so it cuts outliers only

PPO, NOCLIP, ROBUST, A2C = "PPO", "PPO-NOCLIP", "ROBUST-PPO-NOCLIP", "A2C"

# Table 1, and the clipping switches that tell the variants apart.
SHARED = {"gamma": 0.99, "gae_lambda": 0.95, "ent_coef": 0.0, "anneal_lr": 0}
PPO_HP = {"lr": 3e-4, "lr_critic": 3e-4, "vf_coef": 2.0, "clip_surrogate": 1, "clip_eps": 0.2, "clip_value": 1,
          "clip_grad": 1, "max_grad_norm": 0.5, "gmom": 0, "adv_clip": None}
NOCLIP_HP = {"lr": 8e-5, "lr_critic": 8e-5, "vf_coef": 2.0, "clip_surrogate": 0, "clip_value": 0, "clip_grad": 0,
             "gmom": 0, "adv_clip": None}
ROBUST_HP = NOCLIP_HP | {"gmom": 1}
ROBUST_CONFIG = {"robust_grads": True}  # per-sample gradients at every step: its own program
# A2C: Eq. 6, one on-policy step per batch; with one epoch every ratio is 1, so the surrogate is A·log π's.
A2C_HP = PPO_HP | {"clip_surrogate": 0, "clip_value": 0, "epochs": 1}
A2C_CONFIG = {"num_minibatches": 1}


def adv_clip_label(c: float) -> str:
    return f"PPO-ADV-CLIP (|Â| ≤ {c:g})"


def _lr_vf(family: str, hp: dict, lr: float, vf: float) -> Variant:
    base = hp["lr"] == lr and hp["vf_coef"] == vf
    return Variant(family if base else f"{family} lr={lr:g} c={vf:g}", hp | {"lr": lr, "lr_critic": lr, "vf_coef": vf},
                   ROBUST_CONFIG if family == ROBUST else {})


def variants(grid: bool) -> list[Variant]:
    """The paper's four algorithms and A2C; grid: Table 1's lr × value-coefficient sweep of the three
    PPO variants, and advantage clipping at each of ADV_CLIPS."""
    clips = ADV_CLIPS if grid else (ADV_CLIP,)
    out = [Variant(PPO, PPO_HP), Variant(NOCLIP, NOCLIP_HP), Variant(ROBUST, ROBUST_HP, ROBUST_CONFIG)]
    if grid:
        out = [_lr_vf(f, hp, lr, vf) for f, hp in ((PPO, PPO_HP), (NOCLIP, NOCLIP_HP), (ROBUST, ROBUST_HP))
               for lr in PAPER_LRS for vf in PAPER_VF_COEFS]
    out += [Variant(adv_clip_label(c), PPO_HP | {"adv_clip": c}) for c in clips]
    return out + [Variant(A2C, A2C_HP, A2C_CONFIG)]


STAGES = ("initialization", "50% of max return", "75% of max return")
STAGE_FRACTIONS = (0.5, 0.75)
ON_POLICY = (A2C, PPO)  # Figs. 2, 8, 11, 12
OFF_POLICY = (NOCLIP, PPO)  # Fig. 3 (the paper's is PPO-NOCLIP)
STATS = {"kurtosis": ("kurtosis^(1/4)", lambda x: np.sign(x) * np.abs(x) ** 0.25),
         "alpha": ("α-index", lambda x: x), "gaussian": ("fraction of directions Gaussian (AD, 5%)", lambda x: x)}


def logged(metrics) -> np.ndarray:
    """bool [R, I]: the iterations where the diagnostics ran (every tail_every-th)."""
    return np.isfinite(np.asarray(metrics["tail_actor_kurtosis"], dtype=float))


def iterations(metrics) -> np.ndarray:
    """float [R, I]: each logged iteration's index, 0 first, from env_steps."""
    steps = np.asarray(metrics["env_steps"], dtype=float)
    return np.round(steps / steps[:, :1]) - 1


def stage_columns(returns, logged, fractions=STAGE_FRACTIONS) -> np.ndarray:
    """int [R, 1 + len(fractions)]: per run the first logged column (initialization), then for each
    q the first logged column whose return reaches init + q·(max − init); −1 where there is none.

    returns float [R, I] (NaN where no episode finished: carried forward), logged bool [R, I].
    init is a run's first finite return, max its largest.
    """
    r = forward_fill(returns)
    logged = np.asarray(logged, bool)
    out = np.full((r.shape[0], 1 + len(fractions)), -1)
    for i, (row, ok) in enumerate(zip(r, logged)):
        if ok.any():
            out[i, 0] = int(np.argmax(ok))
        finite = np.isfinite(row)
        if not finite.any():
            continue
        start, top = row[finite][0], np.nanmax(row)
        for j, q in enumerate(fractions):
            hit = ok & finite & (np.where(finite, row, -np.inf) >= start + q * (top - start))
            out[i, 1 + j] = int(np.argmax(hit)) if hit.any() else -1
    return out


def epoch_profile(metrics, name: str, columns) -> np.ndarray:
    """float [R, K]: `tail_<name>` at epoch 0 and `tail_<name>_e<k>` at epochs k ≥ 1 of each run's
    iteration columns [R] (−1: NaN)."""
    keys = [f"tail_{name}"] + sorted((k for k in metrics if k.startswith(f"tail_{name}_e")),
                                     key=lambda k: int(k.rsplit("_e", 1)[1]))
    values = np.stack([np.asarray(metrics[k], dtype=float) for k in keys], axis=-1)  # [R, I, K]
    rows = np.arange(values.shape[0])
    picked = values[rows, np.maximum(columns, 0)]
    return np.where((np.asarray(columns) >= 0)[:, None], picked, np.nan)


def gap_closed(ppo, noclip, robust, resamples: int = 10_000, seed: int = 0) -> tuple[float, float, float]:
    """(ROBUST − NOCLIP)/(PPO − NOCLIP) of the seeds' means, and a 95% percentile bootstrap interval
    resampling each variant's seeds apart; each float [n_seeds], non-finite ignored. NaN if empty."""
    groups = [np.asarray(x, dtype=float)[np.isfinite(x)] for x in (ppo, noclip, robust)]
    if any(g.size == 0 for g in groups):
        return np.nan, np.nan, np.nan

    def ratio(p, n, r):
        with np.errstate(invalid="ignore", divide="ignore"):
            return (r - n) / (p - n)

    point = float(ratio(*(g.mean() for g in groups)))
    rng = np.random.default_rng(seed)
    means = [g[rng.integers(0, g.size, (resamples, g.size))].mean(axis=1) for g in groups]
    boot = ratio(*means)
    boot = boot[np.isfinite(boot)]
    if min(g.size for g in groups) < 2 or boot.size == 0:
        return point, np.nan, np.nan
    low, high = np.percentile(boot, [2.5, 97.5])
    return point, float(low), float(high)


def _members(d, label) -> np.ndarray:
    return (d.label == label) & ~d.diverged


def _band(ax, x, values, label, color, style="-"):
    mean, low, high, n = mean_ci(values, axis=0)
    keep = np.isfinite(mean)
    if not keep.any():
        return
    ax.plot(x[keep], mean[keep], style, color=color, label=f"{label} (n={int(n.max())})", marker=".")
    band = keep & np.isfinite(low)
    ax.fill_between(x, np.where(band, low, mean), np.where(band, high, mean), where=band, color=color,
                    alpha=0.2, linewidth=0)


def _grid(n_rows, n_cols):
    fig = figure(4.2 * n_cols, 3.2 * n_rows + 0.6)
    return fig, np.asarray(fig.subplots(n_rows, n_cols, squeeze=False))


def _fig_on_policy(path, d, metrics, panels, labels, title):
    """Rows: tasks; columns: panels [(title, metric, transform)]; one band per label against iterations."""
    fig, axes = _grid(len(d.envs), len(panels))
    it = iterations(metrics)
    palette = dict(zip(labels, colors(len(labels))))
    for row, e in zip(axes, d.envs):
        for ax, (name, key, f) in zip(row, panels):
            for v in labels:
                m = _members(d, v) & (d.env == e)
                if m.any() and key in metrics:
                    cols = logged(metrics)[m].any(axis=0)
                    vals = f(np.asarray(metrics[key], dtype=float)[m][:, cols])
                    _band(ax, nanmean(it[m][:, cols], axis=0), vals, v, palette[v])
            ax.set_title(f"{e}: {name}", fontsize="small")
            ax.set_xlabel("iteration")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    fig.suptitle(title + " — mean and 95% t-interval over seeds", fontsize="medium")
    fig.savefig(path, dpi=110)


def _fig_off_policy(path, d, metrics, stages):
    """Rows: task × variant; columns: actor, critic, ratios; one band per stage against the epoch."""
    tr = STATS["kurtosis"][1]
    rows = [(e, v) for e in d.envs for v in OFF_POLICY if _members(d, v).any()]
    names = ("actor_kurtosis", "critic_kurtosis", "ratio_kurtosis")
    fig, axes = _grid(max(len(rows), 1), len(names))
    palette = colors(len(STAGES))
    for row, (e, v) in zip(axes, rows):
        m = _members(d, v) & (d.env == e)
        for ax, name in zip(row, names):
            for j, (stage, color) in enumerate(zip(STAGES, palette)):
                prof = tr(epoch_profile(metrics, name, stages[:, j])[m])
                _band(ax, np.arange(prof.shape[1]), prof, stage, color)
            ax.set_xticks(range(prof.shape[1]))
            ax.set_title(f"{e}, {v}: {name.split('_')[0]}", fontsize="small")
            ax.set_xlabel("epoch (0: on-policy)")
            ax.set_ylabel("kurtosis^(1/4)")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    fig.suptitle("Off-policy kurtosis at the start of each epoch, at three stages of training (Fig. 3)",
                 fontsize="medium")
    fig.savefig(path, dpi=110)


def _fig_returns(path, d, metrics, labels, title):
    fig, axes = _grid(1, len(d.envs))
    steps = np.asarray(metrics["env_steps"], dtype=float)
    ret = forward_fill(metrics["episode_return"])
    palette = dict(zip(labels, colors(len(labels))))
    for ax, e in zip(axes[0], d.envs):
        for v in labels:
            m = _members(d, v) & (d.env == e)
            if m.any():
                _band(ax, nanmean(steps[m], axis=0), ret[m], v, palette[v])
        ax.set_title(e, fontsize="small")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("episode return")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="x-small")
    fig.suptitle(title + " — mean and 95% t-interval over seeds", fontsize="medium")
    fig.savefig(path, dpi=110)


def _paired_change(a, b) -> str:
    """"b − a" per run as mean [95% t-interval], over the runs where both are finite."""
    diff = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    mean, low, high, n = mean_ci(diff)
    return f"{interval(float(mean), float(low), float(high))} (n={int(n)})"


def report(folder: Path, runs: list[dict], metrics: dict[str, np.ndarray]) -> str:
    """The paper's figures (bands over seeds), its final-return table with the gap closed by
    ROBUST-PPO-NOCLIP, and the trends as paired changes; writes fig_*.png and table_*.csv into
    folder and returns the markdown."""
    folder = Path(folder)
    require(metrics, ("tail_actor_kurtosis", "tail_critic_kurtosis", "tail_ratio_kurtosis"))
    d = prepare(runs, metrics)
    labels = list(dict.fromkeys(d.label.tolist()))
    on = [v for v in ON_POLICY if v in labels]
    ok = logged(metrics)
    stages = stage_columns(metrics["episode_return"], ok)
    last_epoch = max((int(k.rsplit("_e", 1)[1]) for k in metrics if k.startswith("tail_ratio_kurtosis_e")),
                     default=0)
    figs = {}
    for stat, (name, f) in STATS.items():
        fname = {"kurtosis": "fig2_on_policy_kurtosis.png", "alpha": "fig11_on_policy_alpha.png",
                 "gaussian": "fig12_on_policy_gaussian.png"}[stat]
        _fig_on_policy(folder / fname, d, metrics,
                       [(f"actor {name}", f"tail_actor_{stat}", f), (f"critic {name}", f"tail_critic_{stat}", f)],
                       on, f"On-policy gradient {name} (epoch 0, first minibatch)")
        figs[fname] = f"on-policy actor and critic gradient {name} against iterations, {' and '.join(on)}"
    tr = STATS["kurtosis"][1]
    _fig_on_policy(folder / "fig8_advantage_kurtosis.png", d, metrics,
                   [("advantages > 0", "tail_adv_pos_kurtosis", tr), ("advantages < 0", "tail_adv_neg_kurtosis", tr),
                    ("rewards", "tail_reward_kurtosis", tr), ("values", "tail_value_kurtosis", tr),
                    (f"ratios, epoch {last_epoch}", f"tail_ratio_kurtosis_e{last_epoch}", tr)],
                   [v for v in (PPO, NOCLIP, A2C) if v in labels],
                   "Kurtosis^(1/4) of the batch's advantages by sign, rewards, values; of the ratios (Fig. 8)")
    figs["fig8_advantage_kurtosis.png"] = "kurtosis^(1/4) of advantages by sign, rewards, values and ratios"
    _fig_off_policy(folder / "fig3_off_policy_kurtosis.png", d, metrics, stages)
    figs["fig3_off_policy_kurtosis.png"] = "off-policy kurtosis^(1/4) against the epoch at three stages"
    _fig_returns(folder / "fig5_returns.png", d, metrics, [v for v in (PPO, NOCLIP, ROBUST) if v in labels],
                 "Episode return of PPO, PPO-NOCLIP and ROBUST-PPO-NOCLIP (Fig. 5)")
    figs["fig5_returns.png"] = "episode return of PPO, PPO-NOCLIP, ROBUST-PPO-NOCLIP"
    clip_labels = [v for v in labels if v.startswith("PPO-ADV-CLIP")]
    _fig_returns(folder / "fig18_adv_clip_returns.png", d, metrics, [PPO, *clip_labels] if PPO in labels else clip_labels,
                 "Episode return with advantage clipping (Fig. 18)")
    figs["fig18_adv_clip_returns.png"] = "episode return of PPO and PPO with advantage clipping"

    it = iterations(metrics)
    write_csv(folder / "table_stages.csv", ["run", "env", "variant", "seed", *(f"iteration_{s.split()[0]}" for s in STAGES)],
              [[str(r["run"]), d.env[i], d.label[i], str(r["seed"]),
                *(str(int(it[i, c])) if c >= 0 else "" for c in stages[i])] for i, r in enumerate(runs)])

    lines = ["## Final returns and the gap closed", ""]
    rows, csv_rows = [], []
    for v in labels:
        cells = []
        for e in d.envs:
            mean, low, high, n = mean_ci(d.final[(d.label == v) & (d.env == e)])
            cells.append(f"{interval(float(mean), float(low), float(high))} (n={int(n)})")
            csv_rows.append([v, e, num(mean), num(low), num(high), str(int(n))])
        rows.append([v, *cells])
    lines += md_table(["variant", *d.envs], rows)
    write_csv(folder / "table_final_returns.csv", ["variant", "env", "mean", "ci_low", "ci_high", "n"], csv_rows)
    gaps = []
    if {PPO, NOCLIP, ROBUST} <= set(labels):
        for e in d.envs:
            g = gap_closed(*(d.final[(d.label == v) & (d.env == e)] for v in (PPO, NOCLIP, ROBUST)))
            gaps.append([e, *g])
        lines += ["", *md_table(["task", "gap closed (ROBUST − NOCLIP)/(PPO − NOCLIP) [95% bootstrap]"],
                                [[e, interval(*g)] for e, *g in gaps])]
        write_csv(folder / "table_gap_closed.csv", ["env", "gap_closed", "ci_low", "ci_high"],
                  [[e, *(num(x) for x in g)] for e, *g in gaps])
    lines += ["", f"Final return: a run's mean over its last {LAST_EPISODES} episodes; intervals 95% Student-t over "
              "seeds. The gap closed is the ratio of the seeds' means; its interval is a percentile bootstrap "
              "(10,000 resamples of each variant's seeds apart); a gap near 0 in the denominator makes it wide.", ""]

    lines += ["## Trends (paired over runs: later − earlier, mean [95% t-interval])", ""]
    trend_rows = []
    for e in d.envs:
        for v in on:
            m = _members(d, v) & (d.env == e)
            for net in ("actor", "critic"):
                x = tr(np.asarray(metrics[f"tail_{net}_kurtosis"], dtype=float)[m])
                first = np.array([row[np.isfinite(row)][0] if np.isfinite(row).any() else np.nan for row in x])
                last = np.array([row[np.isfinite(row)][-1] if np.isfinite(row).any() else np.nan for row in x])
                trend_rows.append([e, v, f"on-policy {net} κ^(1/4): last logged − first logged iteration",
                                   _paired_change(first, last)])
        for v in OFF_POLICY:
            m = _members(d, v) & (d.env == e)
            if not m.any() or last_epoch == 0:
                continue
            for j, stage in enumerate(STAGES):
                for net in ("actor", "ratio"):
                    prof = tr(epoch_profile(metrics, f"{net}_kurtosis", stages[:, j])[m])
                    start = prof[:, 1] if net == "ratio" else prof[:, 0]
                    trend_rows.append([e, v, f"off-policy {net} κ^(1/4) at {stage}: epoch {last_epoch} − "
                                       f"epoch {1 if net == 'ratio' else 0}", _paired_change(start, prof[:, -1])])
    lines += md_table(["task", "variant", "change", "mean [95% CI] (n)"], trend_rows)
    lines += ["", "Stages per run (`table_stages.csv`): the first logged iteration (initialization), and the first "
              "logged iteration whose return reaches 50% and 75% of the way from the run's initial to its maximum "
              "return. Off-policy points are per epoch (the start of epochs 1…K−1, first minibatch), not per "
              "gradient step as in the paper; ratios are all 1 at epoch 0.", "",
              "## Figures", "", *(f"- `{k}`: {v}" for k, v in figs.items()), "",
              "Tables: `table_final_returns.csv`, `table_gap_closed.csv`, `table_stages.csv`.", ""]
    return "\n".join(lines + diverged_lines(runs, d))


SWEEP = Sweep(
    name="heavy_tails",
    description=("On PPO's heavy-tailed gradients: PPO, PPO-NOCLIP, ROBUST-PPO-NOCLIP (GMOM), advantage "
                 "clipping and A2C at Table 1's settings, tail diagnostics every 10 iterations; --grid: "
                 "Table 1's lr × vf_coef sweep and advantage-clip thresholds"),
    variants=variants,
    swept=("lr", "vf_coef", "clip_surrogate", "clip_value", "clip_grad", "gmom", "adv_clip", "epochs"),
    report=report,
    config={"tail_every": 10, "gmom_blocks": 8, "gmom_iterations": 100},
    presets={
        "quick": Preset(description=("Pendulum-v1, 3 seeds, 100k steps (16 envs × 128 steps, 8 minibatches): "
                                     "about 20 minutes on a 2-core CPU"),
                        envs=("pendulum",), seeds=3, steps=100_000, config=QUICK_CONFIG | {"num_minibatches": 8},
                        hparams=SHARED | {"gamma": 0.95}),
        "paper": Preset(description=("the paper's 8 MuJoCo tasks on MJX, 8 seeds, 1M steps, 2048-step batches "
                                     "(64 envs × 32 steps), 32 minibatches, 10 epochs"),
                        envs=("hopper", "walker2d", "halfcheetah", "ant", "humanoid", "swimmer",
                              "inverted_pendulum", "reacher"), seeds=8, steps=1_000_000,
                        config={"num_envs": 64, "num_steps": 32, "num_minibatches": 32, "num_epochs": 10},
                        hparams=SHARED | {"norm_obs": 1, "scale_reward": 1}),
        "tiny": Preset(description="Pendulum, 1 seed, 2 iterations: a smoke test", envs=("pendulum",),
                       seeds=1, steps=1024, config={"num_envs": 8, "num_steps": 64, "num_minibatches": 4,
                                                    "num_epochs": 3, "tail_every": 1, "tail_samples": 16,
                                                    "gmom_blocks": 4, "gmom_iterations": 10}),
    })
