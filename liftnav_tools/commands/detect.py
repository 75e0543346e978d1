"""liftnav detect: a detector checked on pictures."""

from liftnav_tools.commands.arguments import positive_float, positive_int


def _detect(args) -> None:
    from services.detector import check_model

    check_model.run(args)  # the detector's own tool


def add_to(commands) -> None:
    detect = commands.add_parser("detect", help="a detector checked on pictures (the pretrained one unless --model)")
    detect.add_argument("images", nargs="+", help="pictures (any format OpenCV reads)")
    detect.add_argument(
        "--model", default="", help="an ONNX detector: Ultralytics (detect/seg, raw or end-to-end) or CenterNet; "
        "default: the pretrained MB3-CenterNet (models/centernet_mb3_coco.onnx)"
    )  # fmt: skip
    detect.add_argument("--labels", default="", help="comma-separated classes to keep (default: every class)")
    detect.add_argument("--names", default="", help="class names file, over the model's metadata")
    detect.add_argument(
        "--conf", type=positive_float, default=None, help="confidence threshold (YOLO 0.25, CenterNet its metadata's)"
    )
    detect.add_argument("--input-size", type=positive_int, default=None, help="square input size, over the model's")
    detect.add_argument("--runtime", choices=["onnxruntime", "opencv-dnn"], default="onnxruntime")
    detect.add_argument("--out", default="", help="overlay picture (a folder when several images are given)")
    detect.add_argument("--json", action="store_true")
    detect.set_defaults(func=_detect)
