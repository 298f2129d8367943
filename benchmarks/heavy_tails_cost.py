"""What the heavy-tail diagnostics and GMOM's per-sample gradients cost a training program.

    python -m benchmarks.heavy_tails_cost [--preset quick] [--env pendulum] [--iterations 6] [--out DIR]
    python -m benchmarks run heavy_tails_cost      # the paper preset on inverted_pendulum

The `heavy_tails` sweep's main program (PPO, PPO-NOCLIP, ROBUST-PPO-NOCLIP, advantage clipping;
not A2C's) for --iterations iterations in 2 chunks, compile cache off, in one process:
  on   as the preset runs it (`tail_every`, `robust_grads` as the preset sets them)
  off  `tail_every=0, robust_grads=False` and every run's `gmom=0`: plain PPO's program
It prints and writes (heavy_tails_cost.json) each mode's compile seconds and env steps/s.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from experiments import backend


def measure(preset: str, env: str | None, iterations: int) -> list[dict]:
    """[{mode, compile_s, env_steps_per_s, runs, batch}] for the diagnostics on, then off."""
    from experiments import plan, runner
    from experiments.progress import QuietProgress

    p0 = plan.plan("heavy_tails", preset=preset, env=env)
    main = ()  # the program of every variant but A2C
    batch = p0.configs[(p0.envs[0], main)].batch_size
    p = plan.plan("heavy_tails", preset=preset, env=env, steps=iterations * batch)
    out = []
    for on in (True, False):
        configs = {k: c if on else c.replace(tail_every=0, robust_grads=False) for k, c in p.configs.items()}
        hparams = [h if on else h.replace(gmom=0 * h.gmom) for h in p.hparams]
        q = dataclasses.replace(p, programs={main: p.programs[main]}, configs=configs, hparams=hparams)
        result = runner.run_plan(q, QuietProgress(), chunks=2)
        (t,) = result.timings.values()
        out.append({"mode": "on" if on else "off", "compile_s": t["compile_s"],
                    "env_steps_per_s": t["env_steps_per_s"], "runs": len(p.programs[main]), "batch": batch})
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
    for r in rows:
        print(f"diagnostics {r['mode']:3s}: compile {r['compile_s']:.1f} s, {r['env_steps_per_s']:,.0f} env steps/s "
              f"({r['runs']} runs)")
    on, off = rows
    print(f"on/off: {off['env_steps_per_s'] / on['env_steps_per_s']:.1f}x slower, "
          f"{on['compile_s'] / off['compile_s']:.1f}x longer compile")
    return 0


if __name__ == "__main__":
    sys.exit(main())
