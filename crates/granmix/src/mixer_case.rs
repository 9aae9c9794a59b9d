//! The case a parameter-study point spends its time in, as a benchmark (`cargo xtask bench
//! mixer`): the paper-sized generated chamber (conical wall, top cover with capped inlets, bottom
//! cone, outlet plate) with the paddle stirrer, the paper's 2 kg fill of SpheroLac 100 and 10 %
//! ascorbic acid coarse grained by s = 60 as the studies do (about 20,900 parcels), the paddle at
//! 400 rpm.
//!
//! The world comes from the scenario machinery ([`Scenario::plan`] and [`build_world`]), so the
//! parts, materials, time step and skin are those of a study point. Only the fill differs: the
//! parcels start at rest on lattices inside the chamber (lactose, the API, lactose, bottom-up, as
//! the layered fill of the quickstart) instead of falling through the inlets, which would cost a
//! simulated second before the bed is there. [`MixerCase::build`] returns the world with the
//! paddle at rest for [`MixerCase::settle_steps`] steps, then turning at [`MixerCase::rpm`].
//!
//! ```no_run
//! use granmix::mixer_case::MixerCase;
//! use granmix::sim::Pipeline;
//! let case = MixerCase::study();
//! let (mut world, params) = case.build().unwrap();
//! let mut pipe = Pipeline::new();
//! pipe.run(&mut world, &params, case.settle_steps).unwrap(); // settled, paddle at rest
//! pipe.run(&mut world, &params, 1000).unwrap(); // stirring at 400 rpm
//! ```

use crate::run::{build_world, clear_of_tools, push_parcel, step_params};
use crate::scenario::{
    FillMode, FillSpec, PhasesSpec, Plan, Scenario, ScheduleSpec, SIZE_STREAM_API, SIZE_STREAM_EXCIPIENT,
};
use crate::sim::settle::Lattice;
use crate::sim::{StepParams, World};
use crate::{Error, Result};
use glam::DVec3;
use std::path::Path;

/// The benchmark's mixer case: the study's mixer and powders with a fill placed on lattices.
#[derive(Debug, Clone, PartialEq)]
pub struct MixerCase {
    /// Total powder mass [kg].
    pub total_mass: f64,
    /// API mass fraction [-].
    pub api_fraction: f64,
    /// Coarse-graining factor s [-].
    pub coarse_graining: f64,
    /// Paddle speed once it turns [rpm].
    pub rpm: f64,
    /// Steps the paddle rests while the bed settles [-].
    pub settle_steps: u64,
}

impl MixerCase {
    /// The study-scale point: 2 kg, 10 % API, s = 60, 400 rpm, 9,000 settling steps (0.1 s at
    /// the plan's step of 11.1 µs).
    pub fn study() -> Self {
        Self { total_mass: 2.0, api_fraction: 0.1, coarse_graining: 60.0, rpm: 400.0, settle_steps: 9_000 }
    }

    /// The scenario of the case: the default (generated) mixer, the fill as a layered fill, the
    /// paddle at rest through the settling steps, then turning for a long mixing phase.
    pub fn scenario(&self) -> Scenario {
        let mut s = Scenario {
            name: "mixer-bench".into(),
            schedule: ScheduleSpec::Constant(self.rpm),
            fill: FillSpec {
                total_mass: self.total_mass,
                api_fraction: self.api_fraction,
                coarse_graining: self.coarse_graining,
                mode: FillMode::Layered,
                ..FillSpec::default()
            },
            phases: PhasesSpec { fill: 0.0, settle: 0.0, mix: 100.0, discharge: 0.0, discharge_rpm: None },
            ..Scenario::default()
        };
        // The settling time depends on the plan's step: half a step past the last resting step.
        let dt = self.plan_of(&s).map_or(1e-5, |p| p.dt);
        s.phases.settle = (self.settle_steps as f64 + 0.5) * dt;
        s
    }

    fn plan_of(&self, s: &Scenario) -> Result<Plan> {
        s.plan(Path::new("mixer-bench.ron")).map_err(|e| Error::run(e.to_string()))
    }

    /// The plan of [`MixerCase::scenario`]: parcels, time step, material table, meshes.
    pub fn plan(&self) -> Result<Plan> {
        self.plan_of(&self.scenario())
    }

