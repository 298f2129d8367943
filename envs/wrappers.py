"""Episode bookkeeping, in one place: time limit, auto-reset and episode statistics."""
from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.core import Env, EnvState


STAT_KEYS = ("final_obs", "episode_return", "episode_length", "done_return", "done_length")
NEXT_START = "next_start"  # info key: the state the next episode starts from (obs, inner, info)
_OWN_KEYS = (*STAT_KEYS, NEXT_START)  # the wrapper's info keys, hidden from the task's step


def _where(cond, a, b):
    return jax.tree.map(lambda x, y: jnp.where(cond, x, y), a, b)


class EpisodeWrapper:
    """Adds a time limit, auto-reset and episode statistics to a task.

    Auto-reset does not call the task's `reset` at every step (for an MJX task a reset costs
    about as much as a step: it ran for every env at every step, then was thrown away where no
    episode ended). Each env instead carries the start of its next episode in
    `info["next_start"]`, drawn by `reset` and redrawn by `refresh` (the rollout calls it once
    per rollout): an episode that ends starts the next one from there. Every start is still a
    draw from the task's reset distribution; an env that ends two episodes between two
    refreshes starts both from the same state.

    The task's own `step` reports termination only. After `step`, `info` holds:
      final_obs       the observation the step really reached (before any reset): bootstrap
                      from it when the episode was truncated;
      episode_return  the return so far of the episode now running (0 right after a reset);
      episode_length  its length so far;
      done_return     the return of the episode that ended at this step (0 if none ended);
      done_length     its length (0 if none ended);
      next_start      {"obs", "inner", "info"}: where the next episode starts (see above).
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

    def _start(self, key: jax.Array) -> dict:
        s = self.env.reset(key)
        return {"obs": s.obs, "inner": s.inner, "info": s.info}

    def reset(self, key: jax.Array) -> EnvState:
        task_key, next_key, key = jax.random.split(key, 3)
        s = self.env.reset(task_key)
        z = jnp.zeros((), jnp.float32)
        return s.replace(info={**s.info, **self._stats(s.obs, z, z, z, z), NEXT_START: self._start(next_key)},
                         key=key)

    def refresh(self, state: EnvState) -> EnvState:
        """Draw a new start for the env's next episode (one task reset); the episode running goes on."""
        key, next_key = jax.random.split(state.key)
        return state.replace(info={**state.info, NEXT_START: self._start(next_key)}, key=key)

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        task_info = {k: v for k, v in state.info.items() if k not in _OWN_KEYS}
        s = self.env.step(state.replace(info=task_info), action)
        ret = state.info["episode_return"] + s.reward
        length = state.info["episode_length"] + 1.0
        termination = s.termination.astype(jnp.float32)
        truncation = jnp.where(termination > 0, 0.0, (length >= self.max_episode_steps).astype(jnp.float32))
        done = (termination + truncation) > 0

        start = state.info[NEXT_START]
        obs = jnp.where(done, start["obs"], s.obs)
        inner = _where(done, start["inner"], s.inner)
        info = {**_where(done, start["info"], s.info),
                **self._stats(s.obs, jnp.where(done, 0.0, ret), jnp.where(done, 0.0, length),
                              jnp.where(done, ret, 0.0), jnp.where(done, length, 0.0)),
                NEXT_START: start}
        return s.replace(obs=obs, inner=inner, info=info, termination=termination,
                         truncation=truncation, key=s.key)
