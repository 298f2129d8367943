"""Episode bookkeeping, in one place: time limit, auto-reset and episode statistics."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.core import Env, EnvState


STAT_KEYS = ("final_obs", "episode_return", "episode_length", "done_return", "done_length")


def _where(cond, a, b):
    return jax.tree.map(lambda x, y: jnp.where(cond, x, y), a, b)


class EpisodeWrapper:
    """Adds a time limit, auto-reset and episode statistics to a task.

    The task's own `step` reports termination only. After `step`, `info` holds:
      final_obs       the observation the step really reached (before any reset): bootstrap
                      from it when the episode was truncated;
      episode_return  the return so far of the episode now running (0 right after a reset);
      episode_length  its length so far;
      done_return     the return of the episode that ended at this step (0 if none ended);
      done_length     its length (0 if none ended).
    `obs` is the first observation of a new episode wherever termination or truncation is 1.
    """

    def __init__(self, env: Env, max_episode_steps: int):
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.env = env
        self.max_episode_steps = int(max_episode_steps)

    def __getattr__(self, name):
        return getattr(self.env, name)

    @staticmethod
    def _stats(*values):
        return dict(zip(STAT_KEYS, values))

    def reset(self, key: jax.Array) -> EnvState:
        task_key, key = jax.random.split(key)
        s = self.env.reset(task_key)
        z = jnp.zeros((), jnp.float32)
        return s.replace(info={**s.info, **self._stats(s.obs, z, z, z, z)}, key=key)

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        key, reset_key = jax.random.split(state.key)
        task_info = {k: v for k, v in state.info.items() if k not in STAT_KEYS}
        s = self.env.step(state.replace(info=task_info, key=key), action)
        ret = state.info["episode_return"] + s.reward
        length = state.info["episode_length"] + 1.0
        termination = s.termination.astype(jnp.float32)
        truncation = jnp.where(termination > 0, 0.0, (length >= self.max_episode_steps).astype(jnp.float32))
        done = (termination + truncation) > 0

        fresh = self.env.reset(reset_key)
        obs = jnp.where(done, fresh.obs, s.obs)
        inner = _where(done, fresh.inner, s.inner)
        info = {**_where(done, fresh.info, s.info),
                **self._stats(s.obs, jnp.where(done, 0.0, ret), jnp.where(done, 0.0, length),
                              jnp.where(done, ret, 0.0), jnp.where(done, length, 0.0))}
        return s.replace(obs=obs, inner=inner, info=info, termination=termination,
                         truncation=truncation, key=s.key)
