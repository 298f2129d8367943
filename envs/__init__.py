"""Environment registry: `envs.make(name)` returns a task wrapped with its time limit.

Names are case-insensitive; each task has a short name and, where the dynamics follow a
Gymnasium task, its Gymnasium id. `brax_*` are Brax's own MJX tasks, as Brax defines them
(they differ from Gymnasium's in observations and rewards). `requires(name)` names the optional
pip package a task needs (gymnax for `minatar_*`). Importing sets nothing process-wide: call
`configure_xla()` first thing for the XLA flags the MJX tasks want on a CPU.
"""
from __future__ import annotations

import importlib
import importlib.metadata
import os
import warnings
from typing import Callable, NamedTuple

from envs.core import Env, EnvState
from envs.wrappers import EpisodeWrapper

_LOOP_EMITTER_FLAG = "--xla_cpu_use_fusion_emitters=false"


def configure_xla() -> str | None:
    """Add the XLA flags this package's CPU programs want to XLA_FLAGS; return the flag added.

    Under jaxlib 0.10 that is `--xla_cpu_use_fusion_emitters=false`, XLA's CPU loop emitter
    instead of its fusion emitters, which make MJX's kinematics of deep body trees far slower
    (why: docs/performance.md); it concerns the CPU compiler only. Returns None, changing
    nothing, where XLA_FLAGS already names `xla_cpu_use_fusion_emitters` (set it to true to opt
    out) and under other jaxlib versions (XLA aborts on a flag it does not know).
    XLA reads the flags when JAX starts its first backend: call this before JAX creates its
    first array. The command-line programs and tests/conftest.py call it first.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_use_fusion_emitters" in flags:
        return None
    try:
        version = tuple(int(part) for part in importlib.metadata.version("jaxlib").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return None
    if version != (0, 10):
        return None
    if _backend_started():
        warnings.warn(f"envs.configure_xla(): JAX has already started its backend, so {_LOOP_EMITTER_FLAG} "
                      "does not take effect in this process; call it before JAX creates its first array",
                      stacklevel=2)
        return None
    os.environ["XLA_FLAGS"] = f"{flags} {_LOOP_EMITTER_FLAG}".strip()
    return _LOOP_EMITTER_FLAG


def _backend_started() -> bool:
    """Whether JAX has started a backend (after which XLA_FLAGS are read no more); False if unknown."""
    import sys

    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge
    except ImportError:
        return False
    started = getattr(xla_bridge, "backends_are_initialized", None)
    return bool(started and started())


def _module(module, cls_name, *args):
    """A lazy constructor: envs.<module>.<cls_name>(*args, **options), imported only when built."""
    def build(**options):
        return getattr(importlib.import_module(f"envs.{module}"), cls_name)(*args, **options)
    build.profile_source = (module, cls_name)
    return build


class _Entry(NamedTuple):
    build: Callable[..., Env]
    gym_id: str | None  # the Gymnasium (or gymnax) id, an alias of the short name
    backend: str  # "jax" or "mjx"
    requires: str | None = None  # the optional pip requirement the task needs


_GYMNAX = "gymnax==1.0.1"


def _minatar(game: str) -> _Entry:
    return _Entry(_module("gymnax_adapter", "GymnaxEnv", f"{game}-MinAtar"), f"{game}-MinAtar", "jax", _GYMNAX)


_REGISTRY = {
    "cartpole": _Entry(_module("classic_control", "CartPole"), "CartPole-v1", "jax"),
    "pendulum": _Entry(_module("classic_control", "Pendulum"), "Pendulum-v1", "jax"),
    "mountaincar_continuous": _Entry(_module("classic_control", "MountainCarContinuous"),
                                     "MountainCarContinuous-v0", "jax"),
    "acrobot": _Entry(_module("classic_control", "Acrobot"), "Acrobot-v1", "jax"),
    "minatar_breakout": _minatar("Breakout"),
    "minatar_asterix": _minatar("Asterix"),
    "minatar_freeway": _minatar("Freeway"),
    "minatar_space_invaders": _minatar("SpaceInvaders"),
    "halfcheetah": _Entry(_module("locomotion", "HalfCheetah"), "HalfCheetah-v5", "mjx"),
    "hopper": _Entry(_module("locomotion", "Hopper"), "Hopper-v5", "mjx"),
    "walker2d": _Entry(_module("locomotion", "Walker2d"), "Walker2d-v5", "mjx"),
    "swimmer": _Entry(_module("locomotion", "Swimmer"), "Swimmer-v5", "mjx"),
    "ant": _Entry(_module("locomotion", "Ant"), "Ant-v5", "mjx"),
    "humanoid": _Entry(_module("locomotion", "Humanoid"), "Humanoid-v5", "mjx"),
    "reacher": _Entry(_module("manipulation", "Reacher"), "Reacher-v5", "mjx"),
    "pusher": _Entry(_module("manipulation", "Pusher"), "Pusher-v5", "mjx"),
    "thrower": _Entry(_module("manipulation", "Thrower"), "Thrower-v2", "mjx"),
    "striker": _Entry(_module("manipulation", "Striker"), "Striker-v2", "mjx"),
    "inverted_pendulum": _Entry(_module("inverted_pendulums", "InvertedPendulum"), "InvertedPendulum-v5", "mjx"),
    "inverted_double_pendulum": _Entry(_module("inverted_pendulums", "InvertedDoublePendulum"),
                                       "InvertedDoublePendulum-v5", "mjx"),
    "soccer_walker2d": _Entry(_module("soccer", "SoccerWalker2d"), None, "mjx"),
    "soccer_humanoid": _Entry(_module("soccer", "SoccerHumanoid"), None, "mjx"),
    "soccer_humanoid_fast": _Entry(_module("soccer", "SoccerHumanoidFast"), None, "mjx"),
    **{f"brax_{task}": _Entry(_module("brax_mjx", "BraxEnv", task), None, "mjx")
       for task in ("ant", "halfcheetah", "hopper", "humanoid", "inverted_pendulum", "walker2d")},
}
_ALIASES = {e.gym_id.lower(): short for short, e in _REGISTRY.items() if e.gym_id}


def names() -> list[str]:
    """Every known name: short names first, then Gymnasium ids."""
    return sorted(_REGISTRY) + sorted(e.gym_id for e in _REGISTRY.values() if e.gym_id)


def canonical(name: str) -> str:
    """The short name of `name`; raises ValueError listing the known names."""
    key = name.lower()
    key = _ALIASES.get(key, key)
    if key not in _REGISTRY:
        raise ValueError(f"unknown env {name!r}; known envs: {', '.join(names())}")
    return key


def backend(name: str) -> str:
    """'jax' for pure-JAX tasks, 'mjx' for MuJoCo MJX tasks."""
    return _REGISTRY[canonical(name)].backend


PHYSICS = ("faithful", "fast")  # an MJX task's physics profiles; the first is the default


def physics_options(physics: str) -> dict:
    """The `make` options that select a physics profile ({} for the default, which every task has)."""
    return {} if physics == PHYSICS[0] else {"physics": physics}


def check_physics(name: str, physics: str) -> None:
    """ValueError unless task `name` has the physics profile `physics` (without building it)."""
    if physics not in PHYSICS:
        raise ValueError(f"physics={physics!r}; choose from {', '.join(PHYSICS)}")
    if physics == PHYSICS[0]:
        return
    have = [n for n in sorted(_REGISTRY) if fast_profile(n)]
    if not fast_profile(canonical(name)):
        raise ValueError(f"{canonical(name)} has no {physics!r} physics profile; tasks that have one: "
                         f"{', '.join(have) or 'none'}")


def fast_profile(name: str) -> bool:
    """Whether task `name` (a short name) defines a fast physics profile."""
    entry = _REGISTRY[name]
    if entry.backend != "mjx" or name.startswith("brax_"):
        return False
    module, cls_name = entry.build.profile_source
    cls = getattr(importlib.import_module(f"envs.{module}"), cls_name)
    return bool(cls.fast.exclude or cls.fast.options)


def requires(name: str) -> str | None:
    """The pip requirement the task `name` needs beyond this package's own (None: nothing)."""
    return _REGISTRY[canonical(name)].requires


def make(name: str, max_episode_steps: int | None = None, **options) -> EpisodeWrapper:
    """The task `name` with its time limit (the task's default unless given); `options` go to
    the task's constructor (an MJX task's mjOption fields and `linesearch`, say)."""
    task = _REGISTRY[canonical(name)].build(**options)
    return EpisodeWrapper(task, max_episode_steps or task.max_episode_steps)


__all__ = ["PHYSICS", "Env", "EnvState", "EpisodeWrapper", "backend", "canonical", "check_physics",
           "configure_xla", "fast_profile", "make", "names", "physics_options", "requires"]
