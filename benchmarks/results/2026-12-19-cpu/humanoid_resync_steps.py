"""Where Humanoid's resynced steps differ from Gymnasium's, and what happens in the worst one.

Uses the reference test's own rollout, reference and resync_steps (tests/test_mujoco_envs.py):
prints the largest relative obs errors by step, then the worst step's contacts at each of its
substeps, stepping MuJoCo's C library from our pre-step state. Run from the repository root:
    python benchmarks/results/2026-12-19-cpu/humanoid_resync_steps.py [linesearch=scan]
"""
import sys
from pathlib import Path

root = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(root), str(root / "tests")]

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import test_mujoco_envs as t  # noqa: E402

options = dict(a.split("=") for a in sys.argv[1:])
r = t._make_rollout("humanoid", **options)
rows = sorted(((float(errs.max()), s, int(errs.argmax()), float(rew))
               for s, errs, rew in t.resync_steps("humanoid", r)), reverse=True)
print("options", options or "none", "| median step's obs error %.3g" % np.median([row[0] for row in rows]))
for err, s, entry, rew in rows[:5]:
    print(f"step {s}: obs {err:.3g} (entry {entry}), reward {rew:.3g}")

worst = rows[0][1]
ref = t._reference("humanoid")
m, d = ref.env.model, ref.env.data
pre = t._at(r.pre, worst)
ref.set_pre_state(pre, pre["memory"])
d.ctrl[:] = np.clip(r.clipped[worst], m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1])


def geom(i):
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(i))


print(f"step {worst}'s substeps (MuJoCo C, float64), contacts as geom-geom: dist")
for k in range(ref.env.frame_skip):
    mujoco.mj_step(m, d)
    print(f"  {k}:", ", ".join(f"{geom(c.geom1)}-{geom(c.geom2)}: {c.dist:.2g}" for c in d.contact[:d.ncon]))
