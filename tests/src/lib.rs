//! Shared helpers for the end-to-end validation tests: small worlds, a reference integrator of the
//! single-contact equation, and state hashing.

use glam::DVec3;
use granmix_contact::{ContactLaw, Interaction, Material, MaterialId, PairTable, PairTableBuilder};
use granmix_sim::{ParticleInit, ParticleSet, PlaneWall, World};

/// Soft test material: `E = 26 MPa`, `ν = 0.3`, `ρ = 1536 kg/m³` (the reference cases').
pub const MATERIAL: Material = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };

/// A two-material table (0 = particles, 1 = walls) with one interaction for every pair.
pub fn table(interaction: Interaction) -> PairTable {
    PairTableBuilder::new(vec![MATERIAL, MATERIAL]).all_pairs(interaction).build().expect("valid test material")
}

/// An interaction with the given restitution and nothing else.
pub fn frictionless(restitution: f64) -> Interaction {
    Interaction { restitution, friction: 0.0, rolling_friction: 0.0, cohesion_energy_density: 0.0 }
}

/// A sphere of material 0.
pub fn sphere(position: DVec3, velocity: DVec3, radius: f64, density: f64) -> ParticleInit {
    ParticleInit { position, velocity, omega: DVec3::ZERO, radius, density, material: MaterialId(0) }
}

/// A world without gravity from the given spheres and planes.
pub fn world(spheres: &[ParticleInit], planes: Vec<PlaneWall>, table: PairTable, law: ContactLaw) -> World {
    let mut p = ParticleSet::new();
    for s in spheres {
        p.push(*s);
    }
    let mut w = World::new(p, planes, table, law);
    w.gravity = DVec3::ZERO;
    w
}

/// Restitution predicted by integrating the single-contact equation of the Hertz + dashpot law
/// with classical RK4 at a very small step:
/// `m* δ'' = -(4/3 E* sqrt(R*) δ^{3/2} + γn(δ) δ')`, `γn = -2 sqrt(5/6) β sqrt(2 E* sqrt(R* δ) m*)`,
/// from `δ = 0`, `δ' = v0` until `δ` returns to 0. Returns `(e, contact duration [s])`.
pub fn single_contact_reference(
    e_star: f64,
    damping_prefactor: f64,
    r_eff: f64,
    m_eff: f64,
    v0: f64,
    steps_per_contact: f64,
) -> (f64, f64) {
    let accel = |d: f64, dd: f64| -> f64 {
        if d <= 0.0 {
            return 0.0;
        }
        let s = (r_eff * d).sqrt();
        let kn = 4.0 / 3.0 * e_star * s;
        let gamma = damping_prefactor * (2.0 * e_star * s * m_eff).sqrt();
        -(kn * d + gamma * dd) / m_eff
    };
    let tc = granmix_contact::timestep::hertz_contact_time(m_eff, r_eff, e_star, v0);
    let h = tc / steps_per_contact;
    let (mut d, mut dd, mut t) = (0.0f64, v0, 0.0f64);
    loop {
        let (k1d, k1v) = (dd, accel(d, dd));
        let (k2d, k2v) = (dd + 0.5 * h * k1v, accel(d + 0.5 * h * k1d, dd + 0.5 * h * k1v));
        let (k3d, k3v) = (dd + 0.5 * h * k2v, accel(d + 0.5 * h * k2d, dd + 0.5 * h * k2v));
        let (k4d, k4v) = (dd + h * k3v, accel(d + h * k3d, dd + h * k3v));
        let nd = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        let ndd = dd + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nd <= 0.0 && t > 0.0 {
            // Linear interpolation of the crossing inside the last step.
            let frac = d / (d - nd);
            let v_out = dd + frac * (ndd - dd);
            return (-v_out / v0, t + frac * h);
        }
        d = nd;
        dd = ndd;
        t += h;
        assert!(t < 100.0 * tc, "contact never ended");
    }
}

/// FNV-1a hash over the raw bits of every particle's id, position, velocity and angular velocity.
pub fn state_hash(world: &World) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let p = &world.particles;
    for i in 0..p.len() {
        eat(p.id[i].0 as u64);
        for v in [p.position[i], p.velocity[i], p.omega[i]] {
            eat(v.x.to_bits());
            eat(v.y.to_bits());
            eat(v.z.to_bits());
        }
    }
    h
}

/// The smallest scenario that fills, settles and mixes (0.08 kg at s = 60, 0.12 s in all).
pub const TINY_SCENARIO: &str = r#"(
    name: "tiny",
    fill: (total_mass: 0.08, api_fraction: 0.1, coarse_graining: 60.0),
    phases: (fill: 0.05, settle: 0.04, mix: 0.03, discharge: 0.0),
    output: (every: 0.01, checkpoint_every: 0.03),
)"#;

/// A path under the system's temporary folder, `granmix-PREFIX-PID-NAME`, with anything an
/// earlier test left there removed (the folder itself is not created).
pub fn fresh_temp_path(prefix: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("granmix-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A finished run's summary with mixing degree `m` [-] and nothing else, for tests of study
/// findings on canned results.
pub fn canned_summary(m: f64) -> granmix::summary::RunSummary {
    granmix::summary::RunSummary {
        scenario: "canned".into(),
        granmix_version: "test".into(),
        seed: 1,
        parcels: 0,
        filled_mass: 0.0,
        mix_start: 0.0,
        mix_end: 0.0,
        final_time: None,
        mixing_degree: Some(m),
        mixing_degree_normalised: None,
        lacey: None,
        rsd_cells: None,
        porosity: None,
        t90: None,
        mixing_curve: Vec::new(),
        torque_mean: None,
        power_mean: None,
        energy_per_kg: None,
        sampling: None,
        bed: None,
        wall_time_s: 0.0,
        particle_steps_per_s: 0.0,
        warnings: Vec::new(),
    }
}

/// Runs `runner` until it has written `frames` frames, then stops it (a checkpoint is written on
/// the way out, as on Ctrl-C); returns the outcome.
pub fn run_until_frame(runner: &mut granmix::run::Runner, frames: usize) -> granmix::run::Outcome {
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut seen = 0;
    runner
        .run(&stop, |_| {
            seen += 1;
            if seen == frames {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .unwrap()
}
