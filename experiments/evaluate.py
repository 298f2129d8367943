"""Play the trained policies of a run folder: `python -m experiments.evaluate FOLDER`.

The folder must have been written with `--save-state` (its `state/` holds every program's final
TrainState). Each run's policy acts with its mean action, clipped to the action range (no
sampling), on the task's own reset distribution and time limit, for `--episodes` episodes;
the observation normalizer is the one the run trained with. Training returns, which a run
folder's summary reports, come from the stochastic policy while it was still changing; these
are the returns of the final policy itself.

Writes FOLDER/eval.csv (run, env, variant, seed, episode, return, length, and the totals the
sweep's own evaluation keeps, e.g. the soccer sweep's ball_progress and scored; written whole or not
at all) and prints the mean per run and per variant; a sweep with an evaluation of its own (the
soccer sweep's result.md) runs it too. `--gif PATH` (or .mp4) renders one episode
of the best run, or of `--run N`.
"""
from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from experiments import backend, preflight, sweep
from experiments.files import write_atomic
from experiments.plan import Plan
from experiments.runner import StateError
from experiments.stats import mean_ci
from ppo_jax import evaluation


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m experiments.evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument("folder", help="a run folder written by experiments.sweep with --save-state")
    p.add_argument("--episodes", type=int, default=5, help="episodes per run (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the episodes' starts (default 0)")
    p.add_argument("--gif", metavar="PATH", help="render one episode to PATH (.gif or .mp4)")
    p.add_argument("--gif-steps", type=int, default=300, help="env steps to render (default 300)")
    p.add_argument("--run", type=int, default=None, help="the run to render (default: the best)")
    return p.parse_args(argv)


def load_folder(folder: Path) -> tuple[dict, Plan]:
    """(config.json as a dict, its Plan); ValueError where the folder cannot be evaluated."""
    if not (folder / "config.json").is_file():
        raise ValueError(f"{folder}: no config.json there (not a run folder)")
    config = preflight.read_json(folder / "config.json")
    if not (folder / "state").is_dir():
        raise ValueError(f"{folder}: no state/ folder; only a run written with --save-state holds "
                         "its policies")
    if "argv" not in config:
        raise ValueError(f"{folder}: its config.json has no argv (written before runs kept it)")
    return config, sweep.plan_of(config["argv"])


def renderable(env_name: str) -> bool:
    """Whether experiments.render can draw the task (our MJX tasks; not pure-JAX or Brax's)."""
    import envs

    return envs.backend(env_name) == "mjx" and hasattr(envs.make(env_name).env, "set_state")


def policy_state(state):
    """The part of a (vmapped) TrainState that the policy reads, params and obs_stats, on the host
    (the rest None): a play program's inputs, and so its compiled form and compile-cache entry, are
    then the same for a trained state, sharded or not, and for one restored from a run folder."""
    import jax

    part = state.replace(opt_state=None, outer_state=None, env_state=None, return_stats=None, returns=None,
                         beta=None, key=None, iteration=None)
    return jax.tree.map(np.asarray, jax.device_get(part))


def play_runs(trainer, episodes: int, sums: tuple[str, ...] = ()):
    """play(state, hp, key, use_random=False) -> evaluation.Episodes [runs, episodes] of a
    program's runs, each with the greedy policy of its (state, hp) (or uniform random actions
    where use_random), all from the same starts: `evaluation.play` over the run axis on the
    unwrapped task with the trainer's time limit, jitted, given each state's `policy_state` and
    the HParams on the host."""
    import jax
    import jax.numpy as jnp

    task, limit = trainer.env.env, trainer.env.max_episode_steps
    act = jax.vmap(trainer.greedy)

    @jax.jit
    def played(state, hp, key, use_random):
        runs = jax.tree.leaves(hp)[0].shape[0]
        return evaluation.play(task, limit, lambda obs: act(state, obs, hp), key, episodes, use_random,
                               sums, runs=runs)

    def play(state, hp, key, use_random=False):  # every input on the host: one program however placed
        hp = jax.tree.map(np.asarray, jax.device_get(hp))
        return played(policy_state(state), hp, key, jnp.asarray(use_random))

    return play


