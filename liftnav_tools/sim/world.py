"""A synthetic world: static triangle meshes, each triangle tagged with its instance.

Instance 0 is never used; structure (floor, walls, ceiling) and furniture get ids from 1.
World frame: z up, metres. Built-in worlds span [0, size_m]; a mesh folder's world
(mesh_world.py) keeps the mesh's own frame and spans [origin_m, origin_m + size_m].
"""

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d


@dataclass
class Part:
    vertices: np.ndarray  # (V, 3) float64, world frame, metres
    triangles: np.ndarray  # (T, 3) int32


def box(aabb_min, aabb_max) -> Part:
    aabb_min, aabb_max = np.asarray(aabb_min, float), np.asarray(aabb_max, float)
    size = aabb_max - aabb_min
    if np.any(size <= 0):
        raise ValueError(f"box {aabb_min}..{aabb_max} has no volume")
    mesh = o3d.geometry.TriangleMesh.create_box(*size).translate(aabb_min)
    return Part(np.asarray(mesh.vertices), np.asarray(mesh.triangles, np.int32))


def cylinder(center_bottom, radius_m: float, height_m: float, resolution: int = 16) -> Part:
    mesh = o3d.geometry.TriangleMesh.create_cylinder(radius=radius_m, height=height_m, resolution=resolution)
    mesh.translate(np.asarray(center_bottom, float) + [0.0, 0.0, height_m / 2])
    return Part(np.asarray(mesh.vertices), np.asarray(mesh.triangles, np.int32))


def sphere(center, radius_m: float, resolution: int = 12) -> Part:
    mesh = o3d.geometry.TriangleMesh.create_sphere(radius=radius_m, resolution=resolution)
    mesh.translate(np.asarray(center, float))
    return Part(np.asarray(mesh.vertices), np.asarray(mesh.triangles, np.int32))


@dataclass
class WorldObject:
    id: int
    label: str
    parts: list[Part]
    color_rgb: tuple[int, int, int]
    is_structure: bool = False  # floor, wall, ceiling: not an object to navigate to

    def vertices(self) -> np.ndarray:
        return np.concatenate([p.vertices for p in self.parts])

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        v = self.vertices()
        return v.min(axis=0), v.max(axis=0)


FRAMES_PER_STATION = 60


@dataclass
class World:
    name: str
    size_m: tuple[float, float, float]  # the world spans [origin_m, origin_m + size_m] on each axis
    objects: list[WorldObject] = field(default_factory=list)
    # (x, y, orbit radius), m; when none are given, stations.py places them so that every free
    # region is seen (one per room or corridor, found on the mesh)
    camera_stations: list[tuple[float, float, float]] = field(default_factory=list)
    camera_frames: int = 120  # frames rendered by default
    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    camera_height_m: float = 1.4  # world z of the camera path
    people: list = field(default_factory=list)  # people.Walker: they walk through it (not in its static mesh)
    changes: list = field(default_factory=list)  # scripted_changes.ScriptedChange: the room changing as it runs

    def __post_init__(self) -> None:
        if not self.camera_stations:
            from liftnav_tools.sim.stations import place_stations

            self.camera_stations = place_stations(self).stations
            self.camera_frames = max(self.camera_frames, FRAMES_PER_STATION * len(self.camera_stations))

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """The world's box (lo, hi), world frame."""
        lo = np.asarray(self.origin_m, float)
        return lo, lo + np.asarray(self.size_m, float)

    def fingerprint(self) -> str:
        """A short hash of the geometry and the camera path, so caches notice a changed world."""
        import hashlib

        vertices, triangles, instance = self.mesh_arrays()
        digest = hashlib.sha256()
        for array in (vertices.round(5), triangles, instance, np.asarray(self.camera_stations, float).round(5)):
            digest.update(np.ascontiguousarray(array).tobytes())
        from liftnav_tools.sim.camera_path import CAMERA_PATH_VERSION
        from liftnav_tools.sim.textures import TEXTURE_VERSION

        digest.update(f"{self.camera_frames} {CAMERA_PATH_VERSION} textures {TEXTURE_VERSION}".encode())
        if self.camera_height_m != 1.4:  # (so that the built-in worlds' caches stay valid)
            digest.update(f"{self.camera_height_m:.4f}".encode())
        if self.people:
            digest.update(repr(self.people).encode())
        if self.changes:
            digest.update(repr(self.changes).encode())
        return digest.hexdigest()[:10]

    def mesh_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """vertices (V, 3) float32, triangles (T, 3) uint32, triangle instance ids (T,) uint16."""
        vertices, triangles, instance = [], [], []
        offset = 0
        for obj in self.objects:
            for part in obj.parts:
                vertices.append(part.vertices)
                triangles.append(part.triangles + offset)
                instance.append(np.full(len(part.triangles), obj.id, np.uint16))
                offset += len(part.vertices)
        return (
            np.concatenate(vertices).astype(np.float32),
            np.concatenate(triangles).astype(np.uint32),
            np.concatenate(instance),
        )

    def legacy_mesh(self) -> o3d.geometry.TriangleMesh:
        vertices, triangles, instance = self.mesh_arrays()
        mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(vertices.astype(np.float64)),
            o3d.utility.Vector3iVector(triangles.astype(np.int32)),
        )
        colors = np.zeros((len(vertices), 3))
        by_id = {o.id: o for o in self.objects}
        for tri, inst in zip(triangles, instance):
            colors[tri] = np.asarray(by_id[int(inst)].color_rgb) / 255.0
        mesh.vertex_colors = o3d.utility.Vector3dVector(colors)
        mesh.compute_vertex_normals()
        return mesh

    def furniture(self) -> list[WorldObject]:
        return [o for o in self.objects if not o.is_structure]

    def labels(self) -> dict[int, str]:
        """Every instance id's label: the objects', structure included, and the people's."""
        from liftnav_tools.sim.people import PERSON_LABEL

        return {o.id: o.label for o in self.objects} | {w.id: PERSON_LABEL for w in self.people}

    def ground_truth(self) -> list[dict]:
        """objects.json entries: id, label, aabb_min, aabb_max, centroid (the box centre), metres."""
        entries = []
        for obj in self.furniture():
            lo, hi = obj.aabb()
            entries.append(
                {
                    "id": obj.id,
                    "label": obj.label,
                    "aabb_min": lo.round(4).tolist(),
                    "aabb_max": hi.round(4).tolist(),
                    "centroid": ((lo + hi) / 2).round(4).tolist(),
                }
            )
        return entries


def room_structure(size_m: tuple[float, float, float], first_id: int = 1, wall_m: float = 0.1) -> list[WorldObject]:
    """Floor, ceiling and four walls enclosing [0, size]^3, each its own instance."""
    sx, sy, sz = size_m
    t = wall_m
    slabs = [
        ("floor", (-t, -t, -t), (sx + t, sy + t, 0.0), (150, 120, 90)),
        ("ceiling", (-t, -t, sz), (sx + t, sy + t, sz + t), (235, 235, 230)),
        ("wall", (-t, -t, 0.0), (0.0, sy + t, sz), (210, 200, 180)),
        ("wall", (sx, -t, 0.0), (sx + t, sy + t, sz), (200, 205, 185)),
        ("wall", (0.0, -t, 0.0), (sx, 0.0, sz), (215, 195, 175)),
        ("wall", (0.0, sy, 0.0), (sx, sy + t, sz), (205, 210, 190)),
    ]
    return [
        WorldObject(first_id + i, label, [box(lo, hi)], color, is_structure=True)
        for i, (label, lo, hi, color) in enumerate(slabs)
    ]
