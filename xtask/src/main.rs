//! `cargo xtask <command>`: repository tasks that are not part of the library.
//!
//! * `bench settle|stir|mixer [--vs liggghts] [--large]`: throughput of the reference settle and
//!   stirred cases and of a study point's mixer case on 1 and 2 threads, optionally side by side
//!   with LIGGGHTS on 1 and 2 MPI ranks in the same invocation (`--large`: settle at 10⁶);
//! * `tidy`: repository policy (dependency direction, no I/O in physics kernels);
//! * `geometry [--check]`: the generated mixer parts (STL) and their pictures;
//! * `sweep STUDY [--jobs N] [--dry-run] [--force] [--emit-slurm DIR]`: a parameter study's points
//!   as separate `granmix` runs, cached, then its report;
//! * `report STUDY [--from DIR]`: the report of a study from finished run directories;
//! * `gap-validate [--size ci|full]`: the gap diagnosis checked blind on twin datasets.

mod bench;
mod ensemble;
mod gap_liggghts;
mod gap_validate;
mod geometry;
mod invariance_report;
mod liggghts;
mod render;
mod report;
mod slurm;
mod sweep;
mod tidy;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "cargo xtask", about = "granmix repository tasks")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Benchmarks (particle-steps per second).
    Bench {
        /// Which case: `settle` (reference case A), `stir` (case B), `mixer` (a study point).
        case: bench::Case,
        /// Peer code to run side by side (`liggghts`); installed with apt-get when missing.
        #[arg(long)]
        vs: Option<bench::Peer>,
        /// Particle counts (20000 and 80000 are the reference sizes).
        #[arg(long, value_delimiter = ',', default_value = "20000,80000")]
        sizes: Vec<usize>,
        /// Thread (and MPI rank) counts.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Timed steps per run.
        #[arg(long, default_value_t = 5000)]
        steps: u64,
        /// Repeats per configuration (the median is reported).
        #[arg(long, default_value_t = 1)]
        repeats: usize,
        /// Output folder for the JSON and Markdown reports.
        #[arg(long, default_value = "bench-results")]
        out: PathBuf,
        /// Folder with the stirred case's container.stl, paddle.stl and lid.stl (default: the
        /// shared reference folder beside the repository).
        #[arg(long)]
        meshes: Option<PathBuf>,
        /// Settle only: 80,000 and 1,002,528 spheres (the settle lattice scaled up) instead of
        /// `--sizes`, with the engine's bytes per particle (not in CI: minutes per run).
        #[arg(long)]
        large: bool,
    },
    /// Checks repository policy: dependency direction and forbidden calls in kernel crates.
    Tidy,
    /// Runs a parameter study (a RON file under studies/) and writes its report.
    Sweep {
        /// The study file.
        study: PathBuf,
        /// Points run at once (default: cores / threads).
        #[arg(long)]
        jobs: Option<usize>,
        /// Threads of each point (default 1: separate runs scale better than threads).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Print the points, their parcels, steps and estimated cost, and run nothing.
        #[arg(long)]
        dry_run: bool,
        /// Run every point again, finished or not.
        #[arg(long)]
        force: bool,
        /// Cache of run directories (default runs/cache).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// Write a Slurm job array for the points to this folder instead of running them.
        #[arg(long)]
        emit_slurm: Option<PathBuf>,
        /// Report folder (default reports/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The granmix binary to run (default: the workspace's build in the Cargo profile named by
        /// `GRANMIX_CLI_PROFILE`, `release` unless set; built when stale).
        #[arg(long)]
        granmix: Option<PathBuf>,
    },
    /// Writes a study's report from finished run directories.
    Report {
        /// The study file.
        study: PathBuf,
        /// Folder written by `sweep --emit-slurm` (its runs/), or a cache of run directories
        /// (default runs/cache).
        #[arg(long)]
        from: Option<PathBuf>,
        /// Report folder (default reports/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Writes the generated mixer parts to geometry/ (STL, mm) and their pictures to docs/img/.
    Geometry {
        /// Only check that geometry/ matches the generator (for CI).
        #[arg(long)]
        check: bool,
    },
    /// Gap datasets from LIGGGHTS (a code granmix did not write): a stirred two-species bed with
    /// and without an effect the model leaves out, and the model scenario (`data/liggghts-stir/`).
    GapLiggghts {
        /// Output folder (default `data/liggghts-stir`, or `data/liggghts-stir-Nk` for another
        /// `--particles`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// LIGGGHTS working folder (default `target/gap-liggghts`, or `target/gap-liggghts-N`).
        #[arg(long)]
        work: Option<PathBuf>,
        /// Spheres in the bed, in whole thousands: the first of the reference case's lattice
        /// sites, bottom up (`data/liggghts-stir-10k` has 10,000, the cost case).
        #[arg(long, default_value_t = gap_liggghts::PARTICLES)]
        particles: usize,
    },
    /// Stirred parity with LIGGGHTS as ensembles: both codes from jittered copies of one lattice,
    /// observables compared with Welch's test (`reports/ensemble/`).
    Ensemble {
        /// The case: the layered LIGGGHTS gap case, or the shared reference case B.
        #[arg(long, value_enum, default_value_t = ensemble::Case::Layered)]
        case: ensemble::Case,
        /// Runs per code.
        #[arg(long, default_value_t = 8)]
        members: usize,
        /// Paddle speed [rpm].
        #[arg(long, default_value_t = 400.0)]
        rpm: f64,
        /// Report folder.
        #[arg(long, default_value = "reports/ensemble")]
        out: PathBuf,
        /// Working folder of the runs.
        #[arg(long, default_value = "target/ensemble")]
        work: PathBuf,
        /// Runs at once, of either code (one thread or rank each).
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Rolling friction of every pair in both codes instead of the model's (0 takes EPSD2
        /// out of the comparison).
        #[arg(long)]
        rolling: Option<f64>,
        /// granmix with LIGGGHTS's rolling rate against a wall (the wall's spin ignored), in its
        /// own member folders, against the same LIGGGHTS members.
        #[arg(long)]
        liggghts_walls: bool,
        /// granmix with LIGGGHTS's EPSD2 update (the stored rolling torque not projected onto the
        /// tangent plane), in its own member folders.
        #[arg(long)]
        liggghts_epsd2: bool,
    },
    /// The gap diagnosis checked blind on twin datasets whose hidden cause only the scorer knows.
    GapValidate(gap_validate::Params),
}

