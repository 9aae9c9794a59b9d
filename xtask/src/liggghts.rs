//! Running LIGGGHTS 3.8 (Debian package `liggghts`) on the same settle case as granmix, for the
//! side-by-side benchmark. The input script and the lattice data file are generated here from the
//! case definition (`granmix_sim::settle`), so both codes start from the identical state.

use granmix::contact::{Interaction, Material, MaterialId, PairTable};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The shell command running `input` with `vars` on `ranks` MPI ranks (screen output discarded:
/// `-screen none` crashes LIGGGHTS 3.8 as soon as a mesh is present).
fn command(input: &str, vars: &str, ranks: usize) -> String {
    if ranks == 1 {
        format!("liggghts -in {input} {vars} >/dev/null")
    } else {
        format!("mpirun --allow-run-as-root --oversubscribe -np {ranks} liggghts -in {input} {vars} >/dev/null")
    }
}

/// One timed LIGGGHTS run.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub particles: usize,
    pub ranks: usize,
    pub steps: u64,
    pub loop_time_s: f64,
    pub particle_steps_per_s: f64,
}

/// A prepared LIGGGHTS working folder.
pub struct Liggghts {
    dir: PathBuf,
}

const SPACING: f64 = 4.4e-3;
const LAYER: f64 = 2.75e-3;
const DIAMETER: f64 = 4.0e-3;

fn have(cmd: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {cmd} >/dev/null 2>&1")]).status().is_ok_and(|s| s.success())
}

impl Liggghts {
    /// Installs LIGGGHTS and Open MPI with apt-get when missing and creates the working folder.
    pub fn prepare(dir: &Path) -> granmix::Result<Self> {
        if !have("liggghts") || !have("mpirun") {
            eprintln!("installing liggghts and openmpi-bin with apt-get…");
            let ok = Command::new("sh")
                .args(["-c", "apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts openmpi-bin >/dev/null"])
                .status()
                .map_err(|e| format!("cannot run apt-get: {e}"))?
                .success();
            if !ok || !have("liggghts") {
                return Err(
                    "could not install LIGGGHTS (apt-get install liggghts openmpi-bin); install it and retry".into()
                );
            }
        }
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        std::fs::write(dir.join("in.settle"), settle_input())
            .map_err(|e| format!("cannot write the LIGGGHTS input: {e}"))?;
        Ok(Self { dir: dir.to_path_buf() })
    }

    fn write_data(&self, particles: usize, n: usize) -> granmix::Result<PathBuf> {
        let path = self.dir.join(format!("settle_{particles}.data"));
        if path.exists() {
            return Ok(path);
        }
        let l = (n as f64 + 0.5) * SPACING;
        let mut s = String::with_capacity(particles * 64);
        let _ = write!(s, "granmix settle lattice\n\n{particles} atoms\n2 atom types\n\n");
        let _ = write!(s, "0 {l:.6} xlo xhi\n0 {l:.6} ylo yhi\n0 0.1 zlo zhi\n\nAtoms\n\n");
        let mut id = 1;
        for k in 0..32 {
            let off = if k % 2 == 0 { 0.5 } else { 1.0 };
            let z = DIAMETER / 2.0 + 0.05e-3 + k as f64 * LAYER;
            for j in 0..n {
                for i in 0..n {
                    let (x, y) = ((i as f64 + off) * SPACING, (j as f64 + off) * SPACING);
                    let _ = writeln!(s, "{id} 1 {DIAMETER} 1536 {x:.9} {y:.9} {z:.9}");
                    id += 1;
                }
            }
        }
        std::fs::write(&path, s).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(path)
    }

