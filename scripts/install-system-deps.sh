#!/usr/bin/env bash
# System libraries the project needs beyond PyPI: Mesa's offscreen OpenGL (EGL,
# for pyrender), the browser used by the browser tests, and Krita run headless under
# Xvfb for the paint-file tests (kritarunner needs python3-pyqt5 for its scripts), and a
# C compiler and Python's headers for the renderer's compiled passes (setup.py).
set -euo pipefail
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
    libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 libglx-mesa0 libosmesa6 \
    chromium \
    krita xvfb xauth python3-pyqt5 \
    gcc libc6-dev python3-dev \
    > /dev/null
