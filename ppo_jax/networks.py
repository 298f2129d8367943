"""Actor and critic networks and the policy distributions they parameterize.

Parameters are a dict of named parts: separate networks {"actor", "critic"}; a shared
torso {"shared", "actor", "critic"} where "actor" and "critic" are then linear heads. Three
switches are traced hyperparameters: `tanh` (1: tanh hidden activations, 0: ReLU), `silu`
(1: SiLU, over either) and `ortho_init` (1: orthogonal init, gains √2 hidden, 0.01 policy head, 1 value head; 0: flax's
default LeCun-normal init). Observations are normalized before they reach these functions.

With `sde=True` (generalized state-dependent exploration, gSDE: Raffin, Kober and Stulp,
CoRL 2021) the exploration noise is ε(s) = z(s)·W: z(s) the actor's last hidden features
[L] (gradient stopped), W [L, d] noise weights drawn N(0, σ²) and held for several steps
(`ppo_jax.rollout`). Given s, ε(s) is Gaussian with variance Σ_l z_l(s)²σ_ld², so the
policy's dist is (mean, log-std(s)) and log_prob, entropy and kl hold unchanged; the learned
"log_std" is log σ [L, d].

With `squash=True` (Brax PPO's distribution) the policy is a tanh-squashed Gaussian: the actor's
head gives the mean and, for each action dimension, a std softplus(·) + MIN_STD that depends on
the state. The stored action is the Gaussian's sample u; the env gets tanh(u) mapped onto its
control range (`physics_action`). The ratio and the KL of two squashed policies are those of
their Gaussians (tanh's Jacobian cancels), so log_prob and kl hold unchanged; only the entropy
needs the Jacobian (`squashed_entropy`).
"""
from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_batching import sequential_vmap

POLICY_PARTS = ("shared", "actor")  # what the policy's optimizer and KL early stopping act on
VALUE_PARTS = ("critic",)


def orthogonal(gain):
    """flax's orthogonal initializer for a kernel of `shape`, computed one matrix at a time
    when vmapped (`sequential_vmap`: each QR a batch of 1, run inline by the LAPACK kernel).

    Why: batched CPU QRs can deadlock XLA's intra-op thread pool (docs/performance.md).
    """
    init = nn.initializers.orthogonal(gain)

    def kernel_init(key, shape, dtype=jnp.float32):
        return sequential_vmap(lambda k: init(k, shape, dtype))(key)

    return kernel_init


class MLP(nn.Module):
    """Dense layers of `hidden_sizes` with the traced activation switch, then a linear head of
    `out_size` (0: none) initialized with gain `head_gain`; `orthogonal` picks the init."""

    hidden_sizes: Sequence[int]
    out_size: int
    head_gain: float
    orthogonal: bool

    def _init(self, gain):
        return orthogonal(gain) if self.orthogonal else nn.initializers.lecun_normal()

    @nn.compact
    def __call__(self, x, tanh, silu=0.0, features=False):
        """The output [..., out_size]; with `features`, (output, last hidden layer [..., width])."""
        for width in self.hidden_sizes:
            x = nn.Dense(width, kernel_init=self._init(np.sqrt(2)))(x)
            x = jnp.where(silu > 0, nn.silu(x), jnp.where(tanh > 0, nn.tanh(x), nn.relu(x)))
        hidden = x
        if self.out_size:
            x = nn.Dense(self.out_size, kernel_init=self._init(self.head_gain))(x)
        return (x, hidden) if features else x


