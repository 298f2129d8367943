"""User errors in Config and HParams are caught in Python, before anything is compiled."""
from __future__ import annotations

import re

import jax
import pytest

import envs
from ppo_jax import Config, HParams, make_trainer, stack


def test_defaults_are_valid():
    assert Config().validate() == Config()
    HParams.make().validate()


def test_negative_learning_rate():
    with pytest.raises(ValueError, match=r"HParams\.lr=-1 .*lr must be > 0"):
        HParams.make(lr=-1).validate()


@pytest.mark.parametrize("name, value, allowed", [
    ("gamma", 1.5, "in [0, 1]"), ("clip_eps", -0.1, ">= 0"), ("outer_momentum", 1.0, "in [0, 1)"),
    ("norm_adv", 0.5, "0 or 1"), ("outer_lr", 0.0, "> 0"), ("max_grad_norm", float("nan"), "> 0"),
])
def test_bad_hparam_names_field_and_allowed(name, value, allowed):
    with pytest.raises(ValueError, match=rf"HParams\.{name}=.*{re.escape(allowed)}"):
        HParams.make(**{name: value}).validate()


def test_unknown_hparam():
    with pytest.raises(ValueError, match=r"unknown hyperparameter\(s\) \['learning_rate'\].*'lr'"):
        HParams.make(learning_rate=1e-3)


def test_stacked_hparams_report_the_bad_run():
    runs = [HParams.make(), HParams.make(lr=1e-3), HParams.make(gae_lambda=1.2), HParams.make()]
    with pytest.raises(ValueError, match=r"HParams\.gae_lambda=1\.2\d* \(run 2\)"):
        stack(runs).validate()
    stack(runs[:2]).validate()


def test_minibatches_must_divide_the_batch():
    # 4 envs × 6 steps = 24 samples; 5 minibatches do not divide them
    with pytest.raises(ValueError, match=r"num_minibatches=5 .* 24"):
        Config(num_envs=4, num_steps=6, num_minibatches=5).validate()


def test_unknown_env_lists_known_envs():
    with pytest.raises(ValueError, match="unknown env 'cartpol'") as err:
        Config(env="cartpol").validate()
    for name in ("cartpole", "pendulum", "mountaincar_continuous", "CartPole-v1"):
        assert name in str(err.value)
    assert Config(env="CartPole-v1").validate().env == "CartPole-v1"
    assert envs.canonical("Pendulum-v1") == "pendulum"


@pytest.mark.parametrize("field, value", [("kl_estimator", "k2"), ("outer_schedule", "step"),
                                          ("outer_params", "both")])
def test_unknown_choice_lists_the_allowed(field, value):
    from ppo_jax import config
    allowed = {"kl_estimator": config.KL_ESTIMATORS, "outer_schedule": config.OUTER_SCHEDULES,
               "outer_params": config.OUTER_PARAMS}[field]
    with pytest.raises(ValueError, match=rf"Config\.{field}='{value}' is not one of") as err:
        Config(**{field: value}).validate()
    assert all(a in str(err.value) for a in allowed)


@pytest.mark.parametrize("changes, match", [
    (dict(num_envs=0), r"num_envs must be a positive integer, got 0"),
    (dict(num_steps=2.5), r"num_steps must be a positive integer, got 2\.5"),
    (dict(total_env_steps=100), r"total_env_steps=100 is less than one batch \(2048"),
    (dict(hidden_sizes=(64, 0)), r"hidden_sizes must be positive widths"),
    (dict(critic_hidden_sizes=()), r"critic_hidden_sizes must be positive widths or None, got \(\)"),
    (dict(critic_hidden_sizes=(8,), shared_network=True), r"critic_hidden_sizes needs separate networks"),
])
def test_bad_sizes(changes, match):
    with pytest.raises(ValueError, match=match):
        Config(**changes).validate()


@pytest.mark.parametrize("changes", [dict(env="nope"), dict(num_minibatches=3), dict(kl_estimator="k2"),
                                     dict(outer_schedule="step"), dict(max_episode_steps=-1)])
def test_make_trainer_raises_before_compiling(monkeypatch, changes):
    def no_compiling(*args, **kwargs):
        raise AssertionError("compiled before validating the config")

    monkeypatch.setattr(jax, "jit", no_compiling)
    monkeypatch.setattr(jax.lax, "scan", no_compiling)
    monkeypatch.setattr(jax, "eval_shape", no_compiling)
    with pytest.raises(ValueError):
        make_trainer(Config(**changes))


def test_hparams_fields_come_from_the_table_in_order():
    import dataclasses
    import pickle

    from ppo_jax import config
    names = [f.name for f in config.FIELDS]
    assert [f.name for f in dataclasses.fields(HParams)] == names
    hp = HParams.make()
    assert [float(getattr(hp, f.name)) for f in config.FIELDS] == [float(jax.numpy.float32(f.default))
                                                                    for f in config.FIELDS]
    assert len(jax.tree.leaves(hp)) == len(names)
    assert all(name in HParams.__doc__ for name in names)
    back = pickle.loads(pickle.dumps(hp.replace(lr=jax.numpy.float32(1e-3))))
    assert type(back) is HParams and float(back.lr) == pytest.approx(1e-3)


def test_to_json_writes_inf_as_null_and_make_reads_it_back():
    import json
    hp = HParams.make(epochs=3)
    d = HParams.make().to_json()
    assert d["epochs"] is None and d["lr"] == pytest.approx(3e-4)
    assert "Infinity" not in json.dumps(d, allow_nan=False)
    assert float(HParams.make(**json.loads(json.dumps(d))).epochs) == float("inf")
    stacked = stack([HParams.make(), hp]).to_json()
    assert stacked["epochs"] == [None, 3.0]
    assert HParams.make(**stacked).epochs.tolist() == [float("inf"), 3.0]


def test_none_only_for_fields_where_inf_is_a_setting():
    with pytest.raises(ValueError, match=r"HParams\.lr=None is not allowed.*\['epochs', 'obs_clip', 'adv_clip'\]"):
        HParams.make(lr=None)
    # obs_clip's default is finite; its inf (Brax's unclipped observations) reads back from JSON
    d = HParams.make(obs_clip=float("inf")).to_json()
    assert d["obs_clip"] is None and float(HParams.make(**d).obs_clip) == float("inf")


def test_requires_names_the_optional_package():
    assert envs.requires("minatar_breakout") == envs.requires("Breakout-MinAtar") == "gymnax==1.0.1"
    assert all(envs.requires(n) is None for n in envs.names() if "minatar" not in n.lower())
    with pytest.raises(ValueError, match="unknown env 'nope'"):
        envs.requires("nope")


def test_importing_the_packages_leaves_xla_flags_alone():
    import subprocess
    import sys
    code = ("import os; os.environ.pop('XLA_FLAGS', None); import envs; "
            "print(repr(os.environ.get('XLA_FLAGS')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "None"
