"""The mapper's algorithm side: composes TSDF fusion, free-space carving and the planning grid
(like nvblox's Mapper, which owns its layers and hands them to integrators).

The TSDF (Open3D) is touched by one thread only; the planning grid's updates take arrays and can
run on another (see services/mapper/service.py)."""

import numpy as np

from services.mapper.body_space import BodyParams, BodyTrail
from services.mapper.free_space import free_cells, free_points
from services.mapper.occupancy import PlanningGrid
from services.mapper.tsdf import TsdfMap, TsdfParams, unique_rows


class Mapper:
    def __init__(
        self,
        tsdf_params: TsdfParams,
        *,
        planning_cell_m: float,
        bounds_min_m,
        bounds_max_m,
        carve_rays_per_row: int = 80,
        clear_rays_per_row: int = 40,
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
        self.carve_rays_per_row, self.clear_rays_per_row = carve_rays_per_row, clear_rays_per_row
        self._clear_passes = 0
        self.body_trail = BodyTrail(body or BodyParams())
        self.frames_integrated = 0
        self.last_block_keys = np.zeros((0, 3), np.int32)
        self._dirty_blocks: list[np.ndarray] = []

    @classmethod
    def from_settings(cls, settings) -> "Mapper":
        """The map MapperSettings describe, empty."""
        description = settings.robot_description()
        return cls(
            settings.tsdf_params(),
            planning_cell_m=settings.planning_cell_m,
            bounds_min_m=settings.bounds_min_m,
            bounds_max_m=settings.bounds_max_m,
            carve_rays_per_row=settings.carve_rays_per_row,
            clear_rays_per_row=settings.clear_rays_per_row,
            unknown_is_occupied=settings.unknown_is_occupied,
            max_distance_m=settings.max_distance_m,
            body=BodyParams(
                radius_m=description.body_clearing_radius_m,
                centre_in_camera_m=description.body_centre_in_camera_m,
                max_trail_step_m=settings.body_trail_max_step_m,
            ),
        )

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

    def seen_through_candidates(
        self, depth: np.ndarray, depth_scale_per_m: float, camera_matrix: np.ndarray, world_from_camera: np.ndarray
    ) -> np.ndarray:
        """Where a frame's rays crossed cells the planning grid holds occupied (planning grid only:
        the grid's thread may ask), sampled up to the band behind each ray's surface and one voxel
        more; for clear_seen_through to look at in the TSDF."""
        voxel = self.tsdf.params.voxel_size_m
        band_m = self.tsdf.params.trunc_voxel_multiplier * voxel
        depth_m = np.minimum(depth.astype(np.float32) / np.float32(depth_scale_per_m), self.tsdf.params.depth_max_m)
        stride_px = max(1, depth.shape[1] // self.clear_rays_per_row)
        self._clear_passes += 1  # each pass casts between the last ones' rays (the R2 sequence)
        offset_px = tuple(int((self._clear_passes * a) % 1.0 * stride_px) for a in (0.7548776662, 0.5698402910))
        points = free_points(depth_m, camera_matrix, world_from_camera, stride_px=stride_px, step_m=1.5 * voxel,
                             stop_short_m=band_m + 2 * voxel, offset_px=offset_px)  # fmt: skip
        cells, inside = self.grid.cell_index(points)  # only where the map holds something
        cells, points = cells[inside], points[inside]
        return points[self.grid.tsdf_occupied[cells[:, 0], cells[:, 1], cells[:, 2]]]

    def clear_seen_through(self, candidates: np.ndarray, camera_world_m: np.ndarray) -> int:
        """Clears from the TSDF what rays from camera_world_m saw through at the candidates (what
        stood there has gone: a person whose pixels were fused, a chair moved;
        tsdf.clear_seen_through); the planning grid follows on the next update. Returns the voxels
        cleared."""
        keys, cleared = self.tsdf.clear_seen_through(candidates, camera_world_m,
                                                     behind_m=self.tsdf.params.voxel_size_m / 2,
                                                     in_occupied_cells=True)  # fmt: skip
        if len(keys):
            self._dirty_blocks.append(keys)
        return cleared

    def clear_phantom(
        self, depth: np.ndarray, depth_scale_per_m: float, camera_matrix: np.ndarray, world_from_camera: np.ndarray
    ) -> int:
        """Unfuses what a frame's depth at these pixels (the rest 0) added: a person found only in a
        later frame (people.py, tsdf.unfuse); the planning grid follows on the next update.
        Returns the voxels cleared."""
        keys, cleared = self.tsdf.unfuse(depth, depth_scale_per_m, camera_matrix, world_from_camera)
        if len(keys):
            self._dirty_blocks.append(keys)
        return cleared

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
        keys = unique_rows(np.concatenate(self._dirty_blocks)) if self._dirty_blocks else np.zeros((0, 3), int)
        self._dirty_blocks.clear()
        return self.tsdf.block_voxels(keys)

    def update_grid(self) -> bool:
        """Brings the planning grid (states and distances) up to date now; False when nothing changed."""
        self.grid.update_blocks(*self.take_dirty_blocks())
        return self.grid.refresh() is not None
