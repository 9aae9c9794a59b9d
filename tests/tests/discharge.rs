//! Particles leaving through the sink (`World::sink_below`): mass and id bookkeeping, contact
//! histories of the particles that stay, thread-count independence, and the discharge phase of
//! the run driver (`discharge.csv`, resumed bit for bit).

use glam::DVec3;
use granmix::io::tables::{header, DischargeRow};
use granmix::run::{Outcome, RunPhase, Runner};
use granmix::scenario::Scenario;
use granmix_contact::{ContactHistory, ContactLaw, Interaction, MaterialId, PairTable, PairTableBuilder};
use granmix_sim::{
    CarriedContact, MeshSlot, ParticleId, ParticleInit, ParticleSet, Pipeline, PlaneWall, RemovedParticle, StepParams,
    World, MESH_SLOTS,
};
use granmix_tests::{sphere, state_hash, MATERIAL};
use granmix_tool::{mixer, Motion, Tool};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Height of the sink under the funnel [m]: 5 mm below its outlet.
const FUNNEL_SINK: f64 = -mixer::CONE_DEPTH - 0.005;

/// Three materials with one interaction: 0 and 2 are particle species, 1 is the wall.
fn three_materials() -> PairTable {
    let it = Interaction { restitution: 0.3, friction: 0.3, rolling_friction: 0.05, cohesion_energy_density: 0.0 };
    PairTableBuilder::new(vec![MATERIAL; 3]).all_pairs(it).build().unwrap()
}

/// `layers` square layers of polydisperse spheres (radii 1.6, 2.0, 2.4 mm; species 0 and 2)
/// inside a 45 mm circle above the mixer's discharge cone (a fixed tool, outlet radius 20 mm),
/// with small pseudo-random velocities. The domain ends at the sink height, so a particle below
/// the sink is outside the domain until it is taken out.
fn funnel(layers: usize) -> (World, StepParams) {
    let a = 5.2e-3;
    let m = (0.045 / a) as i32;
    let mut p = ParticleSet::new();
    let mut k = 0u64;
    for layer in 0..layers {
        for j in -m..=m {
            for i in -m..=m {
                let x = DVec3::new(i as f64 * a, j as f64 * a, 0.004 + layer as f64 * a);
                if x.truncate().length() > 0.045 {
                    continue;
                }
                k += 1;
                let h = k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let u = |s: u32| ((h >> s) & 0xffff) as f64 / 65535.0 - 0.5;
                p.push(ParticleInit {
                    position: x,
                    velocity: DVec3::new(0.2 * u(0), 0.2 * u(16), -0.1 * u(32).abs()),
                    omega: DVec3::ZERO,
                    radius: [1.6e-3, 2.0e-3, 2.4e-3][(k % 3) as usize],
                    density: MATERIAL.density,
                    material: MaterialId(if k % 5 == 4 { 2 } else { 0 }),
                });
            }
        }
    }
    let table = three_materials();
    let params = StepParams::from_rayleigh(&p, &table, 0.2);
    let mut w = World::new(p, vec![], table, ContactLaw::paper());
    w.add_tool(Tool::new("cone", mixer::bottom_cone(), Motion::Fixed, MaterialId(1), 2.4e-3 + params.skin));
    w.sink_below = Some(FUNNEL_SINK);
    w.domain = Some((DVec3::new(-0.1, -0.1, FUNNEL_SINK), DVec3::new(0.1, 0.1, 0.1)));
    (w, params)
}

/// `(mass, radius, material)` by id.
fn properties(p: &ParticleSet) -> BTreeMap<ParticleId, (f64, f64, MaterialId)> {
    (0..p.len()).map(|i| (p.id[i], (p.mass[i], p.radius[i], p.material[i]))).collect()
}

