"""Every section of a document cited by title or number exists as a markdown heading.

Code, tests, templates, benchmarks and docs point the reader to sections of the repository's
own documents: ``docs/performance.md, "Multiply-adds"``, ``docs/theory.md section 9.4``,
``README.md, "Joint friction and rotor inertia"`` (a citation may wrap over comment lines).
This test finds every such citation in the repository's .py, .jinja, .md, .c and .h files
and checks that the cited file exists and has a heading (``#`` to ``######``, outside code
fences) with exactly that title, or with that section number (``## 9. ...``, ``### 9.4 ...``).
A heading's subtitle after ": " may be left out of the citation; a bold bullet is not a
heading.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from helpers import ROOT

SUFFIXES = {".py", ".jinja", ".md", ".c", ".h"}
#: not the project's files: environments, caches, build output
SKIP_DIRS = {".git", ".venv", "venv", "node_modules", "build", "dist", "__pycache__",
             ".pytest_cache", ".mypy_cache", ".ruff_cache"}

#: a comment line's leading marker: "#:", "#", "//", "/*", "*", "{#" (and a docstring's quotes)
_COMMENT = re.compile(r'^\s*(?:#:|#|//|/\*+|\*(?!\*)|\{#|"""|\'\'\')?\s*')
_TITLE = r'"[^"\n]+"'
#: docs/<file>.md or README.md, a markdown link's target, then "Title"[, "Title" and "Title"]
#: or "section N[.M]"; a bare number only after docs/<file>.md
_CITATION = re.compile(
    r'(?<![A-Za-z_/])(?P<path>(?:docs/)?[A-Za-z_]+\.md|README(?=\'s))(?:\]\([^)\s]*\))?(?:\'s)?[,:]?[ ]'
    r'(?:section[ ](?P<num>\d+(?:\.\d+)*)'
    rf'|(?P<titles>{_TITLE}(?:[ ]?(?:,|and|, and)[ ]{_TITLE})*))')
_BARE_NUMBER = re.compile(r'(?P<path>docs/[a-z_]+\.md)[,]?[ ](?P<num>\d+(?:\.\d+)+)\b')
_HEADING = re.compile(r'^(#{1,6})[ \t]+(.+?)[ \t]*#*[ \t]*$')
_NUMBERED = re.compile(r'^(\d+(?:\.\d+)*)\.?[ ]+(.+)$')


def joined(text: str) -> tuple[str, list[int]]:
    """The text with each line's comment marker removed and the lines joined by one space
    (so a citation wrapped over comment lines reads as one), and where each line starts."""
    parts, starts, at = [], [], 0
    for line in text.splitlines():
        part = " ".join(_COMMENT.sub("", line, count=1).split())
        starts.append(at)
        parts.append(part)
        at += len(part) + 1
    return " ".join(parts), starts


def citations(text: str) -> list[tuple[int, str, str, str]]:
    """(line, cited file, "title" or "number", the title or number) for every citation."""
    flat, starts = joined(text)

    def line_of(offset: int) -> int:
        return next(i for i in range(len(starts) - 1, -1, -1) if starts[i] <= offset) + 1

    found = []  # (offset, rank within the citation, line, file, kind, cited)
    for m in _CITATION.finditer(flat):
        path, line = m["path"], line_of(m.start())
        if m["num"]:
            found.append((m.start(), 0, line, path, "number", m["num"]))
        else:
            found += [(m.start(), i, line, path, "title", t)
                      for i, t in enumerate(re.findall(r'"([^"]+)"', m["titles"]))]
    for m in _BARE_NUMBER.finditer(flat):
        found.append((m.start(), 0, line_of(m.start()), m["path"], "number", m["num"]))
    return [f[2:] for f in sorted(found)]


def headings(markdown: str) -> list[str]:
    """The text of every markdown heading outside fenced code blocks."""
    out, fence = [], None
    for line in markdown.splitlines():
        stripped = line.strip()
        if stripped.startswith(("```", "~~~")):
            marker = stripped[:3]
            fence = None if fence == marker else (fence or marker)
            continue
        m = None if fence else _HEADING.match(line)
        if m:
            out.append(m[2])
    return out


