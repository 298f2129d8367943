"""Is a task's `fast` physics the same task for learning? PPO on both profiles, side by side.

    python -m benchmarks.physics_learning TASK [TASK ...] [--preset paper] [--max-seconds S] [--out DIR]
    python -m benchmarks run physics_learning

For each task, the `classic` sweep (PPO at CleanRL's settings; the paper preset: 8 seeds vmapped,
1M steps) runs once with `--physics faithful` and once with `--physics fast`, into
<out>/<task>-faithful and <out>/<task>-fast (`experiments.sweep ... --save-state`). With
--max-seconds, each folder gets its share of the budget and stops at a chunk boundary; running the
command again resumes the partial ones, so a study goes in pieces on any machine. Once both
folders of a task are complete it writes <out>/physics_learning.json and prints, per task, each
profile's final return (the last 50 episodes per run: mean and 95% interval over seeds) and
Welch's test of fast − faithful: "no difference found" where the 95% interval of the difference
holds 0, else "different".
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from experiments.files import folder_status, write_atomic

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


def final_returns(folder: Path) -> np.ndarray:
    """float [R]: each run's mean return over its last 50 episodes (NaN: diverged or none)."""
    from experiments.report import load_run_folder
    from experiments.tables import last_episodes_return

    rows = load_run_folder(folder)["rows"]
    runs = np.unique(rows["run"])
    per_run = lambda name: np.stack([rows[name][rows["run"] == r] for r in runs])
    final = last_episodes_return(per_run("episode_return"), per_run("episodes"))
    diverged = np.asarray([rows["diverged"][rows["run"] == r].max() for r in runs], bool)
    return np.where(diverged, np.nan, final)


def compare(task: str, out: Path) -> dict:
    """The task's row: per profile its final returns and interval; Welch's fast − faithful."""
    from experiments.compare import welch
    from experiments.stats import mean_ci

    row = {"task": task}
    for physics in PROFILES:
        f = final_returns(out / f"{task}-{physics}")
        mean, low, high, n = mean_ci(f)
        row[physics] = {"final_returns": f.tolist(), "mean": float(mean), "ci95": [float(low), float(high)],
                        "seeds": int(n)}
    w = welch(row["fast"]["final_returns"], row["faithful"]["final_returns"])
    row["fast_minus_faithful"] = {"difference": w.difference, "ci95": [w.low, w.high], "p": w.p_value}
    row["verdict"] = "no difference found" if w.low <= 0 <= w.high else "different"
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="+", metavar="TASK")
    ap.add_argument("--preset", default="paper", help="the classic sweep's preset (default paper)")
    ap.add_argument("--max-seconds", type=float, default=None)
    ap.add_argument("--out", type=Path, default=Path("runs/physics_learning"))
    args = ap.parse_args(argv)
    import envs

    for t in args.tasks:
        try:
            envs.check_physics(t, "fast")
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
    rows = [compare(t, args.out) for t in args.tasks if done[(t, "faithful")] and done[(t, "fast")]]
    pending = [f"{t}-{p}" for (t, p), ok in done.items() if not ok]
    write_atomic(args.out / "physics_learning.json",
                 json.dumps({"preset": args.preset, "results": rows, "pending": pending}, indent=1) + "\n")
    for r in rows:
        d = r["fast_minus_faithful"]
        cells = "  ".join(f"{p} {r[p]['mean']:.1f} [{r[p]['ci95'][0]:.1f}, {r[p]['ci95'][1]:.1f}] ({r[p]['seeds']} seeds)"
                          for p in PROFILES)
        print(f"{r['task']}: {cells}; fast − faithful {d['difference']:+.1f} [{d['ci95'][0]:+.1f}, "
              f"{d['ci95'][1]:+.1f}]: {r['verdict']}")
    if pending:
        print(f"partial: {', '.join(pending)}; run the command again to resume")
    return 0


if __name__ == "__main__":
    sys.exit(main())
