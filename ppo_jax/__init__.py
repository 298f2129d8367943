"""ppo_jax: PPO and outer-PPO as one pure, jitted, vmappable training function."""
from ppo_jax.advantages import gae
from ppo_jax.config import Config, HParams, stack
from ppo_jax.train import Trainer, compile_init_and_run, make_train, make_trainer

__all__ = ["Config", "HParams", "Trainer", "compile_init_and_run", "gae", "make_train", "make_trainer", "stack"]
