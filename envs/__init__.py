"""Environment registry: `envs.make(name)` returns a task wrapped with its time limit.

Names are case-insensitive; each task has a short name and, where the dynamics follow a
Gymnasium task, its Gymnasium id. `brax_*` are Brax's own MJX tasks, as Brax defines them
(they differ from Gymnasium's in observations and rewards).
"""
from __future__ import annotations

import importlib.metadata
import os


def _cpu_loop_emitter():
    """Ask XLA's CPU compiler for its loop emitter instead of its fusion emitters, unless
    XLA_FLAGS already names `xla_cpu_use_fusion_emitters` (set it to true to opt out).

    Under jaxlib 0.10 the fusion emitters make MJX's forward kinematics of deep body trees far
    dearer (they seem to recompute each level inside the fused loops of the levels below it):
    45 to 61 ms against 0.7 ms for the 10-deep trees of Pusher, Thrower and Striker, whose steps
    slowed hundreds of times over (`benchmarks/kinematic_chain.py`; README, Environments).
    XLA reads the flag when JAX starts its first backend, so it takes effect only where `envs`
    (or ppo_jax, which imports it) is imported before any JAX array is made; it concerns the CPU
    compiler only. Other jaxlib versions are left alone: XLA aborts on a flag it does not know, and
    jaxlib 0.11.2 does not know this one.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_use_fusion_emitters" in flags:
        return
    try:
        version = tuple(int(part) for part in importlib.metadata.version("jaxlib").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return
    if version == (0, 10):
        os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_use_fusion_emitters=false".strip()


_cpu_loop_emitter()

from envs.core import Env, EnvState  # noqa: E402  (after the flag: importing may start JAX)
from envs.wrappers import EpisodeWrapper


def _module(module, cls_name, *args):
    """A lazy constructor: envs.<module>.<cls_name>(*args, **options), imported only when built."""
    def build(**options):
        import importlib
        return getattr(importlib.import_module(f"envs.{module}"), cls_name)(*args, **options)
    return build


# short name -> (constructor, Gymnasium id or None, physics backend)
_REGISTRY = {
    "cartpole": (_module("classic", "CartPole"), "CartPole-v1", "jax"),
    "pendulum": (_module("classic", "Pendulum"), "Pendulum-v1", "jax"),
    "mountaincar_continuous": (_module("classic", "MountainCarContinuous"), "MountainCarContinuous-v0", "jax"),
    "acrobot": (_module("discrete", "Acrobot"), "Acrobot-v1", "jax"),
    "minatar_breakout": (_module("gymnax_adapter", "GymnaxEnv", "Breakout-MinAtar"), "Breakout-MinAtar", "jax"),
    "minatar_asterix": (_module("gymnax_adapter", "GymnaxEnv", "Asterix-MinAtar"), "Asterix-MinAtar", "jax"),
    "minatar_freeway": (_module("gymnax_adapter", "GymnaxEnv", "Freeway-MinAtar"), "Freeway-MinAtar", "jax"),
    "minatar_space_invaders": (_module("gymnax_adapter", "GymnaxEnv", "SpaceInvaders-MinAtar"), "SpaceInvaders-MinAtar", "jax"),
    "halfcheetah": (_module("locomotion", "HalfCheetah"), "HalfCheetah-v5", "mjx"),
    "hopper": (_module("locomotion", "Hopper"), "Hopper-v5", "mjx"),
    "walker2d": (_module("locomotion", "Walker2d"), "Walker2d-v5", "mjx"),
    "swimmer": (_module("locomotion", "Swimmer"), "Swimmer-v5", "mjx"),
    "ant": (_module("locomotion", "Ant"), "Ant-v5", "mjx"),
    "humanoid": (_module("locomotion", "Humanoid"), "Humanoid-v5", "mjx"),
    "reacher": (_module("manipulation", "Reacher"), "Reacher-v5", "mjx"),
    "pusher": (_module("manipulation", "Pusher"), "Pusher-v5", "mjx"),
    "thrower": (_module("manipulation", "Thrower"), "Thrower-v2", "mjx"),
    "striker": (_module("manipulation", "Striker"), "Striker-v2", "mjx"),
    "inverted_pendulum": (_module("pendulums", "InvertedPendulum"), "InvertedPendulum-v5", "mjx"),
    "inverted_double_pendulum": (_module("pendulums", "InvertedDoublePendulum"), "InvertedDoublePendulum-v5", "mjx"),
    "soccer_walker2d": (_module("soccer", "SoccerWalker2d"), None, "mjx"),
    "soccer_humanoid": (_module("soccer", "SoccerHumanoid"), None, "mjx"),
    "soccer_humanoid_fast": (_module("soccer", "SoccerHumanoidFast"), None, "mjx"),
    "brax_ant": (_module("brax_mjx", "BraxEnv", "ant"), None, "mjx"),
    "brax_halfcheetah": (_module("brax_mjx", "BraxEnv", "halfcheetah"), None, "mjx"),
    "brax_hopper": (_module("brax_mjx", "BraxEnv", "hopper"), None, "mjx"),
    "brax_humanoid": (_module("brax_mjx", "BraxEnv", "humanoid"), None, "mjx"),
    "brax_inverted_pendulum": (_module("brax_mjx", "BraxEnv", "inverted_pendulum"), None, "mjx"),
    "brax_walker2d": (_module("brax_mjx", "BraxEnv", "walker2d"), None, "mjx"),
}
_ALIASES = {gym_id.lower(): short for short, (_, gym_id, _) in _REGISTRY.items() if gym_id}


def names() -> list[str]:
    """Every known name: short names first, then Gymnasium ids."""
    return sorted(_REGISTRY) + sorted(g for _, g, _ in _REGISTRY.values() if g)


def canonical(name: str) -> str:
    """The short name of `name`; raises ValueError listing the known names."""
    key = name.lower()
    key = _ALIASES.get(key, key)
    if key not in _REGISTRY:
        raise ValueError(f"unknown env {name!r}; known envs: {', '.join(names())}")
    return key


def backend(name: str) -> str:
    """'jax' for pure-JAX tasks, 'mjx' for MuJoCo MJX tasks."""
    return _REGISTRY[canonical(name)][2]


def make(name: str, max_episode_steps: int | None = None, **options) -> EpisodeWrapper:
    """The task `name` with its time limit (the task's default unless given); `options` go to
    the task's constructor (an MJX task's mjOption fields and `linesearch`, say)."""
    task = _REGISTRY[canonical(name)][0](**options)
    return EpisodeWrapper(task, max_episode_steps or task.max_episode_steps)


__all__ = ["Env", "EnvState", "EpisodeWrapper", "make", "names", "canonical", "backend"]