class Networks:
    """init(key, obs, hp) -> params; policy(params, obs, hp) -> dist; value(params, obs, hp) -> [...].

    dist: logits [..., n] (discrete) or (mean, log_std) [..., d] each, log-std a learned
    state-independent vector starting at hp.log_std_init; with `sde`, log-std(s) of gSDE's
    noise (the module docstring) and `explore` gives the noise itself; with `squash`, the
    pre-tanh Gaussian's, log-std(s) from the head (hp.log_std_init does not apply).
    """

    def __init__(self, hidden_sizes, action_size: int, discrete: bool, shared: bool,
                 critic_hidden_sizes=None, sde: bool = False, squash: bool = False):
        if (sde or squash) and discrete:
            raise ValueError(f"{'gSDE (Config.sde_every > 0)' if sde else 'Config.action_dist=tanh_gaussian'} "
                             "needs a continuous action space; this task's actions are discrete")
        if sde and squash:
            raise ValueError("gSDE (Config.sde_every > 0) explores with a Gaussian; "
                             "Config.action_dist=tanh_gaussian cannot be combined with it")
        self.discrete, self.shared, self.action_size, self.sde = discrete, shared, action_size, sde
        self.squash = squash
        head = 2 * action_size if squash else action_size
        self.sde_features = int(hidden_sizes[-1]) if hidden_sizes else 0  # L, gSDE's feature count
        self._nets = {}
        for ortho in (True, False):
            if shared:
                torso = MLP(hidden_sizes, 0, 1.0, ortho)
                actor = MLP((), head, 0.01, ortho)
                critic = MLP((), 1, 1.0, ortho)
            else:
                torso = None
                actor = MLP(hidden_sizes, head, 0.01, ortho)
                critic = MLP(critic_hidden_sizes or hidden_sizes, 1, 1.0, ortho)
            self._nets[ortho] = (torso, actor, critic)

    def init(self, key, obs, hp):
        def build(ortho):
            torso, actor, critic = self._nets[ortho]
            k_torso, k_actor, k_critic = jax.random.split(key, 3)
            params = {}
            feats = obs
            if torso is not None:
                params["shared"] = torso.init(k_torso, obs, hp.tanh, hp.silu)
                feats = torso.apply(params["shared"], obs, hp.tanh, hp.silu)
            params["actor"] = actor.init(k_actor, feats, hp.tanh, hp.silu)
            if not (self.discrete or self.squash):
                shape = (self.sde_features, self.action_size) if self.sde else (self.action_size,)
                params["actor"]["log_std"] = jnp.zeros(shape, jnp.float32) + hp.log_std_init
            params["critic"] = critic.init(k_critic, feats, hp.tanh, hp.silu)
            return params

        ortho, lecun = build(True), build(False)
        return jax.tree.map(lambda a, b: jnp.where(hp.ortho_init > 0, a, b), ortho, lecun)

    def _features(self, params, obs, hp):
        torso = self._nets[True][0]
        return obs if torso is None else torso.apply(params["shared"], obs, hp.tanh, hp.silu)

    def _head(self, part, params, feats, hp, features=False):
        net = self._nets[True][1 if part == "actor" else 2]
        p = {k: v for k, v in params[part].items() if k != "log_std"}
        return net.apply(p, feats, hp.tanh, hp.silu, features)

    def _sde(self, params, obs, hp):
        """gSDE's (mean [..., d], z(s) [..., L] with its gradient stopped)."""
        feats = self._features(params, obs, hp)
        mean, hidden = self._head("actor", params, feats, hp, features=True)
        return mean, jax.lax.stop_gradient(feats if self.shared else hidden)

    def policy(self, params, obs, hp):
        if self.sde:
            mean, z = self._sde(params, obs, hp)
            return mean, sde_log_std(z, params["actor"]["log_std"])
        out = self._head("actor", params, self._features(params, obs, hp), hp)
        if self.discrete:
            return out
        if self.squash:
            mean, raw_std = jnp.split(out, 2, axis=-1)
            return mean, jnp.log(jax.nn.softplus(raw_std) + MIN_STD)
        return out, jnp.broadcast_to(params["actor"]["log_std"], out.shape)

    def explore(self, params, obs, hp, weights):
        """gSDE's (dist, noise [B, d]) for obs [B, obs_size] and standard-normal noise weights
        [B, L, d], one matrix per env; the action is dist's mean + noise."""
        mean, z = self._sde(params, obs, hp)
        log_std = params["actor"]["log_std"]
        noise = jnp.einsum("bl,bld->bd", z, weights * jnp.exp(log_std))
        return (mean, sde_log_std(z, log_std)), noise

    def value(self, params, obs, hp):
        return self._head("critic", params, self._features(params, obs, hp), hp)[..., 0]


# Distributions. `dist` is the policy's output: logits, or a (mean, log_std) pair.

MIN_STD = 1e-3  # the squashed policy's least std, Brax PPO's
SDE_EPS = 1e-6  # added to gSDE's variance, so that log-std(s) is finite where z(s) = 0


