"""ppo_jax: PPO and outer-PPO as one pure, jitted, vmappable training function."""
from ppo_jax.advantages import gae
from ppo_jax.config import Config, HParams, stack
from ppo_jax.train import Trainer, make_train, make_trainer

__all__ = ["Config", "HParams", "Trainer", "gae", "make_train", "make_trainer", "stack"]
