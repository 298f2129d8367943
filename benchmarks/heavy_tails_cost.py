"""What the heavy-tail diagnostics and GMOM's per-sample gradients cost a training program.

    python -m benchmarks.heavy_tails_cost [--preset quick] [--env pendulum] [--iterations 6] [--out DIR]
    python -m benchmarks run heavy_tails_cost      # the paper preset on inverted_pendulum

The `heavy_tails` sweep's main program and ROBUST-PPO-NOCLIP's, in four modes, each for
--iterations iterations in 2 chunks, compile cache off, in one process:
  diagnostics  the main one (PPO, PPO-NOCLIP, advantage clipping) as the preset runs it (`tail_every`)
  robust       ROBUST-PPO-NOCLIP's, with the per-sample gradients GMOM takes at every step
               (`robust_grads`) and the diagnostics
  off          the main one with `tail_every=0`: plain PPO's program
  shared       the main one's runs and ROBUST-PPO-NOCLIP's in one program with `robust_grads`
               (GMOM a traced switch of one program: every run pays for the per-sample gradients)
It prints and writes (heavy_tails_cost.json) each mode's compile seconds and env steps/s, and
each run's rate against `off`'s (the programs hold different numbers of runs).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from experiments import backend


def measure(preset: str, env: str | None, iterations: int) -> list[dict]:
    """[{mode, compile_s, env_steps_per_s, runs, batch}] for diagnostics, robust, off and shared."""
    from experiments import plan, runner
    from experiments.progress import QuietProgress
    from experiments.sweeps import heavy_tails

    main, robust = (), tuple(heavy_tails.ROBUST_CONFIG.items())
    p0 = plan.plan("heavy_tails", preset=preset, env=env)
    batch = p0.configs[(p0.envs[0], main)].batch_size
    p = plan.plan("heavy_tails", preset=preset, env=env, steps=iterations * batch)
    both = sorted(p.programs[main] + p.programs[robust])
    out = []
    for mode, key, runs, change in (("diagnostics", main, p.programs[main], lambda c: c),
                                    ("robust", robust, p.programs[robust], lambda c: c),
                                    ("off", main, p.programs[main], lambda c: c.replace(tail_every=0)),
                                    ("shared", main, both, lambda c: c.replace(robust_grads=True))):
        q = dataclasses.replace(p, programs={key: runs}, configs={k: change(c) for k, c in p.configs.items()})
        (t,) = runner.run_plan(q, QuietProgress(), chunks=2).timings.values()
        out.append({"mode": mode, "compile_s": t["compile_s"], "env_steps_per_s": t["env_steps_per_s"],
                    "runs": len(runs), "batch": batch})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--env", default=None, help="one of the preset's tasks (default: its first)")
    ap.add_argument("--iterations", type=int, default=6)
    ap.add_argument("--out", type=Path, default=Path("runs/heavy_tails_cost"))
    args = ap.parse_args(argv)
    if args.iterations < 2:
        ap.error(f"--iterations must be at least 2 (one chunk each side of the timing), got {args.iterations}")
    backend.configure("off")
    import jax

    from experiments.preflight import strict_json

    rows = measure(args.preset, args.env, args.iterations)
    record = {"preset": args.preset, "env": args.env, "iterations": args.iterations,
              "device_kind": jax.devices()[0].device_kind, "jax": jax.__version__, "rows": rows}
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = args.out / "heavy_tails_cost.json.tmp"
    tmp.write_text(strict_json(record, indent=2))
    tmp.replace(args.out / "heavy_tails_cost.json")
    per_run = lambda r: r["env_steps_per_s"] / r["runs"]
    off = next(r for r in rows if r["mode"] == "off")
    for r in rows:
        print(f"{r['mode']:11s}: compile {r['compile_s']:.1f} s, {r['env_steps_per_s']:,.0f} env steps/s over "
              f"{r['runs']} runs; a run {per_run(off) / per_run(r):.1f}x slower than off, "
              f"compile {r['compile_s'] / off['compile_s']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
