#!/usr/bin/env bash
# Installs the Debian 12 packages the project needs to build and test. Idempotent.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends \
  build-essential cmake ninja-build pkg-config git ca-certificates \
  libvulkan-dev mesa-vulkan-drivers glslc glslang-tools vulkan-validationlayers vulkan-tools \
  libeigen3-dev libjpeg-dev libpng-dev libopencv-dev libopencv-contrib-dev libceres-dev \
  libgtest-dev libbenchmark-dev libcli11-dev nlohmann-json3-dev libopenblas-dev \
  python3-dev pybind11-dev python3-numpy python3-pytest python3-distributed \
  python3-pip python3-setuptools python3-wheel
