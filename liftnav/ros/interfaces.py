"""ROS 2 action types from their .action files, as rosidl makes them, and their type hashes.

rosidl turns `pkg/action/Name.action` (goal, result and feedback, split by `---`) into the
messages Name_Goal, Name_Result, Name_Feedback, Name_FeedbackMessage (goal_id, feedback), the
services Name_SendGoal (goal_id, goal -> accepted, stamp) and Name_GetResult (goal_id -> status,
result), each with its _Request, _Response and _Event (service_msgs' ServiceEventInfo, request and
response as sequences of at most one), and the action type itself, whose fields are the six parts
(rosidl_generator_type_description). Each gets a RIHS01 hash: the SHA-256 of its type description
(its fields and every type it references, sorted by name) as rosidl's JSON, default values and
constants left out. rmw_zenoh puts the services' and topics' hashes in their keys.

rosbags parses the .msg parts and computes RIHS01 for messages; its hash of a `char` field differs
from rosidl's (rosidl reads a .msg `char` as uint8: service_msgs/ServiceEventInfo's client_gid), so
the hash is computed here, from rosbags' field definitions.
"""

import json
from dataclasses import dataclass
from functools import cached_property
from hashlib import sha256
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import TIDMAP, Typestore

NAVIGATE_TO_OBJECT_FILE = Path(__file__).resolve().parents[2] / "ros/liftnav_interfaces/action/NavigateToObject.action"
NAVIGATE_TO_OBJECT = "liftnav_interfaces/action/NavigateToObject"

_NAME, _ARRAY, _SEQUENCE = 2, 3, 4  # rosbags' Nodetype values
_FIELD_TYPE = TIDMAP | {"char": TIDMAP["uint8"]}  # rosidl's .msg `char` is uint8
_NESTED, _ARRAY_OFFSET, _BOUNDED_OFFSET, _UNBOUNDED_OFFSET = 1, 48, 96, 144


def rihs01(store: Typestore, typename: str) -> str:
    """rosidl's RIHS01 type hash of a type the store holds."""
    referenced: dict[str, dict] = {}

    def field(name: str, desc) -> dict:
        offset, capacity, string_capacity, nested = 0, 0, 0, ""
        kind, rest = desc
        if kind == _ARRAY:
            (kind, rest), capacity, offset = rest[0], rest[1], _ARRAY_OFFSET
        elif kind == _SEQUENCE:
            (kind, rest), capacity = rest[0], rest[1]
            offset = _BOUNDED_OFFSET if capacity else _UNBOUNDED_OFFSET
        if kind == _NAME:
            type_id, nested = offset + _NESTED, rest
            describe(rest)
        elif rest[0] == "string" and rest[1]:
            type_id, string_capacity = offset + _FIELD_TYPE["bounded_string"], rest[1]
        else:
            type_id = offset + _FIELD_TYPE[rest[0]]
        return {
            "name": name,
            "type": {
                "type_id": type_id,
                "capacity": capacity,
                "string_capacity": string_capacity,
                "nested_type_name": nested,
            },
        }

    def describe(name: str) -> dict:
        if name not in referenced:
            fields = store.fielddefs[name][1] or [("structure_needs_at_least_one_member", (1, ("uint8", 0)))]
            referenced[name] = {"type_name": name, "fields": []}
            referenced[name]["fields"] = [field(n, d) for n, d in fields]
        return referenced[name]

    top = describe(typename)
    description = {
        "type_description": top,
        "referenced_type_descriptions": [d for n, d in sorted(referenced.items()) if n != typename],
    }
    return "RIHS01_" + sha256(json.dumps(description).encode()).hexdigest()


def _nested(typename: str):
    return (_NAME, typename)


def _at_most_one(typename: str):
    return (_SEQUENCE, ((_NAME, typename), 1))


