"""Procedural surface textures for the simulator, so colour images have detail a camera (and a
splat) can see: each object's flat colour is modulated by a pattern of its world-frame surface
point, chosen by what the object is: tiles for floors, plaster for walls and ceilings, grain for
wooden furniture, a weave for upholstery, a dark speckled screen for a tv, and layered noise for
everything else. Patterns are functions of the 3D point (not of the pixel), so every view of a
surface shows the same texture, as a real one would.

TEXTURE_VERSION is part of a world's fingerprint: changing a pattern re-renders cached worlds.
"""

import numpy as np

from liftnav.compiled import numba

TEXTURE_VERSION = 2  # 2: value noise compiled, in float64

WOOD = {"dining table", "bench", "bed frame", "table", "desk", "shelf", "cabinet", "wardrobe", "door"}
FABRIC = {"couch", "bed", "chair", "armchair", "sofa", "pillow"}
TILE_M = 0.4
GROUT_M = 0.012


def _hash(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray, seed: int) -> np.ndarray:
    """A uniform 0..1 value per integer lattice point (a 32-bit integer hash)."""
    h = (ix.astype(np.int64) * 73856093) ^ (iy.astype(np.int64) * 19349663) ^ (iz.astype(np.int64) * 83492791)
    h = (h ^ (seed * 2654435761)) & 0xFFFFFFFF
    h = ((h ^ (h >> 16)) * 0x45D9F3B) & 0xFFFFFFFF
    h = ((h ^ (h >> 16)) * 0x45D9F3B) & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFFFF) / float(0xFFFFFF)


@numba.njit(cache=True, inline="always")
def _lattice_value(ix: int, iy: int, iz: int, seed: int) -> float:
    """_hash for one lattice point (the same arithmetic, compiled)."""
    h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)
    h = (h ^ (seed * 2654435761)) & 0xFFFFFFFF
    h = ((h ^ (h >> 16)) * 0x45D9F3B) & 0xFFFFFFFF
    h = ((h ^ (h >> 16)) * 0x45D9F3B) & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFFFF) / float(0xFFFFFF)


@numba.njit(parallel=True, cache=True)
def _value_noise(points: np.ndarray, cell_m: float, seed: int) -> np.ndarray:
    out = np.empty(points.shape[0])
    for p in numba.prange(points.shape[0]):
        sx, sy, sz = points[p, 0] / cell_m, points[p, 1] / cell_m, points[p, 2] / cell_m
        bx, by, bz = np.floor(sx), np.floor(sy), np.floor(sz)
        tx, ty, tz = sx - bx, sy - by, sz - bz
        tx, ty, tz = tx * tx * (3 - 2 * tx), ty * ty * (3 - 2 * ty), tz * tz * (3 - 2 * tz)
        ix, iy, iz = int(bx), int(by), int(bz)
        total = 0.0
        for corner in range(8):
            ox, oy, oz = corner & 1, (corner >> 1) & 1, (corner >> 2) & 1
            weight = (tx if ox else 1 - tx) * (ty if oy else 1 - ty) * (tz if oz else 1 - tz)
            total += weight * _lattice_value(ix + ox, iy + oy, iz + oz, seed)
        out[p] = total
    return out


def value_noise(points: np.ndarray, cell_m: float, seed: int = 0) -> np.ndarray:
    """Smooth noise in 0..1 with features of about cell_m: lattice values, smoothstep-interpolated
    (compiled: the renderer's largest cost, 2/3 of a frame as numpy)."""
    return _value_noise(np.ascontiguousarray(points, dtype=np.float64), float(cell_m), int(seed))


def fractal_noise(points: np.ndarray, cell_m: float, seed: int = 0, octaves: int = 3) -> np.ndarray:
    """Octaves of value_noise, each half the size and half the weight, normalised to 0..1."""
    total, amplitude, norm = np.zeros(len(points)), 1.0, 0.0
    for octave in range(octaves):
        total += amplitude * value_noise(points, cell_m / 2**octave, seed + 101 * octave)
        norm += amplitude
        amplitude *= 0.5
    return total / norm


def _plane_coordinates(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(N, 2) coordinates in the plane most facing each normal (the other two world axes)."""
    dominant = np.argmax(np.abs(normals), axis=1)
    first = np.where(dominant == 0, points[:, 1], points[:, 0])
    second = np.where(dominant == 2, points[:, 1], points[:, 2])
    return np.column_stack([first, second])


def _tiles(points, normals, seed):
    uv = _plane_coordinates(points, normals) / TILE_M
    cell = np.floor(uv)
    frac = (uv - cell) * TILE_M
    grout = (np.minimum(frac, TILE_M - frac) < GROUT_M / 2).any(axis=1)
    per_tile = _hash(cell[:, 0].astype(np.int64), cell[:, 1].astype(np.int64), np.zeros(len(cell), np.int64), seed)
    speckle = fractal_noise(points, 0.05, seed)
    return np.where(grout, 0.55, 0.85 + 0.25 * per_tile + 0.2 * (speckle - 0.5))


def _plaster(points, normals, seed):
    return 0.85 + 0.3 * fractal_noise(points, 0.25, seed, octaves=4)


def _wood(points, normals, seed):
    # rings around a vertical axis, stretched along x, wobbled by noise: grain lines a few cm apart
    warp = fractal_noise(points, 0.2, seed)
    rings = np.sin(2 * np.pi * (np.hypot(points[:, 1] * 3.0, points[:, 2] * 3.0) * 4.0 + 2.0 * warp))
    return 0.8 + 0.22 * rings + 0.15 * (fractal_noise(points, 0.03, seed + 7) - 0.5)


def _fabric(points, normals, seed):
    uv = _plane_coordinates(points, normals)
    weave = (np.floor(uv[:, 0] / 0.02) + np.floor(uv[:, 1] / 0.02)) % 2
    return 0.8 + 0.12 * weave + 0.35 * (fractal_noise(points, 0.12, seed) - 0.5)


def _screen(points, normals, seed):
    return 0.6 + 0.8 * fractal_noise(points, 0.08, seed)


def _noise(points, normals, seed):
    return 0.75 + 0.5 * fractal_noise(points, 0.1, seed)


def pattern_for(label: str):
    """The brightness pattern of an object with this label: f(points (N, 3), normals (N, 3), seed) -> (N,)."""
    if label == "floor":
        return _tiles
    if label in ("wall", "ceiling"):
        return _plaster
    if label in WOOD:
        return _wood
    if label in FABRIC:
        return _fabric
    if label == "tv":
        return _screen
    return _noise


def textured_rgb(
    base_rgb: np.ndarray, labels: dict[int, str], instance: np.ndarray, points: np.ndarray, normals: np.ndarray
) -> np.ndarray:
    """(N, 3) colours: each surface point's object colour base_rgb (N, 3) times its pattern; the
    object's id seeds its pattern, so two chairs are not the same copy."""
    out = np.asarray(base_rgb, np.float64).copy()
    order = np.argsort(instance, kind="stable")  # each object's points in one slice: no pass per object
    ids, starts = np.unique(instance[order], return_index=True)
    for object_id, start, end in zip(ids, starts, [*starts[1:], len(order)]):
        if object_id == 0:
            continue
        at = order[start:end]
        brightness = pattern_for(labels.get(int(object_id), ""))(points[at], normals[at], int(object_id))
        out[at] *= brightness[:, None]
    return out
