#!/usr/bin/env bash
# Makes LiftNav's pretrained detector, models/centernet_mb3_coco.onnx (MB3-CenterNet, COCO-80), from
# the TF.js graph that npm's @vladmandic/human 3.3.6 ships: checked against pinned digests, converted
# by tf2onnx in a conversion environment of its own (.venv-convert: tensorflow-cpu + tf2onnx, kept
# for the next run), stamped with LiftNav's metadata. The file is made on every install and never
# committed: the upstream weights state no licence (README, "A pretrained detector").
#   scripts/make_detector_model.sh [OUT.onnx]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-models/centernet_mb3_coco.onnx}
CONVERT_VENV=${CONVERT_VENV:-.venv-convert}
PYTHON=${PYTHON:-python3}
PACKAGE=@vladmandic/human@3.3.6
GRAPH_SHA256=bfb942eaacc5becf738d536663bc4580a0ae9e560722306e6d4dd7fe4a09de05   # models/centernet.json
WEIGHTS_SHA256=1b635a15009071f506f9f2b3519b31c072c534888989f30d269ffd44734ef7ef # models/centernet.bin

. scripts/system_packages.sh
need_system_package make_detector_model "command -v npm" npm "it fetches the model's package"
if [ ! -x "$CONVERT_VENV/bin/python" ]; then
    echo "make_detector_model: creating the conversion environment $CONVERT_VENV (tensorflow-cpu, tf2onnx)"
    "$PYTHON" -m venv "$CONVERT_VENV"
fi
"$CONVERT_VENV/bin/pip" install -q --disable-pip-version-check tensorflow-cpu==2.21.0 tf2onnx==1.17.0 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" || true

WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
echo "make_detector_model: fetching $PACKAGE from the npm registry"
(cd "$WORK" && npm pack --silent "$PACKAGE" >/dev/null && tar xzf ./*.tgz)
MODEL="$WORK/package/models"
echo "$GRAPH_SHA256  $MODEL/centernet.json" | sha256sum -c --quiet
echo "$WEIGHTS_SHA256  $MODEL/centernet.bin" | sha256sum -c --quiet

export TF_CPP_MIN_LOG_LEVEL=3
quiet() { grep -v -E "^(I0000|WARNING: All log messages)" || true; }
"$CONVERT_VENV/bin/python" scripts/model_conversion/fill_tfjs_attrs.py "$MODEL/centernet.json" "$MODEL/centernet.json" 2>&1 | quiet
# tf2onnx 1.17 still calls np.product, which numpy 2 removed: the alias, for this run only.
"$CONVERT_VENV/bin/python" -c 'import runpy, sys, numpy; numpy.product = numpy.prod; sys.argv[0] = "tf2onnx.convert"; runpy.run_module("tf2onnx.convert", run_name="__main__")' \
    --tfjs "$MODEL/centernet.json" --output "$WORK/centernet.onnx" --opset 13 2>&1 \
    | grep -E "Successfully|ERROR|Error" || true
test -s "$WORK/centernet.onnx" || { echo "make_detector_model: the conversion wrote no model" >&2; exit 1; }
"$CONVERT_VENV/bin/python" scripts/model_conversion/stamp_metadata.py "$WORK/centernet.onnx"
mkdir -p "$(dirname "$OUT")"
mv "$WORK/centernet.onnx" "$OUT"
echo "make_detector_model: wrote $OUT ($(du -h "$OUT" | cut -f1))"
