#!/usr/bin/env bash
# The experiment matrix on Snakemake, locally and through a one-host Slurm cluster (label cluster).
#   test_workflow.sh SOURCE_DIR BUILD_DIR WORK_DIR
# 1. `snakemake -s workflow/Snakefile --cores 2 --config declarations=experiments/tables/
#    workflow_quick.json` (generated meshes only): every record written, merged into a table.
# 2. A Slurm cluster on this host (munged, slurmctld, slurmd in WORK_DIR, on private ports, as the
#    current user): the same workflow with --profile workflow/slurm; the longest run
#    (ipopt on the 10k-vertex bumpy sphere) is killed with scancel while it runs: Snakemake reports
#    the failure, no record (not even half a one) is left for it, and a second invocation runs that
#    job again and only that job; the records then equal the local run's (meshes, sizes,
#    iterations, status, validity, objective).
# Skipped (exit 77, loudly) where snakemake or Slurm is not installed or the cluster cannot start;
# under CI=true a missing program fails, a cluster that cannot start is reported with its error.
set -euo pipefail
src=$(cd "$1" && pwd) build=$(cd "$2" && pwd) work=$3
skip() {
  echo "CLUSTER TEST SKIPPED: $*"
  exit 77
}
for p in snakemake munged slurmctld slurmd sbatch scontrol scancel squeue python3; do
  if ! command -v "$p" >/dev/null; then
    [ "${CI:-}" = "true" ] && { echo "CLUSTER TEST FAILED: $p not installed (scripts/setup.sh installs it)"; exit 1; }
    skip "$p not installed (scripts/setup.sh installs snakemake, slurm-wlm, munge)"
  fi
done
rm -rf "$work" && mkdir -p "$work"
work=$(cd "$work" && pwd)
cd "$src"
decl=experiments/tables/workflow_quick.json
killed_key=gen-bumpy-5__laplace__ipopt__per-face__r0
smk=(snakemake -s workflow/Snakefile --config "build=$build" "declarations=$decl")

echo "== local: snakemake --cores 2"
"${smk[@]}" "records=$work/local" "tables=$work/local/tables" --cores 2 -q > "$work/local.log" 2>&1 ||
  { cat "$work/local.log"; echo "local workflow failed"; exit 1; }
n_runs=$("$build/experiments/sm_experiment" "$decl" --list | wc -l)
n_rec=$(ls "$work/local/experiments/workflow_quick/"*.json | wc -l)
[ "$n_rec" -eq "$n_runs" ] || { echo "local: $n_rec records for $n_runs runs"; exit 1; }
grep -q "$killed_key" "$work/local/tables/workflow_quick.csv" || { echo "local: merged table lacks $killed_key"; exit 1; }

