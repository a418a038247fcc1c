#!/usr/bin/env bash
# A cohort through workflow/Snakefile on a single-node Slurm cluster started here, and through
# Snakemake on this machine, each checked against `hexmap batch` on the same manifest (the same
# exit codes, mesh.vtu and mesh.inp byte for byte; tests/snakemake_test.py, cohort `ci`: a right
# phalanx, a left one mirrored, one bone the template cannot fit).
#
#   .ci/slurm_workflow.sh DIR_OF_BINARY [OPTIONS]   (DIR_OF_BINARY/hexmap; run as root, no systemd)
#   OPTIONS go to tests/snakemake_test.py: e.g. --manifest M.csv --template T.vtk --template-surface TS.stl
#   --template-side right --run-options "..." for a cohort of one's own instead of the `ci` one
#
# Slurm pitfalls handled: USER unset (snakemake 7.21's executor reads it), status polling
# (--max-status-checks-per-second 1, else 33 s between checks), proctrack/cgroup (needs a freezer
# cgroup: linuxproc instead), select/linear (one job per node: cons_tres), jobs outliving slurmd
# (scancel before the daemons stop). W=DIR chooses the work folder.
set -euo pipefail
cd "$(dirname "$0")/.."
T0=$(date +%s.%N); ts() { printf '[%6.1fs] %s\n' "$(echo "$(date +%s.%N) - $T0" | bc)" "$*"; }
die() { echo "FAIL: $*" >&2; exit 1; }

