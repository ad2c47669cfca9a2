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
    # the notebooks run in a kernel of their own; MPLBACKEND=Agg (make test's) would keep their figures out
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"} | {"NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                            cwd=ROOT, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    site = tmp_path / "site"
    assert (site / "api" / "arm" / "index.html").read_text().count("forward_dynamics") > 3
    # the docstrings' maths is typeset (MathJax over arithmatex), not shown as raw `.. math::`
    for page in ("planning", "controllability", "arm", "control"):
        html = (site / "api" / page / "index.html").read_text()
        assert 'class="arithmatex"' in html and ".. math::" not in html, page
    # the notebooks are pages with their outputs: executed when the site is built
    for notebook in sorted((ROOT / "notebooks").glob("*.ipynb")):
        html = (site / "notebooks" / notebook.stem / "index.html").read_text()
        assert html.count("<img") >= 1 and "data:image/png;base64" in html, notebook.name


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


def test_the_commands_the_readme_and_the_docs_show_parse():
    """Every ``$ sfcore ...`` line over printed output (README and docs) is one the command line
    accepts and its config exists; the README's command table names every command there is."""
    import re

    from sfcore.runs.cli import build_parser
    from sfcore.runs.config import load_config

    parser = build_parser()
    shown = []
    for text in [(ROOT / "README.md").read_text()] + [page.read_text() for page in PAGES]:
        shown += [line.split("#")[0].strip()[2:] for block in blocks(text, "")
                  for line in block.replace("\\\n", " ").splitlines() if line.startswith("$ sfcore ")]
    assert len(shown) >= 3
    for command in shown:
        args = parser.parse_args(shlex.split(command)[1:])  # argparse exits on a stale command
        if getattr(args, "config", None):
            load_config(ROOT / args.config if (ROOT / args.config).exists() else args.config)
    table = re.findall(r"`sfcore ([a-z-]+)", (ROOT / "README.md").read_text())
    subcommands = set(next(a for a in parser._actions if a.dest == "command").choices)
    assert set(table) <= subcommands
    assert subcommands - set(table) <= {"figures-html"}, sorted(subcommands - set(table))
