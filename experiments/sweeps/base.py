"""The types a named sweep is made of: its variants, its presets, and the sweep itself.

A sweep's variants differ only in traced hyperparameters, so every run of a sweep (variant
× seed) is one compiled program; a variant with static overrides is a program of its own. A
preset fixes the task(s), seeds, budget and the static settings; command-line flags override
its env, seeds and steps.
"""
from __future__ import annotations

import dataclasses
from typing import Callable


@dataclasses.dataclass(frozen=True)
class Variant:
    label: str
    hparams: dict  # overrides of the preset's HParams
    config: dict = dataclasses.field(default_factory=dict)  # static overrides: a program of its own


@dataclasses.dataclass(frozen=True)
class Preset:
    description: str
    envs: tuple[str, ...]
    seeds: int
    steps: int  # env steps per run
    config: dict = dataclasses.field(default_factory=dict)  # Config overrides
    hparams: dict = dataclasses.field(default_factory=dict)  # HParams shared by every variant
    variants: Callable[[bool], list] | None = None  # a smaller set than the sweep's own
    options: dict = dataclasses.field(default_factory=dict)  # settings of the sweep's evaluation


@dataclasses.dataclass(frozen=True)
class Sweep:
    name: str
    description: str
    variants: Callable[[bool], list[Variant]]  # grid: bool -> variants
    swept: tuple[str, ...]  # the HParams names that the variants set
    presets: dict[str, Preset]
    default_preset: str = "quick"
    config: dict = dataclasses.field(default_factory=dict)  # Config fields every preset shares
    report: Callable | None = None  # (folder, runs, metrics) -> markdown; the sweep's own tables
    # (folder, plan, programs: list[runner.ProgramResult]) -> markdown: plays the trained policies
    evaluate: Callable | None = None
    # names of the task's info that `evaluate` totals per episode: `experiments.evaluate` plays
    # with the same, so that one compiled program serves both, and writes them to eval.csv
    play_sums: tuple[str, ...] = ()