echo "== a one-host Slurm cluster in $work/slurm"
S=$work/slurm
mkdir -p "$S/spool/ctld" "$S/spool/d" "$S/log" "$S/munge"
chmod 700 "$S/munge"
head -c 128 /dev/urandom > "$S/munge/munge.key" && chmod 600 "$S/munge/munge.key"
me=$(id -un)
cleanup() {
  [ -n "${SMK_PID:-}" ] && kill "$SMK_PID" 2>/dev/null || true
  for f in "$S/slurmd.pid" "$S/slurmctld.pid" "$S/munge/munged.pid"; do
    [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
  done
}
trap cleanup EXIT
port=$((20000 + RANDOM % 20000))
mem=$(awk '/MemTotal/{print int($2 / 1024 * 0.8)}' /proc/meminfo)
cat > "$S/slurm.conf" <<EOF
ClusterName=smtest
SlurmctldHost=localhost
SlurmUser=$me
SlurmdUser=$me
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$S/munge/munge.sock
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$S/spool/ctld
SlurmdSpoolDir=$S/spool/d
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName=localhost CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$S/slurm.conf
start_failed() {
  local msg="the one-host Slurm cluster did not start: $1"
  for f in "$S/munge/munged.log" "$S/log/slurmctld.log" "$S/log/slurmd.log"; do
    [ -f "$f" ] && { echo "--- $f"; tail -5 "$f"; }
  done
  skip "$msg (run this script by hand as root to check: tests/test_workflow.sh SRC BUILD WORK)"
}
munged --key-file="$S/munge/munge.key" --socket="$S/munge/munge.sock" --pid-file="$S/munge/munged.pid" \
  --log-file="$S/munge/munged.log" --seed-file="$S/munge/seed" --force > "$S/log/munged.out" 2>&1 ||
  start_failed "munged: $(cat "$S/log/munged.out")"
slurmctld -f "$S/slurm.conf" > "$S/log/slurmctld.out" 2>&1 || start_failed "slurmctld: $(cat "$S/log/slurmctld.out")"
slurmd -f "$S/slurm.conf" > "$S/log/slurmd.out" 2>&1 || start_failed "slurmd: $(cat "$S/log/slurmd.out")"
for _ in $(seq 60); do
  sinfo -h -o %T 2>/dev/null | grep -q idle && break
  sleep 0.5
done
sinfo -h -o %T 2>/dev/null | grep -q idle || start_failed "the node is not idle after 30 s: $(sinfo 2>&1 | tail -1)"
probe=$(sbatch --parsable --wrap true -o /dev/null 2>&1) || start_failed "sbatch: $probe"
for _ in $(seq 60); do
  st=$(scontrol show job -o "$probe" 2>/dev/null | grep -o 'JobState=[A-Z]*' | cut -d= -f2)
  [ "$st" = COMPLETED ] && break
  sleep 0.5
done
[ "$st" = COMPLETED ] || start_failed "a probe job did not complete (state ${st:-unknown})"
echo "slurm: node idle, probe job $probe completed"

slurm_smk=("${smk[@]}" "records=$work/slurm_rec" "tables=$work/slurm_tables" --profile workflow/slurm)
echo "== Slurm: the workflow, with $killed_key killed while it runs"
"${slurm_smk[@]}" > "$work/slurm1.log" 2>&1 &
SMK_PID=$!
killed=""
for _ in $(seq 600); do  # up to 5 min for the job to start
  for j in $(squeue -h -t RUNNING -o %i 2>/dev/null); do
    script=$(scontrol show job -o "$j" | grep -o 'Command=[^ ]*' | cut -d= -f2)
    if [ -f "$script" ] && grep -q "$killed_key" "$script"; then
      sleep 1  # well inside the run (loading, start, solve: several seconds)
      scancel "$j" && killed=$j
      break 2
    fi
  done
  kill -0 "$SMK_PID" 2>/dev/null || break
  sleep 0.5
done
[ -n "$killed" ] || { cat "$work/slurm1.log"; echo "did not see $killed_key's job run"; exit 1; }
echo "killed job $killed ($killed_key)"
if wait "$SMK_PID"; then
  SMK_PID=
  cat "$work/slurm1.log"; echo "snakemake reported success although a job was killed"; exit 1
fi
SMK_PID=
rec=$work/slurm_rec/experiments/workflow_quick
[ ! -e "$rec/$killed_key.json" ] || { echo "a record of the killed run was left: $rec/$killed_key.json"; exit 1; }
ls "$rec" | grep -v '^logs$' | grep -v '\.json$' && { echo "stray files in $rec"; exit 1; }
[ ! -e "$work/slurm_tables/workflow_quick.md" ] || { echo "merged although a run was missing"; exit 1; }

echo "== Slurm: the workflow again (only the killed run is rerun)"
"${slurm_smk[@]}" > "$work/slurm2.log" 2>&1 || { cat "$work/slurm2.log"; echo "second invocation failed"; exit 1; }
reran=$(grep -c "^rule run:" "$work/slurm2.log" || true)
[ "$reran" -eq 1 ] || { cat "$work/slurm2.log"; echo "expected 1 rerun job, saw $reran"; exit 1; }
[ -f "$work/slurm_tables/workflow_quick.md" ] || { echo "no merged table after the second invocation"; exit 1; }

echo "== records: Slurm against local"
python3 - "$work/local/experiments/workflow_quick" "$rec" <<'PY'
import json, os, sys
a, b = sys.argv[1], sys.argv[2]
ka = sorted(f for f in os.listdir(a) if f.endswith(".json"))
kb = sorted(f for f in os.listdir(b) if f.endswith(".json"))
assert ka == kb, f"record sets differ: {set(ka) ^ set(kb)}"
for k in ka:
    ra, rb = json.load(open(os.path.join(a, k))), json.load(open(os.path.join(b, k)))
    for f in ("mesh", "vertices", "faces", "iterations", "status", "valid", "succeeded"):
        assert ra.get(f) == rb.get(f), f"{k}: {f}: local {ra.get(f)!r}, slurm {rb.get(f)!r}"
    oa, ob = ra["objective"], rb["objective"]
    assert abs(oa - ob) <= 1e-9 * max(1.0, abs(oa)), f"{k}: objective local {oa}, slurm {ob}"
print(f"{len(ka)} records equal (mesh, |V|, |F|, iterations, status, validity, objective)")
PY
echo "cluster workflow test passed"
