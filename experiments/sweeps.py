"""Named sweeps and their presets: which variants run side by side, on what, for how long.

A sweep's variants differ only in traced hyperparameters, so every run of a sweep (variant
× seed) is one compiled program. A preset fixes the task(s), seeds, budget and the static
settings; command-line flags override its env, seeds and steps.
"""
from __future__ import annotations

import dataclasses
import itertools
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


# The quick presets' Pendulum-v1 setting, shared by the sweeps: 16 envs × 128 steps, and (all but
# outer_lr, whose critic keeps the default 3e-4) Adam at 1e-3 for both networks with γ 0.95.
QUICK_CONFIG = {"num_envs": 16, "num_steps": 128}
QUICK_HP = {"lr": 1e-3, "lr_critic": 1e-3, "gamma": 0.95}


def _outer_lr_variants(grid: bool) -> list[Variant]:
    if not grid:
        return [Variant("base PPO (σ=1)", {"outer_lr": 1.0, "outer_decay": 1.0}),
                Variant("outer-PPO (σ=1.5)", {"outer_lr": 1.5, "outer_decay": 1.0}),
                Variant("decay-PPO (σ0=1.5, ×0.99)", {"outer_lr": 1.5, "outer_decay": 0.99})]
    return [Variant(f"σ0={s:g}, decay={d:g}", {"outer_lr": s, "outer_decay": d})
            for s, d in itertools.product((0.5, 1.0, 1.5, 2.0, 3.0), (1.0, 0.99, 0.95))]


# The early-stopping paper (Sun et al.): baselines' defaults (its Table 4) with every
# code-level optimization on; K and d_target traced, the program runs max K epochs and masks.
KS = (4, 10, 20, 40, 80)
D_TARGETS = (0.015, 0.02, 0.025, 0.03, 0.05)
MODES = {0: "PPO", 1: "KLE-Stop", 2: "KLE-Rollback"}
BASELINES = {"gamma": 0.99, "gae_lambda": 0.97, "clip_eps": 0.2, "max_grad_norm": 0.5, "lr": 3e-4,
             "lr_critic": 3e-4, "norm_adv": 1, "norm_obs": 1, "scale_reward": 1, "clip_value": 1,
             "anneal_lr": 1, "clip_grad": 1, "ortho_init": 1, "tanh": 1}


def _early_stop_variants(ks, ds):
    def variants(grid: bool) -> list[Variant]:
        out = [Variant(f"PPO K={k}", {"epochs": k, "kl_mode": 0}) for k in ks]
        for mode in (1, 2):
            out += [Variant(f"{MODES[mode]} K={k} d={d:g}", {"epochs": k, "kl_mode": mode, "kl_target": d})
                    for k in ks for d in ds]
        return out
    return variants


def _kl_penalty_variants(grid: bool) -> list[Variant]:
    """PPO paper Table 1's objectives (the surrogate is unclipped unless 'clip')."""
    out = [Variant("no clipping or penalty", {"clip_surrogate": 0}),
           Variant("PPO-NOCLIP (no ratio, value or gradient clipping)",
                   {"clip_surrogate": 0, "clip_value": 0, "clip_grad": 0})]
    out += [Variant(f"clip ε={e:g}", {"clip_surrogate": 1, "clip_eps": e}) for e in (0.1, 0.2, 0.3)]
    out += [Variant(f"adaptive KL d_targ={d:g}", {"clip_surrogate": 0, "kl_coef": 1.0, "kl_adaptive": 1,
                                                  "kl_adaptive_target": d}) for d in (0.003, 0.01, 0.03)]
    out += [Variant(f"fixed KL β={b:g}", {"clip_surrogate": 0, "kl_coef": b}) for b in (0.3, 1.0, 3.0, 10.0)]
    return out


# The ten code-level optimizations of Sun et al. Section III-B, as (label, HParams on, off).
# Minibatch updates change a shape (Config.num_minibatches), so their off state is a
# program of its own: full-batch updates, one minibatch.
CODE_LEVEL = {
    "KLE-Stop": ({"kl_mode": 1, "kl_target": 0.03}, {"kl_mode": 0}),
    "advantage normalization": ({"norm_adv": 1}, {"norm_adv": 0}),
    "observation normalization": ({"norm_obs": 1}, {"norm_obs": 0}),
    "reward scaling": ({"scale_reward": 1}, {"scale_reward": 0}),
    "value-loss clipping": ({"clip_value": 1}, {"clip_value": 0}),
    "learning-rate annealing": ({"anneal_lr": 1}, {"anneal_lr": 0}),
    "minibatch updates": ({}, {}),
    "global gradient clipping": ({"clip_grad": 1}, {"clip_grad": 0}),
    "orthogonal initialization": ({"ortho_init": 1}, {"ortho_init": 0}),
    "tanh activations": ({"tanh": 1}, {"tanh": 0}),
}
FULL_BATCH = {"num_minibatches": 1}


