"""soccer: does PPO on a soccer task move the ball goalward?

Trains plain PPO (outer step off) on a soccer task (envs.soccer), then plays the same episode
starts with three policies, so that the comparison is paired: `trained` (the trained policy's
greedy action, with its observation normalizer), `random` (actions uniform in the control range)
and `untrained` (the greedy action of the policy at initialization, same seed). Each episode
runs to the time limit (the task's; tiny's is 50 steps) or its termination (a fall or a goal).
Per policy: the ball brought nearer the goal over an episode (d_start − d_end, m: the sum of
info["ball_progress"]), the goal rate, the fall rate, the episode length and return, as mean ±
standard error over episodes; written to the run folder as result.json and result.md (again by
`python -m experiments.evaluate FOLDER` for a folder written with --save-state).
"""
from __future__ import annotations

import platform
import time
from pathlib import Path

import numpy as np

from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json
from experiments.sweeps.base import Preset, Sweep, Variant
from experiments.tables import md_table

CONFIG = {"num_envs": 32, "num_steps": 32, "num_minibatches": 4, "num_epochs": 10, "hidden_sizes": (64, 64),
          "outer_params": "none"}
HPARAMS = {"norm_obs": 1.0, "scale_reward": 1.0, "anneal_lr": 0.0}
SUMS = ("ball_progress", "scored")  # info totalled per episode
STEPS = 98_304  # 96 iterations of 32 envs × 32 steps


def _mean_sem(v) -> dict:
    v = np.asarray(v, np.float64).ravel()
    return {"mean": float(v.mean()), "sem": float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else 0.0}


def _machine() -> str:
    import jax

    d = jax.devices()[0]
    return f"{platform.machine()}, {d.platform} {d.device_kind}"


def play_policies(trainer, trained, initial, hp, key, episodes: int) -> dict[str, dict]:
    """{policy: {stat: float [r, episodes]}} for trained, random and untrained, from the same
    starts; trained / initial: vmapped TrainStates of r runs."""
    import jax

    from experiments.evaluate import play_runs

    play = play_runs(trainer, episodes, SUMS)
    out = {}
    for name, state, use_random in (("trained", trained, False), ("random", trained, True),
                                    ("untrained", initial, False)):
        e = jax.device_get(play(state, hp, key, use_random))
        scored = np.asarray(e.info["scored"])
        out[name] = {"ball_progress": np.asarray(e.info["ball_progress"]), "scored": scored,
                     "fell": np.asarray(e.terminated) - scored, "length": np.asarray(e.lengths),
                     "return": np.asarray(e.returns)}
    return out


def evaluate(folder: Path, plan, programs) -> str:
    """Play each program's trained, random and untrained policies; write result.json and
    result.md into `folder` and return result.md's text. programs: runner.ProgramResult list."""
    import jax

    from experiments.runner import initial_state

    t0 = time.perf_counter()
    episodes = plan.preset.options.get("episodes", 32)
    results, md = [], []
    for program in programs:
        trainer, initial, hp = initial_state(plan, program.env, program.key)
        raw = play_policies(trainer, program.state, initial, hp, jax.random.key(0), episodes)
        policies = {name: {k: _mean_sem(v) for k, v in stats.items()} for name, stats in raw.items()}
        paired = _mean_sem(raw["trained"]["ball_progress"] - raw["random"]["ball_progress"])
        cfg = plan.configs[(program.env, program.key)]
        steps = int(program.timing["iterations"]) * cfg.batch_size
        results.append({"env": program.env, "seeds": [plan.runs[i]["seed"] for i in program.index],
                        "config": {k: getattr(cfg, k) for k in ("num_envs", "num_steps", "num_minibatches",
                                                                "num_epochs", "hidden_sizes")},
                        "env_steps_trained": steps,
                        "train_seconds": round(program.timing["compile_s"] + program.timing["train_s"], 1),
                        "policies": policies, "trained_minus_random_ball_progress": paired})
        rows = [[name, *(f"{r[k]['mean']:.{d}f} ± {r[k]['sem']:.{d}f}"
                         for k, d in (("ball_progress", 3), ("scored", 2), ("fell", 2), ("length", 1), ("return", 1)))]
                for name, r in policies.items()]
        md += [f"## soccer: {program.env}", "",
               f"PPO trained {steps} env steps per run in {results[-1]['train_seconds']} s (compiles included); "
               f"{episodes} evaluation episodes per policy and run, the same starts for each; mean ± standard "
               "error over episodes.", "",
               *md_table(["policy", "ball brought nearer the goal (m / episode)", "goal rate", "fell", "length",
                          "return"], rows), "",
               f"Trained − random, paired per start: {paired['mean']:.3f} ± {paired['sem']:.3f} m.", ""]
    record = {"episodes": episodes, "hparams": {**plan.preset.hparams, "others": "defaults"},
              "machine": _machine(), "versions": library_versions(),
              "evaluation_seconds": round(time.perf_counter() - t0, 1), "programs": results}
    write_atomic(Path(folder) / "result.json", strict_json(record, indent=2) + "\n")
    text = "\n".join(md)
    write_atomic(Path(folder) / "result.md", text)
    return "\n" + text


SWEEP = Sweep(
    name="soccer",
    description=("PPO on a soccer task, then paired episodes of the trained, random and untrained policy: "
                 "ball progress, goals, falls, length, return (result.md)"),
    variants=lambda grid: [Variant("PPO", {})],
    swept=(),
    config=CONFIG,
    evaluate=evaluate,
    play_sums=SUMS,
    presets={
        "quick": Preset(description="soccer_walker2d, 1 seed, 98,304 steps (32 envs × 32 steps × 96), 32 episodes",
                        envs=("soccer_walker2d",), seeds=1, steps=STEPS, hparams=HPARAMS),
        "humanoid": Preset(description="soccer_humanoid, as quick; it needs far more steps (a GPU)",
                           envs=("soccer_humanoid",), seeds=1, steps=STEPS, hparams=HPARAMS),
        "humanoid_fast": Preset(description="soccer_humanoid_fast (its body on cheaper physics), as quick",
                                envs=("soccer_humanoid_fast",), seeds=1, steps=STEPS, hparams=HPARAMS),
        "tiny": Preset(description="soccer_walker2d, 4 envs × 4 steps, 2 iterations, 2 episodes of at most 50 "
                                   "steps: a smoke test",
                       envs=("soccer_walker2d",), seeds=1, steps=32,
                       config={"num_envs": 4, "num_steps": 4, "max_episode_steps": 50},
                       hparams=HPARAMS, options={"episodes": 2}),
    })
