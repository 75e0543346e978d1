"""The gateway's REST contract on the mapped stack (conftest.py): who may call what (tokens, scopes, robots, CORS),
bad input answered 4xx with a sentence, and a schemathesis fuzz of its own OpenAPI schema in
which no input gets a 5xx."""


import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error

from tests.e2e.mapped.conftest import ALLOWED_ORIGIN, OPERATOR, OTHER_FLEET, ROBOT, VIEWER

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack
FUZZ_EXAMPLES = 25  # per operation
JSON = {"Content-Type": "application/json"}
CONSTRAINED_INPUTS = {  # the operations with inputs the schema can forbid (bodies, bounded queries)
    "POST /v1/robots/{robot_id}/goals",
    "GET /v1/robots/{robot_id}/objects",
    "GET /v1/robots/{robot_id}/objects/{object_id}",
    "GET /v1/robots/{robot_id}/map.png",
    "GET /v1/robots/{robot_id}/trajectories",
    "GET /v1/robots/{robot_id}/view.png",
}


@pytest.fixture
def stack(mapped):
    return mapped.stack


def call(stack, method: str, path: str, token: str | None = None, **kwargs) -> httpx.Response:
    headers = kwargs.pop("headers", {}) | ({"Authorization": f"Bearer {token}"} if token else {})
    return httpx.request(method, stack.base_url + path, headers=headers, timeout=30.0, **kwargs)


def test_tokens_scopes_and_robots(stack):
    goal = {"query": "go to the tv"}
    anonymous = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", json=goal)
    assert anonymous.status_code == 401 and anonymous.headers["www-authenticate"].startswith("Bearer")
    assert "Authorization: Bearer" in anonymous.json()["detail"]
    assert call(stack, "GET", "/v1/robots").status_code == 401
    wrong = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token="not-a-token-of-this-gateway", json=goal)
    assert wrong.status_code == 401 and "not valid" in wrong.json()["detail"]

    read_only = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=VIEWER, json=goal)
    assert read_only.status_code == 403 and "read-only" in read_only.json()["detail"]
    assert call(stack, "GET", f"/v1/robots/{ROBOT}/objects", token=VIEWER).status_code == 200
    assert call(stack, "GET", f"/v1/robots/{ROBOT}/map.png?token={VIEWER}").status_code == 200  # <img>, EventSource
    assert call(stack, "POST", f"/v1/robots/{ROBOT}/goals?token={OPERATOR}", json=goal).status_code == 401

    elsewhere = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OTHER_FLEET, json=goal)
    assert elsewhere.status_code == 403 and "may not touch robot 'robot1'" in elsewhere.json()["detail"]
    assert call(stack, "GET", f"/v1/robots/{ROBOT}/objects", token=OTHER_FLEET).status_code == 403
    assert call(stack, "GET", "/v1/robots", token=OTHER_FLEET).json() == []  # robot1 is not its to see
    assert ROBOT not in {s["robot_id"] for s in call(stack, "GET", "/v1/services", token=OTHER_FLEET).json()}
    assert ROBOT in {s["robot_id"] for s in call(stack, "GET", "/v1/services", token=VIEWER).json()}
    assert [r["robot_id"] for r in call(stack, "GET", "/v1/robots", token=VIEWER).json()] == [ROBOT]

    planned = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OPERATOR, json=goal)
    assert planned.status_code == 201 and planned.json()["status"] == "handed_over", planned.text
    goal_id = planned.json()["goal_id"]
    assert call(stack, "POST", f"/v1/robots/{ROBOT}/goals/{goal_id}/cancel", token=VIEWER).status_code == 403
    assert call(stack, "POST", f"/v1/robots/{ROBOT}/goals/{goal_id}/cancel", token=OPERATOR).status_code == 200
    assert call(stack, "POST", f"/v1/robots/{ROBOT}/map/snapshot", token=VIEWER).status_code == 403
    snapshot = call(stack, "POST", f"/v1/robots/{ROBOT}/map/snapshot", token=OPERATOR)
    assert snapshot.status_code == 409 and "MAPPER_SNAPSHOT_DIR" in snapshot.json()["detail"]  # no state dir here
    assert call(stack, "GET", "/healthz").status_code == 200  # the container healthcheck needs none

    # Tokens never reach a log.
    for name in stack.processes:
        log = stack.log_tail(name, lines=10_000)
        assert not any(token in log for token in (OPERATOR, VIEWER, OTHER_FLEET)), name


