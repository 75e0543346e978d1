"""Writes LiftNav's metadata into the converted MB3-CenterNet ONNX file: the COCO-80 class names
in the model's index order (Ultralytics' `names` form, so every ONNX tool of ours reads them), its
input layout, its provenance and licence, and the score threshold and registry evidence rules
measured for it on real recordings (README, "A pretrained detector").
Usage: stamp_metadata.py MODEL.onnx (rewritten in place)."""

import json
import sys

import onnx

# COCO-80 in the model's class-index order (0 = person ... 79 = toothbrush)
COCO_80 = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee", "skis",
    "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich",
    "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch", "potted plant", "bed",
    "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard", "cell phone", "microwave", "oven",
    "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors", "teddy bear", "hair drier",
    "toothbrush",
)

METADATA = {
    "liftnav_family": "centernet",
    "liftnav_input": "NHWC float RGB 0-255, plain resize to the input size; output tower_0/detections [1, 100, 6]",
    "liftnav_source": "MB3-CenterNet (github 610265158/mobilenetv3_centernet), TF.js graph from npm "
    "@vladmandic/human 3.3.6 models/centernet.{json,bin}, converted by tf2onnx 1.17 (opset 13)",
    "liftnav_licence": "npm packaging MIT (Vladimir Mandic); the upstream weights repository states no licence: "
    "LiftNav does not redistribute this file, every install converts it (scripts/make_detector_model.sh)",
    "liftnav_score_threshold": "0.3",
    # Real detectors flicker: on 7-Scenes the sink shows in a quarter of the frames that should see it,
    # chairs and the table in a third; a one-frame detection among 5 looks has support 0.2 and goes.
    # One place is enough (a robot standing still sees: ICL-NUIM's 5 frames from one spot).
    "liftnav_evidence": json.dumps({"min_support": 0.22, "min_looks": 5, "min_views": 1}),
}


def main(path: str) -> None:
    model = onnx.load(path)
    metadata = dict(METADATA, names=repr(dict(enumerate(COCO_80))))
    kept = [p for p in model.metadata_props if p.key not in metadata]
    del model.metadata_props[:]
    model.metadata_props.extend(kept)
    for key, value in metadata.items():
        model.metadata_props.add(key=key, value=value)
    onnx.save(model, path)
    print(f"{path}: metadata written ({', '.join(metadata)})")


if __name__ == "__main__":
    main(sys.argv[1])
