"""The named types that flow between the training modules."""
from __future__ import annotations

from typing import Any

import jax
from flax import struct


@struct.dataclass
class Transition:
    """One rollout step of every env; each field [T, B, ...] after the scan.

    obs: the raw observation; dist: the behaviour policy's distribution parameters; action:
    the unclipped sample; disc_return: the running discounted return after this step (for
    reward scaling); final_obs: the observation really reached
    (before an auto-reset); done_return/done_length describe an episode that ended here.
    """

    obs: jax.Array
    action: jax.Array
    log_prob: jax.Array
    dist: Any
    reward: jax.Array
    disc_return: jax.Array
    termination: jax.Array
    truncation: jax.Array
    final_obs: jax.Array
    done_return: jax.Array
    done_length: jax.Array


@struct.dataclass
class Batch:
    """Flattened training data, [N, ...]: what one loss evaluation sees (obs normalized)."""

    obs: jax.Array
    action: jax.Array
    log_prob: jax.Array
    dist: Any
    value: jax.Array
    advantage: jax.Array
    target: jax.Array


@struct.dataclass
class Unrolls:
    """Training data cut into unrolls of U consecutive steps of one env, [N, U, ...] (obs
    normalized), for the loss that recomputes GAE with the critic being trained
    (`Config.gae_unroll`).

    value: the rollout critic's V(obs); reward: as the loss sees it (scaled); final_value: the
    rollout critic's V of the observation reached at each step, bootstrapping truncations before
    an unroll's last step; boot_obs [N, obs]: the observation reached after the last step.
    """

    obs: jax.Array
    action: jax.Array
    log_prob: jax.Array
    dist: Any
    value: jax.Array
    reward: jax.Array
    termination: jax.Array
    truncation: jax.Array
    final_value: jax.Array
    boot_obs: jax.Array


@struct.dataclass
class TrainState:
    """Everything that changes during training.

    params: {"actor", "critic"} (and "shared"); opt_state: {"policy", "value"} Adam states;
    outer_state: the outer optimizer's state; env_state: the vmapped EnvState [num_envs];
    obs_stats: RunningStats of raw observations [obs_size]; return_stats: RunningStats of the
    discounted return (reward scaling); returns: float32 [num_envs] running discounted
    returns; beta: the KL-penalty coefficient; iteration: int32 [].
    """

    params: Any
    opt_state: Any
    outer_state: Any
    env_state: Any
    obs_stats: Any
    return_stats: Any
    returns: jax.Array
    beta: jax.Array
    key: jax.Array
    iteration: jax.Array