#[test]
fn removed_and_remaining_particles_account_for_every_particle_once() {
    let (mut w, params) = funnel(2);
    let initial = properties(&w.particles);
    let n0 = initial.len();
    assert!(n0 > 400, "{n0} particles");
    let mass0: f64 = w.particles.mass.iter().sum();
    let mut pipe = Pipeline::new();
    // Every time the world reaches, in order.
    let mut times = vec![w.time];
    // 0.2 s: about 80 % of the bed has drained (all of it by 0.27 s).
    let steps = (0.2 / params.dt) as u64;
    let mut checked_rebuilds = 0;
    for _ in 0..steps {
        let builds = pipe.timers.rebuilds;
        let before = w.removed.len();
        pipe.step(&mut w, &params).unwrap();
        times.push(w.time);
        if pipe.timers.rebuilds > builds {
            // The list was built on this step's final positions: nothing may be left below.
            checked_rebuilds += 1;
            if let Some(i) = w.particles.position.iter().position(|x| x.z < FUNNEL_SINK) {
                panic!(
                    "particle {:?} at {:?} is below the sink after a rebuild",
                    w.particles.id[i], w.particles.position[i]
                );
            }
        } else {
            assert_eq!(w.removed.len(), before, "particles left without a neighbour rebuild");
        }
        assert_eq!(w.particles.len() + w.removed.len(), n0);
    }
    let removed = w.removed.clone();
    eprintln!("{} of {n0} particles left in {steps} steps ({checked_rebuilds} rebuilds)", removed.len());
    assert!(removed.len() > n0 / 2, "most particles drain through the outlet: {} of {n0}", removed.len());
    assert!(!w.particles.is_empty(), "some are still on their way");

    // Ids: the removed and the remaining ones are the initial ones, each once.
    let mut ids: Vec<ParticleId> = w.particles.id.iter().copied().chain(removed.iter().map(|r| r.id)).collect();
    ids.sort_unstable();
    assert_eq!(ids, initial.keys().copied().collect::<Vec<_>>(), "every id exactly once");

    // Each record carries the particle's own mass, radius and material; the remaining particles
    // still carry theirs after all the compactions.
    for r in &removed {
        assert_eq!(initial[&r.id], (r.mass, r.radius, r.material), "record of {:?}", r.id);
    }
    let p = &w.particles;
    for i in 0..p.len() {
        let (m, rad, mat) = initial[&p.id[i]];
        assert_eq!((p.mass[i], p.radius[i], p.material[i]), (m, rad, mat), "particle {:?}", p.id[i]);
        assert_eq!(p.inv_mass[i], 1.0 / m);
        assert_eq!(p.inv_inertia[i], 1.0 / (0.4 * m * rad * rad));
    }
    assert!(removed.iter().any(|r| r.material == MaterialId(2)) && removed.iter().any(|r| r.material == MaterialId(0)));

    // Mass.
    let left: f64 = removed.iter().map(|r| r.mass).sum();
    let remaining: f64 = p.mass.iter().sum();
    assert!(
        (left - (mass0 - remaining)).abs() <= 1e-12 * mass0,
        "removed {left} kg, initial {mass0}, left {remaining}"
    );

    // Times: reached by the world, non-decreasing, and after the first particle could get there.
    for r in &removed {
        assert!(times.binary_search_by(|t| t.total_cmp(&r.time)).is_ok(), "{:?} at t = {} never reached", r.id, r.time);
    }
    assert!(removed.windows(2).all(|p| p[0].time <= p[1].time), "removal times go back");
    assert!(removed[0].time > 0.05, "nothing can leave before falling through the cone: {}", removed[0].time);

    // The contact state is laid out for the remaining particles.
    let n = w.particles.len();
    assert_eq!(w.contacts.list.offsets().len(), n + 1);
    assert_eq!(w.contacts.mesh_slots.len(), n * MESH_SLOTS);
    // A last explicit rebuild takes out whatever is below the sink now.
    pipe.rebuild_with_order(&mut w, &params, None).unwrap();
    assert!(w.particles.position.iter().all(|x| x.z >= FUNNEL_SINK));
    assert_eq!(w.particles.len() + w.removed.len(), n0);
    assert_eq!(w.removed[..removed.len()], removed[..], "earlier records are never rewritten");
}

