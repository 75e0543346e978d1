"""The yolo backend on tiny ONNX models with the Ultralytics output layout, exported here by torch,
whose outputs are known exactly: decoded boxes, labels, scores and masks are checked."""

import json

import numpy as np
import pytest
import torch

from services.detector.yolo_backend import RUNTIMES, YoloDetector, YoloParams, class_aware_nms, letterbox

onnx = pytest.importorskip("onnx")
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # torch's legacy exporter, chosen on purpose

NAMES = {0: "tv", 1: "couch", 2: "person"}
INPUT = 320  # the model's square input; the image is 320 x 240, so letterboxing pads 40 px top and bottom
# Candidates (cx, cy, w, h in input pixels; class; score)
CANDIDATES = [
    (100, 140, 60, 40, 0, 0.90),  # tv: kept
    (102, 141, 60, 40, 0, 0.80),  # the same tv again: suppressed by NMS
    (200, 200, 80, 60, 1, 0.70),  # couch: kept
    (260, 100, 40, 80, 2, 0.95),  # person: not in the prompt list
    (40, 60, 20, 20, 1, 0.10),  # below the confidence threshold
    (101, 140, 58, 40, 1, 0.60),  # a couch where the tv is: another class, kept
]


class FixedHead(torch.nn.Module):
    """Emits constant YOLO outputs (connected to the input so the export keeps it)."""

    def __init__(self, predictions: torch.Tensor, prototypes: torch.Tensor | None) -> None:
        super().__init__()
        self.register_buffer("predictions", predictions)
        self.prototypes = None if prototypes is None else torch.nn.Parameter(prototypes, requires_grad=False)

    def forward(self, images):
        zero = 0 * images.mean()
        if self.prototypes is None:
            return self.predictions + zero
        return self.predictions + zero, self.prototypes + zero


SUPPRESSED = 1  # the candidate an end-to-end model's own NMS has removed


def raw_predictions(seg: bool) -> torch.Tensor:
    """[1, 4 + C (+ 32), N]: Ultralytics' raw head."""
    channels = 4 + len(NAMES) + (32 if seg else 0)
    predictions = torch.zeros(1, channels, len(CANDIDATES))
    for n, (cx, cy, w, h, cls, score) in enumerate(CANDIDATES):
        predictions[0, :4, n] = torch.tensor([cx, cy, w, h], dtype=torch.float32)
        predictions[0, 4 + cls, n] = score
        if seg:
            predictions[0, 4 + len(NAMES) + cls, n] = 1.0  # class c's mask is prototype c
    return predictions


def end_to_end_predictions(seg: bool, rows: int = 10) -> torch.Tensor:
    """[1, K, 6 (+ 32)]: an `nms=True` export's rows (x0, y0, x1, y1, score, class, coefficients),
    already suppressed, zero-padded to K."""
    predictions = torch.zeros(1, rows, 6 + (32 if seg else 0))
    kept = [c for n, c in enumerate(CANDIDATES) if n != SUPPRESSED]
    for k, (cx, cy, w, h, cls, score) in enumerate(sorted(kept, key=lambda c: -c[5])):
        predictions[0, k, :6] = torch.tensor([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, score, cls])
        if seg:
            predictions[0, k, 6 + cls] = 1.0
    return predictions


