#!/usr/bin/env bash
# End-to-end check of slurm-local.sh: install, start, a 4-task job array that must succeed,
# one with a failing task that must be reported, stop, and no daemon left behind.
# Prints how long each step took. Usage: slurm-smoke.sh [STATE_DIR] (default: a temp dir).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
local_sh=$here/slurm-local.sh
state=${1:-$(mktemp -d /tmp/slurm-smoke.XXXXXX)}
mkdir -p "$state/jobs"
state=$(cd "$state" && pwd -P)

now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
fail() {
    echo "slurm-smoke: FAIL: $*" >&2
    exit 1
}

# Whatever happens, leave no cluster running.
trap '"$local_sh" stop "$state" >/dev/null 2>&1 || true' EXIT

t=$(now)
"$local_sh" install
echo "slurm-smoke: install $(took "$t") s"

t=$(now)
"$local_sh" start "$state"
echo "slurm-smoke: start $(took "$t") s"
# A second start must notice the running daemons and do nothing.
"$local_sh" start "$state" >/dev/null
# shellcheck source=/dev/null
source "$state/env.sh"

cd "$state/jobs"
cat >ok.sbatch <<'JOB'
#!/bin/bash
#SBATCH --job-name=ok
#SBATCH --output=%x_%A_%a.out
#SBATCH --cpus-per-task=1
echo "task=$SLURM_ARRAY_TASK_ID cpus=$SLURM_CPUS_PER_TASK" >"out_$SLURM_ARRAY_TASK_ID.txt"
JOB
t=$(now)
sbatch --wait --array=0-3 --quiet ok.sbatch || fail "the all-good array exited $?"
echo "slurm-smoke: 4-task array $(took "$t") s"
for i in 0 1 2 3; do
    grep -qx "task=$i cpus=1" "out_$i.txt" || fail "out_$i.txt missing or wrong: $(cat "out_$i.txt" 2>&1)"
done

cat >bad.sbatch <<'JOB'
#!/bin/bash
#SBATCH --job-name=bad
#SBATCH --output=%x_%A_%a.out
[ "$SLURM_ARRAY_TASK_ID" != 2 ]
JOB
t=$(now)
set +e
job=$(sbatch --parsable --wait --array=0-3 bad.sbatch)
rc=$?
set -e
echo "slurm-smoke: array with one failing task $(took "$t") s, sbatch --wait exit $rc"
((rc == 1)) || fail "sbatch --wait exited $rc, expected 1 (the highest task exit code)"
# No accounting database, so no sacct: the controller still knows finished tasks for
# MinJobAge seconds, and jobcomp/filetxt keeps a line per task for good.
states=$(squeue -h -t all -j "$job" -o '%K %T' | sort -n | tr '\n' ' ')
[[ $states == "0 COMPLETED 1 COMPLETED 2 FAILED 3 COMPLETED " ]] || fail "squeue says: $states"
scontrol -o show job "${job}_2" | grep -q 'JobState=FAILED .*ExitCode=1:0' ||
    fail "scontrol does not report task 2 as FAILED with exit 1"
grep -q "JobState=FAILED .*ArrayJobId=$job ArrayTaskId=2 .*ExitCode=1:0" "$state/log/jobcomp.log" ||
    fail "jobcomp.log has no FAILED line for task 2"

pids=$(cat "$state"/run/*.pid)
t=$(now)
"$local_sh" stop "$state"
echo "slurm-smoke: stop $(took "$t") s"
# An exited daemon may stay a zombie until pid 1 reaps it; only a live one is a failure.
for pid in $pids; do
    if [[ -e /proc/$pid ]] && ! grep -q '^[0-9]* ([^)]*) Z ' "/proc/$pid/stat" 2>/dev/null; then
        fail "daemon $pid ($(cat "/proc/$pid/comm" 2>/dev/null)) still running after stop"
    fi
done
if "$local_sh" status "$state" >/dev/null; then fail "status says running after stop"; fi
echo "slurm-smoke: ok"
