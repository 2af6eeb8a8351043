"""The project's own model document exists, and the code cites it, never a planning file."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_no_spec_references_in_the_code():
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in (ROOT / "src").rglob("*.py")
            for n, line in enumerate(p.read_text().splitlines(), 1) if "SPEC" in line]
    assert not hits, hits


def test_model_document_sections_cited_exist():
    doc = (ROOT / "docs" / "model.md").read_text()
    sections = set(re.findall(r"^##+ (\d+(?:\.\d+)?)[. ]", doc, flags=re.M))
    cited = {m for p in (ROOT / "src").rglob("*.py")
             for m in re.findall(r"docs/model\.md section (\d+(?:\.\d+)?)", p.read_text())}
    assert cited, "the code cites no section of docs/model.md"
    assert cited <= sections, sorted(cited - sections)
    assert "docs/model.md" in (ROOT / "README.md").read_text()


STUDY_METHODS = ROOT / ".." / "shared" / "study-methods.tex"
# docs/model.md quotes the study in one form: a blockquote paragraph '> "..." (study, PLACE)'.
_STUDY_QUOTE = re.compile(r'"(?P<text>.+)" \(study, (?P<place>[^()]+)\)', re.S)
_STUDY_PLACE = re.compile(r"abstract|results and discussion|section (I|II|III|IV)(-[A-D])?( .+)?")
_TEX_SYMBOLS = {"times": "×", "pi": "π", "phi": "φ", "pm": "±", "emptyset": "∅", "in": "∈",
                "neq": "≠", "ldots": "...", "bullet": "•", "circ": "○", "%": "%"}


def _plain(text: str) -> str:
    """Text with LaTeX markup, quote and dash styles and all whitespace normalised away."""
    text = re.sub(r"\\(?:cite|ref|label|footnote|begin|end)\{[^{}]*\}", "", text)
    text = text.replace("\\\\", " ").replace("&", "|")         # table rows and cells
    text = re.sub(r"\\([a-zA-Z]+|%)", lambda m: _TEX_SYMBOLS.get(m.group(1), ""), text)
    text = re.sub(r"\\.", "", text).replace("~", " ")
    text = re.sub(r"``|''|[“”]", '"', text).replace("’", "'").replace("…", "...")
    text = re.sub(r"[{}$`]", "", text)
    text = re.sub(r"---|--|[—–]", "-", text)
    return re.sub(r"\s+", "", text)


def _study_quotes(doc: str) -> list[tuple[str, str]]:
    """(text, place) of every quote of the study in docs/model.md (one per blockquote paragraph)."""
    quotes, para = [], []
    for line in doc.splitlines() + [""]:
        if line.lstrip().startswith(">"):  # a blockquote, also one indented in a list item
            para.append(line.lstrip()[1:].strip())
            continue
        text = " ".join(para)
        para = []
        if text.startswith('"'):
            m = _STUDY_QUOTE.fullmatch(text)
            assert m, f"a blockquote opens a quote but is not in the form '\"...\" (study, ...)': {text[:80]}"
            quotes.append((m["text"], m["place"]))
    return quotes


def _study_parts(tex: str) -> dict[str, str]:
    """The study's text by place: "abstract" (everything before section I) and "section IV-B"
    style keys, numbered as IEEEtran numbers them, each normalised by :func:`_plain`."""
    tex = re.sub(r"(?<!\\)%.*", "", tex)  # LaTeX comments
    parts, key, sec, sub = {}, "abstract", 0, 0
    romans = ["I", "II", "III", "IV", "V", "VI", "VII", "VIII"]
    for chunk in re.split(r"(\\(?:sub)?section\{[^{}]*\})", tex):
        if chunk.startswith("\\section{"):
            sec, sub = sec + 1, 0
            key = f"section {romans[sec - 1]}"
        elif chunk.startswith("\\subsection{"):
            sub += 1
            key = f"section {romans[sec - 1]}-{'ABCDEFGH'[sub - 1]}"
        else:
            parts[key] = parts.get(key, "") + _plain(chunk)
    return parts


def test_model_document_quotes_the_study_verbatim():
    if not STUDY_METHODS.is_file():
        pytest.skip(f"the study's methods text is not at {STUDY_METHODS}")
    doc = (ROOT / "docs" / "model.md").read_text()
    parts = _study_parts(STUDY_METHODS.read_text())
    study = "".join(parts.values())
    quotes = _study_quotes(doc)
    cited = re.sub(r"`[^`\n]*`", "", doc).count("(study,")
    assert cited == len(quotes), "a citation of the study outside the blockquote form"
    bad_place = [place for _, place in quotes if not _STUDY_PLACE.fullmatch(place)]
    assert not bad_place, bad_place
    checked, missing = 0, []
    for text, place in quotes:
        pieces = [_plain(p) for p in text.split("[...]")]
        pieces = [p for p in pieces if re.search(r"\w", p)]  # not a bare "." after an omission
        assert sum(map(len, pieces)) >= 20, f"too short to check: {text}"
        if place == "results and discussion":
            # these parts of the study are left out of the methods text; a quote found there
            # must cite its section instead
            assert "".join(pieces) not in study, f"{text[:60]}... is in the methods text"
            continue
        key = re.match(r"abstract|section [IV]+(-[A-D])?", place)[0]
        # the quote's pieces, in order, within the part it names (a section: any subsection)
        texts = [t for k, t in parts.items() if k == key or k.startswith(key + "-")]
        found = False
        for part in texts:
            at = 0
            for piece in pieces:
                at = part.find(piece, at)
                if at < 0:
                    break
                at += len(piece)
            found = found or at >= 0
        if not found:
            missing.append(f"({place}) {text}")
        checked += 1
    assert not missing, missing
    assert checked >= 15, f"only {checked} quotes of the study's methods text"
