"""Write a world as a dataset in the Replica (NICE-SLAM) layout, plus its ground truth.

DIR/results/frame000000.jpg     colour
DIR/results/depth000000.png     uint16 depth, metres = value / 6553.5 (Replica's scale)
DIR/results/instance000000.png  uint16 instance ids (our addition: the semantic camera)
DIR/traj.txt                    one world_from_camera 4x4 per line, row-major (OpenCV camera)
DIR/cam_params.json             {"camera": {"w", "h", "fx", "fy", "cx", "cy", "scale"}}
DIR/mesh.ply                    GT mesh, world frame, metres
DIR/objects.json                GT objects: id, label, aabb_min, aabb_max, centroid (metres)
DIR/instances.json              label of every instance id, structure included
DIR/triangle_instances.npy      the instance id of every triangle of mesh.ply

so the folder is also a world folder (mesh_world.py): `--world DIR` renders it again.
"""

import json
from pathlib import Path

import cv2
import numpy as np
import open3d as o3d
from tqdm import tqdm

from liftnav_tools.sim.camera_path import station_path
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.world import World

REPLICA_DEPTH_SCALE_PER_M = 6553.5


def export_world(
    world: World,
    out_dir: Path,
    *,
    n_frames: int | None = None,
    width_px: int = 320,
    height_px: int = 240,
    show_progress: bool = True,
) -> Path:
    out_dir = Path(out_dir)
    results = out_dir / "results"
    results.mkdir(parents=True, exist_ok=True)
    intrinsics = default_intrinsics(width_px, height_px)
    renderer = Renderer(world)
    poses = station_path(
        world.camera_stations, n_frames=n_frames or world.camera_frames, height_m=world.camera_height_m
    )
    lines = []
    for i, world_from_camera in enumerate(
        tqdm(poses, desc=f"rendering {world.name}", unit="frame", disable=not show_progress)
    ):
        frame = renderer.render(world_from_camera, intrinsics)
        cv2.imwrite(
            str(results / f"frame{i:06d}.jpg"),
            cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR),
            [cv2.IMWRITE_JPEG_QUALITY, 92],
        )
        depth = np.clip(np.round(frame.depth_m * REPLICA_DEPTH_SCALE_PER_M), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(results / f"depth{i:06d}.png"), depth)
        cv2.imwrite(str(results / f"instance{i:06d}.png"), frame.instance)
        lines.append(" ".join(f"{v:.9f}" for v in world_from_camera.reshape(-1)))
    (out_dir / "traj.txt").write_text("\n".join(lines) + "\n")
    camera = {
        "w": width_px,
        "h": height_px,
        "fx": intrinsics.fx_px,
        "fy": intrinsics.fy_px,
        "cx": intrinsics.cx_px,
        "cy": intrinsics.cy_px,
        "scale": REPLICA_DEPTH_SCALE_PER_M,
    }
    (out_dir / "cam_params.json").write_text(json.dumps({"camera": camera}, indent=2))
    o3d.io.write_triangle_mesh(str(out_dir / "mesh.ply"), world.legacy_mesh())
    np.save(out_dir / "triangle_instances.npy", world.mesh_arrays()[2])
    (out_dir / "objects.json").write_text(json.dumps(world.ground_truth(), indent=2))
    (out_dir / "instances.json").write_text(json.dumps({str(k): v for k, v in world.labels().items()}, indent=2))
    return out_dir
