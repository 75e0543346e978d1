"""Changes to a simulated robot's world while it runs (replanning is tested by them): a
box dropped somewhere, an object moved. Given as JSON, in a script (`liftnav sim robot --script
FILE`: a list of edits, each with `at_s`, seconds of the robot's clock) or one by one over the bus
(the robot's `sim/edit` queryable):

    {"at_s": 4.0, "add_box": {"center_world_m": [2.0, 2.5, 1.4], "size_m": [0.4, 0.4, 0.4]}}
    {"at_s": 6.0, "move_object": {"label": "tv", "by_m": [0.8, 0.0, 0.0]}}   (or "id": 12)
    {"at_s": 9.0, "remove_object": {"label": "tv"}}

A box is structure (an obstacle, no object class); a moved object keeps its id and label.
"""

import json
from copy import deepcopy
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, Field, ValidationError, model_validator

from liftnav.messages import Vec3
from liftnav_tools.sim.world import World, WorldObject, box

Side = Annotated[float, Field(gt=0, le=10)]
Size3 = tuple[Side, Side, Side]
BOX_COLOR_RGB = (176, 132, 84)  # cardboard


class AddBox(BaseModel, extra="forbid"):
    center_world_m: Vec3
    size_m: Size3


class ObjectName(BaseModel, extra="forbid"):
    id: int | None = None
    label: str | None = None

    @model_validator(mode="after")
    def _one_name(self) -> "ObjectName":
        if (self.id is None) == (self.label is None):
            raise ValueError("name the object by id or by label, one of them")
        return self


class MoveObject(ObjectName):
    by_m: Vec3


class RemoveObject(ObjectName):
    pass


class WorldEdit(BaseModel, extra="forbid"):
    at_s: Annotated[float, Field(ge=0)] = 0.0
    add_box: AddBox | None = None
    move_object: MoveObject | None = None
    remove_object: RemoveObject | None = None

    @model_validator(mode="after")
    def _one_edit(self) -> "WorldEdit":
        if sum(e is not None for e in (self.add_box, self.move_object, self.remove_object)) != 1:
            raise ValueError("an edit is add_box, move_object or remove_object, one of them")
        return self


def parse_edit(payload: bytes | str) -> WorldEdit:
    """One edit from JSON; ValueError with what is wrong."""
    try:
        return WorldEdit.model_validate_json(payload)
    except ValidationError as exc:
        raise ValueError(f"not a world edit: {exc.errors()[0]['loc']}: {exc.errors()[0]['msg']}") from None


def load_script(path: Path) -> list[WorldEdit]:
    """A script's edits, in time order; ValueError naming the file and the edit that is wrong."""
    try:
        entries = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read the world script {path}: {exc}") from None
    if not isinstance(entries, list):
        raise ValueError(f"the world script {path} must hold a JSON list of edits")
    edits = []
    for index, entry in enumerate(entries):
        try:
            edits.append(parse_edit(json.dumps(entry)))
        except ValueError as exc:
            raise ValueError(f"{path}, edit {index}: {exc}") from None
    return sorted(edits, key=lambda edit: edit.at_s)


def apply_edit(world: World, edit: WorldEdit) -> tuple[World, int]:
    """(the world after the edit, the id of the object it added, moved or removed); ValueError for
    an object that is not there."""
    world = deepcopy(world)
    if edit.add_box is not None:
        half = [s / 2 for s in edit.add_box.size_m]
        low = [c - h for c, h in zip(edit.add_box.center_world_m, half)]
        high = [c + h for c, h in zip(edit.add_box.center_world_m, half)]
        new_id = max((o.id for o in world.objects), default=0) + 1
        world.objects.append(WorldObject(new_id, "box", [box(low, high)], BOX_COLOR_RGB, is_structure=True))
        return world, new_id
    name = edit.move_object or edit.remove_object
    matches = [o for o in world.objects if (o.id == name.id if name.id is not None else o.label == name.label)]
    if not matches:
        names = ", ".join(sorted({o.label for o in world.furniture()}))
        what = "move" if edit.move_object else "remove"
        raise ValueError(f"the world {world.name} has no object {name.id or name.label!r} to {what}; it holds {names}")
    changed = matches[0]
    if edit.remove_object is not None:
        world.objects.remove(changed)
        return world, changed.id
    for part in changed.parts:
        part.vertices = part.vertices + edit.move_object.by_m
    return world, changed.id