class Restored(NamedTuple):
    """One program of a run folder with its saved policies: params and observation normalizer
    restored, the rest of the state zeros."""

    env: str
    trainer: object
    state: object  # vmapped over the program's runs
    hp: object  # stacked HParams
    index: list[int]  # the runs' plan indices


class Policy(NamedTuple):
    """One run's policy: member j of its program's vmapped state."""

    trainer: object
    state: object
    hp: object
    member: int


def _saved(folder: Path, p: Plan, log=print):
    """(env, static override key, plan indices, state folder) of each program saved in folder/state/."""
    for env_name in p.envs:
        for n, (key, index) in enumerate(p.programs.items()):
            saved = folder / "state" / f"{env_name}-{n}"
            if not saved.exists():
                log(f"{env_name}-{n}: no saved state (a PARTIAL folder that never reached it); skipped")
                continue
            yield env_name, key, index, saved


def _restore(p: Plan, env_name: str, key: tuple, index: list[int], saved: Path):
    """(trainer, vmapped state with params and observation normalizer from `saved`, stacked HParams)."""
    import jax
    from ppo_jax import checkpoint, make_trainer, stack

    trainer = make_trainer(p.configs[(env_name, key)])
    hp = stack([p.hparams[i] for i in index])
    keys = jax.vmap(jax.random.key)(np.array([p.runs[i]["seed"] for i in index], dtype=np.uint32))
    # params and normalizer only: they are all a policy needs, and they restore by name
    # from a state whose env part another MJX version wrote
    try:
        state = checkpoint.restore(saved, jax.eval_shape(jax.vmap(trainer.init), keys, hp),
                                   fields=("params", "obs_stats"))
    except Exception as e:  # orbax raises many types for a cut-off folder
        raise StateError(f"{saved}: the saved state cannot be read, it is cut off or corrupt "
                         f"({type(e).__name__})") from None
    return trainer, state, hp


def restore_programs(folder: Path, p: Plan, log=print):
    """Yield a Restored for each program of the folder whose state was saved."""
    for env_name, key, index, saved in _saved(folder, p, log):
        trainer, state, hp = _restore(p, env_name, key, index, saved)
        yield Restored(env_name, trainer, state, hp, index)


def sweep_evaluation(folder: Path, config: dict, p: Plan, log=print) -> str | None:
    """The sweep's own evaluation of the folder's saved policies (e.g. the soccer sweep's
    result.json and result.md, written into the folder); its markdown, or None if it has none."""
    from experiments.plan import program_name
    from experiments.runner import ProgramResult

    if p.sweep.evaluate is None:
        return None
    programs = []
    for env_name, key, index, saved in _saved(folder, p, log):
        _, state, _ = _restore(p, env_name, key, index, saved)
        timing = config["timings"][program_name(env_name, key)]
        programs.append(ProgramResult(saved.name, env_name, key, index, {}, timing, state))
    return p.sweep.evaluate(folder, p, programs)


