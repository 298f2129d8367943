"""Brax PPO itself on the same card, at the configuration `benchmarks.throughput` copies.

    python -m benchmarks.brax_ppo [--env ant|humanoid] [--steps 20000000] [--out DIR]

Runs `brax.training.agents.ppo.train` on Brax's MJX task (4096 envs, Brax's default networks)
with the settings of Brax's published Ant and Humanoid runs. Brax reports progress at each
evaluation; the steady rate is the env steps between the first and the last evaluation over
the seconds between them, so that the first evaluation's compile is left out, and `wall_s`
is the whole call. Writes brax_ppo.json to --out.
"""
from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

from experiments.preflight import strict_json
import jax
import jax.numpy as jnp

COMMON = dict(num_envs=4096, num_evals=6, reward_scaling=10, episode_length=1000, normalize_observations=True,
              action_repeat=1, learning_rate=3e-4, discounting=0.97, num_minibatches=32, seed=1)
SETTINGS = {  # Brax's Ant and Humanoid PPO settings
    "ant": dict(COMMON, unroll_length=5, num_updates_per_batch=4, entropy_cost=1e-2, batch_size=2048),
    "humanoid": dict(COMMON, unroll_length=10, num_updates_per_batch=8, entropy_cost=1e-3, batch_size=1024),
}


def _replicate(value, devices):
    """`jax.device_put_replicated`, which newer JAX releases no longer have."""
    return jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)] * len(devices)), value)


def run(env: str, steps: int, settings: dict | None = None) -> dict:
    """One Brax PPO run of `steps` env steps; returns its rates, wall-clock and evaluation curve.

    settings: Brax's `train` arguments (default SETTINGS[env]); curve: (env steps, eval
    return) at each evaluation, reached `times_s` seconds after the call started.
    """
    from brax import envs as brax_envs
    from brax.training.agents.ppo import train as ppo_train

    if not hasattr(jax, "device_put_replicated"):
        jax.device_put_replicated = _replicate  # Brax's trainer still calls it
    curve, times = [], []

    def progress(step, metrics):
        times.append(time.perf_counter())
        curve.append((int(step), float(metrics.get("eval/episode_reward", float("nan")))))
        print(f"  {env} step {step:,} eval return {curve[-1][1]:.1f} at {times[-1] - t0:.1f} s", flush=True)

    settings = SETTINGS[env] if settings is None else settings
    task = brax_envs.get_environment(env, backend="mjx")
    t0 = time.perf_counter()
    ppo_train.train(environment=task, num_timesteps=steps, progress_fn=progress, **settings)
    wall_s = time.perf_counter() - t0
    steady = (curve[-1][0] - curve[0][0]) / (times[-1] - times[0]) if len(curve) > 1 else float("nan")
    return {"env": env, "steps": steps, "wall_s": wall_s, "steady_env_steps_per_s": steady,
            "final_eval_return": curve[-1][1], "curve": curve, "times_s": [t - t0 for t in times],
            "settings": settings}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="ant", choices=sorted(SETTINGS))
    p.add_argument("--steps", type=int, default=20_000_000)
    p.add_argument("--out", type=Path, default=Path("runs/benchmarks"))
    a = p.parse_args(argv)
    if a.steps < 1:
        p.error(f"--steps {a.steps}: must be at least 1")
    row = run(a.env, a.steps)
    row.update(device_kind=jax.devices()[0].device_kind, date=datetime.date.today().isoformat())
    print(f"BRAX_PPO {a.env}: {row['steady_env_steps_per_s']:,.0f} env steps/s steady, {row['wall_s']:.1f} s end to end")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "brax_ppo.json").write_text(strict_json(row, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
