"""The pretrained detector (MB3-CenterNet, models/centernet_mb3_coco.onnx, made by `make setup`) on
frames made by real sensors and renderers nobody on this project wrote, and the `auto` backend
that picks it for frames without a renderer's instance image."""

import logging

import pytest

from liftnav.images import decode_rgb
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from services.detector.auto_backend import AutoBackend
from services.detector.backends import load_backend
from services.detector.centernet_backend import PRETRAINED_MODEL_PATH, CenterNetDetector, is_centernet
from services.detector.check_model import read_image_rgb
from services.detector.settings import DetectorSettings
from services.detector.sim_backend import SimBackend, SimDetectorParams
from tests.conftest import REAL_DATA

ICL_CHAIR_FRAME = REAL_DATA / "icl_nuim_livingroom_5f" / "color" / "00000.jpg"
TUM = REAL_DATA / "tum_rgbd_dataset_freiburg1_xyz_2frames"


def _iou(a, b) -> float:
    x0, y0, x1, y1 = max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


@pytest.fixture(scope="module")
def detector():
    assert PRETRAINED_MODEL_PATH.is_file(), f"{PRETRAINED_MODEL_PATH} is missing: run make setup"
    return CenterNetDetector(PRETRAINED_MODEL_PATH)


def test_the_pretrained_model_carries_its_names_threshold_and_evidence(detector):
    assert is_centernet(PRETRAINED_MODEL_PATH)
    assert len(detector.names) == 80 and detector.names[56] == "chair" and detector.names[62] == "tv"
    assert detector.threshold_source == "the model's metadata" and detector.params.confidence_threshold == 0.3
    assert detector.evidence.min_views == 1 and 0 < detector.evidence.min_support < 0.34


def test_it_finds_the_icl_nuim_chair_where_it_stands(detector):
    # The chair's box drawn by hand on the picture (its seat and rockers; the model's box leaves
    # the backrest's top out, as its detections do at this score).
    (chair,) = [d for d in detector.detect(read_image_rgb(ICL_CHAIR_FRAME)) if d.label == "chair"]
    assert chair.score >= 0.4 and chair.mask is None
    assert _iou(chair.box_xyxy_px, (335, 110, 612, 385)) > 0.6


def test_it_sees_the_tum_desk_and_boxes_stay_in_the_image(detector):
    frame = open_dataset(TUM)[0]
    found = detector.detect(decode_rgb(frame.color))
    assert {"cup", "keyboard"} <= {d.label for d in found}
    for d in found:
        x0, y0, x1, y1 = d.box_xyxy_px
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480


def test_an_explicit_threshold_overrides_the_metadata(detector):
    strict = CenterNetDetector(PRETRAINED_MODEL_PATH, confidence_threshold=0.55)
    assert strict.threshold_source == "DETECTOR_CONFIDENCE_THRESHOLD"
    assert strict.detect(read_image_rgb(ICL_CHAIR_FRAME)) == []  # the chair's 0.51 is under it


def test_auto_takes_sim_for_rendered_frames_and_the_model_for_the_rest(caplog, demo_dataset):
    backend = load_backend(DetectorSettings())
    assert isinstance(backend, AutoBackend) and backend.pretrained is not None
    rendered = frame_message(open_dataset(demo_dataset)[0], "robot1", 1)
    real = frame_message(open_dataset(REAL_DATA / "icl_nuim_livingroom_5f")[0], "robot1", 2)
    with caplog.at_level(logging.INFO, logger="services.detector.auto_backend"):
        assert backend.for_frame(rendered).name == "sim"
        assert backend.for_frame(real).name == "centernet"
        assert backend.for_frame(real).name == "centernet"
    switches = [r.getMessage() for r in caplog.records if r.name == "services.detector.auto_backend"]
    assert len(switches) == 2 and "centernet" in switches[1]  # logged when it changes, not every frame
    (_, found) = backend.for_frame(real).detect(real)
    assert [d.label for d in found] == ["chair"]


def test_auto_without_the_model_still_serves_rendered_worlds_and_says_why_it_drops_the_rest(demo_dataset):
    backend = AutoBackend(SimBackend(SimDetectorParams()), None, "the pretrained detector X is missing; make it")
    rendered = frame_message(open_dataset(demo_dataset)[0], "robot1", 1)
    assert backend.for_frame(rendered).name == "sim"
    real = rendered.model_copy(update={"instance_png": None})
    with pytest.raises(ValueError, match="no instance image and the pretrained detector X is missing"):
        backend.for_frame(real)


def test_a_missing_model_named_for_centernet_refuses_to_start(tmp_path):
    from liftnav.service_runtime import Unusable

    settings = DetectorSettings(backend="centernet", model_path=tmp_path / "absent.onnx")
    with pytest.raises(Unusable, match="absent.onnx is missing; make it with scripts/make_detector_model.sh"):
        load_backend(settings)
