#!/usr/bin/env bash
# A study through a real Slurm: starts the single-node cluster of slurm-local.sh, writes a tiny
# study (three seeds of a ~200-parcel paddle run), emits its job array with
# `cargo xtask sweep --emit-slurm`, submits it with `sbatch --wait`, merges the finished runs
# with `cargo xtask report --from`, runs the same study locally with `cargo xtask sweep`, and
# checks that the two reports hold the same findings and the same figures of every point.
# Usage: slurm-study.sh [WORK_DIR] (default: a new folder under /tmp).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
work=${1:-$(mktemp -d /tmp/slurm-study.XXXXXX)}
mkdir -p "$work"
chmod 755 "$work"
work=$(cd "$work" && pwd -P)
state=$work/cluster
trap '"$here/slurm-local.sh" stop "$state" >/dev/null 2>&1 || true' EXIT

now() { date +%s.%N; }
took() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

cat >"$work/tiny.ron" <<'STUDY'
(
    name: "slurm-tiny",
    base: Inline((
        name: "tiny",
        fill: (total_mass: 0.02, api_fraction: 0.1, coarse_graining: 60.0),
        phases: (fill: 0.04, settle: 0.02, mix: 0.02, discharge: 0.0),
        output: (every: 0.01, checkpoint_every: 0.02),
        analysis: (cell: (0.02, 0.02, 0.016), sampling: BedLayers, sample_mass: None, min_population: 2),
    )),
    blocks: [(name: "seeds", axes: [(field: "seed", values: [1, 2, 3])])],
)
STUDY

cd "$root"
# The Cargo profile of the granmix the array runs (the xtask builds and finds the same one).
cargo build --profile "${GRANMIX_CLI_PROFILE:-release}" --quiet -p granmix-cli
t=$(now)
"$here/slurm-local.sh" start "$state"
echo "slurm-study: cluster up in $(took "$t") s"
# shellcheck source=/dev/null
source "$state/env.sh"
cargo xtask sweep "$work/tiny.ron" --emit-slurm "$work/array"
t=$(now)
sbatch --wait "$work/array/sweep.sbatch"
echo "slurm-study: array finished in $(took "$t") s"
cargo xtask report "$work/tiny.ron" --from "$work/array" --out "$work/merged" >/dev/null
cargo xtask sweep "$work/tiny.ron" --cache "$work/cache" --out "$work/local" >/dev/null 2>&1
cmp "$work/merged/findings.json" "$work/local/findings.json"
# The figures of every point, without the wall-clock columns.
strip() { python3 -c '
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:
    for k in ("wall_time_s", "particle_steps_per_s", "cached"):
        r.pop(k, None)
    print(sorted(r.items()))
' "$1"; }
diff <(strip "$work/merged/results.csv") <(strip "$work/local/results.csv")
echo "slurm-study: ok (the Slurm report equals the local one: $work)"
