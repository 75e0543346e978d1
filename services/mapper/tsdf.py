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

from liftnav.geometry import invert_rigid
from services.mapper import raycast

log = logging.getLogger(__name__)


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
