"""Queries people say: phrases parsed into an object, a qualifier, a reference and an
id; classes by synonym first, then by meaning with the shipped sentence-embedding model (real,
loaded once here); instances chosen by planned path on a real grid (the planner's own code), and
the REST contract: 404 with what was seen, 409 with the candidates."""

import pytest

from services.gateway.phrases import GoalPhrase, parse_phrase
from services.gateway.settings import GatewaySettings
from tests.conftest import box_room_states, object_instance
from tests.gateway_fleet import InProcessFleet, app_client

AUTH = {"Authorization": "Bearer phrase-token-0123456789"}


def box(id, label, lo, hi, observations=5):
    centre = tuple((a + b) / 2 for a, b in zip(lo, hi))
    return object_instance(id=id, label=label, centroid_world_m=centre, aabb_min_world_m=lo, aabb_max_world_m=hi,
                           observations=observations)  # fmt: skip


# the box room of tests/conftest.py: 3.0 x 2.5 x 1.5 m, a pillar at x 1.25-1.75, y 1.0-1.5; the robot at its west
NEAR_CHAIR = box(1, "chair", (0.3, 0.2, 0.05), (0.6, 0.5, 0.5))
FAR_CHAIR = box(2, "chair", (2.4, 2.0, 0.05), (2.7, 2.3, 0.5), observations=50)  # the most observed
TABLE = box(5, "dining table", (2.2, 1.7, 0.3), (2.9, 2.4, 0.4))
BED = box(6, "bed", (2.2, 0.2, 0.05), (2.9, 0.8, 0.5))
# two couches mirrored about the robot's y and height (the room and its pillar are too): as far by any path
TWIN_A, TWIN_B = box(8, "couch", (0.2, 1.9, 0.3), (0.6, 2.3, 0.6)), box(9, "couch", (0.2, 0.2, 0.9), (0.5, 0.6, 1.2))


@pytest.mark.parametrize(
    "query, phrase",
    [
        ("go to the nearest chair", GoalPhrase("chair", qualifier="nearest")),
        ("take me to something to sit on", GoalPhrase("something to sit on")),
        ("go to the chair near the table", GoalPhrase("chair", near_text="table")),
        ("chair #3", GoalPhrase("chair", instance_id=3)),
        ("go to chair number 2", GoalPhrase("chair", instance_id=2)),
        ("navigate to the biggest couch", GoalPhrase("couch", qualifier="largest")),
        ("please take me to the furthest potted plant", GoalPhrase("potted plant", qualifier="farthest")),
        ("go to the tv next to the plant", GoalPhrase("tv", near_text="plant")),
    ],
)
def test_a_query_parses_into_its_object_qualifier_reference_and_id(query, phrase):
    assert parse_phrase(query) == phrase


@pytest.fixture(scope="module")
def client():
    fleet = InProcessFleet()
    fleet.robot_at("robot1", [0.5, 1.25, 0.75])
    fleet.mapped("robot1", box_room_states())
    fleet.objects_seen("robot1", [NEAR_CHAIR, FAR_CHAIR, TABLE, BED, TWIN_A, TWIN_B])
    from liftnav.tokens import TokenGrant

    grant = TokenGrant(name="ops", token=AUTH["Authorization"][7:], scope="write")
    settings = GatewaySettings(tokens=[grant], phrase_model=True)  # the tests' environment turns it off
    with app_client(fleet, settings) as client:
        yield client


def goal(client, query):
    return client.post("/v1/robots/robot1/goals", json={"query": query}, headers=AUTH)


@pytest.mark.parametrize(
    "query, label, by",
    [("go to where I sleep", "bed", "similarity"), ("take me to somewhere to sit", "chair", "similarity"),
     ("the telly", "tv", "synonym"), ("go to the kitchen table", "dining table", "synonym")],
)  # fmt: skip
def test_a_class_is_found_by_synonym_first_then_by_meaning_among_those_seen(client, query, label, by):
    reply = goal(client, query)
    if label == "tv":  # a synonym of a class not seen: explored for, not matched to the bed by meaning
        assert reply.status_code == 201 and reply.json()["status"] in ("exploring", "failed"), reply.text
        assert reply.json()["resolution"]["label"] == "tv"
        return
    assert reply.status_code == 201, reply.text
    resolution = reply.json()["resolution"]
    assert resolution["label"] == label and resolution["by"] == by
    assert (resolution["similarity"] is None) == (by == "synonym")


def test_a_phrase_like_nothing_seen_is_a_404_that_lists_what_was_seen(client):
    reply = goal(client, "take me to the moon")
    assert reply.status_code == 404
    assert "similarity below" in reply.json()["detail"] and "chair" in reply.json()["detail"]


def test_a_bare_class_goes_to_the_nearest_by_planned_path_and_lists_the_others(client):
    reply = goal(client, "go to the chair")
    assert reply.status_code == 201, reply.text
    body = reply.json()
    assert body["target"]["object_id"] == NEAR_CHAIR.id  # not the most observed one
    assert "planned path" in body["resolution"]["choice"]
    assert [a["object_id"] for a in body["resolution"]["alternatives"]] == [FAR_CHAIR.id]


@pytest.mark.parametrize(
    "query, object_id",
    [("go to the farthest chair", FAR_CHAIR.id), ("go to the chair near the table", FAR_CHAIR.id),
     ("chair #2", FAR_CHAIR.id), ("go to the smallest couch", TWIN_B.id)],
)  # fmt: skip
def test_qualifiers_pick_the_instance(client, query, object_id):
    reply = goal(client, query)
    assert reply.status_code == 201, reply.text
    assert reply.json()["target"]["object_id"] == object_id


def test_an_instance_id_the_registry_does_not_hold_is_a_404_listing_the_instances(client):
    reply = goal(client, "go to chair #42")
    assert reply.status_code == 404
    assert "chair #1" in reply.json()["detail"] and "chair #2" in reply.json()["detail"]


def test_a_qualifier_that_cannot_decide_is_a_409_with_the_candidates(client):
    reply = goal(client, "go to the nearest couch")  # two couches as far by path from the robot
    assert reply.status_code == 409, reply.text
    detail = reply.json()["detail"]
    assert "cannot tell" in detail["message"]
    assert {c["object_id"] for c in detail["candidates"]} == {TWIN_A.id, TWIN_B.id}