    /// The step parameters of the case (the plan's time step, the study's skin).
    pub fn step_params(&self) -> Result<StepParams> {
        let scenario = self.scenario();
        Ok(step_params(&scenario, &self.plan_of(&scenario)?))
    }

    /// The world with every parcel at rest on the lattices, and the step parameters.
    pub fn build(&self) -> Result<(World, StepParams)> {
        let scenario = self.scenario();
        let plan = self.plan_of(&scenario)?;
        let (mut world, params) = build_world(&scenario, &plan)?;
        let (n_exc, n_api) = plan.particles;
        let seed = scenario.seed;
        // Bands bottom-up: half the lactose, the API, the other half.
        let bands = [(false, n_exc / 2), (true, n_api), (false, n_exc - n_exc / 2)];
        let g = &plan.geometry;
        let mut floor = g.lower().z;
        let mut counts = (0usize, 0usize);
        for (api, count) in bands {
            let (sizes, stream) =
                if api { (&plan.sizes.1, SIZE_STREAM_API) } else { (&plan.sizes.0, SIZE_STREAM_EXCIPIENT) };
            let r_max = sizes.max() / 2.0;
            let lattice = Lattice::for_diameter(2.0 * r_max);
            let mut placed = 0;
            let mut k = 0;
            let mut top = floor;
            while placed < count {
                let z = floor + lattice.layer_z(k, r_max);
                if z > g.upper().z - r_max {
                    return Err(Error::run(format!(
                        "the mixer benchmark's fill does not fit the chamber: {} of {count} parcels placed",
                        placed
                    )));
                }
                let off = if k % 2 == 0 { 0.0 } else { 0.5 };
                let a = lattice.spacing;
                let reach = g.wall_radius(z) - r_max;
                let m = (reach / a) as i64 + 1;
                'rows: for j in -m..=m {
                    for i in -m..=m {
                        let (x, y) = ((i as f64 + off) * a, (j as f64 + off) * a);
                        let site = DVec3::new(x, y, z);
                        if x.hypot(y) > reach || !clear_of_tools(&world, site, r_max) {
                            continue;
                        }
                        let index = if api { counts.1 } else { counts.0 } as u64;
                        let radius = sizes.diameter(seed, stream, index) / 2.0;
                        push_parcel(&mut world, &mut counts, &plan, site, DVec3::ZERO, radius, api);
                        placed += 1;
                        top = z + r_max;
                        if placed == count {
                            break 'rows;
                        }
                    }
                }
                k += 1;
            }
            floor = top + lattice.floor_gap;
        }
        Ok((world, params))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_point_has_about_twenty_thousand_parcels_in_the_chamber() {
        let case = MixerCase { total_mass: 0.2, ..MixerCase::study() };
        let plan = case.plan().unwrap();
        let (world, _) = case.build().unwrap();
        assert_eq!(world.particles.len(), plan.particles.0 + plan.particles.1);
        let full = MixerCase::study().plan().unwrap();
        let n = full.particles.0 + full.particles.1;
        assert!((19_000..23_000).contains(&n), "{n} parcels");
        // The paddle rests through the settling steps and turns after them.
        let stirrer = world.tools.iter().find(|t| t.name == "stirrer").unwrap();
        let dt = plan.dt;
        assert_eq!(stirrer.motion.rpm((case.settle_steps as f64) * dt), 0.0);
        assert_eq!(stirrer.motion.rpm((case.settle_steps as f64 + 1.0) * dt), case.rpm);
    }

    #[test]
    fn no_parcel_is_placed_inside_the_paddle() {
        // The lattice reaches the axis, where a 6.9 mm parcel fits inside the paddle's 12 mm
        // shaft without touching its faces; such a parcel would be trapped in the solid.
        let case = MixerCase { total_mass: 0.3, ..MixerCase::study() };
        let (world, _) = case.build().unwrap();
        let stirrer = world.tools.iter().find(|t| t.name == "stirrer").unwrap();
        let pose = stirrer.motion.pose(world.time);
        let inside = world.particles.position.iter().filter(|x| stirrer.encloses(**x, &pose)).count();
        assert_eq!(inside, 0);
        // The shaft's own axis is inside it.
        assert!(stirrer.encloses(DVec3::new(0.0, 0.0, 0.0), &pose));
        assert!(!stirrer.encloses(DVec3::new(0.03, 0.03, 0.15), &pose));
    }
}
