#!/bin/sh
# Installs Prosody's build and test dependencies from Debian 12 packages. Idempotent: installs only
# what is missing, so a second run takes a second. Needs root (or sudo).
set -eu

# clang-14 and its sanitizer and libFuzzer runtimes build the fuzz targets (tests/fuzz, run in CI).
# chromium opens a bake's report.html in the browser test (driven by playwright-core from npm).
packages="build-essential cmake pkg-config ninja-build
  libvulkan-dev vulkan-validationlayers glslang-tools
  libglm-dev libtinygltf-dev libstb-dev nlohmann-json3-dev libcli11-dev libgtest-dev
  libavformat-dev libavcodec-dev libavutil-dev libswscale-dev libswresample-dev
  libopenimageio-dev openimageio-tools libopencolorio-dev libdlib-dev libdlib-data libopencv-dev ffmpeg espeak-ng libkissfft-dev fonts-dejavu-core
  libmeshoptimizer-dev libwebp-dev libpocketsphinx-dev pocketsphinx-en-us slurm-wlm munge
  clang-14 libclang-rt-14-dev chromium"

# Mesa's Vulkan drivers (lavapipe; RADV and ANV on a GPU). On Debian 12 they come from Debian's own
# bookworm-backports, Mesa 25.0: its lavapipe renders a line 12-18% faster than Debian 12's 22.3
# (README, "Speed and benchmarks"), and the tests pass on both. Backports are installed only where
# asked for (apt-get -t): the rest of Mesa comes along (its OpenGL drivers and libgallium, which must
# match, and libdrm), everything else keeps Debian 12's packages. PROSODY_MESA=stock keeps Debian
# 12's own Mesa; another release gets its own.
VERSION_CODENAME=""
[ -r /etc/os-release ] && . /etc/os-release
backports=""
if [ "${VERSION_CODENAME:-}" = bookworm ] && [ "${PROSODY_MESA:-}" != stock ]; then
  backports=bookworm-backports
  mesa=$(dpkg-query -W -f='${Status} ${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  case "$mesa" in
    "install ok installed "*) dpkg --compare-versions "${mesa##* }" ge 25 || mesa="" ;;
    *) mesa="" ;;
  esac
else
  packages="$packages mesa-vulkan-drivers"
  mesa=present
fi

missing=""
for p in $packages; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done

# Node.js and npm run the Khronos glTF validator in the tests (which npm-installs gltf-validator into
# the build tree on first use). Any node will do: a machine with its own (nodesource, nvm) keeps it.
if ! command -v node > /dev/null 2>&1 || ! command -v npm > /dev/null 2>&1; then
  missing="$missing nodejs npm"
fi

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
if [ -z "$mesa" ] && ! grep -rqs "^[^#]*$backports" /etc/apt/sources.list /etc/apt/sources.list.d; then
  echo "setup: adding Debian's $backports to apt's sources (for mesa-vulkan-drivers)"
  printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    "$backports" | $sudo tee /etc/apt/sources.list.d/$backports.sources > /dev/null
fi
if [ -n "$missing" ] || [ -z "$mesa" ]; then
  $sudo apt-get update -qq || echo "setup: apt-get update reported errors (above)" >&2
fi
if [ -n "$missing" ]; then
  echo "setup: installing$missing"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing
fi
if [ -z "$mesa" ]; then
  echo "setup: installing mesa-vulkan-drivers from $backports"
  if ! DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends -t "$backports" mesa-vulkan-drivers; then
    echo "setup: $backports unavailable: Debian 12's own mesa-vulkan-drivers instead (Prosody renders 12-18% faster with the newer one)" >&2
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers
  fi
fi
echo "setup: all dependencies present"