/// The workspace root, whatever the current folder.
pub fn project_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace root").to_path_buf()
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bench { case, vs, sizes, threads, steps, repeats, out, meshes, large } => {
            bench::run(&bench::BenchParams { case, vs, sizes, threads, steps, repeats, out, meshes, large })
        }
        Command::Tidy => tidy::run(),
        Command::Sweep { study, jobs, threads, dry_run, force, cache, emit_slurm, out, granmix } => {
            let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
            let jobs = jobs.unwrap_or((cores / threads.max(1)).max(1));
            sweep::run(&sweep::SweepParams { study, jobs, threads, dry_run, force, cache, emit_slurm, out, granmix })
        }
        Command::Report { study, from, out } => report::from_runs(&study, from, out),
        Command::Geometry { check } => geometry::run(check),
        Command::Ensemble { case, members, rpm, out, work, jobs, rolling, liggghts_walls, liggghts_epsd2 } => {
            let root = project_root();
            let (out, work) = (root.join(out), root.join(work));
            let p = ensemble::Params { case, members, rpm, out, work, jobs, rolling, liggghts_walls, liggghts_epsd2 };
            ensemble::run(&p)
        }
        Command::GapLiggghts { out, work, particles } => {
            let root = project_root();
            let (default_out, default_work) = gap_liggghts::default_folders(particles);
            let (out, work) = (out.unwrap_or(default_out), work.unwrap_or(default_work));
            gap_liggghts::run(&root.join(out), &root.join(work), particles)
        }
        Command::GapValidate(p) => gap_validate::run(&p),
    };
    if let Err(e) = result {
        eprintln!("error: {}", e.chain());
        std::process::exit(1);
    }
}