    /// Writes the stirred-case lattice (`points`, metres) and settles it for `settle_steps` steps
    /// on `ranks` ranks (not timed), leaving a restart file.
    pub fn prepare_stir(
        &self,
        points: &[[f64; 3]],
        meshes: &Path,
        settle_steps: u64,
        ranks: usize,
    ) -> granmix::Result<()> {
        let data = self.dir.join("stir.data");
        let mut s = String::with_capacity(points.len() * 64);
        let _ = write!(s, "granmix stirred lattice\n\n{} atoms\n2 atom types\n\n", points.len());
        let _ = write!(s, "-0.062 0.062 xlo xhi\n-0.062 0.062 ylo yhi\n-0.001 0.15 zlo zhi\n\nAtoms\n\n");
        for (k, p) in points.iter().enumerate() {
            let _ = writeln!(s, "{} 1 {DIAMETER} 1536 {:.9} {:.9} {:.9}", k + 1, p[0], p[1], p[2]);
        }
        std::fs::write(&data, s).map_err(|e| format!("cannot write {}: {e}", data.display()))?;
        std::fs::write(self.dir.join("in.stir_prep"), stir_prep_input()).map_err(|e| e.to_string())?;
        std::fs::write(self.dir.join("in.stir"), stir_input()).map_err(|e| e.to_string())?;
        let log = self.dir.join("stir_prep.log");
        let vars = format!(
            "-var data {} -var meshes {} -var steps {settle_steps} -log {} -echo none",
            data.display(),
            meshes.display(),
            log.display()
        );
        let cmd = command("in.stir_prep", &vars, ranks);
        let ok =
            Command::new("sh").args(["-c", &cmd]).current_dir(&self.dir).status().map_err(|e| e.to_string())?.success();
        if !ok || !self.dir.join("stir_settled.restart").exists() {
            return Err(format!("LIGGGHTS failed to settle the stirred case; see {}", log.display()).into());
        }
        Ok(())
    }

    /// Runs the timed stirring for `steps` steps on `ranks` ranks from the settled restart.
    pub fn run_stir(&self, particles: usize, meshes: &Path, ranks: usize, steps: u64) -> granmix::Result<Timing> {
        let log = self.dir.join(format!("stir_np{ranks}.log"));
        let vars = format!("-var meshes {} -var steps {steps} -log {} -echo none", meshes.display(), log.display());
        let cmd = command("in.stir", &vars, ranks);
        self.run_timed(&cmd, &log, particles, ranks, steps)
    }

    fn run_timed(&self, cmd: &str, log: &Path, particles: usize, ranks: usize, steps: u64) -> granmix::Result<Timing> {
        let out = Command::new("sh").args(["-c", cmd]).current_dir(&self.dir).output().map_err(|e| e.to_string())?;
        let text = std::fs::read_to_string(log).unwrap_or_default();
        let loop_time = text
            .lines()
            .find(|l| l.starts_with("Loop time of") && l.contains(&format!("for {steps} steps")))
            .and_then(|l| l.split_whitespace().nth(3))
            .and_then(|t| t.parse::<f64>().ok())
            .ok_or_else(|| {
                format!(
                    "LIGGGHTS did not report a loop time (exit {:?}); see {}\n{}",
                    out.status.code(),
                    log.display(),
                    String::from_utf8_lossy(&out.stderr)
                )
            })?;
        Ok(Timing {
            particles,
            ranks,
            steps,
            loop_time_s: loop_time,
            particle_steps_per_s: particles as f64 * steps as f64 / loop_time,
        })
    }

    /// Runs the mixer case: the input `text` on the data file `data` for `steps` steps on `ranks`
    /// ranks; returns the timing and the last thermo row (step, atoms, kinetic energy, rotational
    /// energy, mean and highest centre).
    pub fn run_mixer(
        &self,
        text: &str,
        data: &Path,
        particles: usize,
        ranks: usize,
        steps: u64,
    ) -> granmix::Result<(Timing, Vec<f64>)> {
        std::fs::write(self.dir.join("in.mixer"), text).map_err(|e| e.to_string())?;
        let log = self.dir.join(format!("mixer_np{ranks}.log"));
        let vars = format!("-var data {} -var steps {steps} -log {} -echo none", data.display(), log.display());
        let timing = self.run_timed(&command("in.mixer", &vars, ranks), &log, particles, ranks, steps)?;
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let row = last_thermo_row(&text, steps)
            .ok_or_else(|| format!("LIGGGHTS wrote no thermo row for the mixer case; see {}", log.display()))?;
        Ok((timing, row))
    }

    /// Runs the settle case for `steps` steps on `ranks` MPI ranks and reads LIGGGHTS's loop time.
    pub fn run_settle(&self, particles: usize, n: usize, ranks: usize, steps: u64) -> granmix::Result<Timing> {
        let data = self.write_data(particles, n)?;
        let l = (n as f64 + 0.5) * SPACING;
        let log = self.dir.join(format!("settle_{particles}_np{ranks}.log"));
        let vars =
            format!("-var data {} -var L {l:.6} -var steps {steps} -log {} -echo none", data.display(), log.display());
        let cmd = command("in.settle", &vars, ranks);
        self.run_timed(&cmd, &log, particles, ranks, steps)
    }
}

