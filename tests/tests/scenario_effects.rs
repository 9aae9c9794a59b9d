//! The candidate unmodelled effects of a scenario (`materials.{excipient,api}.size_spread`,
//! `materials.air_drag`, `materials.rolling_friction_factor`, `materials.wall_cohesion_factor`):
//! their neutral values resolve to today's plan, a size spread fills by mass with the sampled
//! sizes and sets the time step by the smallest parcel, the factors scale the pair table, and a
//! run with spread and drag resumes bit for bit.

use granmix::contact::PairTable;
use granmix::run::{Outcome, Runner, API, EXCIPIENT, WALL};
use granmix::scenario::{Plan, Scenario};
use granmix_contact::timestep::rayleigh_time;
use granmix_tests::state_hash;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

const SPREAD: &str = r#"(
    name: "spread",
    materials: (excipient: (size_spread: 0.2), api: (size_spread: 0.4)),
    fill: (total_mass: 0.08, api_fraction: 0.1, coarse_graining: 40.0),
    phases: (fill: 0.06, settle: 0.06, mix: 0.02, discharge: 0.0),
    output: (every: 0.01, checkpoint_every: 0.05),
)"#;

fn plan(text: &str) -> (Scenario, Plan) {
    let s = Scenario::parse(text, Path::new("effects.ron")).unwrap();
    let p = s.plan(Path::new("effects.ron")).unwrap();
    (s, p)
}

fn dir(name: &str) -> PathBuf {
    granmix_tests::fresh_temp_path("effects", name)
}

fn table_bits(t: &PairTable) -> Vec<u64> {
    let mut out = Vec::new();
    for a in [EXCIPIENT, API, WALL] {
        for b in [EXCIPIENT, API, WALL] {
            let p = t.get(a, b);
            let i = p.interaction;
            for v in [
                p.effective_youngs_modulus,
                p.damping_prefactor,
                i.restitution,
                i.friction,
                i.rolling_friction,
                i.cohesion_energy_density,
            ] {
                out.push(v.to_bits());
            }
        }
    }
    out
}

#[test]
fn neutral_values_resolve_to_the_plan_without_them() {
    let base = "(fill: (total_mass: 0.5, coarse_graining: 20.0), phases: (mix: 1.0, discharge: 0.0))";
    let neutral = "(fill: (total_mass: 0.5, coarse_graining: 20.0), phases: (mix: 1.0, discharge: 0.0),
        materials: (excipient: (size_spread: 0.0), api: (size_spread: 0.0), air_drag: 0.0,
                    rolling_friction_factor: 1.0, wall_cohesion_factor: 1.0))";
    let (_, a) = plan(base);
    let (_, b) = plan(neutral);
    assert_eq!(a.particles, b.particles);
    assert_eq!(a.dt.to_bits(), b.dt.to_bits());
    assert_eq!(a.rayleigh_time.to_bits(), b.rayleigh_time.to_bits());
    assert_eq!(table_bits(&a.table), table_bits(&b.table));
    assert!(a.air_drag.is_none() && b.air_drag.is_none());
    assert_eq!(a.max_parcel_diameter(), a.excipient.diameter);
}

