"""The documentation site builds with warnings as errors, every Python block of its pages runs as
written, every `sfcore` command of its shell blocks runs, and every `sfcore` command the README
shows is one the command line accepts."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

ROOT = Path(__file__).parent.parent
PAGES = sorted((ROOT / "docs").rglob("*.md"))


def fenced(text: str) -> list[tuple[str, str]]:
    """Every fenced block of a Markdown text as ``(language, body)``, in order."""
    found, language, body = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if language is None:
                language, body = line[3:].strip(), []
            else:
                found.append((language, "\n".join(body) + "\n"))
                language = None
        elif language is not None:
            body.append(line)
    return found


def blocks(text: str, language: str) -> list[str]:
    return [body for lang, body in fenced(text) if lang == language]


def commands(text: str) -> list[str]:
    """The ``sfcore ...`` lines of the shell blocks (comments and continuations joined)."""
    found = []
    for block in blocks(text, "sh"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#")[0].strip()
            if line.startswith("sfcore "):
                found.append(line)
    return found


def test_the_site_builds_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                            cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "site" / "api" / "arm" / "index.html").read_text().count("forward_dynamics") > 3


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p.read_text(), "python")],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_python_blocks_of_a_page_run_in_order(page, monkeypatch):
    matplotlib.use("Agg")
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    for number, block in enumerate(blocks(page.read_text(), "python"), 1):
        exec(compile(block, f"{page.name} python block {number}", "exec"), namespace)  # noqa: S102


@pytest.mark.parametrize("page", [p for p in PAGES if commands(p.read_text())], ids=lambda p: str(p.relative_to(ROOT)))
def test_commands_of_a_page_run(page, tmp_path):
    for command in commands(page.read_text()):
        result = subprocess.run([sys.executable, "-m", "sfcore", *shlex.split(command)[1:]], cwd=tmp_path,
                                capture_output=True, text=True, timeout=600)
        assert result.returncode == 0, f"{command}: {result.stderr}"


def test_the_readmes_commands_parse():
    """The README's commands (shell blocks, and ``$ sfcore ...`` lines over printed output) are
    ones the command line accepts, their configs exist (the commands that run are timed there)."""
    from sfcore.runs.cli import build_parser
    from sfcore.runs.config import load_config

    parser = build_parser()
    text = (ROOT / "README.md").read_text()
    shown = commands(text) + [line.split("#")[0].strip()[2:] for block in blocks(text, "")
                              for line in block.splitlines() if line.startswith("$ sfcore ")]
    assert len(shown) >= 3
    for command in shown:
        args = parser.parse_args(shlex.split(command)[1:])  # argparse exits on a stale command
        if getattr(args, "config", None):
            load_config(ROOT / args.config if (ROOT / args.config).exists() else args.config)
