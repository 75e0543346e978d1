#!/bin/sh
# Image set-up of docker/Dockerfile (every service): system libraries, then the pinned packages.
set -eu
apt-get update
apt-get install -y --no-install-recommends libusb-1.0-0 libgomp1 libgl1
rm -rf /var/lib/apt/lists/*
pip install --no-cache-dir -c constraints.txt .
useradd --create-home --uid 10001 liftnav
mkdir -p /data && chown liftnav /data  # volumes for map snapshots and the registry
