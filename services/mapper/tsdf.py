"""TSDF fusion of depth frames with Open3D's tensor VoxelBlockGrid, and raycast fused depth.

Open3D stores a block's voxels [z, y, x]; voxel (x, y, z) of block key k has its sample point
at (k * R + (x, y, z)) * voxel_size_m in the world frame (checked in tests/unit/test_tsdf.py).
"""

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import open3d.core as o3c

from liftnav.geometry import invert_rigid


@dataclass(frozen=True)
class TsdfParams:
    voxel_size_m: float = 0.02
    block_resolution: int = 10
    block_count: int = 20000  # presized: a rehash while running stalls a frame for seconds
    trunc_voxel_multiplier: float = 8.0
    depth_min_m: float = 0.1
    depth_max_m: float = 6.0
    device: str = "CPU:0"

    @property
    def block_size_m(self) -> float:
        return self.voxel_size_m * self.block_resolution


class TsdfMap:
    def __init__(self, params: TsdfParams) -> None:
        self.params = params
        o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)  # EstimateRange chatter
        self._device = o3c.Device(params.device)
        self._grid = o3d.t.geometry.VoxelBlockGrid(
            attr_names=("tsdf", "weight"),
            attr_dtypes=(o3c.float32, o3c.float32),
            attr_channels=((1), (1)),
            voxel_size=params.voxel_size_m,
            block_resolution=params.block_resolution,
            block_count=params.block_count,
            device=self._device,
        )
        self._last_blocks = None
        self._most_blocks_cast = 0

    def _camera(self, camera_matrix: np.ndarray, world_from_camera: np.ndarray):
        return (
            o3c.Tensor(np.asarray(camera_matrix, np.float64)),
            o3c.Tensor(invert_rigid(np.asarray(world_from_camera, np.float64))),
        )

    def integrate(self, depth_m: np.ndarray, camera_matrix: np.ndarray, world_from_camera: np.ndarray) -> np.ndarray:
        """Fuses one (H, W) float32 z-depth image; returns the keys (N, 3) int32 of the blocks it touched."""
        intrinsic, extrinsic = self._camera(camera_matrix, world_from_camera)
        depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(depth_m, np.float32), device=self._device))
        blocks = self._grid.compute_unique_block_coordinates(
            depth, intrinsic, extrinsic, 1.0, self.params.depth_max_m, self.params.trunc_voxel_multiplier
        )
        self._grid.integrate(
            blocks, depth, intrinsic, extrinsic, 1.0, self.params.depth_max_m, self.params.trunc_voxel_multiplier
        )
        self._last_blocks = blocks
        return blocks.cpu().numpy()

    def raycast_depth(
        self, camera_matrix: np.ndarray, world_from_camera: np.ndarray, width_px: int, height_px: int
    ) -> np.ndarray:
        """(H, W) float32 z-depth rendered from the TSDF (0 where no surface), over the last frame's blocks."""
        if self._last_blocks is None:
            return np.zeros((height_px, width_px), np.float32)
        intrinsic, extrinsic = self._camera(camera_matrix, world_from_camera)

        def cast():
            return self._grid.ray_cast(
                self._last_blocks,
                intrinsic,
                extrinsic,
                width_px,
                height_px,
                render_attributes=["depth"],
                depth_scale=1.0,
                depth_min=self.params.depth_min_m,
                depth_max=self.params.depth_max_m,
                weight_threshold=1.0,
            )

        # Open3D sizes its range-map buffer from the previous call: a view over more blocks than
        # ever before comes back with holes (whole tiles) while the buffer grows. Cast once more then.
        if len(self._last_blocks) > self._most_blocks_cast:
            cast()
            self._most_blocks_cast = len(self._last_blocks)
        depth = cast()["depth"].cpu().numpy()[..., 0].astype(np.float32)
        return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)

    def block_voxels(self, block_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For the allocated blocks among keys: (keys (n, 3), sdf_m (n, R, R, R) [z, y, x], weight (same))."""
        if len(block_keys) == 0:
            r = self.params.block_resolution
            return np.zeros((0, 3), np.int32), np.zeros((0, r, r, r), np.float32), np.zeros((0, r, r, r), np.float32)
        hashmap = self._grid.hashmap()
        buf, found = hashmap.find(o3c.Tensor(np.ascontiguousarray(block_keys, np.int32), device=self._device))
        buf, found = buf.cpu().numpy(), found.cpu().numpy()
        buf, keys = buf[found].astype(np.int64), block_keys[found]
        trunc_m = self.params.trunc_voxel_multiplier * self.params.voxel_size_m
        tsdf = self._grid.attribute("tsdf").cpu().numpy()[buf, ..., 0] * trunc_m
        weight = self._grid.attribute("weight").cpu().numpy()[buf, ..., 0]
        return keys, tsdf, weight

    def active_block_count(self) -> int:
        return int(self._grid.hashmap().size())
