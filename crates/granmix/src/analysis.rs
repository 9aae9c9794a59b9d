//! Mixing analysis of a run: the indices of one frame for the time series, and the reports of a
//! whole run directory (`granmix analyze`, also called at the end of `granmix run`).

use crate::error::Error;
use crate::io::charts::slice_png_from_svg;
use crate::io::documents::write_json;
use crate::io::maps::{write_curves_svg, write_slice_svg, ScalarField, SliceAxis};
use crate::io::tables::{read_table_lines, write_table, CellSizeRow, DischargeRow, MixingRow, SamplingRow};
use crate::io::vti::write_cell_map_vti;
use crate::io::vtu_read::{read_particles_vtu, read_pvd, ParticleFrame};
use crate::lognormal::SizeDistribution;
use crate::mixing::convergence::{cell_size_study, CellSizeStudy};
use crate::mixing::degree::{mixing_degree, mixing_degree_map, MixingDegree};
use crate::mixing::grid::{AnalysisGrid, CellCounts};
use crate::mixing::lacey::{lacey, Basis, Lacey};
use crate::mixing::porosity::{bed_porosity, Porosity};
use crate::mixing::sampling::{virtual_sampling, Discharged, SamplingPlan, SamplingResult};
use crate::mixing::{Bed, SpeciesMass};
use crate::scenario::{MixerGeometry, Plan, SamplingSource, Scenario, API, EXCIPIENT};
use glam::DVec3;
use granmix_contact::MaterialId;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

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
        let g = &plan.geometry;
        let grid = AnalysisGrid::covering(g.lower(), g.upper() - cell * 1e-9, cell);
        let parcel_mass = |d: f64, rho: f64| rho * std::f64::consts::PI / 6.0 * d * d * d;
        Self {
            grid,
            min_population: a.min_population,
            parcel_masses: (
                species_mass(&plan.sizes.1, plan.api.true_density, 1.0)
                    .unwrap_or_else(|| SpeciesMass::uniform(parcel_mass(plan.api.diameter, plan.api.true_density))),
                species_mass(&plan.sizes.0, plan.excipient.true_density, 1.0).unwrap_or_else(|| {
                    SpeciesMass::uniform(parcel_mass(plan.excipient.diameter, plan.excipient.true_density))
                }),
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

/// Where the powder lies in the vessel: the measures behind the paper's remarks on the low-powder
/// region around the axis (its Fig. 9), on deflectors spreading the powder (Fig. 12) and on the
/// lighter powder gathering at the top (Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BedShape {
    /// Share of the particle volume whose centre lies within 30 % of the wall radius of its height,
    /// over the 9 % a uniformly filled section puts there [-]: below 1, the axis holds less
    /// powder than the rest of the bed.
    pub axis_fill_ratio: f64,
    /// Height below which 95 % of the particle volume lies [m] (z = 0 at the top of the cone).
    pub bed_top: f64,
    /// Share of the vessel's volume in analysis cells that hold at least one particle [-].
    pub occupied_fraction: f64,
    /// Mean height of the API parcels minus that of the excipient parcels [m]: positive when the
    /// API rides on top.
    pub api_height_excess: f64,
}

impl BedShape {
    /// The shape of the bed of particles at `position` [m] with volumes `volume` [m³] and API
    /// flags `tracer`, in the vessel `g`, binned on `grid`.
    pub fn measure(
        position: &[DVec3],
        volume: &[f64],
        tracer: &[bool],
        g: &MixerGeometry,
        grid: &AnalysisGrid,
    ) -> Option<Self> {
        let total: f64 = volume.iter().sum();
        if position.is_empty() || total <= 0.0 {
            return None;
        }
        let wall = |z: f64| g.wall_radius(z);
        let mut core = 0.0;
        let mut by_height: Vec<(f64, f64)> = Vec::with_capacity(position.len());
        let (mut z_api, mut n_api, mut z_exc, mut n_exc) = (0.0, 0usize, 0.0, 0usize);
        let mut occupied = vec![false; grid.len()];
        for ((p, v), t) in position.iter().zip(volume).zip(tracer) {
            let r = (p.x * p.x + p.y * p.y).sqrt();
            if r < 0.3 * wall(p.z) {
                core += v;
            }
            by_height.push((p.z, *v));
            if *t {
                z_api += p.z;
                n_api += 1;
            } else {
                z_exc += p.z;
                n_exc += 1;
            }
            if let Some(c) = grid.cell_of(*p) {
                occupied[c] = true;
            }
        }
        by_height.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut acc = 0.0;
        let mut bed_top = by_height.last().map_or(0.0, |h| h.0);
        for (z, v) in &by_height {
            acc += v;
            if acc >= 0.95 * total {
                bed_top = *z;
                break;
            }
        }
        let cell_volume = grid.cell.x * grid.cell.y * grid.cell.z;
        let occupied_fraction = occupied.iter().filter(|o| **o).count() as f64 * cell_volume / g.capacity;
        let api_height_excess = if n_api > 0 && n_exc > 0 { z_api / n_api as f64 - z_exc / n_exc as f64 } else { 0.0 };
        Some(Self { axis_fill_ratio: core / total / 0.09, bed_top, occupied_fraction, api_height_excess })
    }
}

/// What `granmix analyze` found in a run directory.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunAnalysis {
    /// The indices of every frame.
    pub frames: Vec<FrameIndices>,
    /// Time of the frame the maps show: the last one before the outlet opened [s].
    pub map_time: Option<f64>,
    /// The cell-size study on that frame.
    pub cell_study: Option<CellSizeStudy>,
    /// Virtual UV/Vis sampling of the discharge (when the run discharged).
    pub sampling: Option<SamplingResult>,
    /// Where the samples came from.
    pub sampling_source: SamplingSource,
    /// Share of the batch's mass the samples were taken from [-] (the discharged mass over the
    /// filled mass; 1 for [`SamplingSource::BedLayers`]).
    pub sampled_fraction: f64,
    /// The shape of the bed as mixing ended.
    pub bed: Option<BedShape>,
    /// Real particle masses used for the real-particle floor (API, excipient) [kg].
    pub real_masses: (f64, f64),
    /// Files written, relative to the run directory.
    pub files: Vec<String>,
}

