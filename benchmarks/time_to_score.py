"""Wall-clock to Brax PPO's score: Brax PPO and ppo_jax at Brax's config, one card, one call.

    python -m benchmarks.time_to_score [--env brax_ant] [--steps 20000000] [--seeds 1,3,8]
                                       [--variants brax_config] [--evals 21] [--tiny] [--out DIR]

Brax PPO runs first, with its deterministic evaluation (`deterministic_eval=True`, 128 envs,
1000 steps) about `--evals` times, on the same grid of env steps as ppo_jax's evaluations and to
the same last step; its final eval return is the score. Then ppo_jax at
`throughput.BRAX_CONFIGS[env]` with the same protocol in the program (`Config.eval_every`, 128
envs, 1000 steps), for each of `--variants` (VARIANTS: `brax_config` as it is, `brax_like` with
Brax's SiLU and constant reward scale 10, `brax_like_tanh` that and Brax's tanh-squashed Gaussian
of state-dependent std, `brax_like_unroll` that and Brax's advantage, `Config.gae_unroll` at
Brax's unroll length, `brax_like_all` that and Brax's LeCun init and Adam ε) each count of `--seeds`
vmapped in one program, trained
in chunks of eval_every iterations so that every evaluation has a host-side time. For each:
  time_to_score_s         from the run's start (compile included) to the first evaluation at
                          or above the score; for vmapped seeds, per seed, the mean over seeds
                          and the last seed to get there;
  steady_time_to_score_s  the same from the end of the compile;
  returns_at              the eval return nearest 5M, 10M and 20M env steps (with its step);
  eval_s                  one evaluation alone (ppo_jax; timed apart after training), so the
                          evaluations' share of the wall-clock can be taken out.
Writes time_to_score.json and time_to_score.md to --out. `--tiny` shrinks every setting (2,000
steps on 16 envs unless --steps is given) so the whole path runs on a CPU.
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
from benchmarks import brax_ppo
from benchmarks.throughput import BRAX_CONFIGS
from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json
from experiments.stats import final_stats
from ppo_jax import Config, HParams, evaluation, make_trainer, stack

MILESTONES = (5_000_000, 10_000_000, 20_000_000)
EVAL = dict(eval_envs=128, eval_steps=1000)  # Brax's protocol
TINY_STEPS = 2_000
_BRAX_LIKE = dict(silu=1.0, reward_scale=10.0, scale_reward=0.0)
VARIANTS = {  # (Config, HParams) over BRAX_CONFIGS[env]'s (docs/brax_ppo.md says what each changes)
    "brax_config": ({}, {}),
    "brax_like": ({}, _BRAX_LIKE),
    "brax_like_tanh": ({"action_dist": "tanh_gaussian"}, _BRAX_LIKE),
    # and Brax's advantage: GAE in the loss over unrolls of Brax's unroll_length (None: the task's)
    "brax_like_unroll": ({"action_dist": "tanh_gaussian", "gae_unroll": None}, _BRAX_LIKE),
    # and Brax's LeCun init, policy head included (normal where Brax's is uniform: the same variance),
    # and Adam's ε
    "brax_like_all": ({"action_dist": "tanh_gaussian", "gae_unroll": None},
                      {**_BRAX_LIKE, "ortho_init": 0.0, "adam_eps": 1e-8}),
}
TINY_PPO = dict(num_envs=16, num_steps=10, num_minibatches=4, num_epochs=2, hidden_sizes=(32, 32),
                critic_hidden_sizes=(32, 32), eval_envs=8, eval_steps=50)
# Brax's batch as TINY_PPO's, 16 envs × 10 steps, so that both run on one evaluation grid
TINY_BRAX = dict(num_envs=16, batch_size=16, num_minibatches=2, unroll_length=5, num_updates_per_batch=2,
                 num_eval_envs=8, episode_length=50)


def first_reach(steps, times, returns, score) -> dict:
    """{step, s} of the first evaluation at or above `score`; Nones where none is. [evals] each."""
    hit = np.flatnonzero(np.asarray(returns) >= score)
    if hit.size == 0:
        return {"step": None, "s": None}
    return {"step": int(steps[hit[0]]), "s": float(times[hit[0]])}


def returns_at(steps, returns, milestones) -> dict:
    """{milestone: {step, return}} of the evaluation nearest each milestone not beyond the last."""
    steps = np.asarray(steps, dtype=float)
    out = {}
    for m in milestones:
        if m > steps[-1] * 1.05:
            continue
        i = int(np.argmin(np.abs(steps - m)))
        out[str(m)] = {"step": int(steps[i]), "return": float(np.asarray(returns)[i])}
    return out


def eval_grid(steps: int, evals: int, batch: int) -> tuple[int, int]:
    """(every, chunks): an evaluation every `every` iterations of `batch` env steps, `chunks`
    times, so that chunks × every × batch is the first whole grid at or above `steps`."""
    every = max(1, round(steps / max(evals - 1, 1) / batch))
    return every, -(-steps // (every * batch))


def brax_row(env: str, steps: int, evals: int, tiny: bool) -> dict:
    """Brax PPO's run with its deterministic evaluation; its score is the last eval return.

    Brax rounds its run up to whole evaluation intervals; it is given the grid of `eval_grid`
    (num_evals = chunks + 1, the first at step 0) so that it stops where ppo_jax does.
    """
    name = env.removeprefix("brax_")
    base = brax_ppo.SETTINGS.get(name, brax_ppo.SETTINGS["ant"])
    settings = {**base, "deterministic_eval": True, "num_eval_envs": 128,
                "episode_length": 1000, **(TINY_BRAX if tiny else {})}
    batch = settings["batch_size"] * settings["unroll_length"] * settings["num_minibatches"]
    every, chunks = eval_grid(steps, evals, batch)
    row = brax_ppo.run(name, chunks * every * batch, {**settings, "num_evals": chunks + 1})
    steps_, returns = zip(*row["curve"])
    row["time_to_score_s"] = first_reach(steps_, row["times_s"], returns, row["final_eval_return"])["s"]
    row["returns_at"] = returns_at(steps_, returns, MILESTONES)
    return row


def variant_changes(env: str, variant: str, tiny: bool = False) -> tuple[dict, dict]:
    """VARIANTS[variant]'s (Config, HParams) changes, gae_unroll None made Brax's unroll length."""
    cfg_changes, hp_changes = VARIANTS[variant]
    if "gae_unroll" in cfg_changes and cfg_changes["gae_unroll"] is None:
        brax = brax_ppo.SETTINGS.get(env.removeprefix("brax_"), brax_ppo.SETTINGS["ant"])
        cfg_changes = {**cfg_changes, "gae_unroll": (TINY_BRAX if tiny else brax)["unroll_length"]}
    return cfg_changes, hp_changes


def ppo_config(env: str, steps: int, evals: int, tiny: bool, variant: str = "brax_config") -> tuple[Config, HParams]:
    """Brax's config with its evaluation every ~steps/(evals − 1) env steps, the run rounded up to
    whole chunks of eval_every iterations; with VARIANTS[variant]'s changes."""
    cfg_kw, hp_kw = BRAX_CONFIGS.get(env, BRAX_CONFIGS["brax_ant"])
    cfg_changes, hp_changes = variant_changes(env, variant, tiny)
    cfg = Config(env=env, **{**cfg_kw, **EVAL, **(TINY_PPO if tiny else {}), **cfg_changes})
    every, chunks = eval_grid(steps, evals, cfg.batch_size)
    return cfg.replace(eval_every=every, total_env_steps=chunks * every * cfg.batch_size).validate(), \
        HParams.make(**{**hp_kw, **hp_changes})


