"""The docs stand alone: every citation of docs/semantics.md names a section that is there.

Code, tests and pages cite the numbered sections as `docs/semantics.md §N` (or link them as
`semantics.md#<N-title>`); a citation of the upper-case file name of the old specification, which
is not in the repository, is an error.
"""

from __future__ import annotations

import re
from pathlib import Path

from tests.helpers import ROOT

SEMANTICS = ROOT / "docs" / "semantics.md"
HEADING = re.compile(r"^#{2,3} (\d+(?:\.\d+)?)\.? (.+)$", re.M)
CITATION = re.compile(r"semantics\.md[^\n§#]{0,3}§(\d+(?:\.\d+)?)(?:[-–]§?(\d+(?:\.\d+)?))?")
LINK = re.compile(r"semantics\.md#([\w-]+)")
OUTSIDE = "SEMANTICS" + ".md"  # spelt in two pieces so that this file does not cite it


def sections() -> dict[str, str]:
    """Section number -> its GitHub anchor."""
    out = {}
    for number, title in HEADING.findall(SEMANTICS.read_text(encoding="utf-8")):
        slug = re.sub(r"[^\w\- ]", "", f"{number} {title}".lower()).replace(" ", "-")
        out[number] = slug
    return out


def sources() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for folder in ("pnpy", "tests", "benchmarks"):
        files.extend(sorted((ROOT / folder).rglob("*.py")))
    return files


def test_the_sections_are_numbered() -> None:
    assert list(sections()) == ["1", "2", "2.1", "3", "4", "5", "6", "7", "8"]


def test_every_citation_names_a_section_that_is_there() -> None:
    known, anchors = sections(), set(sections().values())
    wrong = []
    for path in sources():
        text = path.read_text(encoding="utf-8")
        where = path.relative_to(ROOT)
        if OUTSIDE in text:
            wrong.append(f"{where}: cites {OUTSIDE}, which is not in the repository")
        for first, last in CITATION.findall(text):
            for number in filter(None, (first, last)):
                if number not in known:
                    wrong.append(f"{where}: cites docs/semantics.md §{number}, which has no such section")
        for anchor in LINK.findall(text):
            if anchor not in anchors:
                wrong.append(f"{where}: links semantics.md#{anchor}, which is no section's anchor")
    assert not wrong, "\n".join(wrong)
