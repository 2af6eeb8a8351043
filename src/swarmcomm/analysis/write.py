"""Writing a report: its typed blocks as Markdown and as a standalone HTML page, its tables.

A report is a list of blocks (:class:`Heading`, :class:`Para`, :class:`Table`,
:class:`Figure`); this module only renders them. Every heading below the title gets an anchor
(:func:`anchor` of its text), a table of contents follows the title's first paragraphs, a
table may link a column's cells to anchors, and the HTML page can embed its figures
(``self_contained``) so that it stands alone.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

__all__ = ["Block", "Heading", "Para", "Table", "Figure", "Contents", "anchor",
           "render_markdown", "render_html", "write_report"]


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
    """A table whose cells are already formatted strings; ``links`` maps a column to the
    anchor each of its cells links to (None: no link)."""

    frame: pd.DataFrame
    links: dict[str, list[str | None]] | None = None


@dataclass(frozen=True)
class Contents:
    """Where the table of contents goes: every heading of level 2 and 3 after it."""


def anchor(text: str) -> str:
    """The anchor of a heading: lower case, runs of other characters as one hyphen."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


@dataclass(frozen=True)
class Figure:
    """An image file (path relative to the report folder), its caption and alt text."""

    path: str
    caption: str
    alt: str
    width_in: float | None = None  # shown at this width (inches), whatever its dpi


Block = Heading | Para | Table | Figure | Contents


def _contents(blocks: Sequence[Block]) -> list[tuple[int, str, str]]:
    """(level, text, anchor) of every heading of level 2 or 3."""
    return [(b.level, b.text, anchor(b.text)) for b in blocks
            if isinstance(b, Heading) and b.level in (2, 3)]

def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: Sequence[Block]) -> str:
    """Render report blocks as GitHub-flavoured Markdown."""
    out: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            tag = f'<a id="{anchor(block.text)}"></a>\n' if block.level > 1 else ""
            out.append(tag + "#" * block.level + " " + block.text)
        elif isinstance(block, Contents):
            items = [("  " if level == 3 else "") + f"- [{_md_cell(text)}](#{ref})"
                     for level, text, ref in _contents(blocks)]
            out.append("**Contents**\n\n" + "\n".join(items))
        elif isinstance(block, Para):
            out.append(block.text)
        elif isinstance(block, Table):
            t = block.frame
            numeric = _numeric_columns(t)
            links = block.links or {}
            lines = ["| " + " | ".join(_md_cell(c) for c in t.columns) + " |",
                     "|" + "|".join("---:" if n else ":---" for n in numeric) + "|"]
            for i, r in enumerate(t.itertuples(index=False)):
                cells = []
                for col, v in zip(t.columns, r, strict=True):
                    ref = links.get(col, [None] * len(t))[i]
                    cells.append(f"[{_md_cell(v)}](#{ref})" if ref else _md_cell(v))
                lines.append("| " + " | ".join(cells) + " |")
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


def _data_uri(path: Path) -> str:
    kind = {".png": "image/png", ".svg": "image/svg+xml", ".pdf": "application/pdf"}.get(
        path.suffix.lower(), "application/octet-stream")
    return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(blocks: Sequence[Block], title: str, embed_from: Path | None = None) -> str:
    """Render report blocks as an HTML page. Figures are linked by their relative paths, or,
    with ``embed_from`` (the report folder), embedded as data URIs: the page then refers to
    no other file."""
    esc = html.escape
    out = [f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{esc(title)}</title>"
           f"<style>{_CSS}</style></head><body>"]
    for block in blocks:
        if isinstance(block, Heading):
            ident = f" id='{anchor(block.text)}'" if block.level > 1 else ""
            out.append(f"<h{block.level}{ident}>{esc(block.text)}</h{block.level}>")
        elif isinstance(block, Contents):
            items, depth = [], 2
            for level, text, ref in _contents(blocks):
                while depth < level:
                    items.append("<ul>")
                    depth += 1
                while depth > level:
                    items.append("</ul>")
                    depth -= 1
                items.append(f"<li><a href='#{ref}'>{esc(text)}</a></li>")
            items += ["</ul>"] * (depth - 2)
            out.append("<nav><b>Contents</b><ul>" + "".join(items) + "</ul></nav>")
        elif isinstance(block, Para):
            out.append(f"<p>{esc(block.text)}</p>")
        elif isinstance(block, Table):
            t = block.frame
            numeric = _numeric_columns(t)
            links = block.links or {}
            head = "".join(f"<th>{esc(str(c))}</th>" for c in t.columns)
            rows = []
            for i, r in enumerate(t.itertuples(index=False)):
                cells = []
                for col, v, n in zip(t.columns, r, numeric, strict=True):
                    ref = links.get(col, [None] * len(t))[i]
                    text = f"<a href='#{ref}'>{esc(str(v))}</a>" if ref else esc(str(v))
                    cells.append(f"<td class='n'>{text}</td>" if n else f"<td>{text}</td>")
                rows.append("<tr>" + "".join(cells) + "</tr>")
            body = "".join(rows)
            out.append(f"<table><tr>{head}</tr>{body}</table>")
        elif isinstance(block, Figure):
            size = (f" style='width:{round(96 * block.width_in)}px'"  # CSS: 96 px per inch
                    if block.width_in else "")
            src = _data_uri(embed_from / block.path) if embed_from is not None else block.path
            out.append(f"<figure><img src='{esc(src)}' alt='{esc(block.alt)}'{size}>"
                       f"<figcaption>{esc(block.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(out_dir: Path, blocks: Sequence[Block], tables: dict[str, pd.DataFrame],
                 self_contained: bool = False) -> None:
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    for name, table in tables.items():
        table.to_csv(out_dir / "tables" / f"{name}.csv", index=False)
    (out_dir / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
    (out_dir / "report.html").write_text(render_html(blocks, "swarmcomm analysis report",
                                                     out_dir if self_contained else None),
                                         encoding="utf-8")
