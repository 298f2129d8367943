"""Brax's MJX locomotion tasks behind the `envs` API.

Brax's own wrappers are not used: `EpisodeWrapper` adds the time limit and auto-reset, so
termination and truncation stay apart. Brax's `done` is a termination (the body fell).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.core import EnvState, new_state


class BraxEnv:
    """Adapter for `brax.envs.get_environment(name, backend="mjx")`."""

    discrete = False
    action_low, action_high = -1.0, 1.0
    max_episode_steps = 1000

    def __init__(self, name: str, **kwargs):
        from brax import envs as brax_envs  # imported here: MuJoCo's import is slow

        self.name = name
        self.env = brax_envs.get_environment(name, backend="mjx", **kwargs)
        # Brax's `observation_size` runs a reset eagerly, one compiled op at a time: 26 s (Hopper)
        # and 42 s (Humanoid) on a 2-core CPU (not measured on a GPU); the shape alone compiles nothing.
        self.observation_size = int(jax.eval_shape(self.env.reset, jax.random.PRNGKey(0)).obs.shape[-1])
        self.action_size = int(self.env.action_size)

    def reset(self, key) -> EnvState:
        s = self.env.reset(key)
        return new_state(s.obs, s, key)

    def step(self, state: EnvState, action) -> EnvState:
        s = self.env.step(state.inner, action)
        return state.replace(obs=s.obs, inner=s, reward=s.reward.astype(jnp.float32),
                             termination=s.done.astype(jnp.float32))
