"""Writing a report: its typed blocks as Markdown and as a standalone HTML page, its tables.

A report is a list of blocks (:class:`Heading`, :class:`Para`, :class:`Table`,
:class:`Figure`); this module only renders them.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

__all__ = ["Block", "Heading", "Para", "Table", "Figure", "render_markdown", "render_html",
           "write_report"]


@dataclass(frozen=True)
class Heading:
    """A section heading, level 1 (the title) to 3."""

    level: int
    text: str


@dataclass(frozen=True)
class Para:
    """A paragraph of plain text."""

    text: str


@dataclass(frozen=True)
class Table:
    """A table whose cells are already formatted strings."""

    frame: pd.DataFrame


@dataclass(frozen=True)
class Figure:
    """An image file (path relative to the report folder), its caption and alt text."""

    path: str
    caption: str
    alt: str
    width_in: float | None = None  # shown at this width (inches), whatever its dpi


Block = Heading | Para | Table | Figure

def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: Sequence[Block]) -> str:
    """Render report blocks as GitHub-flavoured Markdown."""
    out: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            out.append("#" * block.level + " " + block.text)
        elif isinstance(block, Para):
            out.append(block.text)
        elif isinstance(block, Table):
            t = block.frame
            numeric = _numeric_columns(t)
            lines = ["| " + " | ".join(_md_cell(c) for c in t.columns) + " |",
                     "|" + "|".join("---:" if n else ":---" for n in numeric) + "|"]
            lines += ["| " + " | ".join(_md_cell(v) for v in r) + " |"
                      for r in t.itertuples(index=False)]
            out.append("\n".join(lines))
        elif isinstance(block, Figure):
            out.append(f"![{_md_cell(block.alt)}]({block.path})\n\n*{block.caption}*")
    return "\n\n".join(out) + "\n"


_NUMBER = re.compile(r"^\s*(?:[<>]\s*)?[-+]?(?:\d[\d,]*\.?\d*|\.\d+)(?:e[-+]?\d+)?\s*%?\s*$|"
                     r"^\s*(?:NaN|inf|-inf)\s*$", re.IGNORECASE)


def _numeric_columns(frame) -> list[bool]:
    """Per column, whether every cell reads as a number (right-aligned; text is left)."""
    out = []
    for col in frame.columns:
        cells = [str(v) for v in frame[col] if str(v).strip() not in ("", "-")]
        out.append(bool(cells) and all(_NUMBER.match(c) for c in cells))
    return out


_CSS = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;font-size:14px}"
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:left}td.n{text-align:right}th{background:#f2f2f2}"
        "figure{display:inline-block;margin:0.5em}figcaption{font-size:12px;color:#444;"
        "max-width:640px}")


def render_html(blocks: Sequence[Block], title: str) -> str:
    """Render report blocks as a standalone HTML page (figures linked, not embedded)."""
    esc = html.escape
    out = [f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{esc(title)}</title>"
           f"<style>{_CSS}</style></head><body>"]
    for block in blocks:
        if isinstance(block, Heading):
            out.append(f"<h{block.level}>{esc(block.text)}</h{block.level}>")
        elif isinstance(block, Para):
            out.append(f"<p>{esc(block.text)}</p>")
        elif isinstance(block, Table):
            t = block.frame
            numeric = _numeric_columns(t)
            head = "".join(f"<th>{esc(str(c))}</th>" for c in t.columns)
            body = "".join("<tr>" + "".join(
                f"<td class='n'>{esc(str(v))}</td>" if n else f"<td>{esc(str(v))}</td>"
                for v, n in zip(r, numeric, strict=True)) + "</tr>"
                for r in t.itertuples(index=False))
            out.append(f"<table><tr>{head}</tr>{body}</table>")
        elif isinstance(block, Figure):
            size = (f" style='width:{round(96 * block.width_in)}px'"  # CSS: 96 px per inch
                    if block.width_in else "")
            out.append(f"<figure><img src='{esc(block.path)}' alt='{esc(block.alt)}'{size}>"
                       f"<figcaption>{esc(block.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(out_dir: Path, blocks: Sequence[Block], tables: dict[str, pd.DataFrame]) -> None:
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    for name, table in tables.items():
        table.to_csv(out_dir / "tables" / f"{name}.csv", index=False)
    (out_dir / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
    (out_dir / "report.html").write_text(render_html(blocks, "swarmcomm analysis report"),
                                         encoding="utf-8")
