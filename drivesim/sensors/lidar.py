"""Spinning LiDAR emulated from a ring of depth cameras (pure torch, no SAPIEN import).

The ring: ``K`` pinhole cameras at the LiDAR origin, camera ``k`` yawed by ``k·360°/K``,
each with an off-centre principal point so its frustum covers exactly the elevations the
beams need in its sector (plus a 2-pixel margin). Every beam (channel elevation × azimuth
step) is assigned once, at construction, to one camera and a sub-pixel image location.

Reading a beam's range (per step, batched, gathers only — no loop over beams):

* **Bilinear on inverse depth** over the 4 neighbouring pixel centres. For a planar
  surface 1/z is affine in image coordinates, so this is exact on walls and roads at any
  angle (a nearest-pixel read would tilt ground returns by up to half a pixel, ~0.5°).
  The range along the beam is then ``z / cos(angle to the optical axis)``.
* **Nearest pixel** where the cell is not certainly planar: one of its 4 pixels is empty,
  or a second difference of 1/z along a row or column of the surrounding 4×4 pixels is
  not ≈ 0 (occlusion edges, creases). The point is then that pixel's own surface point,
  so silhouettes never produce "flying" points between foreground and background. (A 2×2
  test cannot tell a step edge from a steep plane; the 4×4 stencil can.)

The ring cameras render inverse depth directly (the ``ring`` shader pack). Per step: one
per-pixel pass (planarity of every 2x2 cell), then a few gathers per beam.

Then: range limit, Gaussian range noise, random drop-off, and a fixed count of ``N``
points (random subsample of the returns; repeat them when fewer; zeros when none).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from drivesim.roads.geometry import wrap_angle
from drivesim.sensors.config import LidarConfig
from drivesim.sensors.ring import RingCameraGeometry, channel_elevations_deg, ring_geometry

__all__ = ["LidarDraws", "LidarOutput", "LidarSampler", "RingCameraGeometry", "channel_elevations_deg",
           "planar_cells", "random_order", "resample_fixed", "resample_indices", "ring_geometry"]

# Relative tolerance of the planarity test (second differences of inverse depth).
_PLANAR_RTOL = 2e-3


@dataclass
class LidarDraws:
    """The random numbers of one LiDAR sample (B rows, M beams). They do not depend on the
    pictures, so the env draws them while the frame renders (:meth:`LidarSampler.draw`)."""

    order: torch.Tensor  # (B, M) a random permutation of the beams per row (subsampling)
    keep: torch.Tensor | None  # (B, M) bool: beams surviving the random drop-off (None: no drop-off)
    noise: torch.Tensor | None  # (B, M) range noise in metres (None: exact ranges)


@dataclass
class LidarOutput:
    """Batched LiDAR result: ``points`` (B, N, 3) ego frame; ``num_returns`` (B,) how many
    beams returned before resampling to N."""

    points: torch.Tensor
    num_returns: torch.Tensor
    beams: torch.Tensor  # (B, N) the beam each point came from (an index into the M beams)


class LidarSampler:
    """Precomputed beam→pixel map of a LiDAR ring; call it on the ring's inverse-depth images.

    ``inv_depth``: (B, K, H, W) float32, 1 / depth (metres along the optical axis) per pixel,
    0 where no surface was hit; camera ``k`` yawed by ``geometry.yaws[k]`` about the ego z
    axis at ``cfg.mount_xyz`` (what the ``ring`` shader pack renders).
    """

    def __init__(self, cfg: LidarConfig, device: torch.device | str = "cpu"):
        self.cfg = cfg
        self.device = torch.device(device)
        self.geometry = g = ring_geometry(cfg)
        k, h, w = cfg.ring_cameras, g.height, g.width

        elev = torch.deg2rad(channel_elevations_deg(cfg))  # (C,)
        az = torch.arange(cfg.azimuth_steps, dtype=torch.float64) * (2 * math.pi / cfg.azimuth_steps)
        e, a = torch.meshgrid(elev, az, indexing="ij")  # channel-major beam order
        e, a = e.reshape(-1), a.reshape(-1)
        self.beam_elevation = e.float().to(self.device)
        self.beam_azimuth = a.float().to(self.device)
        dirs = torch.stack([torch.cos(e) * torch.cos(a), torch.cos(e) * torch.sin(a), torch.sin(e)], -1)

        sector = 2 * math.pi / k
        cam = torch.round(a / sector).long() % k
        local_az = wrap_angle(a - cam * sector)
        fwd = torch.cos(e) * torch.cos(local_az)
        left = torch.cos(e) * torch.sin(local_az)
        up = torch.sin(e)
        u = g.cx - g.fx * left / fwd  # continuous image coords, pixel centres at i + 0.5
        v = g.cy - g.fy * up / fwd
        col, row = u - 0.5, v - 0.5
        c0 = torch.floor(col).clamp(1, w - 3)
        r0 = torch.floor(row).clamp(1, h - 3)
        fc, fr = (col - c0).clamp(0, 1), (row - r0).clamp(0, 1)
        c0, r0 = c0.long(), r0.long()
        base = cam * (h * w)
        w4 = torch.stack([(1 - fr) * (1 - fc), (1 - fr) * fc, fr * (1 - fc), fr * fc], -1)
        # the nearest pixel centre, which the margin keeps inside the bilinear cell (clamped to it
        # in degenerate geometries, so that it is always one of the cell's 4 values)
        rn = r0 + (torch.round(row).long() - r0).clamp(0, 1)
        cn = c0 + (torch.round(col).long() - c0).clamp(0, 1)

        self.num_beams = m = dirs.shape[0]
        self._fwd = fwd.float().to(self.device)
        self._w4 = w4.T.contiguous().float().to(self.device)  # (4, M): tap-major, like the gathers
        # each beam reads one 2x2 cell, the one whose top-left pixel is (r0, c0): flat pixel indices
        # of its 4 pixels, tap-major (4 * M: reducing over the taps is then elementwise), its
        # planarity's pixel, and its nearest pixel among the 4 (an index into the 4 * M taps)
        cell = base + r0 * w + c0
        self._quad = torch.cat([cell, cell + 1, cell + w, cell + w + 1]).to(self.device)
        self._cell = cell.to(self.device)
        self._near_value = ((2 * (rn - r0) + (cn - c0)) * m + torch.arange(m)).to(self.device)
        # A rasterised pixel's surface point lies on its pixel-centre ray, so the nearest pixel's
        # range is its depth times that ray's length (per unit depth)
        p_left = -((cn.double() + 0.5) - g.cx) / g.fx
        p_up = -((rn.double() + 0.5) - g.cy) / g.fy
        self._near_ray_len = torch.sqrt(1.0 + p_left ** 2 + p_up ** 2).float().to(self.device)
        # Ego-frame unit directions: rows [0, M) along each beam (planar cells), rows [M, 2M) along
        # its nearest pixel-centre ray (the direction of that pixel's surface point)
        yaws = torch.tensor(g.yaws, dtype=torch.float64)[cam]
        p_dir = torch.stack([torch.cos(yaws) - torch.sin(yaws) * p_left,
                             torch.sin(yaws) + torch.cos(yaws) * p_left, p_up], -1)
        self._dirs = torch.cat([dirs, p_dir / p_dir.norm(dim=-1, keepdim=True)]).float().to(self.device)
        self.origin = torch.tensor(cfg.mount_xyz, dtype=torch.float32, device=self.device)

    def _beam_ranges(self, inv_img: torch.Tensor, max_range: float | None = None
                     ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Per beam (B, M): (planar, range, valid) from ring inverse-depth images (B, K, H, W);
        ``max_range`` below the configured range shortens it (fog)."""
        g = self.geometry
        expect = (self.cfg.ring_cameras, g.height, g.width)
        if inv_img.dim() != 4 or tuple(inv_img.shape[1:]) != expect:
            raise ValueError(f"ring inverse depth must be (B, {expect}), got {tuple(inv_img.shape)}")
        b = inv_img.shape[0]
        planar_img = planar_cells(inv_img.view(-1, *inv_img.shape[-2:]), _PLANAR_RTOL)
        # gathers (index_select: far cheaper than advanced indexing): each beam's 4 inverse depths
        # and its cell's planarity; the nearest pixel is one of the 4
        quad = inv_img.reshape(b, -1).index_select(1, self._quad)  # (B, 4 * M)
        planar = planar_img.view(b, -1).index_select(1, self._cell)
        inv = (quad.view(b, 4, -1) * self._w4).sum(1)  # bilinear inverse depth: exact on a plane
        inv_near = quad.index_select(1, self._near_value)
        # 1 / 0 = inf where the nearest pixel has no surface: the range check drops those beams
        rng = torch.where(planar, 1.0 / (inv * self._fwd), self._near_ray_len / inv_near)
        top = self.cfg.range_m if max_range is None else min(self.cfg.range_m, max_range)
        valid = (rng >= self.cfg.min_range_m) & (rng <= top)
        return planar, rng, valid

    def _points(self, pick: torch.Tensor, planar: torch.Tensor, rng: torch.Tensor) -> torch.Tensor:
        """Ego-frame points of beams ``pick`` (B, n): along the beam at ``rng`` where the cell
        is planar, else along the nearest pixel's ray (its surface point's direction)."""
        row = torch.where(planar.gather(1, pick), pick, pick + self.num_beams)
        d = self._dirs.index_select(0, row.reshape(-1)).view(*pick.shape, 3)
        return self.origin + d * rng.gather(1, pick).unsqueeze(-1)

    def nearest_pixel_values(self, image: torch.Tensor) -> torch.Tensor:
        """Per beam (B, M): the value of ``image`` (B, K, H, W, e.g. the ring's actor ids) at the
        beam's nearest pixel, the pixel whose surface a non-planar beam returns."""
        quad = image.reshape(image.shape[0], -1).index_select(1, self._quad)
        return quad.index_select(1, self._near_value)

    def exact_returns(self, inv_depth: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Noise-free returns of every beam: (points (B, M, 3) ego frame, valid (B, M))."""
        planar, rng, valid = self._beam_ranges(inv_depth)
        all_beams = torch.arange(self.num_beams, device=rng.device).expand(rng.shape[0], -1)
        return self._points(all_beams, planar, rng), valid

    def draw(self, batch: int, generator: torch.Generator | None = None, extra_dropoff: float = 0.0) -> LidarDraws:
        """Draw the random numbers of one sample of ``batch`` rows (drop-off, noise, subsampling
        order); ``extra_dropoff`` adds to the configured drop-off probability (rain)."""
        cfg, shape, dev = self.cfg, (batch, self.num_beams), self.device
        drop = min(cfg.dropoff_prob + extra_dropoff, 0.99)
        keep = torch.rand(shape, generator=generator, device=dev) >= drop if drop > 0 else None
        # per beam, so a repeated return repeats exactly
        noise = torch.randn(shape, generator=generator, device=dev) * cfg.noise_std_m if cfg.noise_std_m > 0 else None
        return LidarDraws(random_order(batch, self.num_beams, generator, dev), keep, noise)

    def __call__(self, inv_depth: torch.Tensor, generator: torch.Generator | None = None,
                 draws: LidarDraws | None = None, max_range: float | None = None) -> LidarOutput:
        """Sample the LiDAR from ring inverse-depth images (B, K, H, W): exactly ``cfg.num_points``
        points per batch element. The random numbers are ``draws`` when given (see :meth:`draw`),
        else drawn now from ``generator``."""
        planar, rng, valid = self._beam_ranges(inv_depth, max_range)
        b = valid.shape[0]
        if draws is None:
            draws = self.draw(b, generator)
        if draws.keep is not None:
            valid = valid & draws.keep
        if draws.noise is not None:
            rng = rng + draws.noise
        pick, count = resample_indices(valid, self.cfg.num_points, order=draws.order)
        points = self._points(pick, planar, rng)
        points = torch.where((count > 0).view(b, 1, 1), points, torch.zeros_like(points))
        return LidarOutput(points, count, pick)


def _window(x: torch.Tensor, kh: int, kw: int, op) -> torch.Tensor:
    """Reduce ``x`` (N, H, W) over every kh x kw window ("valid" size) with a binary ``op``
    (shifted slices: much cheaper than max_pool2d for these tiny kernels)."""
    h, w = x.shape[-2] - kh + 1, x.shape[-1] - kw + 1
    cols = x[..., :, :w]
    for j in range(1, kw):
        cols = op(cols, x[..., :, j:j + w])
    out = cols[..., :h, :]
    for i in range(1, kh):
        out = op(out, cols[..., i:i + h, :])
    return out


def planar_cells(inv: torch.Tensor, rtol: float) -> torch.Tensor:
    """Per 2x2 pixel cell (indexed by its top-left pixel), whether it lies on one plane,
    from inverse-depth images ``inv`` (N, H, W) with 0 = no hit.

    A cell is planar when every fully-hit row/column triplet of the surrounding 4x4 pixels
    has a relative second difference <= ``rtol``, and each of the cell's rows and columns
    has at least one such triplet straddling the cell (so a step inside the cell cannot go
    unseen; this also means its 4 pixels hit). Triplets touching empty pixels are skipped,
    so cells next to the horizon still count as planar. Border cells (no full stencil) are
    False.
    """
    n, h, w = inv.shape
    out = torch.zeros_like(inv, dtype=torch.bool)
    if h < 4 or w < 4:
        return out
    # three float compares only: each costs several bool ops on these images
    hit = inv > 0
    h_ok = hit[:, :, :-2] & hit[:, :, 1:-1] & hit[:, :, 2:]  # triplet centre (r, c+1)
    v_ok = hit[:, :-2, :] & hit[:, 1:-1, :] & hit[:, 2:, :]  # triplet centre (r+1, c)
    mid_h, mid_v = inv[:, :, 1:-1], inv[:, 1:-1, :]
    bent_h = (inv[:, :, :-2] + inv[:, :, 2:]).sub_(mid_h, alpha=2.0).abs_() > rtol * mid_h
    bent_v = (inv[:, :-2, :] + inv[:, 2:, :]).sub_(mid_v, alpha=2.0).abs_() > rtol * mid_v
    bent_h &= h_ok  # triplets touching an empty pixel do not contradict a plane
    bent_v &= v_ok
    bad_h = _window(bent_h, 4, 2, torch.logical_or)   # at (r0-1, c0-1)
    bad_v = _window(bent_v, 2, 4, torch.logical_or)   # at (r0-1, c0-1)
    cov_h = _window(_window(h_ok, 1, 2, torch.logical_or), 2, 1, torch.logical_and)  # at (r0, c0-1)
    cov_v = _window(_window(v_ok, 2, 1, torch.logical_or), 1, 2, torch.logical_and)  # at (r0-1, c0)
    ok = (cov_h[:, 1: h - 2, : w - 3] & cov_v[:, : h - 3, 1: w - 2]) & ~(bad_h[:, : h - 3, : w - 3] | bad_v[:, : h - 3, : w - 3])
    out[:, 1: h - 2, 1: w - 2] = ok
    return out


def random_order(batch: int, m: int, generator: torch.Generator | None = None,
                 device: torch.device | str = "cpu") -> torch.Tensor:
    """A uniformly random permutation of range(m) per row: (batch, m) long."""
    if batch == 1:
        return torch.randperm(m, generator=generator, device=device).unsqueeze(0)
    return torch.rand((batch, m), generator=generator, device=device).argsort(dim=1)


def resample_indices(valid: torch.Tensor, n: int, generator: torch.Generator | None = None,
                     order: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Exactly ``n`` indices of valid entries per row of ``valid`` (B, M): a uniform random
    subset when there are more, all of them (random order) repeated cyclically when fewer,
    arbitrary (caller zeroes them) when none. ``order``: a random permutation per row
    (:func:`random_order`) to use, else drawn from ``generator``. Returns (indices (B, n),
    valid count (B,))."""
    b, m = valid.shape
    if order is None:
        order = random_order(b, m, generator, valid.device)
    # The first n valid entries in a random order are a uniform random n-subset. Each valid
    # entry's rank among the valid ones (in that order) is its output slot; slot n collects
    # the rest. (Cheaper than a top-k over random keys: one gather, a cumsum, a scatter.)
    valid_in_order = valid.gather(1, order)
    rank = valid_in_order.cumsum(1)
    count = rank[:, -1]
    slot = torch.where(valid_in_order & (rank <= n), rank - 1, n)
    picks = torch.zeros((b, n + 1), dtype=torch.long, device=valid.device).scatter_(1, slot, order)[:, :n]
    if bool((count >= n).all()):
        return picks, count
    j = torch.arange(n, device=valid.device).unsqueeze(0)
    return picks.gather(1, j % count.clamp(min=1).unsqueeze(1)), count


def resample_fixed(points: torch.Tensor, valid: torch.Tensor, n: int,
                   generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Exactly ``n`` of the valid ``points`` (B, M, 3) per row (see :func:`resample_indices`),
    zeros for rows without any. Returns (points (B, n, 3), number of valid points (B,))."""
    b = valid.shape[0]
    pick, count = resample_indices(valid, n, generator)
    out = points.gather(1, pick.unsqueeze(-1).expand(b, n, 3))
    return torch.where((count > 0).view(b, 1, 1), out, torch.zeros_like(out)), count
