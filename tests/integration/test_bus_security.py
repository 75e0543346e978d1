"""The bus with mutual TLS and the router's access-control list (liftnav/bus_acl.py), as the
secure compose deployment runs it: every service a TLS client of the router with its own
certificate; "go to the tv" works end to end, a service's certificate lets it publish only its
own outputs, and a process without a certificate of the bus CA cannot join."""

import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session
from liftnav_tools.datasets import open_dataset
from liftnav_tools.gateway_client import wait_until_lifted
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.stack import SERVICES, free_tcp_ports
from tests.stack_fixture import running_stack, until

ROOT = Path(__file__).resolve().parents[2]
ROBOT = "robot1"


def make_certs(out: Path) -> Path:
    subprocess.run([ROOT / "deploy/zenoh/make-certs.sh", str(out), "localhost"], check=True, capture_output=True)
    return out


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    return make_certs(tmp_path_factory.mktemp("certs"))


def client_as(stack, certs: Path, name: str, *, ca: Path | None = None) -> zenoh.Session:
    return open_session(
        ZenohSettings(
            mode="client",
            connect=[stack.endpoint("control")],
            tls_root_ca_certificate=ca or certs / "ca.pem",
            tls_certificate=certs / f"{name}.pem",
            tls_private_key=certs / f"{name}-key.pem",
        )
    )


def test_the_stack_over_mutual_tls_with_the_acl(tmp_path, certs, demo_dataset):
    port = free_tcp_ports(1)[0]
    with running_stack(
        tmp_path,
        SERVICES,
        robot_id=ROBOT,
        http_port=port,
        service_env=world_service_env("demo"),
        topology="router",
        tls_dir=certs,
    ) as stack:
        assert stack.endpoint("control").startswith("tls/")
        play(
            stack.session,
            open_dataset(demo_dataset),
            robot_id=ROBOT,
            rate_hz=10.0,
            in_step_with_mapper=True,
            show_progress=False,
        )
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=30, robot_id=ROBOT)
            goal = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
            assert goal.status_code == 201 and goal.json()["status"] == "handed_over", goal.text
            services = {s["name"] for s in client.get("/v1/services").json() if s["alive"]}
            assert set(SERVICES) <= services

        # The containers' healthcheck, with a service's own certificate, under the ACL.
        for service in ("mapper", "lifter", "planner"):
            check = subprocess.run(
                [sys.executable, "-m", "liftnav.healthcheck", service],
                env=stack.environment(service),
                capture_output=True,
                text=True,
                timeout=30,
            )
            assert check.returncode == 0, check.stderr

        # What reaches the router from a client with the detector's certificate.
        seen, lock = [], threading.Lock()

        def on_sample(sample):
            with lock:
                seen.append((str(sample.key_expr), sample.payload.to_bytes()))

        def arrived(payload: bytes) -> bool:
            with lock:
                return any(p == payload for _, p in seen)

        subscriber = stack.session.declare_subscriber(f"{keys.PREFIX}/{ROBOT}/**", on_sample)
        rogue = client_as(stack, certs, "detector")
        try:
            # Its own output, until the subscriber's declaration has reached it; then what it may not
            # publish, then its own output once more: the router forwards a session's puts in order,
            # so once that last one is here, anything it let through would be too.
            until(lambda: rogue.put(keys.detections(ROBOT), b"its own output") or arrived(b"its own output"), 10,
                  "the detector's own output reaching the subscriber")  # fmt: skip
            rogue.put(keys.objects(ROBOT), b"a registry it may not publish")
            rogue.put(keys.map_slices(ROBOT), b"a map it may not publish")
            rogue.put(keys.plan(ROBOT), b"nor this")
            rogue.put(keys.detections(ROBOT), b"its last output")
            until(lambda: arrived(b"its last output"), 10, "the detector's last output reaching the subscriber")
        finally:
            rogue.close()
            subscriber.undeclare()
        with lock:
            received = {key for key, _ in seen}
        assert keys.detections(ROBOT) in received
        assert not received & {keys.objects(ROBOT), keys.map_slices(ROBOT), keys.plan(ROBOT)}, received

        # A certificate from another CA does not get onto the bus at all.
        stranger = make_certs(tmp_path / "stranger")
        with pytest.raises(zenoh.ZError):
            client_as(stack, stranger, "gateway").close()
        stack.check_alive()
