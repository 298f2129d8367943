"""Training throughput against raw MJX physics and Brax PPO's configuration, on one device.

    python -m benchmarks.throughput [--parts raw,train,sweep] [--steps 20000000] [--variant V] [--out DIR]

raw:   env steps/s of Brax's MJX env stepped with random actions (4096 envs, lax.scan of 100
       steps, best of 3), as in the Brax anchor, and the same through ppo_jax's EpisodeWrapper
       (time limit, auto-reset, one `refresh` per 100 steps), to show what the wrapper costs.
train: one ppo_jax run at Brax PPO's anchor config (benchmarks/brax_config.py: 4096 envs; a
       327,680-step batch per iteration as Brax's 16 unrolls × 4096 envs × 5 steps; 32
       minibatches; 4 epochs for Ant, 8 for Humanoid; γ 0.97; clip ε 0.3; constant lr; no
       gradient clipping; Brax's network sizes, policy 4×32 and value 5×256; observation
       normalization) with --variant's changes (default brax_like_norm, every one of Brax
       PPO's choices that ppo_jax has as an option, the variant whose eval return
       `benchmarks.time_to_score` sets beside Brax PPO's; brax_config: ppo_jax's own choices):
       wall-clock from init to the end including compile (the env's set-up, `setup_s`, apart,
       as Brax's anchor starts its clock after building its env), and the steady-state rate
       of the second half of training.
sweep: the classic per-run config (64 envs × 32 steps, 10 epochs × 32 minibatches) vmapped
       over R runs; aggregate steady-state env steps/s against raw physics at R × 64 envs.
--cache-dir DIR turns on JAX's persistent compilation cache: a second command with the same DIR
loads the programs instead of compiling them (`compile_cache_hits` in each train row says
whether it did). Off by default, so compile times are cold.
Writes throughput.json and throughput.md to --out (default $OUT, else runs/benchmarks).
"""
from __future__ import annotations

import argparse
import datetime
import os
import time
from pathlib import Path

from experiments.preflight import strict_json
import jax
import numpy as np

import envs
from benchmarks.brax_config import BRAX_CONFIGS, DEFAULT_VARIANT, VARIANTS, brax_config, variant_arg
from experiments import compile_cache
from experiments.files import library_versions, write_atomic
from ppo_jax import Config, HParams, make_trainer, stack

def small_brax_ant(env: str, num_envs: int, variant: str = "brax_config", **config) -> tuple[Config, HParams]:
    """Brax's Ant config with `variant`'s changes at `num_envs` envs and 4 iterations (for compile
    studies); `config` overrides."""
    cfg_kw, hp_kw = brax_config("brax_ant", variant)
    cfg = Config(env=env, total_env_steps=num_envs * cfg_kw["num_steps"] * 4,
                 **dict(cfg_kw, num_envs=num_envs, **config))
    return cfg, HParams.make(**hp_kw)


def _best_time(fn, repeats=3):
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best


def raw_physics(name: str, num_envs: int, steps: int = 100, wrapped: bool = False) -> dict:
    """Env steps/s with uniform random actions in [-1, 1]; compile timed apart."""
    env = envs.make(name)
    task = env if wrapped else env.env.env  # EpisodeWrapper -> BraxEnv -> brax env
    reset, step = jax.vmap(task.reset), jax.vmap(task.step)
    size = env.action_size

    @jax.jit
    def roll(state, key):
        def body(s, k):
            return step(s, jax.random.uniform(k, (num_envs, size), minval=-1, maxval=1)), None
        if wrapped:  # the next episodes' starts, redrawn once per roll as a rollout does
            state = jax.vmap(env.refresh)(state)
        return jax.lax.scan(body, state, jax.random.split(key, steps))[0]

    t = time.perf_counter()
    state = jax.jit(reset)(jax.random.split(jax.random.key(0), num_envs))
    state = jax.block_until_ready(roll(state, jax.random.key(1)))
    compile_s = time.perf_counter() - t
    best = _best_time(lambda: roll(state, jax.random.key(2)))
    return {"env": name, "num_envs": num_envs, "wrapped": wrapped, "compile_s": compile_s,
            "env_steps_per_s": num_envs * steps / best}