def _code_level_variants(grid: bool) -> list[Variant]:
    on = {k: v for opt, (hp, _) in CODE_LEVEL.items() for k, v in hp.items()}
    off = {k: v for opt, (_, hp) in CODE_LEVEL.items() for k, v in hp.items()}
    out = [Variant("all on", on)]
    for opt, (_, hp_off) in CODE_LEVEL.items():
        cfg = FULL_BATCH if opt == "minibatch updates" else {}
        out.append(Variant(f"all but {opt}", {**on, **hp_off}, cfg))
    out.append(Variant("none", off, FULL_BATCH))
    for opt, (hp_on, _) in CODE_LEVEL.items():
        cfg = {} if opt == "minibatch updates" else FULL_BATCH
        out.append(Variant(f"only {opt}", {**off, **hp_on}, cfg))
    return out


def _report(name):
    def report(folder, runs, metrics):
        from experiments import paper_tables
        return getattr(paper_tables, name)(folder, runs, metrics)
    return report


# CleanRL's ppo_continuous_action defaults (the classic MuJoCo PPO): its wrappers normalize
# observations and scale rewards, both clipped to ±10; value loss clipped; 64×64 tanh networks.
CLEANRL = {"lr": 3e-4, "lr_critic": 3e-4, "anneal_lr": 1, "gamma": 0.99, "gae_lambda": 0.95,
           "clip_eps": 0.2, "clip_value": 1, "vf_coef": 0.5, "ent_coef": 0.0, "clip_grad": 1,
           "max_grad_norm": 0.5, "norm_adv": 1, "norm_obs": 1, "scale_reward": 1, "ortho_init": 1,
           "tanh": 1}