[ $# -ge 1 ] || { echo "usage: $0 DIR_OF_BINARY [tests/snakemake_test.py options, e.g. --manifest M ...]" >&2; exit 2; }
[ -d "$1" ] || die "$1: not a directory (the folder of the hexmap binary)"
HEXMAP=$(cd "$1" && pwd)/hexmap
[ -x "$HEXMAP" ] || die "$HEXMAP: not an executable"
if [ ! -d ../shared/data/anatomy ]; then
  echo "../shared/data/anatomy is not on this machine: the Slurm workflow check is skipped"
  exit 0
fi

W=${W:-$(mktemp -d /tmp/hexmap-slurm.XXXXXX)}
mkdir -p "$W"/{state,spool,log}

# ---- packages (no-op if already installed) ------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v snakemake >/dev/null || ! command -v munged >/dev/null; then
  ts "apt-get install slurm-wlm munge snakemake"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends eatmydata >"$W/log/apt.log"
  eatmydata apt-get install -y -qq --no-install-recommends slurm-wlm munge snakemake >>"$W/log/apt.log"
fi
ts "packages present: $(slurmctld -V), snakemake $(snakemake --version)"

# ---- daemons ----------------------------------------------------------------------
PIDS=()
teardown() {
  set +e
  if [ -n "${SLURM_CONF:-}" ] && [ "${#PIDS[@]}" -ge 3 ]; then
    # cancel leftovers first: slurmstepd outlives slurmd otherwise
    scancel -u "$USER" 2>/dev/null
    for _ in $(seq 60); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null; done
  for p in "${PIDS[@]:-}"; do
    for _ in $(seq 40); do kill -0 "$p" 2>/dev/null || break; sleep 0.25; done
  done
  rm -f /run/slurmctld.pid /run/slurmd.pid
  ts "teardown done (stopped: ${PIDS[*]:-nothing}; work folder $W)"
}
trap teardown EXIT

# munge: the Debian postinst already created /etc/munge/munge.key
[ -s /etc/munge/munge.key ] || { mungekey -c 2>/dev/null || /usr/sbin/create-munge-key -f; chown munge:munge /etc/munge/munge.key; }
install -d -o munge -g munge -m 0755 /run/munge
runuser -u munge -- /usr/sbin/munged          # daemonizes, writes its pidfile
PIDS+=("$(cat /run/munge/munged.pid)")
munge -n | unmunge >/dev/null || die "munge"
ts "munged up (pid ${PIDS[0]})"

H=$(hostname -s)
MEM=$(( $(free -m | awk '/^Mem:/{print $2}') - 1024 ))
cat > "$W/slurm.conf" <<EOF
ClusterName=ci
SlurmctldHost=$H
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
NodeName=$H CPUs=$(nproc) RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$W/slurm.conf                 # the jobs inherit the environment (--export=ALL)
export USER=${USER:-$(id -un)}                  # snakemake 7.21's slurm executor reads os.environ["USER"]

slurmctld -D -L "$W/log/slurmctld.log" >"$W/log/slurmctld.out" 2>&1 & PIDS+=($!)
slurmd    -D -L "$W/log/slurmd.log"    >"$W/log/slurmd.out"    2>&1 & PIDS+=($!)
for _ in $(seq 120); do sinfo -h -o %T 2>/dev/null | grep -qx idle && break; sleep 0.25; done
sinfo -h -o %T | grep -qx idle || { cat "$W"/log/*; die "slurm did not come up"; }
ts "slurm up (slurmctld ${PIDS[1]}, slurmd ${PIDS[2]})"
[ "$(timeout 30 srun hostname)" = "$(hostname)" ] || die "srun"

# ---- the cohort: hexmap batch, snakemake locally, snakemake --slurm ----------------
# Per subject at most 1 GB and 10 min on Slurm (phalanges need about 200 MB and a few seconds).
ts "workflow check start"
tests/snakemake_test.py --hexmap "$HEXMAP" --work "$W/cohort" --cohort ci --shared ../shared "${@:2}" --slurm \
  --slurm-args "--default-resources slurm_partition=debug --set-resources subject:mem_mb=1000 \
subject:runtime=10 population:mem_mb=1000 population:runtime=10 --max-status-checks-per-second 1" \
  || rc=$?
case ${rc:-0} in
  0) ;;
  77) ts "workflow check skipped (see above)"; exit 0 ;;
  *) die "workflow check (logs in $W/cohort, Slurm's in $W/log)" ;;
esac
# ---- an FE study on two femurs (a left one mirrored), by batch --study, locally and on Slurm ------
if [ $# -eq 1 ] && command -v ccx >/dev/null && [ -f ../shared/data/anatomy/femur/staple_TLEM2_MRI_femur_r.stl ]; then
  ts "study check start"
  F=$(cd ../shared/data/anatomy/femur && pwd)
  mkdir -p "$W/study-input"
  printf 'subject,surface,side\nicl_r,%s,right\nmc22_l,%s,left\n' "$F/staple_ICL_MRI_femur_r.stl" \
    "$F/staple_MC22_femur_l.stl" > "$W/study-input/femurs.csv"
  "$HEXMAP" -q blocks "$F/staple_TLEM2_MRI_femur_r.stl" --kind voxel --block-size 8 -o "$W/study-input/tlem2.vtk" \
    || die "the femur template for the study check"
  tests/snakemake_test.py --hexmap "$HEXMAP" --work "$W/study" --manifest "$W/study-input/femurs.csv" \
    --template "$W/study-input/tlem2.vtk" --template-surface "$F/staple_TLEM2_MRI_femur_r.stl" --template-side right \
    --run-options=--no-figures --study examples/studies/femur_head_load.json --slurm \
    --slurm-args "--default-resources slurm_partition=debug --set-resources subject:mem_mb=1000 subject:runtime=10 \
population:mem_mb=1000 population:runtime=10 study:mem_mb=1500 study:runtime=10 study_reference:mem_mb=1000 \
study_reference:runtime=10 --max-status-checks-per-second 1" \
    || die "study check (logs in $W/study, Slurm's in $W/log)"
fi
grep -c 'sched: Allocate' "$W/log/slurmctld.log" | xargs -I{} echo "slurmctld allocations: {}"
ts "ALL OK"
