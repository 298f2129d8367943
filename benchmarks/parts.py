"""The named benchmark parts: which module each runs, with which arguments, for which figure."""
from __future__ import annotations

from typing import NamedTuple

from benchmarks.compile_flags import CB as COMMAND_BUFFERS

CB = f"--xla_gpu_enable_command_buffer={COMMAND_BUFFERS}"


class Step(NamedTuple):
    """One command of a part: `python -m benchmarks.<module> <args> --out <folder>/<sub>`."""
    module: str
    args: tuple[str, ...]        # "{tmp}" stands for a scratch folder the part's steps share
    sub: str = ""                # subfolder of the part's folder ("" for the folder itself)
    xla_flags: str = ""          # appended to XLA_FLAGS for this command only


class Part(NamedTuple):
    figure: str                  # what it reproduces (a line of docs/performance.md)
    steps: tuple[Step, ...]


PARTS: dict[str, Part] = {
    "ant": Part("one Ant run at Brax's config with Brax PPO's choices (brax_like_norm), 20M steps: steady env steps/s, share of raw physics, end to end",
                (Step("throughput", ("--parts", "raw,train", "--train-envs", "brax_ant", "--steps", "20000000")),)),
    "humanoid": Part("one Humanoid run at Brax's config with Brax PPO's choices (brax_like_norm), 20M steps: steady env steps/s, share of raw physics, end to end",
                     (Step("throughput", ("--parts", "raw,train", "--train-envs", "brax_humanoid", "--steps", "20000000")),)),
    "ant_cache": Part("Ant's 20M steps with the programs loaded from the compile cache (run twice: cold, then warm)",
                      (Step("throughput", ("--parts", "train", "--train-envs", "brax_ant", "--cache-dir", "{tmp}/xla-cache"), "cold"),
                       Step("throughput", ("--parts", "train", "--train-envs", "brax_ant", "--cache-dir", "{tmp}/xla-cache"), "warm"))),
    "large_run": Part("one Ant run at Brax's config (brax_like_norm), 20M steps, its envs split over every visible device: env steps/s, final return",
                      (Step("large_run", ("--env", "brax_ant", "--steps", "20000000")),)),
    "brax_ppo": Part("Brax PPO on Ant and Humanoid at its own settings, 20M steps: steady env steps/s, end to end",
                     (Step("brax_ppo", ("--env", "ant"), "ant"), Step("brax_ppo", ("--env", "humanoid"), "humanoid"))),
    "time_to_score": Part("wall-clock to Brax PPO's 20M-step deterministic eval return (3 Brax PPO runs), against ppo_jax "
                          "with 1, 3 and 8 seeds vmapped at the Brax config, with Brax's SiLU and reward scale, and with "
                          "its tanh-squashed Gaussian too, with its advantage over unrolls too, and with its LeCun init and Adam ε too, with its advantage form and dropped truncations too, and with its observation statistics too, "
                          "Ant and Humanoid; returns at 5M, 10M, 20M steps",
                          tuple(Step("time_to_score", ("--env", f"brax_{t}", "--brax-seeds", "1,2,3",
                                                        "--variants", "brax_config,brax_like,brax_like_tanh,brax_like_unroll,brax_like_all,brax_like_adv,brax_like_norm"), t)
                                for t in ("ant", "humanoid"))),
    "sweep": Part("the classic-config sweep of 64 and 256 vmapped runs on brax_hopper against raw physics",
                  (Step("throughput", ("--parts", "sweep", "--sweep-runs", "64,256", "--sweep-iterations", "4")),)),
    "env_throughput": Part("raw physics of every MJX task at 4096 envs (the environments table)",
                           (Step("env_throughput", ("--envs", "4096", "--steps", "25", "--repeats", "1")),
                            Step("env_throughput", ("brax_ant", "brax_hopper", "brax_humanoid", "--envs", "4096",
                                                    "--steps", "25", "--repeats", "1"), "brax"))),
    "linesearch": Part("Hopper and Walker2d at 512 envs: MJX's line search, ppo_jax's, and with XLA command buffers",
                       tuple(Step("env_throughput", ("hopper", "walker2d", "--envs", "512", "--steps", "25", "--repeats", "2",
                                                     "--linesearch", ls), sub, flags)
                             for ls, sub, flags in (("scan", "scan", ""), ("while", "while", ""), ("while", "while_cb", CB)))),
    "iteration_flops": Part("FLOPs of an Ant and a Humanoid iteration besides the physics (any card; add the rates with --)",
                            (Step("iteration_flops", ("--env", "brax_ant"), "ant"),
                             Step("iteration_flops", ("--env", "brax_humanoid"), "humanoid"))),
    "compile_parts": Part("Ant's training program: StableHLO sizes, and its compile with each start draw, with the evaluation, "
                          "and time_to_score's program (brax_like_norm, 3 seeds vmapped) with and without it",
                          (Step("compile_parts", ("--env", "brax_ant", "--envs", "4096", "--tries", "1")),)),
    "compile_flags": Part("Ant's cold compile by default, without GPU autotuning and with command buffers",
                          (Step("compile_flags", ("--env", "brax_ant", "--envs", "4096", "--tries", "1")),)),
    "determinism": Part("a classic-preset Hopper sweep run twice in fresh processes: metrics.csv identical?",
                        tuple(Step("determinism", ("--repeats", "2", "--", "classic", "--preset", "paper", "--env", "hopper",
                                                   "--seeds", "2", "--steps", "16384", "--progress", "2"), sub, flags)
                              for sub, flags in (("plain", ""), ("deterministic_ops", "--xla_gpu_deterministic_ops=true")))),
    "heavy_tails_cost": Part("the heavy_tails paper programs on inverted_pendulum: with the diagnostics, ROBUST-PPO-NOCLIP's, plain, and all runs in one",
                             (Step("heavy_tails_cost", ("--preset", "paper", "--env", "inverted_pendulum",
                                                        "--iterations", "4")),)),
    "contact_census": Part("which candidate collision pairs of each MJX task touch, under random, bang-bang, zero and trained policies (any CPU)",
                           (Step("contact_census", ("--episodes", "50", "--steps", "1000",
                                                    "--policy", "benchmarks/results/classic_hopper/h200-2026-12-16",
                                                    "--policy", "benchmarks/results/classic_halfcheetah/h100-2026-12-16",
                                                    "--policy", "benchmarks/results/classic_walker2d/cpu+h200-2026-12-17")),)),
    "physics_split": Part("one physics step of every faithful MJX task at 4096 envs: collision, constraints and solver, integrator",
                          (Step("physics_split", ("--envs", "4096")),)),
    "fast_physics": Part("env steps/s of every MJX task's faithful and fast physics at 4096 envs, beside Brax's bodies",
                         (Step("env_throughput", ("--envs", "4096", "--steps", "25", "--repeats", "1"), "faithful"),
                          Step("env_throughput", ("--envs", "4096", "--steps", "25", "--repeats", "1",
                                                  "--physics", "fast"), "fast"),
                          Step("env_throughput", ("brax_ant", "brax_hopper", "brax_humanoid", "--envs", "4096",
                                                  "--steps", "25", "--repeats", "1"), "brax"))),
    "physics_drift": Part("how far one env step of each fast-profile deviation moves from the faithful step (any CPU)",
                          (Step("physics_drift", ()),)),
    "physics_learning": Part("PPO at the classic settings, 8 seeds, 1M steps, on faithful and fast physics: final returns",
                             (Step("physics_learning", ("inverted_pendulum", "reacher", "swimmer", "hopper",
                                                        "halfcheetah", "walker2d")),)),
}