/// Within one rebuild the record lists the leavers lowest first, ties by id; a particle on the
/// sink height stays; a world that empties completely runs on.
#[test]
fn leavers_of_one_rebuild_are_recorded_lowest_first_then_by_id() {
    let table = three_materials();
    let at = |z: f64, r: f64, mat: u16| ParticleInit {
        material: MaterialId(mat),
        ..sphere(DVec3::new(0.0, 0.0, z), DVec3::ZERO, r, MATERIAL.density)
    };
    // Far apart horizontally so that nothing touches.
    let mut specs = vec![at(-0.02, 1e-3, 0), at(-0.03, 1.5e-3, 2), at(-0.03, 1.2e-3, 0), at(-0.01, 1e-3, 2)];
    specs.push(at(-0.005, 1e-3, 0)); // exactly on the sink height: stays
    specs.push(at(0.01, 1e-3, 0));
    let mut p = ParticleSet::new();
    for (k, s) in specs.iter().enumerate() {
        p.push(ParticleInit { position: s.position + DVec3::new(0.01 * k as f64, 0.0, 0.0), ..*s });
    }
    let props = properties(&p);
    let mut w = World::new(p, vec![], table, ContactLaw::paper());
    w.gravity = DVec3::ZERO;
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let mut pipe = Pipeline::new();
    // Slots in reverse id order first, so that slot order cannot stand in for the id order.
    let reversed: Vec<u32> = (0..w.particles.len() as u32).rev().collect();
    pipe.rebuild_with_order(&mut w, &params, Some(&reversed)).unwrap();
    assert_eq!(w.particles.id[0], ParticleId(5));
    w.sink_below = Some(-0.005);
    pipe.step(&mut w, &params).unwrap();
    let got: Vec<u32> = w.removed.iter().map(|r| r.id.0).collect();
    assert_eq!(got, vec![1, 2, 0, 3], "lowest first, equal heights by id");
    for r in &w.removed {
        assert_eq!(r.time, 0.0, "taken out by the first build, at t = 0");
        assert_eq!(props[&r.id], (r.mass, r.radius, r.material));
    }
    let mut left = w.particles.id.clone();
    left.sort_unstable();
    assert_eq!(left, vec![ParticleId(4), ParticleId(5)]);

    // Everything leaves: the run goes on with no particles.
    w.sink_below = Some(1.0);
    pipe.rebuild_with_order(&mut w, &params, None).unwrap();
    assert!(w.particles.is_empty());
    assert_eq!(w.removed.len(), 6);
    assert_eq!(w.removed[4..].iter().map(|r| r.id.0).collect::<Vec<_>>(), vec![4, 5]);
    pipe.run(&mut w, &params, 10).unwrap();
    assert_eq!(w.step, 11);
}

/// A record's time is that of the first state without the particle: the state in which its
/// centre was found below the sink. A sphere falls at 1 m/s with a skin so small that the list
/// is rebuilt on every step.
#[test]
fn a_removal_is_stamped_with_the_time_of_the_state_that_no_longer_holds_the_particle() {
    let table = three_materials();
    let mut p = ParticleSet::new();
    p.push(sphere(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), 1e-3, MATERIAL.density));
    let mut w = World::new(p, vec![], table, ContactLaw::paper());
    w.gravity = DVec3::ZERO;
    let sink = -1.0e-3;
    w.sink_below = Some(sink);
    let params = StepParams { skin: 1e-9, ..StepParams::from_rayleigh(&w.particles, &w.materials, 0.2) };
    let mut pipe = Pipeline::new();
    let mut last_present = (w.time, w.particles.position[0].z);
    while !w.particles.is_empty() {
        pipe.step(&mut w, &params).unwrap();
        if let Some(z) = w.particles.position.first() {
            last_present = (w.time, z.z);
        }
        assert!(w.step < 1000, "the sphere never left");
    }
    let r = w.removed[0];
    // Crossing time of the centre (free flight at 1 m/s from z = 0).
    let crossing = -sink / 1.0;
    eprintln!(
        "last state holding it: t = {:e} (z = {:e}); removed at t = {:e}; now t = {:e}",
        last_present.0, last_present.1, r.time, w.time
    );
    assert!(last_present.1 >= sink);
    assert!(
        r.time > last_present.0,
        "stamped t = {:e}, but the state at t = {:e} still holds the particle (centre crosses the sink at t = {crossing:e})",
        r.time,
        last_present.0
    );
    assert_eq!(r.time, w.time, "removed in the state the world reached at the end of that step");
}

/// Everything the contact state keeps about one particle, by id: plane and tool histories, and
/// the particle's own state (forces included: the next step's first half kick uses them).
type PerParticle = (Vec<ContactHistory>, Vec<MeshSlot>, [DVec3; 5]);

