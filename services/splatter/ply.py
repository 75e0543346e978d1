"""Gaussians in the standard 3DGS `.ply` layout (Kerbl et al.'s, read by common splat viewers):
binary little-endian float vertices x, y, z, nx, ny, nz, f_dc_0..2, opacity (a logit),
scale_0..2 (logs), rot_0..3 (w, x, y, z, not normalised), in that order. Degree-0 colour: no
f_rest_* properties (viewers read the degree from their count).

The header is written here because Open3D writes custom properties in its own order; reading
goes through Open3D, which knows the layout: it groups f_dc, scale and rot, and hands scale
activated (exp), opacity and f_dc as stored.
"""

from pathlib import Path

import numpy as np
import torch

from services.splatter.gaussians import Gaussians

PROPERTIES = ("x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
              "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3")  # fmt: skip


def ply_bytes(gaussians: Gaussians) -> bytes:
    """The whole .ply file: header and binary little-endian vertices."""
    columns = [
        gaussians.means,
        torch.zeros_like(gaussians.means),
        gaussians.sh_dc,
        gaussians.opacity_logits[:, None],
        gaussians.log_scales,
        gaussians.quaternions,
    ]
    data = torch.cat([c.detach().to("cpu", torch.float32) for c in columns], dim=1).numpy()
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(data)}"]
    header += [f"property float {name}" for name in PROPERTIES] + ["end_header"]
    return ("\n".join(header) + "\n").encode("ascii") + np.ascontiguousarray(data, "<f4").tobytes()


def save_ply(gaussians: Gaussians, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(ply_bytes(gaussians))
    return path


def load_ply(path, *, device: str = "cpu") -> Gaussians:
    """Gaussians from a 3DGS .ply (any property order, extra f_rest_* ignored); ValueError with a
    sentence when it is not one."""
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(path))
    point = cloud.point
    missing = [name for name in ("positions", "f_dc", "opacity", "scale", "rot") if name not in point]
    if missing:
        raise ValueError(f"{path} is not a 3DGS splat: it has no {', '.join(missing)} (needs {', '.join(PROPERTIES)})")

    def tensor(name: str, columns: int) -> torch.Tensor:
        values = point[name].numpy().astype(np.float32).reshape(-1, columns)
        return torch.tensor(values, device=device)

    return Gaussians(
        means=tensor("positions", 3),
        log_scales=torch.log(tensor("scale", 3)),  # Open3D applies exp on reading
        quaternions=tensor("rot", 4),
        opacity_logits=tensor("opacity", 1)[:, 0],
        sh_dc=tensor("f_dc", 3),
    )
