"""The mapper's algorithm side: composes TSDF fusion, free-space carving and the planning grid
(like nvblox's Mapper, which owns its layers and hands them to integrators)."""

import numpy as np

from services.mapper.free_space import free_space_samples
from services.mapper.occupancy import PlanningGrid
from services.mapper.tsdf import TsdfMap, TsdfParams


class Mapper:
    def __init__(
        self, tsdf_params: TsdfParams, *, planning_cell_m: float, bounds_min_m, bounds_max_m, carve_stride_px: int
    ) -> None:
        self.tsdf = TsdfMap(tsdf_params)
        self.grid = PlanningGrid(
            bounds_min_m=bounds_min_m,
            bounds_max_m=bounds_max_m,
            cell_size_m=planning_cell_m,
            tsdf_voxel_m=tsdf_params.voxel_size_m,
            block_resolution=tsdf_params.block_resolution,
        )
        self.carve_stride_px = carve_stride_px
        self.frames_integrated = 0
        self._dirty_blocks: list[np.ndarray] = []

    def integrate_frame(self, depth_m: np.ndarray, camera_matrix: np.ndarray, world_from_camera: np.ndarray) -> None:
        """Fuses one frame into the TSDF and carves the free space its rays crossed."""
        self._dirty_blocks.append(self.tsdf.integrate(depth_m, camera_matrix, world_from_camera))
        cell = self.grid.cell_size_m
        self.grid.mark_free(
            free_space_samples(
                depth_m,
                camera_matrix,
                world_from_camera,
                stride_px=self.carve_stride_px,
                step_m=0.7 * cell,
                stop_short_m=cell,
            )
        )
        self.frames_integrated += 1

    def fused_depth(
        self, camera_matrix: np.ndarray, world_from_camera: np.ndarray, width_px: int, height_px: int
    ) -> np.ndarray:
        return self.tsdf.raycast_depth(camera_matrix, world_from_camera, width_px, height_px)

    def update_grid(self) -> bool:
        """Brings the planning grid up to date with the blocks fused since the last call."""
        if not self._dirty_blocks:
            return False
        blocks = np.unique(np.concatenate(self._dirty_blocks), axis=0)
        self._dirty_blocks.clear()
        self.grid.update_blocks(*self.tsdf.block_voxels(blocks))
        return True
