"""How far each deviation of a task's `fast` physics moves one env step, in MuJoCo's C library.

    python -m benchmarks.physics_drift [TASK ...] [--episodes 4] [--steps 250] [--out DIR]
    python -m benchmarks run physics_drift

For each task, the faithful model (float64, MuJoCo's C library: no JAX, any CPU) is rolled out
under uniform random actions from Gymnasium-like resets (qpos0 + U(±0.1), qvel U(±0.1)), with no
termination, so falls and contacts are visited. Before every env step (frame_skip physics steps)
each variant's model is put in the faithful pre-step state (qpos, qvel, act, warm start) and steps
with the same control, so each step is compared alone, as the parity tests' resynced comparison
does. Variants, each the faithful model with one change (skipped where it changes nothing):
  euler         RK4 → the Euler integrator          implicitfast  RK4 → implicitfast
  solver_4      at most 4 solver and 4 line-search iterations
  solver_1      Newton, 1 solver and 4 line-search iterations (Brax's Ant and Humanoid)
  exclude       the fast profile's excluded body pairs
  fast          the task's whole `fast` profile (envs.make(task, physics="fast"))
Per variant: the error |x − x_faithful| / (1 + |x_faithful|) over qpos and qvel after the step
(median, 99th percentile, max over the steps; the largest element of each step) and the solver's
iterations per physics step (mean, max). What each costs in MJX: benchmarks.physics_split.
A variant's error is the step's sensitivity to that change, not a learning result: chaotic
bodies amplify any change (docs/environments.md has the learning comparison).
Writes physics_drift.json and prints a table.
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import mujoco
import numpy as np

import envs
from benchmarks.env_throughput import FAITHFUL
from envs.mujoco_base import load_model
from experiments.files import library_versions, write_atomic
from experiments.preflight import strict_json

VARIANTS = ("euler", "implicitfast", "solver_4", "solver_1", "exclude", "fast")
RK4 = mujoco.mjtIntegrator.mjINT_RK4


def models(name: str) -> dict[str, mujoco.MjModel]:
    """{variant: MjModel}: 'faithful', then each variant that differs from it (see the docstring)."""
    task = envs.make(name).env
    faithful = task.mj_model
    out = {"faithful": faithful}
    if faithful.opt.integrator == RK4:
        for v, integrator in (("euler", mujoco.mjtIntegrator.mjINT_EULER),
                              ("implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST)):
            out[v] = copy.deepcopy(faithful)
            out[v].opt.integrator = integrator
    m = copy.deepcopy(faithful)
    m.opt.iterations, m.opt.ls_iterations = min(m.opt.iterations, 4), min(m.opt.ls_iterations, 4)
    out["solver_4"] = m
    m = copy.deepcopy(faithful)
    m.opt.solver, m.opt.iterations, m.opt.ls_iterations = mujoco.mjtSolver.mjSOL_NEWTON, 1, 4
    out["solver_1"] = m
    if task.fast.exclude:
        out["exclude"] = load_model(task.xml, task.fast.exclude, **task.options)
    if envs.fast_profile(name):
        out["fast"] = envs.make(name, physics="fast").env.mj_model
    return out


def _copy_state(src: mujoco.MjData, dst: mujoco.MjData) -> None:
    for k in ("qpos", "qvel", "act", "qacc_warmstart", "ctrl"):
        getattr(dst, k)[:] = getattr(src, k)
    dst.time = src.time


def drift(name: str, episodes: int, steps: int, seed: int = 0) -> dict:
    """One task's row: per variant its errors, solver iterations and C step time (see the docstring)."""
    frame_skip = envs.make(name).env.frame_skip
    ms = models(name)
    data = {v: mujoco.MjData(m) for v, m in ms.items()}
    lo, hi = ms["faithful"].actuator_ctrlrange.T
    rng = np.random.default_rng(seed)
    errs = {v: [] for v in ms if v != "faithful"}
    niter = {v: [] for v in ms}
    d0 = data["faithful"]
    for _ in range(episodes):
        mujoco.mj_resetData(ms["faithful"], d0)
        d0.qpos[:] = ms["faithful"].qpos0 + rng.uniform(-0.1, 0.1, ms["faithful"].nq)
        d0.qvel[:] = rng.uniform(-0.1, 0.1, ms["faithful"].nv)
        mujoco.mj_forward(ms["faithful"], d0)
        for _ in range(steps):
            d0.ctrl[:] = rng.uniform(lo, hi)
            for v in ms:
                if v != "faithful":
                    _copy_state(d0, data[v])
            for v, m in reversed(ms.items()):  # faithful last: the others copied its pre-step state
                for _ in range(frame_skip):
                    mujoco.mj_step(m, data[v])
                    niter[v].append(int(data[v].solver_niter[0]))
            x0 = np.concatenate([d0.qpos, d0.qvel])
            if not np.all(np.isfinite(x0)):
                break
            for v in errs:
                x = np.concatenate([data[v].qpos, data[v].qvel])
                errs[v].append(float(np.max(np.abs(x - x0) / (1 + np.abs(x0)))))
    n = len(niter["faithful"]) // frame_skip
    row = {"task": name, "frame_skip": frame_skip, "env_steps": n, "variants": {}}
    for v in ms:
        it = np.asarray(niter[v])
        entry = {"solver_niter": {"mean": float(it.mean()), "max": int(it.max())}}
        if v != "faithful":
            e = np.asarray(errs[v])
            entry["error"] = {"median": float(np.median(e)), "p99": float(np.quantile(e, 0.99)), "max": float(e.max())}
        row["variants"][v] = entry
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="*", default=list(FAITHFUL), metavar="TASK")
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--steps", type=int, default=250)
    ap.add_argument("--out", type=Path, default=Path("runs/physics_drift"))
    args = ap.parse_args(argv)
    envs.configure_xla()  # before JAX starts: the CPU compiler's loop emitter (envs/__init__.py)
    for flag in ("episodes", "steps"):
        if getattr(args, flag) < 1:
            ap.error(f"--{flag} must be >= 1, got {getattr(args, flag)}")
    for t in args.tasks:
        if t not in FAITHFUL:
            ap.error(f"{t!r} is not a faithful MJX task; choose from {', '.join(FAITHFUL)}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        ap.error(f"--out {args.out}: {e.strerror}")
    record = {**library_versions(), "args": vars(args) | {"out": str(args.out)}, "results": [], "complete": False}
    print(f"{'task':26s}{'variant':14s}{'err median':>11s}{'err p99':>10s}{'err max':>10s}"
          f"{'solver it':>11s}")
    for t in args.tasks:
        r = drift(t, args.episodes, args.steps)
        record["results"].append(r)
        write_atomic(args.out / "physics_drift.json", strict_json(record, indent=1) + "\n")
        for v, e in r["variants"].items():
            it = e["solver_niter"]
            err = e.get("error")
            cells = (f"{err['median']:11.1e}{err['p99']:10.1e}{err['max']:10.1e}" if err else f"{'':31s}")
            print(f"{t:26s}{v:14s}{cells}{it['mean']:7.1f}/{it['max']}", flush=True)
    record["complete"] = True
    write_atomic(args.out / "physics_drift.json", strict_json(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
