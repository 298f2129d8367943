"""ppo_jax at Brax PPO's config: the base per task, and the variants that add Brax's own choices.

`BRAX_CONFIGS[env]` is Brax's published Ant or Humanoid setting written as ppo_jax's Config and
HParams, with ppo_jax's defaults where Brax PPO differs; each of `VARIANTS` adds some of Brax's
choices over it (docs/brax_ppo.md, point by point). `brax_like_norm` has every one that ppo_jax
has as an option, and is the variant whose learning is measured beside Brax PPO's
(`benchmarks.time_to_score`), so the throughput benchmarks default to it.
"""
from __future__ import annotations

import argparse

from benchmarks.brax_ppo import SETTINGS

_BRAX_NETS = dict(hidden_sizes=(32,) * 4, critic_hidden_sizes=(256,) * 5)  # Brax PPO's defaults
_BRAX_HP = dict(gamma=0.97, clip_eps=0.3, anneal_lr=0.0, clip_grad=0.0, norm_obs=1.0, scale_reward=1.0)
BRAX_CONFIGS = {  # (Config, HParams) keywords: 4096 envs × 80 steps, Brax's batch of 327,680 env steps
    "brax_ant": (dict(num_envs=4096, num_steps=80, num_minibatches=32, num_epochs=4, **_BRAX_NETS),
                 dict(ent_coef=1e-2, **_BRAX_HP)),
    "brax_humanoid": (dict(num_envs=4096, num_steps=80, num_minibatches=32, num_epochs=8, **_BRAX_NETS),
                      dict(ent_coef=1e-3, **_BRAX_HP)),
}

_BRAX_LIKE = dict(silu=1.0, reward_scale=10.0, scale_reward=0.0)
VARIANTS = {  # (Config, HParams) changes over BRAX_CONFIGS[env]'s, each adding to the one before
    "brax_config": ({}, {}),
    "brax_like": ({}, _BRAX_LIKE),
    "brax_like_tanh": ({"action_dist": "tanh_gaussian"}, _BRAX_LIKE),
    # and Brax's advantage: GAE in the loss over unrolls of Brax's unroll_length (None: the task's)
    "brax_like_unroll": ({"action_dist": "tanh_gaussian", "gae_unroll": None}, _BRAX_LIKE),
    # and Brax's LeCun init, policy head included (normal where Brax's is uniform: the same variance),
    # and Adam's ε
    "brax_like_all": ({"action_dist": "tanh_gaussian", "gae_unroll": None},
                      {**_BRAX_LIKE, "ortho_init": 0.0, "adam_eps": 1e-8}),
    # and Brax's advantage form, from the next step's λ-return, and its truncated steps dropped
    "brax_like_adv": ({"action_dist": "tanh_gaussian", "gae_unroll": None},
                      {**_BRAX_LIKE, "ortho_init": 0.0, "adam_eps": 1e-8, "next_target": 1.0, "trunc_bootstrap": 0.0}),
    # and Brax's observation statistics: updated with the rollout before its losses, unclipped
    "brax_like_norm": ({"action_dist": "tanh_gaussian", "gae_unroll": None},
                       {**_BRAX_LIKE, "ortho_init": 0.0, "adam_eps": 1e-8, "next_target": 1.0, "trunc_bootstrap": 0.0,
                        "obs_stats_first": 1.0, "obs_clip": float("inf")}),
}
DEFAULT_VARIANT = "brax_like_norm"


def check_variant(variant: str) -> str:
    """`variant`, or ValueError naming the known ones."""
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r} is not one of {', '.join(VARIANTS)}")
    return variant


def variant_arg(text: str) -> str:
    """argparse's `type` for one variant: a bad name is refused in one line naming the known ones."""
    try:
        return check_variant(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def variants_arg(text: str) -> list[str]:
    """argparse's `type` for a comma-separated list of variants; "none" is the empty list."""
    return [] if text == "none" else [variant_arg(v) for v in text.split(",")]


def variant_changes(env: str, variant: str, unroll_length: int | None = None) -> tuple[dict, dict]:
    """VARIANTS[variant]'s (Config, HParams) changes, gae_unroll None made Brax's unroll length for
    `env` (or `unroll_length` where given)."""
    cfg_changes, hp_changes = VARIANTS[check_variant(variant)]
    if "gae_unroll" in cfg_changes and cfg_changes["gae_unroll"] is None:
        brax = SETTINGS.get(env.removeprefix("brax_"), SETTINGS["ant"])
        cfg_changes = {**cfg_changes, "gae_unroll": unroll_length or brax["unroll_length"]}
    return cfg_changes, hp_changes


def brax_config(env: str, variant: str = DEFAULT_VARIANT, unroll_length: int | None = None) -> tuple[dict, dict]:
    """(Config, HParams) keywords of `env` at Brax's config with `variant`'s changes (tasks other
    than Ant and Humanoid get Ant's)."""
    cfg_kw, hp_kw = BRAX_CONFIGS.get(env, BRAX_CONFIGS["brax_ant"])
    cfg_changes, hp_changes = variant_changes(env, variant, unroll_length)
    return {**cfg_kw, **cfg_changes}, {**hp_kw, **hp_changes}
