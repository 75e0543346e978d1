"""A service that cannot start, under supervision as `liftnav up` runs it: the stack says which
and why in one sentence (the service's own last log line), keeps the traceback out of it, leaves
that service `failed` instead of starting it again to fail the same way, and serves the rest."""

import socket

import pytest

from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import running_stack, statuses

pytestmark = pytest.mark.integration


def test_a_gateway_on_a_port_another_program_holds_says_so_and_the_rest_serve(tmp_path):
    port = free_tcp_ports(1)[0]
    with socket.socket() as holder:  # another program on the port
        holder.bind(("127.0.0.1", port))
        holder.listen()
        with running_stack(tmp_path, ("gateway", "planner"), http_port=port, supervise=True) as stack:
            assert list(stack.start_failures) == ["gateway"]
            assert stack.start_failures["gateway"] == (
                f"gateway could not start: port {port} on 127.0.0.1 is in use by another program: stop "
                f"it, or choose another port (GATEWAY_PORT; liftnav up --port) (its log: {tmp_path}/logs/gateway.log)"
            )
            assert "Traceback" not in stack.log_tail("gateway", lines=200)
            assert "planner" in statuses(stack.session)  # the rest serve
            record = stack.supervisor.describe()["instances"]["gateway"]
            assert (record["state"], record["restarts"]) == ("failed", 0)
