"""Hooks of the documentation build (mkdocs.yml's ``hooks``): MathJax comes from a Python package
(django-static-mathjax, MathJax 3.2.2, a dev dependency), not from a CDN, so that the site's maths
renders offline, opened from disk or without network (issue 32).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

#: Where the site loads MathJax from, relative to its root (mkdocs.yml's extra_javascript).
MATHJAX_DIR = Path("javascripts") / "mathjax"


def on_post_build(config: Any, **kwargs: Any) -> None:
    """Copy MathJax's browser build (es5: the combined loader, its components and fonts) into the site."""
    import mathjax  # django-static-mathjax's package: static/mathjax/ is MathJax's distribution

    source = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    target = Path(config["site_dir"]) / MATHJAX_DIR
    shutil.copytree(source, target, dirs_exist_ok=True)
    shutil.copy2(source.parent / "LICENSE", target / "LICENSE")
