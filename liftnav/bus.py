"""Zenoh helpers shared by the services: session config, presence, safe decoding, a bounded inbox.

Only service wiring modules (services/*/service.py) and tools (play, the launcher) import this;
settings take ZenohSettings from liftnav/bus_settings.py, which does not import Zenoh.
"""

import collections
import json
import logging
import os
import socket
import threading
import time
from collections.abc import Callable

import zenoh

from liftnav import keys
from liftnav.bus_settings import ZenohSettings
from liftnav.messages import Message, MessageError

log = logging.getLogger(__name__)


def make_config(settings: ZenohSettings) -> zenoh.Config:
    config = zenoh.Config.from_file(str(settings.config_file)) if settings.config_file else zenoh.Config()
    if settings.tls_certificate is not None:
        tls = {
            "root_ca_certificate": str(settings.tls_root_ca_certificate),
            "enable_mtls": True,
            "connect_certificate": str(settings.tls_certificate),
            "connect_private_key": str(settings.tls_private_key),
            "listen_certificate": str(settings.tls_certificate),
            "listen_private_key": str(settings.tls_private_key),
        }
        config.insert_json5("transport/link/tls", json.dumps(tls))
    config.insert_json5("mode", json.dumps(settings.mode))
    config.insert_json5("connect/endpoints", json.dumps(settings.connect))
    config.insert_json5("listen/endpoints", json.dumps(settings.listen))
    config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    config.insert_json5("scouting/delay", "0")  # else every open waits 500 ms
    config.insert_json5("transport/shared_memory/enabled", json.dumps(settings.shared_memory))
    # Peers started in any order find each other quickly.
    config.insert_json5("connect/retry", '{"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}')
    return config


def open_session(settings: ZenohSettings) -> zenoh.Session:
    return zenoh.open(make_config(settings))


# Every publication of the pipeline waits for room in Zenoh's queue instead of Zenoh's default for
# puts, drop: under load a fused depth, a detection list or a frame of 100+ kB that did not fit
# within a millisecond was lost without a trace. Frames are dropped only where it is counted: a
# service's Inbox coalesces them.
DELIVER = zenoh.CongestionControl.BLOCK


def declare_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    """A publisher of the pipeline's data (DELIVER: none of it is dropped on the way out)."""
    return session.declare_publisher(key, congestion_control=DELIVER)


def put(session: zenoh.Session, key: str, payload: bytes) -> None:
    """One publication of the pipeline's data, as declare_publisher's."""
    session.put(key, payload, congestion_control=DELIVER)


def instance_name() -> str:
    """This process's name in presence keys: host and pid."""
    return f"{socket.gethostname()}-{os.getpid()}"


def declare_presence(session: zenoh.Session, service: str):
    """A liveliness token others wait on; it vanishes when the session closes or the process dies."""
    return session.liveliness().declare_token(keys.alive(service, instance_name()))


_STARTED_NS = time.time_ns()


def declare_status(session: zenoh.Session, service: str, describe: Callable[[], dict]):
    """A queryable answering this instance's status as JSON: describe() (called per query) and
    the fields every service has: service, host, pid, version, started_ns, uptime_s."""
    from liftnav import __version__

    def on_query(query: zenoh.Query) -> None:
        try:
            common = {
                "service": service,
                "host": socket.gethostname(),
                "pid": os.getpid(),
                "version": __version__,
                "started_ns": _STARTED_NS,
                "uptime_s": round((time.time_ns() - _STARTED_NS) / 1e9, 1),
            }
            query.reply(keys.status(service, instance_name()), json.dumps(common | describe()).encode())
        except Exception:
            log.exception("could not describe %s's status", service)
            query.reply_err(b"status unavailable: see the service's log")
        finally:
            query.drop()

    return session.declare_queryable(keys.status(service, instance_name()), on_query)


def alive_services(session: zenoh.Session, timeout_s: float = 1.0) -> list[str]:
    """Service names (e.g. 'mapper') with a live presence token, once per instance (a token can
    answer twice: from this session and through a router)."""
    tokens = set()
    for reply in session.liveliness().get(keys.ALIVE_ALL, timeout=timeout_s):
        if reply.ok is not None:
            tokens.add(str(reply.ok.key_expr))
    return [token.split("/")[3] for token in sorted(tokens)]


