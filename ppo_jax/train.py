"""`make_train(config) -> train(key, hparams) -> (state, metrics)`, pure and vmappable.

One iteration: roll out the policy, compute GAE, run the inner epochs to get θ*, then take
the outer step from θ toward θ*. `jax.jit(jax.vmap(train))(keys, hparams)` runs a grid of
(seed × hyperparameter point) as one program.

Normalization (baselines' VecNormalize, both switches traced): observation statistics stay
fixed during a rollout, the policy and value see clip((obs − mean)/std, ±10) with them, and
after the rollout they absorb its raw observations; rewards are divided by the std of the
running discounted return, whose statistics absorb the rollout's returns first.

With `Config.sde_every`, the rollout explores by gSDE (`networks`, `rollout`) instead of
white Gaussian noise; HParams.log_std_init starts the log-std (of gSDE's noise weights).

With `Config.gae_unroll` = U, the batch is cut into unrolls of U steps that the minibatches
take whole, and the loss recomputes GAE over each with the critic being trained, bootstrapped
after its last step (Brax PPO's advantage); the iteration's own GAE then only feeds the logs.

With `Config.eval_every`, every eval_every-th iteration ends with a deterministic evaluation
of the updated policy (`evaluation.play` on `eval_envs` fresh envs), logged as `eval_return`
and `eval_length` (NaN on the other iterations); its key is folded from the updated state's,
so the training's numbers are the same with it on or off, and `Trainer.evaluate` on the state
an iteration returns plays the same episodes outside the program.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

import envs
from ppo_jax import advantages, evaluation, heavy_tails, inner, losses, normalize, outer
from ppo_jax.config import Config, HParams
from ppo_jax.networks import POLICY_PARTS, VALUE_PARTS, Networks, log_prob
from ppo_jax.rollout import rollout
from ppo_jax.types import Batch, TrainState, Unrolls

_OUTER_PARTS = {"all": POLICY_PARTS + VALUE_PARTS, "actor": POLICY_PARTS, "critic": VALUE_PARTS, "none": ()}


class Trainer(NamedTuple):
    """Pure functions of one Config. `run(state, hp, n)` does n iterations; `train` all of them.
    `run(state, hp, n, start)`: the same, given state.iteration as an unbatched int32 `start` (vmap
    it with in_axes None), so that the iterations whose diagnostics or evaluation are not due skip
    them under vmap instead of computing and dropping them; the numbers are the same.

    `policy(state, obs, hp)` is the trained policy's distribution for raw observations, with
    the state's normalizer statistics; `greedy(state, obs, hp)` its deterministic action as the
    env takes it (what evaluation plays). `evaluate(state, hp)` is the in-program evaluation on
    its own: {"eval_return", "eval_length"} of the state's policy, by the key the program uses
    after the iteration that returned `state` (only its params, obs_stats and key are read).
    """

    config: Config
    env: envs.EpisodeWrapper
    networks: Networks
    init: Callable[[jax.Array, HParams], TrainState]
    step: Callable[[TrainState, HParams], tuple[TrainState, dict]]
    run: Callable[..., tuple[TrainState, dict]]
    train: Callable[[jax.Array, HParams], tuple[TrainState, dict]]
    policy: Callable
    greedy: Callable
    evaluate: Callable[[TrainState, HParams], dict]


def adapt_beta(beta, kl, target):
    """PPO's adaptive KL coefficient: β/2 if KL < target/1.5, 2β if KL > 1.5·target."""
    return jnp.where(kl < target / 1.5, beta / 2.0, jnp.where(kl > target * 1.5, beta * 2.0, beta))


def tail_metrics(per_epoch: dict, adv, rewards, values) -> dict:
    """The heavy-tail metrics of one iteration: `tail_<stat>` from the first epoch (on-policy),
    `tail_<stat>_e<k>` from epoch k ≥ 1 (off-policy), and the kurtosis of the batch's
    advantages by sign, rewards and value estimates ([T, B] each)."""
    out = {}
    for name, v in per_epoch.items():
        out[f"tail_{name}"] = v[0]
        out |= {f"tail_{name}_e{k}": v[k] for k in range(1, v.shape[0])}
    return out | {"tail_adv_pos_kurtosis": heavy_tails.kurtosis(adv, where=adv > 0),
                  "tail_adv_neg_kurtosis": heavy_tails.kurtosis(adv, where=adv < 0),
                  "tail_reward_kurtosis": heavy_tails.kurtosis(rewards),
                  "tail_value_kurtosis": heavy_tails.kurtosis(values)}


def _explained_variance(values, targets, axis_name=None):
    if axis_name is None:
        return 1.0 - jnp.var(targets - values) / (jnp.var(targets) + 1e-8)

    def var(x):
        mean = jax.lax.pmean(x.mean(), axis_name)
        return jax.lax.pmean(jnp.mean((x - mean) ** 2), axis_name)

    return 1.0 - var(targets - values) / (var(targets) + 1e-8)


