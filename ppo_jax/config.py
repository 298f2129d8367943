"""The two configuration types.

`Config` is static and hashable: everything that changes a shape or the program's structure.
`HParams` is a pytree of arrays that may be traced, so `jax.vmap` sweeps it; switches that
change no shape are 0/1 floats here. Defaults are the PPO paper's MuJoCo settings
(Schulman et al. 2017, Table 3) with a batch of 64 envs × 32 steps = 2048.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

OUTER_SCHEDULES = ("constant", "exponential", "linear", "cosine")
OUTER_PARAMS = ("all", "actor", "critic", "none")
KL_ESTIMATORS = ("analytic", "k1", "k3")
ACTION_DISTS = ("gaussian", "tanh_gaussian")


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
    physics: str = "faithful"  # an MJX task's physics profile: "faithful" or "fast" (envs.make)
    outer_schedule: str = "exponential"  # sigma_k; exponential with decay 1 is constant
    outer_nesterov: bool = False
    outer_params: str = "all"  # which networks the outer step applies to ("none": plain PPO)
    kl_estimator: str = "analytic"  # KL(π_old‖π) for early stopping, the penalty and logs
    tail_every: int = 0  # heavy-tail diagnostics every this many iterations (0: off)
    tail_samples: int = 64  # per-sample gradients the diagnostics take from a minibatch
    robust_grads: bool = False  # per-sample gradients at every step, so HParams.gmom can pick GMOM
    gmom_blocks: int = 8
    gmom_iterations: int = 100  # Weiszfeld iterations
    eval_every: int = 0  # a deterministic evaluation every this many iterations (0: off)
    eval_envs: int = 128  # episodes of each evaluation, one per fresh env
    eval_steps: int | None = None  # an evaluation episode's step cap; None: the training's time limit
    sde_every: int = 0  # gSDE: exploration noise weights redrawn every this many rollout steps (0: white noise)
    # continuous policy: "gaussian" (state-independent std, sample clipped to the control range) or
    # "tanh_gaussian" (Brax PPO's: state-dependent std, squashed by tanh onto the range; `networks`)
    action_dist: str = "gaussian"
    # 0: GAE once per iteration over the rollout; U > 0: Brax PPO's, recomputed in the loss with the
    # critic being trained over unrolls of U steps, which the minibatches take whole (`train`)
    gae_unroll: int = 0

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
        if self.physics != "faithful":
            envs.check_physics(self.env, self.physics)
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
        if not isinstance(self.tail_every, (int, np.integer)) or self.tail_every < 0:
            raise ValueError(f"Config.tail_every must be a whole number >= 0 (0: off), got {self.tail_every!r}")
        for name, least in (("eval_every", 0), ("eval_envs", 1), ("sde_every", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise ValueError(f"Config.{name} must be a whole number >= {least}, got {value!r}")
        if self.eval_steps is not None and (isinstance(self.eval_steps, bool)
                                            or not isinstance(self.eval_steps, (int, np.integer))
                                            or self.eval_steps < 1):
            raise ValueError(f"Config.eval_steps must be a whole number >= 1 or None (the time limit), "
                             f"got {self.eval_steps!r}")
        if self.tail_every and not 8 <= self.tail_samples <= self.minibatch_size:
            raise ValueError(f"Config.tail_samples={self.tail_samples!r} must be in [8, {self.minibatch_size}] "
                             f"(the minibatch size) when the diagnostics are on")
        if self.robust_grads and not 1 <= self.gmom_blocks <= self.minibatch_size:
            raise ValueError(f"Config.gmom_blocks={self.gmom_blocks!r} must be in [1, {self.minibatch_size}] "
                             f"(the minibatch size)")
        if self.robust_grads and self.gmom_iterations < 1:
            raise ValueError(f"Config.gmom_iterations must be >= 1, got {self.gmom_iterations!r}")
        if isinstance(self.gae_unroll, bool) or not isinstance(self.gae_unroll, (int, np.integer)) \
                or self.gae_unroll < 0:
            raise ValueError(f"Config.gae_unroll must be a whole number >= 0 (0: off), got {self.gae_unroll!r}")
        if self.gae_unroll:
            unrolls = self.batch_size // self.gae_unroll
            if self.num_steps % self.gae_unroll or unrolls % self.num_minibatches:
                raise ValueError(
                    f"Config.gae_unroll={self.gae_unroll} must divide num_steps={self.num_steps}, and "
                    f"num_minibatches={self.num_minibatches} the number of unrolls num_envs × num_steps / "
                    f"gae_unroll; allowed: a divisor of {self.num_steps} that leaves a multiple of "
                    f"{self.num_minibatches} unrolls")
            if self.robust_grads or self.tail_every:
                raise ValueError("Config.gae_unroll cannot be combined with robust_grads or tail_every (their "
                                 "per-sample gradients are per transition); allowed: gae_unroll=0")
        if self.action_dist == "tanh_gaussian" and self.sde_every:
            raise ValueError(f"Config.action_dist='tanh_gaussian' cannot be combined with gSDE "
                             f"(sde_every={self.sde_every}); allowed: sde_every=0, or action_dist='gaussian'")
        for name, allowed in (("outer_schedule", OUTER_SCHEDULES), ("outer_params", OUTER_PARAMS),
                              ("kl_estimator", KL_ESTIMATORS), ("action_dist", ACTION_DISTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"Config.{name}={getattr(self, name)!r} is not one of {allowed}")
        return self


class Field(NamedTuple):
    """One hyperparameter: its default, a check on concrete values, what is allowed, its meaning,
    and whether inf is a setting (written None in JSON)."""

    name: str
    default: float
    check: Callable[[np.ndarray], np.ndarray]
    allowed: str
    meaning: str
    inf_ok: bool = False


def _switch(name: str, default: float, meaning: str) -> Field:
    return Field(name, default, lambda v: (v == 0) | (v == 1), "0 or 1", meaning)


def _epochs_ok(v):
    return np.isposinf(v) | ((v >= 1) & (v == np.round(v)))


# The one list of HParams fields, in field order: the dataclass, its defaults, validation and
# the docstring below are all derived from it.
FIELDS: tuple[Field, ...] = (
    Field("lr", 3e-4, lambda v: v > 0, "> 0", "Adam step size α_π of the policy (and a shared torso)"),
    Field("lr_critic", 3e-4, lambda v: v > 0, "> 0", "Adam step size α_v of the value network"),
    _switch("anneal_lr", 1.0, "1: both step sizes decay linearly to 0 over training (per iteration)"),
    Field("epochs", np.inf, _epochs_ok,
          "a whole number >= 1 and <= Config.num_epochs, or inf (every epoch the program runs)",
          "the epoch budget K; the program runs Config.num_epochs epochs and masks those from K on", inf_ok=True),
    Field("clip_eps", 0.2, lambda v: v >= 0, ">= 0", "the ratio clip ε"),
    _switch("clip_surrogate", 1.0, "0 turns the clipped surrogate into r·A"),
    Field("gamma", 0.99, lambda v: (v >= 0) & (v <= 1), "in [0, 1]", "the discount γ"),
    Field("gae_lambda", 0.95, lambda v: (v >= 0) & (v <= 1), "in [0, 1]", "GAE λ"),
    Field("vf_coef", 0.5, lambda v: v >= 0, ">= 0", "value-loss coefficient"),
    Field("ent_coef", 0.0, lambda v: v >= 0, ">= 0", "entropy coefficient"),
    _switch("clip_grad", 1.0, "1: gradients clipped to a global norm of max_grad_norm"),
    Field("max_grad_norm", 0.5, lambda v: v > 0, "> 0", "the global gradient norm clip_grad clips to"),
    _switch("clip_value", 0.0, "1: value loss clipped to ±clip_eps around the old value"),
    _switch("norm_adv", 1.0, "1: advantages normalized per minibatch"),
    _switch("norm_obs", 0.0, "1: observations normalized by running mean/var, clipped to ±obs_clip"),
    Field("obs_clip", 10.0, lambda v: v > 0, "> 0, or inf (off)",
          "normalized observations clipped to ±obs_clip; inf: unclipped, as Brax PPO's", inf_ok=True),
    _switch("obs_stats_first", 0.0, "1: the losses see the observation statistics updated with this "
            "rollout, as Brax PPO's (0: the rollout's own, so the log-ratio starts at 0)"),
    _switch("scale_reward", 0.0, "1: rewards divided by the running std of the discounted return, ±10"),
    Field("reward_scale", 1.0, lambda v: v > 0, "> 0",
          "rewards multiplied by this constant (after scale_reward), as Brax's reward_scaling"),
    _switch("ortho_init", 1.0, "1: orthogonal init (0: flax's LeCun normal)"),
    _switch("tanh", 1.0, "1: tanh hidden activations (0: ReLU)"),
    _switch("silu", 0.0, "1: SiLU hidden activations, as Brax's networks (overrides tanh)"),
    Field("kl_mode", 0.0, lambda v: (v == 0) | (v == 1) | (v == 2),
          "0 (none), 1 (KLE-Stop) or 2 (KLE-Rollback)", "KL early stopping: 0 none, 1 KLE-Stop, 2 KLE-Rollback"),
    Field("kl_target", 0.015, lambda v: v > 0, "> 0", "the early-stopping threshold d_target"),
    Field("kl_coef", 0.0, lambda v: v >= 0, ">= 0", "the KL penalty's initial coefficient β0"),
    _switch("kl_adaptive", 0.0, "1: β adapted after each iteration toward kl_adaptive_target"),
    Field("kl_adaptive_target", 0.01, lambda v: v > 0, "> 0", "the adaptive penalty's d_targ"),
    Field("outer_lr", 1.0, lambda v: v > 0, "> 0", "the outer step size σ0"),
    Field("outer_decay", 1.0, lambda v: v > 0, "> 0", "σ_k = σ0·decay^k (exponential schedule)"),
    Field("outer_lr_end", 0.0, lambda v: v >= 0, ">= 0", "the final σ of the linear and cosine schedules"),
    Field("outer_momentum", 0.0, lambda v: (v >= 0) & (v < 1), "in [0, 1)", "momentum of the outer step"),
    _switch("gmom", 0.0, "1: minibatch gradients aggregated by GMOM (needs Config.robust_grads)"),
    Field("log_std_init", 0.0, np.isfinite, "a finite number",
          "the Gaussian policy's initial log-std (with Config.sde_every: of gSDE's noise weights)"),
    Field("adv_clip", np.inf, lambda v: v > 0, "> 0, or inf (off)",
          "advantages (after normalization) clipped to ±adv_clip; inf: off", inf_ok=True),
    Field("adam_eps", 1e-5, lambda v: v > 0, "> 0", "Adam's ε of both optimizers (Brax PPO's: optax's 1e-8)"),
    _switch("trunc_bootstrap", 1.0, "1: a truncated step bootstrapped from V(final obs); 0: its δ zeroed, "
            "as Brax PPO's, so it adds nothing to the losses"),
    _switch("next_target", 0.0, "1: the advantage r_t + γ·target_{t+1} − V_t from the next step's λ-return, "
            "as Brax PPO's (0: GAE's)"),
)
_BY_NAME = {f.name: f for f in FIELDS}


def _docstring() -> str:
    width = max(len(f.name) for f in FIELDS)
    lines = [f"  {f.name:<{width}}  {f.default:<6g}  {f.meaning}" for f in FIELDS]
    return ("Traced hyperparameters; each a float32 array (scalar, or [runs] when stacked).\n\n"
            "Switches are 0/1; they change no shape, so an ablation of all of them is one program.\n"
            "Fields, their defaults and meanings:\n" + "\n".join(lines) + "\n\n"
            "In `to_json`, and in `make`, None stands for inf: `epochs: null` means every epoch the\n"
            "program runs.\n")


def _decode(name: str, value):
    """`value` with None read as inf, for the fields where inf is a setting (per run when a list)."""
    if not _BY_NAME[name].inf_ok:
        if value is None or (isinstance(value, (list, tuple)) and None in value):
            inf_fields = [f.name for f in FIELDS if f.inf_ok]
            raise ValueError(f"HParams.{name}=None is not allowed; None (inf) is for {inf_fields} only")
        return value
    if value is None:
        return np.inf
    if isinstance(value, (list, tuple)):
        return [np.inf if v is None else v for v in value]
    return value


@struct.dataclass
class HParams:
    # Fields from FIELDS, in order; each a jax.Array.
    __annotations__ = {f.name: "jax.Array" for f in FIELDS}
    __doc__ = _docstring()

    @classmethod
    def make(cls, **values) -> "HParams":
        """Defaults overridden by `values`, as float32 arrays; unknown names raise.

        None (or None in a list of per-run values) stands for inf where inf is a setting
        (epochs, adv_clip, obs_clip).
        """
        unknown = sorted(set(values) - set(_BY_NAME))
        static = [k for k in unknown if k in {f.name for f in dataclasses.fields(Config)}]
        if static:
            raise ValueError(f"{static} are Config fields (static), not hyperparameters; set them on "
                             "Config (on the command line: --config NAME=VALUE)")
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {unknown}; known: {list(_BY_NAME)}")
        merged = {f.name: f.default for f in FIELDS} | {k: _decode(k, v) for k, v in values.items()}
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
        if config is not None and not config.robust_grads and np.any(np.asarray(self.gmom) > 0):
            raise ValueError("HParams.gmom=1 needs per-sample gradients: set Config.robust_grads=True")
        for f in FIELDS:
            value = np.asarray(getattr(self, f.name))
            bad = ~np.asarray(f.check(value)) | np.isnan(value)
            if np.any(bad):
                where = f" (run {int(np.flatnonzero(bad)[0])})" if value.ndim else ""
                raise ValueError(f"HParams.{f.name}={float(value[bad].ravel()[0]):.6g}{where} is not allowed; "
                                 f"{f.name} must be {f.allowed}")
        return self

    def to_json(self) -> dict:
        """{name: float, or a list of floats when stacked}, with non-finite values as None.

        JSON has no inf: `epochs: null` means every epoch the program runs; `make(**d)` reads
        it back.
        """
        def encode(x):
            x = float(x)
            return x if np.isfinite(x) else None

        out = {}
        for f in FIELDS:
            value = np.asarray(getattr(self, f.name))
            out[f.name] = encode(value) if value.ndim == 0 else [encode(x) for x in value.ravel()]
        return out


def stack(hparams: list[HParams]) -> HParams:
    """Stack runs' HParams along a new leading axis, for `jax.vmap`."""
    return jax.tree.map(lambda *xs: jnp.stack(xs), *hparams)