/// The paper's contact law in LIGGGHTS's words, for `pair_style gran` and `fix wall/gran`.
pub(crate) const MODEL: &str = "model hertz tangential history cohesion sjkr rolling_friction epsd2";

/// The opening of every LIGGGHTS input of these comparisons: granular atoms in SI units, the
/// particles from `read` (a `read_data` or `read_restart` line), every material of `table` as an
/// atom type (material k is type k + 1, particles and walls alike: E and ν per type, e, μ, μ_r
/// and k_c per type pair), the paper's contact law, the time step `dt` [s], the skin [m] and
/// gravity along −z.
pub(crate) fn preamble(read: &str, table: &PairTable, dt: f64, skin: f64) -> String {
    let n = table.len();
    let per_type =
        |f: &dyn Fn(&Material) -> f64| -> String { table.materials().iter().map(|m| format!(" {}", f(m))).collect() };
    let per_pair = |f: &dyn Fn(&Interaction) -> f64| -> String {
        let mut s = format!(" {n}");
        for a in 0..n {
            for b in 0..n {
                let _ = write!(s, " {}", f(&table.get(MaterialId(a as u16), MaterialId(b as u16)).interaction));
            }
        }
        s
    };
    format!(
        "atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
units           si
{read}
neighbor        {skin} bin
neigh_modify    delay 0
fix m1 all property/global youngsModulus peratomtype{}
fix m2 all property/global poissonsRatio peratomtype{}
fix m3 all property/global coefficientRestitution peratomtypepair{}
fix m4 all property/global coefficientFriction peratomtypepair{}
fix m5 all property/global coefficientRollingFriction peratomtypepair{}
fix m6 all property/global cohesionEnergyDensity peratomtypepair{}
pair_style gran {MODEL}
pair_coeff      * *
timestep        {dt}
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
",
        per_type(&|m| m.youngs_modulus),
        per_type(&|m| m.poisson_ratio),
        per_pair(&|i| i.restitution),
        per_pair(&|i| i.friction),
        per_pair(&|i| i.rolling_friction),
        per_pair(&|i| i.cohesion_energy_density),
    )
}

/// The reference cases' preamble: their material table (type 1 particles, type 2 walls), step
/// 10 µs and skin 1 mm.
fn reference_preamble(read: &str) -> String {
    preamble(read, &granmix::sim::settle::reference_materials(true), 1.0e-5, 1.0e-3)
}

/// Case B preparation: fill and settle with the paddle at rest, then a restart file.
fn stir_prep_input() -> String {
    format!(
        "{}\
fix container all mesh/surface file ${{meshes}}/container.stl type 2
fix paddle    all mesh/surface file ${{meshes}}/paddle.stl    type 2
fix walls all wall/gran {MODEL} mesh n_meshes 2 meshes container paddle
fix integr all nve/sphere
thermo          1000
thermo_modify   lost ignore norm no
run             ${{steps}}
write_restart   stir_settled.restart
",
        reference_preamble("read_data       ${data}")
    )
}

/// Case B timed run: the paddle turns at 400 rpm (period 0.15 s) under a lid.
fn stir_input() -> String {
    format!(
        "{}\
fix container all mesh/surface file ${{meshes}}/container.stl type 2
fix paddle    all mesh/surface file ${{meshes}}/paddle.stl    type 2
fix lid       all mesh/surface file ${{meshes}}/lid.stl       type 2
fix walls all wall/gran {MODEL} mesh n_meshes 3 meshes container paddle lid
fix rot all move/mesh mesh paddle rotate origin 0. 0. 0. axis 0. 0. 1. period 0.15
fix integr all nve/sphere
compute rke all erotate/sphere
thermo_style    custom step atoms ke c_rke
thermo          1000
thermo_modify   lost ignore norm no
run             ${{steps}}
",
        reference_preamble("read_restart    stir_settled.restart")
    )
}

