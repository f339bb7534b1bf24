#!/bin/sh
# Installs Prosody's build and test dependencies from Debian 12 packages. Idempotent: installs only
# what is missing, so a second run takes a second. Needs root (or sudo).
set -eu

# clang-14 and its sanitizer and libFuzzer runtimes build the fuzz targets (tests/fuzz, run in CI).
# chromium opens a bake's report.html in the browser test (driven by playwright-core from npm).
packages="build-essential cmake pkg-config ninja-build
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools
  libglm-dev libtinygltf-dev libstb-dev nlohmann-json3-dev libcli11-dev libgtest-dev
  libavformat-dev libavcodec-dev libavutil-dev libswscale-dev libswresample-dev
  libopenimageio-dev openimageio-tools libopencolorio-dev libdlib-dev libdlib-data libopencv-dev ffmpeg espeak-ng libkissfft-dev fonts-dejavu-core
  libmeshoptimizer-dev libwebp-dev libpocketsphinx-dev pocketsphinx-en-us slurm-wlm munge
  clang-14 libclang-rt-14-dev chromium"

missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done

# Node.js and npm run the Khronos glTF validator in the tests (which npm-installs gltf-validator into
# the build tree on first use). Any node will do: a machine with its own (nodesource, nvm) keeps it.
if ! command -v node > /dev/null 2>&1 || ! command -v npm > /dev/null 2>&1; then
  missing="$missing nodejs npm"
fi

if [ -n "$missing" ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "setup: installing$missing"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing
fi
echo "setup: all dependencies present"