def test_cors_allows_only_the_configured_origins(stack):
    def preflight(origin: str) -> httpx.Response:
        headers = {
            "Origin": origin,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization,content-type",
        }
        return call(stack, "OPTIONS", f"/v1/robots/{ROBOT}/goals", headers=headers)

    allowed = preflight(ALLOWED_ORIGIN)
    assert allowed.status_code == 200 and allowed.headers["access-control-allow-origin"] == ALLOWED_ORIGIN
    refused = preflight("http://elsewhere.example")
    assert refused.status_code == 400 and "access-control-allow-origin" not in refused.headers
    simple = call(stack, "GET", "/v1/robots", token=VIEWER, headers={"Origin": "http://elsewhere.example"})
    assert "access-control-allow-origin" not in simple.headers


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ({"position": [1e300, 0.0, 1.0]}, 422, "outside the map"),
        ({"position": [-40.0, 2.0, 1.0]}, 422, "outside the map"),
        ({"position": [1.0, 2.0]}, 422, "position"),
        ({"query": ""}, 422, "query"),
        ({"query": "   "}, 404, "names no object class"),
        ({"query": "tv" * 200}, 422, "at most 200 characters"),
        ({"query": "go to the tv", "position": [1.0, 2.0, 1.0]}, 422, "exactly one"),
        ({"object_id": 999_999}, 404, "has no object 999999"),
        ({"object_id": -1}, 422, "object_id"),
        ({"query": "go to the tv", "goal_mode": "teleport"}, 422, "goal_mode"),
        ([], 422, "the body"),
    ],
)
def test_bad_goal_bodies_get_a_4xx_with_a_sentence(stack, body, status, words):
    response = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OPERATOR, json=body)
    assert response.status_code == status, response.text
    assert words in response.json()["detail"]


def test_non_finite_numbers_oversized_bodies_and_unknown_robots_get_a_4xx(stack):
    for text in ('{"position": [NaN, 1, 1]}', '{"position": [1, Infinity, 1]}', '{"position": [1, 1, -1e999]}'):
        response = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OPERATOR, content=text, headers=JSON)
        assert response.status_code == 422 and "finite" in response.json()["detail"], (text, response.text)
    huge = {"query": "go to the tv", "padding": "x" * 1_000_000}
    response = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OPERATOR, json=huge)
    assert response.status_code == 413 and "bytes" in response.json()["detail"]

    def chunks():
        yield b'{"query": "'
        for _ in range(200):
            yield b"x" * 10_000
        yield b'"}'

    streamed = call(stack, "POST", f"/v1/robots/{ROBOT}/goals", token=OPERATOR, content=chunks(), headers=JSON)
    assert streamed.status_code == 413
    unknown = call(stack, "POST", "/v1/robots/robot9/goals", token=OPERATOR, json={"query": "go to the tv"})
    assert unknown.status_code == 404 and "robot1" in unknown.json()["detail"]
    assert call(stack, "GET", "/v1/robots/robot9/map", token=OPERATOR).status_code == 404
    assert call(stack, "GET", f"/v1/robots/{ROBOT}/map.png?z_m=NaN", token=OPERATOR).status_code == 422
    assert call(stack, "GET", f"/v1/robots/{ROBOT}/objects?radius_m=inf&near=1,1,1", token=OPERATOR).status_code == 422
    assert call(stack, "GET", "/healthz").status_code == 200


@pytest.mark.parametrize("mode", [GenerationMode.POSITIVE, GenerationMode.NEGATIVE], ids=lambda m: m.value)
def test_no_input_gets_a_server_error(stack, mode):
    """Every operation of the gateway's own OpenAPI schema with generated inputs, valid ones and
    ones the schema forbids; half of the generated robot ids are replaced by the mapped robot,
    so the handlers behind the unknown-robot 404 run too."""
    schema = schemathesis.openapi.from_url(stack.base_url + "/openapi.json").exclude(path="/v1/events")  # endless
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 12
    calls = []

    for operation in operations:

        @given(case=operation.as_strategy(generation_mode=mode))
        @settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)
        def fuzz(case):
            if len(str((case.path_parameters or {}).get("robot_id", ""))) % 2 == 0 and case.path_parameters:
                case.path_parameters["robot_id"] = ROBOT
            case.call_and_validate(
                headers={"Authorization": f"Bearer {OPERATOR}"}, checks=[not_a_server_error], timeout=30
            )
            calls.append(case.operation.label)

        try:
            fuzz()
        except Unsatisfiable:  # no input the schema forbids: no parameters, or strings of any form
            assert mode is GenerationMode.NEGATIVE
    stack.check_alive()
    print(f"{mode.value}: {len(calls)} calls")
    if mode is GenerationMode.POSITIVE:
        assert set(calls) == {operation.label for operation in operations}
    assert CONSTRAINED_INPUTS <= set(calls)
