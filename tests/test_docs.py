"""The documentation site builds with ``mkdocs build --strict`` (a broken link, a missing page, a
docstring mkdocstrings cannot read or a program whose ``--help`` fails all fail it), and the
results index names every current results page."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "docs" / "results"


def _links(page: Path) -> set[Path]:
    """The local pages and files a Markdown page links to, resolved against its folder."""
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text())
    return {(page.parent / t).resolve() for t in targets if "://" not in t}


def test_the_results_index_links_every_current_results_page():
    index = RESULTS / "index.md"
    current = {p.resolve() for p in RESULTS.glob("*.md") if p != index}
    assert current, "no results pages"
    missing = sorted(p.name for p in current - _links(index))
    assert not missing, f"docs/results/index.md does not link {missing}"
    assert (RESULTS / "archive" / "index.md").resolve() in _links(index), "the index does not link the archive"


def test_every_archived_page_is_listed_in_the_archive_index():
    archive = RESULTS / "archive"
    listed = _links(archive / "index.md")
    pages = {p.resolve() for p in archive.glob("*.md") if p.name != "index.md"}
    assert not sorted(p.name for p in pages - listed), "archive/index.md misses some archived pages"


def test_the_site_builds_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="mkdocs is not installed: pip install '.[docs]'")
    pytest.importorskip("material", reason="mkdocs-material is not installed: pip install '.[docs]'")
    pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed: pip install '.[docs]'")
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)], cwd=REPO,
                          env=dict(os.environ, NO_MKDOCS_2_WARNING="1"), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stderr[-6000:]}"
    for page in ("index.html", "results/index.html", "cli.html", "api/envs.html"):
        assert (site / page).is_file(), f"the site has no {page}"
    cli = (site / "cli.html").read_text()
    for command in ("drivesim-render dataset", "drivesim-bench soak", "drivesim-eval select", "drivesim-experiment"):
        assert command in cli, f"the CLI reference lacks {command}"
    assert "<!-- cli-reference -->" not in cli, "the CLI reference marker was not replaced"


#: words that tie a page to the history of its own making, which mean nothing to a reader
HISTORY = re.compile(r"\b(sessions?|work (item|period)s?|issue [0-9]+|stop [0-9]+\b(?!\.))", re.I)


def test_the_readme_fits_a_screen_and_no_page_tells_its_own_history():
    readme = (REPO / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    assert not re.search(r"\b[0-9a-f]{7,40}\b", readme), "the README names a commit"
    pages = [REPO / "README.md", *(p for p in (REPO / "docs").rglob("*.md") if "archive" not in p.parts)]
    found = [f"{p.relative_to(REPO)}:{i}" for p in pages for i, line in enumerate(p.read_text().splitlines(), 1)
             if HISTORY.search(line)]
    assert not found, f"lines that name a work period, item or session: {found[:10]}"
