"""A Plan run: each program (a task and a static override, its runs vmapped) compiled once and
trained in chunks of iterations, resumable from a saved state.

Chunking does not change the numbers (a resumed run equals an uninterrupted one). Progress goes
only to a `progress.Progress`; after every chunk each hook's `chunk(program, runs, metrics,
start, state)` is called (program: the program's state name `<env>-<n>`, as under a run folder's
state/; runs: its runs' dicts; metrics: that chunk's, float64 [r, n], iterations start..start+n;
state: the vmapped TrainState after it, gathered to the host, or None when run_plan's
gather_state is off), and each hook's `close()` once the plan is done.

The run axis is split over devices (and hosts) by experiments/sharding.py, padded to a multiple
of their count with copies of the last run, whose results are dropped before anything is
returned; a program too large for memory runs in sequential groups (experiments/memory.py).
"""
from __future__ import annotations

import time
import zipfile
from pathlib import Path
from typing import NamedTuple, Protocol

import chex
import numpy as np

from experiments import memory, sharding
from experiments.plan import Plan, program_name
from experiments.progress import LineProgress, Progress
from experiments.stats import final_values, forward_fill


class ChunkHook(Protocol):
    def chunk(self, program: str, runs: list[dict], metrics: dict[str, np.ndarray], start: int, state) -> None: ...
    def close(self) -> None: ...


class ProgramResult(NamedTuple):
    """One program's training: its runs (plan indices), metrics {name: float64 [r, I]}, timing
    and final vmapped TrainState."""

    name: str  # <env>-<n>, its folder under state/
    env: str
    key: tuple  # the static override, a sorted tuple of items
    index: list[int]
    metrics: dict
    timing: dict
    state: object


class PlanResult(NamedTuple):
    """A plan's training: runs in run-folder order with metrics {name: [R, I]} cut to the
    iterations every program reached; partial is None when everything ran, else what was cut."""

    runs: list[dict]
    metrics: dict
    timings: dict
    programs: list[ProgramResult]
    partial: dict | None


