"""What the training program is made of, and how much of its compile the episode-start draw costs.

    python benchmarks/compile_parts.py [--env brax_ant] [--envs 16] [--tries 2]

Prints the size (lines of StableHLO text) of the task's step, of its reset, of
`EpisodeWrapper.refresh` (the once-per-rollout draw of each env's next start: one task
reset), of `init` and `run` at Brax's Ant config from `throughput.py` (--envs envs,
4 minibatches), and for the `brax_*` tasks that reset by kinematics only, of Brax's own reset.
Then times, each in a fresh Python process and alternating, lowering and compiling `run` as
it is (`with`), with every reset by the full forward pass (`forward`: Brax's `mjx.forward`
for the `brax_*` tasks, the library before f422ed0; Gymnasium's mj_forward for ppo_jax's MJX
tasks, whose `reset_pass` it overrides), and with `refresh` replaced by the identity
(`without`: every episode would restart from the start drawn at init, as Brax's
AutoResetWrapper does; not a mode of the library, only a measure of what the draw costs).

2-core CPU, jax 0.10.2, 2026-12-17, defaults, code at f422ed0 (4 min in all):
step 7,266 lines, reset 4,015 (Brax's 7,242), refresh 4,120, init 10,057, run 16,984.
Lower + compile of run: with the draw 17.9 and 19.1 s, by Brax's forward 20.6 and 21.8 s,
without it 14.8 and 15.5 s. (On 2026-12-15, de3a64a, before the kinematic reset: with the
draw 21.1 and 21.6 s, without 16.4 and 17.0 s.)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))  # throughput, fresh_ab: scripts beside this one
import fresh_ab  # noqa: E402


def _trainer(env: str, num_envs: int):
    import jax

    import throughput
    from ppo_jax import make_trainer

    cfg, hp = throughput.small_brax_ant(env, num_envs, num_minibatches=4)
    trainer = make_trainer(cfg)
    return trainer, hp, jax.eval_shape(trainer.init, jax.random.key(0), hp)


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
    trainer, hp, state = _trainer(env, num_envs)
    t = time.perf_counter()
    jax.jit(trainer.run, static_argnums=2).lower(state, hp, 2).compile()
    return time.perf_counter() - t


def describe(mode: str, seconds: float) -> str:
    what = {"with": "the start draw as it is", "forward": "every reset by the full forward pass",
            "without": "no start draw"}[mode]
    return f"{mode:8s} {what}: lower + compile run {seconds:.1f} s"


if __name__ == "__main__":
    fresh_ab.main(__file__, __doc__, ("with", "forward", "without"), one, describe,
                  before=lambda env, n: print("StableHLO lines:", sizes(env, n), flush=True))