fn run_err(e: impl Into<Error>) -> Error {
    e.into()
}

/// Analyses the frames and the discharge of the run in `dir` and writes the reports there:
/// `mixing.csv` (indices per frame), `mixing_map.vti` (cell values of the last frame before the
/// discharge, for ParaView), `mixing_slice_xz.{svg,png}` and `mixing_slice_xy.{svg,png}` (a
/// vertical section through the axis and a horizontal one through the fullest layer, like the
/// paper's Fig. 3 and 7), `mixing_curve.svg` (like its Fig. 6), `cell_size_study.csv`,
/// `sampling.csv` (when the run discharged) and `analysis.json`.
pub fn analyze_run(dir: &Path) -> Result<RunAnalysis, Error> {
    let scenario_path = dir.join("scenario.ron");
    let scenario = Scenario::load(&scenario_path).map_err(run_err)?;
    let plan = scenario.plan(&scenario_path).map_err(run_err)?;
    let mut analyzer = Analyzer::new(&scenario, &plan);
    let pvd = dir.join("particles.pvd");
    let list = read_pvd(&pvd).map_err(|e| Error::run(format!("{e}; is {} a granmix run directory?", dir.display())))?;
    let t_open = scenario.phases.fill + scenario.phases.settle + scenario.phases.mix;
    let density =
        |species: i32| if species == API.0 as i32 { plan.api.true_density } else { plan.excipient.true_density };
    let mut frames = Vec::with_capacity(list.len());
    let mut map_frame: Option<(f64, ParticleFrame)> = None;
    let (mut material, mut mass) = (Vec::new(), Vec::new());
    for (t, path) in &list {
        let f = read_particles_vtu(path).map_err(run_err)?;
        check_frame(&f, path)?;
        species_and_mass(&f, &density, &mut material, &mut mass);
        frames.push(analyzer.frame(*t, &f.position, &material, &mass, &f.radius));
        // The frame written as mixing ends lands within a step of the opening.
        if *t < t_open + 1.5 * plan.dt {
            map_frame = Some((*t, f));
        }
    }
    let mut files = Vec::new();
    let mut out = |name: &str| {
        files.push(name.to_string());
        dir.join(name)
    };
    // Indices per frame.
    let rows: Vec<MixingRow> = frames
        .iter()
        .map(|f| MixingRow {
            time: f.time,
            mixing_degree: f.mixing.map(|m| m.mean),
            mixing_degree_normalised: f.mixing.map(|m| m.normalised),
            mixing_degree_weighted: f.mixing.map(|m| m.weighted),
            random_expectation: f.mixing.map(|m| m.random),
            cells: f.mixing.map(|m| m.cells),
            lacey_number: f.lacey.map(|l| l.index),
            lacey_mass: f.lacey_mass.map(|l| l.index),
            rsd_cells: f.lacey.map(|l| l.rsd),
            rsd_cells_random: f.lacey.map(|l| l.random_rsd),
            porosity: f.porosity.map(|p| p.porosity),
            bulk_density: f.porosity.map(|p| p.bulk_density),
        })
        .collect();
    write_table(&out("mixing.csv"), &rows).map_err(run_err)?;
    // Curves.
    let curve = |g: &dyn Fn(&FrameIndices) -> Option<f64>| -> Vec<(f64, f64)> {
        frames.iter().map(|f| (f.time, g(f).unwrap_or(f64::NAN))).collect()
    };
    let (m, mn, l) = (
        curve(&|f| f.mixing.map(|m| m.mean)),
        curve(&|f| f.mixing.map(|m| m.normalised)),
        curve(&|f| f.lacey.map(|l| l.index)),
    );
    // No curve before both powders are in (a run stopped early).
    if [&m, &mn, &l].iter().any(|c| c.iter().any(|p| p.1.is_finite())) {
        write_curves_svg(
            &out("mixing_curve.svg"),
            &format!("{}: mixing over time", scenario.name),
            "time [s]",
            "index [-]",
            &[("mixing degree (paper eq. 3)", &m), ("mixing degree / random expectation", &mn), ("Lacey (number)", &l)],
        )
        .map_err(run_err)?;
    }
    // Maps and the cell-size study of the bed as mixing ended.
    let mut cell_study = None;
    let mut bed_shape = None;
    let mut layers: Vec<Discharged> = Vec::new();
    let map_time = map_frame.as_ref().map(|(t, _)| *t);
    if let Some((t, f)) = &map_frame {
        species_and_mass(f, &density, &mut material, &mut mass);
        analyzer.frame(*t, &f.position, &material, &mass, &f.radius);
        let counts = analyzer.counts();
        let g = analyzer.grid;
        let nan = vec![f64::NAN; g.len()];
        let degree = mixing_degree_map(counts, analyzer.min_population).unwrap_or_else(|| nan.clone());
        let fraction = counts.tracer_fraction_map(analyzer.min_population);
        let population = counts.population_map();
        let (origin, spacing) = (g.origin.to_array(), g.cell.to_array());
        write_cell_map_vti(
            &out("mixing_map.vti"),
            origin,
            spacing,
            g.dims,
            &[("mixing_degree", &degree), ("api_fraction", &fraction), ("particles", &population)],
        )
        .map_err(run_err)?;
        let field = ScalarField { origin, spacing, dims: g.dims, values: &degree };
        let iy = g.cell_of(DVec3::new(g.centre(0).x, 0.0, g.centre(0).z)).map_or(0, |c| g.coords(c)[1]);
        // The horizontal section through the layer holding most particles.
        let layer = g.dims[0] * g.dims[1];
        let iz = (0..g.dims[2])
            .max_by_key(|&k| (0..layer).map(|c| counts.population(c + k * layer) as u64).sum::<u64>())
            .unwrap_or(0);
        let title = |what: &str| format!("{}: mixing degree, {what}, t = {t:.2} s", scenario.name);
        write_slice_svg(
            &out("mixing_slice_xz.svg"),
            &field,
            SliceAxis::Y,
            iy,
            (0.0, 1.0),
            &title(&format!("section y = {:.0} mm", (g.origin.y + (iy as f64 + 0.5) * g.cell.y) * 1e3)),
        )
        .map_err(run_err)?;
        slice_png_from_svg(&dir.join("mixing_slice_xz.svg"), &out("mixing_slice_xz.png")).map_err(run_err)?;
        let z = g.origin.z + (iz as f64 + 0.5) * g.cell.z;
        write_slice_svg(
            &out("mixing_slice_xy.svg"),
            &field,
            SliceAxis::Z,
            iz,
            (0.0, 1.0),
            &title(&format!("section z = {:.0} mm", z * 1e3)),
        )
        .map_err(run_err)?;
        slice_png_from_svg(&dir.join("mixing_slice_xy.svg"), &out("mixing_slice_xy.png")).map_err(run_err)?;
        let tracer: Vec<bool> = material.iter().map(|m| *m == API).collect();
        let volume: Vec<f64> = f.radius.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).collect();
        bed_shape = BedShape::measure(&f.position, &volume, &tracer, &plan.geometry, &analyzer.grid);
        // The bed from the bottom up, for sampling in layers (height in place of exit time).
        let mut order: Vec<usize> = (0..f.position.len()).collect();
        order.sort_by(|&a, &b| f.position[a].z.total_cmp(&f.position[b].z).then(a.cmp(&b)));
        layers =
            order.iter().map(|&i| Discharged { time: f.position[i].z, mass: mass[i], tracer: tracer[i] }).collect();
        let bed = Bed { position: &f.position, mass: &mass, tracer: &tracer };
        let a = &scenario.analysis;
        let study = cell_size_study(&bed, analyzer.grid.cell, &a.cell_study, a.min_population, 0.02);
        let rows: Vec<CellSizeRow> = study
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| CellSizeRow {
                cell_x: p.cell.x * 1e3,
                cell_y: p.cell.y * 1e3,
                cell_z: p.cell.z * 1e3,
                mean_population: p.mean_population,
                cells: p.degree.map_or(0, |d| d.cells),
                mixing_degree: p.degree.map(|d| d.mean),
                mixing_degree_normalised: p.degree.map(|d| d.normalised),
                chosen: study.chosen == Some(k),
            })
            .collect();
        write_table(&out("cell_size_study.csv"), &rows).map_err(run_err)?;
        cell_study = Some(study);
    }
    // Virtual sampling of the discharge.
    let real_mass = |p: &crate::powders::Powder| {
        let d = p.diameter / scenario.fill.coarse_graining;
        p.true_density * PI / 6.0 * d * d * d
    };
    let s = scenario.fill.coarse_graining;
    let real_masses = (
        species_mass(&plan.sizes.1, plan.api.true_density, s)
            .unwrap_or_else(|| SpeciesMass::uniform(real_mass(&plan.api))),
        species_mass(&plan.sizes.0, plan.excipient.true_density, s)
            .unwrap_or_else(|| SpeciesMass::uniform(real_mass(&plan.excipient))),
    );
    let source = scenario.analysis.sampling;
    let filled: f64 = if plan.sizes.0.sigma == 0.0 && plan.sizes.1.sigma == 0.0 {
        let p = plan.particles;
        let m = |pw: &crate::powders::Powder| pw.true_density * PI / 6.0 * pw.diameter.powi(3);
        p.0 as f64 * m(&plan.excipient) + p.1 as f64 * m(&plan.api)
    } else {
        plan.fill_masses.0 + plan.fill_masses.1
    };
    let stream = match source {
        SamplingSource::Discharge => read_discharge(&dir.join("discharge.csv"))?,
        SamplingSource::BedLayers => layers,
    };
    let sampled_fraction = (stream.iter().map(|d| d.mass).sum::<f64>() / filled.max(1e-300)).min(1.0);
    let plan_s = SamplingPlan { samples: scenario.analysis.samples, sample_mass: scenario.analysis.sample_mass };
    let sampling = virtual_sampling(&stream, &plan_s, real_masses);
    if let Some(s) = &sampling {
        let rows: Vec<SamplingRow> = s
            .samples
            .iter()
            .enumerate()
            .map(|(k, x)| SamplingRow {
                sample: k + 1,
                time: x.time,
                mass: x.mass,
                parcels: x.parcels,
                api_mass_fraction: x.tracer_fraction,
            })
            .collect();
        write_table(&out("sampling.csv"), &rows).map_err(run_err)?;
    }
    files.push("analysis.json".into());
    let result = RunAnalysis {
        frames,
        map_time,
        cell_study,
        sampling,
        sampling_source: source,
        sampled_fraction,
        bed: bed_shape,
        real_masses: (real_masses.0.mean, real_masses.1.mean),
        files,
    };
    write_json(&dir.join("analysis.json"), &result).map_err(run_err)?;
    Ok(result)
}

