"""One run over several devices (ppo_jax.multi_device): on 4 forced CPU devices it equals the
one-device run; the one-device run gives the metrics recorded from the program before axis_name
existed; bad splits are refused before compiling.

pytest's process has one CPU device, so the runs are done in a child process with
XLA_FLAGS=--xla_force_host_platform_device_count=4 (this file run as a script).
"""
from __future__ import annotations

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
# Metrics of each case's one-device run from key 0 on jax 0.10.2's CPU backend (float32, printed
# to their shortest repr), recorded on an AMD EPYC with AVX-512 from the program that a sha256
# digest had shown, on an earlier CPU, to be bitwise the one before axis_name existed. Compared to
# float rounding, since CPUs vectorize reductions and sin/cos differently: across those two CPUs
# a tiny Pendulum run differed by 1e-7 relative in mean_reward (tests/test_gsde.py).
BEFORE = {
    "cartpole": {
        "mean_reward": [1.0, 1.0, 1.0],
        "value_loss": [1.9090536, 0.31314754, 0.6474615],
        "entropy": [0.6931468, 0.6931339, 0.6931355],
        "grad_norm": [1.7391447, 0.6920258, 0.9530336],
        "epochs_applied": [1.0, 1.0, 2.0],
    },
    "pendulum": {
        "mean_reward": [-3.0409532, -5.0480413, -8.890581],
        "value_loss": [183.36787, 131.9922, 875.40967],
        "entropy": [1.4188887, 1.4189718, 1.418922],
        "grad_norm": [12.291907, 12.256379, 45.26676],
        "epochs_applied": [0.0, 0.0, 0.0],
    },
}
BEFORE_JAX = "0.10.2"
# D partial sums are added where one device adds one sum, so the runs differ by float32
# rounding (measured: at most 4e-7 absolute, 2e-7 relative, over these 3 iterations).
RTOL, ATOL = 1e-4, 1e-6


def _runs(out: str) -> None:
    """Each case on one device and on all 4, saved to `out` (.npz)."""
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
        pytest.skip(f"the metrics were recorded on jax {BEFORE_JAX}'s CPU backend")
    for name, values in BEFORE[case].items():
        np.testing.assert_allclose(runs[f"{case}/one/['metrics']['{name}']"], values, rtol=1e-5, atol=0, err_msg=name)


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
