//! Running LIGGGHTS 3.8 (Debian package `liggghts`) on the same settle case as granmix, for the
//! side-by-side benchmark. The input script and the lattice data file are generated here from the
//! case definition (`granmix_sim::settle`), so both codes start from the identical state.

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

const MATERIAL_AND_MODEL: &str = "\
atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
units           si
";

const COEFFICIENTS: &str = "\
neighbor        0.001 bin
neigh_modify    delay 0
fix m1 all property/global youngsModulus peratomtype 2.6e7 2.6e7
fix m2 all property/global poissonsRatio peratomtype 0.3 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 2 0.17 0.17 0.17 0.17
fix m4 all property/global coefficientFriction peratomtypepair 2 0.6 0.4 0.4 0.4
fix m5 all property/global coefficientRollingFriction peratomtypepair 2 0.2 0.2 0.2 0.2
fix m6 all property/global cohesionEnergyDensity peratomtypepair 2 4000 4000 4000 4000
pair_style gran model hertz tangential history cohesion sjkr rolling_friction epsd2
pair_coeff      * *
timestep        1.0e-5
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
";

/// Case B preparation: fill and settle with the paddle at rest, then a restart file.
fn stir_prep_input() -> String {
    format!(
        "{MATERIAL_AND_MODEL}read_data       ${{data}}\n{COEFFICIENTS}\
fix container all mesh/surface file ${{meshes}}/container.stl type 2
fix paddle    all mesh/surface file ${{meshes}}/paddle.stl    type 2
fix walls all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 mesh n_meshes 2 meshes container paddle
fix integr all nve/sphere
thermo          1000
thermo_modify   lost ignore norm no
run             ${{steps}}
write_restart   stir_settled.restart
"
    )
}

/// Case B timed run: the paddle turns at 400 rpm (period 0.15 s) under a lid.
fn stir_input() -> String {
    format!(
        "{MATERIAL_AND_MODEL}read_restart    stir_settled.restart\n{COEFFICIENTS}\
fix container all mesh/surface file ${{meshes}}/container.stl type 2
fix paddle    all mesh/surface file ${{meshes}}/paddle.stl    type 2
fix lid       all mesh/surface file ${{meshes}}/lid.stl       type 2
fix walls all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 mesh n_meshes 3 meshes container paddle lid
fix rot all move/mesh mesh paddle rotate origin 0. 0. 0. axis 0. 0. 1. period 0.15
fix integr all nve/sphere
compute rke all erotate/sphere
thermo_style    custom step atoms ke c_rke
thermo          1000
thermo_modify   lost ignore norm no
run             ${{steps}}
"
    )
}

/// The settle case in LIGGGHTS syntax: the paper's contact model on particles (type 1) and the
/// five plane walls (type 2), the material and step of `granmix_sim::settle`.
fn settle_input() -> String {
    format!("{MATERIAL_AND_MODEL}read_data       ${{data}}\n{COEFFICIENTS}fix wx0 all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 primitive type 2 xplane 0.0
fix wx1 all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 primitive type 2 xplane ${{L}}
fix wy0 all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 primitive type 2 yplane 0.0
fix wy1 all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 primitive type 2 yplane ${{L}}
fix wz0 all wall/gran model hertz tangential history cohesion sjkr rolling_friction epsd2 primitive type 2 zplane 0.0
fix integr all nve/sphere
compute rke all erotate/sphere
thermo_style    custom step atoms ke c_rke
thermo          1000
thermo_modify   lost ignore norm no
run             ${{steps}}
")
}
