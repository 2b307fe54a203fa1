"""Top-down map of a town (matplotlib): scenery meshes from above, lanes, junctions, starts, routes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from scenes.town import Town

ROUTE_COLOURS = ("#e6194b", "#3cb44b", "#4363d8", "#f58231")


def draw_map(town: Town, path: str | Path, dpi: int = 110, show_lanes: bool = True,
             marks: dict[str, tuple[np.ndarray, str, str]] | None = None) -> Path:
    """The town from above: scenery, lanes, junctions, the starts and their routes, plus
    ``marks``: legend label -> (points (N, 2), colour, matplotlib marker)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    lo, hi = town.bounds[0] - 60, town.bounds[1] + 60
    size = hi - lo
    fig, ax = plt.subplots(figsize=(10, 10 * size[1] / size[0] + 0.6))
    # Scenery from above, lowest first (mean face height), so buildings cover the ground.
    layers = []
    for name, mesh in town.meshes.items():
        tri = mesh.vertices[mesh.faces]
        top = tri[..., 2].mean(1)
        layers.append((float(np.median(top)), name, tri))
    for _, name, tri in sorted(layers, key=lambda t: t[0]):
        colour = town.materials[name][:3]
        ax.add_collection(PolyCollection(tri[..., :2], facecolors=[colour], edgecolors="none", zorder=1))
    junction_nodes = [n for n in range(len(town.network.nodes)) if town.network.degree(n) >= 3]
    if show_lanes:
        road = [l.points for l in town.lanes.lanes if not l.is_junction]
        conn = [l.points for l in town.lanes.lanes if l.is_junction]
        ax.add_collection(LineCollection(road, colors="#7fd3ff", linewidths=0.6, zorder=2))
        ax.add_collection(LineCollection(conn, colors="#ffd27f", linewidths=0.4, linestyles="dashed", zorder=2))
        for l in town.lanes.lanes:
            if l.is_junction or len(l.points) < 3:
                continue
            m = len(l.points) // 2
            p, q = l.points[m], l.points[m + 1]
            ax.annotate("", xy=q, xytext=p, arrowprops=dict(arrowstyle="->", color="#7fd3ff", lw=0.8), zorder=3)
    nodes = town.network.nodes[junction_nodes]
    ax.scatter(nodes[:, 0], nodes[:, 1], s=30, facecolors="none", edgecolors="white", linewidths=0.8, zorder=3,
               label="junction")
    for k, start in enumerate(town.starts):
        c = ROUTE_COLOURS[k % len(ROUTE_COLOURS)]
        pts = start.route.points
        ax.plot(pts[:, 0], pts[:, 1], color=c, lw=2.2, alpha=0.85, zorder=4,
                label=f"{start.name}: route {start.route.length:.0f} m")
        ax.plot(pts[-1, 0], pts[-1, 1], marker="X", color=c, ms=9, mec="black", zorder=5)
        x, y = start.position
        ax.plot(x, y, marker="o", color=c, ms=9, mec="black", zorder=5)
        ax.annotate(start.name, (x, y), xytext=(6, 6), textcoords="offset points", color="white", fontsize=9,
                    weight="bold", zorder=6)
    for label, (pts, colour, marker) in (marks or {}).items():
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=36, c=colour, marker=marker, edgecolors="black", linewidths=0.5,
                       zorder=5, label=label)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    tris = sum(town.triangle_counts().values())
    ax.set_title(f"{town.name} (seed {town.spec.seed}): {len(town.lanes)} lanes, {len(junction_nodes)} junctions, "
                 f"{tris} triangles")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path
