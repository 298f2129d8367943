"""One run over several devices: its envs split along an "envs" mesh axis, Brax's way.

`make_sharded_trainer(config, mesh)` runs `make_trainer(config, axis_name)`'s iterations
inside `jax.shard_map`: each of the D devices steps num_envs/D envs, and every mean over the
batch is taken over all devices (`pmean`): the observation and return statistics, the
advantage normalization, the gradients, the early-stopping KL and the logged metrics. The
run is the one-device run of the same Config.

Minibatches: each iteration the rollout's samples are gathered onto every device, every
device draws the permutation one device draws, and device d steps on the d-th of D equal
slices of each minibatch; the pmean of the slices' mean gradients is the minibatch's mean
gradient. So the sharded run equals one device's up to the order of float32 sums (D partial
sums added instead of one sum): about 1e-7 relative in one step, compounded by training;
tests/test_multi_device.py allows rtol 1e-4, atol 1e-6 over 3 iterations
(docs/architecture.md). The cost is an all-gather of the batch per iteration, and each
device holds the whole batch (not the env states, which stay split).
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from ppo_jax.config import Config, HParams
from ppo_jax.train import Trainer, make_trainer
from ppo_jax.types import TrainState

AXIS = "envs"


class ShardedTrainer(NamedTuple):
    """Pure functions of one run over `mesh`; jit them. `init(key, hp)` is the one-device
    init with the env states placed over the devices; `run(state, hp, n)` does n iterations
    (metrics [n], the same on every device); `train(key, hp)` all of them."""

    config: Config
    mesh: Mesh
    trainer: Trainer
    init: Callable[[jax.Array, HParams], TrainState]
    run: Callable[..., tuple[TrainState, dict]]
    train: Callable[[jax.Array, HParams], tuple[TrainState, dict]]


def envs_mesh(devices=None) -> Mesh:
    """A one-axis Mesh named "envs" over `devices` (default: every visible device)."""
    return Mesh(np.asarray(jax.devices() if devices is None else list(devices)), (AXIS,))


def check(config: Config, num_devices: int) -> Config:
    """Raise ValueError naming the bad value when `config` cannot be split over `num_devices`."""
    config.validate()
    if config.num_envs % num_devices:
        raise ValueError(f"Config.num_envs={config.num_envs} does not split evenly over {num_devices} "
                         f"devices; allowed: a multiple of {num_devices}")
    per_device = config.num_steps * (config.num_envs // num_devices)
    if per_device % config.num_minibatches:
        raise ValueError(
            f"Config.num_minibatches={config.num_minibatches} does not divide the per-device batch of "
            f"num_steps × num_envs/devices = {config.num_steps} × {config.num_envs // num_devices} = "
            f"{per_device}; allowed: a divisor of {per_device}")
    if config.gae_unroll and (per_device // config.gae_unroll) % config.num_minibatches:
        raise ValueError(
            f"Config.num_minibatches={config.num_minibatches} does not divide the per-device "
            f"{per_device // config.gae_unroll} unrolls of gae_unroll={config.gae_unroll} steps over "
            f"{num_devices} devices; allowed: a divisor of {per_device // config.gae_unroll}")
    return config


def state_layout(spec_of_envs, spec_of_rest) -> TrainState:
    """A TrainState-shaped prefix: `spec_of_envs` for env_state and returns, `spec_of_rest` elsewhere."""
    rest = spec_of_rest
    return TrainState(params=rest, opt_state=rest, outer_state=rest, env_state=spec_of_envs,
                      obs_stats=rest, return_stats=rest, returns=spec_of_envs, beta=rest, key=rest,
                      iteration=rest)


def make_sharded_trainer(config: Config, mesh: Mesh) -> ShardedTrainer:
    """Build the run of `config` split over `mesh`'s "envs" axis (checked here, before any compile)."""
    if AXIS not in mesh.axis_names:
        raise ValueError(f"the mesh has axes {mesh.axis_names}; a sharded run needs one named {AXIS!r}")
    check(config, mesh.shape[AXIS])
    trainer = make_trainer(config, axis_name=AXIS)
    specs = state_layout(P(AXIS), P())
    placed = state_layout(NamedSharding(mesh, P(AXIS)), NamedSharding(mesh, P()))

    def init(key, hp):
        return jax.lax.with_sharding_constraint(trainer.init(key, hp), placed)

    def run(state, hp, num_iterations: int):
        part = jax.shard_map(lambda s, h: trainer.run(s, h, num_iterations), mesh=mesh,
                             in_specs=(specs, P()), out_specs=(specs, P()), check_vma=False)
        return part(state, hp)

    def train(key, hp):
        return run(init(key, hp), hp, config.num_iterations)

    return ShardedTrainer(config, mesh, trainer, init, run, train)


def make_train_sharded(config: Config, mesh: Mesh):
    """The pure `train(key, hparams) -> (TrainState, metrics)` of one run split over `mesh`."""
    return make_sharded_trainer(config, mesh).train
