"""The docs a newcomer navigates: the index lists every page, and every cited docs path exists.

``docs/README.md`` is the index of the documentation; study reports live in ``docs/studies/`` and
JSON results in ``docs/results/``.  These checks keep the links honest when a page moves: every
``docs/...`` path named in the README, the docs, the package's docstrings and messages, the
examples, the benchmarks and the tests must exist, and every relative Markdown link of a page must
resolve from that page's folder.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

#: a repository-relative docs path as the texts write it (backticks, prose, code strings)
_CITED = re.compile(r"(?<![\w/.])docs/[\w./-]*[\w/]")
#: a relative Markdown link or image: ``](target)`` with no scheme
_LINK = re.compile(r"\]\((?!https?:|#|mailto:)([^)\s#]+)")
#: the files that cite docs paths (docs/results holds raw records, whose commands are history)
_SOURCES = ("README.md", "docs/**/*.md", "docs/*.py", "lagrange_gen/**/*.py", "examples/**/*.py",
            "benchmarks/**/*.py", "tests/**/*.py", "tools/*.py", "templates/*.j2")


def _sources() -> list[Path]:
    out: set[Path] = set()
    for pattern in _SOURCES:
        out.update(p for p in ROOT.glob(pattern) if "results" not in p.relative_to(ROOT).parts[:2])
    return sorted(out)


def test_every_cited_docs_path_exists():
    missing = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        for m in _CITED.finditer(text):
            after = text[m.end():m.end() + 1]
            if after in "*<{":  # a pattern (docs/figures/dmu_*.png, freight_<study>.png), not a file
                continue
            cited = m.group(0).rstrip("./")
            if not (ROOT / cited).exists():
                line = text.count("\n", 0, m.start()) + 1
                missing.append(f"{path.relative_to(ROOT)}:{line}: {cited}")
    assert not missing, "docs paths that do not exist:\n" + "\n".join(missing)


def test_relative_markdown_links_resolve():
    missing = []
    for page in [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]:
        if "results" in page.relative_to(DOCS if page != ROOT / "README.md" else ROOT).parts[:1]:
            continue
        text = page.read_text(encoding="utf-8")
        for m in _LINK.finditer(text):
            if not (page.parent / m.group(1)).exists():
                missing.append(f"{page.relative_to(ROOT)}: {m.group(1)}")
    assert not missing, "relative links that do not resolve:\n" + "\n".join(missing)


def test_the_index_has_a_row_for_every_page():
    """Each page of docs/ (pointers and studies included) has its own row: ``| [page](page) | ... |``."""
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| \[[^\]]+\]\(([^)]+)\) \|", index, flags=re.M))
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if p.name != "README.md"
             and p.relative_to(DOCS).parts[0] != "results"}
    unlisted = sorted(pages - rows)
    assert not unlisted, f"docs/README.md has no row for: {', '.join(unlisted)}"


def test_json_results_live_under_docs_results():
    stray = [str(p.relative_to(ROOT)) for folder in (DOCS, DOCS / "figures", DOCS / "studies", ROOT / "benchmarks")
             for p in folder.glob("*.json")]
    assert not stray, f"JSON results belong in docs/results/: {', '.join(stray)}"
