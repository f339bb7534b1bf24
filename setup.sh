#!/bin/sh
# Installs Prosody's build and test dependencies from Debian 12 packages. Idempotent: installs only
# what is missing, so a second run takes a second. Needs root (or sudo).
set -eu

# What the build links and includes. A -dev package whose CMake or pkg-config file links a library
# its own dependencies do not bring in gets that library's package here too, with the reason;
# tests/link_closure_test.py checks the generated link lines against this list's closure.
#   the toolchain; Vulkan with its validation layer (on in every test) and glslang (the shaders);
#   GLM, tinygltf (and its stb), nlohmann-json, CLI11, GoogleTest; libav (decode, encode, scale,
#   resample); OpenImageIO with its tools and OpenColorIO (EXR/PNG, ACEScg); OpenCV's calib3d (the
#   actor's head pose); kissfft (the pitch and band analysis); meshoptimizer and libwebp (compressed
#   characters); PocketSphinx with its US English model (transcript alignment); dlib with its face
#   models (the actor's landmarks).
packages="build-essential cmake pkg-config ninja-build
  libvulkan-dev vulkan-validationlayers glslang-tools
  libglm-dev libtinygltf-dev libstb-dev nlohmann-json3-dev libcli11-dev libgtest-dev
  libavformat-dev libavcodec-dev libavutil-dev libswscale-dev libswresample-dev
  libopenimageio-dev openimageio-tools libopencolorio-dev libopencv-dev libkissfft-dev
  libmeshoptimizer-dev libwebp-dev libpocketsphinx-dev pocketsphinx-en-us
  libdlib-dev libdlib-data"
# dlib's CMake package (dlib.cmake) links libblas.so, liblapack.so and libjpeg.so by path;
# libdlib-dev depends on none of their -dev packages (only the runtimes come, through libdlib19.1).
packages="$packages libblas-dev liblapack-dev libjpeg-dev"
# GTest's CMake config reads GMock's targets where they are installed (an OPTIONAL include): with
# libgmock-dev every machine configures from the same files, which the closure test checks.
packages="$packages libgmock-dev"
# What the tests run: ffmpeg and ffprobe read the outputs back, espeak-ng speaks the demo and test
# lines, the DejaVu font burns in the review's captions, Slurm and munge make the localhost cluster
# of the farm test, python3 runs the link-closure test, clang-14 with its sanitizer and libFuzzer
# runtimes builds the fuzz targets (tests/fuzz, run in CI), and chromium opens a bake's report.html
# in the browser test (driven by playwright-core from npm, pinned to a version Debian's Node.js 18 runs),
# and Blender imports every baked GLB and takes the MOV and EXR outputs in its sequencer (52 MB; its
# glTF importer needs NumPy, which Debian's blender package does not bring).
packages="$packages ffmpeg espeak-ng fonts-dejavu-core slurm-wlm munge python3
  clang-14 libclang-rt-14-dev chromium blender python3-numpy"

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

# --print-packages: the list, one a line, for tests/link_closure_test.py (nothing installed).
if [ "${1:-}" = --print-packages ]; then
  for p in $packages mesa-vulkan-drivers; do echo "$p"; done
  exit 0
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
# The Debian archive this machine already uses, read from apt's own sources (deb822 .sources and
# one-line .list files): the first enabled "deb" entry whose suites include the release itself.
# Prints "URI KEYRING" (the keyring empty where the entry names none). Nothing here names a host.
release_archive() {
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [ -r "$f" ] || continue
    case "$f" in
      *.sources) awk -v suite="$1" '
          function flush() {
            if (types ~ /(^| )deb( |$)/ && (" " suites " ") ~ (" " suite " ") && enabled != "no" && uris != "")
              { split(uris, u, " "); print u[1], (signed ~ /^\//) ? signed : ""; found = 1; exit }
            types = suites = uris = signed = enabled = ""
          }
          /^[[:space:]]*#/ { next }
          /^[[:space:]]*$/ { flush(); next }
          /^[^[:space:]]+:/ {
            key = tolower(substr($0, 1, index($0, ":") - 1)); value = substr($0, index($0, ":") + 1)
            gsub(/^[[:space:]]+|[[:space:]]+$/, "", value); gsub(/[[:space:]]+/, " ", value)
            if (key == "types") types = value; else if (key == "suites") suites = value
            else if (key == "uris") uris = value; else if (key == "signed-by") signed = value
            else if (key == "enabled") enabled = tolower(value)
            next
          }
          END { if (!found) flush() }' "$f" ;;
      *) awk -v suite="$1" '
          $1 == "deb" {
            i = 2; signed = ""
            if ($2 ~ /^\[/) {
              for (; i <= NF; i++) {
                if ($i ~ /^\[?signed-by=/) { signed = $i; sub(/^\[?signed-by=/, "", signed); sub(/\]$/, "", signed) }
                if ($i ~ /\]$/) { i++; break }
              }
            }
            if ($(i + 1) == suite) { print $i, (signed ~ /^\//) ? signed : ""; exit }
          }' "$f" ;;
    esac
  done | head -n 1
}

if [ -z "$mesa" ] && ! grep -rqs "^[^#]*$backports" /etc/apt/sources.list /etc/apt/sources.list.d; then
  archive=$(release_archive "$VERSION_CODENAME")
  if [ -n "$archive" ]; then
    uri=${archive%% *} keyring=${archive#* }
    [ -n "$keyring" ] || [ ! -r /usr/share/keyrings/debian-archive-keyring.gpg ] ||
      keyring=/usr/share/keyrings/debian-archive-keyring.gpg
    echo "setup: adding Debian's $backports to apt's sources (for mesa-vulkan-drivers), from the archive apt already uses"
    { printf 'Types: deb\nURIs: %s\nSuites: %s\nComponents: main\n' "$uri" "$backports"
      [ -z "$keyring" ] || printf 'Signed-By: %s\n' "$keyring"; } |
      $sudo tee /etc/apt/sources.list.d/$backports.sources > /dev/null
  else
    echo "setup: no apt source serves $VERSION_CODENAME itself, so $backports cannot be added" >&2
  fi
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
