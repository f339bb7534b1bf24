#!/bin/sh
# Bakes the built-in mannequin and every shared character to a GLB and imports them all in one
# headless Blender (tests/blender_import.py): any import error, a short action, no moving bone or a
# morph animation without varying shape keys fails.
#   blender_import_test.sh PROSODY BLENDER SOURCE_DIR SHARED_DATA OUT
set -eu
prosody=$1 blender=$2 source=$3 shared=$4 out=$5
rm -rf "$out" && mkdir -p "$out"
audio=$shared/audio/cmu_arctic_aew_a0002_male_en.wav
"$prosody" render --audio "$audio" --out "$out/mannequin.glb" -q
files="$out/mannequin.glb"
for character in "$shared"/characters/*.glb "$shared"/characters/vrm/*.vrm; do
  name=$(basename "$character")
  "$prosody" render --audio "$audio" --character "$character" --out "$out/${name%.*}.glb" -q
  files="$files $out/${name%.*}.glb"
done
# shellcheck disable=SC2086
exec "$blender" -b --factory-startup --python-exit-code 1 --python "$source/tests/blender_import.py" -- $files
