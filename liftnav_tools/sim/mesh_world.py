"""A world folder: a user's mesh, and what is in it, as a world wherever a world name is accepted.

DIR/mesh.ply                 the mesh, metres: any one `mesh.*` Open3D reads (.ply, .obj, .glb, ...)
DIR/objects.json             optional: [{"id", "label", "aabb_min", "aabb_max"}, ...] in the mesh's
                             frame: what `liftnav world export` writes
DIR/triangle_instances.npy   optional: (T,) integer instance id of every triangle of the mesh
DIR/instances.json           optional: {"id": "label"} for those ids, structure included
DIR/world.json               optional: {"up_axis": "y", "name": ..., "camera_stations": [[x, y, r]],
                             "camera_frames": N}

Without per-triangle ids, a triangle whose three corners lie inside an object's box (1 cm of
slack) is that object's (the smallest box when several hold it); every other triangle is
structure (floor, walls: not a goal). A mesh whose up axis is not z is turned so that it is,
keeping its origin; the boxes are read in the mesh's own frame. Camera stations come from
world.json, or are placed on the mesh so that the camera path sees every room (stations.py).
"""

import hashlib
import json
import logging
from pathlib import Path

import numpy as np
import open3d as o3d

from liftnav_tools.gravity import z_up_from_axis
from liftnav_tools.sim.stations import CAMERA_ABOVE_FLOOR_M, floor_height_m, mesh_scene
from liftnav_tools.sim.world import Part, World, WorldObject

log = logging.getLogger(__name__)

STRUCTURE_LABELS = frozenset({"floor", "wall", "ceiling", "structure"})
BOX_SLACK_M = 0.01
MESH_SUFFIXES = (".ply", ".obj", ".glb", ".gltf", ".off", ".stl")


def is_world_folder(name: str) -> bool:
    return Path(name).is_dir()


def mesh_file(folder: Path) -> Path:
    found = sorted(p for p in folder.glob("mesh.*") if p.suffix.lower() in MESH_SUFFIXES)
    if not found:
        raise ValueError(
            f"world folder {folder} has no mesh: put the mesh in it as mesh.ply (or mesh.obj, mesh.glb, ...)"
        )
    if len(found) > 1:
        raise ValueError(f"world folder {folder} has several meshes ({', '.join(p.name for p in found)}): keep one")
    return found[0]


def _read_json(path: Path, what: str):
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path} ({what}) is not readable JSON: {error}") from None


def _read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """vertices (V, 3), triangles (T, 3), vertex colours (V, 3) in 0..1 or None."""
    mesh = o3d.io.read_triangle_mesh(str(path), enable_post_processing=False)
    vertices, triangles = np.asarray(mesh.vertices, float), np.asarray(mesh.triangles, np.int64)
    if not len(triangles):
        raise ValueError(f"{path} holds no triangles Open3D can read")
    colours = np.asarray(mesh.vertex_colors, float) if mesh.has_vertex_colors() else None
    return vertices, triangles, colours


def _instances_by_box(vertices, triangles, objects: list[dict]) -> np.ndarray:
    """(T,) id per triangle: the smallest box that holds all three corners, 0 where none does."""
    ids = np.zeros(len(triangles), np.int64)
    corners = vertices[triangles]  # (T, 3, 3)
    volume = [float(np.prod(np.asarray(o["aabb_max"]) - np.asarray(o["aabb_min"]))) for o in objects]
    for index in np.argsort(volume)[::-1]:  # largest first, so a smaller box overwrites it
        obj = objects[index]
        lo = np.asarray(obj["aabb_min"], float) - BOX_SLACK_M
        hi = np.asarray(obj["aabb_max"], float) + BOX_SLACK_M
        inside = np.all((corners >= lo) & (corners <= hi), axis=(1, 2))
        ids[inside] = obj["id"]
    return ids


def _checked_objects(entries, path: Path) -> list[dict]:
    if not isinstance(entries, list):
        raise ValueError(f"{path} must hold a list of objects (id, label, aabb_min, aabb_max)")
    objects = []
    for n, entry in enumerate(entries):
        try:
            obj = {
                "id": int(entry["id"]),
                "label": str(entry["label"]),
                "aabb_min": [float(v) for v in entry["aabb_min"]],
                "aabb_max": [float(v) for v in entry["aabb_max"]],
            }
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{path}: entry {n} needs id, label, aabb_min [x, y, z] and aabb_max [x, y, z]") from None
        if obj["id"] <= 0 or len(obj["aabb_min"]) != 3 or len(obj["aabb_max"]) != 3:
            raise ValueError(f"{path}: entry {n} needs an id of at least 1 and three-value aabb_min and aabb_max")
        objects.append(obj)
    if len({o["id"] for o in objects}) != len(objects):
        raise ValueError(f"{path}: two objects share an id")
    return objects


