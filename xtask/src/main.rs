//! `cargo xtask <command>`: repository tasks that are not part of the library.
//!
//! * `bench settle|stir [--vs liggghts]`: throughput of the reference settle and stirred cases on
//!   1 and 2 threads, optionally side by side with LIGGGHTS on 1 and 2 MPI ranks in the same
//!   invocation;
//! * `tidy`: repository policy (dependency direction, no I/O in physics kernels);
//! * `geometry [--check]`: the generated mixer parts (STL) and their pictures.

mod bench;
mod geometry;
mod liggghts;
mod render;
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
        /// Which case: `settle` (reference case A).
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
    },
    /// Checks repository policy: dependency direction and forbidden calls in kernel crates.
    Tidy,
    /// Writes the generated mixer parts to geometry/ (STL, mm) and their pictures to docs/img/.
    Geometry {
        /// Only check that geometry/ matches the generator (for CI).
        #[arg(long)]
        check: bool,
    },
}

/// The workspace root, whatever the current folder.
pub fn project_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace root").to_path_buf()
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bench { case, vs, sizes, threads, steps, repeats, out, meshes } => {
            bench::run(&bench::BenchParams { case, vs, sizes, threads, steps, repeats, out, meshes })
        }
        Command::Tidy => tidy::run(),
        Command::Geometry { check } => geometry::run(check),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
