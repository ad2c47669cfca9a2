"""How results show themselves: a few lines in a terminal, a small table in Jupyter.

A result holds arrays of thousands of numbers; printing them is never what a user wants. Each
result type builds a title and a handful of ``(label, value)`` rows with `summary`, and
gets ``__repr__`` (plain text) and ``_repr_html_`` (a two-column table) from them.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence

import numpy as np


def vector(values: Iterable[float] | np.ndarray, fmt: str = "+.4f") -> str:
    """``(+0.2200, -0.0000)``: a short vector in one line."""
    return "(" + ", ".join(f"{float(x):{fmt}}" for x in np.asarray(values, dtype=float).ravel()) + ")"


def shape(array: np.ndarray | None, unit: str = "") -> str:
    """``(1000, 474, 2) float64 [m]``, or ``not recorded`` for None."""
    if array is None:
        return "not recorded"
    return f"{tuple(array.shape)} {array.dtype}" + (f" [{unit}]" if unit else "")


class Summary:
    """A title and ``(label, value)`` rows, rendered as text or HTML."""

    def __init__(self, title: str, rows: Sequence[tuple[str, str]]):
        self.title, self.rows = title, list(rows)

    def text(self) -> str:
        """The title, then one indented ``label: value`` line per row."""
        width = max((len(label) for label, _ in self.rows), default=0)
        return "\n".join([self.title] + [f"  {label:<{width}}  {value}" for label, value in self.rows])

    def html(self) -> str:
        """A two-column HTML table under a bold title."""
        body = "".join(f"<tr><td style='text-align:left'>{html.escape(label)}</td>"
                       f"<td style='text-align:left'><code>{html.escape(value)}</code></td></tr>"
                       for label, value in self.rows)
        return f"<div><b>{html.escape(self.title)}</b><table>{body}</table></div>"


def summary(title: str, rows: Sequence[tuple[str, str]]) -> Summary:
    """Build a `Summary`."""
    return Summary(title, rows)


def cloud_table(times_s: Sequence[float], std_major_mm: Sequence[float], std_minor_mm: Sequence[float],
                angle_deg: Sequence[float]) -> str:
    """The table of error clouds (section III-B, Fig. 4): time [s], standard deviations along and
    across the principal axis [mm], their ratio, and the axis's angle to ``u_N1`` [deg].
    """
    lines = [f"{'t [s]':>7} {'major std [mm]':>15} {'minor std [mm]':>15} {'ratio':>7} {'angle to u_N1 [deg]':>20}"]
    for t, major, minor, angle in zip(times_s, std_major_mm, std_minor_mm, angle_deg):
        ratio = major / minor if minor > 0 else float("inf")
        lines.append(f"{t:7.3f} {major:15.3f} {minor:15.3f} {ratio:7.1f} {angle:20.2f}")
    return "\n".join(lines)