def export(path, *, seg: bool, end_to_end: bool = False, dynamic: bool = False, imgsz: str | None = None):
    predictions = end_to_end_predictions(seg) if end_to_end else raw_predictions(seg)
    prototypes = None
    if seg:
        prototypes = torch.full((1, 32, INPUT // 4, INPUT // 4), -8.0)
        prototypes[0, 0, 30:36, 20:28] = 8.0  # a tv-shaped blob: input rows 120-144, columns 80-112
        prototypes[0, 1, :, :] = 8.0  # the couch prototype covers everything: its mask is its box
        prototypes[0, 2, 15:35, 60:70] = 8.0  # the person's (a detection with an empty mask is dropped)
    outputs = ["output0", "output1"] if seg else ["output0"]
    torch.onnx.export(
        FixedHead(predictions, prototypes).eval(),
        torch.zeros(1, 3, INPUT, INPUT),
        str(path),
        dynamo=False,
        input_names=["images"],
        output_names=outputs,
        dynamic_axes={"images": {2: "height", 3: "width"}} if dynamic else None,
    )
    model = onnx.load(str(path))
    model.metadata_props.add(key="names", value=str(NAMES))  # as Ultralytics writes it
    if imgsz is not None:
        model.metadata_props.add(key="imgsz", value=imgsz)
    onnx.save(model, str(path))
    return path


IMAGE = np.zeros((240, 320, 3), np.uint8)
PROMPT = ("tv", "couch", "chair")


def expected_box(cx, cy, w, h):
    return (cx - w / 2, cy - h / 2 - 40, cx + w / 2, cy + h / 2 - 40)  # minus the top padding


def test_detect_head_decodes_boxes_labels_and_scores_exactly(tmp_path):
    detector = YoloDetector(export(tmp_path / "detect.onnx", seg=False), prompt_labels=PROMPT)
    assert detector.names == ["tv", "couch", "person"] and detector.input_hw == (INPUT, INPUT)
    found = detector.detect(IMAGE)
    assert [(d.label, round(d.score, 6)) for d in found] == [("tv", 0.9), ("couch", 0.7), ("couch", 0.6)]
    for detection, candidate in zip(found, (CANDIDATES[0], CANDIDATES[2], CANDIDATES[5])):
        np.testing.assert_allclose(detection.box_xyxy_px, expected_box(*candidate[:4]), atol=1e-4)
        assert detection.mask is None
    everything = YoloDetector(tmp_path / "detect.onnx", params=YoloParams(confidence_threshold=0.05)).detect(IMAGE)
    assert sorted(d.label for d in everything) == ["couch", "couch", "couch", "person", "tv"]


def test_seg_head_assembles_masks_cropped_to_their_boxes(tmp_path):
    detector = YoloDetector(export(tmp_path / "seg.onnx", seg=True), prompt_labels=PROMPT)
    tv, couch, couch_on_tv = detector.detect(IMAGE)
    assert tv.mask.shape == (240, 320)
    # The tv prototype blob covers input rows 120-144 (image rows 80-104), columns 80-112, inside its box
    # (image x 70-130, y 80-120): the mask is the blob.
    expected = np.zeros((240, 320), bool)
    expected[80:104, 80:112] = True
    assert (tv.mask & ~expected).sum() <= 2 * (24 + 32)  # at most the bilinear edge
    assert tv.mask[82:102, 82:110].all() and not tv.mask[110:, :].any()
    # The couch prototype is everywhere: the mask is exactly its box.
    x0, y0, x1, y1 = (int(v) for v in expected_box(*CANDIDATES[2][:4]))
    box = np.zeros((240, 320), bool)
    box[y0:y1, x0:x1] = True
    assert (couch.mask ^ box).sum() <= 2 * ((x1 - x0) + (y1 - y0))
    assert couch.mask[y0 + 2 : y1 - 2, x0 + 2 : x1 - 2].all() and not couch.mask[: y0 - 2].any()


def test_names_file_overrides_the_metadata(tmp_path):
    model = export(tmp_path / "detect.onnx", seg=False)
    (tmp_path / "names.txt").write_text("television\nsofa\nhuman\n")
    assert YoloDetector(model, names_path=tmp_path / "names.txt").names == ["television", "sofa", "human"]
    (tmp_path / "names.json").write_text(json.dumps({"0": "a", "1": "b", "2": "c"}))
    assert YoloDetector(model, names_path=tmp_path / "names.json").names == ["a", "b", "c"]
    (tmp_path / "two.txt").write_text("a\nb\n")
    with pytest.raises(
        ValueError, match=r"does not run on .*: the model outputs \[1, 7, 6\]; 2 classes need \[1, 6, N\]"
    ):
        YoloDetector(model, names_path=tmp_path / "two.txt")  # refused at load, not at every frame


def test_letterbox_keeps_the_aspect_and_centres():
    padded, scale, pad = letterbox(np.full((240, 320, 3), 200, np.uint8), (320, 320))
    assert scale == 1.0 and pad == (0, 40)
    assert (padded[:40] == 114).all() and (padded[40:280] == 200).all() and (padded[280:] == 114).all()


def test_nms_keeps_the_best_of_overlapping_boxes_of_each_class():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30], [1, 1, 11, 11]], float)
    scores = np.array([0.5, 0.9, 0.3, 0.6])
    assert class_aware_nms(boxes, scores, np.array([0, 0, 0, 0]), 0.45).tolist() == [1, 2]
    assert class_aware_nms(boxes, scores, np.array([0, 0, 0, 1]), 0.45).tolist() == [1, 3, 2]  # classes apart


