"""Lean triangle meshes (pure numpy) and the few primitives a town is made of.

Meshes are accumulated per material with `MeshBuilder` and merged into one `Mesh` each,
because on the CPU renderer the cost is ~ triangles × cameras plus a per-draw overhead:
few meshes, few triangles. Faces are counter-clockwise seen from outside. Vertices are
not shared between faces of different orientation, so per-vertex normals give flat shading.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Mesh:
    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) int32

    @property
    def triangles(self) -> int:
        return int(len(self.faces))

    def normals(self) -> np.ndarray:
        """Area-weighted per-vertex normals."""
        v = self.vertices.astype(np.float64)
        f = self.faces
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        n = np.zeros_like(v)
        for k in range(3):
            np.add.at(n, f[:, k], fn)
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        return (n / np.where(norm > 0, norm, 1.0)).astype(np.float32)

    def to_obj(self) -> str:
        """Wavefront OBJ text with vertex normals (what SAPIEN's loader reads)."""
        n = self.normals()
        lines = ["# drivesim town mesh"]
        lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in self.vertices]
        lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in n]
        lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in self.faces + 1]
        return "\n".join(lines) + "\n"


class MeshBuilder:
    """Collects triangles for one material."""

    def __init__(self) -> None:
        self._v: list[np.ndarray] = []
        self._f: list[np.ndarray] = []
        self._n = 0

    def add(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        vertices = np.asarray(vertices, dtype=np.float64)
        self._v.append(vertices)
        self._f.append(np.asarray(faces, dtype=np.int64) + self._n)
        self._n += len(vertices)

    def strip(self, left: np.ndarray, right: np.ndarray, z: float | np.ndarray) -> None:
        """A horizontal ribbon between two polylines of equal length (left/right of travel)."""
        m = len(left)
        zz = np.broadcast_to(np.asarray(z, dtype=np.float64), (m,))
        v = np.concatenate([np.column_stack([left, zz]), np.column_stack([right, zz])])
        i = np.arange(m - 1)
        # left[i], right[i], right[i+1] and left[i], right[i+1], left[i+1]: CCW seen from above
        faces = np.concatenate([np.stack([i, m + i, m + i + 1], 1), np.stack([i, m + i + 1, i + 1], 1)])
        self.add(v, faces)

    def wall(self, line: np.ndarray, z0: float, z1: float) -> None:
        """A vertical ribbon along a polyline, facing its right side."""
        m = len(line)
        v = np.concatenate([np.column_stack([line, np.full(m, z0)]), np.column_stack([line, np.full(m, z1)])])
        i = np.arange(m - 1)
        faces = np.concatenate([np.stack([i, i + 1, m + i + 1], 1), np.stack([i, m + i + 1, m + i], 1)])
        self.add(v, faces)

    def polygon(self, pts: np.ndarray, z: float) -> None:
        """A horizontal star-shaped polygon (fan from its centroid), given counter-clockwise."""
        c = pts.mean(axis=0)
        m = len(pts)
        v = np.column_stack([np.vstack([c[None], pts]), np.full(m + 1, z)])
        i = np.arange(m)
        faces = np.stack([np.zeros(m, dtype=int), 1 + i, 1 + (i + 1) % m], 1)
        self.add(v, faces)

    def box(self, center: np.ndarray, yaw: float, half: np.ndarray, bottom: bool = False) -> None:
        """An oriented box; ``center`` is its centre in 3-D. No bottom face unless asked (never seen)."""
        hx, hy, hz = half
        c, s = np.cos(yaw), np.sin(yaw)
        corners = np.array([[sx * hx, sy * hy, sz * hz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        p = corners @ rot.T + np.asarray(center)
        # corner index = x + 2y + 4z (bits: +x, +y, +z)
        quads = [(4, 5, 7, 6), (1, 3, 7, 5), (0, 4, 6, 2), (2, 6, 7, 3), (0, 1, 5, 4)]
        if bottom:
            quads.append((0, 2, 3, 1))
        self._quads(p, quads)

    def prism(self, center_xy: np.ndarray, radius: float, z0: float, z1: float, sides: int = 6) -> None:
        """A vertical n-gon prism (tree trunks), side faces and top."""
        a = np.arange(sides) * 2 * np.pi / sides
        ring = center_xy + radius * np.stack([np.cos(a), np.sin(a)], 1)
        p = np.concatenate([np.column_stack([ring, np.full(sides, z0)]), np.column_stack([ring, np.full(sides, z1)])])
        quads = [(k, (k + 1) % sides, sides + (k + 1) % sides, sides + k) for k in range(sides)]
        self._quads(p, quads)
        self.polygon(ring, z1)

    def octahedron(self, center: np.ndarray, radius_xy: float, radius_z: float) -> None:
        """A low-poly blob (tree crowns): 8 triangles."""
        c = np.asarray(center, dtype=np.float64)
        d = [np.array([radius_xy, 0, 0]), np.array([0, radius_xy, 0]), np.array([-radius_xy, 0, 0]), np.array([0, -radius_xy, 0])]
        top, bot = c + [0, 0, radius_z], c - [0, 0, radius_z]
        for k in range(4):
            a, b = c + d[k], c + d[(k + 1) % 4]
            self.add(np.stack([a, b, top]), np.array([[0, 1, 2]]))
            self.add(np.stack([b, a, bot]), np.array([[0, 1, 2]]))

    def _quads(self, p: np.ndarray, quads: list[tuple[int, int, int, int]]) -> None:
        for q in quads:
            self.add(p[list(q)], np.array([[0, 1, 2], [0, 2, 3]]))

    def build(self) -> Mesh:
        if not self._v:
            return Mesh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32))
        return Mesh(np.concatenate(self._v).astype(np.float32), np.concatenate(self._f).astype(np.int32))
