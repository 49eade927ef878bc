"""What the code sends a reader to exists: every ``docs/....md`` a module of rig/, control/ or models/ names
(in a message, a --help text or a docstring) is a page of the documentation, a section named with it
(``"On a busy machine" in docs/guide/running.md``) is a heading of that page, and no text sends a user to
the README's sections (the README is a short front page; the guide under docs/ has the rest). Three texts
once named README sections that did not exist: a late host's stop, ``--tests`` and ``rig sweep``'s spec."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(p for folder in ("rig", "control", "models") for p in (ROOT / folder).rglob("*.py"))
PAGE = re.compile(r"docs/[A-Za-z0-9_./-]+\.md")
SECTION = re.compile(r'\\?"([^"\\]+)\\?" in (docs/[A-Za-z0-9_./-]+\.md)')
README_SECTION = re.compile(r"README's [\w -]+ (?:section|notes)|see (?:the )?README\b")


def _headings(page: Path) -> set[str]:
    return {line.lstrip("#").strip() for line in page.read_text().splitlines() if line.startswith("#")}


def test_every_page_the_code_names_exists():
    missing = sorted({f"{src.relative_to(ROOT)}: {ref}" for src in SOURCES for ref in PAGE.findall(src.read_text())
                      if not (ROOT / ref).is_file()})
    assert SOURCES and not missing, missing


def test_every_section_the_code_names_is_a_heading_of_its_page():
    found = [(src, name, ref) for src in SOURCES for name, ref in SECTION.findall(src.read_text())]
    assert found, "no section reference found: the pattern no longer matches how the code names one"
    missing = [f"{src.relative_to(ROOT)}: {name!r} in {ref}" for src, name, ref in found
               if not (ROOT / ref).is_file() or name not in _headings(ROOT / ref)]
    assert not missing, missing


def test_no_text_sends_a_user_to_a_readme_section():
    hits = [f"{src.relative_to(ROOT)}: {m}" for src in SOURCES for m in README_SECTION.findall(src.read_text())]
    assert not hits, hits