fn snapshot(w: &World) -> (Vec<CarriedContact>, BTreeMap<ParticleId, PerParticle>) {
    let p = &w.particles;
    let c = &w.contacts;
    let np = w.planes.len();
    let per = (0..p.len())
        .map(|i| {
            let walls = (0..np).map(|k| c.plane_history(i, k)).collect();
            let slots = c.mesh_slots[i * MESH_SLOTS..(i + 1) * MESH_SLOTS].to_vec();
            (p.id[i], (walls, slots, [p.position[i], p.velocity[i], p.omega[i], p.force[i], p.torque[i]]))
        })
        .collect();
    (c.active_contacts(p), per)
}

/// Two spheres rest in contact on a plate (a tool), one of them against a vertical plane wall,
/// under a tilted gravity: pair, wall and tool histories all loaded. `fallers` spheres fall past
/// the plate. Ids 0 and 1 rest, ids 2.. fall.
fn resting_pair(fallers: usize) -> (World, StepParams) {
    let r = 2e-3;
    let z = -mixer::CONE_DEPTH + r - 1e-6;
    let mut s = vec![
        sphere(DVec3::new(-0.01 + r, 0.0, z), DVec3::ZERO, r, MATERIAL.density),
        sphere(DVec3::new(-0.01 + 3.0 * r - 2e-6, 0.0, z), DVec3::ZERO, r, MATERIAL.density),
    ];
    for k in 0..fallers {
        s.push(sphere(DVec3::new(0.03, 0.008 * k as f64, -0.045 + 0.025 * k as f64), DVec3::ZERO, r, MATERIAL.density));
    }
    let mut p = ParticleSet::new();
    for x in &s {
        p.push(*x);
    }
    let table = granmix_sim::settle::reference_materials(true);
    let wall = PlaneWall::new(DVec3::new(-0.01, 0.0, 0.0), DVec3::X, MaterialId(1));
    let params = StepParams::from_rayleigh(&p, &table, 0.2);
    let mut w = World::new(p, vec![wall], table, ContactLaw::paper());
    w.gravity = DVec3::new(-2.0, 0.5, -9.81);
    w.add_tool(Tool::new("plate", mixer::outlet_plate(), Motion::Fixed, MaterialId(1), r + params.skin));
    (w, params)
}

/// Steps (with no sink) until the centre of particle `id` is below `z`.
fn fall_below(w: &mut World, pipe: &mut Pipeline, params: &StepParams, id: u32, z: f64) {
    w.sink_below = None;
    loop {
        let i = w.particles.id.iter().position(|x| x.0 == id).unwrap();
        if w.particles.position[i].z < z {
            return;
        }
        pipe.step(w, params).unwrap();
        assert!(w.time < 1.0, "particle {id} never fell");
    }
}

