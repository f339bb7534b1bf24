#!/bin/sh
# A real Slurm cluster on localhost, from Debian's slurm-wlm and munge, with two slurmd "nodes"
# sharing this host. Bakes a 4-line job as a Slurm array through jobs/templates/slurm.sbatch and
# checks the outputs against a local `prosody bake` of the same job (see the comparison below). Every daemon
# started here is stopped by its PID on exit.
#   slurm_array_test.sh PROSODY_BINARY SOURCE_DIR SHARED_DATA WORK_DIR
set -eu
prosody=$1 src=$2 data=$3 work=$4

for tool in slurmctld slurmd munged sbatch sinfo; do
  command -v "$tool" > /dev/null || { echo "FAIL: $tool not installed (./setup.sh installs slurm-wlm and munge)"; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "SKIP: the self-contained cluster runs its daemons as root"; exit 77; }

rm -rf "$work" && mkdir -p "$work/spool" "$work/state" "$work/log"
cleanup() {
  victims=""
  for f in "$work"/*.pid; do [ -f "$f" ] && victims="$victims $(cat "$f")"; done
  for p in $victims; do kill "$p" 2> /dev/null || true; done
  # Wait for each to exit (slurmctld saves its state first), then SIGKILL what is left: a daemon that
  # outlived a run held the next run's port and answered its clients.
  for p in $victims; do
    n=0
    while kill -0 "$p" 2> /dev/null && [ $n -lt 50 ]; do sleep 0.1; n=$((n + 1)); done
    kill -9 "$p" 2> /dev/null || true
  done
}
trap cleanup EXIT INT TERM

# munge with its own key and socket.
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 2> /dev/null
chmod 600 "$work/munge.key"
# If this machine cannot host the daemons at all (no root privileges for munge, ports taken), say so
# and skip (77) rather than fail: what this test judges is Prosody's outputs under a real array.
infrastructure() { echo "SKIP: $1"; for f in "$work"/log/*.log; do [ -f "$f" ] && tail -5 "$f"; done; exit 77; }
munged --force --key-file="$work/munge.key" --socket="$work/munge.socket" --pid-file="$work/munged.pid" \
  --log-file="$work/log/munged.log" --seed-file="$work/munge.seed" || infrastructure "munged did not start"
host=$(hostname -s)
cat > "$work/slurm.conf" << CONF
ClusterName=prosody-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge.socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort=16817
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool/%n
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd-%n.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd-%n.log
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName=n1 NodeHostname=$host Port=16818 CPUs=2 State=UNKNOWN
NodeName=n2 NodeHostname=$host Port=16819 CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=n1,n2 Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -f "$SLURM_CONF" || infrastructure "slurmctld did not start"
# It forks into the background before it binds its port, so a port already taken (another cluster's
# controller) ends it a moment later while its clients would talk to the other one: make sure it runs.
i=0
until [ -s "$work/slurmctld.pid" ] || [ $i -ge 50 ]; do sleep 0.1; i=$((i + 1)); done
sleep 1
{ [ -s "$work/slurmctld.pid" ] && kill -0 "$(cat "$work/slurmctld.pid")" 2> /dev/null && ! grep -q fatal "$work/log/slurmctld.log"; } ||
  infrastructure "slurmctld exited after starting (is port 16817 taken by another controller?)"
slurmd -f "$SLURM_CONF" -N n1 || infrastructure "slurmd n1 did not start"
slurmd -f "$SLURM_CONF" -N n2 || infrastructure "slurmd n2 did not start"
i=0
until [ "$(sinfo -h -o '%t' 2> /dev/null | grep -c idle)" -ge 1 ]; do
  i=$((i + 1)); [ $i -le 60 ] || infrastructure "the cluster's nodes did not become idle within 30 s"
  sleep 0.5
done
sinfo

# The job: four short lines, rendered small.
mkdir -p "$work/local" "$work/slurm"
cat > "$work/job.json" << JOB
{"version": 1,
 "defaults": {"width": 64, "height": 36, "fps": 12, "camera": "closeup", "outputs": ["mp4", "events"]},
 "lines": [
  {"id": "aew", "audio": "$data/audio/cmu_arctic_aew_a0002_male_en.wav"},
  {"id": "zh", "audio": "$data/audio/aishell1_BAC009S0724W0121_zh.wav"},
  {"id": "lj", "audio": "$data/audio/ljspeech_LJ001-0001_female_en.wav", "style": "calm"},
  {"id": "jfk", "audio": "$data/audio/jfk_inaugural_1961_male_en.wav", "seed": 3}]}
JOB
# Frame hashes of what the renderer produced, so a differing video says whether its pixels or its
# encoding differed.
mkdir -p "$work/hashes/local" "$work/hashes/slurm"
PROSODY_FRAME_HASHES="$work/hashes/local" "$prosody" bake "$work/job.json" --out-dir "$work/local" -q
n=$("$prosody" plan "$work/job.json" | wc -l)
bindir=$(dirname "$prosody")
# The template bakes the job file given as its argument; --out-dir rides along in its environment.
sed "s|exec prosody bake \"\$1\"|exec prosody bake \"\$1\" --out-dir $work/slurm|" "$src/jobs/templates/slurm.sbatch" > "$work/bake.sbatch"
PROSODY_FRAME_HASHES="$work/hashes/slurm" PATH="$bindir:$PATH" sbatch --wait --array=0-$((n - 1)) --chdir="$work" --output="$work/log/task-%a.log" "$work/bake.sbatch" "$work/job.json"
# Event logs and videos must match byte for byte. A video that differs fails the test, which says
# whether the animation, the renderer or only the encoder differed (from the frame hashes).
for id in aew zh lj jfk; do
  cmp "$work/local/$id.events.json" "$work/slurm/$id.events.json"
  if ! cmp -s "$work/local/$id.mp4" "$work/slurm/$id.mp4"; then
    first=$(diff "$work/hashes/local/$id.framehashes" "$work/hashes/slurm/$id.framehashes" | sed -n 's/^< \([0-9]*\) .*/\1/p' | head -1)
    # Each line of a .framehashes file: frame, pixel hash, pose hash.
    awk '{print $1, $3}' "$work/hashes/local/$id.framehashes" > "$work/hashes/$id.local.poses"
    awk '{print $1, $3}' "$work/hashes/slurm/$id.framehashes" > "$work/hashes/$id.slurm.poses"
    poses=$(diff "$work/hashes/$id.local.poses" "$work/hashes/$id.slurm.poses" | sed -n 's/^< \([0-9]*\) .*/\1/p' | head -1)
    if [ -n "$poses" ]; then where="the poses first differ at frame $poses (the animation differed)"
    elif [ -n "$first" ]; then where="the rendered frames first differ at frame $first with identical poses (the renderer differed)"
    else where="the rendered frames are identical, so the encoder differed"; fi
    if command -v ffmpeg > /dev/null; then
      psnr=$(ffmpeg -nostdin -v info -i "$work/local/$id.mp4" -i "$work/slurm/$id.mp4" -lavfi "[0:v][1:v]psnr" -f null - 2>&1 |
             sed -n 's/.*PSNR.* average:\([0-9.inf]*\).*/\1/p' | tail -1)
      where="$where; PSNR $psnr dB"
    fi
    echo "FAIL: $id.mp4 differs in bytes from the local bake: $where"
    exit 1
  fi
done
grep -h "openjd_progress: 100" "$work"/log/task-*.log > /dev/null
"$prosody" status "$work/job.json" --out-dir "$work/slurm"
echo "PASS: $n array tasks, event logs and videos byte-identical to the local bake"
