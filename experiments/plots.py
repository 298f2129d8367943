"""The run folder's plots: one figure per metric of a sweep, mean and 95% t-interval over seeds."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from experiments.stats import forward_fill, mean_ci

PLOT_TITLES = {"episode_return": "Episode return", "policy_loss": "Policy loss",
               "mean_reward": "Mean reward per step", "approx_kl_k3": "Approximate KL (k3)"}
EVAL_TITLE = "Deterministic evaluation return"  # plot_eval_return.png, where the metrics have it
AXIS_LABELS = {"episode_return": "episode return", "policy_loss": "policy loss",
               "mean_reward": "mean reward per step", "approx_kl_k3": "approximate KL (k3)",
               "eval_return": "evaluation return"}


def steps_tick(x: float, _position=None) -> str:
    """A tick label of env steps: 200000 -> '200k', 1500000 -> '1.5M', 0 -> '0'."""
    for scale, unit in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(x) >= scale:
            return f"{x / scale:.4g}{unit}"
    return f"{x:.4g}"


def steps_axis(ax) -> None:
    """Label the x axis as environment steps, with ticks in short form (`steps_tick`)."""
    from matplotlib.ticker import FuncFormatter

    ax.set_xlabel("environment steps")
    ax.xaxis.set_major_formatter(FuncFormatter(steps_tick))


def plot_metric(ax, name, metrics, groups, diverged):
    """Mean and 95% interval of `name` per group; the evaluation only where it ran (dots)."""
    steps = np.asarray(metrics["env_steps"], dtype=float)
    values = forward_fill(metrics[name])
    evaluated = name == "eval_return"
    if evaluated:
        ran = np.isfinite(np.asarray(metrics[name], dtype=float)).any(axis=0)
        steps, values = steps[:, ran], values[:, ran]
    palette = colors(len(groups))
    for g, color in zip(groups, palette):
        keep = g.index[~diverged[g.index]]
        if keep.size == 0:
            continue
        x = np.nanmean(steps[keep], axis=0)
        mean, low, high, _ = mean_ci(values[keep], axis=0)
        ax.plot(x, mean, color=color, label=f"{g.label} (n={keep.size})", marker="." if evaluated else None)
        band = np.isfinite(low) & np.isfinite(high)
        ax.fill_between(x, np.where(band, low, mean), np.where(band, high, mean),
                        where=band, color=color, alpha=0.2 if len(groups) <= 6 else 0.1,
                        linewidth=0)
    ax.set_title(EVAL_TITLE if evaluated else PLOT_TITLES[name])
    steps_axis(ax)
    ax.set_ylabel(AXIS_LABELS[name])
    ax.grid(alpha=0.3)


def colors(n):
    import matplotlib

    if n > 20:
        return [matplotlib.colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i) for i in range(n)]


def figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def write_plots(folder: Path, title, metrics, groups, diverged):
    n = len(groups)
    font = "small" if n <= 10 else "x-small"
    heading = (title or "PPO sweep") + " — mean and 95% t-interval over seeds, diverged excluded"
    legend_cols = -(-n // 24)
    for name in [*PLOT_TITLES, *(["eval_return"] if "eval_return" in metrics else [])]:
        fig = figure(7 + 2.5 * legend_cols * (n > 6), max(4.5, 0.2 * min(n, 24) + 1))
        ax = fig.add_subplot()
        plot_metric(ax, name, metrics, groups, diverged)
        if n <= 6:
            ax.legend(fontsize=font)
        else:
            fig.legend(loc="outside right upper", fontsize=font, ncols=legend_cols)
        fig.suptitle(heading, fontsize="medium")
        fig.savefig(folder / f"plot_{name}.png", dpi=110)
    fig = figure(12, 8 + 0.2 * -(-n // 4))
    axes = fig.subplots(2, 2)
    for ax, name in zip(axes.flat, PLOT_TITLES):
        plot_metric(ax, name, metrics, groups, diverged)
    fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside lower center",
               ncols=min(n, 4), fontsize=font)
    fig.suptitle(heading, fontsize="medium")
    fig.savefig(folder / "plot_overview.png", dpi=110)

