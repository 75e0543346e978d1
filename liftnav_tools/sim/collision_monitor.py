"""The ground-truth monitor of a simulated robot: every moment the body comes closer
than its radius to the world's mesh, and the closest approach over the run."""

from dataclasses import dataclass, field

import numpy as np

from liftnav_tools.evaluation import SurfaceDistance


@dataclass
class Contact:
    started_s: float  # the run's clock when the body first came closer than r
    ended_s: float | None = None  # when it left again; None while it is still too close
    closest_m: float = np.inf  # the least surface distance of the body's centre meanwhile


@dataclass
class CollisionMonitor:
    surface: SurfaceDistance
    radius_m: float
    closest_m: float = np.inf
    contacts: list[Contact] = field(default_factory=list)

    def observe(self, position_world_m: np.ndarray, clock_s: float) -> float:
        """Records the body's centre at clock_s; returns its distance to the mesh."""
        distance_m = float(self.surface(np.asarray(position_world_m, np.float32)[None])[0])
        self.closest_m = min(self.closest_m, distance_m)
        open_contact = self.contacts[-1] if self.contacts and self.contacts[-1].ended_s is None else None
        if distance_m < self.radius_m:
            if open_contact is None:
                open_contact = Contact(started_s=clock_s)
                self.contacts.append(open_contact)
            open_contact.closest_m = min(open_contact.closest_m, distance_m)
        elif open_contact is not None:
            open_contact.ended_s = clock_s
        return distance_m

    def summary(self) -> dict:
        return {
            "gt_collisions": len(self.contacts),
            "gt_closest_approach_m": None if np.isinf(self.closest_m) else round(self.closest_m, 4),
            "gt_clearance_needed_m": self.radius_m,
        }