def chunk_size(total: int, wanted: int) -> int:
    """The largest divisor of `total` iterations that is at most ⌈total / wanted⌉.

    Every chunk then has one size, so the program compiles once (a remainder chunk of another
    length would be a second compile of the whole program).
    """
    target = max(1, -(-total // max(wanted, 1)))
    return max(d for d in range(1, target + 1) if total % d == 0)


def chunk_fits(now: float, last_chunk_s: float, deadline: float | None) -> bool:
    """Whether a chunk started now, taking as long as the last one, ends by the deadline."""
    return deadline is None or now + last_chunk_s <= deadline


def latest_returns(returns: np.ndarray, variant_of: np.ndarray, labels: list[str]) -> dict[str, float]:
    """{variant: mean over its runs of their latest finished-episode return}, NaN where no run
    has finished one; returns float [r, I] so far (NaN in an iteration that ended no episode)."""
    final = final_values(forward_fill(returns))
    out = {}
    for v in labels:
        x = final[variant_of == v]
        ok = np.isfinite(x)
        out[v] = float(x[ok].mean()) if ok.any() else float("nan")
    return out


class StateError(ValueError):
    """A saved state or its metrics that cannot be read (cut off or corrupt): an input error."""


def save_program(path: Path, state, metrics: dict, env: str | None = None, physics: str = "faithful") -> None:
    """A program's vmapped TrainState (orbax, folder `path`) and its metrics so far (`path`.npz);
    given the task's name `env` (and its physics profile), only the env state that training
    reads again (`envs.compact`)."""
    from envs.compact import compact
    from ppo_jax import checkpoint

    checkpoint.save(path, state if env is None else state.replace(env_state=compact(env, state.env_state, physics)))
    np.savez(path.with_name(path.name + ".npz"), **metrics)


def read_metrics(path: Path) -> dict:
    """The metrics save_program wrote beside the state folder `path`; StateError naming the
    file when it is missing, cut off or corrupt."""
    npz = path.with_name(path.name + ".npz")
    try:
        with np.load(npz) as f:
            metrics = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise StateError(f"{npz}: no such file; the state at {path} has no metrics") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as e:
        raise StateError(f"{npz}: cut off or corrupt ({e}); this program cannot be resumed") from None
    if "env_steps" not in metrics or np.ndim(metrics["env_steps"]) != 2:
        raise StateError(f"{npz}: holds no [runs, iterations] env_steps; not a saved program's metrics")
    return metrics


def _restore_state(path: Path, like, env: str | None, physics: str):
    """The state at `path` on the host: saved small (`envs.compact`) where `env` is given,
    whole where it is not or where an older save holds it whole."""
    from envs.compact import compact, expand
    from ppo_jax import checkpoint

    if env is None:
        return checkpoint.restore(path, like)
    try:
        small = checkpoint.restore(path, like.replace(env_state=compact(env, like.env_state, physics)))
    except ValueError:  # orbax: the stored tree has more leaves, a whole state
        return checkpoint.restore(path, like)
    return small.replace(env_state=expand(env, small.env_state, physics))


def restore_program(path: Path, like, env: str | None = None, physics: str = "faithful"):
    """(state, metrics) written by save_program; `like` gives the state's structure, and `env`
    (and `physics`) the task's name (and profile) where save_program was given it."""
    import jax

    metrics = read_metrics(path)
    try:
        state = jax.device_put(_restore_state(path, like, env, physics))
    except Exception as e:  # orbax raises many types for a cut-off folder
        first = str(e).splitlines()[0][:200] if str(e) else ""
        if "tree structures do not match" in first:  # complete, but not the layout this program has
            raise StateError(f"{path}: the saved state has another layout than this program's state (saved "
                             f"with another physics profile or another version of ppo_jax), so it cannot be "
                             f"resumed; delete the folder to start it again") from None
        raise StateError(f"{path}: the saved state cannot be read, it is cut off or corrupt "
                         f"({type(e).__name__}: {first})") from None
    done = int(np.asarray(state.iteration).reshape(-1)[0])
    if np.shape(metrics["env_steps"])[1] != done:
        raise StateError(f"{path}: the state is at iteration {done} but its metrics hold "
                         f"{np.shape(metrics['env_steps'])[1]} iterations")
    return state, metrics


def initial_state(p: Plan, env_name: str, key: tuple):
    """(trainer, vmapped initial TrainState, stacked HParams) of one program's runs."""
    import jax
    from ppo_jax import make_trainer, stack

    index = p.programs[key]
    trainer = make_trainer(p.configs[(env_name, key)])
    m = sharding.mesh(jax.local_devices()[:1])  # placed as run_program places one device's runs
    hp = sharding.place(jax.device_get(stack([p.hparams[i] for i in index])), m)
    seeds = sharding.place(np.array([p.runs[i]["seed"] for i in index], dtype=np.uint32), m)
    init = jax.jit(init_runs(trainer), out_shardings=sharding.runs_sharding(m))
    return trainer, init(seeds, hp), hp


def init_runs(trainer):
    """init(seeds uint32 [r], hp [r]) -> the runs' initial TrainStates: `trainer.init` vmapped,
    named init so that `initial_state` and `run_program` share one compile-cache entry."""
    import jax

    def init(seed, h):
        return trainer.init(jax.random.key(seed), h)

    return jax.vmap(init)


def layout(n_runs: int, n_devices: int, group_size: int | None = None) -> tuple[int, int, int]:
    """(groups, runs per group, padded runs) of n_runs over n_devices, in sequential groups of at
    most group_size runs (None: one group); a group's runs are a multiple of n_devices, and the
    last run's copies fill the rest."""
    size = min(group_size or n_runs, n_runs)
    size = n_devices * -(-size // n_devices)
    groups = -(-n_runs // size)
    return groups, size, groups * size - n_runs


def run_program(p: Plan, env_name: str, key: tuple, name: str, chunks: int = 20, progress: Progress | None = None,
                deadline=None, saved: Path | None = None, hooks=(), devices=None, group_size: int | None = None,
                gather_state: bool | None = None) -> ProgramResult:
    """Train the plan's runs of one program on one task, in about `chunks` chunks of one length.

    deadline: a time.perf_counter() value; no chunk starts that would end after it, judged by
    the time the last chunk took; the first chunk always runs, so the metrics hold at least
    one chunk and may hold fewer than the config's iterations.
    saved: a state folder written by `save_program`: training goes on from its state, and the
    metrics returned begin with its metrics.
    devices: the run axis is split over these (default: every process's devices), padded with
    copies of the last run, dropped from everything returned; group_size: at most this many
    runs at once, the groups taking turns at each chunk (see `layout`).
    gather_state: give hooks the state gathered to the host (default: when there are hooks);
    every process must pass the same.
    """
    import jax
    from ppo_jax import make_trainer, stack

    progress = progress or LineProgress(chunks)
    cfg = p.configs[(env_name, key)]
    index = p.programs[key]
    r = len(index)
    devs = devices or sharding.devices()
    mesh = sharding.mesh(devs)
    groups, size, n_pad = layout(r, len(devs), group_size)
    trainer = make_trainer(cfg)
    hp = sharding.pad(jax.device_get(stack([p.hparams[i] for i in index])), n_pad)
    seeds = sharding.pad(np.array([p.runs[i]["seed"] for i in index], dtype=np.uint32), n_pad)
    labels = list(dict.fromkeys(p.runs[i]["variant"] for i in index))
    profile = {} if cfg.physics == "faithful" else {"physics": cfg.physics}  # what a saved state needs
    runs = [{"env": env_name, **profile, **p.runs[i]} for i in index]
    tag = f"[{p.sweep.name}] {program_name(env_name, key)}"
    gather_state = bool(hooks) if gather_state is None else gather_state

    t0 = time.perf_counter()
    progress.compiling(tag, r, cfg.num_iterations, cfg.batch_size)
    if len(devs) > 1 or n_pad or groups > 1:
        progress.message(f"{tag}: {r} runs on {len(devs)} device(s)" + (f" in {groups} groups of {size}" if groups > 1 else "")
                         + (f", padded with {n_pad} copies of the last run (not in the results)" if n_pad else ""))
    init_one = init_runs(trainer)
    out = sharding.runs_sharding(mesh)
    init = jax.jit(init_one, out_shardings=out)
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None, None)), static_argnums=2, donate_argnums=0,
                  out_shardings=(out, out))  # the chunk's first iteration unbatched: schedules branch
    part = [slice(g * size, (g + 1) * size) for g in range(groups)]
    hps = [sharding.place(sharding.take(hp, s.start, s.stop), mesh) for s in part]
    parts, start = [], 0
    if saved is None:
        states = [init(sharding.place(seeds[s], mesh), h) for s, h in zip(part, hps)]
        states = states if groups == 1 else [sharding.gather(s) for s in states]
    else:
        like = jax.eval_shape(init_one, seeds[:r], sharding.take(hp, 0, r))
        state, prior = restore_program(saved, like, env_name, cfg.physics)
        host = sharding.pad(state, n_pad)
        states = [sharding.take(host, s.start, s.stop) for s in part]
        states = [sharding.place(states[0], mesh)] if groups == 1 else states
        parts, start = [prior], int(np.shape(prior["env_steps"])[1])
        progress.message(f"{tag}: resumed from {saved} at iteration {start}")

    def on_device(s):
        return s if groups == 1 else sharding.place(s, mesh)

    def host_state():
        return sharding.take(sharding.concat([sharding.gather(s) if groups == 1 else s for s in states]), 0, r)

    remaining = cfg.num_iterations - start
    # A resumed run keeps the uninterrupted run's chunk length where it fits, so that its
    # program is the same one and the compile cache loads it instead of compiling again.
    n = chunk_size(cfg.num_iterations, chunks)
    if remaining % n:  # cut at another chunk length
        n = chunk_size(remaining, chunks)
    count = remaining // n

    def first(i):  # a chunk's first iteration, whole on every device
        return sharding.replicated(np.int32(i), mesh)

    compiled = run.lower(sharding.abstract(states[0], mesh), hps[0], n, first(start)).compile() if count else None
    compile_s = time.perf_counter() - t0
    peak = memory.compiled_bytes(compiled) if count else None
    memory.check_compiled(peak, memory.device_limit(devs), tag)
    if count:
        progress.compiled(tag, compile_s)
    else:
        progress.message(f"{tag}: already complete")

    variant_of = np.array([p.runs[i]["variant"] for i in index])
    done, t1, last = 0, time.perf_counter(), 0.0
    for _ in range(count):
        if done and not sharding.lead_decides(chunk_fits(time.perf_counter(), last, deadline)):
            progress.message(f"{tag}: --max-seconds: the next chunk ({last:.1f} s) would end after the budget; "
                             f"stopped after {start + done}/{cfg.num_iterations} iterations")
            break
        tc = time.perf_counter()
        got = []
        for g in range(groups):
            states[g], m = compiled(on_device(states[g]), hps[g], first(start + done))
            states[g] = states[g] if groups == 1 else sharding.gather(states[g])
            got.append(sharding.gather(m))
        chunk = {k: v.astype(np.float64) for k, v in sharding.take(sharding.concat(got), 0, r).items()}
        chex.assert_shape(list(chunk.values()), (r, n))  # what hooks and progress are given
        parts.append(chunk)
        last = time.perf_counter() - tc
        kept = host_state() if gather_state else None
        for hook in hooks:
            hook.chunk(name, runs, chunk, start + done, kept)
        done += n
        elapsed = time.perf_counter() - t1
        latest = latest_returns(np.concatenate([x["episode_return"] for x in parts], axis=1), variant_of, labels)
        progress.advance(tag, start + done, done * cfg.batch_size * r / max(elapsed, 1e-9), latest)
    progress.close(tag)
    train_s = time.perf_counter() - t1
    metrics = {k: np.concatenate([x[k] for x in parts], axis=1) for k in parts[0]}
    timing = {"compile_s": compile_s, "train_s": train_s, "iterations": start + done, "chunk_iterations": n,
              "env_steps_per_s": done * cfg.batch_size * r / max(train_s, 1e-9),
              "devices": len(devs), "groups": groups, "padded_runs": n_pad, "xla_peak_bytes": peak}
    if saved is not None:
        timing["resumed_at"] = start
    return ProgramResult(name, env_name, key, index, metrics, timing, host_state())


def run_plan(p: Plan, progress: Progress | None = None, chunks: int = 20, max_seconds=None,
             resume: Path | None = None, hooks=(), devices=None, group_sizes: dict | None = None,
             gather_state: bool | None = None) -> PlanResult:
    """Every program of the plan on every task, within max_seconds of wall-clock if given.

    Programs not yet started once max_seconds has passed are skipped (the first always runs),
    and every run is cut to the iterations that all programs reached.
    resume: a run folder's state/; a program saved there goes on from its saved iteration, one
    not saved there starts afresh.
    devices, gather_state: as run_program's; group_sizes: {(env, static key): runs at once}
    (memory.group_sizes), one group for a program not in it.
    """
    progress = progress or LineProgress(chunks)
    deadline = None if max_seconds is None else time.perf_counter() + max_seconds
    runs, blocks, timings, programs, skipped = [], [], {}, [], []
    try:
        for env_name in p.envs:
            by_run = [None] * len(p.runs)
            for n, (key, index) in enumerate(p.programs.items()):
                label = program_name(env_name, key)
                if timings and deadline is not None and sharding.lead_decides(time.perf_counter() > deadline):
                    skipped.append(label)
                    continue
                name = f"{env_name}-{n}"
                saved = resume / name if resume is not None else None
                result = run_program(p, env_name, key, name, chunks, progress, deadline,
                                     saved if saved and saved.exists() else None, hooks, devices,
                                     (group_sizes or {}).get((env_name, key)), gather_state)
                timings[label] = result.timing
                programs.append(result)
                for j, i in enumerate(index):
                    by_run[i] = {k: v[j] for k, v in result.metrics.items()}
            runs += [{"run": len(runs) + k, "env": env_name, **p.runs[i]}
                     for k, i in enumerate(i for i, b in enumerate(by_run) if b is not None)]
            blocks += [b for b in by_run if b is not None]
    finally:
        for hook in hooks:
            hook.close()
    planned = p.configs[next(iter(p.configs))].num_iterations
    reached = min(len(b["env_steps"]) for b in blocks)
    metrics = {k: np.stack([b[k][:reached] for b in blocks]) for k in blocks[0]}
    partial = None
    if skipped or reached < planned:
        partial = {"planned_iterations": planned, "iterations": reached,
                   "planned_runs": len(p.runs) * len(p.envs), "runs": len(runs), "skipped_programs": skipped}
    return PlanResult(runs, metrics, timings, programs, partial)