def greedy_nms_iou(boxes, scores, iou_threshold):
    """The textbook greedy NMS (IoU of xyxy boxes), as the reference."""
    order, kept = list(np.argsort(-scores, kind="stable")), []
    while order:
        best = order.pop(0)
        kept.append(best)
        lo, hi = np.maximum(boxes[best, :2], boxes[order, :2]), np.minimum(boxes[best, 2:], boxes[order, 2:])
        inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
        union = np.prod(boxes[best, 2:] - boxes[best, :2]) + np.prod(boxes[order, 2:] - boxes[order, :2], axis=1)
        order = [o for o, iou in zip(order, inter / (union - inter)) if iou <= iou_threshold]
    return kept


def test_opencv_nms_matches_greedy_nms_on_random_boxes():
    rng = np.random.default_rng(0)
    for _ in range(20):
        corners = rng.uniform(0, 200, (60, 2))
        boxes = np.hstack([corners, corners + rng.uniform(10, 80, (60, 2))])
        scores, classes = rng.uniform(0.3, 1.0, 60), rng.integers(0, 3, 60)
        expected = sorted(
            (
                i
                for c in range(3)
                for i in np.flatnonzero(classes == c)[greedy_nms_iou(boxes[classes == c], scores[classes == c], 0.45)]
            ),
            key=lambda i: -scores[i],
        )
        assert class_aware_nms(boxes, scores, classes, 0.45).tolist() == expected


def test_backends_by_name_build_from_the_settings_and_detect_a_frame(tmp_path):
    from typing import get_args

    from liftnav.images import encode_png
    from liftnav.messages import CameraIntrinsics, RGBDFrame
    from services.detector.backends import MODULES, load_backend
    from services.detector.settings import DetectorSettings

    assert set(get_args(DetectorSettings.model_fields["backend"].annotation)) == set(MODULES)
    model = export(tmp_path / "detect.onnx", seg=False)
    height, width = IMAGE.shape[:2]
    frame = RGBDFrame(
        robot_id="r1",
        frame_id=3,
        stamp_ns=1,
        intrinsics=CameraIntrinsics(
            fx_px=300, fy_px=300, cx_px=width / 2, cy_px=height / 2, width_px=width, height_px=height
        ),
        world_from_camera=np.eye(4).tolist(),
        depth_png=encode_png(np.full((height, width), 1000, np.uint16)),
        depth_scale_per_m=1000.0,
        color_encoding="png",
        color=encode_png(IMAGE),
    )
    yolo = load_backend(DetectorSettings(backend="yolo", model_path=model))
    assert (yolo.name, yolo.device) == ("yolo", "CPU") and yolo.engine == "onnxruntime-cpu"
    shape, found = yolo.detect(frame)
    assert shape == (height, width) and found == YoloDetector(model, prompt_labels=DetectorSettings().labels).detect(
        IMAGE
    )
    sim = load_backend(DetectorSettings(backend="sim"))
    with pytest.raises(ValueError, match="the sim backend needs the frame's instance image"):
        sim.detect(frame)


@pytest.mark.parametrize("seg", [False, True], ids=["detect", "seg"])
def test_end_to_end_exports_decode_as_the_raw_head_does(tmp_path, seg):
    """An `nms=True` export ([1, K, 6] detect, [1, K, 38] seg, rows already suppressed): the same
    boxes, labels, scores and masks as the raw head's after our NMS."""
    raw = YoloDetector(export(tmp_path / "raw.onnx", seg=seg), prompt_labels=PROMPT).detect(IMAGE)
    end_to_end = YoloDetector(export(tmp_path / "e2e.onnx", seg=seg, end_to_end=True), prompt_labels=PROMPT)
    found = end_to_end.detect(IMAGE)
    assert [(d.label, round(d.score, 6)) for d in found] == [("tv", 0.9), ("couch", 0.7), ("couch", 0.6)]
    for ours, theirs in zip(found, raw):
        assert ours.label == theirs.label
        np.testing.assert_allclose(ours.box_xyxy_px, theirs.box_xyxy_px, atol=1e-4)
        if seg:
            np.testing.assert_array_equal(ours.mask, theirs.mask)
        else:
            assert ours.mask is None


