"""Which of an MJX task's candidate collision pairs ever touch: a census in MuJoCo's C library.

    python -m benchmarks.contact_census [TASK ...] [--episodes 200] [--steps 1000] [--seed 0] [--out DIR]
    python -m benchmarks run contact_census

MJX checks every candidate geom pair (those MuJoCo's contype/conaffinity, parent and exclude
filters let through) at every step, touching or not, and gives each a constraint row; a pair that
never touches costs collision and solver work for nothing. For each task (its faithful model and
options) this counts, per candidate *body* pair (the unit an MJCF `<exclude>` removes), the steps
at which any of its geom pairs had a contact (MuJoCo's `mjData.contact`: distance within margin),
over `--episodes` episodes of `--steps` control steps with no early termination (a falling body
lies on the floor: more contacts than the task's episodes, which end there) under three policies:
  uniform    actions uniform in the control range, drawn every step
  bang_bang  each actuator at its low or high limit, redrawn every 1-20 steps (reaches far poses)
  zero       zero action (the passive body)
and, with --policy RUN_FOLDER (a run written with --save-state; repeatable), under each saved
policy of the folder's task, deterministic (the Gaussian's mean), as "trained": MJX rolls out
--policy-envs envs per policy for --steps steps, and each state visited before the episode's end
is put back into MuJoCo's C library (qpos, qvel, mj_forward) and its contacts counted.
Starts: qpos0 + U(±0.1) on every coordinate, qvel N(0, 0.1²). Writes contact_census.json
({task: {pairs: [{body1, body2, geoms, steps: {policy: n}}], steps_per_policy, ...}}) and a table.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

TASKS = ("hopper", "walker2d", "halfcheetah", "ant", "humanoid", "swimmer", "reacher", "pusher",
         "thrower", "striker", "inverted_pendulum", "inverted_double_pendulum")
POLICIES = ("uniform", "bang_bang", "zero")


def candidate_pairs(m: mujoco.MjModel) -> dict[tuple[int, int], list[tuple[int, int]]]:
    """{(body1, body2): [(geom1, geom2), ...]} of the pairs MJX collides (mjx's geom_pairs), body1 <= body2."""
    from mujoco.mjx._src.collision_driver import geom_pairs

    out: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for g1, g2, _ in geom_pairs(m):
        b1, b2 = sorted((int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])))
        out.setdefault((b1, b2), []).append((int(g1), int(g2)))
    return out


def _actions(policy: str, rng, low, high, steps: int) -> np.ndarray:
    """float [steps, nu]: one episode's controls under `policy`."""
    nu = low.shape[0]
    if policy == "uniform":
        return rng.uniform(low, high, size=(steps, nu))
    if policy == "zero":
        return np.zeros((steps, nu))
    out, t = np.empty((steps, nu)), 0
    while t < steps:
        hold = int(rng.integers(1, 21))
        out[t:t + hold] = np.where(rng.random(nu) < 0.5, low, high)
        t += hold
    return out


def _touching(m: mujoco.MjModel, d: mujoco.MjData) -> set[tuple[int, int]]:
    """The (body1, body2) pairs, body1 <= body2, with a contact in `d`."""
    bodies = m.geom_bodyid[np.asarray(d.contact.geom[: d.ncon], dtype=int)]
    return {tuple(sorted(map(int, b))) for b in bodies}


def trained_states(folder: Path, task: str, n_envs: int, steps: int, seed: int):
    """(qpos [S, nq], qvel [S, nv]) of the states that the folder's saved policies for `task`
    visit before their episodes end, over n_envs envs × steps steps per policy; None if none."""
    import jax
    import jax.numpy as jnp

    import envs
    from experiments import evaluate

    _, p = evaluate.load_folder(folder)
    qpos, qvel = [], []
    for env_name, trainer, state, hp, index in evaluate.restore_programs(folder, p, log=lambda *_: None):
        if envs.canonical(env_name) != task:
            continue
        greedy, env = trainer.greedy, trainer.env.env

        @jax.jit
        def rollout(key, params):
            def step(carry, _):
                s, alive = carry
                s = jax.vmap(env.step)(s, greedy(params[0], s.obs, params[1]))
                alive = alive * (1 - s.termination)
                return (s, alive), (s.inner.data.qpos, s.inner.data.qvel, alive)
            s = jax.vmap(env.reset)(jax.random.split(key, n_envs))
            return jax.lax.scan(step, (s, jnp.ones(n_envs)), None, length=steps)[1]

        for j in range(len(index)):
            q, v, alive = rollout(jax.random.key(seed + j), jax.tree.map(lambda x: x[j], (state, hp)))
            keep = np.asarray(alive) > 0
            qpos.append(np.asarray(q)[keep])
            qvel.append(np.asarray(v)[keep])
    return (np.concatenate(qpos), np.concatenate(qvel)) if qpos else None


