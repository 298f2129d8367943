"""Where an MJX task's physics step spends its time: collision, constraints, solver, integrator.

    python -m benchmarks.physics_split [TASK ...] [--envs 4096] [--warmup 20] [--repeats 5]
                                       [--physics faithful|fast] [--out DIR]
    python -m benchmarks run physics_split

For each task (its model, options and line search), N envs are stepped --warmup control steps
under uniform random actions, so that bodies are in contact; from that data, one jitted, vmapped
`mjx.step` (one physics step) is timed (best of --repeats) on the model as it is and on copies
with one part of the physics switched off or cheapened:
  full          the task's model
  no_contact    mjDSBL_CONTACT: no collision detection and no contact constraints
  no_constraint mjDSBL_CONSTRAINT: no constraint rows at all (contacts, limits), no solver
  euler         the Euler integrator (one forward pass per step; RK4 makes four)
  solver_4      at most 4 solver iterations and 4 line-search iterations (Brax's tasks' setting)
and the stages are timed alone too (collision_driver.collision; constraint.make_constraint;
solver.solve after the passes before it), so that the split reads
  collision ≈ stage time, constraints + solve ≈ full − no_constraint − collision,
  integrator ≈ full − euler (the extra forward passes of RK4), rest = the remainder.
The solver's iterations per env are MuJoCo's C library's at the same states (qpos, qvel, act,
ctrl of up to 512 of the envs, mj_forward; MJX does not return its count), as mean and max:
under vmap every env waits for the slowest. Writes physics_split.json and prints a table.
"""
from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import envs

envs.configure_xla()  # before JAX starts: the CPU compiler's loop emitter (envs/__init__.py)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from experiments.files import library_versions, write_atomic  # noqa: E402
from experiments.preflight import strict_json  # noqa: E402

FAITHFUL = ("inverted_pendulum", "inverted_double_pendulum", "reacher", "swimmer", "halfcheetah", "hopper",
            "walker2d", "ant", "humanoid", "pusher")


def _best(fn, args, repeats: int) -> float:
    """Best wall-clock seconds of fn(*args) over `repeats` runs after one warm-up run."""
    jax.block_until_ready(fn(*args))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t)
    return best


VARIANTS = ("full", "no_contact", "no_constraint", "euler", "solver_4")


def _variant(mj_model, name: str):
    """A copy of mj_model with the variant's change (see the module docstring)."""
    import mujoco

    m = copy.deepcopy(mj_model)
    if name == "no_contact":
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    elif name == "no_constraint":
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    elif name == "euler":
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    elif name == "solver_4":
        m.opt.iterations, m.opt.ls_iterations = min(m.opt.iterations, 4), min(m.opt.ls_iterations, 4)
    return m


def c_iterations(mj_model, data, limit: int = 512) -> np.ndarray:
    """int [min(N, limit)]: the solver iterations of MuJoCo's C mj_forward at each env's state."""
    import mujoco

    d = mujoco.MjData(mj_model)
    fields = {k: np.asarray(getattr(data, k)) for k in ("qpos", "qvel", "act", "ctrl")}
    out = []
    for i in range(min(fields["qpos"].shape[0], limit)):
        for k, v in fields.items():
            getattr(d, k)[:] = v[i]
        mujoco.mj_forward(mj_model, d)
        out.append(int(d.solver_niter[0]))
    return np.asarray(out)


