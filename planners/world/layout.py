"""Where features lie on the plant: sparse, even or clustered point patterns, and measures.

- `sparse`: a hard-core pattern (dart throwing with a minimum separation): few features,
  far apart — the paper's easy scenario.
- `even`: a jittered grid: features spread evenly over the whole plant — medium.
- `clustered`: Gaussian clusters around a few well-separated centres — hard.

`clark_evans_ratio` (mean nearest-neighbour distance over its value for complete spatial
randomness; < 1 clustered, ~ 1 random, > 1 regular) and `dispersion_index` (variance /
mean of quadrat counts; > 1 clustered, < 1 regular) make the difference measurable.
"""

from __future__ import annotations

import math

import numpy as np

LAYOUTS = ("sparse", "even", "clustered")
_MARGIN_M = 10.0


def place_points(
    layout: str,
    count: int,
    size: tuple[float, float],
    rng: np.random.Generator,
    *,
    clusters: int = 6,
    cluster_sigma_m: float = 45.0,
    min_separation_m: float = 0.0,
    cluster_centres: np.ndarray | None = None,
) -> np.ndarray:
    """`count` points (an array of shape (count, 2)) inside a `size` plant; a clustered
    layout uses `cluster_centres` when given (else `clusters` random, well-separated ones)."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
    if count < 0:
        raise ValueError(f"feature count must be >= 0, got {count}")
    width, height = size
    if not (width > 2 * _MARGIN_M and height > 2 * _MARGIN_M):
        raise ValueError(f"plant size {size} is too small")
    if count == 0:
        return np.zeros((0, 2))
    if layout == "sparse":
        return _hard_core(count, width, height, rng, min_separation_m)
    if layout == "even":
        return _jittered_grid(count, width, height, rng)
    return _clusters(count, width, height, rng, clusters, cluster_sigma_m, cluster_centres)


def _hard_core(
    count: int, width: float, height: float, rng: np.random.Generator, separation: float
) -> np.ndarray:
    if separation <= 0:
        separation = 0.8 * math.sqrt(width * height / count)
    points: list[tuple[float, float]] = []
    attempts = 0
    while len(points) < count:
        candidate = (
            rng.uniform(_MARGIN_M, width - _MARGIN_M),
            rng.uniform(_MARGIN_M, height - _MARGIN_M),
        )
        attempts += 1
        if all(math.dist(candidate, p) >= separation for p in points):
            points.append(candidate)
            attempts = 0
        elif attempts > 2000:  # too tight: relax the separation a little and carry on
            separation *= 0.95
            attempts = 0
    return np.asarray(points)


def _jittered_grid(count: int, width: float, height: float, rng: np.random.Generator) -> np.ndarray:
    columns = math.ceil(math.sqrt(count * width / height))
    rows = math.ceil(count / columns)
    cells = rng.choice(columns * rows, size=count, replace=False)
    cell_w, cell_h = (width - 2 * _MARGIN_M) / columns, (height - 2 * _MARGIN_M) / rows
    cx, cy = cells % columns, cells // columns
    x = _MARGIN_M + (cx + 0.5 + rng.uniform(-0.35, 0.35, count)) * cell_w
    y = _MARGIN_M + (cy + 0.5 + rng.uniform(-0.35, 0.35, count)) * cell_h
    return np.column_stack([x, y])


def _clusters(
    count: int,
    width: float,
    height: float,
    rng: np.random.Generator,
    clusters: int,
    sigma: float,
    given: np.ndarray | None = None,
) -> np.ndarray:
    if clusters < 1 or sigma <= 0:
        raise ValueError("clustered layout needs clusters >= 1 and cluster_sigma_m > 0")
    inner = 3 * sigma + _MARGIN_M
    if min(width, height) - 2 * inner <= 2 * _MARGIN_M:
        raise ValueError(f"cluster_sigma_m {sigma} is too large for a {width} x {height} plant")
    if given is not None and len(given):
        centres = np.asarray(given, float).reshape(-1, 2)
    else:
        centres = _hard_core(
            clusters,
            width - 2 * inner,
            height - 2 * inner,
            rng,
            0.5 * math.sqrt((width - 2 * inner) * (height - 2 * inner) / clusters),
        )
        centres = centres - _MARGIN_M + inner
    labels = rng.integers(0, len(centres), count)
    points = centres[labels] + rng.normal(0.0, sigma, (count, 2))
    points[:, 0] = np.clip(points[:, 0], _MARGIN_M, width - _MARGIN_M)
    points[:, 1] = np.clip(points[:, 1], _MARGIN_M, height - _MARGIN_M)
    return points


def clark_evans_ratio(points: np.ndarray, area: float) -> float:
    """Mean nearest-neighbour distance divided by 0.5 / sqrt(density) (random = 1)."""
    n = len(points)
    if n < 2:
        raise ValueError("need at least two points")
    deltas = points[:, None, :] - points[None, :, :]
    distances = np.sqrt((deltas**2).sum(axis=2))
    np.fill_diagonal(distances, np.inf)
    return float(distances.min(axis=1).mean() / (0.5 / math.sqrt(n / area)))


def dispersion_index(points: np.ndarray, size: tuple[float, float], cells: int = 10) -> float:
    """Variance / mean of point counts over a cells x cells grid of quadrats (random = 1)."""
    width, height = size
    ix = np.clip((points[:, 0] / width * cells).astype(int), 0, cells - 1)
    iy = np.clip((points[:, 1] / height * cells).astype(int), 0, cells - 1)
    counts = np.bincount(ix * cells + iy, minlength=cells * cells)
    return float(counts.var() / counts.mean())
