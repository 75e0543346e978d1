"""`python -m liftnav.healthcheck SERVICE`: exit 0 when this host's SERVICE has a presence token on
the bus (the container healthcheck of docker-compose.yml). Uses the service's own zenoh settings."""

import json
import os
import socket
import sys

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session


def main() -> int:
    service = sys.argv[1]
    prefix = f"{service.upper()}_ZENOH__"
    settings = ZenohSettings(
        mode=os.environ.get(prefix + "MODE", "peer"), connect=json.loads(os.environ.get(prefix + "CONNECT", "[]"))
    )
    session = open_session(settings)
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
