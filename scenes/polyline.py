"""2-D polyline helpers (pure numpy): arc length, trimming, resampling, offsetting, curves."""
from __future__ import annotations

import numpy as np


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each vertex, starting at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def interpolate(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` (clamped to the polyline)."""
    cum = arc_length(points)
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, cum[-1])
    x = np.interp(s, cum, points[:, 0])
    y = np.interp(s, cum, points[:, 1])
    return np.stack([x, y], axis=-1)


def trim(points: np.ndarray, s0: float, s1: float) -> np.ndarray:
    """The part of the polyline between arc lengths s0 < s1, keeping interior vertices."""
    cum = arc_length(points)
    inner = (cum > s0) & (cum < s1)
    return np.concatenate([interpolate(points, [s0]), points[inner], interpolate(points, [s1])])


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Evenly spaced points (spacing at most ``spacing``), keeping both end points exactly."""
    total = arc_length(points)[-1]
    n = max(1, int(np.ceil(total / spacing)))
    out = interpolate(points, np.linspace(0.0, total, n + 1))
    out[0], out[-1] = points[0], points[-1]
    return out


def vertex_normals(points: np.ndarray) -> np.ndarray:
    """Unit left normals at each vertex (average of adjacent segment normals, miter-scaled so
    an offset polyline keeps a constant distance from the original)."""
    d = np.diff(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    seg_n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    n = np.empty_like(points)
    n[0], n[-1] = seg_n[0], seg_n[-1]
    if len(points) > 2:
        avg = seg_n[:-1] + seg_n[1:]
        avg /= np.linalg.norm(avg, axis=1, keepdims=True)
        cos_half = np.sum(avg * seg_n[1:], axis=1, keepdims=True)
        n[1:-1] = avg / np.clip(cos_half, 0.5, None)
    return n


def offset(points: np.ndarray, distance: float) -> np.ndarray:
    """The polyline shifted ``distance`` to its left (negative: right)."""
    return points + distance * vertex_normals(points)


def headings(points: np.ndarray) -> np.ndarray:
    """Heading (rad) of each segment."""
    d = np.diff(points, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def bezier_connector(p0: np.ndarray, h0: float, p1: np.ndarray, h1: float, spacing: float = 1.0) -> np.ndarray:
    """A cubic Bézier from p0 (heading h0) to p1 (heading h1); handles of 0.4 × chord approximate a
    circular arc for a right-angle turn. End points are exact so joined lanes have no gap."""
    u0 = np.array([np.cos(h0), np.sin(h0)])
    u1 = np.array([np.cos(h1), np.sin(h1)])
    chord = float(np.linalg.norm(p1 - p0))
    d = 0.4 * chord
    c0, c1 = p0 + d * u0, p1 - d * u1
    n = max(4, int(np.ceil(chord * 1.3 / spacing)))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    pts = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * c0 + 3 * (1 - t) * t ** 2 * c1 + t ** 3 * p1
    pts[0], pts[-1] = p0, p1
    return pts


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)
