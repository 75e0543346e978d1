"""`python -m liftnav.healthcheck SERVICE`: exit 0 when this host's SERVICE has a presence token on
the bus (the container healthcheck of docker-compose.yml). Uses the service's own zenoh settings."""

import socket
import sys

import zenoh
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session
from liftnav.service_registry import spec


class BusSettings(BaseSettings):
    """The zenoh part of a service's settings: SERVICE_ZENOH__* (its TLS certificate too)."""

    model_config = SettingsConfigDict(env_nested_delimiter="__", extra="ignore")
    zenoh: ZenohSettings = ZenohSettings()


def main() -> int:
    service = sys.argv[1]
    prefix = spec(service).env_prefix  # liftnav/service_registry.py
    settings = BusSettings(_env_prefix=prefix).zenoh.model_copy(update={"listen": []})
    try:
        session = open_session(settings)
    except zenoh.ZError as exc:
        print(f"{service}: cannot reach the bus: {exc}", file=sys.stderr)
        return 1
    try:
        token_prefix = keys.alive(service, socket.gethostname())
        for reply in session.liveliness().get(keys.alive(service, "*"), timeout=2.0):
            if reply.ok is not None and str(reply.ok.key_expr).startswith(token_prefix):
                return 0
    finally:
        session.close()
    print(f"{service} on {socket.gethostname()} has no presence token on the bus", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
