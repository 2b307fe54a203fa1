"""The README's results summary quotes each grid report's headline line for line, so the two
cannot drift: a block ``<!-- headline: NAME -->`` ... ``<!-- /headline -->`` must hold exactly the
headline of ``docs/results/NAME.md`` (its table and its comparison lines)."""
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"<!-- headline: ([\w.-]+) -->\n(.*?)<!-- /headline -->", re.S)


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def report_headline(name: str) -> list[str]:
    """The headline section of a report, without its title (empty when there is none)."""
    path = REPO / "docs" / "results" / f"{name}.md"
    if not path.is_file():
        return []
    text = path.read_text()
    if "## Headline\n" not in text:
        return []
    body = text.split("## Headline\n", 1)[1].split("\n## ", 1)[0]
    return _lines(body)


def test_every_quoted_headline_is_its_reports_line_for_line():
    blocks = BLOCK.findall((REPO / "README.md").read_text())
    assert blocks, "the README quotes no grid headline"
    for name, quoted in blocks:
        assert (REPO / "drivesim" / "experiments" / "grids" / f"{name}.yaml").is_file(), f"no grid named {name}"
        assert _lines(quoted) == report_headline(name), f"README's {name} headline differs from its report"


def test_the_report_command_quotes_its_headline_into_the_readme(tmp_path):
    from drivesim.experiments.report_headline import quote_in_readme

    readme, report = tmp_path / "README.md", tmp_path / "g.md"
    readme.write_text("intro\n<!-- headline: g -->\nold line\n<!-- /headline -->\nafter\n")
    report.write_text("# g\n\n## Headline\n\n| a | b |\n|---|---|\n\n- x − y: +0.1.\n\n## Provenance\n\nz\n")
    assert quote_in_readme(readme, "g", report) and not quote_in_readme(readme, "other", report)
    assert readme.read_text() == "intro\n<!-- headline: g -->\n| a | b |\n|---|---|\n\n- x − y: +0.1.\n" \
                                 "<!-- /headline -->\nafter\n"
