"""One run with its envs split over every visible device (ppo_jax.multi_device).

    python -m benchmarks.large_run [--env brax_ant] [--envs 4096] [--steps 20000000] [--devices N]
                                   [--variant V] [--out DIR]

Brax's anchor config for brax_ant and brax_humanoid with --variant's changes
(benchmarks/brax_config.py; default brax_like_norm, as benchmarks.throughput), the Config
defaults for other tasks; --envs is the total over the devices. The run is two equal chunks
of iterations: the first includes the compile, the second gives the steady env steps/s.
Writes large_run.json to --out (default $OUT, else runs/benchmarks).
"""
from __future__ import annotations

import argparse
import datetime
import os
import time
from pathlib import Path

import jax
import numpy as np

import envs
from benchmarks.brax_config import BRAX_CONFIGS, DEFAULT_VARIANT, brax_config, variant_arg
from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json
from ppo_jax import Config, HParams, multi_device


def large_run(env: str, num_envs: int, total_steps: int, devices: int | None = None,
              variant: str = DEFAULT_VARIANT) -> dict:
    """Train one run of `env` at `num_envs` envs over the first `devices` devices (None: all);
    `variant` applies to Brax's tasks only."""
    cfg_kw, hp_kw = brax_config(env, variant) if env in BRAX_CONFIGS else ({}, {})
    cfg = Config(env=env, total_env_steps=total_steps, **dict(cfg_kw, num_envs=num_envs))
    half = max(cfg.num_iterations // 2, 1)
    cfg = cfg.replace(total_env_steps=2 * half * cfg.batch_size)
    mesh = multi_device.envs_mesh(jax.devices()[:devices])
    trainer = multi_device.make_sharded_trainer(cfg, mesh)
    hp = HParams.make(**hp_kw)
    run = jax.jit(trainer.run, static_argnums=2)
    t = time.perf_counter()
    state = jax.block_until_ready(jax.jit(trainer.init)(jax.random.key(0), hp))
    state, first = jax.block_until_ready(run(state, hp, half))
    first_s = time.perf_counter() - t
    t = time.perf_counter()
    state, second = jax.block_until_ready(run(state, hp, half))
    second_s = time.perf_counter() - t
    ret = np.concatenate([np.asarray(first["episode_return"]), np.asarray(second["episode_return"])])
    return {"env": env, "variant": variant if env in BRAX_CONFIGS else None,
            "devices": int(mesh.shape[multi_device.AXIS]), "device_kind": jax.devices()[0].device_kind,
            "num_envs": num_envs, "total_env_steps": cfg.total_env_steps, "batch": cfg.batch_size,
            "first_chunk_s": first_s, "wall_s": first_s + second_s,
            "steady_env_steps_per_s": half * cfg.batch_size / second_s,
            "final_return": float(np.nanmean(ret[-5:])), "config": cfg_kw, "hparams": hp_kw}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="brax_ant")
    ap.add_argument("--envs", type=int, default=4096, help="total envs over the devices")
    ap.add_argument("--steps", type=int, default=20_000_000)
    ap.add_argument("--devices", type=int, default=None, help="how many of the visible devices (default all)")
    ap.add_argument("--variant", default=DEFAULT_VARIANT, type=variant_arg,
                    help="changes over Brax's config (brax_ant, brax_humanoid)")
    ap.add_argument("--out", type=Path, default=Path(os.environ.get("OUT", "runs/benchmarks")))
    args = ap.parse_args(argv)
    envs.configure_xla()  # before jax.device_count() starts JAX: XLA reads its flags once
    if args.devices is not None and not 1 <= args.devices <= jax.device_count():
        ap.error(f"--devices={args.devices} is not in [1, {jax.device_count()}] (the visible devices)")
    row = large_run(args.env, args.envs, args.steps, args.devices, args.variant)
    print(f"[large_run] {row['env']} on {row['devices']} × {row['device_kind']}: "
          f"{row['steady_env_steps_per_s']:,.0f} env steps/s steady, final return {row['final_return']:.1f}")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"date": datetime.date.today().isoformat(), "versions": library_versions(), "row": row}
    write_atomic(args.out / "large_run.json", strict_json(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
