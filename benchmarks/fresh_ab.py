"""An A/B of compile-time variants, each try in a fresh Python process (no compile cache shared).

Shared by `compile_parts.py`, `compile_overlap.py` and `compile_flags.py`: each takes --env,
--envs and --tries, and reruns itself with a hidden `--one MODE`, which prints
`SECONDS <float>` last; lines the child prints that begin with `NOTE ` are passed on after
its try's line.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from typing import Callable, Sequence


def main(script: str, doc: str, modes: Sequence[str], one: Callable[[str, str, int], float],
         describe: Callable[[str, float], str], before: Callable[[str, int], None] | None = None):
    """Parse the shared flags; with --one run `one(mode, env, envs)`, else alternate the modes."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("--env", default="brax_ant")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--tries", type=int, default=2)
    p.add_argument("--one", choices=list(modes), help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.one:
        print(f"SECONDS {one(a.one, a.env, a.envs):.2f}")
        return
    if before is not None:
        before(a.env, a.envs)
    for t in range(a.tries):
        for mode in modes:
            out = subprocess.run([sys.executable, script, "--one", mode, "--env", a.env, "--envs", str(a.envs)],
                                 check=True, capture_output=True, text=True).stdout
            print(f"try {t + 1} {describe(mode, float(out.split('SECONDS')[-1]))}", flush=True)
            for line in out.splitlines():
                if line.startswith("NOTE "):
                    print("  " + line[5:], flush=True)