def cut_unrolls(u: Unrolls, length: int) -> Unrolls:
    """Time-major [T, B, ...] columns -> [B·T/length, length, ...] unrolls, env-major; boot_obs
    keeps the observation reached after each unroll's last step, [B·T/length, obs]."""
    def cut(x):
        t, b = x.shape[:2]
        x = x.reshape((t // length, length, b) + x.shape[2:])
        return jnp.moveaxis(x, 2, 0).reshape((b * (t // length), length) + x.shape[3:])

    cut_u = jax.tree.map(cut, u.replace(boot_obs=None))
    return cut_u.replace(boot_obs=cut(u.boot_obs)[:, -1])


def make_trainer(config: Config, axis_name: str | None = None) -> Trainer:
    """Build the pure training functions for `config` (validated here, before any compile).

    axis_name: `step` and `run` are then one device's part of a run whose envs are split
    evenly over that mesh axis (`ppo_jax.multi_device` calls them inside `shard_map`): the
    state's env_state and returns hold this device's envs, everything else is the same on
    every device, and the metrics are those of all envs. `init` stays the whole run's.
    """
    config.validate()
    env = envs.make(config.env, config.max_episode_steps, **envs.physics_options(config.physics))
    nets = Networks(config.hidden_sizes, env.action_size, env.discrete, config.shared_network,
                    config.critic_hidden_sizes, sde=config.sde_every > 0,
                    squash=config.action_dist == "tanh_gaussian")
    if config.gae_unroll:
        loss_fn = inner.make_loss_fn(nets, config.kl_estimator, axis_name, unrolls=True)
    else:  # the three-argument call a replacement loss (notebooks/your_own_variant.ipynb) implements
        loss_fn = inner.make_loss_fn(nets, config.kl_estimator, axis_name)
    log_ratio_fn = inner.make_log_ratio_fn(nets)
    n_iter = config.num_iterations

    def schedule(hp):
        return outer.sigma_schedule(config.outer_schedule, hp, n_iter)

    def outer_tx(sigma, hp):
        return outer.sgd(sigma, hp, config.outer_nesterov)

    def outer_part(params):
        return {k: params[k] for k in _OUTER_PARTS[config.outer_params] if k in params}

    def init(key, hp):
        k_net, k_env, key = jax.random.split(key, 3)
        params = nets.init(k_net, jnp.zeros((env.observation_size,), jnp.float32), hp)
        env_state = jax.vmap(env.reset)(jax.random.split(k_env, config.num_envs))
        return TrainState(params=params, opt_state=inner.init_opt_state(params, hp),
                          outer_state=outer_tx(schedule(hp), hp).init(outer_part(params)), env_state=env_state,
                          obs_stats=normalize.RunningStats.zeros((env.observation_size,)),
                          return_stats=normalize.RunningStats.zeros(),
                          returns=jnp.zeros((config.num_envs,), jnp.float32),
                          beta=jnp.asarray(hp.kl_coef, jnp.float32), key=key,
                          iteration=jnp.zeros((), jnp.int32))

    def policy(state, obs, hp):
        return nets.policy(state.params, normalize.normalize(state.obs_stats, obs, hp.norm_obs, hp.obs_clip), hp)

    def greedy(state, obs, hp):
        return evaluation.greedy_action(policy(state, obs, hp), env.discrete, env.action_low, env.action_high,
                                        nets.squash)

    eval_steps = config.eval_steps or env.max_episode_steps

    def evaluate(state, hp, due=True):
        played = evaluation.play(env.env, eval_steps, lambda obs: greedy(state, obs, hp),
                                 evaluation.eval_key(state.key), config.eval_envs, run=due)
        return {"eval_return": jnp.where(due, played.returns.mean(), jnp.nan),
                "eval_length": jnp.where(due, played.lengths.mean(), jnp.nan)}

    def total(x):
        return x if axis_name is None else jax.lax.psum(x, axis_name)

    def mean(x):
        return x if axis_name is None else jax.lax.pmean(x, axis_name)

    def gather(x):
        """[T, b] of this device's envs -> [T, num_envs] of all, in the envs' order."""
        return x if axis_name is None else jax.lax.all_gather(x, axis_name, axis=1, tiled=True)

    def step(state: TrainState, hp, now=None):
        """One iteration. now: state.iteration as an unbatched int32 where the caller has it (`run`'s
        `start`), so that under vmap the diagnostics and the evaluation that are not due are branches
        skipped, not selects computed and dropped."""
        now = state.iteration if now is None else now
        key, k_roll, k_update = jax.random.split(state.key, 3)
        params = state.params
        norm = lambda x: normalize.normalize(state.obs_stats, x, hp.norm_obs, hp.obs_clip)
        if config.sde_every:
            act = lambda obs, weights: nets.explore(params, norm(obs), hp, weights)
        else:
            act = lambda obs: nets.policy(params, norm(obs), hp)
        (env_state, returns), traj = rollout(
            env, act, state.env_state, state.returns, k_roll, config.num_steps, hp.gamma, axis_name,
            config.sde_every, (nets.sde_features, env.action_size), nets.squash)
        obs_stats = normalize.update(state.obs_stats, traj.obs.reshape(-1, env.observation_size), axis_name)
        # the losses' observations: by the statistics that acted, or by those updated with them (Brax's)
        loss_stats = jax.tree.map(lambda new, old: jnp.where(hp.obs_stats_first > 0, new, old),
                                  obs_stats, state.obs_stats)
        loss_norm = lambda x: normalize.normalize(loss_stats, x, hp.norm_obs, hp.obs_clip)
        obs, final_obs = loss_norm(traj.obs), loss_norm(traj.final_obs)
        return_stats = normalize.update(state.return_stats, traj.disc_return.reshape(-1), axis_name)
        rewards = normalize.scale_rewards(return_stats, traj.reward, hp.scale_reward, hp.reward_scale)

        values = nets.value(params, obs, hp)
        next_values = nets.value(params, final_obs, hp)
        adv, targets = advantages.gae(rewards, values, next_values, traj.termination,
                                      traj.truncation, hp.gamma, hp.gae_lambda, hp.trunc_bootstrap,
                                      hp.next_target)
        flat = lambda x: x.reshape((-1,) + x.shape[2:])
        columns = Batch(obs=obs, action=traj.action, log_prob=traj.log_prob, dist=traj.dist, value=values,
                        advantage=adv, target=targets)
        batch = jax.tree.map(flat, columns)  # this device's envs
        if config.gae_unroll:  # what the minibatches are drawn from
            every_env = cut_unrolls(jax.tree.map(gather, Unrolls(
                obs=obs, action=traj.action, log_prob=traj.log_prob, dist=traj.dist, value=values, reward=rewards,
                termination=traj.termination, truncation=traj.truncation, final_value=next_values,
                boot_obs=final_obs)), config.gae_unroll)
        else:
            every_env = jax.tree.map(lambda x: flat(gather(x)), columns)
        txs = inner.optimizers(hp, state.iteration / n_iter)
        tail_due = now % config.tail_every == 0 if config.tail_every else True
        theta_star, opt_state, inner_metrics = inner.inner_update(
            loss_fn, txs, params, state.opt_state, every_env, k_update, hp, state.beta,
            config.num_epochs, config.num_minibatches,
            gmom_blocks=config.gmom_blocks if config.robust_grads else 0,
            gmom_iterations=config.gmom_iterations,
            tail_samples=config.tail_samples if config.tail_every else 0, log_ratio_fn=log_ratio_fn,
            axis_name=axis_name, tail_due=tail_due)
        if config.tail_every:
            tails = tail_metrics(inner_metrics.pop("tails"), gather(adv), gather(traj.reward), gather(values))
            inner_metrics |= {k: jnp.where(tail_due, v, jnp.nan) for k, v in tails.items()}

        sigma = schedule(hp)
        moved, outer_state, delta_norm = outer.outer_step(
            outer_tx(sigma, hp), state.outer_state, outer_part(params), outer_part(theta_star))
        new_params = theta_star | moved

        new_dist = nets.policy(theta_star, batch.obs, hp)
        log_ratio = log_prob(new_dist, batch.action, env.discrete) - batch.log_prob
        batch_kl = mean(losses.mean_kl(config.kl_estimator, batch.dist, new_dist, log_ratio, env.discrete))
        beta = jnp.where(hp.kl_adaptive > 0, adapt_beta(state.beta, batch_kl, hp.kl_adaptive_target), state.beta)

        dones = jnp.maximum(traj.termination, traj.truncation)
        episodes = total(dones.sum())
        metrics = {
            "env_steps": (state.iteration + 1) * config.batch_size,
            "episode_return": jnp.where(episodes > 0, total(traj.done_return.sum()) / jnp.maximum(episodes, 1), jnp.nan),
            "episode_length": jnp.where(episodes > 0, total(traj.done_length.sum()) / jnp.maximum(episodes, 1), jnp.nan),
            "episodes": episodes,
            "mean_reward": mean(traj.reward.mean()),
            "explained_variance": _explained_variance(values, targets, axis_name),
            "outer_lr": sigma(state.iteration.astype(jnp.float32)),
            "outer_update_norm": delta_norm,
            "batch_kl": batch_kl,
            "beta": state.beta,
            **inner_metrics,
        }
        new_state = state.replace(params=new_params, opt_state=opt_state, outer_state=outer_state,
                                  env_state=env_state, obs_stats=obs_stats, return_stats=return_stats,
                                  returns=returns, beta=beta, key=key, iteration=state.iteration + 1)
        if config.eval_every:
            due = (now + 1) % config.eval_every == 0
            metrics |= evaluate(new_state, hp, due)
        return new_state, metrics

    def run(state, hp, num_iterations: int, start=None):
        if start is None:
            return jax.lax.scan(lambda s, _: step(s, hp), state, None, length=num_iterations)
        return jax.lax.scan(lambda s, i: step(s, hp, start + i), state, jnp.arange(num_iterations, dtype=jnp.int32))

    def train(key, hp):
        return run(init(key, hp), hp, n_iter)

    return Trainer(config, env, nets, init, step, run, train, policy, greedy, evaluate)


def make_train(config: Config):
    """The pure `train(key, hparams) -> (TrainState, metrics)`; metrics leaves are [iterations]."""
    return make_trainer(config).train