#[test]
fn contact_histories_of_the_remaining_particles_survive_a_removal() {
    let sink = -0.06;
    let settle = 4000;
    let (mut w, params) = resting_pair(2);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, settle).unwrap();
    let (pairs, per) = snapshot(&w);
    assert_eq!(pairs.len(), 1, "the resting spheres touch: {pairs:?}");
    assert!(pairs[0].history.shear.length() > 0.0 && pairs[0].history.rolling_torque.length() > 0.0, "{pairs:?}");
    let a = &per[&ParticleId(0)];
    assert!(a.0[0].shear.length() > 0.0, "sphere 0 leans on the plane wall: {:?}", a.0);
    assert!(a.1.iter().any(|m| m.key != MeshSlot::EMPTY && m.history.shear.length() > 0.0), "and sits on the plate");

    // First faller: the rebuild in cell order; the second: a rebuild in a reversed order.
    let mut removed_at = Vec::new();
    for (faller, reverse) in [(2u32, false), (3u32, true)] {
        fall_below(&mut w, &mut pipe, &params, faller, sink);
        w.sink_below = Some(sink);
        let n = w.particles.len();
        assert!(w.particles.position.iter().filter(|x| x.z < sink).count() == 1, "only the faller is below");
        let (pairs, mut per) = snapshot(&w);
        let order: Vec<u32> = (0..n as u32).rev().collect();
        pipe.rebuild_with_order(&mut w, &params, reverse.then_some(&order[..])).unwrap();
        assert_eq!(w.particles.len(), n - 1);
        assert_eq!(w.removed.last().unwrap().id, ParticleId(faller));
        let (pairs_after, per_after) = snapshot(&w);
        per.remove(&ParticleId(faller));
        assert_eq!(pairs_after, pairs, "pair histories after removing {faller}");
        assert_eq!(per_after, per, "wall and tool histories and particle state after removing {faller}");
        removed_at.push(w.step);
    }
    assert_eq!(w.particles.len(), 2);

    // And the two spheres go on as if the fallers had never been there (up to rounding: the
    // pair may be seen from the other side after a reorder).
    let total = w.step + 3000;
    pipe.run(&mut w, &params, 3000).unwrap();
    let (mut c, _) = resting_pair(0);
    Pipeline::new().run(&mut c, &params, total).unwrap();
    for id in [0, 1] {
        let i = w.particles.id.iter().position(|x| x.0 == id).unwrap();
        let k = c.particles.id.iter().position(|x| x.0 == id).unwrap();
        let (p, q) = (&w.particles, &c.particles);
        assert!(
            (p.position[i] - q.position[k]).length() < 1e-11,
            "position of {id}: {:?} vs {:?}",
            p.position[i],
            q.position[k]
        );
        assert!(
            (p.velocity[i] - q.velocity[k]).length() < 1e-9,
            "velocity of {id}: {:?} vs {:?}",
            p.velocity[i],
            q.velocity[k]
        );
        assert!((p.omega[i] - q.omega[k]).length() < 1e-6, "spin of {id}: {:?} vs {:?}", p.omega[i], q.omega[k]);
    }
    let (hw, hc) = (w.contacts.active_contacts(&w.particles), c.contacts.active_contacts(&c.particles));
    assert_eq!(hw.len(), 1);
    assert_eq!(hc.len(), 1);
    let d = (hw[0].history.shear - hc[0].history.shear).length();
    assert!(d <= 1e-9 * hc[0].history.shear.length(), "pair spring {:?} vs {:?}", hw[0], hc[0]);
    eprintln!("removals at steps {removed_at:?}; pair spring {:?}", hw[0].history);
}

fn funnel_run(threads: usize) -> (u64, Vec<RemovedParticle>, usize, Vec<u64>) {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
        let (mut w, params) = funnel(3);
        let mut pipe = Pipeline::new();
        let mut chunks = 0;
        // Uneven call lengths (the fused half kicks) and a state hash along the way.
        let mut hashes = Vec::new();
        for k in 0..60u64 {
            pipe.run(&mut w, &params, 200 + 37 * (k % 5)).unwrap();
            chunks = chunks.max(w.contacts.list.chunks().len());
            hashes.push(state_hash(&w));
        }
        assert!(w.time > 0.15, "t = {}", w.time);
        (state_hash(&w), w.removed.clone(), chunks, hashes)
    })
}

#[test]
fn discharge_through_the_sink_is_identical_on_one_two_and_three_threads() {
    let (h1, r1, chunks, s1) = funnel_run(1);
    eprintln!("{} removed, {chunks} force chunks", r1.len());
    assert!(chunks >= 8, "the case must exercise parallel chunks: {chunks}");
    assert!(r1.len() > 100, "{} removed", r1.len());
    for threads in [2, 3] {
        let (h, r, _, s) = funnel_run(threads);
        assert_eq!(r.len(), r1.len(), "{threads} threads: removed count");
        for (a, b) in r.iter().zip(&r1) {
            assert_eq!((a.id, a.time.to_bits(), a.mass.to_bits()), (b.id, b.time.to_bits(), b.mass.to_bits()));
        }
        assert_eq!(r, r1, "{threads} threads: removal records");
        assert_eq!(s, s1, "{threads} threads: state along the way");
        assert_eq!(h, h1, "{threads} threads: final state");
    }
}

// ------------------------------------------------------------------------------------------------
// The run driver.

const DRAIN: &str = r#"(
    name: "drain",
    fill: (total_mass: 0.04, api_fraction: 0.1, coarse_graining: 50.0),
    phases: (fill: 0.1, settle: 0.05, mix: 0.05, discharge: 0.15, discharge_rpm: Some(400.0)),
    output: (every: 0.01, checkpoint_every: 0.125),
)"#;

