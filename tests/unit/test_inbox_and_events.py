"""The two queues between threads: a service's Inbox (bus callbacks -> its worker) and the
gateway's EventHub (bus callbacks -> each dashboard's asyncio queue)."""

import asyncio
import threading

from liftnav.bus import Inbox
from services.gateway.events import CLIENT_QUEUE, POSE_RATE_HZ, EventHub
from tests.unit.test_supervision import SteppedClock


def test_a_full_kind_drops_its_own_oldest_item_and_counts_it():
    inbox = Inbox({"frame": 2, "query": 1})
    for item in ("f1", "q1", "f2", "f3"):
        inbox.put("frame" if item.startswith("f") else "query", item)
    assert inbox.dropped == {"frame": 1}
    assert [inbox.get(timeout_s=0) for _ in range(3)] == [("query", "q1"), ("frame", "f2"), ("frame", "f3")]
    assert inbox.get(timeout_s=0) is None


def test_offer_refuses_at_capacity_so_the_caller_can_say_busy():
    inbox = Inbox({"query": 1})
    assert inbox.offer("query", "a") and not inbox.offer("query", "b")
    assert inbox.dropped == {"query": 1} and inbox.get(timeout_s=0) == ("query", "a")
    assert inbox.offer("query", "c")


def test_a_waiting_worker_wakes_when_a_producer_puts():
    inbox = Inbox({"frame": 4})
    got = []
    worker = threading.Thread(target=lambda: got.append(inbox.get(timeout_s=30)))
    worker.start()
    inbox.put("frame", "f1")
    worker.join(timeout=30)
    assert got == [("frame", "f1")]


def test_the_hub_hands_events_to_every_client_and_paces_poses():
    async def scenario():
        clock = SteppedClock()
        hub = EventHub(clock=clock)
        loop = asyncio.get_running_loop()
        first, second = hub.attach(loop), hub.attach(loop)
        publisher = threading.Thread(  # as Zenoh's callback threads do
            target=lambda: [
                hub.publish("goal", {"robot_id": "r1", "goal_id": "g1"}),
                hub.publish("pose", {"robot_id": "r1", "position": [0, 0, 0]}),
                hub.publish("pose", {"robot_id": "r1", "position": [1, 0, 0]}),  # too soon: dropped
                hub.publish("pose", {"robot_id": "r2", "position": [2, 0, 0]}),  # another robot's own pace
            ]
        )
        publisher.start()
        publisher.join()
        clock.now_s += 1.0 / POSE_RATE_HZ
        hub.publish("pose", {"robot_id": "r1", "position": [3, 0, 0]})
        await asyncio.sleep(0)  # the loop runs the hand-overs
        kinds = [await first.get() for _ in range(first.qsize())]
        assert [await second.get() for _ in range(second.qsize())] == kinds
        assert [(kind, data) for kind, data in kinds] == [
            ("goal", '{"robot_id": "r1", "goal_id": "g1"}'),
            ("pose", '{"robot_id": "r1", "position": [0, 0, 0]}'),
            ("pose", '{"robot_id": "r2", "position": [2, 0, 0]}'),
            ("pose", '{"robot_id": "r1", "position": [3, 0, 0]}'),
        ]
        hub.detach(loop, second)
        for n in range(CLIENT_QUEUE + 3):  # a slow client loses its oldest events
            hub.publish("map", {"robot_id": "r1", "map_version": n})
        await asyncio.sleep(0)
        assert first.qsize() == CLIENT_QUEUE and second.empty()
        assert (await first.get())[1] == '{"robot_id": "r1", "map_version": 3}'
        return hub

    hub = asyncio.run(scenario())
    hub.publish("map", {"robot_id": "r1", "map_version": 0})  # its loop has closed: detached, no error
    assert hub.published == 4 + CLIENT_QUEUE + 3 + 1