/// The settle case in LIGGGHTS syntax: the paper's contact model on particles (type 1) and the
/// five plane walls (type 2), the material and step of `granmix_sim::settle`.
fn settle_input() -> String {
    let mut s = reference_preamble("read_data       ${data}");
    for (name, plane, at) in [
        ("wx0", "xplane", "0.0"),
        ("wx1", "xplane", "${L}"),
        ("wy0", "yplane", "0.0"),
        ("wy1", "yplane", "${L}"),
        ("wz0", "zplane", "0.0"),
    ] {
        let _ = writeln!(s, "fix {name} all wall/gran {MODEL} primitive type 2 {plane} {at}");
    }
    s.push_str(
        "fix integr all nve/sphere
compute rke all erotate/sphere
thermo_style    custom step atoms ke c_rke
thermo          1000
thermo_modify   lost ignore norm no
run             ${steps}
",
    );
    s
}

/// The study's mixer case from a settled bed: the particles of the data file `${data}`, the
/// `parts` as `(fix name, STL file in metres)` of the walls' type (the last of `table`), the one
/// named `stirrer` turning about z at `rpm` from the first step; `${steps}` steps with the
/// atoms, kinetic energies and the mean and highest centre as thermo output.
pub(crate) fn mixer_input(parts: &[(String, PathBuf)], table: &PairTable, dt: f64, skin: f64, rpm: f64) -> String {
    let mut s = preamble("read_data       ${data}", table, dt, skin);
    let wall_type = table.len();
    for (name, file) in parts {
        let _ = writeln!(s, "fix {name} all mesh/surface file {} type {wall_type}", file.display());
    }
    let names: Vec<&str> = parts.iter().map(|p| p.0.as_str()).collect();
    let _ = writeln!(s, "fix walls all wall/gran {MODEL} mesh n_meshes {} meshes {}", names.len(), names.join(" "));
    let _ =
        writeln!(s, "fix rot all move/mesh mesh stirrer rotate origin 0. 0. 0. axis 0. 0. 1. period {}", 60.0 / rpm);
    s.push_str(
        "fix integr all nve/sphere
compute rke all erotate/sphere
variable zr atom z
compute zave all reduce ave v_zr
compute ztop all reduce max v_zr
thermo_style    custom step atoms ke c_rke c_zave c_ztop
thermo          1000
thermo_modify   lost ignore norm no
run             ${steps}
",
    );
    s
}

/// The last thermo row before the loop time of a run of `steps` steps in a LIGGGHTS log.
pub(crate) fn last_thermo_row(log: &str, steps: u64) -> Option<Vec<f64>> {
    let lines: Vec<&str> = log.lines().collect();
    let end = lines.iter().position(|l| l.starts_with("Loop time of") && l.contains(&format!("for {steps} steps")))?;
    lines[..end].iter().rev().find_map(|l| {
        let v: Vec<f64> = l.split_whitespace().map(|w| w.parse::<f64>()).collect::<Result<_, _>>().ok()?;
        (!v.is_empty()).then_some(v)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_preamble_writes_every_type_and_pair_of_the_table() {
        let s = reference_preamble("read_data x.data");
        assert!(s.contains("youngsModulus peratomtype 26000000 26000000\n"), "{s}");
        assert!(s.contains("coefficientFriction peratomtypepair 2 0.6 0.4 0.4 0.4\n"), "{s}");
        assert!(s.contains("cohesionEnergyDensity peratomtypepair 2 4000 4000 4000 4000\n"), "{s}");
        assert!(s.contains("neighbor        0.001 bin\n") && s.contains("timestep        0.00001\n"), "{s}");
        let case = granmix::mixer_case::MixerCase::study();
        let plan = case.plan().unwrap();
        let text = mixer_input(&[("stirrer".into(), PathBuf::from("s.stl"))], &plan.table, 1e-5, 6e-4, 400.0);
        assert!(text.contains("coefficientRestitution peratomtypepair 3 "), "{text}");
        assert!(text.contains("fix stirrer all mesh/surface file s.stl type 3\n"), "{text}");
        assert!(text.contains("period 0.15\n"), "{text}");
    }

    #[test]
    fn the_last_thermo_row_is_read() {
        let log =
            "Step Atoms KinEng\n 0 10 0\n 1000 10 0.5\nLoop time of 1.5 on 1 procs for 1000 steps with 10 atoms\n";
        assert_eq!(last_thermo_row(log, 1000), Some(vec![1000.0, 10.0, 0.5]));
    }
}
