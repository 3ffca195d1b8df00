#!/usr/bin/env bash
# Installs everything the test suite needs on a fresh Debian 12 machine (as root).
# Idempotent: what is already there is skipped. Used by tools/scripts/test.sh and CI.
set -euo pipefail

APT_PKGS=(socat iproute2 pkg-config protobuf-compiler python3-pip)
# The ground receiver's screen test (irfront-ground inside tmux, read with capture-pane).
APT_PKGS+=(tmux)
# Camera back-ends (cargo features `aravis`, `v4l`) and the Aravis fake camera.
APT_PKGS+=(aravis-tools aravis-tools-cli libaravis-dev libusb-1.0-0-dev libclang-dev)
# The aircraft computer: aarch64 cross build and qemu user emulation.
ARM_PKGS=(rustc-web libstd-rust-web-dev:arm64 gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user-static)
# The aravis back-end for the aircraft: its C libraries for arm64, through multiarch.
ARM_PKGS+=(libaravis-dev:arm64 libusb-1.0-0-dev:arm64)
PIP_PKGS=(pymavlink pyserial mcap mcap-protobuf-support opencv-python-headless numpy)

need_apt=()
for p in "${APT_PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$p")
done
if [ "${IRFRONT_AARCH64:-0}" = 1 ]; then
  dpkg --print-foreign-architectures | grep -qx arm64 || { dpkg --add-architecture arm64; need_update=1; }
  for p in "${ARM_PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need_apt+=("$p")
  done
fi
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: apt-get install ${need_apt[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

need_pip=()
python3 -c 'import pymavlink' 2>/dev/null || need_pip+=(pymavlink)
python3 -c 'import serial' 2>/dev/null || need_pip+=(pyserial)
python3 -c 'import mcap' 2>/dev/null || need_pip+=(mcap)
python3 -c 'import mcap_protobuf' 2>/dev/null || need_pip+=(mcap-protobuf-support)
python3 -c 'import cv2' 2>/dev/null || need_pip+=(opencv-python-headless)
python3 -c 'import numpy' 2>/dev/null || need_pip+=(numpy)
# PyYAML reads the ROS camera_info files back (firmware-app/tests/calib_cli.rs).
python3 -c 'import yaml' 2>/dev/null || need_pip+=(pyyaml)
if [ ${#need_pip[@]} -gt 0 ]; then
  echo "setup: pip install ${need_pip[*]}"
  python3 -m pip install -q --root-user-action=ignore "${need_pip[@]}"
fi
echo "setup: ok"
