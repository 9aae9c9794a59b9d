//! Spatial hashing for granmix.
//!
//! * [`CellGrid`]: a uniform grid of cubic cells fitted to the particles' bounding box, filled by
//!   a counting sort (`O(N)`), which also yields the cell order used to reorder particles for
//!   memory locality ([`CellGrid::cell_order`]).
//! * [`NeighborList`]: a Verlet half list (each pair once, `j > i`) of all pairs closer than
//!   `R_i + R_j + skin`, built in parallel from the grid, with the displacement test that says
//!   when it must be rebuilt (some particle moved more than half the skin since the build).
//! * [`ForceChunks`]: a partition of the particle range such that the pairs of chunk `k` only
//!   touch chunks `k` and `k + 1`, so even and odd chunks can accumulate forces in parallel with
//!   no atomics and a summation order that does not depend on the thread count.
//!
//! * [`avx2_dispatch!`]: a kernel compiled for AVX2 where the processor has it (a run-time choice
//!   only in a baseline build; the workspace's own build targets x86-64-v3).
//!
//! No I/O, no knowledge of contact physics.

mod cell_grid;
mod chunks;
mod dispatch;
mod verlet;

pub use cell_grid::CellGrid;
pub use chunks::ForceChunks;
pub use verlet::{brute_force_pairs, NeighborList, NonFiniteParticle, ReferencePositions, ReferenceSlice};
