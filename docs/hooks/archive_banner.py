"""mkdocs hook: every page under ``results/archive/`` says it is superseded.

The narrative pages there carry their own banner (why each was superseded); the raw tables and
evaluation outputs beside them get this one, so no archived figure reads as a current result.
"""
from __future__ import annotations

ARCHIVE = "results/archive/"
BANNER = ("> **Superseded (archive).** Kept as it came out, behind the archived pages; the current "
          "results are in the [results index]({up}index.md).\n\n")


def on_page_markdown(markdown: str, page, config, files) -> str:  # noqa: ANN001 (mkdocs' hook signature)
    uri = page.file.src_uri
    if not uri.startswith(ARCHIVE) or "**Superseded" in markdown[:2000] or uri == ARCHIVE + "index.md":
        return markdown
    up = "../" * uri.count("/")  # back to docs/, then into results/
    return BANNER.format(up=up + "results/") + markdown
