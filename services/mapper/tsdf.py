"""TSDF fusion of RGB-D frames with Open3D's tensor VoxelBlockGrid, and raycast fused depth.

Open3D stores a block's voxels [z, y, x]; voxel (x, y, z) of block key k has its sample point
at (k * R + (x, y, z)) * voxel_size_m in the world frame (checked in tests/unit/test_tsdf.py).
"""

import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import open3d.core as o3c

from liftnav.geometry import invert_rigid, transform_points
from services.mapper import raycast

log = logging.getLogger(__name__)
_NEIGHBOURS = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
_ROW_OFFSET = np.int64(1 << 20)  # rows of ints within +-2^20 on each axis (+-200 km of 0.2 m blocks, 20 km of voxels)
_ROW_MASK = np.int64((1 << 21) - 1)


def pack_rows(rows: np.ndarray) -> np.ndarray:
    """(N, 3) ints as (N,) int64s, one per row: a 1-D unique is ~10x faster than unique(axis=0)."""
    rows = np.asarray(rows, np.int64) + _ROW_OFFSET
    return (rows[:, 0] << 42) | (rows[:, 1] << 21) | rows[:, 2]


def unpack_rows(packed: np.ndarray) -> np.ndarray:
    return np.stack([(packed >> 42) - _ROW_OFFSET, ((packed >> 21) & _ROW_MASK) - _ROW_OFFSET,
                     (packed & _ROW_MASK) - _ROW_OFFSET], axis=1)  # fmt: skip


def unique_rows(rows: np.ndarray) -> np.ndarray:
    """Distinct rows of (N, 3) int block keys (or voxel indices), int32, sorted as unique(axis=0) sorts them."""
    return unpack_rows(np.unique(pack_rows(rows))).astype(np.int32)


@dataclass(frozen=True)
class TsdfParams:
    voxel_size_m: float = 0.02
    block_resolution: int = 5
    block_count: int = 150000  # presized: a rehash while running stalls a frame for seconds
    trunc_voxel_multiplier: float = 4.0
    depth_min_m: float = 0.1
    depth_max_m: float = 6.0
    integrate_color: bool = True
    device: str = "CPU:0"


