"""The two configuration types.

`Config` is static and hashable: everything that changes a shape or the program's structure.
`HParams` is a pytree of arrays that may be traced, so `jax.vmap` sweeps it; switches that
change no shape are 0/1 floats here. Defaults are the PPO paper's MuJoCo settings
(Schulman et al. 2017, Table 3) with a batch of 64 envs × 32 steps = 2048.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

OUTER_SCHEDULES = ("constant", "exponential", "linear", "cosine")
OUTER_PARAMS = ("all", "actor", "critic", "none")
KL_ESTIMATORS = ("analytic", "k1", "k3")


@dataclasses.dataclass(frozen=True)
class Config:
    """Static settings of one compiled training program."""

    env: str = "cartpole"
    num_envs: int = 64
    num_steps: int = 32  # rollout length per env per iteration
    num_minibatches: int = 32
    num_epochs: int = 10  # the largest epoch budget; HParams.epochs masks down to K
    total_env_steps: int = 1_000_000
    hidden_sizes: tuple[int, ...] = (64, 64)
    critic_hidden_sizes: tuple[int, ...] | None = None  # None: hidden_sizes (separate networks only)
    shared_network: bool = False  # one torso with policy and value heads
    max_episode_steps: int | None = None  # None: the task's own limit
    outer_schedule: str = "exponential"  # sigma_k; exponential with decay 1 is constant
    outer_nesterov: bool = False
    outer_params: str = "all"  # which networks the outer step applies to ("none": plain PPO)
    kl_estimator: str = "analytic"  # KL(π_old‖π) for early stopping, the penalty and logs

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def minibatch_size(self) -> int:
        return self.batch_size // self.num_minibatches

    @property
    def num_iterations(self) -> int:
        return self.total_env_steps // self.batch_size

    def replace(self, **changes) -> "Config":
        return dataclasses.replace(self, **changes)

    def validate(self) -> "Config":
        """Raise ValueError naming the bad field and what is allowed; return self."""
        import envs

        envs.canonical(self.env)
        for name in ("num_envs", "num_steps", "num_minibatches", "num_epochs", "total_env_steps"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"Config.{name} must be a positive integer, got {value!r}")
        if self.batch_size % self.num_minibatches:
            raise ValueError(
                f"Config.num_minibatches={self.num_minibatches} does not divide the batch of "
                f"num_envs × num_steps = {self.num_envs} × {self.num_steps} = {self.batch_size}; "
                f"allowed: a divisor of {self.batch_size}")
        if self.num_iterations < 1:
            raise ValueError(f"Config.total_env_steps={self.total_env_steps} is less than one batch "
                             f"({self.batch_size} env steps)")
        if not self.hidden_sizes or any(int(h) < 1 for h in self.hidden_sizes):
            raise ValueError(f"Config.hidden_sizes must be positive widths, got {self.hidden_sizes!r}")
        if self.critic_hidden_sizes is not None:
            if not self.critic_hidden_sizes or any(int(h) < 1 for h in self.critic_hidden_sizes):
                raise ValueError("Config.critic_hidden_sizes must be positive widths or None, got "
                                 f"{self.critic_hidden_sizes!r}")
            if self.shared_network:
                raise ValueError("Config.critic_hidden_sizes needs separate networks; with "
                                 "shared_network=True the critic is a head on the shared torso")
        for name, allowed in (("outer_schedule", OUTER_SCHEDULES), ("outer_params", OUTER_PARAMS),
                              ("kl_estimator", KL_ESTIMATORS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"Config.{name}={getattr(self, name)!r} is not one of {allowed}")
        return self


_SWITCH = (lambda v: (v == 0) | (v == 1), "0 or 1")

# name -> (default, check on the concrete value, what is allowed)
_HPARAM_SPEC: dict[str, tuple[float, Any, str]] = {
    "lr": (3e-4, lambda v: v > 0, "> 0"),
    "lr_critic": (3e-4, lambda v: v > 0, "> 0"),
    "anneal_lr": (1.0, *_SWITCH),
    "epochs": (np.inf, lambda v: np.isposinf(v) | ((v >= 1) & (v == np.round(v))),
               "a whole number >= 1 and <= Config.num_epochs, or inf (every epoch the program runs)"),
    "clip_eps": (0.2, lambda v: v >= 0, ">= 0"),
    "clip_surrogate": (1.0, *_SWITCH),
    "gamma": (0.99, lambda v: (v >= 0) & (v <= 1), "in [0, 1]"),
    "gae_lambda": (0.95, lambda v: (v >= 0) & (v <= 1), "in [0, 1]"),
    "vf_coef": (0.5, lambda v: v >= 0, ">= 0"),
    "ent_coef": (0.0, lambda v: v >= 0, ">= 0"),
    "clip_grad": (1.0, *_SWITCH),
    "max_grad_norm": (0.5, lambda v: v > 0, "> 0"),
    "clip_value": (0.0, *_SWITCH),
    "norm_adv": (1.0, *_SWITCH),
    "norm_obs": (0.0, *_SWITCH),
    "scale_reward": (0.0, *_SWITCH),
    "ortho_init": (1.0, *_SWITCH),
    "tanh": (1.0, *_SWITCH),
    "kl_mode": (0.0, lambda v: (v == 0) | (v == 1) | (v == 2), "0 (none), 1 (KLE-Stop) or 2 (KLE-Rollback)"),
    "kl_target": (0.015, lambda v: v > 0, "> 0"),
    "kl_coef": (0.0, lambda v: v >= 0, ">= 0"),
    "kl_adaptive": (0.0, *_SWITCH),
    "kl_adaptive_target": (0.01, lambda v: v > 0, "> 0"),
    "outer_lr": (1.0, lambda v: v > 0, "> 0"),
    "outer_decay": (1.0, lambda v: v > 0, "> 0"),
    "outer_lr_end": (0.0, lambda v: v >= 0, ">= 0"),
    "outer_momentum": (0.0, lambda v: (v >= 0) & (v < 1), "in [0, 1)"),
}


@struct.dataclass
class HParams:
    """Traced hyperparameters; each a float32 array (scalar, or [runs] when stacked).

    Switches are 0/1; they change no shape, so an ablation of all of them is one program.
      lr, lr_critic        Adam step sizes α_π (policy, and a shared torso) and α_v (value)
      anneal_lr            1: both decay linearly to 0 over training (per iteration)
      epochs               the epoch budget K; the program runs Config.num_epochs epochs and
                           masks those from K on; inf (default): all of them
      clip_eps, clip_surrogate   ratio clip ε; 0 turns the clipped surrogate into r·A
      gamma, gae_lambda    discount and GAE λ
      vf_coef, ent_coef    value-loss and entropy coefficients
      clip_grad, max_grad_norm   global gradient-norm clipping switch and norm
      clip_value           1: value loss clipped to ±clip_eps around the old value
      norm_adv             1: advantages normalized per minibatch
      norm_obs             1: observations normalized by running mean/var, clipped to ±10
      scale_reward         1: rewards divided by the running std of the discounted return, ±10
      ortho_init, tanh     1: orthogonal init; 1: tanh hidden activations (0: ReLU)
      kl_mode, kl_target   0 none, 1 KLE-Stop, 2 KLE-Rollback; the threshold d_target
      kl_coef, kl_adaptive, kl_adaptive_target   KL penalty β0, 1 for adaptive β, its d_targ
      outer_lr, outer_decay, outer_lr_end, outer_momentum   σ0, σ_k = σ0·decay^k (exponential
                           schedule), the final σ of the linear/cosine schedules, momentum
    """

    lr: jax.Array
    lr_critic: jax.Array
    anneal_lr: jax.Array
    epochs: jax.Array
    clip_eps: jax.Array
    clip_surrogate: jax.Array
    gamma: jax.Array
    gae_lambda: jax.Array
    vf_coef: jax.Array
    ent_coef: jax.Array
    clip_grad: jax.Array
    max_grad_norm: jax.Array
    clip_value: jax.Array
    norm_adv: jax.Array
    norm_obs: jax.Array
    scale_reward: jax.Array
    ortho_init: jax.Array
    tanh: jax.Array
    kl_mode: jax.Array
    kl_target: jax.Array
    kl_coef: jax.Array
    kl_adaptive: jax.Array
    kl_adaptive_target: jax.Array
    outer_lr: jax.Array
    outer_decay: jax.Array
    outer_lr_end: jax.Array
    outer_momentum: jax.Array

    @classmethod
    def make(cls, **values) -> "HParams":
        """Defaults overridden by `values`, as float32 arrays; unknown names raise."""
        fields = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(values) - set(fields))
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {unknown}; known: {fields}")
        merged = {name: _HPARAM_SPEC[name][0] for name in fields} | values
        return cls(**{k: jnp.asarray(v, jnp.float32) for k, v in merged.items()})

    def validate(self, config: Config | None = None) -> "HParams":
        """Raise ValueError on a bad concrete value (per run when stacked); return self.

        With `config`, also checks the epoch budget against Config.num_epochs.
        """
        finite = np.asarray(self.epochs)[np.isfinite(self.epochs)]
        if config is not None and np.any(finite > config.num_epochs):
            raise ValueError(f"HParams.epochs={float(np.max(finite)):g} exceeds Config.num_epochs="
                             f"{config.num_epochs}, the most epochs the program runs; raise "
                             f"Config.num_epochs (static) to at least the largest epoch budget")
        for f in dataclasses.fields(self):
            value = np.asarray(getattr(self, f.name))
            _, ok, allowed = _HPARAM_SPEC[f.name]
            bad = ~np.asarray(ok(value)) | np.isnan(value)
            if np.any(bad):
                where = f" (run {int(np.flatnonzero(bad)[0])})" if value.ndim else ""
                raise ValueError(f"HParams.{f.name}={float(value[bad].ravel()[0]):.6g}{where} is not allowed; "
                                 f"{f.name} must be {allowed}")
        return self


def stack(hparams: list[HParams]) -> HParams:
    """Stack runs' HParams along a new leading axis, for `jax.vmap`."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *hparams)
