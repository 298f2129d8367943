"""What the training program is made of, and how much of its compile the episode-start draw costs.

    python -m benchmarks.compile_parts [--env brax_ant] [--envs 16] [--tries 2] [--out DIR]

Prints the size (lines of StableHLO text) of the task's step, of its reset, of
`EpisodeWrapper.refresh` (the once-per-rollout draw of each env's next start: one task
reset), of `init` and `run` at Brax's Ant config from `benchmarks.throughput` (--envs envs,
4 minibatches), and for the `brax_*` tasks that reset by kinematics only, of Brax's own reset.
Then times, each in a fresh Python process and alternating, lowering and compiling `run` as
it is (`with`), with every reset by the full forward pass (`forward`: Brax's `mjx.forward`
for the `brax_*` tasks; Gymnasium's mj_forward for ppo_jax's MJX
tasks, whose `reset_pass` it overrides), and with `refresh` replaced by the identity
(`without`: every episode would restart from the start drawn at init, as Brax's
AutoResetWrapper does; not a mode of the library, only a measure of what the draw costs),
and with Brax's evaluation protocol compiled in after every iteration (`evaluation`:
`Config.eval_every=1`, 128 envs, 1000 steps, as `time_to_score` runs it; the sizes also
give `run` with it). Those compile `brax_config` for one run; the last three modes compile
`time_to_score`'s own program step by step: `brax_like_norm` for one run (`norm`), vmapped
over 3 seeds (`norm_seeds`), and that with the evaluation (`norm_seeds_evaluation`).
The sizes and the tries' seconds go to `<out>/compile_parts.json`; figures in docs/performance.md.
"""
from __future__ import annotations

import sys
import time

from benchmarks import fresh


EVALUATION = dict(eval_every=1, eval_envs=128, eval_steps=1000)  # time_to_score's, Brax's protocol
SEEDS = 3  # the seeds time_to_score's main row vmaps
MODES = ("with", "forward", "without", "evaluation", "norm", "norm_seeds", "norm_seeds_evaluation")


def _trainer(env: str, num_envs: int, evaluation: bool = False, variant: str = "brax_config"):
    import jax

    from benchmarks import throughput
    from ppo_jax import make_trainer

    cfg, hp = throughput.small_brax_ant(env, num_envs, variant, num_minibatches=4, **(EVALUATION if evaluation else {}))
    trainer = make_trainer(cfg)
    return trainer, hp, jax.eval_shape(trainer.init, jax.random.key(0), hp)


def _lower_seeds(trainer, hp, seeds: int):
    """`run` vmapped over `seeds` runs, lowered as time_to_score compiles it (2 iterations)."""
    import jax
    import numpy as np

    from ppo_jax import stack

    hps = stack([hp] * seeds)
    keys = jax.vmap(jax.random.key)(np.arange(seeds, dtype=np.uint32))
    state = jax.eval_shape(jax.vmap(trainer.init), keys, hps)
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None)), static_argnums=2, donate_argnums=0)
    return run.lower(state, hps, 2)


def sizes(env: str, num_envs: int) -> dict:
    import jax
    import jax.numpy as jnp

    import envs
    import envs.brax_mjx

    lines = lambda lowered: len(lowered.as_text().splitlines())
    trainer, hp, state = _trainer(env, num_envs)
    wrapped = envs.make(env)
    task = wrapped.env
    s = jax.eval_shape(wrapped.reset, jax.random.key(0))
    inner = jax.eval_shape(task.reset, jax.random.key(0))
    out = {"step": lines(jax.jit(task.step).lower(inner, jnp.zeros(wrapped.action_size))),
           "reset": lines(jax.jit(task.reset).lower(jax.random.key(0))),
           "refresh": lines(jax.jit(wrapped.refresh).lower(s)),
           "init": lines(jax.jit(trainer.init).lower(jax.random.key(0), hp)),
           "run": lines(jax.jit(trainer.run, static_argnums=2).lower(state, hp, 2))}
    evaluated, hp, state = _trainer(env, num_envs, evaluation=True)
    out["run with evaluation"] = lines(jax.jit(evaluated.run, static_argnums=2).lower(state, hp, 2))
    norm, hp, state = _trainer(env, num_envs, variant="brax_like_norm")
    out["run, brax_like_norm"] = lines(jax.jit(norm.run, static_argnums=2).lower(state, hp, 2))
    out[f"run, brax_like_norm, {SEEDS} seeds"] = lines(_lower_seeds(norm, hp, SEEDS))
    norm, hp, _ = _trainer(env, num_envs, evaluation=True, variant="brax_like_norm")
    out[f"run, brax_like_norm, {SEEDS} seeds, with evaluation"] = lines(_lower_seeds(norm, hp, SEEDS))
    if getattr(task, "kinematic_reset", False):
        full = envs.brax_mjx.BraxEnv(task.name, full_reset=True)
        out["reset by Brax's forward"] = lines(jax.jit(full.reset).lower(jax.random.key(0)))
    return out


def one(mode: str, env: str, num_envs: int) -> float:
    import jax

    import envs.brax_mjx
    import envs.mujoco_base
    import envs.wrappers

    if mode == "without":
        envs.wrappers.EpisodeWrapper.refresh = lambda self, state: state
    if mode == "forward":
        envs.brax_mjx.KINEMATIC_RESET = ()
        init = envs.mujoco_base.MjxTask.__init__

        def forward_init(self, *args, **kwargs):
            init(self, *args, **kwargs)
            self.reset_pass = "forward"
        envs.mujoco_base.MjxTask.__init__ = forward_init
    variant = "brax_like_norm" if mode.startswith("norm") else "brax_config"
    trainer, hp, state = _trainer(env, num_envs, evaluation=mode.endswith("evaluation"), variant=variant)
    t = time.perf_counter()
    if mode.startswith("norm_seeds"):
        _lower_seeds(trainer, hp, SEEDS).compile()
    else:
        jax.jit(trainer.run, static_argnums=2).lower(state, hp, 2).compile()
    return time.perf_counter() - t


def _print_sizes(env: str, num_envs: int) -> dict:
    out = sizes(env, num_envs)
    print("StableHLO lines:", out, flush=True)
    return out


def describe(mode: str, seconds: float) -> str:
    what = {"with": "the start draw as it is", "forward": "every reset by the full forward pass",
            "without": "no start draw", "evaluation": "the start draw and an evaluation every iteration",
            "norm": "brax_like_norm, one run", "norm_seeds": f"brax_like_norm, {SEEDS} seeds vmapped",
            "norm_seeds_evaluation": f"brax_like_norm, {SEEDS} seeds vmapped, with the evaluation"}[mode]
    return f"{mode:8s} {what}: lower + compile run {seconds:.1f} s"


if __name__ == "__main__":
    sys.exit(fresh.main("benchmarks.compile_parts", __doc__, MODES, one, describe,
                        before=_print_sizes))
