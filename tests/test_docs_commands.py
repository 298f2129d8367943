"""The documentation agrees with the code: every `python -m experiments.<cmd> …` and
`python -m benchmarks …` command in README.md and docs/*.md parses (sweeps are planned, which
compiles nothing), every flag of docs/cli.md's tables exists, and every relative link resolves.
"""
from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```", re.M | re.S)
SHELL = {"bash", "sh", "shell", "console"}  # other blocks (Python, diagrams) hold no commands
INLINE = re.compile(r"`([^`]+)`")
COMMAND = re.compile(r"python -m ((?:experiments|benchmarks)[\w.]*)(.*)")
# Placeholders of the docs and a value each parses with; "..." (more of the same) is dropped.
PLACEHOLDERS = {"FOLDER": "runs/a", "OUT": "runs/out", "D": "runs/d", "DIR": "runs/dir", "PATH": "runs/a.gif",
                "PART": "ant", "PRESET": "quick", "ENV": "hopper", "TASK": "hopper", "N": "2", "S": "60", "SECONDS": "60"}
SWEEP_NAME = "outer_lr"  # for NAME in the sweep's place
OVERRIDES = {"--set": "lr=1e-3", "--config": "num_envs=16"}  # for NAME=VALUE after each


def _commands(text: str) -> list[str]:
    """The `python -m experiments…` / `python -m benchmarks…` commands of a markdown page."""
    snippets = []
    for lang, block in FENCE.findall(text):
        if lang.strip() in SHELL:
            snippets += block.replace("\\\n", " ").splitlines()
    snippets += [" ".join(s.split()) for s in INLINE.findall(FENCE.sub("", text))]
    found = []
    for s in snippets:
        s = s.split(" #")[0]  # a shell comment
        for m in COMMAND.finditer(s):
            rest = re.split(r"&&|;|\|", m.group(2))[0]
            found.append(f"python -m {m.group(1)}{rest}".strip())
    return found


def _documented():
    out = []
    for page in PAGES:
        for cmd in dict.fromkeys(_commands(page.read_text())):
            out.append(pytest.param(cmd, id=f"{page.name}: {cmd}"[:100]))
    return out


def _argv(tokens: list[str]) -> list[str]:
    argv = []
    for i, tok in enumerate(tokens):
        if tok == "...":
            continue
        if tok == "NAME=VALUE" and i and tokens[i - 1] in OVERRIDES:
            tok = OVERRIDES[tokens[i - 1]]
        argv.append(PLACEHOLDERS.get(tok, tok))
    return argv


def _exit_code(fn, *args) -> None:
    """Run fn(*args) quietly; fail where it exits or returns a nonzero code (argparse: 2)."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
        try:
            result = fn(*args)
            code = result if isinstance(result, int) else 0
        except SystemExit as e:
            code = e.code or 0
    assert code == 0, f"exit {code}: {err.getvalue().strip().splitlines()[-1:]}"


def _check_sweep(argv: list[str]) -> None:
    from experiments import sweep

    if argv and argv[0] == "NAME":
        argv = [SWEEP_NAME, *argv[1:]]
    _exit_code(sweep._parse, argv)
    if "--help" in argv or "-h" in argv:
        return
    args = sweep._parse(argv)
    if args.list:
        _exit_code(sweep.main, argv)
    elif args.resume:  # the folder's own plan: no plan flag may stand beside it
        default = sweep._parse([])
        changed = [f for f in sweep.PLAN_FLAGS if getattr(args, f) != getattr(default, f)]
        assert not changed, f"--resume refuses {changed}"
    else:
        assert args.sweep, "names no sweep"
        sweep.plan_of(argv)  # unknown sweep, preset, env or field: ValueError
    assert args.max_seconds is None or args.max_seconds > 0


def _check_evaluate(argv: list[str]) -> None:
    from experiments import evaluate

    _exit_code(evaluate._parse, argv)


def _check_merge(argv: list[str], monkeypatch) -> None:
    from experiments import merge

    monkeypatch.setattr(merge, "merge", lambda out, folders, **kw: out)
    _exit_code(merge.main, argv)


def _check_reproduce(argv: list[str]) -> None:
    from experiments import reproduce

    if argv and argv[0] == "NAME":
        argv = ["early_stop", *argv[1:]]
    _exit_code(reproduce._parse, argv)
    reproduce.study_of(reproduce._parse(argv).name)  # an unknown study: ValueError


def _check_benchmarks(argv: list[str], monkeypatch) -> None:
    import benchmarks.__main__ as bench

    monkeypatch.setattr(bench, "run_part", lambda *a, **kw: None)
    monkeypatch.setattr(bench, "write_index", lambda d: d)
    _exit_code(bench.main, argv)


@pytest.mark.parametrize("command", _documented())
def test_documented_command_parses(command, monkeypatch):
    module, *tokens = shlex.split(command)[2:]
    argv = _argv(tokens)
    if module == "experiments.sweep":
        _check_sweep(argv)
    elif module == "experiments.evaluate":
        _check_evaluate(argv)
    elif module == "experiments.merge":
        _check_merge(argv, monkeypatch)
    elif module == "experiments.reproduce":
        _check_reproduce(argv)
    elif module == "benchmarks":
        _check_benchmarks(argv, monkeypatch)
    else:  # a script of its own (benchmarks.<part>, an investigation): the module exists
        assert importlib.util.find_spec(module) is not None, f"no module {module}"


def test_the_commands_are_found():
    """The extraction sees the main job, a resume, evaluate, merge and the benchmarks."""
    found = {p.values[0] for p in _documented()}
    for expected in ("python -m experiments.sweep outer_lr", "python -m experiments.evaluate FOLDER",
                     "python -m benchmarks list"):
        assert expected in found
    assert any(c.startswith("python -m experiments.sweep --resume") for c in found)
    assert any(c.startswith("python -m experiments.merge") for c in found)


def test_a_flag_or_preset_that_does_not_exist_fails():
    with pytest.raises(AssertionError, match="exit 2"):
        _check_sweep(["outer_lr", "--no-such-flag"])
    with pytest.raises(AssertionError, match="exit 2"):
        _check_evaluate(["runs/a", "--no-such-flag"])
    with pytest.raises(ValueError, match="unknown preset"):
        _check_sweep(["outer_lr", "--preset", "no_such_preset"])


def _help(module: str) -> str:
    from experiments import evaluate, merge, reproduce, sweep

    fn = {"experiments.sweep": sweep._parse, "experiments.evaluate": evaluate._parse,
          "experiments.merge": merge.main, "experiments.reproduce": reproduce._parse}[module]
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        fn(["--help"])
    return out.getvalue()


def test_every_flag_in_cli_md_exists():
    """Each `--flag` in the first column of a table under `## python -m experiments.X` is X's."""
    sections = re.split(r"^## ", (ROOT / "docs" / "cli.md").read_text(), flags=re.M)[1:]
    checked = 0
    for section in sections:
        m = re.match(r"`python -m (experiments\.\w+)", section)
        if not m:
            continue
        usage = _help(m.group(1))
        for row in re.findall(r"^\| `(--[\w-]+)", section, flags=re.M):
            assert re.search(rf"(?<![\w-]){row}(?![\w-])", usage), f"{m.group(1)} has no {row}"
            checked += 1
    assert checked >= 20


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _anchors(page: Path) -> set[str]:
    """GitHub's heading anchors of a markdown page."""
    slugs, counts = set(), {}
    for heading in re.findall(r"^#+ (.+)$", FENCE.sub("", page.read_text()), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        n = counts.get(slug, 0)
        slugs.add(f"{slug}-{n}" if n else slug)
        counts[slug] = n + 1
    return slugs


def _links():
    out = []
    for page in PAGES:
        text = INLINE.sub("", FENCE.sub("", page.read_text()))
        for target in dict.fromkeys(LINK.findall(text)):
            if not re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                out.append(pytest.param(page, target, id=f"{page.name}: {target}"[:100]))
    return out


@pytest.mark.parametrize("page, target", _links())
def test_relative_link_resolves(page, target):
    path, _, anchor = target.partition("#")
    dest = (page.parent / path).resolve() if path else page
    assert dest.exists(), f"{page.name}: {target} is not in the repository"
    assert ROOT.resolve() in dest.parents or dest == ROOT.resolve(), f"{target} points outside the repository"
    if anchor and dest.suffix == ".md":
        assert anchor in _anchors(dest), f"{page.name}: no heading #{anchor} in {dest.name}"
