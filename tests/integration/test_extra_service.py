"""A service that is not LiftNav's own (tests/extra_service), registered with its spec and
nothing else: LocalStack runs it with its robot id, the supervisor brings it back when it is
killed, and the router's access-control list has its rules."""

import os
import signal

import pytest

from liftnav.bus_acl import router_acl
from liftnav.service_registry import register, services, unregister
from liftnav.supervision import RestartPolicy
from tests.extra_service import SPEC, echo_key
from tests.stack_fixture import running_stack

pytestmark = pytest.mark.integration
ROBOT = "robot7"


def echo(session, payload: bytes) -> bytes:
    replies = [r.ok for r in session.get(echo_key(ROBOT), payload=payload, timeout=5.0) if r.ok is not None]
    assert replies, "the echo service did not answer"
    return replies[0].payload.to_bytes()


@pytest.fixture
def echo_registered():
    register(SPEC)
    try:
        yield SPEC
    finally:
        unregister(SPEC.name)  # the other tests' stacks run LiftNav's own services only


def test_a_registered_service_runs_and_is_supervised_with_no_other_edit(tmp_path, echo_registered):
    assert "echo" in services()
    acl = router_acl()
    assert "echo" in [s["id"] for s in acl["subjects"]]
    assert any(echo_key("*") in r["key_exprs"] for r in acl["rules"] if r["id"].startswith("echo-"))
    with running_stack(
        tmp_path,
        ("echo",),
        robot_id=ROBOT,
        supervise=True,
        restart_policy=RestartPolicy(initial_backoff_s=0.2),
    ) as stack:
        assert echo(stack.session, b"hello") == b"hello"
        old_pid = stack.processes["echo"].pid
        os.killpg(old_pid, signal.SIGKILL)
        stack.wait_restarted("echo", old_pid)
        assert echo(stack.session, b"again") == b"again"
        described = stack.supervisor.describe()["instances"]["echo"]
        assert described["restarts"] == 1 and described["robot_id"] == ROBOT
        stack.check_alive()
