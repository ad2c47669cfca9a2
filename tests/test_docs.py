"""The documentation site builds with warnings as errors, every Python block of its pages runs as
written, every `sfcore` command of its shell blocks runs, and every `sfcore` command the README
shows is one the command line accepts."""

import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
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


def build_site(out: Path, docstring_warning: bool = False) -> subprocess.CompletedProcess:
    """``mkdocs build --strict`` into ``out``; with ``docstring_warning``, from a copy of the
    sources whose rollouts.py has the docstring that made `make docs` fail (issue 32)."""
    # the notebooks run in a kernel of their own; MPLBACKEND=Agg (make test's) would keep their figures out
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"} | {"NO_MKDOCS_2_WARNING": "1"}
    cwd = ROOT
    if docstring_warning:
        cwd = out.parent / "checkout"
        shutil.copytree(ROOT, cwd, ignore=shutil.ignore_patterns(".venv*", ".git", "results", "site"), symlinks=True)
        config = cwd / "mkdocs.yml"  # the notebooks are not what is tested here: not executed
        config.write_text(config.read_text().replace("execute: true", "execute: false"))
        rollouts = cwd / "sfcore" / "rollouts.py"
        rollouts.write_text(rollouts.read_text().replace(
            "        p_kept: End points at those samples, shape ``(trials, K, m)`` [m].\n",
            "        p_kept: End points at those samples, shape ``(trials, K, m)`` [m].\n"
            "        nominal, noise_variance, noise_period, seed, integrator, first_trial, diverged, substeps,\n"
            "        controller, saturated: As in `Rollouts`.\n"))  # the docstring as it was
        env["PYTHONPATH"] = str(cwd)  # mkdocstrings reads the copy's sources
    # not -q: it sets mkdocs' logger to ERROR, so that a warning never reached --strict's count
    # and the test passed on a site `make docs` refused (issue 32)
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                          cwd=cwd, capture_output=True, text=True, env=env)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    pytest.importorskip("mkdocs")
    out = tmp_path_factory.mktemp("docs") / "site"
    result = build_site(out)
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if line.startswith("WARNING")]  # mkdocs' own
    assert not warnings, "\n".join(warnings)
    return out


def test_the_site_builds_strictly(site):
    assert (site / "api" / "arm.html").read_text().count("forward_dynamics") > 3
    # the docstrings' maths is typeset (MathJax over arithmatex), not shown as raw `.. math::`
    for page in ("planning", "controllability", "arm", "control"):
        html = (site / "api" / f"{page}.html").read_text()
        assert 'class="arithmatex"' in html and ".. math::" not in html, page
    # the notebooks are pages with their outputs: executed when the site is built
    for notebook in sorted((ROOT / "notebooks").glob("*.ipynb")):
        html = (site / "notebooks" / f"{notebook.stem}.html").read_text()
        assert html.count("<img") >= 1 and "data:image/png;base64" in html, notebook.name


@pytest.mark.slow
def test_a_docstring_warning_fails_the_build(tmp_path):
    """The test above can fail: the docstring griffe warned about makes the strict build fail."""
    pytest.importorskip("mkdocs")
    result = build_site(tmp_path / "site", docstring_warning=True)
    assert result.returncode != 0 and "griffe" in result.stderr and "rollouts.py" in result.stderr, result.stderr


def test_the_maths_renders_offline_from_disk(site):
    """Opened from file:// with no network, a page with display maths shows MathJax's output, not
    raw TeX; MathJax is in the site, and no page loads a script from a CDN."""
    from test_viz import _chromium

    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("CI must have Chromium: .ci/run installs the Debian package 'chromium'")
        pytest.skip("no Chromium on this machine (apt-get install chromium)")
    assert (site / "javascripts" / "mathjax" / "tex-mml-chtml.js").is_file()
    page = site / "api" / "controllability.html"
    assert "cdn.jsdelivr" not in page.read_text() and "$$" in page.read_text() or "\\[" in page.read_text()
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}",
             "--virtual-time-budget=15000", "--dump-dom", page.as_uri()],
            capture_output=True, text=True, timeout=120).stdout
    assert dom.count("<mjx-container") >= 3, dom[:2000]
    text = re.sub(r"<script.*?</script>|<style.*?</style>|<[^>]+>", " ", dom, flags=re.S)
    assert "\\[" not in text and "\\int_0^T" not in text  # no raw display maths left on the page


def test_the_site_links_pages_as_files_so_that_it_works_from_disk(site):
    html = (site / "index.html").read_text()
    assert 'href="install.html"' in html and 'href="install/"' not in html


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
