"""ROS 2 topics on Zenoh, as the robot's middleware puts them there.

rmw_zenoh (ROS 2's Zenoh middleware, Humble and newer; ros2/rmw_zenoh docs/design.md):
- key: `<domain>/<topic without its leading />/<DDS type name>/<type hash>`, e.g.
  `0/liftnav/path/nav_msgs::msg::dds_::Path_/RIHS01_…` (Humble writes `TypeHashNotSupported`);
- payload: CDR with its 4-byte encapsulation header;
- attachment, 33 bytes: int64 LE sequence number, int64 LE source timestamp (ns), a length byte
  (16) and the publisher's 16-byte GID; subscribers drop a sample without it;
- graph: liveliness tokens `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/
  <namespace>/<node>[/<topic>/<type>/<hash>/<qos>]`, `/` inside a name written `%`, so that
  `ros2 node list` / `ros2 topic list` see LiftNav's node; data is routed by key alone.
zenoh-bridge-ros2dds (a robot on a DDS middleware): key = the topic without its leading `/`,
after the bridge's namespace if it has one; payload raw CDR; no attachment, no tokens.

Subscriptions match any type hash (`*`), so one bridge serves Humble and newer robots alike.
"""

import os
import struct
from dataclasses import dataclass, field
from functools import cache

from rosbags.typesys import Stores, get_typestore

from liftnav.ros import vision_msgs

ADMIN_SPACE = "@ros2_lv"
ATTACHMENT = struct.Struct("<qqB16s")  # 33 bytes
GID_BYTES = 16
DEFAULT_QOS = "::,:,:,:,,"  # rmw_zenoh's encoding of the default profile: every field at its default
LATCHED_QOS = ":1:,1:,:,:,,"  # durability TRANSIENT_LOCAL, keep the last 1 (an action's status, a latched topic)
HUMBLE_HASH = "TypeHashNotSupported"


def dds_type_name(msgtype: str) -> str:
    """'nav_msgs/msg/Path' -> 'nav_msgs::msg::dds_::Path_'."""
    package, kind, name = msgtype.split("/")
    return f"{package}::{kind}::dds_::{name}_"


DISTROS = {"humble": None, "iron": Stores.ROS2_IRON, "jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED,
           "lyrical": Stores.ROS2_LYRICAL}  # fmt: skip


@cache
def type_hash(msgtype: str, distro: str) -> str:
    """The type hash the distro's rmw_zenoh puts in the key (RIHS01 from the distro's definitions)."""
    if distro not in DISTROS:
        raise ValueError(f"unknown ROS 2 distro {distro!r}; one of {', '.join(DISTROS)}")
    if DISTROS[distro] is None:
        return HUMBLE_HASH
    return _store(distro).hash_rihs01(msgtype)


@cache
def _store(distro: str):
    """The distro's types, with vision_msgs (which rosbags leaves out)."""
    store = get_typestore(DISTROS[distro])
    vision_msgs.register(store)
    return store


def mangle(name: str) -> str:
    return name.replace("/", "%") or "%"


def attachment(sequence: int, source_stamp_ns: int, gid: bytes) -> bytes:
    return ATTACHMENT.pack(sequence, source_stamp_ns, GID_BYTES, gid)


def parse_attachment(data: bytes) -> tuple[int, int, bytes]:
    """(sequence number, source timestamp ns, publisher GID); ValueError if it is not rmw_zenoh's."""
    if len(data) != ATTACHMENT.size:
        raise ValueError(f"an rmw_zenoh attachment has {ATTACHMENT.size} bytes, not {len(data)}")
    sequence, stamp, length, gid = ATTACHMENT.unpack(data)
    if length != GID_BYTES:
        raise ValueError(f"the attachment's GID length is {length}, not {GID_BYTES}")
    return sequence, stamp, gid


@dataclass
class Topics:
    """Keys of ROS topics in one mode (rmw_zenoh or ros2dds), domain and namespace."""

    mode: str = "rmw_zenoh"
    domain_id: int = 0
    namespace: str = ""  # the ROS namespace the robot's topics live under, or the ros2dds bridge's
    distro: str = "jazzy"

    def name(self, topic: str) -> str:
        """The fully qualified topic name, without its leading slash."""
        topic = topic.strip("/")
        namespace = self.namespace.strip("/")
        return f"{namespace}/{topic}" if namespace and self.mode == "rmw_zenoh" else topic

    def subscription_key(self, topic: str, msgtype: str) -> str:
        if self.mode == "ros2dds":
            prefix = self.namespace.strip("/")
            return f"{prefix}/{topic.strip('/')}" if prefix else topic.strip("/")
        return f"{self.domain_id}/{self.name(topic)}/{dds_type_name(msgtype)}/*"

    def publication_key(self, topic: str, msgtype: str, hash_: str | None = None) -> str:
        """A topic's key, or a service's (its queryable's): the type's hash from the distro's
        definitions unless given (a type of LiftNav's own interfaces)."""
        if self.mode == "ros2dds":
            return self.subscription_key(topic, msgtype)
        hash_ = hash_ or type_hash(msgtype, self.distro)
        return f"{self.domain_id}/{self.name(topic)}/{dds_type_name(msgtype)}/{hash_}"


@dataclass
class Graph:
    """rmw_zenoh liveliness tokens for one node and its publishers and subscriptions."""

    topics: Topics
    zid: str
    node: str = "liftnav_bridge"
    enclave: str = "/"
    _entities: int = 0
    tokens: list[str] = field(default_factory=list)

    def _next(self) -> int:
        self._entities += 1
        return self._entities

    def _base(self, entity_id: int, kind: str) -> str:
        namespace = "/" + self.topics.namespace.strip("/") if self.topics.namespace.strip("/") else "/"
        return (
            f"{ADMIN_SPACE}/{self.topics.domain_id}/{self.zid}/0/{entity_id}/{kind}/{mangle(self.enclave)}/"
            f"{mangle(namespace)}/{self.node}"
        )

    def node_token(self) -> str:
        token = self._base(0, "NN")
        self.tokens.append(token)
        return token

    def endpoint_token(
        self, kind: str, topic: str, msgtype: str, hash_: str | None = None, qos: str = DEFAULT_QOS
    ) -> str:
        """A publisher's (MP), subscription's (MS) or service server's (SS) token."""
        name = "/" + self.topics.name(topic)
        hash_ = hash_ or type_hash(msgtype, self.topics.distro)
        token = f"{self._base(self._next(), kind)}/{mangle(name)}/{dds_type_name(msgtype)}/{hash_}/{qos}"
        self.tokens.append(token)
        return token


def new_gid() -> bytes:
    return os.urandom(GID_BYTES)


def latched_publisher(session, key: str):
    """A TRANSIENT_LOCAL publisher as rmw_zenoh declares one: zenoh-ext's advanced publisher with a
    cache of the last sample, which a late subscriber's history query gets (sequence numbers, not
    timestamps: the session need not have timestamping on)."""
    from zenoh.ext import CacheConfig, MissDetectionConfig, declare_advanced_publisher

    return declare_advanced_publisher(
        session, key, cache=CacheConfig(max_samples=1), sample_miss_detection=MissDetectionConfig(),
        publisher_detection=True,
    )  # fmt: skip
