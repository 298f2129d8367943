"""The arithmetic of one training iteration besides the physics, from XLA's cost analysis.

    python -m benchmarks.iteration_flops [--env brax_ant] [--train-rate R --raw-rate P] [--out DIR]

For Brax PPO's config of `--env` (`brax_config.BRAX_CONFIGS`), each part below is lowered and
compiled on its own on this machine, and XLA's HLO cost analysis counts its FLOPs. The counts
are of the program's operations, so they hold on any device. Bytes differ with each backend's
fusion and are not reported. Loop bodies are counted once by XLA, so each part is one
execution, multiplied here by how often an iteration runs it:

  rollout policy    the policy's forward, sample and log-prob for num_envs observations; num_steps times
  GAE values        the value network on the batch's observations and on their final ones; once each
  minibatch step    value_and_grad of the PPO loss, global-norm clip and Adam on one minibatch; epochs × minibatches
  epoch KL check    the KL of the policy on one minibatch (early stopping's measure); once per epoch
  batch KL          the new policy's forward and log-prob on the whole batch; once

GAE's reverse scan and the normalizers are elementwise over the batch and left out.
With `--train-rate R --raw-rate P` (env steps/s measured on one card: a training run's
steady rate and raw physics at the same envs, as `benchmarks.throughput` reports them), it also
prints the seconds per iteration that are not physics, batch/R − batch/P, and the FLOP rate
they would need if arithmetic were all they held.
Writes iteration_flops.json and .md to --out (default $OUT, else runs/benchmarks).
"""
from __future__ import annotations

import argparse
import datetime
import os
import sys
from pathlib import Path

from experiments.preflight import strict_json
import jax
import jax.numpy as jnp

from benchmarks.brax_config import BRAX_CONFIGS  # noqa: E402

import envs  # noqa: E402
from experiments.files import library_versions, write_atomic  # noqa: E402
from ppo_jax import Config, HParams, inner, make_trainer, networks  # noqa: E402
from ppo_jax.types import Batch  # noqa: E402


def flops(fn, *args) -> float:
    """FLOPs of one call of `fn(*args)`, as XLA's cost analysis of its compiled program counts them."""
    cost = jax.jit(fn).lower(*args).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost  # a list of one dict in older jaxlibs
    return float(cost["flops"])


