"""One run over several devices (ppo_jax.multi_device): on 4 forced CPU devices it equals the
one-device run; the one-device program is the one it was before axis_name existed; bad splits
are refused before compiling.

pytest's process has one CPU device, so the runs are done in a child process with
XLA_FLAGS=--xla_force_host_platform_device_count=4 (this file run as a script).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numpy as np
import pytest

from ppo_jax import Config
from ppo_jax import multi_device

# 8 envs × 8 steps, 2 per device on 4 devices: minibatches of 32, slices of 8 per device.
# The KL targets are below the KL these runs reach, so early stopping fires.
_SMALL = dict(num_envs=8, num_steps=8, num_minibatches=2, num_epochs=3, total_env_steps=8 * 8 * 3,
              hidden_sizes=(16, 16), max_episode_steps=12)
CASES = {
    "cartpole": (Config(env="cartpole", **_SMALL),
                 dict(norm_obs=1.0, scale_reward=1.0, kl_mode=1.0, kl_target=1e-7)),
    "pendulum": (Config(env="pendulum", robust_grads=True, gmom_blocks=4, gmom_iterations=5, **_SMALL),
                 dict(norm_obs=1.0, kl_mode=2.0, kl_target=1e-8, gmom=1.0)),
}
# sha256 of (metrics, params) of each case's one-device run from key 0, recorded with the code
# before axis_name existed, on jax 0.10.2's CPU backend.
BEFORE = {"cartpole": "6ec373b78a5666fe21007d26a701fe302bfdcbb679520ae3f14b52d2a4478304",
          "pendulum": "51d90541f5af3802e9c8feffdd323421d6ad14963babda0e6ad77ffd85f1c775"}
BEFORE_JAX = "0.10.2"
# D partial sums are added where one device adds one sum, so the runs differ by float32
# rounding (measured: at most 4e-7 absolute, 2e-7 relative, over these 3 iterations).
RTOL, ATOL = 1e-4, 1e-6


def digest(tree) -> str:
    import jax

    h = hashlib.sha256()
    for path, leaf in sorted(jax.tree_util.tree_leaves_with_path(tree), key=lambda kv: jax.tree_util.keystr(kv[0])):
        h.update(jax.tree_util.keystr(path).encode())
        h.update(np.asarray(leaf).tobytes())
    return h.hexdigest()


def _runs(out: str) -> None:
    """Each case on one device and on all 4, saved to `out` (.npz) with the one-device digest."""
    import jax

    from ppo_jax import HParams, make_train

    assert jax.device_count() == 4, jax.devices()
    mesh = multi_device.envs_mesh()
    saved = {"jax": np.asarray(jax.__version__), "backend": np.asarray(jax.default_backend())}
    for name, (config, values) in CASES.items():
        hp = HParams.make(**values)
        for side, train in (("one", make_train(config)), ("four", multi_device.make_train_sharded(config, mesh))):
            state, metrics = jax.jit(train)(jax.random.key(0), hp)
            tree = {"metrics": metrics, "params": state.params}
            if side == "one":
                saved[f"{name}/digest"] = np.asarray(digest((metrics, state.params)))
            for path, leaf in jax.tree_util.tree_leaves_with_path(tree):
                saved[f"{name}/{side}/{jax.tree_util.keystr(path)}"] = np.asarray(leaf)
    np.savez(out, **saved)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("multi_device") / "runs.npz"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = os.environ | {"XLA_FLAGS": "--xla_force_host_platform_device_count=4", "JAX_PLATFORMS": "cpu",
                        "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}
    done = subprocess.run([sys.executable, __file__, str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    with np.load(out) as f:
        return dict(f)


@pytest.mark.parametrize("case", sorted(CASES))
def test_four_devices_equal_one(runs, case):
    ones = sorted(k for k in runs if k.startswith(f"{case}/one/"))
    assert any("epochs_applied" in k for k in ones)
    for key in ones:
        one, four = runs[key], runs[key.replace("/one/", "/four/", 1)]
        np.testing.assert_allclose(four, one, rtol=RTOL, atol=ATOL, err_msg=key)
    applied = runs[f"{case}/one/['metrics']['epochs_applied']"]
    assert np.min(applied) < CASES[case][0].num_epochs  # early stopping fired
    np.testing.assert_array_equal(runs[f"{case}/four/['metrics']['epochs_applied']"], applied)


@pytest.mark.parametrize("case", sorted(CASES))
def test_one_device_program_is_unchanged(runs, case):
    if str(runs["jax"]) != BEFORE_JAX or str(runs["backend"]) != "cpu":
        pytest.skip(f"the digests were recorded on jax {BEFORE_JAX}'s CPU backend")
    assert str(runs[f"{case}/digest"]) == BEFORE[case]


def test_uneven_splits_are_refused():
    config = CASES["cartpole"][0]
    with pytest.raises(ValueError, match=r"num_envs=8 does not split evenly over 3 devices"):
        multi_device.check(config, 3)
    with pytest.raises(ValueError, match=r"num_minibatches=32 does not divide the per-device batch .* = 16"):
        multi_device.check(config.replace(num_minibatches=32), 4)
    assert multi_device.check(config, 4) is config


def test_a_mesh_without_an_envs_axis_is_refused():
    import jax
    from jax.sharding import Mesh

    with pytest.raises(ValueError, match="needs one named 'envs'"):
        multi_device.make_sharded_trainer(CASES["cartpole"][0], Mesh(np.asarray(jax.devices()[:1]), ("runs",)))


if __name__ == "__main__":
    _runs(sys.argv[1])