/// Materials and masses [kg] of a frame read back from disk, from its species and radii and the
/// true density of each species [kg/m³].
fn species_and_mass(
    f: &ParticleFrame,
    density: &dyn Fn(i32) -> f64,
    material: &mut Vec<MaterialId>,
    mass: &mut Vec<f64>,
) {
    material.clear();
    material.extend(f.species.iter().map(|&s| MaterialId(s as u16)));
    mass.clear();
    mass.extend(f.species.iter().zip(&f.radius).map(|(&s, r)| density(s) * 4.0 / 3.0 * PI * r * r * r));
}

/// Refuses a frame whose species are not the excipient (0) or the API (1), or whose radii are
/// not finite and positive, naming the file and the particle.
fn check_frame(f: &ParticleFrame, path: &Path) -> Result<(), Error> {
    for (i, (&s, &r)) in f.species.iter().zip(&f.radius).enumerate() {
        if s != EXCIPIENT.0 as i32 && s != API.0 as i32 {
            return Err(Error::run(format!(
                "{}: particle {i} has species {s}; granmix frames hold 0 (excipient) and 1 (API)",
                path.display()
            )));
        }
        if !(r > 0.0 && r.is_finite()) {
            return Err(Error::run(format!(
                "{}: particle {i} has radius {r} m; radii must be finite and positive",
                path.display()
            )));
        }
    }
    // A non-finite position would fall out of every analysis cell and change the mixing degree
    // without a word.
    if let Some(i) = f.position.iter().position(|x| !x.is_finite()) {
        return Err(Error::run(format!(
            "{}: particle {i} has position {:?} m; frames must hold finite positions (the frame is damaged, or the run \
             that wrote it went unstable)",
            path.display(),
            f.position[i]
        )));
    }
    Ok(())
}

