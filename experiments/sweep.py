"""`python -m experiments.sweep NAME`: run a named sweep as one compiled program.

Every run (variant × seed) of one task is vmapped into a single jitted program. Training
runs in chunks of iterations so that progress is printed while it goes; chunking does not
change the numbers (a resumed run equals an uninterrupted one). The results go into a run
folder (metrics.csv, summary.md, config.json, plots) written atomically.

`--max-seconds S` bounds the wall-clock (compile included): no chunk starts that would end
after S by the time the last chunk took, programs not yet started once S has passed are
skipped (the first always runs, each for at least one chunk), every run is cut to the
iterations that all programs reached, and the folder says PARTIAL, with what was planned.

`--save-state` keeps each program's TrainState and metrics under <out>/state/; a PARTIAL
folder written with it can be continued later by `--resume FOLDER` (from each program's saved
iteration, to the numbers an uninterrupted run gives; programs that never started run from
their start), so a sweep longer than one session's or one job's limit goes in pieces.

Compiled programs are kept in JAX's persistent compilation cache (see
experiments/compile_cache.py; `--cache-dir off` turns it off): a rerun, or the same sweep with
other `--set` values, loads its program instead of compiling it.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import re
import shlex
import sys
import time
from pathlib import Path

import numpy as np

import envs
from experiments import compile_cache, sweeps
from experiments.report import final_values, forward_fill, library_versions, write_run_folder


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m experiments.sweep", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", nargs="?", help="the sweep's name (see --list)")
    p.add_argument("--list", action="store_true", help="list the named sweeps and their presets")
    p.add_argument("--preset", help="a preset of the sweep (default: quick)")
    p.add_argument("--env", help="run on this task instead of the preset's")
    p.add_argument("--seeds", type=int, help="seeds per variant")
    p.add_argument("--steps", type=int, help="env steps per run")
    p.add_argument("--grid", action="store_true", help="the sweep's full grid instead of its variants")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a hyperparameter (HParams field) for every run, e.g. --set lr=1e-3")
    p.add_argument("--config", action="append", default=[], metavar="NAME=VALUE",
                   help="override a static setting (Config field), e.g. --config num_envs=32")
    p.add_argument("--out", help="run folder to write (default: runs/<sweep>-<preset>-<time>)")
    p.add_argument("--progress", type=int, default=20, help="about how many progress lines (default 20)")
    p.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    p.add_argument("--max-seconds", type=float, default=None,
                   help="wall-clock budget, compile included: no chunk starts that would end after it "
                        "(by the last chunk's time); what was done is written, marked PARTIAL")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="JAX's persistent compilation cache: a rerun loads the compiled program "
                        "(default $PPO_JAX_CACHE_DIR, else ~/.cache/ppo_jax/xla; 'off' turns it off)")
    p.add_argument("--save-state", action="store_true",
                   help="also save each program's final TrainState (orbax) and metrics under <out>/state/, "
                        "so that a PARTIAL folder can be continued with --resume")
    p.add_argument("--resume", metavar="FOLDER",
                   help="continue a PARTIAL run folder written with --save-state, with its own plan "
                        "(writes FOLDER again unless --out is given; implies --save-state)")
    return p.parse_args(argv)


PLAN_FLAGS = ("sweep", "preset", "env", "seeds", "steps", "grid", "set", "config")  # what a plan is made of


def resume_source(folder, argv) -> tuple[list[str], dict]:
    """The plan's command-line arguments and the old config.json of a folder to continue;
    ValueError if it can't be.

    argv: the resuming command's own arguments, which may not change the plan.
    """
    folder = Path(folder)
    given, defaults = _parse(argv), _parse([])
    changed = [f for f in PLAN_FLAGS if getattr(given, f) != getattr(defaults, f)]
    if changed:
        raise ValueError(f"--resume takes the plan from {folder}/config.json; drop "
                         + ", ".join("the sweep name" if f == "sweep" else "--" + f for f in changed))
    if not (folder / "config.json").is_file():
        raise ValueError(f"--resume {folder}: no config.json there (not a run folder)")
    old = json.loads((folder / "config.json").read_text())
    if old.get("complete", True):
        raise ValueError(f"--resume {folder}: that run is complete; nothing to continue")
    if not (folder / "state").is_dir():
        raise ValueError(f"--resume {folder}: no state/ folder; only a run written with --save-state "
                         "can be continued")
    bare = [d.name for d in (folder / "state").iterdir() if d.is_dir() and not d.with_name(d.name + ".npz").exists()]
    if bare or "argv" not in old:  # both came with --resume
        what = f"state/{bare[0]} has no metrics ({bare[0]}.npz)" if bare else "config.json has no argv"
        raise ValueError(f"--resume {folder}: {what}; it was written before --resume existed and cannot be continued")
    return old["argv"], old


def _listing() -> str:
    lines = []
    for s in sweeps.SWEEPS.values():
        lines.append(f"{s.name}: {s.description}")
        for name, pr in s.presets.items():
            default = " (default)" if name == s.default_preset else ""
            lines.append(f"    --preset {name}{default}: {pr.description}")
    return "\n".join(lines)


@dataclasses.dataclass
class Plan:
    """Everything a sweep will run, checked before anything compiles.

    Runs are variant-major, then seed. Variants with static overrides run as programs of
    their own: `programs` maps each distinct static override (a sorted tuple of items) to
    the indices of its runs, and `configs[(env, key)]` is that program's Config.
    """

    sweep: sweeps.Sweep
    preset_name: str
    envs: tuple[str, ...]
    seeds: int
    variants: list
    configs: dict
    programs: dict
    hparams: list
    runs: list


def parse_overrides(items: list[str], kind: str) -> dict:
    """["lr=1e-3", "hidden_sizes=64,64"] -> {"lr": 0.001, "hidden_sizes": (64, 64)}."""
    out = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--{kind} takes NAME=VALUE, got {item!r}")
        if "," in text:
            out[name] = tuple(int(x) for x in text.split(",") if x)
            continue
        for conv in (int, float):
            try:
                out[name] = conv(text)
                break
            except ValueError:
                pass
        else:
            out[name] = {"true": True, "false": False}.get(text.lower(), text)
    return out


def _config(fields: dict):
    from ppo_jax import Config

    known = {f.name for f in dataclasses.fields(Config)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ValueError(f"unknown Config field(s) {unknown}; known: {sorted(known)}")
    return Config(**fields).validate()


def plan(sweep_name, preset=None, env=None, seeds=None, steps=None, grid=False,
         hparams=None, config=None) -> Plan:
    """Resolve and validate a sweep; raises ValueError with the bad value and what is allowed.

    hparams / config: overrides of HParams / Config fields for every run.
    """
    from ppo_jax import HParams

    sw = sweeps.get(sweep_name)
    preset_name = preset or sw.default_preset
    if preset_name not in sw.presets:
        raise ValueError(f"unknown preset {preset_name!r} for sweep {sw.name!r}; "
                         f"known presets: {', '.join(sw.presets)}")
    pr = sw.presets[preset_name]
    task_names = (envs.canonical(env),) if env else tuple(envs.canonical(e) for e in pr.envs)
    n_seeds = pr.seeds if seeds is None else seeds
    if n_seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {n_seeds}")
    n_steps = pr.steps if steps is None else steps
    if n_steps < 1:
        raise ValueError(f"--steps must be >= 1, got {n_steps}")
    variants = (pr.variants or sw.variants)(grid)
    configs, programs, per_run, runs = {}, {}, [], []
    for v in variants:
        key = tuple(sorted(v.config.items()))
        for e in task_names:
            if (e, key) not in configs:
                configs[(e, key)] = _config({**sw.config, **pr.config, **(config or {}), **v.config,
                                             "env": e, "total_env_steps": n_steps})
        hp = HParams.make(**{**pr.hparams, **(hparams or {}), **v.hparams})
        hp.validate(configs[(task_names[0], key)])
        for seed in range(n_seeds):
            programs.setdefault(key, []).append(len(runs))
            per_run.append(hp)
            runs.append({"variant": v.label, "seed": seed, **{k: float(getattr(hp, k)) for k in sw.swept}})
    iterations = {c.num_iterations for c in configs.values()}
    if len(iterations) > 1:
        raise ValueError(f"the sweep's static variants give different numbers of iterations {sorted(iterations)}; "
                         f"choose --steps so that every batch size divides it")
    return Plan(sw, preset_name, task_names, n_seeds, variants, configs, programs, per_run, runs)


def plan_of(argv: list[str]) -> Plan:
    """The Plan that a command line of this module (as config.json's "argv" keeps it) runs."""
    a = _parse(argv)
    return plan(a.sweep, a.preset, a.env, a.seeds, a.steps, a.grid, parse_overrides(a.set, "set"),
                parse_overrides(a.config, "config"))


def chunk_size(total: int, wanted: int) -> int:
    """The largest divisor of `total` iterations that is at most ⌈total / wanted⌉.

    Every chunk then has one size, so the program compiles once (a remainder chunk of another
    length would be a second compile of the whole program, doubling the compile time).
    """
    target = max(1, -(-total // max(wanted, 1)))
    return max(d for d in range(1, target + 1) if total % d == 0)


def chunk_fits(now: float, last_chunk_s: float, deadline: float | None) -> bool:
    """Whether a chunk started now, taking as long as the last one, ends by the deadline."""
    return deadline is None or now + last_chunk_s <= deadline


def _latest(x: np.ndarray) -> str:
    """The mean of the finite values in x, or a note that no episode has finished yet."""
    ok = np.isfinite(x)
    return f"{x[ok].mean():.1f}" if ok.any() else "no episode ended yet"


def run_program(p: Plan, env_name: str, key: tuple, progress: int = 20, log=print, deadline=None,
                saved: Path | None = None):
    """Train the plan's runs of one program on one task; returns (metrics {name: [r, I]}, timings, state).

    deadline: a time.perf_counter() value; no chunk starts that would end after it, judged by
    the time the last chunk took; the first chunk always runs, so I is at least one chunk and
    may be fewer than the config's iterations.
    saved: a state folder written by `save_program` (from --save-state): training goes on from
    its state, and the metrics returned begin with its metrics.
    """
    import jax
    from ppo_jax import make_trainer, stack

    cfg = p.configs[(env_name, key)]
    index = p.programs[key]
    trainer = make_trainer(cfg)
    hp = stack([p.hparams[i] for i in index])
    keys = jax.vmap(jax.random.key)(np.array([p.runs[i]["seed"] for i in index], dtype=np.uint32))
    labels = list(dict.fromkeys(p.runs[i]["variant"] for i in index))
    tag = f"[{p.sweep.name}] {env_name}" + (f" {dict(key)}" if key else "")
    log(f"{tag}: {len(index)} runs ({len(labels)} variants × {p.seeds} seeds), {cfg.num_iterations} "
        f"iterations of {cfg.batch_size} env steps per run, {cfg.num_epochs} epochs max, on {jax.devices()[0]}")

    t0 = time.perf_counter()
    init = jax.jit(jax.vmap(trainer.init))
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None)), static_argnums=2, donate_argnums=0)
    parts, start = [], 0
    if saved is None:
        state = init(keys, hp)
    else:
        state, prior = restore_program(saved, jax.eval_shape(init, keys, hp))
        parts, start = [prior], int(np.shape(prior["env_steps"])[1])
        log(f"{tag}: resumed from {saved} at iteration {start}")
    remaining = cfg.num_iterations - start
    # A resumed run keeps the uninterrupted run's chunk length where it fits, so that its
    # program is the same one and the compile cache loads it instead of compiling again.
    n = chunk_size(cfg.num_iterations, progress)
    if remaining % n:  # cut at another chunk length
        n = chunk_size(remaining, progress)
    count = remaining // n
    every = max(1, round(count / max(progress, 1)))  # print about `progress` lines
    compiled = run.lower(state, hp, n).compile() if count else None
    compile_s = time.perf_counter() - t0
    log(f"{tag}: compiled in {compile_s:.1f} s" if count else f"{tag}: already complete")

    variant_of = np.array([p.runs[i]["variant"] for i in index])
    done, t1, last = 0, time.perf_counter(), 0.0
    for c in range(count):
        if done and not chunk_fits(time.perf_counter(), last, deadline):
            log(f"{tag}: --max-seconds: the next chunk ({last:.1f} s) would end after the budget; "
                f"stopped after {start + done}/{cfg.num_iterations} iterations")
            break
        tc = time.perf_counter()
        state, m = compiled(state, hp)
        parts.append(jax.tree.map(lambda x: np.asarray(x, np.float64), jax.device_get(m)))
        last = time.perf_counter() - tc
        done += n
        if (c + 1) % every and c + 1 < count:
            continue
        elapsed = time.perf_counter() - t1
        # an iteration in which no episode ended logs NaN (HalfCheetah's 1000-step episodes end
        # once in ~31 iterations of 64 envs × 32 steps), so show the latest finished return
        final = final_values(forward_fill(np.concatenate([x["episode_return"] for x in parts], axis=1)))
        shown = "  ".join(f"{v}: {_latest(final[variant_of == v])}" for v in labels[:4])
        more = f"  (+{len(labels) - 4} more)" if len(labels) > 4 else ""
        log(f"  iter {start + done}/{cfg.num_iterations}  {(start + done) * cfg.batch_size:,} steps/run  "
            f"{elapsed:.1f} s  {done * cfg.batch_size * len(index) / max(elapsed, 1e-9):,.0f} steps/s  "
            f"| {shown}{more}")
    train_s = time.perf_counter() - t1
    metrics = {k: np.concatenate([x[k] for x in parts], axis=1) for k in parts[0]}
    timing = {"compile_s": compile_s, "train_s": train_s, "iterations": start + done, "chunk_iterations": n,
              "env_steps_per_s": done * cfg.batch_size * len(index) / max(train_s, 1e-9)}
    if saved is not None:
        timing["resumed_at"] = start
    return metrics, timing, state


