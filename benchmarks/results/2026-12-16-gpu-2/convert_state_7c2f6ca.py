"""One-off: rebuild the GPU HalfCheetah run's policies in the checkpoint format that
experiments.evaluate reads.

callE2 ran at 7c2f6ca, whose checkpoint keyed the state's leaves by their index; the state
came from mujoco-mjx 3.17, whose MJX Data has other leaves than this machine's, so only the
indices of params (the first leaves) and obs_stats (counted from the end) carry over. Usage,
from the repository root, with callE2's cls_halfcheetah.tgz unpacked into SRC_PARENT:
    python benchmarks/results/2026-12-16-gpu-2/convert_state_7c2f6ca.py SRC_PARENT/halfcheetah DST
writes DST/state/halfcheetah-0 (params and obs_stats only, named).
"""
import json
import sys
from pathlib import Path

import jax
import numpy as np
import orbax.checkpoint as ocp

from experiments import sweep
from ppo_jax import checkpoint, make_trainer, stack

src, dst = Path(sys.argv[1]), Path(sys.argv[2])
p = sweep.plan_of(json.loads((src / "config.json").read_text())["argv"])
(key, index), = p.programs.items()
trainer = make_trainer(p.configs[("halfcheetah", key)])
hp = stack([p.hparams[i] for i in index])
keys = jax.vmap(jax.random.key)(np.array([p.runs[i]["seed"] for i in index], dtype=np.uint32))
raw = jax.eval_shape(checkpoint._arrays, jax.eval_shape(jax.vmap(trainer.init), keys, hp))
with ocp.StandardCheckpointer() as c:
    path = (src / "state" / "halfcheetah-0").absolute()
    old = c.restore(path, checkpoint._zeros_of(c.metadata(path).item_metadata))
total = max(int(k) for k in old) + 1
tail = sum(len(jax.tree.leaves(getattr(raw, f)))
           for f in ("obs_stats", "return_stats", "returns", "beta", "key", "iteration"))
n_params, n_obs = len(jax.tree.leaves(raw.params)), len(jax.tree.leaves(raw.obs_stats))
params = jax.tree.unflatten(jax.tree.structure(raw.params), [old[f"{i:05d}"] for i in range(n_params)])
obs = jax.tree.unflatten(jax.tree.structure(raw.obs_stats),
                         [old[f"{i:05d}"] for i in range(total - tail, total - tail + n_obs)])
for got, want in zip(jax.tree.leaves((params, obs)), jax.tree.leaves((raw.params, raw.obs_stats))):
    assert got.shape == want.shape and got.dtype == want.dtype, (got.shape, want.shape)
steps = int(json.loads((src / "config.json").read_text())["timings"]["halfcheetah"]["iterations"]) * 2048
assert np.all(np.asarray(obs.count) == steps), "obs_stats.count should be the env steps per run"
checkpoint.save(dst / "state" / "halfcheetah-0", {"params": params, "obs_stats": obs})
print(f"{total} leaves on the GPU; wrote {n_params} params and {n_obs} obs_stats leaves to {dst}/state")