def test_the_input_size_is_the_models_then_the_metadatas_imgsz_then_the_setting(tmp_path):
    static = YoloDetector(export(tmp_path / "static.onnx", seg=False))
    assert (static.input_hw, static.input_source) == ((INPUT, INPUT), "the model's input")
    dynamic = YoloDetector(export(tmp_path / "dynamic.onnx", seg=False, dynamic=True, imgsz=f"[{INPUT}, {INPUT}]"))
    assert (dynamic.input_hw, dynamic.input_source) == ((INPUT, INPUT), "the metadata's imgsz")
    assert [d.box_xyxy_px for d in dynamic.detect(IMAGE)] == [d.box_xyxy_px for d in static.detect(IMAGE)]
    bare = YoloDetector(export(tmp_path / "bare.onnx", seg=False, dynamic=True))
    assert bare.input_hw == (640, 640) and "no imgsz in the metadata" in bare.input_source
    chosen = YoloDetector(tmp_path / "bare.onnx", input_size_px=INPUT)
    assert (chosen.input_hw, chosen.input_source) == ((INPUT, INPUT), "DETECTOR_INPUT_SIZE_PX")


def test_a_model_that_knows_none_of_the_labels_is_refused_and_one_that_does_says_so(tmp_path, caplog):
    from liftnav.service_runtime import Unusable
    from services.detector.backends import load_backend
    from services.detector.settings import DetectorSettings

    model = export(tmp_path / "detect.onnx", seg=False)
    with pytest.raises(Unusable, match="none of DETECTOR_LABELS is a class of .*its classes: tv, couch, person"):
        load_backend(DetectorSettings(backend="yolo", model_path=model, labels=("refrigerator", "bed")))
    with caplog.at_level("WARNING"):
        load_backend(DetectorSettings(backend="yolo", model_path=model, labels=("tv", "bed")))
    (line,) = [r.getMessage() for r in caplog.records if "yolo model" in r.getMessage()]
    assert "3 classes: tv, couch, person; detecting tv (not classes of the model: bed)" in line
    assert f"input {INPUT}x{INPUT} from the model's input" in line


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_graph_out_of_topological_order_runs_sorted_and_a_broken_one_is_refused_at_load(tmp_path, caplog, runtime):
    """Ultralytics' fp16 exports list their nodes out of order: onnx.checker rejects them and
    OpenCV DNN failed at setInput on every frame. Here the nodes of a seg export are reversed."""
    model = onnx.load(str(export(tmp_path / "seg.onnx", seg=True)))
    nodes = list(model.graph.node)
    del model.graph.node[:]
    model.graph.node.extend(reversed(nodes))
    onnx.save(model, str(tmp_path / "reversed.onnx"))
    with pytest.raises(onnx.checker.ValidationError, match="topologically sorted"):
        onnx.checker.check_model(model)
    with caplog.at_level("WARNING"):
        detector = YoloDetector(tmp_path / "reversed.onnx", prompt_labels=PROMPT, runtime=runtime)
    sorted_for_opencv = any("out of topological order" in r.getMessage() for r in caplog.records)
    assert sorted_for_opencv == (runtime == "opencv-dnn")  # onnxruntime orders the graph itself
    expected = YoloDetector(tmp_path / "seg.onnx", prompt_labels=PROMPT).detect(IMAGE)
    found = detector.detect(IMAGE)
    assert [(d.label, d.box_xyxy_px) for d in found] == [(e.label, e.box_xyxy_px) for e in expected]
    del model.graph.node[0]  # the last node: now the output is produced by nothing
    onnx.save(model, str(tmp_path / "broken.onnx"))
    refusal = "is produced by nothing in the graph" if runtime == "opencv-dnn" else "onnxruntime cannot load"
    with pytest.raises(ValueError, match=refusal):
        YoloDetector(tmp_path / "broken.onnx", runtime=runtime)
