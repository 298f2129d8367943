"""`python -m experiments.reproduce NAME --budget SECONDS`: move a named study forward.

A study (a sweep at a preset, `STUDIES`) is far longer than one command, and each command may
run on another, fresh machine. It is split into pieces, one per task, each a sweep run folder
`<root>/NAME/pieces/<task>` written with `--save-state`. A call continues the PARTIAL pieces
and starts new ones, in order, within the budget (compile included, by the sweep's
`--max-seconds`), then merges the finished pieces into `<root>/NAME/merged` (experiments.merge).
`--tasks a,b` runs only those tasks' pieces, so that a CPU can take a study's cheap tasks and
a GPU the rest, the same folder carried between them.
What a call does is on disk when it ends, and a killed call leaves the last periodic save of
its piece, so every call moves the study on from whatever state it finds. `--status` prints
each piece's progress without running anything. `--adopt FOLDER` takes a finished piece from
elsewhere (a committed results folder, which holds no state) as the piece of its task, so a
fresh checkout goes on from the pieces that are already done.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from experiments import backend, preflight
from experiments.files import folder_status

DEFAULT_ROOT = Path("runs/reproduce")


@dataclasses.dataclass(frozen=True)
class Study:
    """A sweep at a preset, one piece per task (the preset's tasks unless `envs` names others);
    every piece trains in about `chunks` chunks per program (the sweep's --progress)."""

    sweep: str
    preset: str
    description: str
    envs: tuple[str, ...] | None = None
    chunks: int = 20


STUDIES = {
    "early_stop": Study("early_stop", "paper", "Dossa et al. (2021): Tables 1-2 and Fig. 1 over the paper's MuJoCo tasks"),
    "heavy_tails": Study("heavy_tails", "paper", "Garg et al. (2021): the heavy-tail study on its 8 MuJoCo tasks"),
    "kl_penalty": Study("kl_penalty", "paper", "Schulman et al. (2017), Table 1: clipping and KL penalties"),
    "code_level": Study("code_level", "paper", "the ten code-level optimizations, each off in turn and on alone"),
    "outer_lr": Study("outer_lr", "paper", "outer-PPO with decay schedules on Humanoid-v5 and Walker2d-v5"),
    "classic": Study("classic", "paper", "PPO at CleanRL's settings beside CleanRL's published returns"),
    "smoke": Study("outer_lr", "tiny", "outer_lr's tiny preset on CartPole and Acrobot: a smoke test of reproduce",
                   envs=("cartpole", "acrobot"), chunks=2),
}


@dataclasses.dataclass(frozen=True)
class Piece:
    """One task of a study and its sweep run folder."""

    study: Study
    env: str
    folder: Path

    @property
    def argv(self) -> list[str]:
        """The sweep's command line of the piece."""
        return [self.study.sweep, "--preset", self.study.preset, "--env", self.env]

    def config(self) -> dict | None:
        """Its config.json, or None where the piece has not started (no folder yet)."""
        path = self.folder / "config.json"
        return preflight.read_json(path) if path.is_file() else None

    def progress(self) -> tuple[int, int]:
        """(iterations done, iterations planned), summed over the piece's programs."""
        from experiments.plan import program_name
        from experiments.sweep import plan_of

        p = plan_of(self.argv)
        total = sum(p.configs[(self.env, key)].num_iterations for key in p.programs)
        config = self.config()
        if config is None:
            return 0, total
        if config.get("complete", True):
            return total, total
        done = 0
        for n, key in enumerate(p.programs):
            npz = self.folder / "state" / f"{self.env}-{n}.npz"
            if npz.is_file():
                with np.load(npz) as f:
                    done += int(np.shape(f["env_steps"])[1])
            elif program_name(self.env, key) in config.get("timings", {}):
                raise ValueError(f"{self.folder}: PARTIAL with no state/{npz.name}; delete the folder to start it again")
        return done, total

    def status(self) -> str:
        return folder_status(self.folder)

    def run(self, seconds: float) -> int:
        """Continue or start the piece for at most `seconds` (the sweep's exit code)."""
        from experiments import sweep

        budget = ["--max-seconds", f"{seconds:.3f}", "--progress", str(self.study.chunks)]
        if self.status() == "partial":
            return sweep.main(["--resume", str(self.folder), *budget])
        return sweep.main([*self.argv, "--out", str(self.folder), "--save-state", "--overwrite", *budget])

    def step_seconds(self) -> float:
        """What its last call needed to move at all: a compile and one chunk, the most of its programs."""
        timings = (self.config() or {}).get("timings", {})
        steps = [t["compile_s"] + t["train_s"] / max(t["iterations"] - t.get("resumed_at", 0), 1) * t["chunk_iterations"]
                 for t in timings.values()]
        return max(steps, default=0.0)


def study_of(name: str) -> Study:
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; known studies: {', '.join(STUDIES)}")
    return STUDIES[name]


def pieces(name: str, root: Path) -> list[Piece]:
    """The pieces of study `name` under `root`, in the order they run."""
    from experiments.sweep import plan_of

    study = study_of(name)
    tasks = study.envs or plan_of([study.sweep, "--preset", study.preset]).envs
    return [Piece(study, env, root / name / "pieces" / env) for env in tasks]


def status_text(name: str, root: Path) -> str:
    """A line per piece: its task, state and iterations done / planned."""
    ps = pieces(name, root)
    merged = root / name / "merged"
    lines = []
    for piece in ps:
        done, total = piece.progress()
        lines.append(f"  {piece.env:<26} {piece.status():<12} {done:>7}/{total} iterations")
    finished = sum(p.status() == "done" for p in ps)
    head = (f"{name} ({study_of(name).sweep} --preset {study_of(name).preset}): {finished} of {len(ps)} pieces "
            f"done; merged: {merged if merged.is_dir() else 'not yet'}")
    return "\n".join([head, *lines])


def _copy_without_state(src: Path, dst: Path, *also: str) -> Path:
    """Replace `dst` by a copy of run folder `src` without its saved state (nor `also`), written
    beside it first so that `dst` is never half a copy."""
    tmp = dst.with_name(dst.name + ".copy")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(src, tmp, ignore=shutil.ignore_patterns("state", "state.*", *also))
    shutil.rmtree(dst, ignore_errors=True)
    tmp.rename(dst)
    return dst


def merge_finished(name: str, root: Path) -> Path | None:
    """Write `<root>/NAME/merged` from the finished pieces (a copy of one, without its state);
    None where none has finished."""
    from experiments.merge import merge

    done = [p.folder for p in pieces(name, root) if p.status() == "done"]
    out = root / name / "merged"
    if not done:
        return None
    if len(done) > 1:
        return merge(out, done, overwrite=True)
    return _copy_without_state(done[0], out)


def chosen(name: str, root: Path, tasks: list[str] | None) -> list[Piece]:
    """The pieces a call may run: all of the study's, or those of `tasks` in the study's order
    (ValueError naming a task the study does not have)."""
    ps = pieces(name, root)
    if tasks is None:
        return ps
    known = [p.env for p in ps]
    bad = [t for t in tasks if t not in known]
    if bad:
        raise ValueError(f"--tasks {','.join(tasks)}: {', '.join(bad)} not a task of {name}; its tasks: "
                         f"{', '.join(known)}")
    return [p for p in ps if p.env in tasks]


def adopt(name: str, root: Path, folder: Path) -> str:
    """Copy the finished run folder `folder` (without its state) in as study `name`'s piece of
    its task, after checking that it ran that piece's runs; a line saying what was done.
    ValueError naming what does not fit."""
    from experiments.sweep import plan_of

    config = preflight.read_json(folder / "config.json") if (folder / "config.json").is_file() else None
    if config is None:
        raise ValueError(f"--adopt {folder}: not a run folder (no config.json)")
    study = study_of(name)
    if (config.get("sweep"), config.get("preset")) != (study.sweep, study.preset):
        raise ValueError(f"--adopt {folder}: a run of {config.get('sweep')} --preset {config.get('preset')}, "
                         f"not {name}'s {study.sweep} --preset {study.preset}")
    if not config.get("complete", True):
        raise ValueError(f"--adopt {folder}: PARTIAL; only a finished piece can be adopted (carry the "
                         "folder with its state under the study's pieces/ to continue it)")
    by_env = {p.env: p for p in pieces(name, root)}
    envs = config.get("envs", [])
    if len(envs) != 1 or envs[0] not in by_env:
        raise ValueError(f"--adopt {folder}: runs {', '.join(envs) or 'no task'}; a piece is one of "
                         f"{', '.join(by_env)}")
    piece = by_env[envs[0]]
    want = sorted((r["variant"], r["seed"]) for r in plan_of(piece.argv).runs)  # the plan's runs of one task
    have = sorted((r["variant"], r["seed"]) for r in config.get("runs", []))
    if have != want:
        raise ValueError(f"--adopt {folder}: its {len(have)} runs are not the {len(want)} runs of {name}'s "
                         f"{piece.env} piece (variants and seeds of `{' '.join(piece.argv)}`)")
    if piece.status() == "done":
        return f"adopt: {name}'s {piece.env} piece is done already; {folder} left out"
    if piece.status() != "not started":
        raise ValueError(f"--adopt {folder}: {piece.folder} holds a {piece.status()} piece; delete it to adopt")
    _copy_without_state(folder, piece.folder, "run.json")  # replaces a folder left by a start that wrote nothing
    return f"adopt: {folder} is {name}'s {piece.env} piece (done)"


def advance(name: str, budget: float, root: Path, clock=time.perf_counter, tasks: list[str] | None = None) -> int:
    """Run the study's next unfinished pieces (of `tasks` only, if given) within `budget`
    seconds, then merge every finished piece; an exit code.

    The first piece of a call always moves on by a chunk at least (as a sweep's first chunk
    always runs); a piece after it starts only if what is left of the budget covers the compile
    and one chunk of the piece before it.
    """
    start, need = clock(), None
    for piece in chosen(name, root, tasks):
        if piece.status() == "done":
            continue
        left = budget - (clock() - start)
        if need is not None and (left <= 0 or left < need):
            break
        print(f"reproduce {name}: {piece.env} ({piece.status()}), {max(left, 0):.0f} s of the budget left", flush=True)
        code = piece.run(max(left, 1e-3))
        if code:
            return code
        need = piece.step_seconds()
        if piece.status() != "done":
            break
    merged = merge_finished(name, root)
    print(status_text(name, root))
    if merged is not None:
        print(f"merged the finished pieces into {merged}/")
    return 0


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m experiments.reproduce", description=__doc__.split("\n\n")[0],
                                epilog="studies: " + "; ".join(f"{k}: {s.description}" for k, s in STUDIES.items()))
    p.add_argument("name", help="the study: " + ", ".join(STUDIES))
    p.add_argument("--budget", type=float, metavar="SECONDS",
                   help="wall-clock seconds to train in, compiles included (not with --status)")
    p.add_argument("--root", type=Path, default=DEFAULT_ROOT, help=f"where studies live (default {DEFAULT_ROOT})")
    p.add_argument("--status", action="store_true", help="print each piece's progress and run nothing")
    p.add_argument("--tasks", metavar="TASK,TASK", type=lambda text: [t for t in text.split(",") if t],
                   help="run only these tasks' pieces (e.g. the cheap ones on a CPU); every finished one is merged")
    p.add_argument("--adopt", metavar="FOLDER", type=Path, action="append", default=[],
                   help="a finished piece's run folder from elsewhere (e.g. benchmarks/results/...), taken as "
                        "the piece of its task before anything runs (repeat for several)")
    return p.parse_args(argv)


def main(argv=None) -> int:
    backend.configure_xla()  # before JAX starts: the pieces' programs read the flags once
    args = _parse(sys.argv[1:] if argv is None else list(argv))
    try:
        chosen(args.name, args.root, args.tasks)  # the study and its tasks, before anything runs
        if not args.status and (args.budget is None or not (math.isfinite(args.budget) and args.budget > 0)):
            raise ValueError(f"--budget {args.budget:g}: give seconds > 0" if args.budget is not None
                             else "give --budget SECONDS (or --status)")
        for folder in args.adopt:
            print(adopt(args.name, args.root, folder))
        if args.status:
            print(status_text(args.name, args.root))
            return 0
        return advance(args.name, args.budget, args.root, tasks=args.tasks)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