fn run_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granmix-discharge-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn start(d: &Path) -> Runner {
    let s = Scenario::parse(DRAIN, Path::new("drain.ron")).unwrap();
    Runner::start_scenario(s, Path::new("drain.ron"), d).unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

fn read(d: &Path, f: &str) -> String {
    std::fs::read_to_string(d.join(f)).unwrap_or_else(|e| panic!("{}: {e}", d.join(f).display()))
}

/// What must match bit for bit between an uninterrupted and a resumed run: state hash, time,
/// removal record, `discharge.csv`, `timeseries.csv`.
type Fingerprint = (u64, u64, Vec<RemovedParticle>, String, String);

fn fingerprint(r: &Runner, d: &Path) -> Fingerprint {
    (
        state_hash(&r.world),
        r.world.time.to_bits(),
        r.world.removed.clone(),
        read(d, "discharge.csv"),
        read(d, "timeseries.csv"),
    )
}

/// The uninterrupted run, shared by the tests below (run once).
pub(crate) struct Reference {
    pub(crate) dir: PathBuf,
    /// Copy of the run directory taken at the first frame after the checkpoint of 0.25 s.
    copy: PathBuf,
    inserted: usize,
    remaining: Vec<ParticleId>,
    fingerprint: Fingerprint,
}

pub(crate) fn reference() -> &'static Reference {
    static REFERENCE: std::sync::OnceLock<Reference> = std::sync::OnceLock::new();
    REFERENCE.get_or_init(|| {
        let dir = run_dir("straight");
        let copy = run_dir("copied");
        let mut a = start(&dir);
        let mut copied = false;
        let out = a
            .run(&AtomicBool::new(false), |p| {
                // The checkpoint of t = 0.25 s (in the discharge) is written after the frame of
                // 0.25 s; the next frame finds it on disk together with later rows of both CSVs,
                // as a crash at that point would leave them.
                if !copied && p.time > 0.255 {
                    assert_eq!(p.phase, RunPhase::Discharge);
                    copy_dir(&dir, &copy);
                    copied = true;
                }
            })
            .unwrap();
        assert_eq!(out, Outcome::Finished);
        assert!(copied);
        let (inserted, planned) = a.fill_status();
        assert_eq!(inserted, planned, "every parcel was fed in");
        let fingerprint = fingerprint(&a, &dir);
        Reference { dir, copy, inserted, remaining: a.world.particles.id.clone(), fingerprint }
    })
}

const T_OPEN: f64 = 0.1 + 0.05 + 0.05;