def _service(name: str, request: list, response: list) -> dict:
    """A service's request, response and event messages and the service type (rosidl's)."""
    return {
        f"{name}_Request": ([], request),
        f"{name}_Response": ([], response),
        f"{name}_Event": (
            [],
            [
                ("info", _nested("service_msgs/msg/ServiceEventInfo")),
                ("request", _at_most_one(f"{name}_Request")),
                ("response", _at_most_one(f"{name}_Response")),
            ],
        ),
        name: (
            [],
            [
                ("request_message", _nested(f"{name}_Request")),
                ("response_message", _nested(f"{name}_Response")),
                ("event_message", _nested(f"{name}_Event")),
            ],
        ),
    }


def action_types(typename: str, text: str) -> dict:
    """rosbags type definitions of every type rosidl makes of the action `pkg/action/Name`'s .action text."""
    parts = _split(text)
    if len(parts) != 3:
        raise ValueError(f"{typename}: an .action has a goal, a result and a feedback split by '---', not {len(parts)}")
    types = {}
    for part, suffix in zip(parts, ("Goal", "Result", "Feedback")):
        types |= get_types_from_msg(part, f"{typename}_{suffix}")
    uuid = _nested("unique_identifier_msgs/msg/UUID")
    types |= _service(
        f"{typename}_SendGoal",
        [("goal_id", uuid), ("goal", _nested(f"{typename}_Goal"))],
        [("accepted", (1, ("bool", 0))), ("stamp", _nested("builtin_interfaces/msg/Time"))],
    )
    types |= _service(
        f"{typename}_GetResult",
        [("goal_id", uuid)],
        [("status", (1, ("int8", 0))), ("result", _nested(f"{typename}_Result"))],
    )
    types[f"{typename}_FeedbackMessage"] = ([], [("goal_id", uuid), ("feedback", _nested(f"{typename}_Feedback"))])
    types[typename] = (
        [],
        [
            (f, _nested(f"{typename}_{part}"))
            for f, part in (
                ("goal", "Goal"),
                ("result", "Result"),
                ("feedback", "Feedback"),
                ("send_goal_service", "SendGoal"),
                ("get_result_service", "GetResult"),
                ("feedback_message", "FeedbackMessage"),
            )
        ],
    )
    return types


def _split(text: str) -> list[str]:
    parts, current = [], []
    for line in text.splitlines():
        if line.strip() == "---":
            parts.append("\n".join(current))
            current = []
        else:
            current.append(line)
    return [*parts, "\n".join(current)]


@dataclass(frozen=True)
class ActionInterface:
    """One action's types in a type store (rosbags' CDR for its messages) and their hashes."""

    typename: str
    text: str
    store: Stores = Stores.ROS2_JAZZY

    @cached_property
    def types(self) -> Typestore:
        store = get_typestore(self.store)
        store.register(_service_types_for_cancel() | action_types(self.typename, self.text))
        return store

    def hash(self, part: str = "") -> str:
        """RIHS01 of the action ('') or one of its types by suffix ('SendGoal', 'FeedbackMessage', ...)."""
        return rihs01(self.types, f"{self.typename}_{part}" if part else self.typename)

    def name(self, part: str) -> str:
        return f"{self.typename}_{part}"


CANCEL_GOAL = "action_msgs/srv/CancelGoal"


def _service_types_for_cancel() -> dict:
    """action_msgs/srv/CancelGoal (not in rosbags' stores), from its .srv: goal_info -> return_code,
    goals_canceling."""
    goal_info = _nested("action_msgs/msg/GoalInfo")
    return _service(
        CANCEL_GOAL,
        [("goal_info", goal_info)],
        [("return_code", (1, ("int8", 0))), ("goals_canceling", (_SEQUENCE, ((_NAME, "action_msgs/msg/GoalInfo"), 0)))],
    )


def navigate_to_object() -> ActionInterface:
    return ActionInterface(NAVIGATE_TO_OBJECT, NAVIGATE_TO_OBJECT_FILE.read_text())
