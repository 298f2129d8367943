"""Is a task's `fast` physics the same task for learning? PPO on both profiles, side by side.

    python -m benchmarks.physics_learning TASK [TASK ...] [--preset paper] [--max-seconds S] [--out DIR]
    python -m benchmarks run physics_learning

For each task, the `classic` sweep (PPO at CleanRL's settings; the paper preset: 8 seeds vmapped,
1M steps) runs once with `--physics faithful` and once with `--physics fast`, into
<out>/<task>-faithful and <out>/<task>-fast (`experiments.sweep ... --save-state`). With
--max-seconds, each folder gets its share of the budget and stops at a chunk boundary; running the
command again resumes the partial ones, so a study goes in pieces on any machine. Once both
folders of a task are complete it writes <out>/physics_learning.json (every task compared in
<out>, by this command or an earlier one) and prints, per task, each
profile's final return (the last 50 episodes per run) and mean return over training (the area
under the learning curve), each as mean and 95% interval over seeds, and per measure the test of
fast − faithful. The test is paired by seed: a seed starts both profiles from the same network
and the same env starts, so its two runs may correlate, and where they do the interval of the
per-seed differences is the tighter one (Welch's unpaired test is written beside it). "no difference
found" where the 95% interval of the difference holds 0 (where every seed differs by the same
amount, so that there is no interval: where that amount is 0), else "different";
"inconclusive" with fewer than 2 seeds finite on both profiles.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from experiments.files import folder_status, write_atomic
from experiments.preflight import strict_json

PROFILES = ("faithful", "fast")


def run_profile(task: str, physics: str, preset: str, folder: Path, seconds: float | None) -> bool:
    """Run or resume one folder; whether it is complete afterwards."""
    from experiments import sweep

    budget = [] if seconds is None else ["--max-seconds", f"{max(seconds, 1.0):.0f}"]
    state = folder_status(folder)
    if state == "done":
        return True
    if state == "not started":
        args = ["classic", "--preset", preset, "--env", task, "--physics", physics, "--out", str(folder),
                "--save-state", *budget]
    else:
        args = ["--resume", str(folder), *budget]
    rc = sweep.main(args)
    if rc not in (0, None):
        raise SystemExit(f"experiments.sweep {' '.join(args)} exited with {rc}")
    return folder_status(folder) == "done"


def run_returns(folder: Path) -> dict[str, np.ndarray]:
    """Per run, float [R] (NaN: diverged or none): "final", the mean return of its last 50
    episodes; "training_mean", the mean of its logged returns over all iterations (the area
    under its learning curve over the steps, which also sees how fast it got there); and
    "seed", int [R] (the run's index where metrics.csv has no seed column)."""
    from experiments.report import load_run_folder
    from experiments.stats import nanmean
    from experiments.tables import last_episodes_return

    rows = load_run_folder(folder)["rows"]
    runs = np.unique(rows["run"])
    per_run = lambda name: np.stack([rows[name][rows["run"] == r] for r in runs])
    returns = per_run("episode_return")
    final = last_episodes_return(returns, per_run("episodes"))
    training = nanmean(returns, axis=1)
    diverged = np.asarray([rows["diverged"][rows["run"] == r].max() for r in runs], bool)
    seeds = per_run("seed")[:, 0] if "seed" in rows else runs
    return {"final": np.where(diverged, np.nan, final), "training_mean": np.where(diverged, np.nan, training),
            "seed": np.asarray(seeds, int)}


MEASURES = {"final": "final return", "training_mean": "mean return over training"}


def compare(task: str, out: Path) -> dict:
    """The task's row: per profile and measure the runs' values and their interval; per measure
    fast − faithful paired by seed (its verdict) and Welch's unpaired test."""
    from experiments.compare import paired, welch
    from experiments.stats import mean_ci

    row = {"task": task}
    values = {p: run_returns(out / f"{task}-{p}") for p in PROFILES}
    both = np.intersect1d(values["fast"]["seed"], values["faithful"]["seed"])
    by_seed = lambda physics, measure: np.asarray(
        [values[physics][measure][values[physics]["seed"] == s][0] for s in both], float)
    for measure in MEASURES:
        row[measure] = {}
        for physics in PROFILES:
            v = values[physics][measure]
            mean, low, high, n = mean_ci(v)
            row[measure][physics] = {"runs": v.tolist(), "mean": float(mean), "ci95": [float(low), float(high)],
                                     "seeds": int(n)}
        t = paired(by_seed("fast", measure), by_seed("faithful", measure))
        w = welch(values["fast"][measure], values["faithful"][measure])
        row[measure]["fast_minus_faithful"] = {
            "difference": t.difference, "ci95": [t.low, t.high], "p": t.p_value, "pairs": t.n, "verdict": verdict(t),
            "welch": {"difference": w.difference, "ci95": [w.low, w.high], "p": w.p_value}}
    return row


def compared(out: Path, tasks: list[str]) -> list[str]:
    """`tasks`, then every other task with both profiles' folders complete in `out` (an earlier
    command's), so that one folder's physics_learning.json holds every comparison made in it."""
    others = {d.name.rsplit("-", 1)[0] for d in out.glob("*-faithful") if d.is_dir()} - set(tasks)
    return tasks + sorted(t for t in others if all(folder_status(out / f"{t}-{p}") == "done" for p in PROFILES))


def verdict(t) -> str:
    """Of a paired test of fast − faithful: "no difference found" where its 95% interval holds 0,
    else "different"; where every seed differs by the same amount (no interval) that amount
    decides; with fewer than 2 seeds finite on both profiles, "inconclusive"."""
    if t.n < 2:
        return "inconclusive"
    if np.isnan(t.low):
        return "no difference found" if t.difference == 0 else "different"
    return "no difference found" if t.low <= 0 <= t.high else "different"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="+", metavar="TASK")
    ap.add_argument("--preset", default="paper", help="the classic sweep's preset (default paper)")
    ap.add_argument("--max-seconds", type=float, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/physics_learning"))
    args = ap.parse_args(argv)
    import envs
    from experiments import plan

    envs.configure_xla()  # before the checks below start JAX: XLA reads its flags once

    for t in args.tasks:
        try:
            envs.check_physics(t, "fast")
            plan.plan("classic", preset=args.preset, env=t)
        except (KeyError, ValueError) as e:
            ap.error(f"{t!r}: {e}")
    if args.max_seconds is not None and args.max_seconds <= 0:
        ap.error(f"--max-seconds must be > 0, got {args.max_seconds}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.error(f"--out {args.out}: {e.strerror}")
    deadline = None if args.max_seconds is None else time.perf_counter() + args.max_seconds
    folders = [(t, p) for t in args.tasks for p in PROFILES]
    done = {}
    for i, (t, p) in enumerate(folders):
        share = None if deadline is None else (deadline - time.perf_counter()) / (len(folders) - i)
        if share is not None and share < 1:
            done[(t, p)] = folder_status(args.out / f"{t}-{p}") == "done"
            continue
        done[(t, p)] = run_profile(t, p, args.preset, args.out / f"{t}-{p}", share)
    rows = [compare(t, args.out) for t in compared(args.out, [t for t in args.tasks if done[(t, "faithful")]
                                                                 and done[(t, "fast")]])]
    pending = [f"{t}-{p}" for (t, p), ok in done.items() if not ok]
    write_atomic(args.out / "physics_learning.json",
                 strict_json({"preset": args.preset, "results": rows, "pending": pending}, indent=1) + "\n")
    for r in rows:
        for measure, label in MEASURES.items():
            m = r[measure]
            d = m["fast_minus_faithful"]
            cells = "  ".join(f"{p} {m[p]['mean']:.1f} [{m[p]['ci95'][0]:.1f}, {m[p]['ci95'][1]:.1f}] "
                              f"({m[p]['seeds']} seeds)" for p in PROFILES)
            w = d["welch"]["ci95"]
            print(f"{r['task']}, {label}: {cells}; fast − faithful {d['difference']:+.1f} [{d['ci95'][0]:+.1f}, "
                  f"{d['ci95'][1]:+.1f}] paired by seed ({d['pairs']} seeds; Welch [{w[0]:+.1f}, {w[1]:+.1f}]): "
                  f"{d['verdict']}")
    if pending:
        print(f"partial: {', '.join(pending)}; run the command again to resume")
    return 0


if __name__ == "__main__":
    sys.exit(main())
