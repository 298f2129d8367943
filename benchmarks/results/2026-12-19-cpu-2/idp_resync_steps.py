"""Where InvertedDoublePendulum's resynced steps differ from Gymnasium's, and why.

Uses the reference test's own rollout, reference and resync_steps (tests/test_mujoco_envs.py):
prints the largest relative obs errors by step, the steps in which the cart's rail limit is
active in some substep (MuJoCo's C library stepped from our pre-step state), and, for the
worst step, MJX's own `mjx.step` from that pre-step state against MuJoCo, in float32 and (with
the argument `x64`, a separate process since the dtype is fixed at start) in float64.
Run from the repository root:
    python benchmarks/results/2026-12-19-cpu-2/idp_resync_steps.py [x64]
"""
import sys
from pathlib import Path

root = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(root), str(root / "tests")]

import jax  # noqa: E402

X64 = sys.argv[1:] == ["x64"]
jax.config.update("jax_enable_x64", X64)

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import mjx  # noqa: E402

import test_mujoco_envs as t  # noqa: E402

NAME = "inverted_double_pendulum"
with jax.enable_x64(False):  # the test's rollout: float32
    r = t._make_rollout(NAME)
errs = {s: (float(e.max()), int(e.argmax())) for s, e, _ in t.resync_steps(NAME, r)}
rows = sorted(((err, s, entry) for s, (err, entry) in errs.items()), reverse=True)
print("largest resync obs errors (step, entry):", ", ".join(f"{s} ({j}): {e:.2g}" for e, s, j in rows[:5]))

ref = t._reference(NAME)
m, d = ref.env.model, ref.env.data


def start(s):
    pre = t._at(r.pre, s)
    ref.set_pre_state(pre, pre["memory"])
    d.ctrl[:] = np.clip(r.clipped[s], m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1])


print("steps with the rail limit active: step [constraints per substep] obs error")
for s in range(len(r.actions)):
    start(s)
    active = []
    for _ in range(ref.env.frame_skip):
        mujoco.mj_step(m, d)
        active.append(int(d.nefc))
    if any(active):
        print(f"  {s} {active} {errs[s][0]:.2g}")

worst = rows[0][1]
start(worst)
d0 = mujoco.MjData(m)
d0.qpos[:], d0.qvel[:], d0.qacc_warmstart[:], d0.ctrl[:] = d.qpos, d.qvel, d.qacc_warmstart, d.ctrl
for k in range(ref.env.frame_skip):
    mujoco.mj_step(m, d)
    print(f"step {worst}, substep {k} (MuJoCo): cart x {d.qpos[0]:.6f}, limit force {d.efc_force[:d.nefc]}")
mx, dx = mjx.put_model(m), mjx.put_data(m, d0)
step = jax.jit(mjx.step)
for _ in range(ref.env.frame_skip):
    dx = step(mx, dx)
got = np.asarray(dx.qvel, np.float64)
print(f"step {worst}, mjx.step in {'float64' if X64 else 'float32'} from the same pre-step state: "
      f"qvel relative error {np.abs(got - d.qvel) / (1 + np.abs(d.qvel))}")
