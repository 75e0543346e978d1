"""`liftnav up --router`: the deployment's topology run locally — this process's session is the
router (in place of zenohd) and every service is its client; messages, queries and presence
tokens all pass through it."""

import pytest

from liftnav import keys
from liftnav.bus import alive_services
from tests.integration.test_planner_process import ask, full_map, request
from tests.stack_fixture import planner_holds, running_stack, until

pytestmark = pytest.mark.integration


def test_services_talk_through_a_router_session(tmp_path):
    with running_stack(tmp_path, ("planner", "detector"), topology="router") as stack:
        assert stack.zenoh_settings("planner").mode == "client"
        assert stack.zenoh_settings("planner").connect == [stack.endpoint("control")]
        assert set(alive_services(stack.session)) == {"planner", "detector"}
        stack.session.put(keys.map_slices("robotr"), full_map("robotr").encode())
        until(lambda: planner_holds(stack.session, "robotr"), 10, "the planner holding robotr's map")
        reply = ask(stack.session, "robotr", request("robotr"))
        assert reply.ok, reply.message
        stack.check_alive()
