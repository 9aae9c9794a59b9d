//! Golden end state of a small settle case with every slot of the contact law on.
//!
//! 2,400 reference spheres rain at 0.5 m/s into the open box of plane walls onto a two-blade
//! paddle mesh turning at 120 rpm, with the paper's law (Hertz, Mindlin history, SJKR cohesion,
//! EPSD2 rolling), for 4,000 steps. The raw bits of the end state (particle positions,
//! velocities and spins, the pair, plane and mesh contact histories, the paddle's load) are
//! hashed and compared with `tests/data/golden/settle_contact_law.txt`.
//!
//! The test guards refactorings that must not change a single bit (the contact law, the
//! neighbour search, the force summation order). A change of the physics or of the order of
//! floating-point operations changes the hashes on purpose; then rewrite the file with
//! `GRANMIX_UPDATE_GOLDEN=1 cargo test -p granmix-tests --test validation golden_contact_law`
//! and say in the commit why the bits changed.

use glam::DVec3;
use granmix_contact::ContactHistory;
use granmix_sim::settle::{Lattice, SettleCase, LAYERS};
use granmix_sim::{Pipeline, World};
use granmix_tool::{shapes, Motion, SpeedSchedule, Tool};
use std::path::{Path, PathBuf};

const SITES_PER_ROW: usize = 10;
const PARTICLES: usize = 2400;
const STEPS: u64 = 4000;

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/golden/settle_contact_law.txt")
}

/// The case: the reference settle box with the lattice lifted 14 mm so that the paddle fits
/// below it, the particles started downwards.
fn case() -> World {
    let mut case = SettleCase::reference(SITES_PER_ROW, true);
    const { assert!(PARTICLES <= LAYERS * SITES_PER_ROW * SITES_PER_ROW) };
    case.bands[0].count = PARTICLES;
    case.lattice = Lattice { floor_gap: 14.0e-3, ..Lattice::REFERENCE };
    let (mut w, _) = case.build();
    for v in &mut w.particles.velocity {
        *v = DVec3::new(0.0, 0.0, -0.5);
    }
    let c = 0.5 * case.box_side();
    let mut paddle = shapes::paddle(0.02, 4.0e-3, 3.0e-3, 11.0e-3, 3.0e-3, 12.0e-3);
    for v in &mut paddle.vertices {
        *v += DVec3::new(c, c, 0.0);
    }
    let motion =
        Motion::Rotation { origin: DVec3::new(c, c, 0.0), axis: DVec3::Z, schedule: SpeedSchedule::constant(120.0) };
    w.add_tool(Tool::new("paddle", paddle, motion, case.wall_material, 2.0e-3));
    w
}

/// FNV-1a over 64-bit words.
struct Hash(u64);

impl Hash {
    fn new() -> Self {
        Hash(0xcbf2_9ce4_8422_2325)
    }
    fn eat(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn vec(&mut self, v: DVec3) {
        self.eat(v.x.to_bits());
        self.eat(v.y.to_bits());
        self.eat(v.z.to_bits());
    }
    fn history(&mut self, h: &ContactHistory) {
        self.vec(h.shear);
        self.vec(h.rolling_torque);
    }
}

/// The golden file's text: counts that say what the case exercised, then one hash per part so
/// that a failure shows which part moved.
fn fingerprint(w: &World) -> String {
    let p = &w.particles;
    let mut particles = Hash::new();
    for i in 0..p.len() {
        particles.eat(p.id[i].0 as u64);
        particles.vec(p.position[i]);
        particles.vec(p.velocity[i]);
        particles.vec(p.omega[i]);
    }
    let active = w.contacts.active_contacts(p);
    let mut pairs = Hash::new();
    for c in &active {
        pairs.eat(c.a.0 as u64);
        pairs.eat(c.b.0 as u64);
        pairs.history(&c.history);
    }
    // Plane and mesh histories are laid out by particle slot; walk them in id order so that
    // the hash names contacts, not storage.
    let mut by_id: Vec<usize> = (0..p.len()).collect();
    by_id.sort_by_key(|&i| p.id[i]);
    let np = w.contacts.n_planes;
    let slots = w.contacts.mesh_slots.len() / p.len();
    let (mut planes, mut plane_contacts) = (Hash::new(), 0);
    let (mut mesh, mut mesh_contacts) = (Hash::new(), 0);
    for &i in &by_id {
        for h in (0..np).map(|k| w.contacts.plane_history(i, k)) {
            plane_contacts += usize::from(h != ContactHistory::ZERO);
            planes.history(&h);
        }
        for s in &w.contacts.mesh_slots[i * slots..(i + 1) * slots] {
            mesh_contacts += usize::from(s.history != ContactHistory::ZERO);
            mesh.eat(s.key);
            mesh.history(&s.history);
        }
    }
    let load = &w.tool_loads[0];
    let mut tool = Hash::new();
    tool.vec(load.force);
    tool.vec(load.torque);
    format!(
        "# Golden end state of tests/tests/golden_contact_law.rs (see its header before changing).\n\
         particles = {}\nsteps = {}\npair_contacts = {}\nplane_contacts = {plane_contacts}\n\
         mesh_contacts = {mesh_contacts}\nparticle_state = {:016x}\npair_history = {:016x}\n\
         plane_history = {:016x}\nmesh_history = {:016x}\ntool_load = {:016x}\n",
        p.len(),
        w.step,
        active.len(),
        particles.0,
        pairs.0,
        planes.0,
        mesh.0,
        tool.0,
    )
}

#[test]
fn settle_with_every_slot_matches_the_golden_bits() {
    let mut w = case();
    let params = granmix_sim::StepParams::new(1.0e-5, 1.0e-3);
    Pipeline::new().run(&mut w, &params, STEPS).unwrap();
    let got = fingerprint(&w);
    let path = golden_path();
    if std::env::var_os("GRANMIX_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &got).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        got == want,
        "the end state differs from the golden file {}.\n--- golden\n{want}--- now\n{got}\
         A refactoring must leave every bit as it was: find the changed operation order. If the \
         change of the physics or of the arithmetic is meant, rewrite the file with\n  \
         GRANMIX_UPDATE_GOLDEN=1 cargo test -p granmix-tests --test validation golden_contact_law\n\
         and say in the commit why the bits changed.",
        path.display()
    );
}