def _colour(label: str, vertex_colours, triangle_vertices) -> tuple[int, int, int]:
    if vertex_colours is not None:
        return tuple(int(c) for c in np.round(vertex_colours[triangle_vertices].reshape(-1, 3).mean(0) * 255))
    digest = hashlib.sha256(label.encode()).digest()
    return (80 + digest[0] % 160, 80 + digest[1] % 160, 80 + digest[2] % 160)


def load_world_folder(folder, *, up_axis: str | None = None) -> World:
    """The world in a folder (see the module's docstring); up_axis overrides world.json's."""
    folder = Path(folder)
    settings = _read_json(folder / "world.json", "world settings") if (folder / "world.json").exists() else {}
    up = up_axis or settings.get("up_axis", "z")
    mesh_path = mesh_file(folder)
    vertices, triangles, colours = _read_mesh(mesh_path)
    objects_path, ids_path, labels_path = (
        folder / "objects.json",
        folder / "triangle_instances.npy",
        folder / "instances.json",
    )
    objects = _checked_objects(_read_json(objects_path, "objects"), objects_path) if objects_path.exists() else []
    labels = {o["id"]: o["label"] for o in objects}
    if labels_path.exists():
        labels = {int(k): str(v) for k, v in _read_json(labels_path, "instance labels").items()} | labels
    if ids_path.exists():
        ids = np.load(ids_path).astype(np.int64).reshape(-1)
        if len(ids) != len(triangles):
            raise ValueError(f"{ids_path} has {len(ids)} ids for the {len(triangles)} triangles of {mesh_path.name}")
        how = "per-triangle ids"
    elif objects:
        ids = _instances_by_box(vertices, triangles, objects)
        how = f"the boxes of {objects_path.name}"
    else:
        ids = np.zeros(len(triangles), np.int64)
        how = "nothing (no objects.json): the whole mesh is structure, no object to go to"
        log.warning("world folder %s: %s", folder, how)
    structure_id = max([0, *labels, int(ids.max())]) + 1
    if structure_id > np.iinfo(np.uint16).max:  # instance images are uint16
        raise ValueError(f"world folder {folder}: instance ids must stay below 65535 (the largest: {structure_id - 1})")
    ids = np.where(ids > 0, ids, structure_id)
    goal_ids = (
        {o["id"] for o in objects} if objects else {i for i, label in labels.items() if label not in STRUCTURE_LABELS}
    )
    zup_from_mesh = z_up_from_axis(up)[:3, :3]
    vertices_zup = vertices @ zup_from_mesh.T
    world_objects = []
    for instance in np.unique(ids):
        mine = triangles[ids == instance]
        used, local = np.unique(mine, return_inverse=True)
        label = labels.get(int(instance), "structure")
        part = Part(vertices_zup[used], local.reshape(-1, 3).astype(np.int32))
        is_structure = int(instance) not in goal_ids
        world_objects.append(WorldObject(int(instance), label, [part], _colour(label, colours, mine), is_structure))
    missing = sorted({o["id"] for o in objects} - {int(i) for i in np.unique(ids)})
    if missing:
        named = ", ".join(f"{i} ({labels[i]})" for i in missing)
        raise ValueError(
            f"{objects_path}: no triangle of {mesh_path.name} lies inside the box of object {named}; are the boxes "
            f"in the mesh's frame (up axis {up!r}) and in metres?"
        )
    lo, hi = vertices_zup.min(axis=0), vertices_zup.max(axis=0)
    floor = floor_height_m(mesh_scene(vertices_zup, triangles), lo, hi)
    camera_height = min(floor + CAMERA_ABOVE_FLOOR_M, hi[2] - 0.3)
    name = str(settings.get("name", folder.resolve().name))
    log.info(
        "world folder %s: %d triangles from %s, up axis %s, %d objects from %s, floor at z=%.2f m",
        folder,
        len(triangles),
        mesh_path.name,
        up,
        len(goal_ids),
        how,
        floor,
    )
    return World(
        name,
        tuple(float(v) for v in hi - lo),
        world_objects,
        camera_stations=[tuple(float(v) for v in s) for s in settings.get("camera_stations", [])],
        camera_frames=int(settings.get("camera_frames", 120)),
        origin_m=tuple(float(v) for v in lo),
        camera_height_m=float(camera_height),
    )