#[test]
fn factors_scale_the_pair_table() {
    let (_, p) = plan(
        "(materials: (cohesion_factor: 2.0, rolling_friction_factor: 1.5, wall_cohesion_factor: 3.0),
          phases: (mix: 1.0, discharge: 0.0))",
    );
    let t = &p.table;
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
    let mu_r = |a, b| t.get(a, b).interaction.rolling_friction;
    let k_c = |a, b| t.get(a, b).interaction.cohesion_energy_density;
    // SpheroLac 100: μ_r 0.2 / 0.15 (wall), k_c 4000 J/m³; ascorbic acid: 0.14 / 0.12, 2e5 J/m³.
    assert!(close(mu_r(EXCIPIENT, EXCIPIENT), 0.2 * 1.5));
    assert!(close(mu_r(API, API), 0.14 * 1.5));
    assert!(close(mu_r(EXCIPIENT, API), 0.5 * (0.2 + 0.14) * 1.5));
    assert!(close(mu_r(EXCIPIENT, WALL), 0.15 * 1.5));
    assert!(close(mu_r(API, WALL), 0.12 * 1.5));
    assert!(close(k_c(EXCIPIENT, WALL), 4000.0 * 2.0 * 3.0));
    assert!(close(k_c(API, WALL), 200_000.0 * 2.0 * 3.0));
    // The particle–particle cohesion only feels `cohesion_factor`.
    assert!(close(k_c(EXCIPIENT, EXCIPIENT), 4000.0 * 2.0));
    assert!(close(k_c(API, API), 200_000.0 * 2.0));
    assert!(close(k_c(EXCIPIENT, API), (4000.0f64 * 200_000.0).sqrt() * 2.0));
    // An override of the mixed pair is scaled too.
    let (_, p) = plan(
        "(materials: (rolling_friction_factor: 0.5, excipient_api: Some((restitution: 0.3, friction: 0.5,
          rolling_friction: 0.3, cohesion_energy_density: 100.0))), phases: (mix: 1.0, discharge: 0.0))",
    );
    assert!(close(p.table.get(EXCIPIENT, API).interaction.rolling_friction, 0.15));
}

#[test]
fn air_drag_keeps_the_real_particles_relaxation_time() {
    let (s, p) = plan("(materials: (air_drag: 2.0), phases: (mix: 1.0, discharge: 0.0))");
    let drag = p.air_drag.expect("air drag on");
    let scale = s.fill.coarse_graining;
    assert!((drag.viscosity / (2.0 * granmix_sim::AIR_VISCOSITY * scale * scale) - 1.0).abs() < 1e-12);
    assert!((drag.cell_size / (3.0 * p.max_parcel_diameter()) - 1.0).abs() < 1e-12);
    // τ of the parcel = τ of the real API particle (42 µm) over λ.
    let d_real: f64 = 42e-6;
    let tau_real = p.api.true_density * d_real * d_real / (18.0 * granmix_sim::AIR_VISCOSITY);
    assert!((drag.relaxation_time(p.api.diameter, p.api.true_density) * 2.0 / tau_real - 1.0).abs() < 1e-9);
}

