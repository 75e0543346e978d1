"""A world folder as a user would bring one: an 8 x 6 m flat of two rooms joined by a 1 m
doorway, with furniture, made here from Open3D's primitives (not LiftNav's world code), written
as one mesh file with no instance ids, and its objects' boxes in objects.json in the mesh's own
frame. `up="y"` writes it the way most modelling tools export: y up (x, y, z) -> (x, z, -y).
"""

import json

import numpy as np
import open3d as o3d

SIZE_M = (8.0, 6.0, 2.6)
WALL_M = 0.1
DOOR_Y_M = (2.5, 3.5)  # the doorway in the partition at x = 4
LINTEL_Z_M = 2.1

# label, footprint (x0, y0, x1, y1), height: furniture as boxes on the floor
FURNITURE = [
    ("couch", (0.8, 0.4, 2.8, 1.3), 0.85),
    ("tv", (1.2, 5.84, 2.4, 5.9), None),  # on the wall, z 1.0..1.7
    ("potted plant", (0.3, 5.3, 0.7, 5.7), 1.1),
    ("bed", (5.6, 3.4, 7.6, 5.5), 0.6),
    ("chair", (6.9, 0.5, 7.35, 0.95), 0.9),
    ("refrigerator", (4.3, 0.1, 5.0, 0.8), 1.8),
]


def _box(lo, hi) -> o3d.geometry.TriangleMesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return o3d.geometry.TriangleMesh.create_box(*(hi - lo)).translate(lo)


def flat_z_up() -> tuple[o3d.geometry.TriangleMesh, list[dict]]:
    """(the mesh with z up, its objects with boxes in that frame)."""
    sx, sy, sz = SIZE_M
    t = WALL_M
    mesh = o3d.geometry.TriangleMesh()
    for lo, hi in [
        ((-t, -t, -t), (sx + t, sy + t, 0.0)),  # floor
        ((-t, -t, 0.0), (0.0, sy + t, sz)),  # outer walls
        ((sx, -t, 0.0), (sx + t, sy + t, sz)),
        ((0.0, -t, 0.0), (sx, 0.0, sz)),
        ((0.0, sy, 0.0), (sx, sy + t, sz)),
        ((3.95, 0.0, 0.0), (4.05, DOOR_Y_M[0], sz)),  # the partition with its doorway
        ((3.95, DOOR_Y_M[1], 0.0), (4.05, sy, sz)),
        ((3.95, DOOR_Y_M[0], LINTEL_Z_M), (4.05, DOOR_Y_M[1], sz)),
    ]:  # no ceiling: many exported models have none
        mesh += _box(lo, hi)
    objects = []
    for i, (label, (x0, y0, x1, y1), height) in enumerate(FURNITURE):
        z0, z1 = (1.0, 1.7) if height is None else (0.0, height)
        if label == "potted plant":  # a pot and a round crown
            part = _box((x0 + 0.1, y0 + 0.1, 0.0), (x1 - 0.1, y1 - 0.1, 0.4))
            part += o3d.geometry.TriangleMesh.create_sphere(0.2).translate(((x0 + x1) / 2, (y0 + y1) / 2, 0.8))
        else:
            part = _box((x0, y0, z0), (x1, y1, z1))
        mesh += part
        lo, hi = part.get_min_bound(), part.get_max_bound()
        objects.append({"id": 100 + i, "label": label, "aabb_min": lo.tolist(), "aabb_max": hi.tolist()})
    mesh.compute_vertex_normals()
    return mesh, objects


Y_UP_FROM_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, y, z) -> (x, z, -y)


def write_world_folder(folder, *, up: str = "z", suffix: str = ".ply"):
    """Writes mesh<suffix> and objects.json (and world.json when up is not z); returns the
    objects as the test knows them, z up."""
    folder.mkdir(parents=True, exist_ok=True)
    mesh, objects = flat_z_up()
    written = objects
    if up == "y":
        mesh.rotate(Y_UP_FROM_Z_UP, center=(0.0, 0.0, 0.0))
        written = []
        for obj in objects:
            corners = np.array([obj["aabb_min"], obj["aabb_max"]]) @ Y_UP_FROM_Z_UP.T
            written.append(obj | {"aabb_min": corners.min(0).tolist(), "aabb_max": corners.max(0).tolist()})
        (folder / "world.json").write_text(json.dumps({"up_axis": "y"}))
    o3d.io.write_triangle_mesh(str(folder / f"mesh{suffix}"), mesh)
    (folder / "objects.json").write_text(json.dumps(written, indent=1))
    return objects