def evaluate(folder: Path, config: dict, p: Plan, episodes: int, seed: int, log=print):
    """Rows {run, env, variant, seed, episode, return, length, *p.sweep.play_sums} of every run's
    episodes, and {run: Policy} for rendering; config and p as `load_folder` gives them."""
    import jax

    if not config.get("complete", True):
        log(f"{folder} is PARTIAL ({config['partial']['iterations']} of {config['partial']['planned_iterations']} "
            "iterations): these are the policies where it stopped")
    run_of = {(r["env"], r["variant"], r["seed"]): r["run"] for r in config["runs"]}
    rows, policies, sums = [], {}, p.sweep.play_sums
    for r in restore_programs(folder, p, log):
        log(f"{r.env}: {len(r.index)} runs × {episodes} episodes of up to "
            f"{r.trainer.env.max_episode_steps} steps, deterministic (compiling)")
        played = jax.device_get(play_runs(r.trainer, episodes, sums)(r.state, r.hp, jax.random.key(seed)))
        ret, length = played.returns, played.lengths
        for j, i in enumerate(r.index):
            run = run_of[(r.env, p.runs[i]["variant"], p.runs[i]["seed"])]
            policies[run] = Policy(r.trainer, r.state, r.hp, j)
            rows += [{"run": run, "env": r.env, "variant": p.runs[i]["variant"],
                      "seed": p.runs[i]["seed"], "episode": e, "return": float(ret[j, e]),
                      "length": int(length[j, e]), **{k: float(played.info[k][j, e]) for k in sums}}
                     for e in range(episodes)]
    if not rows:
        raise ValueError(f"{folder}: no saved program state to evaluate")
    return sorted(rows, key=lambda r: (r["run"], r["episode"])), policies


def render(policies: dict, run: int, env_name: str, steps: int, path: str, seed: int) -> None:
    import jax
    from experiments.render import render_rollout

    policy = policies[run]
    one_state, one_hp = jax.tree.map(lambda x: x[policy.member], (policy.state, policy.hp))
    act = policy.trainer.greedy
    render_rollout(env_name, lambda obs, key: act(one_state, obs, one_hp), jax.random.key(seed), steps, path)


def main(argv=None) -> int:
    args = _parse(sys.argv[1:] if argv is None else argv)
    folder = Path(args.folder)
    backend.configure()
    for name, value in (("--episodes", args.episodes), ("--gif-steps", args.gif_steps)):
        if value < 1:
            print(f"error: {name} must be >= 1, got {value}", file=sys.stderr)
            return 2
    try:
        config, p = load_folder(folder)
        drawable = {e for e in p.envs if renderable(e)} if args.gif else set()
        if args.gif and not drawable:
            raise ValueError(f"--gif: experiments.render draws our MJX tasks only, not {', '.join(p.envs)}")
        if args.run is not None and not 0 <= args.run < len(config["runs"]):
            raise ValueError(f"--run {args.run}: not a run of this folder")
        rows, policies = evaluate(folder, config, p, args.episodes, args.seed)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.run is not None and args.run not in policies:
        print(f"error: --run {args.run}: its program has no saved state; evaluated runs: {sorted(policies)}",
              file=sys.stderr)
        return 2

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_atomic(folder / "eval.csv", text.getvalue())

    per_run = {}
    for r in rows:
        per_run.setdefault(r["run"], []).append(r["return"])
    info = {r["run"]: r for r in rows}
    print(f"\n{'run':>4}  {'env':<14} {'variant':<34} {'seed':>4}  mean return over {args.episodes} episodes")
    for run, returns in per_run.items():
        print(f"{run:>4}  {info[run]['env']:<14} {info[run]['variant'][:34]:<34} {info[run]['seed']:>4}  "
              f"{np.mean(returns):.1f}")
    groups = {}
    for run, returns in per_run.items():
        groups.setdefault((info[run]["env"], info[run]["variant"]), []).append(np.mean(returns))
    print("\nper variant: mean of the runs' means [95% CI over seeds]")
    for (env_name, variant), means in groups.items():
        m, lo, hi, _ = mean_ci(np.asarray(means)[None, :], axis=1)
        print(f"  {env_name} {variant}: {m[0]:.1f} [{lo[0]:.1f}, {hi[0]:.1f}] (n={len(means)})")
    print(f"\nwrote {folder / 'eval.csv'}")
    own = sweep_evaluation(folder, config, p)
    if own:
        print(own)

    if args.gif:
        drawn = [r for r in per_run if info[r]["env"] in drawable]
        run = args.run if args.run is not None else max(drawn, key=lambda r: np.mean(per_run[r]))
        render(policies, run, info[run]["env"], args.gif_steps, args.gif, args.seed)
        print(f"wrote {args.gif} (run {run}, {args.gif_steps} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