class TsdfMap:
    def __init__(self, params: TsdfParams, grid: o3d.t.geometry.VoxelBlockGrid | None = None) -> None:
        self.params = params
        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)  # EstimateRange chatter
        self._device = o3c.Device(params.device)
        if grid is None:
            names, dtypes, channels = ["tsdf", "weight"], [o3c.float32, o3c.float32], [1, 1]
            if params.integrate_color:
                names, dtypes, channels = names + ["color"], dtypes + [o3c.float32], channels + [3]
            grid = o3d.t.geometry.VoxelBlockGrid(
                attr_names=names,
                attr_dtypes=dtypes,
                attr_channels=channels,
                voxel_size=params.voxel_size_m,
                block_resolution=params.block_resolution,
                block_count=params.block_count,
                device=self._device,
            )
        self._grid = grid
        self._most_blocks_cast = 0
        self._warned_full = False

    def _camera(self, camera_matrix: np.ndarray, world_from_camera: np.ndarray):
        return (
            o3c.Tensor(np.asarray(camera_matrix, np.float64)),
            o3c.Tensor(invert_rigid(np.asarray(world_from_camera, np.float64))),
        )

    def integrate(
        self,
        depth: np.ndarray,
        depth_scale_per_m: float,
        camera_matrix: np.ndarray,
        world_from_camera: np.ndarray,
        *,
        color_rgb: np.ndarray | None = None,
    ) -> np.ndarray:
        """Fuses one (H, W) uint16 depth image (metres = value / depth_scale_per_m) and, when the map
        keeps colour, its (H, W, 3) uint8 colour; returns the keys (N, 3) int32 of the blocks touched."""
        intrinsic, extrinsic = self._camera(camera_matrix, world_from_camera)
        depth_image = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(depth, np.uint16), device=self._device))
        args = (depth_scale_per_m, self.params.depth_max_m, self.params.trunc_voxel_multiplier)
        blocks = self._grid.compute_unique_block_coordinates(depth_image, intrinsic, extrinsic, *args)
        if self.params.integrate_color:
            if color_rgb is None:
                raise ValueError("this map fuses colour: the frame needs a colour image")
            color_image = o3d.t.geometry.Image(
                o3c.Tensor(np.ascontiguousarray(color_rgb, np.uint8), device=self._device)
            )
            self._grid.integrate(blocks, depth_image, color_image, intrinsic, intrinsic, extrinsic, *args)
        else:
            self._grid.integrate(blocks, depth_image, intrinsic, extrinsic, *args)
        hashmap = self._grid.hashmap()
        if not self._warned_full and hashmap.size() > 0.9 * hashmap.capacity():  # said before it stalls
            self._warned_full = True
            log.warning("the TSDF holds %d of the %d blocks it was presized for: when it is full, Open3D doubles it "
                        "inside one frame (a stall of seconds); presize it (MAPPER_BLOCK_COUNT, or bounds that fit "
                        "the map: MAPPER_BOUNDS_MIN_M / MAX_M)", hashmap.size(), hashmap.capacity())  # fmt: skip
        return blocks.cpu().numpy()

    def raycast_depth(
        self,
        block_keys: np.ndarray,
        camera_matrix: np.ndarray,
        world_from_camera: np.ndarray,
        width_px: int,
        height_px: int,
        *,
        stride_px: int = 1,
    ) -> np.ndarray:
        """(H, W) float32 z-depth rendered from the TSDF within the given blocks (0 where no surface).
        With stride_px > 1, one ray per stride_px x stride_px pixels, spread to the full image."""
        if len(block_keys) == 0:
            return np.zeros((height_px, width_px), np.float32)
        cast_width, cast_height = -(-width_px // stride_px), -(-height_px // stride_px)
        if self._device.get_type() == o3c.Device.DeviceType.CPU:
            depth = self._cast_on_cpu(block_keys, camera_matrix, world_from_camera, cast_height, cast_width, stride_px)
        else:  # Open3D's own on a GPU
            blocks = o3c.Tensor(np.ascontiguousarray(block_keys, np.int32), device=self._device)
            scaled = np.array(camera_matrix, np.float64)
            scaled[:2] /= stride_px
            scaled[:2, 2] += 0.5 / stride_px - 0.5  # pixel centres of the coarse image
            depth = self._ray_cast(blocks, scaled, world_from_camera, cast_width, cast_height, ["depth"])["depth"]
            depth = depth.cpu().numpy()[..., 0].astype(np.float32)
            depth = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
        if stride_px > 1:
            depth = np.repeat(np.repeat(depth, stride_px, axis=0), stride_px, axis=1)[:height_px, :width_px]
        return np.ascontiguousarray(depth)

    def _cast_on_cpu(self, block_keys, camera_matrix, world_from_camera, rows: int, cols: int, stride_px: int):
        """raycast.py's kernel on the voxels in place (its cost grows with the view, Open3D's CPU
        cast with the whole map)."""
        keys = np.ascontiguousarray(block_keys, np.int32)
        buffers, found = self._grid.hashmap().find(o3c.Tensor(keys, device=self._device))
        found = found.numpy()
        if not found.any():
            return np.zeros((rows, cols), np.float32)
        lookup, lookup_lo = raycast.view_lookup(keys[found].astype(np.int64), buffers.numpy()[found].astype(np.int64))
        r = self.params.block_resolution
        return raycast.cast_depth(
            self._grid.attribute("tsdf").numpy().reshape(-1, r, r, r),
            self._grid.attribute("weight").numpy().reshape(-1, r, r, r),
            lookup,
            lookup_lo,
            self.params.voxel_size_m,
            self.params.trunc_voxel_multiplier * self.params.voxel_size_m,
            np.linalg.inv(np.asarray(camera_matrix, np.float64)),
            np.asarray(world_from_camera, np.float64),
            (rows, cols),
            stride_px,
            self.params.depth_min_m,
            self.params.depth_max_m,
        )

    def _ray_cast(self, blocks, camera_matrix, world_from_camera, width_px: int, height_px: int, attributes):
        """Open3D's ray cast of the given blocks (an int32 key tensor on the map's device)."""
        intrinsic, extrinsic = self._camera(camera_matrix, world_from_camera)

        def cast():
            return self._grid.ray_cast(
                blocks,
                intrinsic,
                extrinsic,
                width_px,
                height_px,
                render_attributes=attributes,
                depth_scale=1.0,
                depth_min=self.params.depth_min_m,
                depth_max=self.params.depth_max_m,
                weight_threshold=1.0,
                trunc_voxel_multiplier=self.params.trunc_voxel_multiplier,
            )

        # Open3D sizes its range-map buffer from the previous call: a view over more blocks than
        # ever before comes back with holes (whole tiles) while the buffer grows. Cast once more then.
        if blocks.shape[0] > self._most_blocks_cast:
            cast()
            self._most_blocks_cast = blocks.shape[0]
        return cast()

    def raycast_color(
        self, camera_matrix: np.ndarray, world_from_camera: np.ndarray, width_px: int, height_px: int
    ) -> np.ndarray:
        """(H, W, 3) uint8 colour of the TSDF surface seen from a camera (black where none): the
        map's own photo view, the baseline a splat has to beat."""
        if not self.params.integrate_color:
            raise ValueError("this map does not fuse colour (MAPPER_INTEGRATE_COLOR=false)")
        hashmap = self._grid.hashmap()
        blocks = hashmap.key_tensor()[hashmap.active_buf_indices()].to(o3c.int32)
        out = self._ray_cast(blocks, camera_matrix, world_from_camera, width_px, height_px, ["color", "depth"])
        color, depth = out["color"].cpu().numpy(), out["depth"].cpu().numpy()[..., 0]
        seen = np.isfinite(depth) & (depth > 0)
        color = np.where(seen[..., None] & np.isfinite(color), color, 0.0)
        # the grid holds colour as fused (0..255); Open3D 0.20's ray cast hands it back over 255
        return np.clip(color * 255.0, 0, 255).round().astype(np.uint8)

    def block_voxels(self, block_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For the allocated blocks among keys: (keys (n, 3), sdf_m (n, R, R, R) [z, y, x], weight (same))."""
        r = self.params.block_resolution
        if len(block_keys) == 0:
            return np.zeros((0, 3), np.int32), np.zeros((0, r, r, r), np.float32), np.zeros((0, r, r, r), np.float32)
        hashmap = self._grid.hashmap()
        buf, found = hashmap.find(o3c.Tensor(np.ascontiguousarray(block_keys, np.int32), device=self._device))
        buf, found = buf.cpu().numpy(), found.cpu().numpy()
        buf, keys = buf[found].astype(np.int64), block_keys[found]
        trunc_m = self.params.trunc_voxel_multiplier * self.params.voxel_size_m
        tsdf = self._grid.attribute("tsdf").cpu().numpy()[buf, ..., 0] * trunc_m
        weight = self._grid.attribute("weight").cpu().numpy()[buf, ..., 0]
        return keys, tsdf, weight

    def clear_seen_through(
        self, points_world: np.ndarray, camera_world_m: np.ndarray, *, behind_m: float, in_occupied_cells: bool = False
    ) -> tuple[np.ndarray, int]:
        """Space seen through (points a depth ray from camera_world_m crossed on its way to a surface
        farther on) that the map holds behind a fused surface, behind_m or more: what stood there
        has gone (a person, a moved chair). Those voxels, the ray's way back from each to the
        phantom surface in front of it, and their 26 neighbours, where they are on or behind a
        surface, are made unobserved again; in_occupied_cells (the points lie in cells the planning
        grid holds occupied) counts an unobserved voxel there (cleared before) as seen through too.
        Returns the keys of the blocks changed and the voxels cleared."""
        voxel = self.params.voxel_size_m
        trunc_m = self.params.trunc_voxel_multiplier * voxel
        points_world = np.asarray(points_world, np.float64)
        rows = np.round(points_world / voxel).astype(np.int64)
        packed, first = np.unique(pack_rows(rows), return_index=True)
        _, buf, local, _, found = self._voxels(unpack_rows(packed))
        points_world = points_world[first][found]
        tsdf, weight = self._grid.attribute("tsdf"), self._grid.attribute("weight")
        if len(buf) == 0:
            return np.zeros((0, 3), np.int32), 0
        at = self._index(buf, local)
        sdf_m, observed = tsdf[at].cpu().numpy()[:, 0] * trunc_m, weight[at].cpu().numpy()[:, 0] > 0
        # behind a fused surface; or unobserved (cleared before) in a cell the caller says holds a surface
        behind = (observed & (sdf_m <= -behind_m)) | (~observed if in_occupied_cells else False)
        if not np.any(behind):
            return np.zeros((0, 3), np.int32), 0
        seen, depth_m = points_world[behind], np.where(observed[behind], -sdf_m[behind], trunc_m)
        towards_camera = np.asarray(camera_world_m, np.float64) - seen
        towards_camera /= np.linalg.norm(towards_camera, axis=1, keepdims=True)
        back_m = np.arange(0.0, trunc_m + 1.5 * voxel, voxel)  # as far as a phantom surface can be in front
        way = seen[:, None, :] + back_m[None, :, None] * towards_camera[:, None, :]
        way = way[back_m[None] <= depth_m[:, None] + voxel]
        way = unique_rows(np.round(way / voxel)).astype(np.int64)
        around = unique_rows((way[:, None, :] + _NEIGHBOURS[None]).reshape(-1, 3)).astype(np.int64)
        _, buf, local, keys, _ = self._voxels(around)
        at = self._index(buf, local)
        clear = (weight[at].cpu().numpy()[:, 0] > 0) & (tsdf[at].cpu().numpy()[:, 0] <= 0)
        return self._unobserve(buf[clear], local[clear], keys[clear])

    def unfuse(
        self, depth: np.ndarray, depth_scale_per_m: float, camera_matrix: np.ndarray, world_from_camera: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """Unfuses what integrating a depth image wrote within its pixels' truncation band (a person
        fused before they were found: their pixels only, the rest 0). The voxels are found as Open3D's
        integration finds them: each voxel of the blocks the image touches (the same block
        selection), at its lattice point, projected to the pixel it falls in (coordinates
        truncated), within a truncation of that pixel's depth along the optical axis. A band traced
        along each pixel's ray missed the voxels at the body's outline that project into its pixels
        but lie nearer another pixel's ray. Returns the keys of the blocks changed and the voxels
        made unobserved."""
        intrinsic, extrinsic = self._camera(camera_matrix, world_from_camera)
        depth_image = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(depth, np.uint16), device=self._device))
        trunc_m = self.params.trunc_voxel_multiplier * self.params.voxel_size_m
        blocks = self._grid.compute_unique_block_coordinates(
            depth_image, intrinsic, extrinsic, depth_scale_per_m, self.params.depth_max_m,
            self.params.trunc_voxel_multiplier,
        ).cpu().numpy()  # fmt: skip
        keys, _, weight = self.block_voxels(blocks)
        if len(keys) == 0:
            return np.zeros((0, 3), np.int32), 0
        r = self.params.block_resolution
        local = np.indices((r, r, r)).transpose(1, 2, 3, 0)[..., ::-1].reshape(-1, 3)  # [z, y, x] order -> (x, y, z)
        lattice = (keys[:, None, :].astype(np.int64) * r + local[None]).reshape(-1, 3)
        camera = transform_points(invert_rigid(np.asarray(world_from_camera)), lattice * self.params.voxel_size_m)
        z = camera[:, 2]
        ahead = z > 1e-6
        u = np.full(len(z), -1.0)
        v = np.full(len(z), -1.0)
        u[ahead] = camera[ahead, 0] / z[ahead] * camera_matrix[0, 0] + camera_matrix[0, 2]
        v[ahead] = camera[ahead, 1] / z[ahead] * camera_matrix[1, 1] + camera_matrix[1, 2]
        height, width = depth.shape
        inside = ahead & (u >= 0) & (v >= 0) & (u < width) & (v < height)
        depth_m = np.zeros(len(z))
        depth_m[inside] = depth[v[inside].astype(np.int64), u[inside].astype(np.int64)] / depth_scale_per_m
        band = np.abs(depth_m - z) <= trunc_m + 1e-4  # Open3D's float32 keeps a voxel a truncation behind
        hit = inside & (depth_m > 0) & band & (weight.reshape(-1) > 0)
        block = np.repeat(np.arange(len(keys)), r**3)[hit]
        buf = self._grid.hashmap().find(o3c.Tensor(np.ascontiguousarray(keys, np.int32), device=self._device))[0]
        buf = buf.cpu().numpy().astype(np.int64)[block]
        return self._unobserve(buf, local[np.flatnonzero(hit) % r**3][:, ::-1], keys[block])

    def _unobserve(self, buf: np.ndarray, local: np.ndarray, keys: np.ndarray) -> tuple[np.ndarray, int]:
        """Makes voxels unobserved (weight 0, tsdf +1): (their blocks' keys, how many)."""
        if len(buf) == 0:
            return np.zeros((0, 3), np.int32), 0
        at = self._index(buf, local)
        self._grid.attribute("weight")[at] = o3c.Tensor(np.zeros((len(buf), 1), np.float32), device=self._device)
        self._grid.attribute("tsdf")[at] = o3c.Tensor(np.ones((len(buf), 1), np.float32), device=self._device)
        return unique_rows(keys), len(buf)

    def _voxels(self, voxel_indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Of the integer voxel indices (N, 3), those inside allocated blocks: themselves, their
        block's buffer index, their index within it ([z, y, x], Open3D's order), their block key;
        and which of the N they are (a bool mask)."""
        r = self.params.block_resolution
        if len(voxel_indices) == 0:
            none = np.zeros((0, 3), np.int64)
            return none, np.zeros(0, np.int64), none, none, np.zeros(0, bool)
        keys = np.floor_divide(voxel_indices, r)
        packed, inverse = np.unique(pack_rows(keys), return_inverse=True)
        unique_keys = unpack_rows(packed).astype(np.int32)
        buf, found = self._grid.hashmap().find(o3c.Tensor(unique_keys, device=self._device))
        buf, found = buf.cpu().numpy().astype(np.int64)[inverse], found.cpu().numpy()[inverse]
        local = (voxel_indices - keys * r)[found][:, ::-1]
        return voxel_indices[found], buf[found], local, keys[found], found

    def _index(self, buf: np.ndarray, local: np.ndarray) -> tuple:
        return tuple(o3c.Tensor(np.ascontiguousarray(a, np.int64), device=self._device)
                     for a in (buf, local[:, 0], local[:, 1], local[:, 2]))  # fmt: skip

    def all_block_keys(self) -> np.ndarray:
        hashmap = self._grid.hashmap()
        return hashmap.key_tensor()[hashmap.active_buf_indices()].cpu().numpy()

    def capacity_blocks(self) -> int:
        return self._grid.hashmap().capacity()

    def active_block_count(self) -> int:
        return int(self._grid.hashmap().size())

    def saved_size_bytes(self) -> int:
        """About the bytes save() writes: every active block's voxels (tsdf, weight, colour)."""
        channels = 5 if self.params.integrate_color else 2
        return self.active_block_count() * (self.params.block_resolution**3 * channels * 4 + 3 * 4)

    def save(self, path: Path) -> None:
        """The grid in Open3D's own npz layout (VoxelBlockGrid.load reads it), written by numpy: a
        disk that fills while it writes is an OSError here, where VoxelBlockGrid.save aborted the
        whole process (its file close throws through C++'s std::terminate)."""
        hashmap = self._grid.hashmap()
        active = hashmap.active_buf_indices().cpu().numpy()
        arrays = {"key": hashmap.key_tensor().cpu().numpy()[active]}
        names = ["tsdf", "weight"] + (["color"] if self.params.integrate_color else [])
        for index, name in enumerate(names):
            arrays[f"value_{index:03d}"] = self._grid.attribute(name).cpu().numpy()[active]
            arrays[f"attr_name_{name}"] = np.array([index], np.int32)
        arrays[str(self._device)] = np.array(0, np.uint8)  # as Open3D writes it
        arrays["block_resolution"] = np.array([self.params.block_resolution], np.int64)
        arrays["voxel_size"] = np.array([self.params.voxel_size_m], np.float32)
        with open(path, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())

    @classmethod
    def load(cls, path: Path, params: TsdfParams) -> "TsdfMap":
        """A map saved by save(); the caller checks that it was made with the same params."""
        grid = o3d.t.geometry.VoxelBlockGrid.load(str(path))
        grid.hashmap().reserve(max(params.block_count, grid.hashmap().size() * 2))  # no rehash while running
        return cls(params, grid)