#[test]
fn the_run_driver_discharges_and_logs_every_parcel_that_left() {
    let r = reference();
    let removed = &r.fingerprint.2;
    eprintln!("{} of {} parcels left", removed.len(), r.inserted);
    assert!(!removed.is_empty(), "parcels left through the opened outlet");
    assert_eq!(r.remaining.len() + removed.len(), r.inserted, "every parcel is in the mixer or in the record");
    assert!(
        removed.iter().all(|p| p.time >= T_OPEN - 1e-9),
        "nothing leaves before the outlet opens: {:?}",
        removed[0]
    );
    assert!(removed.windows(2).all(|p| p[0].time <= p[1].time), "removal times go back");
    let mut ids: Vec<_> = removed.iter().map(|p| p.id).chain(r.remaining.iter().copied()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), r.inserted, "no parcel twice");

    // discharge.csv: a row per parcel that left, in the order of the record.
    let csv = &r.fingerprint.3;
    assert!(csv.starts_with(&format!("{}\n", header::<DischargeRow>())), "{csv:.200}");
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), removed.len(), "discharge.csv rows");
    for (row, p) in rows.iter().zip(removed) {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f.len(), 5, "{row}");
        assert_eq!(f[1].parse::<u32>().unwrap(), p.id.0, "{row}");
        assert_eq!(f[2].parse::<u16>().unwrap(), p.material.0, "{row}");
        let t: f64 = f[0].parse().unwrap();
        let m: f64 = f[3].parse().unwrap();
        let rad: f64 = f[4].parse().unwrap();
        assert!((t - p.time).abs() <= 1e-6 * p.time, "{row} vs {p:?}");
        assert!((m - p.mass).abs() <= 1e-6 * p.mass && (rad - p.radius).abs() <= 1e-6 * p.radius, "{row} vs {p:?}");
    }
    // The time series: a discharge phase whose parcel counts fall, and the discharged mass.
    let ts = &r.fingerprint.4;
    let header: Vec<&str> = ts.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let table: Vec<Vec<&str>> = ts.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let discharge: Vec<&Vec<&str>> = table.iter().filter(|r| r[col("phase")] == "discharge").collect();
    assert!(discharge.len() >= 10, "{} discharge rows", discharge.len());
    let count = |r: &Vec<&str>| -> usize {
        r[col("excipient_parcels")].parse::<usize>().unwrap() + r[col("api_parcels")].parse::<usize>().unwrap()
    };
    assert!(count(discharge.last().unwrap()) < count(discharge[0]), "the mixer empties");
    let last = table.last().unwrap();
    assert_eq!(count(last), r.remaining.len());
    let kg: f64 = last[col("discharged_kg")].parse().unwrap();
    let left: f64 = removed.iter().map(|p| p.mass).sum();
    assert!((kg - left).abs() <= 1e-6 * left, "discharged_kg {kg} vs {left}");
    assert!(table.iter().filter(|r| r[col("phase")] == "mix").count() >= 4, "mix rows");
    for row in &table {
        let t: f64 = row[col("time_s")].parse().unwrap();
        let kg: f64 = row[col("discharged_kg")].parse().unwrap();
        if t < T_OPEN - 1e-9 {
            assert_eq!(kg, 0.0, "nothing leaves before the outlet opens: {row:?}");
        }
        if t >= T_OPEN - 1e-9 {
            // All parcels are in: those not in the mixer are the first records, whose masses
            // make up the discharged mass, and which left by the time of the row.
            let k = r.inserted - count(row);
            let m: f64 = removed[..k].iter().map(|p| p.mass).sum();
            assert!((kg - m).abs() <= 1e-6 * m, "{row:?}: {k} parcels out, {m} kg");
            assert!(removed[..k].iter().all(|p| p.time <= t) && removed[k..].iter().all(|p| p.time >= t), "{row:?}");
        }
    }
    assert_eq!(read(&r.dir, "discharge.csv"), *csv);
}

#[test]
fn a_run_resumed_from_a_checkpoint_in_the_discharge_ends_bit_for_bit() {
    let r = reference();
    let removed = &r.fingerprint.2;
    // Resumed from the copy (checkpoint at 0.25 s, CSVs a frame ahead of it).
    let mut c = Runner::resume(&r.copy).unwrap();
    let at = c.world.removed.len();
    assert!(at > 0 && at < removed.len(), "the checkpoint lies inside the discharge: {at} of {} out", removed.len());
    assert!(c.world.time > T_OPEN && c.world.time < 0.26, "checkpoint at t = {}", c.world.time);
    assert_eq!(c.world.removed[..], removed[..at]);
    assert_eq!(c.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    let again = fingerprint(&c, &r.copy);
    let reference = &r.fingerprint;
    assert_eq!(again.2, reference.2, "removal records after the resume");
    assert_eq!(again.3, reference.3, "discharge.csv after the resume");
    assert_eq!(again.4, reference.4, "timeseries.csv after the resume");
    assert_eq!((again.0, again.1), (reference.0, reference.1), "final state after the resume");
}

#[test]
fn a_run_stopped_during_the_discharge_resumes_bit_for_bit() {
    let d = run_dir("stopped");
    let mut b = start(&d);
    let stop = AtomicBool::new(false);
    let out = b
        .run(&stop, |p| {
            if p.phase == RunPhase::Discharge && p.time > 0.28 {
                stop.store(true, Ordering::Relaxed);
            }
        })
        .unwrap();
    assert_eq!(out, Outcome::Stopped);
    let at = b.world.removed.len();
    drop(b);
    let reference = &reference().fingerprint;
    let total = reference.2.len();
    assert!(at > 0 && at < total, "stopped mid-discharge: {at} of {total} out");
    let mut c = Runner::resume(&d).unwrap();
    assert_eq!(c.world.removed.len(), at);
    assert_eq!(c.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    let again = fingerprint(&c, &d);
    assert_eq!(again.2, reference.2, "removal records after the resume");
    assert_eq!(again.3, reference.3, "discharge.csv after the resume");
    assert_eq!(again.4, reference.4, "timeseries.csv after the resume");
    assert_eq!((again.0, again.1), (reference.0, reference.1), "final state after the resume");
}