def ppo_row(cfg: Config, hp: HParams, seeds: int, score: float, variant: str = "brax_config") -> dict:
    """ppo_jax's `seeds` runs vmapped, in chunks of eval_every iterations, timed per chunk."""
    t0 = time.perf_counter()
    trainer = make_trainer(cfg)
    setup_s = time.perf_counter() - t0
    hps = stack([hp] * seeds)
    keys = jax.vmap(jax.random.key)(np.arange(seeds, dtype=np.uint32))
    t0 = time.perf_counter()
    state = jax.jit(jax.vmap(trainer.init))(keys, hps)
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None)), static_argnums=2, donate_argnums=0)
    compiled = run.lower(state, hps, cfg.eval_every).compile()
    compile_s = time.perf_counter() - t0
    steps, times, returns = [], [], []
    for _ in range(cfg.num_iterations // cfg.eval_every):
        state, m = compiled(state, hps)
        m = jax.device_get(m)
        times.append(time.perf_counter() - t0)
        steps.append(int(m["env_steps"][0, -1]))
        returns.append(np.asarray(m["eval_return"][:, -1], dtype=float))
    wall_s = time.perf_counter() - t0
    returns = np.stack(returns)  # [evals, seeds]
    times = np.asarray(times)
    per_seed = [first_reach(steps, times, returns[:, j], score)["s"] for j in range(seeds)]
    mean = returns.mean(axis=1)
    eval_s = eval_seconds(trainer, state, hps, cfg)
    steady = lambda s: None if s is None else s - compile_s
    reached = [s for s in per_seed if s is not None]
    all_s = max(reached) if len(reached) == seeds else None
    return {"variant": variant, "action_dist": cfg.action_dist, "hparams": hp.to_json(), "seeds": seeds, "setup_s": setup_s, "compile_s": compile_s, "wall_s": wall_s,
            "steady_env_steps_per_s": seeds * (steps[-1] - steps[0]) / max(times[-1] - times[0], 1e-9)
            if len(steps) > 1 else None,
            "eval_s": eval_s, "evaluations": len(steps),
            "time_to_score_s": {"per_seed": per_seed, "mean_of_seeds": first_reach(steps, times, mean, score)["s"],
                                "all_seeds": all_s},
            "steady_time_to_score_s": {"per_seed": [steady(s) for s in per_seed], "all_seeds": steady(all_s)},
            "returns_at": returns_at(steps, mean, MILESTONES),
            "final_eval_return": {"mean": float(mean[-1]), "per_seed": returns[-1].tolist()},
            "curve": {"steps": steps, "times_s": times.tolist(), "eval_return": returns.tolist()}}


def eval_seconds(trainer, state, hps, cfg: Config) -> float:
    """Seconds of one in-program evaluation of every run, compiled and timed apart (best of 2)."""
    limit = cfg.eval_steps or trainer.env.max_episode_steps
    env = trainer.env

    def one(s, hp, key):
        return evaluation.play(env.env, limit, lambda obs: trainer.greedy(s, obs, hp), key, cfg.eval_envs).returns

    play = jax.jit(jax.vmap(one, in_axes=(0, 0, None)))
    jax.block_until_ready(play(state, hps, jax.random.key(0)))
    best = float("inf")
    for k in (1, 2):
        t = time.perf_counter()
        jax.block_until_ready(play(state, hps, jax.random.key(k)))
        best = min(best, time.perf_counter() - t)
    return best


def _markdown(result: dict) -> str:
    b = result["brax_ppo"]
    lines = [f"# Time to Brax PPO's score, {result['env']} on {result['device_kind']} ({result['date']})", "",
             f"Score: Brax PPO's final deterministic eval return, {b['final_eval_return']:.1f} at "
             f"{b['curve'][-1][0]:,} steps.", "",
             "| run | wall s | compile s | time to score s | steady time to score s | eval s | final eval return (95% interval over seeds) |",
             "|---|---|---|---|---|---|---|",
             f"| Brax PPO | {b['wall_s']:.1f} | — | {_s(b['time_to_score_s'])} | — | — | {b['final_eval_return']:.1f} |"]
    for r in result["ppo_jax"]:
        t, st = r["time_to_score_s"], r["steady_time_to_score_s"]
        lines.append(f"| {_name(r)} | {r['wall_s']:.1f} | {r['compile_s']:.1f} | {_s(t['all_seeds'])} "
                     f"(mean of seeds: {_s(t['mean_of_seeds'])}) | {_s(st['all_seeds'])} | {r['eval_s']:.3f} | "
                     f"{_final(r['final_eval_return']['per_seed'])} |")
    lines += ["", "| run | " + " | ".join(f"return at {m / 1e6:g}M" for m in MILESTONES) + " |",
              "|---|" + "---|" * len(MILESTONES)]
    for name, at in [("Brax PPO", b["returns_at"])] + [(_name(r), r["returns_at"]) for r in result["ppo_jax"]]:
        cells = [f"{at[str(m)]['return']:.1f} ({at[str(m)]['step']:,})" if str(m) in at else "—" for m in MILESTONES]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _final(per_seed) -> str:
    """The mean over seeds, with its 95% t-interval where there are two or more."""
    mean, low, high, _ = final_stats(per_seed)
    return f"{mean:.1f}" + (f" [{low:.1f}, {high:.1f}]" if len(per_seed) > 1 else "")


def _name(row: dict) -> str:
    return f"ppo_jax {row.get('variant', 'brax_config')} × {row['seeds']}"


def _s(x) -> str:
    return "not reached" if x is None else f"{x:.1f}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="brax_ant", help="a Brax task of ours: brax_ant, brax_humanoid, brax_hopper, ...")
    p.add_argument("--steps", type=int, default=None, help="env steps of every run (default 20M; --tiny: 2,000)")
    p.add_argument("--seeds", default="1,3,8", help="ppo_jax seed counts, each one vmapped program")
    p.add_argument("--variants", default="brax_config", help=f"ppo_jax variants, of {', '.join(VARIANTS)}")
    p.add_argument("--evals", type=int, default=21, help="evaluations per run, the first at step 0 for Brax")
    p.add_argument("--tiny", action="store_true", help="tiny settings for a CPU smoke run")
    p.add_argument("--out", default=os.environ.get("OUT") or "runs/benchmarks")
    a = p.parse_args(argv)
    a.steps = a.steps if a.steps is not None else TINY_STEPS if a.tiny else 20_000_000
    if not a.env.startswith("brax_"):
        p.error(f"--env {a.env}: needs one of Brax's tasks (brax_ant, brax_humanoid, ...), which Brax PPO also runs")
    if a.steps < 1 or a.evals < 2:
        p.error(f"--steps must be >= 1 and --evals >= 2, got {a.steps} and {a.evals}")
    try:
        seeds = [int(s) for s in a.seeds.split(",")]
    except ValueError:
        p.error(f"--seeds {a.seeds}: whole numbers separated by commas")
    if any(s < 1 for s in seeds):
        p.error(f"--seeds {a.seeds}: each count must be >= 1")
    variants = a.variants.split(",")
    bad = [v for v in variants if v not in VARIANTS]
    if bad:
        p.error(f"--variants {a.variants}: {', '.join(bad)} not one of {', '.join(VARIANTS)}")
    configs = {v: ppo_config(a.env, a.steps, a.evals, a.tiny, v) for v in variants}  # refused here, before any compile
    cfg, hp = configs.get("brax_config") or ppo_config(a.env, a.steps, a.evals, a.tiny)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"env": a.env, "device_kind": jax.devices()[0].device_kind, "versions": library_versions(),
              "date": datetime.date.today().isoformat(), "args": vars(a), "xla_flags": os.environ.get("XLA_FLAGS"),
              "config": {k: getattr(cfg, k) for k in ("num_envs", "num_steps", "num_minibatches", "num_epochs",
                                                      "total_env_steps", "eval_every", "eval_envs", "eval_steps")},
              "hparams": hp.to_json()}

    def save():
        write_atomic(out / "time_to_score.json", strict_json(result, indent=1))
        if "ppo_jax" in result:
            write_atomic(out / "time_to_score.md", _markdown(result))

    result["brax_ppo"] = brax_row(a.env, a.steps, a.evals, a.tiny)
    save()
    score = result["brax_ppo"]["final_eval_return"]
    print(f"BRAX_PPO score {score:.1f}, reached at {_s(result['brax_ppo']['time_to_score_s'])} s", flush=True)
    result["ppo_jax"] = []
    for variant, n in [(v, n) for v in variants for n in seeds]:
        result["ppo_jax"].append(ppo_row(*configs[variant], n, score, variant))
        r = result["ppo_jax"][-1]
        print(f"PPO_JAX {variant} × {n}: final eval return {r['final_eval_return']['mean']:.1f}, time to score "
              f"{_s(r['time_to_score_s']['all_seeds'])} s (compile {r['compile_s']:.1f} s, one evaluation "
              f"{r['eval_s']:.3f} s)", flush=True)
        save()
    print(_markdown(result))
    return 0


if __name__ == "__main__":
    envs.configure_xla()
    raise SystemExit(main())
