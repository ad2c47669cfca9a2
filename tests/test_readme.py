"""Every Python block of the README runs as written, in order, from the repository's root."""

import re
from pathlib import Path

import matplotlib

ROOT = Path(__file__).parent.parent


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_python_blocks_run_in_order(monkeypatch, tmp_path):
    matplotlib.use("Agg")
    blocks = python_blocks((ROOT / "README.md").read_text())
    assert len(blocks) >= 3
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    for number, block in enumerate(blocks, 1):
        code = block.replace('scene.save_html("scene.html")', f'scene.save_html({str(tmp_path / "scene.html")!r})')
        exec(compile(code, f"README.md python block {number}", "exec"), namespace)  # noqa: S102
    assert namespace["plan"].status == "ok"
    assert (tmp_path / "scene.html").is_file()