def sde_log_std(z, log_sigma):
    """log-std [..., d] of gSDE's noise z·W, W_ld ~ N(0, exp(log_sigma)²): ½·log(Σ_l z_l²σ_ld² + ε).

    z [..., L] features, log_sigma [L, d].
    """
    return 0.5 * jnp.log(jnp.square(z) @ jnp.exp(2.0 * log_sigma) + SDE_EPS)


def sde_weights(key, rows: int, shape, axis_name: str | None = None):
    """Standard-normal noise weights [rows, *shape], one matrix per env; with `axis_name`, this
    device's share of the draw one device makes for all envs (as `sample`)."""
    if axis_name is None:
        return jax.random.normal(key, (rows, *shape))
    total = rows * jax.lax.axis_size(axis_name)
    full = jax.random.normal(key, (total, *shape))
    return jax.lax.dynamic_slice_in_dim(full, jax.lax.axis_index(axis_name) * rows, rows)


def sample(dist, key, discrete: bool, axis_name: str | None = None):
    """An action per row of `dist` ([B, ...] parameters) -> [B] (discrete) or [B, d].

    With `axis_name`, `dist` holds this device's share of the envs along that mesh axis, and
    the actions are the share of the draw one device makes for all envs with the same key.
    """
    if axis_name is not None:
        rows = jax.tree.leaves(dist)[0].shape[0]
        start = jax.lax.axis_index(axis_name) * rows
        total = rows * jax.lax.axis_size(axis_name)
        full = jax.tree.map(lambda x: jax.lax.dynamic_update_slice_in_dim(
            jnp.zeros((total,) + x.shape[1:], x.dtype), x, start, 0), dist)
        return jax.lax.dynamic_slice_in_dim(sample(full, key, discrete), start, rows)
    if discrete:
        return jax.random.categorical(key, dist)
    mean, log_std = dist
    return mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)


def log_prob(dist, action, discrete: bool):
    if discrete:
        logp = jax.nn.log_softmax(dist)
        return jnp.take_along_axis(logp, action[..., None].astype(jnp.int32), axis=-1)[..., 0]
    mean, log_std = dist
    z = (action - mean) / jnp.exp(log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * jnp.log(2 * jnp.pi), axis=-1)


def entropy(dist, discrete: bool):
    if discrete:
        logp = jax.nn.log_softmax(dist)
        return -jnp.sum(jnp.exp(logp) * logp, axis=-1)
    _, log_std = dist
    return jnp.sum(log_std + 0.5 * (1.0 + jnp.log(2 * jnp.pi)), axis=-1)


def tanh_log_det(u):
    """log |d tanh(u)/du| = log(1 − tanh²u), elementwise, written stably: 2(log 2 − u − softplus(−2u))."""
    return 2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u))


def squashed_entropy(dist, noise):
    """A one-sample estimate of the tanh-squashed Gaussian's entropy, [...]: the Gaussian's plus
    Σ_d log |d tanh/du| at the reparameterized sample u = mean + std·noise (noise [..., d]
    standard normal), so that its gradient reaches the mean and the std."""
    mean, log_std = dist
    return entropy(dist, False) + jnp.sum(tanh_log_det(mean + jnp.exp(log_std) * noise), axis=-1)


def physics_action(action, low, high, squash: bool):
    """The env's action for a continuous policy sample [..., d]: tanh(action) mapped onto
    [low, high] where `squash`, else the sample clipped to [low, high]."""
    if squash:
        return low + (jnp.tanh(action) + 1.0) * (0.5 * (high - low))
    return jnp.clip(action, low, high)


def kl(old, new, discrete: bool):
    """Analytic KL(old ‖ new) per state, [...]."""
    if discrete:
        lp_old, lp_new = jax.nn.log_softmax(old), jax.nn.log_softmax(new)
        return jnp.sum(jnp.exp(lp_old) * (lp_old - lp_new), axis=-1)
    (m0, s0), (m1, s1) = old, new
    return jnp.sum(s1 - s0 + (jnp.exp(2 * s0) + (m0 - m1) ** 2) / (2 * jnp.exp(2 * s1)) - 0.5, axis=-1)
