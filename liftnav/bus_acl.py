"""Who may do what on the bus: each service's use of the key space (docs/architecture.md, "The bus"), and the
Zenoh router's access-control list made from it.

Every service joins the router with its own TLS certificate, whose common name is the service's
name; the router lets each one send (ingress) and receive (egress) only the messages of its role,
and denies everything else — a detector cannot publish a registry, a gateway cannot publish a
map, a replayed dataset cannot answer plan queries. `liftnav bus router-config` writes the
router's config (deploy/zenoh/router.json5 is its output, checked by a test). Each service's use
of the bus is in its entry of liftnav/service_registry.py.
"""

from liftnav import keys
from liftnav.service_registry import BusUse, bus_uses


def _rules(service: str, use: BusUse) -> list[dict]:
    """(messages, flow, key expressions) of one service: ingress is what it sends, egress what the
    router delivers to it. Declarations flow both ways: a client only sends a put for which it
    has seen a subscriber, and only a query for which it has seen a queryable."""
    status, alive = keys.status(service, "*"), keys.alive(service, "*")
    served = [*use.serves, status]
    watched = keys.ALIVE_ALL if use.watches_every_service else alive
    grants = [
        (["put"], "ingress", use.publishes),
        (["declare_subscriber"], "egress", use.publishes),
        (["declare_subscriber"], "ingress", use.subscribes),
        (["put"], "egress", use.subscribes),
        (["declare_queryable", "reply"], "ingress", served),
        (["query"], "egress", served),
        (["query"], "ingress", use.queries),
        (["declare_queryable", "reply"], "egress", use.queries),
        (["liveliness_token"], "ingress", [alive]),
        (["liveliness_query"], "ingress", [watched]),  # the container healthcheck asks its own
        (["liveliness_token"], "egress", [watched]),
    ]
    return [
        {
            "id": f"{service}-{flow}-{'-'.join(messages)}",
            "messages": messages,
            "flows": [flow],
            "permission": "allow",
            "key_exprs": list(key_exprs),
        }
        for messages, flow, key_exprs in grants
        if key_exprs
    ]


def router_acl() -> dict:
    """The router's `access_control` section: deny by default, each service its own rules."""
    rules, policies = [], []
    uses = bus_uses()  # the registry's services and the player
    for service, use in uses.items():
        own = _rules(service, use)
        rules += own
        policies.append({"id": service, "rules": [r["id"] for r in own], "subjects": [service]})
    subjects = [{"id": service, "cert_common_names": [service]} for service in uses]
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def router_config(*, listen: str, certs_dir: str) -> dict:
    """A zenohd config: mutual TLS on `listen`, only TLS links, the access-control list."""
    return {
        "mode": "router",
        "listen": {"endpoints": [listen]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {
            "link": {
                "protocols": ["tls"],
                "tls": {
                    "root_ca_certificate": f"{certs_dir}/ca.pem",
                    "listen_certificate": f"{certs_dir}/router.pem",
                    "listen_private_key": f"{certs_dir}/router-key.pem",
                    "enable_mtls": True,
                },
            }
        },
        "access_control": router_acl(),
    }