def has_section(markdown: str, kind: str, cited: str) -> bool:
    """Whether a heading has the cited number, or the cited title: the whole heading, the
    heading without its number, or the part before its subtitle ("A soft contact" for
    "A soft contact: `--plant mujoco`")."""
    for h in headings(markdown):
        numbered = _NUMBERED.match(h)
        if kind == "number" and numbered and numbered[1] == cited:
            return True
        title = numbered[2] if numbered else h
        if kind == "title" and cited in (h, title, title.split(": ", 1)[0]):
            return True
    return False


def cited_file(path: str) -> Path:
    """docs/x.md, or a bare x.md (as "theory.md section 10"), in docs/; README.md at the root."""
    name = Path(path).name
    return ROOT / "README.md" if name in ("README", "README.md") else ROOT / "docs" / name


def project_files() -> list[Path]:
    """The files searched for citations (not this one: its examples below are planted)."""
    out = []
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
        out += [Path(folder) / f for f in sorted(files) if Path(f).suffix in SUFFIXES]
    return [p for p in out if p.resolve() != Path(__file__).resolve()]


def all_citations() -> list[tuple[str, str, str, str]]:
    out = []
    for p in project_files():
        text = p.read_text(encoding="utf-8", errors="replace")
        out += [(f"{p.relative_to(ROOT)}:{line}", path, kind, cited)
                for line, path, kind, cited in citations(text)]
    return out


CITATIONS = all_citations()


def test_citations_are_found():
    """The extractor sees the repository's citations (a broken pattern would pass vacuously)."""
    files = {cited_file(path).name for _, path, _, _ in CITATIONS}
    assert {"performance.md", "theory.md"} <= files
    assert len(CITATIONS) >= 50


def test_every_document_named_exists():
    """A docs/<name>.md named anywhere, with or without a section, is in docs/."""
    missing = sorted({f"{p.relative_to(ROOT)}: {m}" for p in project_files()
                      for m in re.findall(r"\bdocs/[a-z_]+\.md\b", p.read_text(errors="replace"))
                      if not (ROOT / m).is_file()})
    assert not missing


@pytest.mark.parametrize("where, path, kind, cited", CITATIONS,
                         ids=[f"{w}:{c}" for w, _, _, c in CITATIONS])
def test_cited_section_exists(where, path, kind, cited):
    target = cited_file(path)
    assert target.is_file(), f"{where} cites {path}, which does not exist"
    assert has_section(target.read_text(encoding="utf-8"), kind, cited), (
        f"{where} cites {path} {'section ' + cited if kind == 'number' else repr(cited)}, "
        f"which is not a heading of {target.relative_to(ROOT)}")


# --- the extractor and the heading matcher on planted text ---------------------------------

def test_a_citation_wrapped_over_comment_lines_is_read_whole():
    text = ('x = 1  # see (docs/performance.md, "Regressor\n'
            '       # products with SIMD") and docs/theory.md section 9.4\n'
            ' * docs/flops.md, "Scaling study" and "Stage split"; docs/theory.md 9.6 */\n'
            "the README's \"Gains\" section\n")
    assert citations(text) == [
        (1, "docs/performance.md", "title", "Regressor products with SIMD"),
        (2, "docs/theory.md", "number", "9.4"),
        (3, "docs/flops.md", "title", "Scaling study"),
        (3, "docs/flops.md", "title", "Stage split"),
        (3, "docs/theory.md", "number", "9.6"),
        (4, "README", "title", "Gains"),
    ]


def test_a_bold_bullet_or_a_fenced_comment_is_not_a_heading():
    md = ("# Doc\n\n## 9. Soft contact\n\n### 9.4 Gains\n\n- **Negations** folded\n\n"
          "```yaml\n# Totals per tick\n```\n## Multiply-adds\n## A soft contact: `--plant mujoco`\n")
    assert has_section(md, "title", "Multiply-adds")
    assert has_section(md, "title", "Soft contact") and has_section(md, "number", "9")
    assert has_section(md, "number", "9.4") and not has_section(md, "number", "9.5")
    assert not has_section(md, "title", "Negations")
    assert not has_section(md, "title", "Totals per tick")
    assert not has_section(md, "title", "Multiply")
    assert has_section(md, "title", "A soft contact") and not has_section(md, "title", "A soft")
