#!/usr/bin/env bash
# By-hand test of the workflow on Slurm (issue 16; not part of CI, it takes minutes and starts
# daemons): a one-host cluster on this machine (munge, slurmctld and slurmd on localhost, as root;
# Debian's slurm-wlm 22.05 and munge), the --quick matrix of one stage run through it by
# `snakemake --slurm`, then checks that
#   1. the records equal a local run's (scripts/reproduce.py into another folder): same runs,
#      iterations, status, validity, |V|;
#   2. a job killed mid-run (its sm_experiment process, by pid, while the record is not written) is
#      rerun by the next `snakemake --rerun-incomplete`, and no half-written record is left.
#
#   sudo workflow/slurm_one_host.sh [STAGE]     (default stage table1; build/ must be built)
#
# Everything goes under $WORK (default /tmp/sm-slurm); the daemons it started are stopped at the end
# (by their pids). Exit 0 when every check passed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
STAGE=${1:-table1}
WORK=${WORK:-/tmp/sm-slurm}
[ "$(id -u)" = 0 ] || { echo "slurm_one_host.sh: run as root (it starts munged, slurmctld, slurmd)"; exit 1; }
for p in munged slurmctld slurmd sbatch /usr/bin/snakemake; do
  command -v "$p" >/dev/null || { echo "slurm_one_host.sh: $p missing: apt-get install slurm-wlm munge snakemake"; exit 1; }
done
[ -x build/experiments/sm_experiment ] || { echo "slurm_one_host.sh: build first (scripts/reproduce.sh builds)"; exit 1; }
rm -rf "$WORK"
mkdir -p "$WORK"/{etc,spool/ctld,spool/d,log,run,munge}
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
}
trap cleanup EXIT

# munge with its own key and socket
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
munged --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/munge.sock" --pid-file="$WORK/munge/munged.pid" \
  --log-file="$WORK/log/munged.log" --seed-file="$WORK/munge/seed" --force
sleep 1
PIDS+=("$(cat "$WORK/munge/munged.pid")")

CPUS=$(nproc)
MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
HOST=$(hostname -s)
cat > "$WORK/etc/slurm.conf" <<EOF
ClusterName=smtest
SlurmctldHost=$HOST(127.0.0.1)
AuthType=auth/munge
AuthInfo=socket=$WORK/munge/munge.sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/spool/ctld
SlurmdSpoolDir=$WORK/spool/d
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$WORK/etc/slurm.conf"
export USER=${USER:-$(id -un)}  # snakemake --slurm asks sacct for the user's account
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 30); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 1
done
PIDS+=("$(cat "$WORK/run/slurmctld.pid")" "$(cat "$WORK/run/slurmd.pid")")
sinfo -h -o %T | grep -q idle || { echo "FAIL one-host Slurm did not come up:"; tail -20 "$WORK"/log/*.log; exit 1; }
echo "ok   one-host Slurm up: $(sinfo -h -o '%P %D %c %m %T')"

SNAKE=(/usr/bin/snakemake -s workflow/Snakefile --slurm --jobs 4 --default-resources slurm_partition=debug
       --latency-wait 30 --config quick=1 "stages=$STAGE,figures" "records=$WORK/records" "report=$WORK/report")
# 2. a job killed mid-run: the first sm_experiment the cluster starts is killed before its record exists
"${SNAKE[@]}" --until run > "$WORK/log/snakemake1.log" 2>&1 &
SNAKE_PID=$!
victim=""
for _ in $(seq 600); do
  # this test's job only (its records folder is on the command line), never another sm_experiment
  victim=$(ps -eo pid=,args= | awk -v e="$ROOT/build/experiments/sm_experiment" -v o="$WORK/records/experiments" \
    '$2 == e && index($0, "--out " o) {print $1; exit}')
  [ -n "$victim" ] && break
  sleep 0.2
done
[ -n "$victim" ] || { echo "FAIL no job started"; tail -30 "$WORK/log/snakemake1.log"; exit 1; }
key=$(ps -o args= -p "$victim" | sed -n 's/.*--only \([^ ]*\).*/\1/p')
kill -9 "$victim"
wait "$SNAKE_PID" || true
if [ -f "$WORK/records/experiments/$STAGE/$key.json" ] && ! python3 -c "import json,sys; json.load(open(sys.argv[1]))" \
  "$WORK/records/experiments/$STAGE/$key.json"; then
  echo "FAIL a half-written record of $key is left"; exit 1
fi
echo "ok   killed the job of $key (pid $victim) mid-run; no half-written record"
"${SNAKE[@]}" --rerun-incomplete > "$WORK/log/snakemake2.log" 2>&1 || { echo "FAIL the rerun"; tail -30 "$WORK/log/snakemake2.log"; exit 1; }
[ -f "$WORK/records/experiments/$STAGE/$key.json" ] || { echo "FAIL $key was not rerun"; exit 1; }
echo "ok   the rerun wrote $key and the report ($WORK/report/index.html)"

# 1. the same records as a local run
python3 scripts/reproduce.py --quick --stage "$STAGE" --records "$WORK/local" --no-report > "$WORK/log/local.log" 2>&1
python3 - "$WORK/records/experiments/$STAGE" "$WORK/local/experiments/$STAGE" <<'EOF'
import json, sys
from pathlib import Path
a, b = Path(sys.argv[1]), Path(sys.argv[2])
ka, kb = sorted(p.name for p in a.glob("*.json")), sorted(p.name for p in b.glob("*.json"))
if ka != kb:
    sys.exit(f"FAIL different runs: {sorted(set(ka) ^ set(kb))}")
bad = [(n, k) for n in ka for k in ("iterations", "status", "valid", "vertices")
       if json.loads((a / n).read_text())[k] != json.loads((b / n).read_text())[k]]
if bad:
    sys.exit(f"FAIL records differ: {bad}")
print(f"ok   {len(ka)} records through Slurm equal the local run's (iterations, status, validity, |V|)")
EOF
