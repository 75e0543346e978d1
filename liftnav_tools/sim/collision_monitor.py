"""The ground-truth monitor of a simulated robot: every moment the body comes closer
than its radius to the world's mesh, and the closest approach over the run; in a world with
people, the same against each person where they are at that moment (an upright cylinder of their
radius and height on the floor)."""

from dataclasses import dataclass, field

import numpy as np

from liftnav_tools.evaluation import SurfaceDistance


@dataclass
class Contact:
    started_s: float  # the run's clock when the body first came closer than r
    ended_s: float | None = None  # when it left again; None while it is still too close
    closest_m: float = np.inf  # the least surface distance of the body's centre meanwhile


def _record(contacts: list[Contact], distance_m: float, radius_m: float, clock_s: float) -> None:
    open_contact = contacts[-1] if contacts and contacts[-1].ended_s is None else None
    if distance_m < radius_m:
        if open_contact is None:
            open_contact = Contact(started_s=clock_s)
            contacts.append(open_contact)
        open_contact.closest_m = min(open_contact.closest_m, distance_m)
    elif open_contact is not None:
        open_contact.ended_s = clock_s


def person_distance_m(position_world_m: np.ndarray, people, clock_s: float, floor_z_m: float) -> float:
    """The least distance from a point to the people's cylinders at clock_s (inf with none)."""
    nearest = np.inf
    for person in people:
        away_m = float(np.linalg.norm(np.asarray(position_world_m[:2]) - person.position_at(clock_s)))
        sideways = away_m - person.radius_m
        above = float(position_world_m[2]) - (floor_z_m + person.height_m)
        nearest = min(nearest, float(np.hypot(max(sideways, 0.0), max(above, 0.0))))
    return nearest


@dataclass
class CollisionMonitor:
    surface: SurfaceDistance
    radius_m: float
    closest_m: float = np.inf
    contacts: list[Contact] = field(default_factory=list)
    people: list = field(default_factory=list)  # people.Walker
    floor_z_m: float = 0.0
    person_closest_m: float = np.inf
    person_contacts: list[Contact] = field(default_factory=list)

    def observe(self, position_world_m: np.ndarray, clock_s: float) -> float:
        """Records the body's centre at clock_s; returns its distance to the mesh."""
        distance_m = float(self.surface(np.asarray(position_world_m, np.float32)[None])[0])
        self.closest_m = min(self.closest_m, distance_m)
        _record(self.contacts, distance_m, self.radius_m, clock_s)
        if self.people:
            person_m = person_distance_m(position_world_m, self.people, clock_s, self.floor_z_m)
            self.person_closest_m = min(self.person_closest_m, person_m)
            _record(self.person_contacts, person_m, self.radius_m, clock_s)
        return distance_m

    def summary(self) -> dict:
        people = {
            "person_collisions": len(self.person_contacts),
            "person_closest_approach_m": None if np.isinf(self.person_closest_m) else round(self.person_closest_m, 4),
        }
        return {
            "gt_collisions": len(self.contacts),
            "gt_closest_approach_m": None if np.isinf(self.closest_m) else round(self.closest_m, 4),
            "gt_clearance_needed_m": self.radius_m,
            **(people if self.people else {}),
        }
