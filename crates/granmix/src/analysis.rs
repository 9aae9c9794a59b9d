//! Mixing analysis of a run: the indices of one frame for the time series, and the reports of a
//! whole run directory (`granmix analyze`, also called at the end of `granmix run`).

use crate::mixing::degree::{mixing_degree, MixingDegree};
use crate::mixing::grid::{AnalysisGrid, CellCounts};
use crate::mixing::lacey::{lacey, Basis, Lacey};
use crate::mixing::porosity::{bed_porosity, Porosity};
use crate::mixing::{Bed, SpeciesMass};
use crate::scenario::{Plan, Scenario, API};
use crate::tool::mixer;
use glam::DVec3;
use granmix_contact::MaterialId;
use serde::{Deserialize, Serialize};

/// The indices of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameIndices {
    /// Simulated time [s].
    pub time: f64,
    /// The paper's mixing degree and its normalised value (`None` until both powders are in).
    pub mixing: Option<MixingDegree>,
    /// Lacey index and cell RSD, number basis.
    pub lacey: Option<Lacey>,
    /// Lacey index and cell RSD, mass basis.
    pub lacey_mass: Option<Lacey>,
    /// Bed porosity.
    pub porosity: Option<Porosity>,
}

/// Computes the indices of frames on one fixed grid over the chamber, reusing its buffers.
#[derive(Debug, Clone)]
pub struct Analyzer {
    /// The grid (lattice-aligned, covering the chamber and the cone).
    pub grid: AnalysisGrid,
    /// Fewest particles a cell needs to count.
    pub min_population: u32,
    /// Particle-mass statistics of the parcels (tracer = API, other = excipient).
    pub parcel_masses: (SpeciesMass, SpeciesMass),
    /// Cube edge of the porosity grid [m].
    pub porosity_cell: f64,
    counts: CellCounts,
    tracer: Vec<bool>,
    volume: Vec<f64>,
}

impl Analyzer {
    /// The analyser of a scenario's runs.
    pub fn new(scenario: &Scenario, plan: &Plan) -> Self {
        let a = &scenario.analysis;
        let cell = DVec3::new(a.cell.0, a.cell.1, a.cell.2);
        let r = mixer::CHAMBER_TOP_RADIUS;
        let grid = AnalysisGrid::covering(
            DVec3::new(-r, -r, -mixer::CONE_DEPTH),
            DVec3::new(r, r, mixer::CHAMBER_HEIGHT) - cell * 1e-9,
            cell,
        );
        let parcel_mass = |d: f64, rho: f64| rho * std::f64::consts::PI / 6.0 * d * d * d;
        Self {
            grid,
            min_population: a.min_population,
            parcel_masses: (
                SpeciesMass::uniform(parcel_mass(plan.api.diameter, plan.api.true_density)),
                SpeciesMass::uniform(parcel_mass(plan.excipient.diameter, plan.excipient.true_density)),
            ),
            porosity_cell: 2.0 * plan.excipient.diameter.max(plan.api.diameter),
            counts: CellCounts::default(),
            tracer: Vec::new(),
            volume: Vec::new(),
        }
    }

    /// The indices of the particles with centres `position` [m], materials `material`, masses
    /// `mass` [kg] and radii `radius` [m] at time `time` [s].
    pub fn frame(
        &mut self,
        time: f64,
        position: &[DVec3],
        material: &[MaterialId],
        mass: &[f64],
        radius: &[f64],
    ) -> FrameIndices {
        self.tracer.clear();
        self.tracer.extend(material.iter().map(|m| *m == API));
        self.volume.clear();
        self.volume.extend(radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r));
        let bed = Bed { position, mass, tracer: &self.tracer };
        self.counts.rebin(&self.grid, &bed);
        FrameIndices {
            time,
            mixing: mixing_degree(&self.counts, self.min_population),
            lacey: lacey(&self.counts, self.min_population, Basis::Number, self.parcel_masses),
            lacey_mass: lacey(&self.counts, self.min_population, Basis::Mass, self.parcel_masses),
            porosity: bed_porosity(position, &self.volume, mass, self.porosity_cell),
        }
    }

    /// The cell counts of the last frame.
    pub fn counts(&self) -> &CellCounts {
        &self.counts
    }
}