class BusCounters:
    """Received / dropped counts per key expression and received rates over the last
    RATE_WINDOW_S seconds, thread-safe."""

    RATE_WINDOW_S = 10.0

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.received: collections.Counter[str] = collections.Counter()
        self.dropped: collections.Counter[str] = collections.Counter()
        self._recent: dict[str, collections.deque] = collections.defaultdict(lambda: collections.deque(maxlen=2000))

    def as_dict(self) -> dict:
        now = time.monotonic()
        with self._lock:
            rates = {
                key: sum(1 for t in stamps if now - t <= self.RATE_WINDOW_S) / self.RATE_WINDOW_S
                for key, stamps in self._recent.items()
            }
            return {"received": dict(self.received), "dropped": dict(self.dropped), "rates_hz": rates}

    def count(self, counter: str, key: str) -> None:
        with self._lock:
            getattr(self, counter)[key] += 1
            if counter == "received":
                self._recent[key].append(time.monotonic())


def decode_or_drop(payload: bytes, message_type: type[Message], key: str, counters: BusCounters):
    """The decoded message, or None after logging and counting a malformed one (a message whose
    robot_id is not the robot namespace of its key is malformed too)."""
    try:
        message = message_type.decode(payload)
        robot_id = getattr(message, "robot_id", None)
        if robot_id is not None and robot_id != keys.robot_of(key):
            raise MessageError(f"robot_id {robot_id!r} does not match the key's robot {keys.robot_of(key)!r}")
    except MessageError as exc:
        counters.count("dropped", key)
        log.warning("dropped a message on %s: %s", key, exc)
        return None
    counters.count("received", key)
    return message


def subscribe(
    session: zenoh.Session,
    key_expr: str,
    message_type: type[Message],
    handler: Callable[[str, Message], None],
    counters: BusCounters,
):
    """Subscriber that decodes each sample and calls handler(key, message).

    A malformed message, or a handler that raises, is logged and counted; the subscriber lives on.
    """

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        message = decode_or_drop(sample.payload.to_bytes(), message_type, key, counters)
        if message is None:
            return
        try:
            handler(key, message)
        except Exception:  # a bad message must never kill the subscriber
            counters.count("dropped", key)
            log.exception("handler failed for a message on %s; dropped", key)

    return session.declare_subscriber(key_expr, on_sample)


class Inbox:
    """A bounded FIFO shared by several producers (bus callbacks) and one worker thread.

    Each kind of item has its own capacity; when full, the oldest item of that kind is dropped
    and counted, so a slow worker coalesces instead of falling behind without bound.
    """

    def __init__(self, capacity: dict[str, int]) -> None:
        self._capacity = capacity
        self._items: collections.deque[tuple[str, object]] = collections.deque()
        self._counts: collections.Counter[str] = collections.Counter()
        self._cond = threading.Condition()
        self.dropped: collections.Counter[str] = collections.Counter()

    def put(self, kind: str, item: object) -> None:
        with self._cond:
            if self._counts[kind] >= self._capacity[kind]:
                for i, (k, _) in enumerate(self._items):
                    if k == kind:
                        del self._items[i]
                        break
                self._counts[kind] -= 1
                self.dropped[kind] += 1
            self._append(kind, item)

    def offer(self, kind: str, item: object) -> bool:
        """Queues the item unless its kind is at capacity (then False: the caller says no)."""
        with self._cond:
            if self._counts[kind] >= self._capacity[kind]:
                self.dropped[kind] += 1
                return False
            self._append(kind, item)
            return True

    def _append(self, kind: str, item: object) -> None:
        """With the lock held."""
        self._items.append((kind, item))
        self._counts[kind] += 1
        self._cond.notify()

    def get(self, timeout_s: float) -> tuple[str, object] | None:
        with self._cond:
            if not self._items and not self._cond.wait_for(lambda: bool(self._items), timeout_s):
                return None
            kind, item = self._items.popleft()
            self._counts[kind] -= 1
            return kind, item