def save_program(path: Path, state, metrics: dict) -> None:
    """A program's vmapped TrainState (orbax, folder `path`) and its metrics so far (`path`.npz)."""
    from ppo_jax import checkpoint

    checkpoint.save(path, state)
    np.savez(path.with_name(path.name + ".npz"), **metrics)


def restore_program(path: Path, like):
    """(state, metrics) written by save_program; `like` gives the state's structure."""
    import jax
    from ppo_jax import checkpoint

    with np.load(path.with_name(path.name + ".npz")) as f:
        metrics = {k: f[k] for k in f.files}
    state = jax.device_put(checkpoint.restore(path, like))
    done = int(np.asarray(state.iteration).reshape(-1)[0])
    if np.shape(metrics["env_steps"])[1] != done:
        raise ValueError(f"{path}: the state is at iteration {done} but its metrics hold "
                         f"{np.shape(metrics['env_steps'])[1]} iterations")
    return state, metrics


def run_plan(p: Plan, progress: int = 20, log=print, max_seconds=None, resume: Path | None = None):
    """Every program of the plan on every task, within max_seconds of wall-clock if given.

    Returns (runs, metrics {name: [R, I]}, timings, states {program name: (vmapped TrainState,
    its metrics)}, partial): partial is None when everything ran, else a dict saying what was cut.
    resume: a run folder's state/ (from --save-state); a program saved there goes on from its
    saved iteration, one not saved there starts afresh.
    """
    deadline = None if max_seconds is None else time.perf_counter() + max_seconds
    runs, blocks, timings, states, skipped = [], [], {}, {}, []
    for env_name in p.envs:
        by_run = [None] * len(p.runs)
        for n, (key, index) in enumerate(p.programs.items()):
            name = f"{env_name} {dict(key)}" if key else env_name
            if timings and deadline is not None and time.perf_counter() > deadline:
                skipped.append(name)
                continue
            saved = resume / f"{env_name}-{n}" if resume is not None else None
            metrics, timings[name], state = run_program(
                p, env_name, key, progress, log, deadline, saved if saved and saved.exists() else None)
            states[f"{env_name}-{n}"] = (state, metrics)
            for j, i in enumerate(index):
                by_run[i] = {k: v[j] for k, v in metrics.items()}
        runs += [{"run": len(runs) + k, "env": env_name, **p.runs[i]}
                 for k, i in enumerate(i for i, b in enumerate(by_run) if b is not None)]
        blocks += [b for b in by_run if b is not None]
    planned = p.configs[next(iter(p.configs))].num_iterations
    reached = min(len(b["env_steps"]) for b in blocks)
    metrics = {k: np.stack([b[k][:reached] for b in blocks]) for k in blocks[0]}
    partial = None
    if skipped or reached < planned:
        partial = {"planned_iterations": planned, "iterations": reached,
                   "planned_runs": len(p.runs) * len(p.envs), "runs": len(runs), "skipped_programs": skipped}
    return runs, metrics, timings, states, partial


