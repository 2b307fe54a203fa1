"""Built-in synthetic classification data that needs no files.

- Point clouds: surface samples of primitive trimesh meshes (box, sphere, cylinder, cone,
  torus, capsule), each randomly scaled, rotated about the vertical axis and jittered.
- RGB images: one bright filled shape (disc, square, triangle, cross, ring) of random colour,
  size and position near the centre on a random dark plain background, plus pixel noise.
- Depth images: one object in front of a back wall, told apart by its depth *profile*
  (dome, flat box, pyramid, cone, horizontal cylinder) rather than its outline alone.

Every generator is deterministic in its ``seed`` and returns ``(inputs, labels, class_names)``
in the layouts the encoders accept (uint8 HWC RGB, float metres, float xyz).
"""
from __future__ import annotations

import numpy as np

POINT_CLASSES = ("box", "sphere", "cylinder", "cone", "torus", "capsule")
RGB_CLASSES = ("disc", "square", "triangle", "cross", "ring")
DEPTH_CLASSES = ("dome", "box", "pyramid", "cone", "cylinder")


def _meshes():
    import trimesh

    c = trimesh.creation
    return {
        "box": c.box(extents=(1.2, 1.2, 1.2)),
        "sphere": c.icosphere(subdivisions=3, radius=0.8),
        "cylinder": c.cylinder(radius=0.6, height=1.6, sections=48),
        "cone": c.cone(radius=0.8, height=1.6, sections=48),
        "torus": c.torus(major_radius=0.7, minor_radius=0.25),
        "capsule": c.capsule(height=1.2, radius=0.4),
    }


def synthetic_points(n: int, num_points: int = 1024, seed: int = 0,
                     noise: float = 0.01) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``n`` clouds ``(n, num_points, 3)`` float32 and labels ``(n,)`` int64 over 6 primitives."""
    import trimesh

    rng = np.random.default_rng(seed)
    meshes = _meshes()
    labels = np.arange(n) % len(POINT_CLASSES)
    rng.shuffle(labels)
    out = np.empty((n, num_points, 3), np.float32)
    # one dense surface sample per primitive, drawn from per cloud: far faster than
    # re-sampling the mesh n times, and still a fresh random subset each time
    pools = {k: trimesh.sample.sample_surface(m, 20 * num_points, seed=seed + i)[0]
             for i, (k, m) in enumerate(meshes.items())}
    for i, lab in enumerate(labels):
        pool = pools[POINT_CLASSES[lab]]
        pts = pool[rng.choice(len(pool), num_points, replace=False)]
        scale = rng.uniform(0.8, 1.25, size=3)
        theta = rng.uniform(0, 2 * np.pi)
        rot = np.array([[np.cos(theta), -np.sin(theta), 0], [np.sin(theta), np.cos(theta), 0], [0, 0, 1]])
        pts = (pts * scale) @ rot.T + rng.normal(0, noise, size=pts.shape) + rng.uniform(-0.5, 0.5, 3)
        out[i] = pts
    return out, labels.astype(np.int64), POINT_CLASSES


def _grid(size: int) -> tuple[np.ndarray, np.ndarray]:
    ys, xs = np.mgrid[0:size, 0:size].astype(np.float32)
    return (xs + 0.5) / size, (ys + 0.5) / size


def _shape_mask(kind: str, x: np.ndarray, y: np.ndarray, cx: float, cy: float, r: float,
                angle: float) -> np.ndarray:
    dx, dy = x - cx, y - cy
    ca, sa = np.cos(angle), np.sin(angle)
    u, v = ca * dx + sa * dy, -sa * dx + ca * dy  # shape-local coordinates
    if kind == "disc":
        return dx ** 2 + dy ** 2 <= r ** 2
    if kind == "ring":
        d2 = dx ** 2 + dy ** 2
        return (d2 <= r ** 2) & (d2 >= (0.55 * r) ** 2)
    if kind == "square":
        return (np.abs(u) <= 0.8 * r) & (np.abs(v) <= 0.8 * r)
    if kind == "cross":
        w = 0.3 * r
        return ((np.abs(u) <= r) & (np.abs(v) <= w)) | ((np.abs(v) <= r) & (np.abs(u) <= w))
    if kind == "triangle":  # equilateral, centred on (cx, cy)
        v0 = v + 0.5 * r
        return (v0 >= 0) & (v0 <= 1.5 * r) & (np.abs(u) <= (1.5 * r - v0) / np.sqrt(3))
    raise ValueError(kind)


def synthetic_rgb(n: int, size: int = 32, seed: int = 0) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``n`` images ``(n, size, size, 3)`` uint8 and labels over 5 shapes."""
    rng = np.random.default_rng(seed)
    x, y = _grid(size)
    labels = np.arange(n) % len(RGB_CLASSES)
    rng.shuffle(labels)
    out = np.empty((n, size, size, 3), np.uint8)
    for i, lab in enumerate(labels):
        # random colours, but a bright shape on a dark ground: telling shape from background
        # is then local, and what is left to learn is the shape
        bg = rng.uniform(0, 90, 3)
        fg = rng.uniform(150, 255, 3)
        r = rng.uniform(0.22, 0.35)
        cx, cy = 0.5 + rng.uniform(-0.12, 0.12, 2)  # near the centre: a tiny ViT learns shape, not where
        mask = _shape_mask(RGB_CLASSES[lab], x, y, cx, cy, r, 0.0)
        img = np.where(mask[..., None], fg, bg) + rng.normal(0, 8, (size, size, 3))
        out[i] = np.clip(img, 0, 255).astype(np.uint8)
    return out, labels.astype(np.int64), RGB_CLASSES


def synthetic_depth(n: int, size: int = 32, seed: int = 0,
                    wall: float = 20.0) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``n`` depth maps ``(n, size, size)`` float32 metres and labels over 5 object profiles."""
    rng = np.random.default_rng(seed)
    x, y = _grid(size)
    labels = np.arange(n) % len(DEPTH_CLASSES)
    rng.shuffle(labels)
    out = np.empty((n, size, size), np.float32)
    for i, lab in enumerate(labels):
        kind = DEPTH_CLASSES[lab]
        r = rng.uniform(0.22, 0.35)
        cx, cy = rng.uniform(r, 1 - r, 2)
        front = rng.uniform(4.0, 12.0)  # distance to the object's nearest point
        relief = rng.uniform(3.0, 6.0)  # how deep the object is
        dx, dy = (x - cx) / r, (y - cy) / r
        rad = np.sqrt(dx ** 2 + dy ** 2)
        cheb = np.maximum(np.abs(dx), np.abs(dy))
        if kind == "dome":
            inside, h = rad <= 1, np.sqrt(np.clip(1 - rad ** 2, 0, 1))
        elif kind == "cone":
            inside, h = rad <= 1, 1 - rad
        elif kind == "pyramid":
            inside, h = cheb <= 1, 1 - cheb
        elif kind == "box":
            inside, h = cheb <= 1, np.ones_like(rad)
        else:  # cylinder lying horizontally: curved across, flat along
            inside, h = (np.abs(dx) <= 1.3) & (np.abs(dy) <= 1), np.sqrt(np.clip(1 - dy ** 2, 0, 1))
        depth = np.full((size, size), wall, np.float32) + rng.uniform(-1.0, 1.0)
        obj = front + relief * (1 - h)
        depth = np.where(inside, np.minimum(obj, depth), depth)
        out[i] = depth + rng.normal(0, 0.05, depth.shape)
    return out, labels.astype(np.int64), DEPTH_CLASSES
