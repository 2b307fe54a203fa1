"""The road network of a town: junction nodes joined by two-way roads with centreline polylines.

This is the coarse layer the lane graph and all scenery are derived from. Every road is
two-way; every node keeps degree >= 2, so the lane graph has no dead ends and stays
strongly connected.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenes.spec import TownSpec


@dataclass
class Road:
    """A two-way road from node ``a`` to node ``b``; ``points`` is its centreline (M, 2), a→b."""

    index: int
    a: int
    b: int
    points: np.ndarray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


@dataclass
class RoadNetwork:
    nodes: np.ndarray  # (N, 2) junction centres
    roads: list[Road]

    def incident(self, node: int) -> list[int]:
        return [r.index for r in self.roads if r.a == node or r.b == node]

    def degree(self, node: int) -> int:
        return len(self.incident(node))


def build_network(spec: TownSpec, rng: np.random.Generator) -> RoadNetwork:
    nodes, edges = _grid(spec)
    edges = _remove_roads(nodes, edges, spec.removed_roads, rng)
    polylines = [_grid_road_polyline(nodes[a], nodes[b], spec, i) for i, (a, b) in enumerate(edges)]
    if spec.topology == "loop":
        nodes, edges, polylines = _add_loop(nodes, edges, polylines, spec)
    roads = [Road(i, a, b, np.asarray(p, dtype=np.float64)) for i, ((a, b), p) in enumerate(zip(edges, polylines))]
    return RoadNetwork(nodes=np.asarray(nodes, dtype=np.float64), roads=roads)


def _grid(spec: TownSpec) -> tuple[np.ndarray, list[tuple[int, int]]]:
    nx, ny = spec.blocks
    s = spec.block_size
    # Centre the grid on the origin so towns of different size share a frame convention.
    xs = (np.arange(nx + 1) - nx / 2.0) * s
    ys = (np.arange(ny + 1) - ny / 2.0) * s
    nodes = np.array([[x, y] for y in ys for x in xs], dtype=np.float64)
    idx = lambda i, j: j * (nx + 1) + i  # noqa: E731
    edges = []
    for j in range(ny + 1):
        for i in range(nx):
            edges.append((idx(i, j), idx(i + 1, j)))
    for j in range(ny):
        for i in range(nx + 1):
            edges.append((idx(i, j), idx(i, j + 1)))
    return nodes, edges


def _remove_roads(nodes: np.ndarray, edges: list[tuple[int, int]], count: int,
                  rng: np.random.Generator) -> list[tuple[int, int]]:
    """Drop up to ``count`` roads at random, keeping every node at degree >= 3 before removal
    (so it stays >= 2: a T-junction) and the network connected."""
    edges = list(edges)
    order = rng.permutation(len(edges))
    removed = 0
    for k in order:
        if removed >= count:
            break
        a, b = edges[k]
        if a < 0:
            continue
        deg = np.zeros(len(nodes), dtype=int)
        for (u, v) in edges:
            if u >= 0:
                deg[u] += 1
                deg[v] += 1
        if deg[a] < 3 or deg[b] < 3:
            continue
        trial = [e for i, e in enumerate(edges) if i != k and e[0] >= 0]
        if _connected(len(nodes), trial):
            edges[k] = (-1, -1)
            removed += 1
    return [e for e in edges if e[0] >= 0]


def _connected(n: int, edges: list[tuple[int, int]]) -> bool:
    adj: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:
        adj[a].append(b)
        adj[b].append(a)
    seen = {0}
    stack = [0]
    while stack:
        u = stack.pop()
        for v in adj[u]:
            if v not in seen:
                seen.add(v)
                stack.append(v)
    return len(seen) == n


def _grid_road_polyline(pa: np.ndarray, pb: np.ndarray, spec: TownSpec, index: int) -> np.ndarray:
    """Straight roads are two points (no needless tessellation); curved ones bend sideways by a
    half sine of amplitude ``curve_amplitude``, alternating sides so the town stays balanced."""
    if spec.curve_amplitude <= 0.0:
        return np.stack([pa, pb])
    d = pb - pa
    length = float(np.linalg.norm(d))
    normal = np.array([-d[1], d[0]]) / length
    n = max(8, int(np.ceil(length / 4.0)))
    t = np.linspace(0.0, 1.0, n + 1)
    sign = 1.0 if index % 2 == 0 else -1.0
    offset = sign * spec.curve_amplitude * np.sin(np.pi * t)
    return pa[None] + t[:, None] * d[None] + offset[:, None] * normal[None]


def _add_loop(nodes: np.ndarray, edges: list[tuple[int, int]], polylines: list[np.ndarray],
              spec: TownSpec) -> tuple[np.ndarray, list[tuple[int, int]], list[np.ndarray]]:
    """Ring the grid with a superellipse loop road meeting four spokes from the grid's side middles."""
    nx, ny = spec.blocks
    half_w = nx * spec.block_size / 2.0 + spec.loop_margin
    half_h = ny * spec.block_size / 2.0 + spec.loop_margin
    idx = lambda i, j: j * (nx + 1) + i  # noqa: E731
    side_mid = [idx(nx, ny // 2), idx(nx // 2, ny), idx(0, ny // 2), idx(nx // 2, 0)]  # E, N, W, S
    ring_angles = [0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi]
    expo = 4.0  # superellipse exponent: a rounded rectangle with long smooth curves

    def ring_point(theta: np.ndarray) -> np.ndarray:
        c, s = np.cos(theta), np.sin(theta)
        return np.stack([half_w * np.sign(c) * np.abs(c) ** (2 / expo),
                         half_h * np.sign(s) * np.abs(s) ** (2 / expo)], axis=-1)

    nodes = list(map(np.asarray, nodes))
    ring_nodes = []
    for th in ring_angles:
        ring_nodes.append(len(nodes))
        nodes.append(ring_point(np.array(th)))
    edges = list(edges)
    polylines = list(polylines)
    for k in range(4):
        # spoke: grid side middle -> ring node, straight
        edges.append((side_mid[k], ring_nodes[k]))
        polylines.append(np.stack([nodes[side_mid[k]], nodes[ring_nodes[k]]]))
    for k in range(4):
        th = np.linspace(ring_angles[k], ring_angles[k] + 0.5 * np.pi, 33)
        edges.append((ring_nodes[k], ring_nodes[(k + 1) % 4]))
        polylines.append(ring_point(th))
    return np.stack(nodes), edges, polylines
