"""The mapper's compute device by name (MAPPER_DEVICE): `CPU:0`, or `CUDA:N` for a GPU. Open3D's
tensor API is the interface over both (the same VoxelBlockGrid code runs on either); this module
checks that the device named exists on this machine before any frame is fused, and says so in a
sentence when it does not."""

from dataclasses import dataclass
from typing import Literal

import open3d.core as o3c

from liftnav.service_runtime import Unusable


class DeviceUnavailable(Unusable):
    """The device named cannot be used on this machine."""


@dataclass(frozen=True)
class MapperDevice:
    name: str  # Open3D's spelling: CPU:0, CUDA:0
    kind: Literal["CPU", "GPU"]


def open_device(name: str) -> MapperDevice:
    kind, _, index = name.upper().partition(":")
    if kind == "CPU":
        return MapperDevice(name, "CPU")
    if kind != "CUDA" or not index.isdigit():
        raise DeviceUnavailable(f"MAPPER_DEVICE={name!r} names no device; use CPU:0 or CUDA:<index>")
    count = o3c.cuda.device_count() if o3c.cuda.is_available() else 0
    if int(index) >= count:
        raise DeviceUnavailable(
            f"MAPPER_DEVICE={name} asks for GPU {index}, but Open3D sees {count} CUDA device(s) here: "
            "run the mapper where its GPU is visible (docker-compose.yml reserves one) with a CUDA build "
            "of Open3D, or set MAPPER_DEVICE=CPU:0"
        )
    return MapperDevice(name, "GPU")
