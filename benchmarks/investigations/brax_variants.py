"""Which of Brax PPO's choices change how ppo_jax learns Brax's Ant, at a CPU's scale?

    python -m benchmarks.investigations.brax_variants [--env brax_ant] [--envs 128]
                                  [--iterations 62] [--seeds 4] [--variants brax_like,brax_like_tanh] [--out DIR]

Each of `brax_config.VARIANTS` named (Brax's action distribution, its advantage over unrolls,
...) runs at `brax_config.BRAX_CONFIGS[env]` with --envs envs
instead of 4096 (so each iteration has Brax's 80 steps per env, 32 minibatches and its epochs,
on a smaller batch), --seeds seeds vmapped in one program, for --iterations iterations, with
Brax's evaluation (128 fresh envs, deterministic, 1000 steps) in the program at the middle and
the end. Per variant: the eval returns with 95% t-intervals over seeds, the training-episode
return of the last iteration and the policy's entropy; between each variant and the first,
Welch's test of the final eval return. A smaller batch than Brax's: an indication for the GPU
runs at 20M steps (`benchmarks.time_to_score`), not their result. Writes brax_variants.json
and brax_variants.md to --out (default runs/benchmarks).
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
from benchmarks.brax_config import VARIANTS, brax_config, variants_arg
from benchmarks.time_to_score import EVAL
from experiments.compare import welch
from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json
from experiments.stats import final_stats
from ppo_jax import Config, HParams, make_train, stack


def variant_config(env: str, variant: str, num_envs: int, iterations: int) -> tuple[Config, HParams]:
    """Brax's config for `env` with VARIANTS[variant], num_envs envs, an evaluation at the middle
    and at the end."""
    cfg_kw, hp_kw = brax_config(env, variant)
    cfg = Config(env=env, **{**cfg_kw, **EVAL, "num_envs": num_envs,
                             "total_env_steps": num_envs * cfg_kw["num_steps"] * iterations,
                             "eval_every": max(1, iterations // 2)})
    return cfg.validate(), HParams.make(**hp_kw)


def _ci(x) -> dict:
    mean, low, high, n = final_stats(x)
    return {"mean": mean, "low": low, "high": high, "n": n, "per_seed": list(map(float, x))}


def run_variant(cfg: Config, hp: HParams, seeds: int) -> dict:
    hps = stack([hp] * seeds)
    keys = jax.vmap(jax.random.key)(np.arange(seeds, dtype=np.uint32))
    t0 = time.perf_counter()
    _, m = jax.jit(jax.vmap(make_train(cfg)))(keys, hps)
    m = jax.device_get(m)
    wall = time.perf_counter() - t0
    ev = np.asarray(m["eval_return"], dtype=float)  # [seeds, iterations], NaN where none was due
    length = np.asarray(m["eval_length"], dtype=float)  # Ant's reward pays each step alive
    due = np.flatnonzero(np.isfinite(ev[0]))
    steps = np.asarray(m["env_steps"][0])
    return {"action_dist": cfg.action_dist, "gae_unroll": cfg.gae_unroll, "hparams": hp.to_json(), "wall_s": wall,
            "evals": [{"env_steps": int(steps[i]), "eval_return": _ci(ev[:, i]), "eval_length": _ci(length[:, i])}
                      for i in due],
            "final_training_return": _ci(np.asarray(m["episode_return"], dtype=float)[:, -1]),
            "final_entropy": _ci(np.asarray(m["entropy"], dtype=float)[:, -1])}


def _fmt(c: dict) -> str:
    return f"{c['mean']:,.1f} [{c['low']:,.1f}, {c['high']:,.1f}]"


def _length(e: dict) -> str:
    return _fmt(e["eval_length"]) if "eval_length" in e else "—"  # not recorded in older files


def markdown(result: dict) -> str:
    a = result["args"]
    lines = [f"# Brax PPO's choices on {a['env']}, {a['envs']} envs × {a['iterations']} iterations, "
             f"{a['seeds']} seeds ({result['device_kind']}, {result['date']})", "",
             "Means with 95% t-intervals over seeds; eval: 128 fresh envs, deterministic, 1000 steps.", "",
             "| variant | action_dist | gae_unroll | " + " | ".join(f"eval at {e['env_steps']:,}" for e in result["rows"][0]["evals"])
             + " | eval episode length, last | training return, last iteration | entropy, last iteration | wall s |",
             "|---|---|---|" + "---|" * (len(result["rows"][0]["evals"]) + 4)]
    for r in result["rows"]:
        lines.append(f"| {r['variant']} | {r['action_dist']} | {r.get('gae_unroll', 0)} | " + " | ".join(_fmt(e["eval_return"]) for e in r["evals"])
                     + f" | {_length(r['evals'][-1])} | {_fmt(r['final_training_return'])} | {_fmt(r['final_entropy'])} | {r['wall_s']:.0f} |")
    lines += ["", "| variant − " + result["rows"][0]["variant"] + ", final eval return | difference [95%] | p (Welch) |",
              "|---|---|---|"]
    for c in result["comparisons"]:
        lines.append(f"| {c['variant']} | {c['difference']:,.1f} [{c['low']:,.1f}, {c['high']:,.1f}] | {c['p_value']:.3g} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="brax_ant")
    p.add_argument("--envs", type=int, default=128)
    p.add_argument("--iterations", type=int, default=62)
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--variants", default="brax_like,brax_like_tanh", type=variants_arg, help=f"of {', '.join(VARIANTS)}")
    p.add_argument("--out", default=os.environ.get("OUT") or "runs/benchmarks")
    a = p.parse_args(argv)
    variants = a.variants
    if a.seeds < 2 or a.iterations < 2:
        p.error(f"--seeds and --iterations must be >= 2 (intervals, two evaluations), got {a.seeds} and {a.iterations}")
    try:
        configs = {v: variant_config(a.env, v, a.envs, a.iterations) for v in variants}  # before any compile
    except ValueError as e:
        p.error(str(e))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"device_kind": jax.devices()[0].device_kind, "date": datetime.date.today().isoformat(),
              "versions": library_versions(), "args": vars(a), "rows": [], "comparisons": []}
    for v in variants:
        row = {"variant": v, **run_variant(*configs[v], a.seeds)}
        result["rows"].append(row)
        print(f"[brax_variants] {v}: final eval return {_fmt(row['evals'][-1]['eval_return'])} "
              f"({row['wall_s']:.0f} s)", flush=True)
        write_atomic(out / "brax_variants.json", strict_json(result, indent=1))
    first = result["rows"][0]["evals"][-1]["eval_return"]["per_seed"]
    for r in result["rows"][1:]:
        w = welch(r["evals"][-1]["eval_return"]["per_seed"], first)
        result["comparisons"].append({"variant": r["variant"], **w._asdict()})
    write_atomic(out / "brax_variants.json", strict_json(result, indent=1))
    write_atomic(out / "brax_variants.md", markdown(result))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    envs.configure_xla()  # before JAX starts
    raise SystemExit(main())
