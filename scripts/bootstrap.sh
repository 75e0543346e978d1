#!/usr/bin/env bash
# Sets up everything `make demo` and `make test` need on a fresh machine:
# the system library Open3D needs, a virtual environment, and the pinned Python packages.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}

# Open3D 0.20 imports only with libusb-1.0 present.
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    if [ "$(id -u)" = "0" ]; then
        echo "bootstrap: installing the system package libusb-1.0-0 (Open3D needs it)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
    else
        echo "bootstrap: Open3D needs the system library libusb-1.0-0, which is missing." >&2
        echo "bootstrap: install it as root (sudo apt-get install libusb-1.0-0) and run make again." >&2
        exit 1
    fi
fi

# The dashboard's browser test drives Debian's chromium through chromium-driver.
if ! command -v chromedriver >/dev/null 2>&1; then
    if [ "$(id -u)" = "0" ]; then
        echo "bootstrap: installing chromium and chromium-driver (the dashboard's browser test)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium chromium-driver >/dev/null
    else
        echo "bootstrap: chromium-driver is missing; the dashboard's browser test will be skipped" >&2
        echo "bootstrap: (as root: apt-get install chromium chromium-driver)" >&2
    fi
fi

# The bus-security test makes its certificates with openssl (deploy/zenoh/make-certs.sh).
if ! command -v openssl >/dev/null 2>&1; then
    if [ "$(id -u)" = "0" ]; then
        echo "bootstrap: installing openssl (certificates for the TLS bus test)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends openssl >/dev/null
    else
        echo "bootstrap: openssl is missing; install it (apt-get install openssl) for the TLS bus test" >&2
        exit 1
    fi
fi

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
touch "$VENV/.installed"
