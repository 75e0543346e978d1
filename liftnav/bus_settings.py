"""How a process joins the bus, as settings hold it: pydantic only, so that a service's settings
(and whatever reads them) do not import Zenoh. liftnav/bus.py turns it into a Zenoh config."""

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field, model_validator


class ZenohSettings(BaseModel):
    """How a process joins the bus. Local: peers on loopback; deployed: clients of a router,
    over `tls/...` endpoints with mutual TLS when the three tls_* files are given (the
    certificate's common name is who the router's access-control list knows this process as)."""

    mode: Literal["peer", "client", "router"] = "peer"
    connect: list[str] = Field(default_factory=list, description="endpoints such as tcp/127.0.0.1:7447")
    listen: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    tls_root_ca_certificate: Path | None = Field(None, description="the bus CA's certificate (PEM)")
    tls_certificate: Path | None = Field(None, description="this process's certificate (PEM), signed by the CA")
    tls_private_key: Path | None = Field(None, description="its private key (PEM)")
    config_file: Path | None = Field(None, description="a Zenoh JSON5 config read first, e.g. a router's ACL")
    shared_memory: bool = Field(
        False,
        description="Zenoh shared memory for large payloads to co-located processes; off by default: every "
        "receiver keeps each departed or restarted sender's segments mapped (eclipse-zenoh/zenoh#2787, README)",
    )

    @model_validator(mode="after")
    def _tls_complete(self) -> "ZenohSettings":
        given = [self.tls_root_ca_certificate, self.tls_certificate, self.tls_private_key]
        if any(given) and not all(given):
            raise ValueError("mutual TLS needs all of tls_root_ca_certificate, tls_certificate and tls_private_key")
        return self