SWEEPS: dict[str, Sweep] = {
    "outer_lr": Sweep(
        name="outer_lr",
        description=("The Effects of Decay Schedules on Outer PPO: base PPO (σ=1), outer-PPO "
                     "(σ=1.5) and decay-PPO (σ0=1.5, σ_k=σ0·0.99^k); --grid: σ0 ∈ {0.5,1,1.5,2,3} "
                     "× decay ∈ {1,0.99,0.95}"),
        variants=_outer_lr_variants,
        swept=("outer_lr", "outer_decay"),
        config={"outer_schedule": "exponential"},
        presets={
            "quick": Preset(
                description="Pendulum-v1, 8 seeds, 200k steps per run: minutes on a 2-core CPU",
                envs=("pendulum",), seeds=8, steps=200_000,
                config=QUICK_CONFIG, hparams={"lr": 1e-3, "gamma": 0.95}),
            "paper": Preset(
                description=("the paper's setting on MJX: Humanoid-v5 and Walker2d-v5, 8 seeds, 2M steps "
                             "per run, PPO's MuJoCo defaults (2048-step batches, 10 epochs × 32 "
                             "minibatches); for a GPU"),
                envs=("humanoid", "walker2d"), seeds=8, steps=2_000_000),
            "tiny": Preset(
                description="CartPole, 2 seeds, a few iterations: a smoke test of the whole job",
                envs=("cartpole",), seeds=2, steps=4096,
                config={"num_envs": 8, "num_steps": 64, "num_minibatches": 4, "num_epochs": 2}),
        }),
    "early_stop": Sweep(
        name="early_stop",
        description=("An Empirical Investigation of Early Stopping Optimizations in PPO: K ∈ {4,10,20,"
                     "40,80} × d_target ∈ {0.015,0.02,0.025,0.03,0.05} × {PPO, KLE-Stop, KLE-Rollback}, "
                     "every code-level optimization on, KL by k1 as in the paper's code; Tables 1-2 and Fig. 1"),
        variants=_early_stop_variants(KS, D_TARGETS),
        swept=("epochs", "kl_mode", "kl_target"),
        # k1 (mean of log π_old − log π over the last minibatch's actions), as the paper's code
        # measured it: on Pendulum (README, "Measured") the analytic KL stops far later.
        config={"num_epochs": max(KS), "kl_estimator": "k1"},
        report=_report("early_stop"),
        presets={
            "quick": Preset(
                description="Pendulum-v1, K ∈ {4,10,20} × d ∈ {0.015,0.03}, 2 seeds, 100k steps: minutes on a CPU",
                envs=("pendulum",), seeds=2, steps=100_000,
                config={**QUICK_CONFIG, "num_epochs": 20}, hparams={**BASELINES, **QUICK_HP},
                variants=_early_stop_variants((4, 10, 20), (0.015, 0.03))),
            "paper": Preset(
                description=("the paper's 11 MuJoCo tasks as far as envs/ has them, 2 seeds, 2M steps, "
                             "Table 4 hyperparameters; batches of 64 envs × 32 steps (baselines: 1 × 2048)"),
                envs=("reacher", "pusher", "thrower", "striker", "inverted_pendulum", "halfcheetah",
                      "hopper", "swimmer", "walker2d", "ant", "humanoid"),
                seeds=2, steps=2_000_000, hparams=BASELINES),
            "tiny": Preset(
                description="CartPole, 1 seed, K ∈ {4,10,20,40,80} × d ∈ 5 × 3 modes, 2 iterations: a smoke test",
                envs=("cartpole",), seeds=1, steps=1024,
                config={"num_envs": 8, "num_steps": 64, "num_minibatches": 2}, hparams=BASELINES),
        }),
    "kl_penalty": Sweep(
        name="kl_penalty",
        description=("PPO paper Table 1: no clipping or penalty, clip ε ∈ {0.1,0.2,0.3}, adaptive KL "
                     "d_targ ∈ {0.003,0.01,0.03}, fixed β ∈ {0.3,1,3,10}, and PPO-NOCLIP; normalized score"),
        variants=_kl_penalty_variants,
        swept=("clip_surrogate", "clip_eps", "kl_coef", "kl_adaptive", "kl_adaptive_target"),
        report=_report("kl_penalty"),
        presets={
            "quick": Preset(description="Pendulum-v1, 3 seeds, 150k steps: minutes on a CPU",
                            envs=("pendulum",), seeds=3, steps=150_000,
                            config=QUICK_CONFIG, hparams=QUICK_HP),
            "paper": Preset(description=("the PPO paper's 7 MuJoCo tasks, 3 seeds, 1M steps, its "
                                         "MuJoCo settings (2048-step batches, 10 epochs × 32 minibatches)"),
                            envs=("halfcheetah", "hopper", "inverted_double_pendulum", "inverted_pendulum",
                                  "reacher", "swimmer", "walker2d"), seeds=3, steps=1_000_000,
                            hparams={"anneal_lr": 0}),
            "tiny": Preset(description="CartPole, 1 seed, 2 iterations: a smoke test", envs=("cartpole",),
                           seeds=1, steps=1024, config={"num_envs": 8, "num_steps": 64, "num_minibatches": 2,
                                                        "num_epochs": 2}),
        }),
    "code_level": Sweep(
        name="code_level",
        description=("the ten code-level optimizations of Sun et al. III-B: each switched off in turn "
                     "from all on, and each switched on alone from none"),
        variants=_code_level_variants,
        swept=("kl_mode", "norm_adv", "norm_obs", "scale_reward", "clip_value", "anneal_lr", "clip_grad",
               "ortho_init", "tanh"),
        report=_report("code_level"),
        presets={
            "quick": Preset(description="Pendulum-v1, 3 seeds, 150k steps: minutes on a CPU",
                            envs=("pendulum",), seeds=3, steps=150_000,
                            config=QUICK_CONFIG, hparams={**BASELINES, **QUICK_HP}),
            "paper": Preset(description="Hopper, Walker2d, HalfCheetah; 3 seeds, 1M steps, Table 4 settings",
                            envs=("hopper", "walker2d", "halfcheetah"), seeds=3, steps=1_000_000,
                            hparams=BASELINES),
            "tiny": Preset(description="CartPole, 1 seed, 2 iterations: a smoke test", envs=("cartpole",),
                           seeds=1, steps=1024, config={"num_envs": 8, "num_steps": 64, "num_minibatches": 2,
                                                        "num_epochs": 2}, hparams=BASELINES),
        }),
    "classic": Sweep(
        name="classic",
        description=("PPO at CleanRL's ppo_continuous_action settings, one variant over seeds, "
                     "beside CleanRL's published 1M-step returns where it has them"),
        variants=lambda grid: [Variant("PPO (CleanRL settings)", {})],
        swept=(),
        report=_report("classic"),
        presets={
            "quick": Preset(description="Pendulum-v1, 4 seeds, 200k steps: about 1.5 minutes on a 2-core CPU",
                            envs=("pendulum",), seeds=4, steps=200_000,
                            config=QUICK_CONFIG, hparams={**CLEANRL, **QUICK_HP}),
            "paper": Preset(description=("Hopper-v5, Walker2d-v5, HalfCheetah-v5; 8 seeds, 1M steps; "
                                         "2048-step batches as 64 envs × 32 steps (CleanRL: 1 × 2048), "
                                         "10 epochs × 32 minibatches"),
                            envs=("hopper", "walker2d", "halfcheetah"), seeds=8, steps=1_000_000,
                            hparams=CLEANRL),
            "tiny": Preset(description="CartPole, 2 seeds, 2 iterations: a smoke test", envs=("cartpole",),
                           seeds=2, steps=1024, config={"num_envs": 8, "num_steps": 64, "num_minibatches": 2,
                                                        "num_epochs": 2}, hparams=CLEANRL),
        }),
}


def get(name: str) -> Sweep:
    if name not in SWEEPS:
        raise ValueError(f"unknown sweep {name!r}; known sweeps: {', '.join(sorted(SWEEPS))}")
    return SWEEPS[name]