def parts(cfg: Config, hp: HParams) -> list[dict]:
    """[{part, runs, gflop_each, gflop}] for one iteration of `cfg` (see the module docstring)."""
    trainer = make_trainer(cfg)  # the env and networks training builds; nothing is compiled
    env, nets = trainer.env, trainer.networks
    params = nets.init(jax.random.key(0), jnp.zeros((env.observation_size,), jnp.float32), hp)
    mb = cfg.batch_size // cfg.num_minibatches

    def batch_of(n):
        obs = jnp.zeros((n, env.observation_size), jnp.float32)
        action = jnp.zeros((n,), jnp.int32) if env.discrete else jnp.zeros((n, env.action_size), jnp.float32)
        zeros = jnp.zeros((n,), jnp.float32)
        return Batch(obs=obs, action=action, log_prob=zeros, dist=nets.policy(params, obs, hp),
                     value=zeros, advantage=zeros, target=zeros)

    def act(p, obs, key):
        dist = nets.policy(p, obs, hp)
        action = networks.sample(dist, key, env.discrete)
        return action, networks.log_prob(dist, action, env.discrete)

    loss_fn = inner.make_loss_fn(nets, cfg.kl_estimator)
    txs = inner.optimizers(hp, 0.0)
    opt = inner.init_opt_state(params, hp)
    beta = jnp.float32(0.0)
    one_step = lambda p, o, b, k: inner.inner_update(loss_fn, txs, p, o, b, k, hp, beta, 1, 1)
    kl_only = lambda p, b: loss_fn(p, b, hp, beta)[1]["kl"]  # all the check keeps: XLA drops the rest
    value = lambda p, obs: nets.value(p, obs, hp)
    batch_kl = lambda p, b: networks.log_prob(nets.policy(p, b.obs, hp), b.action, env.discrete)

    key = jax.random.key(1)
    small, full = batch_of(mb), batch_of(cfg.batch_size)
    check = flops(kl_only, params, small)
    # inner_update with 1 epoch × 1 minibatch is one step plus one epoch KL check
    rows = [("rollout policy", cfg.num_steps, flops(act, params, full.obs[:cfg.num_envs], key)),
            ("GAE values", 2, flops(value, params, full.obs)),
            ("minibatch step", cfg.num_epochs * cfg.num_minibatches,
             flops(one_step, params, opt, small, key) - check),
            ("epoch KL check", cfg.num_epochs, check),
            ("batch KL", 1, flops(batch_kl, params, full))]
    return [{"part": name, "runs": runs, "gflop_each": each / 1e9, "gflop": runs * each / 1e9}
            for name, runs, each in rows]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="brax_ant", choices=sorted(BRAX_CONFIGS))
    p.add_argument("--train-rate", type=float, help="a training run's steady env steps/s on some card")
    p.add_argument("--raw-rate", type=float, help="raw physics env steps/s at the same envs, same card")
    p.add_argument("--out", default=os.environ.get("OUT", "runs/benchmarks"))
    a = p.parse_args(argv)
    if (a.train_rate is None) != (a.raw_rate is None):
        p.error("--train-rate and --raw-rate go together")
    if a.train_rate is not None and not 0 < a.train_rate < a.raw_rate:
        p.error(f"need 0 < --train-rate < --raw-rate, got {a.train_rate:g} and {a.raw_rate:g}")
    cfg_kw, hp_kw = BRAX_CONFIGS[a.env]
    cfg = Config(env=a.env, total_env_steps=cfg_kw["num_envs"] * cfg_kw["num_steps"], **cfg_kw)
    rows = parts(cfg, HParams.make(**hp_kw))
    total = sum(r["gflop"] for r in rows)
    result = {"env": a.env, "config": {k: cfg_kw[k] for k in sorted(cfg_kw)}, "batch": cfg.batch_size,
              "rows": rows, "gflop_per_iteration": total, "counted_on": jax.devices()[0].device_kind,
              "versions": library_versions(), "date": datetime.date.today().isoformat()}
    md = [f"# One {a.env} iteration at Brax's config: FLOPs besides the physics "
          f"({result['date']}, jax {jax.__version__}, counted on {result['counted_on']})\n",
          f"batch {cfg.batch_size:,} = {cfg.num_envs} envs × {cfg.num_steps} steps; "
          f"{cfg.num_epochs} epochs × {cfg.num_minibatches} minibatches\n",
          "| part | runs per iteration | GFLOP each | GFLOP per iteration | share |", "|---|---|---|---|---|"]
    md += [f"| {r['part']} | {r['runs']} | {r['gflop_each']:.3f} | {r['gflop']:,.1f} | {r['gflop'] / total:.1%} |"
           for r in rows]
    md.append(f"| total | | | {total:,.1f} | |")
    if a.train_rate is not None:
        rest = cfg.batch_size / a.train_rate - cfg.batch_size / a.raw_rate
        result["measured"] = {"train_rate": a.train_rate, "raw_rate": a.raw_rate,
                              "non_physics_s": rest, "tflops_if_all_arithmetic": total / rest / 1e3}
        md.append(f"\nAt {a.train_rate:,.0f} env steps/s against {a.raw_rate:,.0f} of raw physics, an iteration "
                  f"spends {rest * 1e3:.1f} ms besides the physics: {total / rest / 1e3:.1f} TFLOP/s "
                  "if it were all arithmetic.")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "iteration_flops.json", strict_json(result, indent=1))
    write_atomic(out / "iteration_flops.md", "\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    envs.configure_xla()
    sys.exit(main())
