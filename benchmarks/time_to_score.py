"""Wall-clock to Brax PPO's score: Brax PPO and ppo_jax at Brax's config, one card.

    python -m benchmarks.time_to_score [--env brax_ant] [--steps 20000000] [--seeds 1,3,8]
                                       [--variants brax_like_norm] [--brax-seeds 1] [--evals 21]
                                       [--evaluation inside|apart|apart_cb]
                                       [--resume JSON ...] [--max-seconds S] [--tiny] [--out DIR]

Brax PPO runs first, once per `--brax-seeds` seed, with its deterministic evaluation
(`deterministic_eval=True`, 128 envs, 1000 steps) about `--evals` times, on the same grid of env
steps as ppo_jax's evaluations and to the same last step; the mean of its runs' final eval returns
is the score. Then ppo_jax at `brax_config.BRAX_CONFIGS[env]` with the same protocol in the program
(`Config.eval_every`, 128 envs, 1000 steps), for each of `--variants` (VARIANTS: `brax_config` as
it is, `brax_like` with Brax's SiLU and constant reward scale 10, `brax_like_tanh` that and Brax's
tanh-squashed Gaussian of state-dependent std, `brax_like_unroll` that and Brax's advantage,
`Config.gae_unroll` at Brax's unroll length, `brax_like_all` that and Brax's LeCun init and Adam
ε, `brax_like_adv` that and Brax's advantage form and dropped truncations, `brax_like_norm`
that and Brax's observation statistics, updated before the losses and unclipped) each count of
`--seeds` vmapped in one program, trained in chunks of eval_every iterations so that every
evaluation has a host-side time. `--evaluation apart` compiles the training program without
the evaluation and `Trainer.evaluate` as its own program on a second thread at the same time
(XLA's compile releases the GIL), then evaluates a copy of each chunk's policy once that program
is ready, while the card trains on: the same episodes as inside (the same keys and states), with
its compile off the path to the first chunk; each evaluation's time is when its result is on the
host. `apart_cb` compiles that evaluation program with XLA's command buffers (CUDA graphs,
`compile_flags.CB`), which replay each step's kernels of its 1000-step loop at once, and the
training program without them (they slowed Ant's training). For each:
  time_to_score_s         from the run's start (compile included) to the first evaluation at
                          or above the score; for vmapped seeds, per seed, the mean over seeds
                          and the last seed to get there;
  steady_time_to_score_s  the same from the end of the compile;
  returns_at              the eval return nearest 5M, 10M and 20M env steps (with its step);
  eval_s                  one evaluation alone (ppo_jax; timed apart after training), so the
                          evaluations' share of the wall-clock can be taken out.
Writes time_to_score.json and time_to_score.md to --out after every run, so a call cut short
keeps the runs it finished; `--max-seconds S` starts only the runs expected to end within S
seconds (the slowest earlier run of the kind, 10% over; one with no estimate only as the call's
first) and lists the rest. A study longer than one call goes in pieces: `--resume` an earlier
time_to_score.json (same task, steps and evals, same card) and only the runs it lacks are made;
`--brax-seeds none` or `--variants none` leaves one side out of a piece, and resuming several
files with nothing left to run merges them, anywhere. `--tiny` shrinks every setting (2,000 steps
on 16 envs unless --steps is given) so the whole path runs on a CPU.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import threading
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import envs
from benchmarks import brax_ppo
from benchmarks.compile_flags import CB
from benchmarks.brax_config import DEFAULT_VARIANT, VARIANTS, brax_config, variants_arg
from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json
from experiments.stats import final_stats
from ppo_jax import Config, HParams, make_trainer, stack

MILESTONES = (5_000_000, 10_000_000, 20_000_000)
EVALUATIONS = ("inside", "apart", "apart_cb")  # where ppo_jax's evaluation is compiled (module doc)
EVAL = dict(eval_envs=128, eval_steps=1000)  # Brax's protocol
TINY_STEPS = 2_000
TINY_PPO = dict(num_envs=16, num_steps=10, num_minibatches=4, num_epochs=2, hidden_sizes=(32, 32),
                critic_hidden_sizes=(32, 32), eval_envs=8, eval_steps=50)
# Brax's batch as TINY_PPO's, 16 envs × 10 steps, so that both run on one evaluation grid
TINY_BRAX = dict(num_envs=16, batch_size=16, num_minibatches=2, unroll_length=5, num_updates_per_batch=2,
                 num_eval_envs=8, episode_length=50)


def first_reach(steps, times, returns, score) -> dict:
    """{step, s} of the first evaluation at or above `score`; Nones where none is. [evals] each."""
    hit = np.flatnonzero(np.asarray(returns) >= score)
    if hit.size == 0:
        return {"step": None, "s": None}
    return {"step": int(steps[hit[0]]), "s": float(times[hit[0]])}


def returns_at(steps, returns, milestones) -> dict:
    """{milestone: {step, return}} of the evaluation nearest each milestone not beyond the last."""
    steps = np.asarray(steps, dtype=float)
    out = {}
    for m in milestones:
        if m > steps[-1] * 1.05:
            continue
        i = int(np.argmin(np.abs(steps - m)))
        out[str(m)] = {"step": int(steps[i]), "return": float(np.asarray(returns)[i])}
    return out


def eval_grid(steps: int, evals: int, batch: int) -> tuple[int, int]:
    """(every, chunks): an evaluation every `every` iterations of `batch` env steps, `chunks`
    times, so that chunks × every × batch is the first whole grid at or above `steps`."""
    every = max(1, round(steps / max(evals - 1, 1) / batch))
    return every, -(-steps // (every * batch))


def brax_settings(env: str, steps: int, evals: int, tiny: bool, seed: int) -> tuple[dict, int]:
    """Brax PPO's train arguments with its deterministic evaluation, and the env steps it is given.

    Brax rounds its run up to whole evaluation intervals; it is given the grid of `eval_grid`
    (num_evals = chunks + 1, the first at step 0) so that it stops where ppo_jax does.
    """
    base = brax_ppo.SETTINGS.get(env.removeprefix("brax_"), brax_ppo.SETTINGS["ant"])
    settings = {**base, "deterministic_eval": True, "num_eval_envs": 128, "episode_length": 1000,
                **(TINY_BRAX if tiny else {}), "seed": seed}
    batch = settings["batch_size"] * settings["unroll_length"] * settings["num_minibatches"]
    every, chunks = eval_grid(steps, evals, batch)
    return {**settings, "num_evals": chunks + 1}, chunks * every * batch


def brax_run(env: str, steps: int, evals: int, tiny: bool, seed: int) -> dict:
    """One Brax PPO run (Brax's `seed`) on ppo_jax's evaluation grid (`brax_settings`)."""
    settings, total = brax_settings(env, steps, evals, tiny, seed)
    return brax_ppo.run(env.removeprefix("brax_"), total, settings)


def brax_summary(runs: list[dict]) -> dict:
    """Brax PPO's runs, all on one grid, as one row; the score is their mean final eval return."""
    steps = [s for s, _ in runs[0]["curve"]]  # one grid: `earlier` takes only runs of this call's
    returns = np.array([[ret for _, ret in r["curve"]] for r in runs])  # [runs, evals]
    times = np.array([r["times_s"] for r in runs])
    mean, score = returns.mean(axis=0), float(returns[:, -1].mean())
    return {"seeds": [r["settings"]["seed"] for r in runs], "score": score,
            "final_eval_return": {"mean": score, "per_run": returns[:, -1].tolist()},
            "wall_s": float(np.mean([r["wall_s"] for r in runs])),
            "time_to_score_s": {"per_run": [first_reach(steps, t, r, score)["s"] for t, r in zip(times, returns)],
                                "mean_of_runs": first_reach(steps, times.mean(axis=0), mean, score)["s"]},
            "returns_at": returns_at(steps, mean, MILESTONES), "last_step": steps[-1], "runs": runs}


def ppo_config(env: str, steps: int, evals: int, tiny: bool, variant: str = "brax_config") -> tuple[Config, HParams]:
    """Brax's config with its evaluation every ~steps/(evals − 1) env steps, the run rounded up to
    whole chunks of eval_every iterations; with VARIANTS[variant]'s changes."""
    cfg_kw, hp_kw = brax_config(env, variant, TINY_BRAX["unroll_length"] if tiny else None)
    cfg = Config(env=env, **{**cfg_kw, **EVAL, **(TINY_PPO if tiny else {})})
    every, chunks = eval_grid(steps, evals, cfg.batch_size)
    return cfg.replace(eval_every=every, total_env_steps=chunks * every * cfg.batch_size).validate(), \
        HParams.make(**hp_kw)


def _snapshot(state):
    """A copy of what `Trainer.evaluate` reads of a state (its params, obs_stats and key), made
    before the next chunk takes the state's buffers."""
    return jax.tree.map(jnp.copy, state.replace(env_state=None, opt_state=None, outer_state=None, returns=None))


def ppo_row(cfg: Config, hp: HParams, seeds: int, variant: str = "brax_config", evaluation: str = "inside") -> dict:
    """ppo_jax's `seeds` runs vmapped, in chunks of eval_every iterations, timed per evaluation;
    `evaluation` of EVALUATIONS: compiled into the training program, or as its own beside it."""
    apart = evaluation != "inside"
    options = {"xla_gpu_enable_command_buffer": CB} if evaluation == "apart_cb" else None
    start = t0 = time.perf_counter()
    trainer = make_trainer(cfg.replace(eval_every=0) if apart else cfg)
    setup_s = time.perf_counter() - t0
    hps = stack([hp] * seeds)
    keys = jax.vmap(jax.random.key)(np.arange(seeds, dtype=np.uint32))
    t0 = time.perf_counter()
    state = jax.jit(jax.vmap(trainer.init))(keys, hps)
    evaluator = {}
    if apart:
        def compile_evaluation():
            try:
                lowered = jax.jit(jax.vmap(trainer.evaluate)).lower(_snapshot(state), hps)
                evaluator["compiled"] = lowered.compile(compiler_options=options)
                evaluator["s"] = time.perf_counter() - t0
            except BaseException as e:  # raised again on the main thread
                evaluator["error"] = e
        thread = threading.Thread(target=compile_evaluation, daemon=True)
        thread.start()
    run = jax.jit(jax.vmap(trainer.run, in_axes=(0, 0, None)), static_argnums=2, donate_argnums=0)
    compiled = run.lower(state, hps, cfg.eval_every).compile()
    compile_s = time.perf_counter() - t0
    steps, times, returns, pending = [], [], [], []

    def evaluate_pending():
        """Evaluate the pending snapshots in order, recording each result's time."""
        while pending:
            step, snap = pending.pop(0)
            r = np.asarray(jax.device_get(evaluator["compiled"](snap, hps)["eval_return"]), dtype=float)
            times.append(time.perf_counter() - t0)
            steps.append(step)
            returns.append(r)

    for chunk in range(1, cfg.num_iterations // cfg.eval_every + 1):
        state, m = compiled(state, hps)
        if not apart:
            m = jax.device_get(m)
            times.append(time.perf_counter() - t0)
            steps.append(int(m["env_steps"][0, -1]))
            returns.append(np.asarray(m["eval_return"][:, -1], dtype=float))
            continue
        pending.append((chunk * cfg.eval_every * cfg.batch_size, _snapshot(state)))
        if "compiled" in evaluator:
            evaluate_pending()
        else:
            jax.block_until_ready(m["env_steps"])  # the card trains while the evaluation compiles
    if apart:
        thread.join()
        if "error" in evaluator:
            raise evaluator["error"]
        evaluate_pending()
    wall_s = time.perf_counter() - t0
    returns = np.stack(returns)  # [evals, seeds]
    times = np.asarray(times)
    mean = returns.mean(axis=1)
    eval_s = eval_seconds(trainer, state, hps, evaluator.get("compiled"))
    extra = {"evaluation": evaluation, "evaluation_compiled_s": evaluator["s"]} if apart else {}
    return {"variant": variant, **extra, "action_dist": cfg.action_dist, "hparams": hp.to_json(), "seeds": seeds,
            "setup_s": setup_s, "compile_s": compile_s, "wall_s": wall_s,
            "steady_env_steps_per_s": seeds * (steps[-1] - steps[0]) / max(times[-1] - times[0], 1e-9)
            if len(steps) > 1 else None,
            "eval_s": eval_s, "total_s": time.perf_counter() - start, "evaluations": len(steps),
            "returns_at": returns_at(steps, mean, MILESTONES),
            "final_eval_return": {"mean": float(mean[-1]), "per_seed": returns[-1].tolist()},
            "curve": {"steps": steps, "times_s": times.tolist(), "eval_return": returns.tolist()}}


def scored(row: dict, score: float | None) -> dict:
    """ppo_jax's row with its times to `score`: per seed, for the mean over seeds, and for the last
    seed to get there; from the run's start and from the end of its compile. None: not reached."""
    c = row["curve"]
    returns = np.asarray(c["eval_return"], dtype=float)  # [evals, seeds]
    if score is None:
        per_seed, of_mean = [None] * returns.shape[1], None
    else:
        per_seed = [first_reach(c["steps"], c["times_s"], returns[:, j], score)["s"] for j in range(returns.shape[1])]
        of_mean = first_reach(c["steps"], c["times_s"], returns.mean(axis=1), score)["s"]
    all_s = max(per_seed) if all(s is not None for s in per_seed) else None
    steady = lambda s: None if s is None else s - row["compile_s"]
    return {**row, "time_to_score_s": {"per_seed": per_seed, "mean_of_seeds": of_mean, "all_seeds": all_s},
            "steady_time_to_score_s": {"per_seed": [steady(s) for s in per_seed], "all_seeds": steady(all_s)}}


def eval_seconds(trainer, state, hps, play=None) -> float:
    """Seconds of one evaluation of every run (`Trainer.evaluate`, the in-program evaluation on
    its own; `play` where it is compiled already), compiled and timed apart (best of 2)."""
    play = play or jax.jit(jax.vmap(trainer.evaluate))
    snap = _snapshot(state)
    jax.block_until_ready(play(snap, hps))
    best = float("inf")
    for _ in range(2):
        t = time.perf_counter()
        jax.block_until_ready(play(snap, hps))
        best = min(best, time.perf_counter() - t)
    return best


def _markdown(result: dict) -> str:
    b = result["brax_ppo"]
    head = [f"# Time to Brax PPO's score, {result['env']} on {result['device_kind']} ({result['date']})", ""]
    if b is None:
        head += ["No Brax PPO run, so no score: merge one in with --resume.", ""]
    else:
        head += [f"Score: Brax PPO's final deterministic eval return, the mean of {len(b['seeds'])} run(s) "
                 f"(Brax's seed {', '.join(map(str, b['seeds']))}), {b['score']:.1f} at {b['last_step']:,} steps.", ""]
    lines = head + ["Time to score: from the program's start, compile included, until the eval return of the seeds' "
                    "mean (Brax PPO: of its runs' mean curve) first reaches the score, and until every seed's has; "
                    "steady: the latter less the compile; × Brax PPO: the seeds' mean time over Brax PPO's.", "",
                    "| run | wall s | compile s | time to score s, mean / every seed | steady s, every seed | × Brax PPO | "
                    "eval s | final eval return (95% interval over seeds) |", "|---|---|---|---|---|---|---|---|"]
    brax_s = None if b is None else b["time_to_score_s"]["mean_of_runs"]
    if b is not None:
        lines.append(f"| Brax PPO × {len(b['seeds'])} | {b['wall_s']:.1f} (mean of runs) | — | {_s(brax_s)} | — | — | — | "
                     f"{_final(b['final_eval_return']['per_run'])} |")
    for r in result["ppo_jax"]:
        t, st = r["time_to_score_s"], r["steady_time_to_score_s"]
        ratio = "—" if None in (brax_s, t["mean_of_seeds"]) else f"{t['mean_of_seeds'] / brax_s:.2f}"
        lines.append(f"| {_name(r)} | {r['wall_s']:.1f} | {r['compile_s']:.1f} | {_s(t['mean_of_seeds'])} / "
                     f"{_s(t['all_seeds'])} | {_s(st['all_seeds'])} | {ratio} | {r['eval_s']:.3f} | "
                     f"{_final(r['final_eval_return']['per_seed'])} |")
    rows = ([("Brax PPO", b["returns_at"])] if b is not None else []) + [(_name(r), r["returns_at"]) for r in result["ppo_jax"]]
    lines += ["", "| run | " + " | ".join(f"return at {m / 1e6:g}M" for m in MILESTONES) + " |",
              "|---|" + "---|" * len(MILESTONES)]
    for name, at in rows:
        cells = [f"{at[str(m)]['return']:.1f} ({at[str(m)]['step']:,})" if str(m) in at else "—" for m in MILESTONES]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _final(per_seed) -> str:
    """The mean over seeds, with its 95% t-interval where there are two or more."""
    mean, low, high, _ = final_stats(per_seed)
    return f"{mean:.1f}" + (f" [{low:.1f}, {high:.1f}]" if len(per_seed) > 1 else "")


def _label(variant: str, evaluation: str) -> str:
    """A ppo_jax row's name in a study: its variant, and how it evaluated where not inside."""
    return variant if evaluation == "inside" else f"{variant}, evaluation {evaluation}"


def _key(row: dict) -> tuple[str, int]:
    return _label(row.get("variant", "brax_config"), row.get("evaluation", "inside")), row["seeds"]


def _name(row: dict) -> str:
    label, seeds = _key(row)
    return f"ppo_jax {label} × {seeds}"


def _s(x) -> str:
    return "not reached" if x is None else f"{x:.1f}"


def _counts(text: str, flag: str, smallest: int) -> list[int]:
    """A comma-separated list of whole numbers >= smallest, or none for "none"."""
    if text == "none":
        return []
    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise SystemExit(f"time_to_score: {flag} {text}: whole numbers separated by commas, or none")
    if any(v < smallest for v in values):
        raise SystemExit(f"time_to_score: {flag} {text}: each must be >= {smallest}")
    return values


def earlier(paths: list[str], env: str, steps: int, evals: int, tiny: bool) -> tuple[dict, dict, str | None]:
    """Brax PPO's runs by seed, ppo_jax's rows by (variant, seeds), and the card, from earlier
    time_to_score.json files of the same task and grid (later files win)."""
    brax, ppo, cards = {}, {}, set()
    for path in paths:
        try:
            old = json.loads(Path(path).read_text())
        except (OSError, ValueError) as e:
            raise SystemExit(f"time_to_score: --resume {path}: not a readable time_to_score.json ({e})")
        args = old.get("args", {})
        theirs = (old.get("env"), args.get("steps"), args.get("evals"), bool(args.get("tiny")))
        if theirs != (env, steps, evals, tiny):
            raise SystemExit(f"time_to_score: --resume {path}: ran env, steps, evals, tiny = {theirs}, "
                             f"not this call's {(env, steps, evals, tiny)}")
        cards.add(old["device_kind"])
        b = old.get("brax_ppo")
        for run in ([] if b is None else b.get("runs", [b])):  # files before several Brax runs hold one
            if run["steps"] != brax_settings(env, steps, evals, tiny, 0)[1]:
                raise SystemExit(f"time_to_score: --resume {path}: its Brax PPO run was given {run['steps']:,} "
                                 "steps, not ppo_jax's evaluation grid (a file from before Brax was given it)")
            if run["settings"]["seed"] in brax:  # GPU runs of one seed differ: a duplicate is not a new draw
                print(f"time_to_score: Brax PPO seed {run['settings']['seed']} again in {path}: keeping this one")
            brax[run["settings"]["seed"]] = {k: run[k] for k in ("env", "steps", "wall_s", "steady_env_steps_per_s",
                                                                   "final_eval_return", "curve", "times_s", "settings")}
        for row in old.get("ppo_jax", []):
            ppo[_key(row)] = row
    if len(cards) > 1:
        raise SystemExit(f"time_to_score: --resume files ran on different cards ({', '.join(sorted(cards))}); "
                         "times compare only on one")
    return brax, ppo, cards.pop() if cards else None


def expected_seconds(piece, brax: dict, ppo: dict) -> float | None:
    """A piece's likely wall-clock from the runs so far, 10% over: ("brax", seed) as the slowest
    Brax PPO run, (variant, seeds) as the slowest ppo_jax row of that many seeds, from its setup
    to its timed evaluation (rows written before `total_s`: a minute for that evaluation's
    compile), or where there is none, as the quickest row of more seeds (vmapping fewer seeds
    takes no longer); None where no such run exists yet."""
    if piece[0] == "brax":
        walls = [r["wall_s"] for r in brax.values()]
    else:
        total = lambda r: r.get("total_s", r["setup_s"] + r["wall_s"] + 60.0)
        walls = [total(r) for r in ppo.values() if r["seeds"] == piece[1]]
        more = [total(r) for r in ppo.values() if r["seeds"] > piece[1]]
        if not walls and more:
            walls = [min(more)]
    return 1.1 * max(walls) if walls else None


def fits(piece, brax: dict, ppo: dict, left: float | None, first: bool) -> bool:
    """Whether a piece starts with `left` seconds of the budget to go (None: no budget). A piece
    with no estimate starts only as a call's first, so that every call moves the study on."""
    if left is None:
        return True
    need = expected_seconds(piece, brax, ppo)
    return first if need is None else need <= left


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="brax_ant", help="a Brax task of ours: brax_ant, brax_humanoid, brax_hopper, ...")
    p.add_argument("--steps", type=int, default=None, help="env steps of every run (default 20M; --tiny: 2,000)")
    p.add_argument("--seeds", default="1,3,8", help="ppo_jax seed counts, each one vmapped program")
    p.add_argument("--variants", default=DEFAULT_VARIANT, type=variants_arg, help=f"ppo_jax variants, of {', '.join(VARIANTS)}; or none")
    p.add_argument("--brax-seeds", default="1", help="Brax PPO's seeds, one run each; or none")
    p.add_argument("--evals", type=int, default=21, help="evaluations per run, the first at step 0 for Brax")
    p.add_argument("--evaluation", choices=EVALUATIONS, default="inside",
                   help="ppo_jax's evaluation compiled into the training program, or as its own program beside it "
                        "(apart_cb: with XLA command buffers)")
    p.add_argument("--resume", action="append", default=[], metavar="JSON",
                   help="an earlier time_to_score.json of this task and grid: its runs are kept, only the "
                        "missing ones run (repeat to merge several)")
    p.add_argument("--max-seconds", type=float, default=None,
                   help="start only the runs expected to end within this many seconds (from the earlier runs' "
                        "wall-clock); the rest are listed for the next call, which --resume's this one's JSON")
    p.add_argument("--tiny", action="store_true", help="tiny settings for a CPU smoke run")
    p.add_argument("--out", default=os.environ.get("OUT") or "runs/benchmarks")
    a = p.parse_args(argv)
    a.steps = a.steps if a.steps is not None else TINY_STEPS if a.tiny else 20_000_000
    if not a.env.startswith("brax_"):
        p.error(f"--env {a.env}: needs one of Brax's tasks (brax_ant, brax_humanoid, ...), which Brax PPO also runs")
    if a.steps < 1 or a.evals < 2:
        p.error(f"--steps must be >= 1 and --evals >= 2, got {a.steps} and {a.evals}")
    if a.max_seconds is not None and not a.max_seconds > 0:
        p.error(f"--max-seconds must be > 0, got {a.max_seconds}")
    seeds = _counts(a.seeds, "--seeds", 1)
    brax_seeds = _counts(a.brax_seeds, "--brax-seeds", 0)
    variants = a.variants
    configs = {v: ppo_config(a.env, a.steps, a.evals, a.tiny, v) for v in variants}  # refused here, before any compile
    brax, ppo, card = earlier(a.resume, a.env, a.steps, a.evals, a.tiny)
    todo_brax = [s for s in brax_seeds if s not in brax]
    todo_ppo = [(v, n) for v in variants for n in seeds if (_label(v, a.evaluation), n) not in ppo]
    here = jax.devices()[0].device_kind
    if card is not None and card != here and (todo_brax or todo_ppo):
        raise SystemExit(f"time_to_score: --resume: the earlier runs are on {card}, this card is {here}: "
                         "times compare only on one card")
    cfg, hp = configs.get("brax_config") or ppo_config(a.env, a.steps, a.evals, a.tiny)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    result = {"env": a.env, "device_kind": card or here, "versions": library_versions(),
              "date": datetime.date.today().isoformat(), "args": vars(a), "xla_flags": os.environ.get("XLA_FLAGS"),
              "config": {k: getattr(cfg, k) for k in ("num_envs", "num_steps", "num_minibatches", "num_epochs",
                                                      "total_env_steps", "eval_every", "eval_envs", "eval_steps")},
              "hparams": hp.to_json()}

    def save():
        """Every run so far, each ppo_jax row against the score of the Brax runs so far."""
        result["brax_ppo"] = brax_summary([brax[s] for s in sorted(brax)]) if brax else None
        score = result["brax_ppo"]["score"] if brax else None
        result["ppo_jax"] = [scored(row, score) for row in ppo.values()]
        write_atomic(out / "time_to_score.json", strict_json(result, indent=1))
        write_atomic(out / "time_to_score.md", _markdown(result))

    save()
    deadline = None if a.max_seconds is None else time.perf_counter() + a.max_seconds
    pieces, ran, left_over = [("brax", s) for s in todo_brax] + todo_ppo, 0, []
    for piece in pieces:
        left = None if deadline is None else deadline - time.perf_counter()
        if not fits(piece, brax, ppo, left, first=ran == 0):
            left_over.append(piece)  # a later, shorter piece may still fit
            continue
        ran += 1
        if piece[0] == "brax":
            s = piece[1]
            brax[s] = brax_run(a.env, a.steps, a.evals, a.tiny, s)
            print(f"BRAX_PPO seed {s}: final eval return {brax[s]['final_eval_return']:.1f} in "
                  f"{brax[s]['wall_s']:.1f} s", flush=True)
        else:
            variant, n = piece
            ppo[_label(variant, a.evaluation), n] = r = ppo_row(*configs[variant], n, variant, a.evaluation)
            print(f"PPO_JAX {_label(variant, a.evaluation)} × {n}: final eval return {_final(r['final_eval_return']['per_seed'])} in "
                  f"{r['wall_s']:.1f} s (compile {r['compile_s']:.1f} s, one evaluation {r['eval_s']:.3f} s)",
                  flush=True)
        save()
    print(_markdown(result))
    if left_over:
        names = ", ".join(f"Brax PPO seed {x}" if kind == "brax" else f"ppo_jax {kind} × {x}" for kind, x in left_over)
        print(f"partial: not started within --max-seconds: {names}; run the command again with "
              f"--resume {out / 'time_to_score.json'}")
    return 0


if __name__ == "__main__":
    envs.configure_xla()
    raise SystemExit(main())
