"""RGB, z-depth and instance masks of a world, rendered by ray casting (Open3D RaycastingScene):
each object's colour, shaded by |n.d| and modulated by its procedural texture (textures.py). The
people who walk through it (people.py) are cast in a scene of their own, built for the time of
each frame, and the nearer hit wins."""

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import open3d.core as o3c

from liftnav.geometry import invert_rigid
from liftnav.messages import CameraIntrinsics
from liftnav_tools.sim.people import people_mesh
from liftnav_tools.sim.textures import textured_rgb
from liftnav_tools.sim.world import World


@dataclass
class RenderedFrame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_m: np.ndarray  # (H, W) float32 z-depth, 0 where no surface
    instance: np.ndarray  # (H, W) uint16 instance ids, 0 where no surface


def default_intrinsics(width_px: int = 320, height_px: int = 240, hfov_rad: float = np.deg2rad(75)) -> CameraIntrinsics:
    return CameraIntrinsics.pinhole(width_px, height_px, hfov_rad)


class Renderer:
    def __init__(self, world: World) -> None:
        vertices, triangles, self._triangle_instance = world.mesh_arrays()
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3c.Tensor(vertices), o3c.Tensor(triangles))
        self._people, self._floor_z_m = world.people, float(world.bounds_m()[0][2])
        self._palette = np.zeros((max([int(self._triangle_instance.max()), *(w.id for w in self._people)]) + 1, 3),
                                 np.float32)  # fmt: skip
        for obj in world.objects:
            self._palette[obj.id] = obj.color_rgb
        for walker in self._people:
            self._palette[walker.id] = walker.color_rgb()
        self._labels = world.labels()

    def _cast(self, rays, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t_hit, instance, normals) of the nearest surface along each ray, people included."""
        hit = self._scene.cast_rays(rays)
        t_hit, triangle = hit["t_hit"].numpy(), hit["primitive_ids"].numpy()
        valid = np.isfinite(t_hit)
        instance = np.where(valid, self._triangle_instance[np.where(valid, triangle, 0)], 0).astype(np.uint16)
        normals = hit["primitive_normals"].numpy()
        if self._people:
            vertices, triangles, people_instance = people_mesh(self._people, time_s, self._floor_z_m)
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3c.Tensor(vertices), o3c.Tensor(triangles))
            person = scene.cast_rays(rays)
            t_person = person["t_hit"].numpy()
            nearer = np.isfinite(t_person) & ~(t_person >= t_hit)
            t_hit = np.where(nearer, t_person, t_hit)
            hit_triangle = np.where(nearer, person["primitive_ids"].numpy(), 0)
            instance = np.where(nearer, people_instance[hit_triangle], instance).astype(np.uint16)
            normals = np.where(nearer[..., None], person["primitive_normals"].numpy(), normals)
        return t_hit, instance, normals

    def render(self, world_from_camera: np.ndarray, intrinsics: CameraIntrinsics, time_s: float = 0.0) -> RenderedFrame:
        """The view from world_from_camera at time_s (seconds since the world started: where its
        people are)."""
        rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            o3c.Tensor(intrinsics.matrix()),
            o3c.Tensor(invert_rigid(world_from_camera)),
            intrinsics.width_px,
            intrinsics.height_px,
        )
        t_hit, instance, normals = self._cast(rays, time_s)
        valid = np.isfinite(t_hit)
        directions = rays.numpy()[..., 3:]
        # Pinhole rays have unit z in the camera frame, so t_hit is the z-depth... in world units
        # only after projecting onto the optical axis, which handles any ray scaling.
        forward = world_from_camera[:3, 2]
        depth_m = np.where(valid, t_hit * (directions @ forward), 0.0).astype(np.float32)
        unit_dirs = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
        shade = 0.35 + 0.65 * np.abs(np.sum(normals * unit_dirs, axis=-1))
        rgb = self._palette[instance] * np.where(valid, shade, 0.0)[..., None]
        origins, hits = rays.numpy()[..., :3][valid], t_hit[valid][:, None]
        rgb[valid] = textured_rgb(rgb[valid], self._labels, instance[valid], origins + hits * directions[valid],
                                  normals[valid])  # fmt: skip
        return RenderedFrame(np.clip(rgb, 0, 255).astype(np.uint8), depth_m, instance)
