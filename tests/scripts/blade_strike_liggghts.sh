#!/usr/bin/env bash
# LIGGGHTS trajectories of one 4 mm sphere struck by the reference paddle at 400 rpm in the
# reference cylinder (data/liggghts-stir/meshes), for tests/tests/blade_strike_liggghts.rs.
# Writes tests/data/blade_strike/CASE.txt: `time x y z vx vy vz` every 100 steps (1 ms).
# Usage: bash tests/scripts/blade_strike_liggghts.sh   (needs the Debian package liggghts)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
out="$root/tests/data/blade_strike"
meshes="$root/data/liggghts-stir/meshes"
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# case: name x y z [m]; the paddle starts along x and turns towards +y.
cases="face 0.025980762 0.015 0.018
topedge 0.025980762 0.015 0.0291
tipedge 0.0446 0.0258 0.018
botedge 0.025980762 0.015 0.0066"
while read -r name x y z; do
    cd "$work"
    cat > sphere.data <<DATA
LIGGGHTS data: one sphere

1 atoms
3 atom types

-0.062 0.062 xlo xhi
-0.062 0.062 ylo yhi
-0.001 0.125 zlo zhi

Atoms # granular

1 1 0.004 1536.0 $x $y $z
DATA
    cat > in.strike <<INPUT
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data sphere.data
neighbor 0.001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 2.6e7 2.6e7 2.6e7
fix m2 all property/global poissonsRatio peratomtype 0.3 0.3 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 3 0.17 0.17 0.17 0.17 0.17 0.17 0.17 0.17 0.17
fix m4 all property/global coefficientFriction peratomtypepair 3 0.6 0.6 0.4 0.6 0.6 0.4 0.4 0.4 0.4
fix m5 all property/global coefficientRollingFriction peratomtypepair 3 0.2 0.2 0.2 0.2 0.2 0.2 0.2 0.2 0.2
fix m6 all property/global cohesionEnergyDensity peratomtypepair 3 4000 4000 4000 4000 4000 4000 4000 4000 4000
pair_style gran model hertz tangential history cohesion sjkr rolling_friction epsd2
pair_coeff * *
timestep 1e-5
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix container all mesh/surface file $meshes/container.stl type 3
fix lid all mesh/surface file $meshes/lid.stl type 3
fix paddle all mesh/surface/stress file $meshes/paddle.stl type 3 reference_point 0. 0. 0.
fix walls all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 mesh n_meshes 3 meshes container lid paddle
fix integr all nve/sphere
fix rot all move/mesh mesh paddle rotate origin 0. 0. 0. axis 0. 0. 1. period 0.15
dump d all custom 100 dump.txt id x y z vx vy vz
dump_modify d format "%d %.9g %.9g %.9g %.9g %.9g %.9g"
thermo 1000
run 5000
INPUT
    liggghts -in in.strike > log.txt 2>&1
    {
        echo "# LIGGGHTS 3.8: one sphere struck by the paddle ($name); time [s] x y z [m] vx vy vz [m/s]"
        awk '/ITEM: TIMESTEP/ {f = 0; getline; t = $1 * 1e-5} /ITEM/ {f = 0} f == 1 {printf "%.5f %s %s %s %s %s %s\n", t, $2, $3, $4, $5, $6, $7} /ITEM: ATOMS/ {f = 1}' dump.txt
    } > "$out/$name.txt"
    echo "$name: $(($(wc -l < "$out/$name.txt") - 1)) rows"
done <<< "$cases"
