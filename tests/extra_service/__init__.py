"""A small service that is not LiftNav's: it answers `liftnav/v1/{robot}/echo` queries with their
payload. Registered by tests (and `LIFTNAV_EXTRA_SERVICES=tests.extra_service:SPEC`) to show a new
service needs its spec and its module, and no edit anywhere else."""

from liftnav import keys
from liftnav.service_registry import ROBOT, BusUse, ServiceSpec

SPEC = ServiceSpec(
    name="echo",
    module="tests.extra_service",
    settings="tests.extra_service.service:EchoSettings",
    env_prefix="ECHO_",
    placement="CPU",
    per_robot=True,
    bus=BusUse(serves=(f"{ROBOT}/echo",)),
)


def echo_key(robot_id: str) -> str:
    return f"{keys.PREFIX}/{robot_id}/echo"