def split(name: str, num_envs: int, warmup: int, repeats: int, physics: str = "faithful") -> dict:
    """The timings of one task (see the module docstring); seconds per physics step of all envs."""
    from mujoco import mjx
    from mujoco.mjx._src import collision_driver, constraint, forward, solver

    from envs.mujoco_base import _linesearch

    options = {} if physics == "faithful" else {"physics": physics}
    task = envs.make(name, **options).env
    low = jnp.broadcast_to(jnp.asarray(task.action_low, jnp.float32), (task.action_size,))
    high = jnp.broadcast_to(jnp.asarray(task.action_high, jnp.float32), (task.action_size,))
    keys = jax.random.split(jax.random.key(0), num_envs)

    @jax.jit
    def warm(keys):
        state = jax.vmap(task.reset)(keys)

        def body(s, k):
            a = jax.random.uniform(k, (num_envs, task.action_size), minval=low, maxval=high)
            return jax.vmap(task.step)(s, a), None
        return jax.lax.scan(body, state, jax.random.split(keys[0], warmup))[0]

    data = warm(keys).inner.data
    m = task.model

    def before_solve(m, d):
        d = forward.fwd_position(m, d)
        d = forward.fwd_velocity(m, d)
        d = forward.fwd_actuation(m, d)
        return forward.fwd_acceleration(m, d)

    vm = lambda f, model: jax.jit(jax.vmap(lambda d: f(model, d)))
    with _linesearch(task.linesearch):
        steps = {v: _best(vm(mjx.step, mjx.put_model(_variant(task.mj_model, v))), (data,), repeats)
                 for v in VARIANTS}
        collided = vm(collision_driver.collision, m)(data)
        stages = {"collision": _best(vm(collision_driver.collision, m), (data,), repeats),
                  "constraint": _best(vm(constraint.make_constraint, m), (collided,), repeats),
                  "solve": _best(vm(solver.solve, m), (vm(before_solve, m)(data),), repeats)}
    full = steps["full"]
    collision = min(stages["collision"], full)
    constraints = max(full - steps["no_constraint"] - collision, 0.0)
    integrator = max(full - steps["euler"], 0.0)
    row = {"env": name, "physics": physics, "num_envs": num_envs, "integrator": int(task.mj_model.opt.integrator),
           "solver_iterations_cap": int(task.mj_model.opt.iterations),
           "step_s": steps, "stage_s": stages,
           "split_s": {"collision": collision, "constraints_and_solve": constraints, "integrator": integrator,
                       "rest": max(full - collision - constraints - integrator, 0.0)},
           "physics_steps_per_s": num_envs / full}
    n = c_iterations(task.mj_model, data)
    row["solver_niter"] = {"mean": float(n.mean()), "max": int(n.max()), "envs": int(n.size)}
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="*", default=list(FAITHFUL), metavar="TASK")
    ap.add_argument("--envs", type=int, default=4096)
    ap.add_argument("--warmup", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--physics", default="faithful")
    ap.add_argument("--out", type=Path, default=Path("runs/physics_split"))
    args = ap.parse_args(argv)
    for flag in ("envs", "warmup", "repeats"):
        if getattr(args, flag) < 1:
            ap.error(f"--{flag} must be >= 1, got {getattr(args, flag)}")
    for t in args.tasks:
        envs.canonical(t)
        if envs.backend(t) != "mjx" or t.startswith("brax_"):
            ap.error(f"{t!r} is not a faithful MJX task; choose from {', '.join(FAITHFUL)}")
    args.out.mkdir(parents=True, exist_ok=True)
    record = {"device_kind": jax.devices()[0].device_kind, **library_versions(), "args": vars(args) | {"out": str(args.out)},
              "results": [], "complete": False}
    head = "".join(f"{v:>14s}" for v in VARIANTS)
    print(f"{'task':26s}{head}   ms per step; split of full: collision / constraints+solve / integrator / rest; "
          "solver iterations mean/max")
    for t in args.tasks:
        r = split(t, args.envs, args.warmup, args.repeats, args.physics)
        record["results"].append(r)
        write_atomic(args.out / "physics_split.json", strict_json(record, indent=1) + "\n")
        full, s = r["step_s"]["full"], r["split_s"]
        shares = " / ".join(f"{100 * s[k] / full:.0f}%" for k in ("collision", "constraints_and_solve", "integrator", "rest"))
        it = r.get("solver_niter")
        niter = f"{it['mean']:.1f}/{it['max']}" if it else "-"
        cells = "".join(f"{1e3 * r['step_s'][v]:14.2f}" for v in VARIANTS)
        print(f"{t:26s}{cells}   {shares}   {niter}", flush=True)
    record["complete"] = True
    write_atomic(args.out / "physics_split.json", strict_json(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
