"""Writing a report: its typed blocks as Markdown and as a standalone HTML page, its tables.

A report is a list of blocks (:class:`Heading`, :class:`Para`, :class:`Table`,
:class:`Figure`); this module only renders them. Every heading below the title gets an anchor
(:func:`anchor` of its text), a table of contents follows the title's first paragraphs, a
table may link a column's cells to anchors, and the HTML page can embed its figures
(``self_contained``) so that it stands alone. The layout is in Jinja2 templates
(``templates/report.md.j2``, ``templates/report.html.j2``, the HTML one autoescaped); this
module turns the blocks into the plain values they show (:func:`view`).
"""

from __future__ import annotations

import base64
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import jinja2
import pandas as pd

__all__ = ["Block", "Heading", "Para", "Table", "Figure", "Contents", "anchor", "view",
           "render_markdown", "render_html", "write_report"]

_TEMPLATES = Path(__file__).with_name("templates")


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

#: Where raw HTML starts in Markdown (CommonMark: an open or closing tag, a comment, a
#: declaration, a processing instruction, an autolink): ``<`` before a letter, /, ! or ?.
_HTML_START = re.compile(r"<(?=[A-Za-z/!?])")


def _md_text(text: object) -> str:
    """Text for Markdown with any raw HTML made inert: the ``<`` that would open a tag is
    written ``&lt;``, which renders as ``<``. Names come from campaign files (campaign, task,
    model, metric, factor names): ``<script>`` must read as itself, as in report.html."""
    return _HTML_START.sub("&lt;", str(text))


def _md_cell(text: object) -> str:
    return _md_text(text).replace("|", "\\|").replace("\n", " ")


_NUMBER = re.compile(r"^\s*(?:[<>]\s*)?[-+]?(?:\d[\d,]*\.?\d*|\.\d+)(?:e[-+]?\d+)?\s*%?\s*$|"
                     r"^\s*(?:NaN|inf|-inf)\s*$", re.IGNORECASE)


def _numeric_columns(frame: pd.DataFrame) -> list[bool]:
    """Per column, whether every cell reads as a number (right-aligned; text is left)."""
    out = []
    for col in frame.columns:
        cells = [str(v) for v in frame[col] if str(v).strip() not in ("", "-", "\u2013")]
        out.append(bool(cells) and all(_NUMBER.match(c) for c in cells))
    return out


_CSS = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;font-size:14px}"
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;"
        "padding:2px 6px;text-align:left}td.n{text-align:right;white-space:nowrap}th{background:#f2f2f2}"
        "figure{display:inline-block;margin:0.5em}figcaption{font-size:12px;color:#444;"
        "max-width:640px}")


def _data_uri(path: Path) -> str:
    kind = {".png": "image/png", ".svg": "image/svg+xml", ".pdf": "application/pdf"}.get(
        path.suffix.lower(), "application/octet-stream")
    return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _tree(blocks: Sequence[Block]) -> list[dict]:
    """The level-2 headings, each with its level-3 headings as children."""
    tree: list[dict] = []
    for level, text, ref in _contents(blocks):
        item = {"text": text, "anchor": ref, "children": []}
        if level == 3 and tree:
            tree[-1]["children"].append(item)
        else:
            tree.append(item)
    return tree


def view(blocks: Sequence[Block], embed_from: Path | None = None) -> list[dict]:
    """The blocks as plain dictionaries for the templates (``kind`` names the block).

    Parameters
    ----------
    blocks : sequence of Block
        The report.
    embed_from : pathlib.Path, optional
        The report folder: figures become data URIs (``src``) read from there.

    Returns
    -------
    list of dict
        Per block: ``heading`` (level, text, anchor), ``contents`` (entries: level, text,
        anchor; tree: level-2 entries with their level-3 children), ``para`` (text), ``table``
        (columns, numeric per column, rows of cells: text, link, numeric) or ``figure``
        (path, src, alt, caption, width_px at 96 px per inch).
    """
    out: list[dict] = []
    for block in blocks:
        if isinstance(block, Heading):
            out.append({"kind": "heading", "level": block.level, "text": block.text,
                        "anchor": anchor(block.text)})
        elif isinstance(block, Contents):
            out.append({"kind": "contents", "tree": _tree(blocks), "entries": [
                {"level": lv, "text": t, "anchor": a} for lv, t, a in _contents(blocks)]})
        elif isinstance(block, Para):
            out.append({"kind": "para", "text": block.text})
        elif isinstance(block, Table):
            t = block.frame
            numeric = _numeric_columns(t)
            links = block.links or {}
            rows = [[{"text": str(v), "numeric": n,
                      "link": links.get(col, [None] * len(t))[i]}
                     for col, v, n in zip(t.columns, r, numeric, strict=True)]
                    for i, r in enumerate(t.itertuples(index=False))]
            out.append({"kind": "table", "columns": [str(c) for c in t.columns],
                        "numeric": numeric, "rows": rows})
        elif isinstance(block, Figure):
            src = _data_uri(embed_from / block.path) if embed_from is not None else block.path
            out.append({"kind": "figure", "path": block.path, "src": src, "alt": block.alt,
                        "caption": block.caption,
                        "width_px": round(96 * block.width_in) if block.width_in else None})
    return out


@lru_cache(maxsize=2)
def _environment(markup: bool) -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(_TEMPLATES), autoescape=markup,
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    env.filters["md"] = _md_cell
    env.filters["mdtext"] = _md_text
    return env


def render_markdown(blocks: Sequence[Block]) -> str:
    """Render report blocks as GitHub-flavoured Markdown (template ``report.md.j2``)."""
    text = _environment(False).get_template("report.md.j2").render(blocks=view(blocks))
    return text.strip("\n") + "\n"


def render_html(blocks: Sequence[Block], title: str, embed_from: Path | None = None) -> str:
    """Render report blocks as an HTML page (template ``report.html.j2``, autoescaped).
    Figures are linked by their relative paths, or, with ``embed_from`` (the report folder),
    embedded as data URIs: the page then refers to no other file."""
    return _environment(True).get_template("report.html.j2").render(
        blocks=view(blocks, embed_from), title=title, css=_CSS)


def write_report(out_dir: Path, blocks: Sequence[Block], tables: dict[str, pd.DataFrame],
                 self_contained: bool = False) -> None:
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    for name, table in tables.items():
        table.to_csv(out_dir / "tables" / f"{name}.csv", index=False)
    (out_dir / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
    (out_dir / "report.html").write_text(render_html(blocks, "swarmcomm analysis report",
                                                     out_dir if self_contained else None),
                                         encoding="utf-8")
