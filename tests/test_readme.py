"""The README's examples, run as shown.

Convention (stated at the top of README.md): a block fenced as ``console`` is run, in order, in one
fresh folder; each ``$ `` line is a command and the lines after it, up to the next ``$ ``, are its
output as kept when the README was written. A ``sh`` block (``make run``, ``make test``) is set-up
and is not run here. The kept output must appear in the real output, line by line in order, with
numbers, ids and runs of spaces masked (timings and noise change from run to run); ``…`` stands for
lines left out, and a line ending in ``…`` matches as a prefix.

``pip install -e examples/plugin-sampler`` registers the example's entry points as pip would, in a
``.dist-info`` on the path (`tests.plugins`: pip cannot build the package offline here). Commands run
in this process through `bssrdf_bench.cli.main` (one interpreter start for all of them), stdout captured.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import sys
from pathlib import Path

import pytest

from bssrdf_api import registry
from bssrdf_bench.cli import main
from tests.plugins import EXAMPLE, example_site

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAX_LINES = 150
PLUGIN_INSTALL = "pip install -e examples/plugin-sampler"


def console_blocks(text: str) -> list[list[tuple[str, list[str]]]]:
    """Each ``console`` block as ``[(command, [kept output lines])]``."""
    blocks = []
    for body in re.findall(r"^```console\n(.*?)^```", text, flags=re.S | re.M):
        steps = []
        for line in body.splitlines():
            if line.startswith("$ "):
                steps.append((line[2:], []))
            elif steps and line.strip():
                steps[-1][1].append(line)
        blocks.append(steps)
    return blocks


def masked(line: str) -> str:
    """A line with its numbers and hex ids (run ids' tails, commits) as ``#`` and its runs of spaces as one."""
    line = re.sub(r"(?<=-)[0-9a-f]{6}\b|\b(?=[0-9a-f]*\d)[0-9a-f]{6,}\b", "#", line)
    line = re.sub(r"[-+]?(\d[\w.]*|\.\d\w*)", "#", line)
    return re.sub(r"\s+", " ", line).strip()


def matches(kept: list[str], printed: str) -> bool:
    """Whether every kept line (``…`` skipped) matches a printed line, in order (`masked` both)."""
    out = [masked(line) for line in printed.splitlines()]
    i = 0
    for line in kept:
        if line.strip() == "…":
            continue
        want = masked(line)
        prefix = want.endswith("…")
        want = want.rstrip("… ")
        while i < len(out) and not (out[i].startswith(want) if prefix else out[i] == want):
            i += 1
        if i == len(out):
            return False
        i += 1
    return True


def run_command(command: str, site: Path) -> tuple[int, str]:
    if command == PLUGIN_INSTALL:
        example_site(site.parent)
        for path in (str(site), str(EXAMPLE)):
            sys.path.insert(0, path)
        os.environ["PYTHONPATH"] = os.pathsep.join([str(site), str(EXAMPLE), os.environ.get("PYTHONPATH", "")])
        registry._entry_points.cache_clear()
        return 0, ""
    argv = shlex.split(command)
    assert argv[0] == "bssrdf-bench", f"the README runs only bssrdf-bench in console blocks: {command}"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv[1:])
    return code, out.getvalue()


def test_the_readme_is_short_and_its_blocks_follow_the_convention():
    """At most `MAX_LINES` lines; every command of the README's Commands list has a run example."""
    text = README.read_text()
    assert len(text.splitlines()) <= MAX_LINES
    shown = {shlex.split(c)[1] for block in console_blocks(text) for c, _ in block if c.startswith("bssrdf-bench")}
    from bssrdf_bench.cli import _command_modules
    assert {name for name, _ in _command_modules()} <= shown


def test_every_console_block_runs_as_shown(tmp_path, monkeypatch):
    """Each command exits 0 and prints its kept output (numbers masked); the folder starts empty but for
    a link to examples/."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", os.environ.get("PYTHONPATH", ""))
    monkeypatch.setattr(sys, "path", list(sys.path))
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    try:
        for block in console_blocks(README.read_text()):
            for command, kept in block:
                code, printed = run_command(command, tmp_path / "site")
                assert code == 0, f"{command}: exit {code}\n{printed}"
                assert matches(kept, printed), f"{command}: printed\n{printed}\nkept in the README\n" + "\n".join(kept)
    finally:
        registry._entry_points.cache_clear()


@pytest.mark.parametrize("kept, printed, ok", [
    (["x: 1.5 s"], "x: 2.25 s\n", True),
    (["x: 1.5 s", "…", "done"], "x: 2 s\nmore\ndone\n", True),
    (["long line…"], "long line with more\n", True),
    (["x: 1.5 s"], "y: 1.5 s\n", False),
    (["b", "a"], "a\nb\n", False),
    (["20261224-094455-my-suite-02cc31 done"], "20261224-100901-my-suite-de45a1 done\n", True),
    (["20261224-094455-my-suite-02cc31 done"], "20261224-100901-my-suite-abcdef done\n", True),
])
def test_kept_output_matching(kept, printed, ok):
    """The matcher masks numbers and spacing, keeps order and words: a changed word or order fails."""
    assert matches(kept, printed) is ok
