#!/usr/bin/env bash
# Sets up everything `make demo` and `make test` need on a fresh machine:
# the system library Open3D needs, a virtual environment, and the pinned Python packages.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

. scripts/system_packages.sh
need_system_package bootstrap "ldconfig -p | grep -q libusb-1.0.so.0" libusb-1.0-0 "Open3D 0.20 imports only with it"
need_system_package bootstrap "command -v chromedriver" "chromium chromium-driver" \
    "the dashboard's browser test; without them it is skipped" optional
need_system_package bootstrap "command -v openssl" openssl "the TLS bus test makes its certificates with it"

if [ ! -x "$VENV/bin/python" ]; then
    echo "bootstrap: creating the virtual environment $VENV"
    "$PYTHON" -m venv "$VENV"
fi
echo "bootstrap: installing pinned packages (constraints.txt)"
"$VENV/bin/pip" install -q --disable-pip-version-check -c constraints.txt -e '.[test]' 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" || true
"$VENV/bin/python" -c "import open3d, zenoh, torch, fastapi" \
    || { echo "bootstrap: the installed packages do not import; see the messages above" >&2; exit 1; }
# The pretrained detector (DETECTOR_BACKEND=auto on real recordings): converted here, never committed.
MODEL=models/centernet_mb3_coco.onnx
if [ ! -s "$MODEL" ]; then
    echo "bootstrap: making the pretrained detector $MODEL (scripts/make_detector_model.sh)"
    scripts/make_detector_model.sh "$MODEL"
fi
echo "bootstrap: compiling the services' numba kernels into their cache (liftnav_tools/compile_kernels.py)"
"$VENV/bin/python" -m liftnav_tools.compile_kernels
touch "$VENV/.installed"