def census(task: str, episodes: int, steps: int, seed: int, policies: tuple[Path, ...] = (),
           policy_envs: int = 16) -> dict:
    """The census of one task (see the module docstring)."""
    import envs

    env = envs.make(task).env
    m, frame_skip = env.mj_model, env.frame_skip
    pairs = candidate_pairs(m)
    names = POLICIES + (("trained",) if policies else ())
    counts = {b: {p: 0 for p in names} for b in pairs}
    low, high = m.actuator_ctrlrange.T.copy()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    visited = {p: 0 for p in names}
    for policy in POLICIES:
        for _ in range(episodes):
            mujoco.mj_resetData(m, d)
            d.qpos[:] = m.qpos0 + rng.uniform(-0.1, 0.1, m.nq)
            d.qvel[:] = rng.normal(0.0, 0.1, m.nv)
            for a in _actions(policy, rng, low, high, steps):
                d.ctrl[:] = a
                mujoco.mj_step(m, d, nstep=frame_skip)
                for b in _touching(m, d) & counts.keys():
                    counts[b][policy] += 1
            visited[policy] += steps
    for folder in policies:
        states = trained_states(folder, task, policy_envs, steps, seed)
        if states is None:
            continue
        for q, v in zip(*states):
            d.qpos[:], d.qvel[:] = q, v
            mujoco.mj_forward(m, d)
            for b in _touching(m, d) & counts.keys():
                counts[b]["trained"] += 1
        visited["trained"] += len(states[0])
    name = lambda b: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
    rows = [{"body1": name(b1), "body2": name(b2), "geoms": len(pairs[(b1, b2)]), "steps": counts[(b1, b2)]}
            for b1, b2 in sorted(pairs)]
    return {"task": task, "episodes": episodes, "steps": steps, "seed": seed,
            "steps_per_policy": visited, "policy_folders": [str(f) for f in policies], "candidate_geom_pairs": sum(len(g) for g in pairs.values()),
            "never_touching_geom_pairs": sum(r["geoms"] for r in rows if not any(r["steps"].values())),
            "seconds": round(time.perf_counter() - t0, 1), "pairs": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tasks", nargs="*", default=list(TASKS), metavar="TASK")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--steps", type=int, default=1000, help="control steps per episode")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policy", type=Path, action="append", default=[], metavar="RUN_FOLDER",
                    help="a run folder with saved policies (--save-state): census their states too")
    ap.add_argument("--policy-envs", type=int, default=16, help="envs per saved policy")
    ap.add_argument("--out", type=Path, default=Path("runs/contact_census"))
    args = ap.parse_args(argv)
    for f in args.policy:
        if not (f / "state").is_dir():
            ap.error(f"--policy {f}: no state/ folder there (a run written with --save-state)")
    if args.episodes < 1 or args.steps < 1:
        ap.error(f"--episodes and --steps must be >= 1, got {args.episodes} and {args.steps}")
    from experiments.files import write_atomic
    from experiments.preflight import strict_json

    args.out.mkdir(parents=True, exist_ok=True)
    results = {}
    for task in args.tasks:
        r = census(task, args.episodes, args.steps, args.seed, tuple(args.policy), args.policy_envs)
        results[task] = r
        write_atomic(args.out / "contact_census.json", strict_json(results, indent=1) + "\n")
        visited = ", ".join(f"{k} {n:,}" for k, n in r["steps_per_policy"].items())
        print(f"{task}: {r['candidate_geom_pairs']} candidate geom pairs, {r['never_touching_geom_pairs']} never "
              f"touched in steps {visited} ({r['seconds']} s)", flush=True)
        for p in r["pairs"]:
            print(f"  {p['body1']:>16s} – {p['body2']:<16s} {p['geoms']:3d} geom pairs  "
                  + "  ".join(f"{k} {n:7d}" for k, n in p["steps"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
