#!/bin/sh
# Runs the libFuzzer targets of a fuzz build, SECONDS each (default 30), a core each, and
# prints what each did. Exit 1 when any target crashed, leaked, hung or broke a sanitizer rule; its
# input is kept as BUILD/fuzz/crashes/<target>-crash-<hash>: replay it with
#   BUILD/tests/<target> BUILD/fuzz/crashes/<target>-crash-...
# and commit it under tests/fuzz/corpus/<target>/ once fixed (every build replays that folder).
#
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DPROSODY_FUZZ=ON -DPROSODY_SANITIZE=address,undefined
#   cmake --build build-fuzz --target fuzz_all
#   tests/fuzz/run_fuzzers.sh build-fuzz [SECONDS] [TARGET...]
#
# Seeds: tests/fuzz/corpus/<target>/, the shared characters and job examples, and half-second cuts
# of the shared recordings and GRID videos in the containers and codecs users bring (made here with
# ffmpeg, under BUILD/fuzz/seeds). The working corpus BUILD/fuzz/corpus/<target> grows across runs.
set -eu
build=$(cd "$1" && pwd)
seconds=${2:-30}
[ $# -ge 2 ] && shift 2 || shift $#
here=$(cd "$(dirname "$0")" && pwd)
source_dir=$(cd "$here/../.." && pwd)
shared=${PROSODY_SHARED_DATA:-$source_dir/../shared/data}
[ -d "$shared" ] || { echo "run_fuzzers: $shared: the shared test data is missing" >&2; exit 66; }
targets=${*:-$(sed -n 's/^PROSODY_FUZZ_TARGET(\([a-z_]*\))$/\1/p' "$here/targets.inc")}
work=$build/fuzz
mkdir -p "$work/seeds/audio" "$work/seeds/video" "$work/seeds/refs" "$work/crashes"

# Audio: every container and codec a user brings, mono and stereo, several rates.
clip=$shared/audio/cmu_arctic_aew_a0002_male_en.wav
audio() { out=$1; shift; [ -s "$work/seeds/audio/$out" ] || ffmpeg -v error -y -ss 0.4 -t 0.5 -i "$clip" "$@" "$work/seeds/audio/$out"; }
audio pcm16.wav -c:a pcm_s16le
audio float_stereo_44k.wav -c:a pcm_f32le -ac 2 -ar 44100
audio u8_8k.wav -c:a pcm_u8 -ar 8000
audio mono.mp3 -c:a libmp3lame -b:a 32k
audio stereo.flac -c:a flac -ac 2
audio speech.opus -c:a libopus -b:a 16k
audio speech.m4a -c:a aac -b:a 32k
audio speech.ogg -c:a libvorbis -ac 2
audio six.wav -c:a pcm_s16le -ac 6 -ar 22050

# Video: 4 header bytes (mode, width-1, height-1, time step; see fuzz_video.cpp), then the file.
grid=$shared/video/grid/grid_id2_vcd_swwp2s.mpg
video() { out=$1 header=$2; shift 2
  [ -s "$work/seeds/video/$out" ] && return 0
  ffmpeg -v error -y -t 0.3 -i "$grid" -an "$@" "$work/seeds/refs/$out"
  { printf "$header"; cat "$work/seeds/refs/$out"; } > "$work/seeds/video/$out"; }
video small.mpg '\001\000\000\004' -vf scale=90:72 -c:v mpeg1video
video h264_odd.mp4 '\000\020\010\003' -vf scale=91:67 -c:v libx264 -preset ultrafast -pix_fmt yuv444p
video rotated.mp4 '\000\077\077\002' -vf scale=64:48 -c:v libx264 -preset ultrafast -metadata:s:v rotate=90
video anamorphic.mkv '\001\000\000\001' -vf scale=48:72,setsar=2/1 -c:v mpeg4
video mjpeg.avi '\000\007\007\010' -vf scale=32:24 -c:v mjpeg
video vp9.webm '\000\043\021\002' -vf scale=36:18 -c:v libvpx-vp9 -deadline realtime
refs=$(ls "$work"/seeds/refs/* | tr '\n' ':')

# The targets run side by side, one per core ($PROSODY_FUZZ_JOBS to choose): libFuzzer is single
# threaded, so on two cores the same seconds of fuzzing take half the wall time.
jobs=${PROSODY_FUZZ_JOBS:-$(nproc)}
run_target() { t=$1
  bin=$build/tests/$t
  mkdir -p "$work/corpus/$t"
  seeds="$here/corpus/$t"
  case $t in
    fuzz_character|fuzz_glb) seeds="$seeds $shared/characters/edge_cases $shared/characters/validator_ok $shared/characters/morph_tests $shared/characters/skin_tests" ;;
    fuzz_job) seeds="$seeds $source_dir/jobs/examples" ;;
    fuzz_audio) seeds="$seeds $work/seeds/audio" ;;
    fuzz_video) seeds="$seeds $work/seeds/video" ;;
  esac
  log=$work/$t.log
  echo "run_fuzzers: $t for ${seconds}s"
  set +e
  PROSODY_SHARED_DATA=$shared PROSODY_FUZZ_REFERENCES=$refs ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$bin" -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 -max_len=65536 -print_final_stats=1 \
    -artifact_prefix="$work/crashes/$t-" "$work/corpus/$t" $seeds > "$log" 2>&1
  echo $? > "$work/$t.rc"
  set -e
}
for t in $targets; do
  [ -x "$build/tests/$t" ] || { echo "run_fuzzers: $build/tests/$t: not built (cmake --build $build --target fuzz_all)" >&2; exit 66; }
done
running=0
for t in $targets; do
  run_target "$t" &
  running=$((running + 1))
  if [ $running -ge "$jobs" ]; then wait; running=0; fi
done
wait

failed=""
table=$(printf '%-18s %10s %9s %8s  %s' target executions "exec/s" corpus result)
for t in $targets; do
  log=$work/$t.log
  rc=$(cat "$work/$t.rc")
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  size=$(ls "$work/corpus/$t" | wc -l)
  if [ "$rc" -eq 0 ]; then result=clean; else result="FAILED (exit $rc; $log)"; failed="$failed $t"; tail -40 "$log" >&2; fi
  table="$table
$(printf '%-18s %10s %9s %8s  %s' "$t" "${runs:-?}" "${rate:-?}" "$size" "$result")"
done
echo "$table" | tee "$work/summary.txt"
[ -z "$failed" ] || { echo "run_fuzzers: failed:$failed" >&2; exit 1; }
