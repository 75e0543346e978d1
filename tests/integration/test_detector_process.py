"""The detector as a real process over Zenoh: exact message counts, malformed input survived."""

import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import BusCounters, declare_publisher, subscribe
from liftnav.images import decode_uint16_png
from liftnav.messages import Detections
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from tests.conftest import REAL_DATA
from tests.stack_fixture import Collector, running_stack, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def test_detector_answers_every_frame_once_and_survives_bad_messages(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    frames = [dataset[i] for i in range(0, 60, 6)]
    exact = {"DETECTOR_BACKEND": "sim"} | {  # sim alone: a frame without instances is dropped, not detected
        f"DETECTOR_SIM_{name}": "0"
        for name in (
            "MISS_PROBABILITY",
            "BOX_JITTER_PX",
            "MASK_JITTER_PX",
            "LABEL_CONFUSION_PROBABILITY",
            "FALSE_POSITIVES_PER_FRAME",
        )
    }
    with running_stack(tmp_path, ("detector",), service_env={"detector": exact}) as stack:
        collected = Collector()
        subscription = subscribe(stack.session, keys.detections(ROBOT), Detections, collected, BusCounters())
        # BLOCK: the test counts every message, so none may be dropped under load (the default drops).
        publisher = declare_publisher(stack.session, keys.rgbd(ROBOT))
        good = [frame_message(f, ROBOT, time.time_ns()).encode() for f in frames]
        publisher.put(b"not a liftnav message")
        publisher.put(good[0][:-10])  # truncated
        no_instances = frame_message(frames[0], ROBOT, 0).model_copy(update={"instance_png": None, "frame_id": 999})
        publisher.put(no_instances.encode())
        for payload in good:
            publisher.put(payload)
            time.sleep(0.05)
        # a last frame: once its boxes are back, every frame before it was answered (one queue, in order)
        marker = frame_message(frames[0], ROBOT, time.time_ns()).model_copy(update={"frame_id": 10_000})
        publisher.put(marker.encode())
        until(lambda: any(m.frame_id == 10_000 for m in collected.items), 20, "the last frame's detections")
        received = [m for m in collected.items if m.frame_id != 10_000]
        subscription.undeclare()
        stack.check_alive()
    assert sorted(m.frame_id for m in received) == sorted(f.frame_id for f in frames)
    for message, frame in zip(sorted(received, key=lambda m: m.frame_id), sorted(frames, key=lambda f: f.frame_id)):
        instance = decode_uint16_png(frame.instance_png)
        ids, counts = np.unique(instance, return_counts=True)
        expected = sorted(
            frame.instance_labels[i]
            for i, c in zip(ids.tolist(), counts.tolist())
            if frame.instance_labels.get(i) not in (None, "wall", "floor", "ceiling") and c >= 150
        )
        assert sorted(d.label for d in message.detections) == expected
        assert all(d.mask is not None for d in message.detections)


def test_auto_backend_detects_rendered_frames_with_sim_and_real_frames_with_the_pretrained_model(
    tmp_path, demo_dataset
):
    rendered = open_dataset(demo_dataset)[0]
    real = open_dataset(REAL_DATA / "icl_nuim_livingroom_5f")[0]  # ICL-NUIM: no instance image
    with running_stack(tmp_path, ("detector",)) as stack:  # DETECTOR_BACKEND unset: auto
        collected = Collector()
        subscription = subscribe(stack.session, keys.detections(ROBOT), Detections, collected, BusCounters())
        publisher = declare_publisher(stack.session, keys.rgbd(ROBOT))
        publisher.put(frame_message(rendered, ROBOT, time.time_ns()).encode())
        publisher.put(frame_message(real, ROBOT, time.time_ns()).model_copy(update={"frame_id": 77}).encode())
        received = collected.wait_for(2, timeout_s=30)
        subscription.undeclare()
        stack.check_alive()
    by_frame = {m.frame_id: m for m in received}
    assert sorted(by_frame) == [rendered.frame_id, 77]
    assert by_frame[rendered.frame_id].backend == "sim" and by_frame[rendered.frame_id].evidence is None
    pretrained = by_frame[77]
    assert pretrained.backend == "centernet" and pretrained.evidence is not None  # the model's rules travel
    assert [d.label for d in pretrained.detections] == ["chair"] and pretrained.detections[0].mask is None


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_yolo_backend_serves_an_onnx_model_over_the_bus(tmp_path, demo_dataset):
    from tests.unit.test_yolo_backend import export

    model = export(tmp_path / "seg.onnx", seg=True)
    frame = open_dataset(demo_dataset)[0]  # 320 x 240, as the tiny model's test image
    env = {"detector": {"DETECTOR_BACKEND": "yolo", "DETECTOR_MODEL_PATH": str(model)}}
    with running_stack(tmp_path, ("detector",), service_env=env) as stack:
        collected = Collector()
        subscription = subscribe(stack.session, keys.detections(ROBOT), Detections, collected, BusCounters())
        stack.session.put(keys.rgbd(ROBOT), frame_message(frame, ROBOT, time.time_ns()).encode())
        received = collected.wait_for(1, timeout_s=20)
        subscription.undeclare()
        stack.check_alive()
    assert len(received) == 1 and received[0].backend == "yolo"
    assert [d.label for d in received[0].detections] == ["person", "tv", "couch", "couch"]  # person is prompted
    assert all(d.mask is not None for d in received[0].detections)