def _extra(report, states, partial=None):
    """The run folder's extra writer: the sweep's own tables, and the final states if asked."""
    def extra(folder, runs, metrics):
        text = report(folder, runs, metrics) if report else ""
        if states:
            for name, (state, program_metrics) in states.items():
                save_program(folder / "state" / name, state, program_metrics)
            text += ("\nFinal TrainStates (vmapped over the program's runs, in run order): "
                     f"{', '.join('state/' + n for n in states)} (`ppo_jax.checkpoint.restore`), each "
                     "with its metrics (`.npz`)"
                     + ("; `--resume` continues this folder.\n" if partial else ".\n"))
        return text
    return extra


def lapack_warning(env_names, backend: str, jax_version: str) -> str | None:
    """A warning for MJX tasks on the CPU under jaxlib 0.10.0–0.11.1, else None.

    Those versions split a batched LAPACK call (MJX's Cholesky factor and solves of the mass
    matrix) over XLA's CPU thread pool and block a pool thread until the pieces finish; when as
    many such calls run at once as the pool has threads, the program stops for good (seen once:
    Humanoid, 512 envs, 2 CPUs). jax's commit 859992407d (2026-07-21) removed that path from
    open-source builds; releases up to 0.11.0 still have it. ppo_jax's own init avoids it
    (networks.orthogonal); a larger pool (PJRT_NPROC) makes every thread waiting at once less likely.
    """
    version = tuple(int(x) for x in re.findall(r"\d+", jax_version)[:3])
    if backend != "cpu" or not ((0, 10, 0) <= version < (0, 11, 2)) or "PJRT_NPROC" in os.environ:
        return None
    mjx = [e for e in env_names if envs.backend(e) == "mjx"]
    if not mjx:
        return None
    return (f"warning: {', '.join(mjx)} on the CPU with jax {jax_version}: batched LAPACK calls in MJX "
            f"can deadlock XLA's CPU thread pool in this jax version (a run that stops using CPU "
            f"and never prints again). Upgrade jax, or run with PJRT_NPROC=16 (a larger pool).")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parse(argv)
    if args.list:
        print(_listing())
        return 0
    if not args.sweep and not args.resume:
        print("name a sweep, or --list to see them:\n" + _listing(), file=sys.stderr)
        return 2
    if args.max_seconds is not None and args.max_seconds <= 0:
        print(f"error: --max-seconds must be > 0, got {args.max_seconds}", file=sys.stderr)
        return 2
    old, plan_argv = None, argv
    try:
        if args.resume:
            plan_argv, old = resume_source(args.resume, argv)
        p = plan_of(plan_argv)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or args.resume or f"runs/{p.sweep.name}-{p.preset_name}-{stamp}")
    replacing_resumed = args.resume and out.resolve() == Path(args.resume).resolve()
    if out.exists() and not args.overwrite and not replacing_resumed:
        print(f"error: {out} exists; pass --overwrite or another --out", file=sys.stderr)
        return 2
    save_state = args.save_state or bool(args.resume)

    import jax
    t_start = time.perf_counter()
    cache = compile_cache.enable(args.cache_dir)
    print(f"compile cache: {cache if cache else 'off'}", flush=True)
    note = lapack_warning(p.envs, jax.default_backend(), jax.__version__)
    if note:
        print(note, file=sys.stderr)
    resume = Path(args.resume) / "state" if args.resume else None
    runs, metrics, timings, states, partial = run_plan(p, args.progress, max_seconds=args.max_seconds,
                                                       resume=resume)
    title = f"{p.sweep.name} ({p.preset_name})"
    if partial:
        title += (f" — PARTIAL: --max-seconds {args.max_seconds:g} stopped it after "
                  f"{partial['iterations']}/{partial['planned_iterations']} iterations, "
                  f"{partial['runs']}/{partial['planned_runs']} runs")
    config = {
        "command": "python -m experiments.sweep " + shlex.join(plan_argv), "argv": plan_argv,
        "sweep": p.sweep.name, "preset": p.preset_name, "grid": args.grid, "seeds": p.seeds,
        "envs": list(p.envs),
        "configs": {f"{e} {dict(k)}" if k else e: dataclasses.asdict(c) for (e, k), c in p.configs.items()},
        "hparams": [{k: float(v) for k, v in dataclasses.asdict(h).items()} for h in p.hparams],
        "runs": runs, "timings": timings, "complete": partial is None, "partial": partial,
        "versions": library_versions(), "xla_flags": os.environ.get("XLA_FLAGS"),  # command buffers change the speed
        "device": str(jax.devices()[0]), "device_kind": jax.devices()[0].device_kind,
        "compile_cache": str(cache) if cache else None, "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "wall_s": time.perf_counter() - t_start,  # compiles and training, before the files are written
    }
    if old is not None:  # what each earlier command of this run did
        config["earlier"] = old.get("earlier", []) + [
            {k: old.get(k) for k in ("command", "resume_command", "timings", "partial", "device",
                                     "device_kind", "versions", "xla_flags", "date", "wall_s")}]
        config["resume_command"] = "python -m experiments.sweep " + shlex.join(argv)
    folder = write_run_folder(out, config, runs, metrics, list(p.sweep.swept),
                              title=title, overwrite=args.overwrite or replacing_resumed,
                              extra=_extra(p.sweep.report, states if save_state else None, partial))
    print(f"\nwrote {folder}/ (metrics.csv, summary.md, config.json, plots)\n")
    if partial:
        print(f"to continue it: python -m experiments.sweep --resume {shlex.quote(str(folder))}\n" if save_state
              else "(a PARTIAL run written with --save-state can be continued later with --resume)\n")
    print((folder / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
