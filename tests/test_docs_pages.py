"""The documentation as a reader meets it: results pages of a readable length, and every
relative link in the README and ``docs/`` pointing at a file and heading that exist.

Anchors follow GitHub's heading slugs: lower case, markup and punctuation dropped (letters,
digits, ``-`` and ``_`` kept), spaces to ``-``, a repeated heading numbered ``-1``, ``-2``, ...
"""
from __future__ import annotations

import re
import unicodedata
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: lines; a results page longer than this moves its dumps to docs/results/appendix/
MAX_RESULTS_PAGE_LINES = 400
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    text = re.sub(r"<[^>]+>", "", heading).strip().lower()
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text).replace("`", "").replace("*", "")
    kept = "".join(c for c in text if c in "- _" or unicodedata.category(c)[0] in "LNM")
    return kept.replace(" ", "-")


def _outside_fences(path: Path):
    fence = False
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("```"):
            fence = not fence
        elif not fence:
            yield number, line


def _anchors(path: Path) -> set[str]:
    seen: Counter = Counter()
    out: set[str] = set()
    for _, line in _outside_fences(path):
        out.update(re.findall(r'<a (?:id|name)="([^"]+)"', line))
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            s = _slug(m.group(1))
            out.add(s if seen[s] == 0 else f"{s}-{seen[s]}")
            seen[s] += 1
    return out


def _pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]


def test_slugs_follow_githubs_rule():
    assert _slug("The lift rig") == "the-lift-rig"
    assert _slug("Grip budget on the lift rig (`lift-test`)") == "grip-budget-on-the-lift-rig-lift-test"
    assert _slug("Sensitivity runs: N = 100, duck and bottle") == "sensitivity-runs-n--100-duck-and-bottle"


@pytest.mark.parametrize("page", sorted((ROOT / "docs" / "results").rglob("*.md")), ids=lambda p: p.name)
def test_results_pages_are_readable_length(page):
    n = len(page.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_RESULTS_PAGE_LINES, f"{page.relative_to(ROOT)} has {n} lines: move dumps to docs/results/appendix/"


def test_every_relative_link_resolves():
    broken = []
    for page in _pages():
        for number, line in _outside_fences(page):
            for target in LINK.findall(line):
                if re.match(r"^[a-z]+:", target):
                    continue
                name, _, anchor = target.partition("#")
                dest = (page.parent / name).resolve() if name else page
                where = f"{page.relative_to(ROOT)}:{number}: {target}"
                if not dest.exists():
                    broken.append(f"{where} (no such file)")
                elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                    broken.append(f"{where} (no such heading)")
    assert not broken, "\n".join(broken)
