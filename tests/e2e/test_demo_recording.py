"""`make demo`'s session as it records it (out/demo.mcap), opened with MCAP's own reader and
decoded with the Foxglove schemas the file carries (protobuf descriptors): the camera frames,
the map's occupied cells, the lifted objects with the tv among them, and the trajectory that
"go to the tv" sent, point for point the length the demo reports.

Its own stack: it is `make demo`'s, run as the demo runs it."""

import json
from collections import Counter

import cv2
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from liftnav.polyline import path_length_m
from liftnav_tools.demo import run_demo

pytestmark = pytest.mark.e2e


def read_mcap(path) -> tuple[dict[str, str], Counter, dict[str, list]]:
    """(topic -> schema name, messages per topic, topic -> decoded messages)."""
    classes, decoded, counts = {}, {}, Counter()
    with open(path, "rb") as file:
        reader = make_reader(file)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            if schema.id not in classes:
                pool = descriptor_pool.DescriptorPool()
                for descriptor in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                    pool.Add(descriptor)
                classes[schema.id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            counts[channel.topic] += 1
            decoded.setdefault(channel.topic, []).append(classes[schema.id].FromString(message.data))
    return schemas, counts, decoded


def test_the_demo_session_opens_as_mcap_with_foxglove_schemas(tmp_path):
    summary = run_demo(tmp_path)
    schemas, counts, messages = read_mcap(tmp_path / "demo.mcap")
    assert schemas == {
        "/camera/image": "foxglove.CompressedImage",
        "/camera/calibration": "foxglove.CameraCalibration",
        "/tf": "foxglove.FrameTransform",
        "/map": "foxglove.PointCloud",
        "/objects": "foxglove.SceneUpdate",
        "/trajectories": "foxglove.SceneUpdate",
    }
    assert counts["/camera/image"] == counts["/tf"] == 120 and counts["/map"] >= 1 and counts["/trajectories"] == 1
    image = messages["/camera/image"][60]
    assert image.format == "jpeg" and cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_COLOR).shape == (
        240,
        320,
        3,
    )
    cloud = messages["/map"][-1]
    assert cloud.point_stride == 12 and len(cloud.data) // 12 > 1000  # occupied cells' centres
    labels = {text.text.split(" #")[0] for entity in messages["/objects"][-1].entities for text in entity.texts}
    assert {"tv", "couch"} <= labels
    line = messages["/trajectories"][0].entities[0].lines[0]
    points = np.array([[p.x, p.y, p.z] for p in line.points])
    assert path_length_m(points) == pytest.approx(summary["path_length_m"], abs=1e-3)
    assert json.loads((tmp_path / "demo.json").read_text())["recording"].startswith(str(tmp_path / "demo.mcap"))
