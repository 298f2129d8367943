"""Raw physics throughput by where the actions come from: do a policy's actions step faster?

    python -m benchmarks.investigations.physics_by_action [TASK ...] [--envs 64] [--steps 100] [--repeats 2]
                                           [--policy RUN_FOLDER] [--out DIR]

A training run once stepped faster than benchmarks.env_throughput's random-action physics at the same
width; the reading was that a policy's actions need fewer solver iterations (the solver's and
the line search's while loops stop, under vmap, when the slowest env of the batch is done).
MJX does not return its iteration counts, so this times it instead. TASK: ppo_jax's MJX tasks
(default hopper walker2d). Each runs --envs envs for --steps env steps from its start
distribution, without resets (an env whose episode ended keeps stepping; the share of steps
still alive is reported), as one jitted `lax.scan`, best of --repeats after a first run, under
each action source: `uniform` in the control range (as benchmarks.env_throughput), `gaussian` N(0, 1)
clipped (an untrained ppo_jax policy: mean near 0, std 1), `zero`; with --policy, every saved
policy of that run folder on its own task, deterministic (the Gaussian's mean clipped). Writes
physics_by_action.json to --out (default runs/).
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

import envs
from experiments.files import library_versions, write_atomic

from benchmarks.env_throughput import _physics  # noqa: E402  (the task alone and its action bounds)

SOURCES = ("uniform", "gaussian", "zero")


def make_rollout(task, act, n_envs: int, steps: int):
    """rollout(key, params) -> share of env-steps alive; actions act(params, key, obs) [n_envs, nu].

    params is traced, so every policy of one program (a pytree of the same shapes) runs through
    one compiled rollout."""
    def rollout(key, params):
        def step(carry, k):
            s, alive = carry
            s = jax.vmap(task.step)(s, act(params, k, s.obs))  # each task clips to its range
            alive = alive * (1 - s.termination)
            return (s, alive), alive.mean()

        k0, k1 = jax.random.split(key)
        s = jax.vmap(task.reset)(jax.random.split(k0, n_envs))
        _, alive = jax.lax.scan(step, (s, jnp.ones(n_envs)), jax.random.split(k1, steps))
        return alive.mean()

    return jax.jit(rollout)


def random_actor(source: str, low, high, n_envs: int):
    """act(params, key, obs) -> actions [n_envs, nu] of `source` (params unused); low, high: the
    bounds [nu]."""
    shape = (n_envs, low.shape[0])
    if source == "uniform":
        return lambda _, k, obs: jax.random.uniform(k, shape, minval=low, maxval=high)
    if source == "gaussian":
        return lambda _, k, obs: jax.random.normal(k, shape)
    return lambda _, k, obs: jnp.zeros(shape)


def saved_policies(folder: Path):
    """(env name, act(params, key, obs), [(label, params)]) for each program of a run folder
    with saved state; params = (one run's train state, its hparams)."""
    from experiments import evaluate

    _, p = evaluate.load_folder(folder)
    for env_name, trainer, state, hp, index in evaluate.restore_programs(folder, p):
        greedy = trainer.greedy
        members = [(f"policy seed {p.runs[i]['seed']}", jax.tree.map(lambda x: x[j], (state, hp)))
                   for j, i in enumerate(index)]
        yield envs.canonical(env_name), lambda params, k, obs: greedy(params[0], obs, params[1]), members


def measure(run, repeats: int) -> tuple[float, float, float]:
    """(seconds of a first run, compile included where it is the program's first, best seconds
    of `repeats` runs after it, share alive); run() -> the share alive."""
    t = time.perf_counter()
    alive = float(run())
    first = time.perf_counter() - t
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(run())
        best = min(best, time.perf_counter() - t)
    return first, best, alive


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tasks", nargs="*", default=["hopper", "walker2d"])
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--policy", type=Path, help="a run folder written with --save-state")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs"))
    a = ap.parse_args(argv)
    try:
        tasks = [envs.canonical(name) for name in a.tasks]
    except ValueError as e:
        ap.error(str(e))
    for name in tasks:
        if envs.backend(name) != "mjx" or name.startswith("brax_"):
            ap.error(f"task {name!r}: only ppo_jax's own MJX tasks (not pure-JAX or Brax's)")
    for flag in ("envs", "steps", "repeats"):
        if getattr(a, flag) < 1:
            ap.error(f"--{flag} {getattr(a, flag)}: must be at least 1")
    if a.policy is not None and not (a.policy / "state").is_dir():
        ap.error(f"--policy {a.policy}: no state/ folder there (a run written with --save-state)")

    programs = [(name, s, None, [(s, None)]) for name in tasks for s in SOURCES]
    if a.policy is not None:
        programs += [(name, None, act, members) for name, act, members in saved_policies(a.policy)
                     if name in tasks]
    rows, key = [], jax.random.key(a.seed)
    for name, source, act, members in programs:
        task, low, high = _physics(name, wrapped=False, options={})
        rollout = make_rollout(task, act or random_actor(source, low, high, a.envs), a.envs, a.steps)
        for label, params in members:
            first, best, alive = measure(lambda: rollout(key, params), a.repeats)
            rows.append({"task": name, "actions": label, "env_steps_per_s": a.envs * a.steps / best,
                         "seconds": best, "first_seconds": first, "alive": alive})
            print(f"{name:10s} {label:16s} {a.envs * a.steps / best:10,.0f} env steps/s  "
                  f"(best {best:.2f} s, first {first:.1f} s)  alive {100 * alive:5.1f}%", flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    device = jax.devices()[0]
    write_atomic(a.out / "physics_by_action.json", json.dumps({
        "argv": sys.argv[1:] if argv is None else argv, "envs": a.envs, "steps": a.steps,
        "repeats": a.repeats, "seed": a.seed, "rows": rows, "device": f"{device.platform} {device.device_kind}",
        "host": platform.node(), "versions": library_versions(), "python": platform.python_version(),
        "date": datetime.date.today().isoformat()}, indent=1))
    return 0


if __name__ == "__main__":
    envs.configure_xla()
    raise SystemExit(main())