/// Reads a run's `discharge.csv` (empty when the run did not discharge).
pub fn read_discharge(path: &Path) -> Result<Vec<Discharged>, Error> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let rows = read_table_lines::<DischargeRow>(path).map_err(run_err)?;
    let mut out = Vec::with_capacity(rows.len());
    for (line, r) in rows {
        if !(r.mass > 0.0 && r.mass.is_finite() && r.time.is_finite())
            || (r.species != API.0 && r.species != EXCIPIENT.0)
        {
            return Err(Error::run(format!(
                "{}: line {line}: expected species 0 or 1, a finite time and a positive mass, found {r:?}",
                path.display()
            )));
        }
        out.push(Discharged { time: r.time, mass: r.mass, tracer: r.species == API.0 });
    }
    Ok(out)
}

/// Mass statistics of a species whose parcel diameters follow `sizes`, for particles `1/scale` of
/// the parcel's size (1: the parcels, `s`: the real particles); `None` without a size spread,
/// where the callers keep their closed form.
fn species_mass(sizes: &SizeDistribution, density: f64, scale: f64) -> Option<SpeciesMass> {
    if sizes.sigma == 0.0 {
        return None;
    }
    let (mean, cv) = sizes.mass_stats(density);
    Some(SpeciesMass { mean: mean / (scale * scale * scale), cv })
}
