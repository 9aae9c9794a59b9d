//! File formats for granmix. Everything that touches the file system lives here or above, never
//! in the physics kernels.
//!
//! * [`atomic`]: the one atomic file replacement every writer goes through (temporary file in
//!   the same folder, fsync, rename, fsync of the folder);
//! * [`tables`]: the CSV tables of a run, its analysis, a study and a gap dataset, one serde row
//!   type per table, written with round-tripping numbers and read back with the file and line in
//!   every error;
//! * [`documents`]: RON documents read (scenarios, studies, datasets) and RON and JSON written
//!   (run manifests, summaries, analyses);
//! * [`stl`]: STL meshes (ASCII and binary read, binary written atomically), converted to
//!   [`granmix_tool::TriMesh`] in metres and checked on load;
//! * [`checkpoint`]: versioned, checksummed, atomically written snapshots of a whole `World`;
//! * [`vtk`]: particles (`.vtu`), tool meshes (`.vtp`) and time series (`.pvd`) for ParaView;
//! * [`vti`]: cell maps on a regular grid (concentration, mixing index, …) as VTK image data
//!   (`.vti`), written and read back;
//! * [`vtu_read`]: particle files (`.vtu`, binary, ascii or raw appended) and `.pvd` series read
//!   back for post-processing;
//! * [`dump`]: LIGGGHTS/LAMMPS `dump custom` text files read, to compare with reference runs;
//! * [`positions`]: particle positions and species to start a run from: LIGGGHTS data files,
//!   dump frames and CSV tables, gzip or not;
//! * [`maps`]: pictures without external tools: map slices as SVG (axes in mm, colour bar) or
//!   PNG, and line charts as SVG;
//! * [`charts`]: line and bar charts for parameter-study reports (error bars, legend, round
//!   ticks) as SVG, and any SVG rendered to a readable PNG with `resvg`.
//!
//! Every whole file is written through [`atomic`]; readers never panic on bad
//! input but return errors naming the file and what is wrong.

pub mod atomic;
pub mod charts;
pub mod checkpoint;
pub mod documents;
pub mod dump;
pub mod maps;
pub mod positions;
pub mod stl;
pub mod tables;
pub mod vti;
pub mod vtk;
pub mod vtu_read;
mod xml;
