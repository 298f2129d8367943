"""`python -m experiments.soccer_check`: does PPO on a soccer task move the ball goalward?

Trains plain PPO (outer step off) on --env (`soccer_walker2d`, the default, `soccer_humanoid`,
or `soccer_humanoid_fast`, its body on cheaper physics, see envs.soccer) for a small CPU budget,
then plays
--episodes episodes (the same reset keys for every policy, so the comparison is paired) with
  trained   the trained policy's mean action (with its observation-normalizer statistics),
  random    actions uniform in the control range,
  untrained the mean action of the policy at initialization (the same seed, before training),
each up to the task's time limit or its termination (fall or goal), and reports per policy
the mean decrease of the ball-to-goal distance over an episode (d_start − d_end, m; the sum of
`info["ball_progress"]`), the goal rate, the episode length and return. Training stops at
--env-steps or when --train-seconds (counted from the start, compiles included; the evaluation is compiled
before training) have passed, whichever comes first; the steps actually trained are reported.
Written to --out (default runs/soccer_check): training.json and policy/ (params and
observation statistics, `ppo_jax.checkpoint`) and train_state/ (the TrainState but its env
states, which hold every env's MJX data and are nearly all of it at GPU sizes) every
--save-every seconds of training and when it ends, so that a run killed mid-training (a device
window's time limit, say) keeps what it last wrote; result.json and result.md after the
evaluation. `--evaluate-only` evaluates the policy already in --out (a GPU run's, say, on the
CPU) without training. `--resume` trains it on from train_state/ (env, sizes and seed from
training.json; to its --env-steps, or to a larger one given) for another --train-seconds, so
that short device windows add up; a resumed piece starts every env from a fresh reset, so it
goes on from the policy, optimizer and normalizer state of the run, not from its episodes in
progress. The three are written one after another (policy/, train_state/, training.json), each
atomically (a save killed after it moved the old folder aside and before it moved the new one
in is mended by the next run, with the new folder if orbax finished it); a run cut off between
the last two is found by --resume (train_state/ ahead of training.json), which warns before
compiling and goes on from train_state/ (a smaller --env-steps than the state's is refused),
and each resumed piece in training.json's `pieces` says where it started.

Measured (2-core CPU, jax 0.10.2, defaults: 98,304 env steps, 32 envs × 32 steps, seed 0;
12.5 min in all, 10.3 of them training with compiles): ball brought nearer the goal per
episode, trained 1.05 ± 0.10 m, random 0.036 ± 0.012 m, untrained 0.002 ± 0.001 m (mean ±
s.e., 32 episodes); paired trained − random 1.02 ± 0.09 m. No goals (the line is 2.1 m away);
the trained walker falls in 31 of 32 episodes, after 320 steps on average. Stopped by the time
cap at 73,728 steps on a busier machine, the same run gave trained 0.19 ± 0.05 m. Those are
from code 311344c (2026-12-14). On an AMD EPYC (2 cores, 2026-12-18, code 3984751,
mujoco-mjx 4.1.0, `--cache-dir off`) the defaults took 6.5 min (98,304 steps in 351 s):
trained 0.470 ± 0.068 m, random 0.036 ± 0.012 m, untrained 0.002 ± 0.001 m, paired
0.434 ± 0.071 m; the walker fell in all 32 episodes, after 228 steps on average; a second run
there gave every number but the timings again, to the last digit. Code 311344c itself on the
EPYC gave trained 0.480 ± 0.057 m (paired 0.444 ± 0.059 m), so the code since is not what
parts the two machines; the CPU or the first machine's mujoco-mjx (not recorded) is left, and
neither was tested (benchmarks/results/2026-12-18-cpu/).

`--env soccer_humanoid` (the first machine, 2026-12-14, defaults, `--train-seconds 3000`: 98,304
steps in 2,376 s): the trained humanoid stays up longer (55.7 ± 1.5 steps against random
24.8 ± 1.3, untrained 32.7 ± 0.1) but never reaches the ball, which starts 0.6 m ahead: ball
progress 0.000 for every policy. That budget shows nothing about the humanoid's soccer;
it needs far more training (a GPU run). On an H200 (2026-12-17, `--num-envs 2048`) 3.1M steps
trained in 493 s, training episodes 93.5 steps long at the end; its evaluation was cut off
(benchmarks/results/2026-12-17-gpu/). On an H200 again (2026-12-20), 2.6M steps: trained
0.011 ± 0.008 m, random 0.000 (benchmarks/results/2026-12-20-gpu/).

`--env soccer_humanoid_fast` (the AMD EPYC, 2026-12-20, `--env-steps 5000000 --train-seconds
2100`: 1,851,392 steps): trained 0.569 ± 0.079 m, random 0.000, untrained 0.000; paired
0.569 ± 0.079 m; every episode a fall, after 88 steps on average. Seed 1 (`--train-seconds 1800`,
1,253,376 steps): trained 1.993 ± 0.153 m, 4 goals in 32 episodes (benchmarks/results/2026-12-20-cpu/).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from experiments import compile_cache
from experiments.evaluate import greedy
from experiments.report import library_versions, nanmean, replace_folder, write_atomic
from ppo_jax import Config, HParams, checkpoint, make_trainer

ENVS = ("soccer_walker2d", "soccer_humanoid", "soccer_humanoid_fast")


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m experiments.soccer_check", description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default=ENVS[0], choices=ENVS, help=f"default {ENVS[0]}")
    p.add_argument("--env-steps", type=int, default=None,
                   help="env steps to train (default 96 iterations of 1024; with --resume, the run's own, "
                        "or more to train further)")
    p.add_argument("--train-seconds", type=float, default=720.0,
                   help="stop training early after this many seconds from the start (default 720)")
    p.add_argument("--episodes", type=int, default=32, help="evaluation episodes per policy (default 32)")
    p.add_argument("--num-envs", type=int, default=32)
    p.add_argument("--num-steps", type=int, default=32)
    p.add_argument("--chunk", type=int, default=8, help="iterations per compiled chunk (default 8)")
    p.add_argument("--save-every", type=float, default=60.0, metavar="SECONDS",
                   help="write policy/, train_state/ and training.json after the first chunk that ends this "
                        "long after the last write, and when training ends, so that a killed run keeps "
                        "what it had written (--resume goes on from it; default 60, 0: after every chunk)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="default runs/soccer_check (runs/soccer_check_humanoid, runs/soccer_check_humanoid_fast)")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="JAX's persistent compilation cache, as in experiments.sweep: a rerun, or --evaluate-only "
                        "after training, loads the compiled programs (default $PPO_JAX_CACHE_DIR, else "
                        "~/.cache/ppo_jax/xla; 'off' turns it off)")
    p.add_argument("--evaluate-only", action="store_true",
                   help="no training: evaluate the policy an earlier run wrote to --out (policy/, training.json), "
                        "with that run's env and sizes")
    p.add_argument("--resume", action="store_true",
                   help="train the run in --out on from its train_state/ for --train-seconds more (its env, "
                        "sizes and seed from training.json), then evaluate")
    args = p.parse_args(argv)
    if args.resume and args.evaluate_only:
        p.error("--resume and --evaluate-only: choose one")
    for flag, value, least in (("--episodes", args.episodes, 2), ("--chunk", args.chunk, 1),
                               ("--train-seconds", args.train_seconds, 0), ("--save-every", args.save_every, 0)):
        if value < least:  # --episodes: two at least, for a standard error
            p.error(f"{flag} {value}: must be at least {least}")
    return args


# what policy/ and train_state/ keep of a TrainState: the policy alone (a whole TrainState holds
# every env's MJX data), and all but the env states (and their running returns)
POLICY_FIELDS = ("params", "obs_stats")
RESUME_FIELDS = ("params", "opt_state", "outer_state", "obs_stats", "return_stats", "beta", "key", "iteration")


def make_evaluate(trainer, hp, episodes: int):
    """jit(state, key, use_random) -> per-episode stats, each float32 [episodes].

    Plays the unwrapped task (no auto-reset) until every episode has terminated or reached
    the time limit; steps after an episode's end are masked out.
    """
    task, limit = trainer.env.env, trainer.env.max_episode_steps
    act = greedy(trainer)
    step = jax.vmap(task.step)

    @jax.jit
    def evaluate(state, key, use_random):
        k_reset, k_act = jax.random.split(key)
        s = jax.vmap(task.reset)(jax.random.split(k_reset, episodes))
        zeros = jnp.zeros((episodes,), jnp.float32)
        stats = {"ball_progress": zeros, "scored": zeros, "length": zeros, "return": zeros,
                 "start_ball_to_goal": s.info["ball_to_goal"], "fell": zeros}

        def cond(carry):
            t, _, alive, _, _ = carry
            return (t < limit) & jnp.any(alive > 0)

        def body(carry):
            t, s, alive, stats, k = carry
            k, k_now = jax.random.split(k)
            noise = jax.random.uniform(k_now, (episodes, task.action_size),
                                       minval=task.action_low, maxval=task.action_high)
            s = step(s, jnp.where(use_random, noise, act(state, s.obs, hp)))
            stats = {"ball_progress": stats["ball_progress"] + alive * s.info["ball_progress"],
                     "scored": stats["scored"] + alive * s.info["scored"],
                     "length": stats["length"] + alive,
                     "return": stats["return"] + alive * s.reward,
                     "start_ball_to_goal": stats["start_ball_to_goal"],
                     "fell": stats["fell"] + alive * s.termination * (1 - s.info["scored"])}
            return t + 1, s, alive * (1 - s.termination), stats, k

        carry = (jnp.zeros((), jnp.int32), s, jnp.ones((episodes,), jnp.float32), stats, k_act)
        return jax.lax.while_loop(cond, body, carry)[3]

    return evaluate


def _summary(stats) -> dict:
    out = {}
    for name, v in stats.items():
        v = np.asarray(v, np.float64)
        out[name] = {"mean": float(v.mean()), "sem": float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0}
    return out


def _setup(env, num_envs, num_steps, env_steps, seed):
    config = Config(env=env, num_envs=num_envs, num_steps=num_steps, num_minibatches=4,
                    num_epochs=10, total_env_steps=env_steps, hidden_sizes=(64, 64),
                    outer_params="none")
    hp = HParams.make(norm_obs=1.0, scale_reward=1.0, anneal_lr=0.0).validate(config)
    trainer = make_trainer(config)
    key_init, key_eval = jax.random.split(jax.random.key(seed))
    return config, hp, trainer, jax.jit(trainer.init)(key_init, hp), key_eval


def _save(out, name, state, fields):
    """These fields of `state` to folder out/name. Written whole to name.tmp-<pid> first, then
    moved in by `replace_folder`, so that a kill at any point leaves out/name or a whole folder
    that `_recover` puts back (and leftovers that the next save removes)."""
    _recover(out, name)
    for stale in [*out.glob(f"{name}.tmp-*"), *out.glob(f"{name}.old-*")]:
        shutil.rmtree(stale, ignore_errors=True)
    tmp = out / f"{name}.tmp-{os.getpid()}"
    checkpoint.save(tmp, {f: getattr(state, f) for f in fields})
    replace_folder(tmp, out / name)


def _recover(out, name) -> None:
    """Put out/name back after a save killed between its two renames: the new folder, which orbax
    wrote whole (an unfinished one keeps orbax's own suffix), else the old one."""
    if (out / name).exists():
        return
    whole = [p for p in out.glob(f"{name}.tmp-*") if re.fullmatch(rf"{name}\.tmp-\d+", p.name)]
    found = whole or list(out.glob(f"{name}.old-*"))
    if found:
        last = max(found, key=lambda p: p.stat().st_mtime)
        last.rename(out / name)
        print(f"{out / name}: put back from {last.name}, left by a save that was cut off", flush=True)


def _load(folder, initial, fields):
    """`initial` with these fields read back from a folder that `_save` wrote."""
    return initial.replace(**checkpoint.restore(folder, {f: getattr(initial, f) for f in fields}))


def _train(args, config, hp, trainer, state, t0, out, before=None):
    """Train to --env-steps or --train-seconds; write the policy, the state and training.json
    to `out` every --save-every seconds and at the end.

    before: the training.json of the run being resumed (its log and seconds go on).
    """
    run = jax.jit(trainer.run, static_argnums=2)
    done_iters = start_iters = int(state.iteration)
    steps = lambda iters: iters * config.batch_size
    log = list(before["training_log"]) if before else []
    seconds_before = before["train_seconds"] if before else 0.0

    def write():  # the state and log as they are now
        return _write_progress(args, config, state, out, before, log, steps(done_iters), steps(start_iters),
                               seconds_before, t0)

    saved_iters, saved_at = None, time.perf_counter()
    while done_iters < config.num_iterations and time.perf_counter() - t0 < args.train_seconds:
        n = min(args.chunk, config.num_iterations - done_iters)
        state, metrics = run(state, hp, n)
        done_iters += n
        # NaN, not a numpy warning, for a chunk that finished no episode
        m = {k: float(nanmean(v)) for k, v in metrics.items() if k in ("episode_return", "episode_length", "mean_reward")}
        m.update(env_steps=steps(done_iters),
                 seconds=round(seconds_before + time.perf_counter() - t0, 1))
        log.append(m)
        print(json.dumps(m), flush=True)
        if time.perf_counter() - saved_at >= args.save_every:
            training, saved_iters, saved_at = write(), done_iters, time.perf_counter()
    if saved_iters != done_iters:
        training = write()
    return state, training


def _write_progress(args, config, state, out, before, log, env_steps, start_steps, seconds_before, t0) -> dict:
    """policy/, train_state/ and training.json for the state at `env_steps`; returns training.json's dict.

    Each is written atomically, in this order, so that a killed evaluation, or one on another
    machine, can go on with --evaluate-only, and a later window with --resume.
    """
    _save(out, "policy", state, POLICY_FIELDS)
    _save(out, "train_state", state, RESUME_FIELDS)
    piece = {"env_steps_trained": env_steps,
             **({"resumed_from_env_steps": start_steps} if before else {}),
             "train_seconds": round(time.perf_counter() - t0, 1), "machine": _machine()}
    training = {
        "env": args.env, "env_steps": args.env_steps, "seed": args.seed,
        "config": {k: getattr(config, k) for k in ("num_envs", "num_steps", "num_minibatches", "num_epochs",
                                                   "hidden_sizes")},
        "hparams": {"norm_obs": 1.0, "scale_reward": 1.0, "anneal_lr": 0.0, "others": "defaults"},
        "env_steps_trained": piece["env_steps_trained"],
        "train_seconds": round(seconds_before + piece["train_seconds"], 1), "machine": piece["machine"],
        "versions": library_versions(), "training_log": log,
        "pieces": [*(before.get("pieces", []) if before else []), piece]}
    write_atomic(out / "training.json", json.dumps(training, indent=2))
    return training


def _machine() -> str:
    d = jax.devices()[0]
    return f"{platform.machine()}, {d.platform} {d.device_kind}"


def _resolve(args):
    """(out folder, the training.json read back or None) for the parsed flags; fills in args'
    env_steps, and for --evaluate-only and --resume its env, seed, num_envs and num_steps from
    that run's training.json.

    Reads training.json and, for --resume, train_state/'s iteration (a state ahead of the log,
    from a run cut off between writing the two, is said with a warning); raises SystemExit for a
    folder the flags cannot use. Nothing is compiled.
    """
    out = Path(args.out or ("runs/soccer_check" if args.env == ENVS[0] else f"runs/soccer_check_{args.env.removeprefix('soccer_')}"))
    if not (args.evaluate_only or args.resume):
        args.env_steps = 98_304 if args.env_steps is None else args.env_steps
        return out, None
    flag, needs = ("--resume", "train_state") if args.resume else ("--evaluate-only", "policy")
    _recover(out, needs)
    if not (out / "training.json").is_file() or not (out / needs).is_dir():
        raise SystemExit(f"{flag}: {out} has no training.json and {needs}/ (a training run writes both)")
    training = json.loads((out / "training.json").read_text())
    args.env, args.seed = training["env"], training["seed"]
    args.num_envs, args.num_steps = training["config"]["num_envs"], training["config"]["num_steps"]
    if args.resume:
        try:
            iteration = int(checkpoint.read(out / "train_state")["iteration"])
        except Exception as e:  # noqa: BLE001  (orbax's errors for a folder it cannot read vary)
            raise SystemExit(f"--resume: {out / 'train_state'} cannot be read ({type(e).__name__}: {e})") from e
        at, logged = iteration * args.num_envs * args.num_steps, training["env_steps_trained"]
        if args.env_steps is not None and args.env_steps < at:
            raise SystemExit(f"--resume --env-steps {args.env_steps}: {out} has trained {at} already; "
                             "give more, or leave it out")
        print(f"resuming at {at} env steps", flush=True)
        if at != logged:  # cut off between writing train_state/ and training.json
            print(f"warning: train_state/ is at {at} env steps, training.json at {logged}: going on from "
                  "train_state/; the log of the steps between them is lost (the new piece's "
                  "resumed_from_env_steps says where)", flush=True)
    if not args.resume or args.env_steps is None:
        args.env_steps = training["env_steps"]
    return out, training


def main(argv=None):
    args = _parse(argv)
    t0 = time.perf_counter()
    compile_cache.enable(args.cache_dir)
    out, training = _resolve(args)
    config, hp, trainer, initial, key_eval = _setup(args.env, args.num_envs, args.num_steps, args.env_steps,
                                                    args.seed)

    # compiled before training, so that --train-seconds leaves only the evaluation's run time
    evaluate = make_evaluate(trainer, hp, args.episodes).lower(initial, key_eval, jnp.asarray(False)).compile()
    print(f"evaluation compiled ({time.perf_counter() - t0:.1f} s from the start)", flush=True)
    if args.evaluate_only:
        state = _load(out / "policy", initial, POLICY_FIELDS)
    elif args.resume:
        start = _load(out / "train_state", initial, RESUME_FIELDS)
        state, training = _train(args, config, hp, trainer, start, t0, out, before=training)
    else:
        out.mkdir(parents=True, exist_ok=True)
        state, training = _train(args, config, hp, trainer, initial, t0, out)

    raw, results = {}, {}
    for name, st, use_random in (("trained", state, False), ("random", state, True), ("untrained", initial, False)):
        raw[name] = jax.device_get(evaluate(st, key_eval, jnp.asarray(use_random)))
        results[name] = _summary(raw[name])
        print(name, json.dumps(results[name]), flush=True)
    paired = np.asarray(raw["trained"]["ball_progress"]) - np.asarray(raw["random"]["ball_progress"])

    record = {
        **{k: training[k] for k in ("env", "config", "hparams", "env_steps_trained", "train_seconds", "seed",
                                    "machine", "versions")},
        "episodes": args.episodes,
        "evaluation": {"seconds": round(time.perf_counter() - t0, 1), "machine": _machine(),
                       "versions": library_versions(), "from_saved_policy": bool(args.evaluate_only)},
        "policies": results,
        "trained_minus_random_ball_progress": {"mean": float(paired.mean()),
                                               "sem": float(paired.std(ddof=1) / np.sqrt(len(paired)))},
        "training_log": training["training_log"],
    }
    write_atomic(out / "result.json", json.dumps(record, indent=2))
    rows = ["| policy | ball brought nearer the goal (m / episode) | goal rate | fell | length | return |",
            "|---|---|---|---|---|---|"]
    for name, r in results.items():
        f = lambda k, d=3: f"{r[k]['mean']:.{d}f} ± {r[k]['sem']:.{d}f}"
        rows.append(f"| {name} | {f('ball_progress')} | {f('scored', 2)} | {f('fell', 2)} | "
                    f"{f('length', 1)} | {f('return', 1)} |")
    where = record["machine"] + ("" if record["evaluation"]["machine"] == record["machine"]
                                 else f"; evaluated on {record['evaluation']['machine']}")
    md = [f"# soccer_check: {args.env}", "",
          f"PPO trained {record['env_steps_trained']} env steps in {record['train_seconds']} s "
          f"(compiles included) on {where}; {args.episodes} evaluation episodes per "
          f"policy, the same starts for each; mean ± standard error.", "", *rows, "",
          f"Trained − random, paired per start: {paired.mean():.3f} ± "
          f"{paired.std(ddof=1) / np.sqrt(len(paired)):.3f} m.", ""]
    write_atomic(out / "result.md", "\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