def two_chunks(trainer, keys, hp, chunk: int, vmapped: bool):
    """Init, compile `run` for `chunk` iterations, then run it twice (state carried over).

    Returns (metrics of the second chunk, compile_s, wall_s from init to the end, second_s):
    the second chunk is the steady state (no compile, no first-run costs).
    """
    init, run = trainer.init, trainer.run
    if vmapped:
        init, run = jax.vmap(init), jax.vmap(run, in_axes=(0, 0, None))
    t0 = time.perf_counter()
    state = jax.jit(init)(keys, hp)
    compiled = jax.jit(run, static_argnums=2, donate_argnums=0).lower(state, hp, chunk).compile()
    compile_s = time.perf_counter() - t0
    state, m = compiled(state, hp)
    jax.block_until_ready(m)
    t1 = time.perf_counter()
    state, m = compiled(state, hp)
    jax.block_until_ready(m)
    t2 = time.perf_counter()
    return m, compile_s, t2 - t0, t2 - t1


def train_run(name: str, total_steps: int, variant: str = DEFAULT_VARIANT) -> dict:
    """One run at Brax's config with `variant`'s changes; the run is split in two equal chunks
    of iterations."""
    cfg_kw, hp_kw = brax_config(name, variant)
    cfg = Config(env=name, total_env_steps=total_steps, **cfg_kw)
    iters = cfg.num_iterations + cfg.num_iterations % 2
    cfg = cfg.replace(total_env_steps=iters * cfg.batch_size)
    t = time.perf_counter()
    trainer = make_trainer(cfg)  # builds the env: its set-up is not in wall_s (nor in Brax's anchor)
    setup_s = time.perf_counter() - t
    m, compile_s, wall_s, second_s = two_chunks(trainer, jax.random.key(0), HParams.make(**hp_kw),
                                                 iters // 2, vmapped=False)
    ret = np.asarray(m["episode_return"])
    return {"env": name, "variant": variant, "total_env_steps": cfg.total_env_steps, "iterations": iters,
            "batch": cfg.batch_size, "setup_s": setup_s, "compile_s": compile_s, "wall_s": wall_s,
            "steady_env_steps_per_s": (iters // 2) * cfg.batch_size / second_s,
            "final_return": float(np.nanmean(ret[-5:])), "config": cfg_kw, "hparams": hp_kw}


def sweep_run(name: str, runs: int, iterations: int = 10) -> dict:
    """R vmapped classic-config runs; steady state = the second of two chunks of iterations."""
    cfg = Config(env=name, num_envs=64, num_steps=32, num_minibatches=32, num_epochs=10,
                 total_env_steps=2 * iterations * 2048)
    keys = jax.random.split(jax.random.key(0), runs)
    _, compile_s, _, second_s = two_chunks(make_trainer(cfg), keys, stack([HParams.make()] * runs),
                                            iterations, vmapped=True)
    return {"env": name, "runs": runs, "total_envs": runs * 64, "compile_s": compile_s,
            "env_steps_per_s": runs * iterations * cfg.batch_size / second_s}


def _names(text: str) -> list[str]:
    """A comma-separated list of names, for argparse."""
    return [t for t in text.split(",") if t]


def _table(rows, cols):
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    fmt = lambda v: f"{v:,.0f}" if isinstance(v, float) and abs(v) >= 100 else (f"{v:.2f}" if isinstance(v, float) else str(v))
    return head + "".join("| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |\n" for r in rows)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--parts", default="raw,train,sweep", type=_names)
    p.add_argument("--train-envs", default="brax_ant,brax_humanoid", type=_names)
    p.add_argument("--steps", type=int, default=20_000_000, help="env steps of each train run")
    p.add_argument("--variant", default=DEFAULT_VARIANT, type=variant_arg,
                   help=f"the train runs' changes over Brax's config, of {', '.join(VARIANTS)}")
    p.add_argument("--raw-envs", type=int, default=4096)
    p.add_argument("--sweep-env", default="brax_hopper")
    p.add_argument("--sweep-runs", default="1,16,64,256")
    p.add_argument("--sweep-iterations", type=int, default=10)
    p.add_argument("--out", default=os.environ.get("OUT") or "runs/benchmarks")
    p.add_argument("--cache-dir", default="off",
                   help="JAX's persistent compilation cache (default off: compiles are timed cold); "
                        "run twice with one DIR for the warm-cache wall-clock")
    a = p.parse_args(argv)
    bad = [e for e in a.train_envs if e not in BRAX_CONFIGS]
    if "train" in a.parts and bad:
        p.error(f"--train-envs {','.join(a.train_envs)}: {', '.join(bad)} has no Brax config; "
                f"allowed: {', '.join(BRAX_CONFIGS)}")
    compile_cache.enable(a.cache_dir)
    hits = []
    jax.monitoring.register_event_listener(  # counts loads from the cache
        lambda event, **_: hits.append(1) if event == "/jax/compilation_cache/cache_hits" else None)
    parts, train_envs = a.parts, a.train_envs
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"device": str(jax.devices()[0]), "device_kind": jax.devices()[0].device_kind,
              "versions": library_versions(), "xla_flags": os.environ.get("XLA_FLAGS"),
              "date": datetime.date.today().isoformat(), "args": vars(a)}
    print(f"device {result['device_kind']}  jax {jax.__version__}", flush=True)
    md = [f"# ppo_jax throughput on {result['device_kind']} ({result['date']}, jax {jax.__version__})\n"]

    def save():
        write_atomic(out / "throughput.json", strict_json(result, indent=1))
        write_atomic(out / "throughput.md", "\n".join(md))

    if "raw" in parts:
        rows = []
        names = train_envs + ([a.sweep_env] if "sweep" in parts else [])
        for name in dict.fromkeys(names):  # each env once, in order
            for wrapped in (False, True):
                rows.append(raw_physics(name, a.raw_envs, wrapped=wrapped))
                print("RAW", rows[-1], flush=True)
        result["raw"] = rows
        md.append("## Raw physics\n" + _table(rows, ["env", "num_envs", "wrapped", "compile_s", "env_steps_per_s"]))
        save()
    if "train" in parts:
        rows = []
        for name in train_envs:
            before = len(hits)
            rows.append(train_run(name, a.steps, a.variant))
            rows[-1]["compile_cache_hits"] = len(hits) - before
            raw = [r for r in result.get("raw", []) if r["env"] == name and not r["wrapped"]]
            if raw:
                rows[-1]["share_of_raw"] = rows[-1]["steady_env_steps_per_s"] / raw[0]["env_steps_per_s"]
            print("TRAIN", rows[-1], flush=True)
        result["train"] = rows
        md.append(f"## One run at Brax's config, {a.variant}\n" + _table(
            rows, ["env", "variant", "total_env_steps", "setup_s", "compile_s", "compile_cache_hits", "wall_s", "steady_env_steps_per_s",
                   "share_of_raw", "final_return"]))
        save()
    if "sweep" in parts:
        rows = []
        for r in [int(x) for x in a.sweep_runs.split(",")]:
            row = sweep_run(a.sweep_env, r, a.sweep_iterations)
            row["raw_env_steps_per_s"] = raw_physics(a.sweep_env, r * 64)["env_steps_per_s"]
            row["share_of_raw"] = row["env_steps_per_s"] / row["raw_env_steps_per_s"]
            rows.append(row)
            print("SWEEP", row, flush=True)
            result["sweep"] = rows
            save()
        md.append("## Classic-config sweep, vmapped runs\n" + _table(
            rows, ["env", "runs", "total_envs", "compile_s", "env_steps_per_s", "raw_env_steps_per_s", "share_of_raw"]))
        save()
    print("\n".join(md))


if __name__ == "__main__":
    envs.configure_xla()
    main()
