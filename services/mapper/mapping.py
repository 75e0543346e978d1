"""The mapper's algorithm side: composes TSDF fusion, free-space carving and the planning grid
(like nvblox's Mapper, which owns its layers and hands them to integrators).

The TSDF (Open3D) is touched by one thread only; the planning grid's updates take arrays and can
run on another (see services/mapper/service.py)."""

import numpy as np

from services.mapper.body_space import BodyParams, BodyTrail
from services.mapper.free_space import free_cells
from services.mapper.occupancy import PlanningGrid
from services.mapper.tsdf import TsdfMap, TsdfParams


def unique_block_keys(keys: np.ndarray) -> np.ndarray:
    """Distinct rows of (N, 3) int block keys; 1-D on packed int64s, ~10x faster than unique(axis=0)."""
    offset = np.int64(1 << 20)  # keys within +-2^20 blocks (+-200 km at 0.2 m) on each axis
    packed = ((keys[:, 0] + offset) << 42) | ((keys[:, 1] + offset) << 21) | (keys[:, 2] + offset)
    packed = np.unique(packed.astype(np.int64))
    mask = np.int64((1 << 21) - 1)
    return np.stack(
        [(packed >> 42) - offset, ((packed >> 21) & mask) - offset, (packed & mask) - offset], axis=1
    ).astype(np.int32)


class Mapper:
    def __init__(
        self,
        tsdf_params: TsdfParams,
        *,
        planning_cell_m: float,
        bounds_min_m,
        bounds_max_m,
        carve_rays_per_row: int = 80,
        unknown_is_occupied: bool = True,
        max_distance_m: float = 1.0,
        body: BodyParams | None = None,
    ) -> None:
        self.tsdf = TsdfMap(tsdf_params)
        self.grid = PlanningGrid(
            bounds_min_m=bounds_min_m,
            bounds_max_m=bounds_max_m,
            cell_size_m=planning_cell_m,
            tsdf_voxel_m=tsdf_params.voxel_size_m,
            block_resolution=tsdf_params.block_resolution,
            unknown_is_occupied=unknown_is_occupied,
            max_distance_m=max_distance_m,
        )
        self.carve_rays_per_row = carve_rays_per_row
        self.body_trail = BodyTrail(body or BodyParams())
        self.frames_integrated = 0
        self.last_block_keys = np.zeros((0, 3), np.int32)
        self._dirty_blocks: list[np.ndarray] = []

    def integrate_frame(
        self,
        depth: np.ndarray,
        depth_scale_per_m: float,
        camera_matrix: np.ndarray,
        world_from_camera: np.ndarray,
        *,
        color_rgb: np.ndarray | None = None,
    ) -> None:
        """Fuses one frame ((H, W) uint16 depth, optional (H, W, 3) uint8 colour) into the TSDF."""
        self.last_block_keys = self.tsdf.integrate(
            depth, depth_scale_per_m, camera_matrix, world_from_camera, color_rgb=color_rgb
        )
        self._dirty_blocks.append(self.last_block_keys)
        self.frames_integrated += 1

    def carve(
        self, depth: np.ndarray, depth_scale_per_m: float, camera_matrix: np.ndarray, world_from_camera: np.ndarray
    ) -> None:
        """Marks the free space a frame's rays crossed (planning grid only)."""
        cell = self.grid.cell_size_m
        depth_m = depth.astype(np.float32) / np.float32(depth_scale_per_m)
        self.grid.mark_free(
            free_cells(
                depth_m,
                camera_matrix,
                world_from_camera,
                origin_m=self.grid.origin_m,
                shape=self.grid.shape,
                cell_size_m=cell,
                stride_px=max(1, depth.shape[1] // self.carve_rays_per_row),
                step_m=0.7 * cell,
                stop_short_m=cell,
            )
        )

    def clear_body(self, world_from_camera: np.ndarray) -> None:
        """Marks the robot's body volume at this camera pose, and the trail since the last one, free
        (planning grid only; body_space.py says what that assumes)."""
        grid = self.grid
        cells = self.body_trail.swept_cells(
            world_from_camera, origin_m=grid.origin_m, shape=grid.shape, cell_size_m=grid.cell_size_m
        )
        grid.mark_cells_free(cells)

    def take_dirty_blocks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The voxels (copies) of the blocks fused since the last call, for grid.update_blocks."""
        keys = unique_block_keys(np.concatenate(self._dirty_blocks)) if self._dirty_blocks else np.zeros((0, 3), int)
        self._dirty_blocks.clear()
        return self.tsdf.block_voxels(keys)

    def update_grid(self) -> bool:
        """Brings the planning grid (states and distances) up to date now; False when nothing changed."""
        self.grid.update_blocks(*self.take_dirty_blocks())
        return self.grid.refresh() is not None
