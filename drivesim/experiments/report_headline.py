"""A report's headline: the grid's main metric per variant where it was trained and where it was
not, and every variant against the first there, in the words :mod:`experiments.stats` allows.
The README's results summary quotes these lines verbatim (a test holds them to the report)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from drivesim.experiments.config import GridConfig
from drivesim.experiments.stats import compare, summarise

#: the metric a task's headline reports: Follow's success where the runs have it, else the route
HEADLINE_METRICS = ("followed_safely", "route_completion")


def headline_metric(df: pd.DataFrame) -> str | None:
    return next((m for m in HEADLINE_METRICS if m in df and df[m].notna().any()), None)


def _groups(df: pd.DataFrame, grid: GridConfig) -> dict[str, pd.Series]:
    """Masks of the rows: the training cells, then the cells of towns no run trained on."""
    train = {(t, str(s)) for t, s in grid.evaluation.train_cells}  # a suite's cells are route ids
    cell = pd.Series([(t, str(s)) in train for t, s in zip(df["town"], df["start"])], index=df.index)
    trained_towns = {t for t, _ in train}
    groups = {}
    if cell.any():
        groups["training cells"] = cell
    unseen = ~df["town"].isin(trained_towns)
    if trained_towns and unseen.any():
        groups["unseen towns"] = unseen
    if not groups:
        groups["all cells"] = pd.Series(True, index=df.index)
    return groups


def _matrix(part: pd.DataFrame, metric: str, seeds: list[int] | None = None):
    table = part.pivot_table(index="seed", columns=["town", "start"], values=metric, aggfunc="mean")
    if seeds is not None:
        table = table.loc[seeds]
    return table.dropna(axis=0, how="any")


def headline_lines(df: pd.DataFrame, grid: GridConfig) -> list[str]:
    """The ``## Headline`` section (empty without finished runs)."""
    metric = headline_metric(df) if not df.empty else None
    if metric is None:
        return []
    groups = _groups(df, grid)
    variants = list(dict.fromkeys(df["variant"]))
    lines = ["## Headline", "", f"`{metric}`, each run's cells averaged (mean over training seeds; an interval "
             "only from 5 seeds):", "", "| variant | " + " | ".join(groups) + " |",
             "|---|" + "---|" * len(groups)]
    for v in variants:
        cells = []
        for mask in groups.values():
            m = _matrix(df[mask & (df["variant"] == v)], metric)
            cells.append(summarise(m.to_numpy(float)).text() if len(m) else "–")
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    lines.append("")
    base = variants[0]
    for v in variants[1:]:
        for where, mask in groups.items():
            a, b = _matrix(df[mask & (df["variant"] == v)], metric), _matrix(df[mask & (df["variant"] == base)], metric)
            seeds = sorted(set(a.index) & set(b.index))
            if len(seeds) < 2:  # a reference row of one seed is not paired with anything
                continue
            part = df[mask & df["variant"].isin([v, base]) & df["seed"].isin(seeds)]
            c = compare(a.loc[seeds].to_numpy(float), b.loc[seeds].to_numpy(float),
                        int(part["episodes"].min()) if "episodes" in part else 1)
            lines.append(f"- {v} − {base}, {where}: {c.difference:+.3f}, {c.seeds_words()}; "
                         f"{c.interval_text() if c.stratified else 'no interval'}; {c.verdict()}.")
    return [*lines, ""] if lines[-1] else lines


def missing_endings(df: pd.DataFrame) -> list[str]:
    """The runs (``variant/seed<k>``) whose evaluation recorded no endings."""
    columns = [c for c in df.columns if c.startswith("ended_")]
    if df.empty:
        return []
    lacking = df[df[columns].isna().any(axis=1)] if columns else df
    return [f"{v}/seed{s}" for v, s in dict.fromkeys(zip(lacking["variant"], lacking["seed"]))]


def quote_in_readme(readme: Path, name: str, report: Path) -> bool:
    """Replace the README's ``<!-- headline: NAME -->`` block with the report's headline (its lines
    after the title); whether the README has such a block."""
    text = readme.read_text()
    start, end = f"<!-- headline: {name} -->\n", "<!-- /headline -->"
    if start not in text:
        return False
    body = report.read_text().split("## Headline\n", 1)
    quoted = body[1].split("\n## ", 1)[0].strip("\n") + "\n" if len(body) == 2 else ""
    head, rest = text.split(start, 1)
    readme.write_text(head + start + quoted + end + rest.split(end, 1)[1])
    return True