#[test]
fn a_size_spread_fills_by_mass_and_steps_by_the_smallest_parcel() {
    let (s, p) = plan(SPREAD);
    // The time step follows the smallest possible API parcel (the lower truncation bound).
    let smallest = p.sizes.1.min();
    assert!(smallest < 0.5 * p.api.diameter);
    let tr = rayleigh_time(smallest / 2.0, &p.api.material());
    assert_eq!(p.rayleigh_time.to_bits(), tr.to_bits());
    assert!(p.max_parcel_diameter() > 1.4 * p.excipient.diameter);
    // Filling delivers each species' mass (to half the largest parcel) with the sampled sizes.
    let d = dir("fill");
    let mut r = Runner::start_scenario(s.clone(), Path::new("effects.ron"), &d).unwrap();
    assert_eq!(r.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    let (inserted, planned) = r.fill_status();
    assert_eq!(inserted, planned);
    let w = &r.world.particles;
    let mass_of = |m| w.mass.iter().zip(&w.material).filter(|(_, k)| **k == m).map(|(x, _)| *x).sum::<f64>();
    let (exc, api) = (mass_of(EXCIPIENT), mass_of(API));
    let requested = (s.fill.total_mass * (1.0 - s.fill.api_fraction), s.fill.total_mass * s.fill.api_fraction);
    let largest = |rho: f64, d: f64| rho * std::f64::consts::PI / 6.0 * d * d * d;
    assert!((exc - requested.0).abs() <= 0.5 * largest(p.excipient.true_density, p.sizes.0.max()), "{exc}");
    assert!((api - requested.1).abs() <= 0.5 * largest(p.api.true_density, p.sizes.1.max()), "{api}");
    assert!((exc / p.fill_masses.0 - 1.0).abs() < 1e-12 && (api / p.fill_masses.1 - 1.0).abs() < 1e-12);
    let fraction = api / (exc + api);
    eprintln!(
        "size spread fill: excipient {:.5} kg of {:.5} ({} parcels), API {:.6} kg of {:.6} ({} parcels), \
         API fraction {fraction:.5}",
        exc, requested.0, p.particles.0, api, requested.1, p.particles.1
    );
    assert!((fraction / s.fill.api_fraction - 1.0).abs() < 0.01, "{fraction}");
    // The parcels' sizes spread as asked: ln d of the API parcels, truncated normal of 0.88 σ.
    let ln: Vec<f64> =
        w.radius.iter().zip(&w.material).filter(|(_, k)| **k == API).map(|(r, _)| (2.0 * r).ln()).collect();
    let mean = ln.iter().sum::<f64>() / ln.len() as f64;
    let sd = (ln.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (ln.len() - 1) as f64).sqrt();
    assert!((sd / (0.8796 * 0.4) - 1.0).abs() < 0.1, "{sd} from {} parcels", ln.len());
    assert!(ln.iter().all(|&x| x >= p.sizes.1.min().ln() - 1e-12 && x <= p.sizes.1.max().ln() + 1e-12));
}

#[test]
fn a_run_with_size_spread_and_air_drag_resumes_bit_for_bit() {
    let text = SPREAD.replace("api: (size_spread: 0.4)", "api: (size_spread: 0.4), air_drag: 1.0");
    let s = Scenario::parse(&text, Path::new("effects.ron")).unwrap();
    let d1 = dir("drag-straight");
    let mut a = Runner::start_scenario(s.clone(), Path::new("effects.ron"), &d1).unwrap();
    a.run(&AtomicBool::new(false), |_| {}).unwrap();
    let reference = (state_hash(&a.world), a.world.time.to_bits());
    let d2 = dir("drag-stopped");
    let mut b = Runner::start_scenario(s, Path::new("effects.ron"), &d2).unwrap();
    assert_eq!(granmix_tests::run_until_frame(&mut b, 3), Outcome::Stopped);
    drop(b);
    let mut c = Runner::resume(&d2).unwrap();
    assert_eq!(c.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    assert_eq!((state_hash(&c.world), c.world.time.to_bits()), reference);
}

#[test]
fn a_study_sweeps_each_effect() {
    use granmix::study::{Study, AXIS_FIELDS};
    let text = r#"(name: "effects", base: Inline((name: "b", fill: (total_mass: 0.2, api_fraction: 0.1,
        coarse_graining: 20.0), phases: (fill: 0.1, settle: 0.05, mix: 0.1, discharge: 0.0))), blocks: [
        (name: "spread", axes: [(field: "materials.excipient.size_spread", values: [0.0, 0.3]),
                                (field: "materials.api.size_spread", values: [0.5])]),
        (name: "air", axes: [(field: "materials.air_drag", values: [0.0, 1.0, 3.0])]),
        (name: "shape", axes: [(field: "materials.rolling_friction_factor", values: [0.5, 2.0])]),
        (name: "wall", axes: [(field: "materials.wall_cohesion_factor", values: [0.0, 4.0])]),
    ])"#;
    let s = Study::parse(text, Path::new("studies/effects.ron")).map_err(|e| e.to_string()).unwrap();
    assert_eq!(s.points.len(), 2 + 3 + 2 + 2);
    let m = |k: usize| &s.points[k].scenario.materials;
    assert_eq!((m(1).excipient.size_spread, m(1).api.size_spread), (0.3, 0.5));
    assert!(s.points.iter().any(|p| p.scenario.materials.air_drag == 3.0));
    assert!(s.points.iter().any(|p| p.scenario.materials.rolling_friction_factor == 2.0));
    assert!(s.points.iter().any(|p| p.scenario.materials.wall_cohesion_factor == 4.0));
    for f in [
        "materials.excipient.size_spread",
        "materials.api.size_spread",
        "materials.air_drag",
        "materials.rolling_friction_factor",
        "materials.wall_cohesion_factor",
    ] {
        assert!(AXIS_FIELDS.iter().any(|a| a.0 == f), "{f}");
    }
}
