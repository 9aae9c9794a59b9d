//! A rigid tool (mesh + motion + material) and its contacts with a sphere.

use crate::grid::TriangleGrid;
use crate::{closest_point_triangle, Feature, MeshTopology, Motion, Pose, TriMesh};
use glam::DVec3;
use granmix_contact::MaterialId;
use serde::{Deserialize, Serialize};

/// Index of a tool in a world. Index newtype.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ToolId(pub u16);

/// Most contacts one sphere can have with one tool (the closest are kept).
pub const MAX_CONTACTS_PER_TOOL: usize = 4;

/// Which side of a tool's triangles particles may be on.
///
/// The normal of a triangle follows the right-hand rule on its vertex order. Which sidedness a
/// part needs depends on how its normals point:
///
/// * [`Sidedness::OneSided`] (the default) when the normals point to the particles: outward on
///   a closed blade or shaft (`TriMesh::signed_volume() > 0`), inward on a vessel (the parts
///   `granmix-tool` generates and `cargo xtask geometry` writes are all oriented so). It is the
///   safer choice: a centre that crossed the surface is pushed back to the particle side, so a
///   fast particle cannot tunnel through a thin blade.
/// * [`Sidedness::TwoSided`] when the normals point away from the particles or their
///   orientation is unknown: STL vessels from other tools often have outward normals (the
///   LIGGGHTS reference cylinder and lid do), open sheets have no inside. A sphere is then
///   pushed away from the surface on whichever side its centre is, so a centre that passes
///   through the surface stays on the far side.
///
/// [`TriMesh::facing_fraction`] tells which case a vessel is: seen from a point where particles
/// will be, 1 means its normals face the particles (one-sided works), 0 that they all face away
/// (flip the mesh with [`TriMesh::flipped`], or use two-sided contacts).
///
/// ```
/// use glam::DVec3;
/// use granmix_tool::{shapes, Sidedness, TriMesh};
/// // A closed box has outward normals: from inside, none of them face the particles.
/// let shell: TriMesh = shapes::box_solid(DVec3::ZERO, DVec3::splat(0.1));
/// let inside = DVec3::new(0.02, -0.03, 0.05);
/// assert_eq!(shell.facing_fraction(inside), 0.0);
/// assert_eq!(shell.flipped().facing_fraction(inside), 1.0);
/// let side = if shell.facing_fraction(inside) > 0.99 { Sidedness::OneSided } else { Sidedness::TwoSided };
/// assert_eq!(side, Sidedness::TwoSided);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Sidedness {
    /// Particles are on the side the normals point to. A centre that crossed the surface (by
    /// less than its radius) is pushed back out: nothing leaks through a thin blade.
    #[default]
    OneSided,
    /// Both sides are particle sides: for parts whose normals point away from the particles
    /// (outward-normal STL vessels) and open sheets whose orientation is unknown.
    TwoSided,
}

/// One contact of a sphere with a tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshContact {
    /// Smooth patch of the tool the contact is on (the history key together with the tool).
    pub patch: u32,
    /// Triangle carrying the closest point.
    pub triangle: u32,
    /// Feature of that triangle.
    pub feature: Feature,
    /// Unit normal from the wall to the sphere centre, world frame.
    pub normal: DVec3,
    /// Signed distance from the centre to the surface [m] (negative: the centre is behind it).
    pub distance: f64,
    /// Contact point on the surface, world frame [m].
    pub point: DVec3,
    /// Velocity of the tool's material at the contact point [m/s].
    pub velocity: DVec3,
}

impl MeshContact {
    /// A placeholder for contact buffers.
    pub const NONE: MeshContact = MeshContact {
        patch: 0,
        triangle: 0,
        feature: Feature::Face,
        normal: DVec3::ZERO,
        distance: 0.0,
        point: DVec3::ZERO,
        velocity: DVec3::ZERO,
    };
}

/// A rigid tool: body-frame mesh, topology, motion, wall material and triangle grid.
///
/// Its `mesh` is read, not changed, once the tool is built: the contact search reads the
/// triangles from a packed copy made by [`Tool::new`].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "ToolFields", into = "ToolFields")]
pub struct Tool {
    /// Name for reports (e.g. "paddle").
    pub name: String,
    /// Mesh in the body frame (its pose at `t = 0`) [m].
    pub mesh: TriMesh,
    /// Topology.
    pub topology: MeshTopology,
    /// Motion.
    pub motion: Motion,
    /// Wall material (an index into the world's material table).
    pub material: MaterialId,
    /// Which side particles are on.
    pub sidedness: Sidedness,
    /// Time from which the tool takes part [s] (0: always); e.g. caps closing the feed inlets
    /// after filling.
    pub active_from: f64,
    /// Time from which the tool no longer takes part [s] (infinite: never removed); e.g. the
    /// outlet plate, opened to discharge.
    pub active_until: f64,
    grid: TriangleGrid,
    /// One packed record a triangle (corners, unit normal, plane-test margin), built from `mesh`
    /// and `topology` and never stored.
    records: Vec<TriangleRecord>,
}

/// One triangle as the contact search reads it: its corners [m] and unit normal in the body
/// frame and the plane test's margin, 104 bytes together, so that a candidate costs one
/// contiguous load instead of an index and three scattered vertices (and a candidate whose plane
/// is out of reach costs no more).
#[derive(Debug, Clone, Copy, PartialEq)]
struct TriangleRecord {
    corners: [DVec3; 3],
    /// The topology's unit normal (also the contact direction of a face contact).
    normal: DVec3,
    /// Relative margin of the plane test [-]: 10⁻⁹, or infinite (never dropped) for a sliver.
    plane_margin: f64,
}

/// Sine of a triangle's angle at its first corner below which its normal's direction is not
/// trusted for the plane test: the normal `(b − a) × (c − a)` normalised carries a direction
/// error of about 10⁻¹⁶ / sin θ, which stays below 10⁻¹² above this.
const SLIVER_SINE: f64 = 1e-4;

impl TriangleRecord {
    fn of(mesh: &TriMesh, topology: &MeshTopology) -> Vec<TriangleRecord> {
        (0..mesh.triangles.len())
            .map(|t| {
                let corners = mesh.corners(t);
                let [a, b, c] = corners;
                let (ab, ac) = (b - a, c - a);
                let sine = ab.cross(ac).length() / (ab.length() * ac.length());
                // A NaN sine (a corner repeated) marks a sliver too.
                let plane_margin = if sine.is_nan() || sine < SLIVER_SINE { f64::INFINITY } else { 1e-9 };
                TriangleRecord { corners, normal: topology.normals[t], plane_margin }
            })
            .collect()
    }

    /// `true` when the point `x` [m] lies farther than `reach` [m] from the triangle's plane, so
    /// also from the triangle: its closest point need not be sought. The test keeps a margin of
    /// 10⁻⁹ of the reach and of the distance to the first corner over the rounding of the plane
    /// distance (below 10⁻¹² of those lengths when the triangle is no sliver), so it never drops
    /// a triangle that the closest-point test would keep. A sliver (an angle at the first corner
    /// under 0.006°, or no area), whose normal's direction rounding decides, and a triangle
    /// with a NaN normal are never dropped.
    #[inline]
    fn plane_out_of_reach(&self, x: DVec3, reach: f64) -> bool {
        let v = x - self.corners[0];
        let dp = v.dot(self.normal).abs();
        dp > reach + self.plane_margin * (reach + v.abs().max_element())
    }
}

/// A tool's serialised fields (checkpoints): everything but the packed triangle records, which
/// are rebuilt on reading.
#[derive(Serialize, Deserialize)]
struct ToolFields {
    name: String,
    mesh: TriMesh,
    topology: MeshTopology,
    motion: Motion,
    material: MaterialId,
    sidedness: Sidedness,
    #[serde(default)]
    active_from: f64,
    #[serde(default = "forever")]
    active_until: f64,
    grid: TriangleGrid,
}

impl From<ToolFields> for Tool {
    fn from(f: ToolFields) -> Self {
        let records = TriangleRecord::of(&f.mesh, &f.topology);
        Tool {
            name: f.name,
            mesh: f.mesh,
            topology: f.topology,
            motion: f.motion,
            material: f.material,
            sidedness: f.sidedness,
            active_from: f.active_from,
            active_until: f.active_until,
            grid: f.grid,
            records,
        }
    }
}

impl From<Tool> for ToolFields {
    fn from(t: Tool) -> Self {
        ToolFields {
            name: t.name,
            mesh: t.mesh,
            topology: t.topology,
            motion: t.motion,
            material: t.material,
            sidedness: t.sidedness,
            active_from: t.active_from,
            active_until: t.active_until,
            grid: t.grid,
        }
    }
}

/// A world point in the tool's body frame (the point itself for a tool at rest in its body pose).
#[inline]
fn body_point(x: DVec3, pose: &Pose) -> DVec3 {
    if pose.omega == DVec3::ZERO && pose.angle == 0.0 {
        x
    } else {
        pose.to_body(x)
    }
}

fn forever() -> f64 {
    f64::INFINITY
}

/// Default smoothing angle: neighbouring triangles within 15° of each other form one surface.
pub const DEFAULT_SMOOTH_ANGLE_DEG: f64 = 15.0;

/// Most candidate contacts examined per sphere and tool (the closest are kept).
const MAX_CANDIDATES: usize = 8;

#[derive(Clone, Copy)]
struct Candidate {
    tri: u32,
    feature: Feature,
    /// Vertex ids of the feature (edge: both; vertex: first).
    key: (u32, u32),
    dist: f64,
    point: DVec3,
    dir: DVec3,
}

impl Candidate {
    const NONE: Candidate = Candidate {
        tri: u32::MAX,
        feature: Feature::Face,
        key: (u32::MAX, u32::MAX),
        dist: f64::INFINITY,
        point: DVec3::ZERO,
        dir: DVec3::ZERO,
    };
}

impl Tool {
    /// A tool named `name` (found again with `World::tool_id`), with its `mesh` in the body
    /// frame [m], its `motion`, its wall `material` (must be in the world's material table) and a
    /// triangle grid that finds every triangle within `margin` [m] (at least the largest particle
    /// radius plus the Verlet skin). Contacts are one-sided; see [`Tool::with_sidedness`].
    ///
    /// ```
    /// use glam::DVec3;
    /// use granmix_contact::MaterialId;
    /// use granmix_tool::{shapes, Motion, SpeedSchedule, Tool};
    /// let blade = shapes::paddle(0.05, 0.006, 0.008, 0.028, 0.004, 0.12);
    /// let motion = Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: SpeedSchedule::constant(400.0) };
    /// let paddle = Tool::new("paddle", blade, motion, MaterialId(1), 2.0e-3 + 1.0e-3);
    /// assert_eq!(paddle.material, MaterialId(1));
    /// ```
    pub fn new(name: &str, mesh: TriMesh, motion: Motion, material: MaterialId, margin: f64) -> Self {
        let topology = MeshTopology::build(&mesh, DEFAULT_SMOOTH_ANGLE_DEG.to_radians());
        let grid = TriangleGrid::build(&mesh, margin);
        let records = TriangleRecord::of(&mesh, &topology);
        Self {
            name: name.to_string(),
            mesh,
            topology,
            records,
            motion,
            material,
            sidedness: Sidedness::OneSided,
            active_from: 0.0,
            active_until: f64::INFINITY,
            grid,
        }
    }

    /// Makes the tool take part only from time `t` [s] on.
    pub fn with_active_from(mut self, t: f64) -> Self {
        self.active_from = t;
        self
    }

    /// Removes the tool from time `t` [s] on.
    pub fn with_active_until(mut self, t: f64) -> Self {
        self.active_until = t;
        self
    }

    /// `true` when the tool takes part at time `t` [s].
    #[inline]
    pub fn is_active(&self, t: f64) -> bool {
        t >= self.active_from && t < self.active_until
    }

    /// Sets which side of the surface particles may be on: keep [`Sidedness::OneSided`] when the
    /// mesh's normals point to the particles, take [`Sidedness::TwoSided`] when they point away
    /// (e.g. an STL vessel with outward normals) or are unknown. [`TriMesh::facing_fraction`]
    /// tells which; see [`Sidedness`].
    pub fn with_sidedness(mut self, s: Sidedness) -> Self {
        self.sidedness = s;
        self
    }

    /// Margin of the triangle grid [m]; spheres larger than this may miss contacts.
    pub fn margin(&self) -> f64 {
        self.grid.margin()
    }

    /// Contacts of the sphere at world position `x` [m] with radius `radius` [m], given the
    /// tool's `pose`, written to `out` (closest first); returns how many.
    ///
    /// Per candidate triangle the closest point and its feature are found; a contact at an edge
    /// or vertex is dropped when a neighbouring triangle holding that edge or vertex already
    /// gives a closer face (or edge) contact, contacts at one shared edge or vertex count once,
    /// and each smooth patch gives at most one contact. So a sphere on a flat tessellated floor
    /// feels one force wherever it is, and one on a convex edge of a blade feels one force.
    pub fn contacts(
        &self,
        x: DVec3,
        radius: f64,
        pose: &Pose,
        out: &mut [MeshContact; MAX_CONTACTS_PER_TOOL],
    ) -> usize {
        let xb = body_point(x, pose);
        self.contacts_in_body(xb, radius, pose, self.grid.candidates(xb), out)
    }

    /// [`Tool::contacts`] among the triangles `candidates` only (ascending indices, as
    /// [`Tool::triangles_near`] lists them). The result is the same as `contacts` whenever
    /// `candidates` holds every triangle closer than `radius` to the sphere's centre.
    pub fn contacts_among(
        &self,
        x: DVec3,
        radius: f64,
        pose: &Pose,
        candidates: &[u32],
        out: &mut [MeshContact; MAX_CONTACTS_PER_TOOL],
    ) -> usize {
        if candidates.is_empty() {
            return 0;
        }
        self.contacts_in_body(body_point(x, pose), radius, pose, candidates, out)
    }

    /// Appends to `out`, in ascending order, every triangle closer than `reach` [m] to the
    /// world point `x` [m] with the tool at `pose`: the candidate list a particle keeps while it
    /// and the tool together move less than `reach` minus its radius.
    pub fn triangles_near(&self, x: DVec3, reach: f64, pose: &Pose, out: &mut Vec<u32>) {
        let xb = body_point(x, pose);
        let from = out.len();
        let mut add = |cands: &[u32]| {
            for &t in cands {
                let rec = &self.records[t as usize];
                if rec.plane_out_of_reach(xb, reach) {
                    continue;
                }
                let [a, b, c] = rec.corners;
                let (q, _) = closest_point_triangle(xb, a, b, c);
                if (xb - q).length_squared() < reach * reach {
                    out.push(t);
                }
            }
        };
        let extra = reach - self.grid.margin();
        if extra <= 0.0 {
            add(self.grid.candidates(xb));
            return;
        }
        // Every triangle within `reach` of `xb` is within the grid's margin of some point within
        // `extra` of it, so the cells over that ball list it.
        self.grid.for_each_cell_list(xb - DVec3::splat(extra), xb + DVec3::splat(extra), |c| add(c));
        out[from..].sort_unstable();
        let mut w = from;
        for r in from..out.len() {
            if w == from || out[r] != out[w - 1] {
                out[w] = out[r];
                w += 1;
            }
        }
        out.truncate(w);
    }

    /// `true` when the world point `x` [m] lies inside the tool's solid at `pose`: its mesh's
    /// winding number about the point ([`TriMesh::winding_number`]) is above one half. Meaningful
    /// for a tool whose mesh encloses a solid (a stirrer, a deflector), not for a vessel wall.
    pub fn encloses(&self, x: DVec3, pose: &Pose) -> bool {
        self.mesh.winding_number(body_point(x, pose)).abs() > 0.5
    }

    /// Largest distance [m] any point of the mesh moves between the poses `a` and `b` (a rigid
    /// motion moves each triangle's points by at most what it moves its corners).
    pub fn largest_displacement(&self, a: &Pose, b: &Pose) -> f64 {
        if a == b {
            return 0.0;
        }
        self.mesh.vertices.iter().map(|&v| (a.to_world(v) - b.to_world(v)).length_squared()).fold(0.0, f64::max).sqrt()
    }

    fn contacts_in_body(
        &self,
        xb: DVec3,
        radius: f64,
        pose: &Pose,
        cands: &[u32],
        out: &mut [MeshContact; MAX_CONTACTS_PER_TOOL],
    ) -> usize {
        if cands.is_empty() {
            return 0;
        }
        let mut list = [Candidate::NONE; MAX_CANDIDATES];
        let mut nf = 0usize;
        for &t in cands {
            let rec = &self.records[t as usize];
            if rec.plane_out_of_reach(xb, radius) {
                continue;
            }
            let [a, b, c] = rec.corners;
            let (q, feature) = closest_point_triangle(xb, a, b, c);
            let dvec = xb - q;
            let d2 = dvec.length_squared();
            if d2 >= radius * radius {
                continue;
            }
            let d = d2.sqrt();
            let tri = self.mesh.triangles[t as usize];
            let (pseudo, key) = match feature {
                Feature::Face => (rec.normal, (u32::MAX, t)),
                Feature::Edge(k) => {
                    let (va, vb) = (tri[k as usize], tri[(k as usize + 1) % 3]);
                    (self.topology.edge_normals[t as usize][k as usize], (va.min(vb), va.max(vb)))
                }
                Feature::Vertex(k) => {
                    (self.topology.vertex_normals[tri[k as usize] as usize], (tri[k as usize], u32::MAX))
                }
            };
            let (dist, dir) = match self.sidedness {
                Sidedness::TwoSided => (d, if d > 0.0 { dvec / d } else { rec.normal }),
                Sidedness::OneSided => {
                    let s = dvec.dot(pseudo);
                    if d <= 1e-14 * radius {
                        (0.0, rec.normal)
                    } else if s >= 0.0 {
                        (d, dvec / d)
                    } else {
                        (-d, -dvec / d)
                    }
                }
            };
            let cand = Candidate { tri: t, feature, key, dist, point: q, dir };
            if nf < MAX_CANDIDATES {
                list[nf] = cand;
                nf += 1;
            } else if let Some(k) = (0..nf).max_by(|&i, &j| list[i].dist.abs().total_cmp(&list[j].dist.abs())) {
                if cand.dist.abs() < list[k].dist.abs() {
                    list[k] = cand;
                }
            }
        }
        if nf == 0 {
            return 0;
        }
        let mut list = &mut list[..nf];
        // Ranked by unsigned distance: the geometrically closest feature first.
        list.sort_unstable_by(|p, q| p.dist.abs().total_cmp(&q.dist.abs()).then(p.tri.cmp(&q.tri)));
        // A pseudo-normal tells the side of a centre only at the mesh's closest point (Bærentzen
        // & Aanæs): another triangle's closest point can lie on a feature facing away from the
        // centre and read "behind" although the centre is outside, which would act as an overlap
        // of nearly a diameter. When the closest feature says outside, such readings are dropped.
        if self.sidedness == Sidedness::OneSided && list[0].dist >= 0.0 {
            let mut w = 0;
            for r in 0..list.len() {
                if list[r].dist >= 0.0 {
                    list[w] = list[r];
                    w += 1;
                }
            }
            list = &mut list[..w];
        }
        let nf = list.len();
        // Exclusion rules, in order of distance; `keep[k]` marks the accepted candidates.
        // An edge or vertex lies on the surfaces of the patches that meet there. When one of them
        // already has a (closer) contact elsewhere, the edge point is a farther point of that
        // same surface, not a second one: a parcel above a blade's broad face, near its narrow
        // side, touches the broad face only. Two-sided tools, LIGGGHTS's treatment of a mesh,
        // keep the triangle rule alone (LIGGGHTS gives a shared edge to one of its two triangles
        // by their ids, so it too counts such an edge in about half the cases), which its stirred
        // reference case validates.
        let one_sided = self.sidedness == Sidedness::OneSided;
        let patch = |t: u32| self.topology.patch[t as usize];
        let mut keep = [false; MAX_CANDIDATES];
        for k in 0..nf {
            let cand = list[k];
            let tri = self.mesh.triangles[cand.tri as usize];
            let accepted = || (0..k).filter(|&q| keep[q]).map(|q| list[q]);
            keep[k] = match cand.feature {
                Feature::Face => true,
                Feature::Edge(e) => {
                    let nb = self.topology.neighbors[cand.tri as usize][e as usize];
                    !accepted().any(|a| {
                        a.key == cand.key
                            || (matches!(a.feature, Feature::Face) && (a.tri == nb || a.tri == cand.tri))
                            || (one_sided && nb != u32::MAX && patch(a.tri) == patch(nb))
                    })
                }
                Feature::Vertex(e) => {
                    let v = tri[e as usize];
                    let around = self.topology.triangles_at_vertex(v);
                    !accepted().any(|a| {
                        a.key == cand.key
                            || match a.feature {
                                Feature::Face => around.contains(&a.tri),
                                Feature::Edge(_) => a.key.0 == v || a.key.1 == v,
                                Feature::Vertex(_) => false,
                            }
                            // Covers the two above: a face around the vertex and an edge through
                            // it are on patches that meet there.
                            || (one_sided && around.iter().any(|&t| patch(t) == patch(a.tri)))
                    })
                }
            };
        }
        // One contact per smooth patch: the closest (the list is sorted by unsigned distance).
        let mut n = 0usize;
        for (k, a) in list.iter().enumerate() {
            if !keep[k] {
                continue;
            }
            let patch = self.topology.patch[a.tri as usize];
            if out[..n].iter().any(|c| c.patch == patch) {
                continue;
            }
            if n == MAX_CONTACTS_PER_TOOL {
                break;
            }
            let point = pose.to_world(a.point);
            out[n] = MeshContact {
                patch,
                triangle: a.tri,
                feature: a.feature,
                normal: pose.dir_to_world(a.dir),
                distance: a.dist,
                point,
                velocity: pose.velocity_at(point),
            };
            n += 1;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat square floor `[0, 1]²` at z = 0, `k × k` quads split into triangles, normals up.
    pub(crate) fn floor(k: usize) -> TriMesh {
        let mut soup = Vec::new();
        let h = 1.0 / k as f64;
        for i in 0..k {
            for j in 0..k {
                let p = |a: usize, b: usize| DVec3::new(a as f64 * h, b as f64 * h, 0.0);
                soup.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                soup.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        TriMesh::from_triangle_soup(&soup, 1e-9)
    }

    fn contacts_at(tool: &Tool, x: DVec3, r: f64) -> Vec<MeshContact> {
        let mut out = [MeshContact::NONE; MAX_CONTACTS_PER_TOOL];
        let n = tool.contacts(x, r, &Pose::IDENTITY, &mut out);
        out[..n].to_vec()
    }

    #[test]
    fn the_triangles_near_a_point_are_those_a_full_search_finds_in_ascending_order() {
        let motion = Motion::Rotation {
            origin: DVec3::new(0.01, 0.0, 0.0),
            axis: DVec3::Z,
            schedule: crate::SpeedSchedule::constant(400.0),
        };
        let blade = crate::shapes::paddle(0.05, 0.006, 0.008, 0.028, 0.004, 0.12);
        let margin = 3.0e-3;
        let tool = Tool::new("paddle", blade, motion, MaterialId(0), margin);
        let pose = tool.motion.pose(0.013);
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut found = 0;
        for k in 0..4000 {
            let x = DVec3::new(0.12 * next() - 0.06, 0.12 * next() - 0.06, 0.13 * next());
            // Reaches inside and beyond the grid's margin.
            let reach = [0.5, 1.0, 1.7, 3.0][k % 4] * margin;
            let mut near = Vec::new();
            tool.triangles_near(x, reach, &pose, &mut near);
            let xb = pose.to_body(x);
            let all: Vec<u32> = (0..tool.mesh.triangles.len() as u32)
                .filter(|&t| {
                    let [a, b, c] = tool.mesh.corners(t as usize);
                    (xb - closest_point_triangle(xb, a, b, c).0).length() < reach
                })
                .collect();
            assert_eq!(near, all, "at {x:?}, reach {reach}");
            found += near.len();
        }
        assert!(found > 100, "the points came near the blade ({found} triangles found)");
    }

    /// The packed records' plane test drops only triangles that the closest-point test would
    /// drop too, also for points within a few ulps of the reach along the normal; it drops every
    /// point well beyond the reach, or it would save nothing; and it never drops a sliver, whose
    /// normal's direction rounding decides.
    #[test]
    fn the_plane_test_drops_no_triangle_within_reach() {
        let blade = crate::shapes::paddle(0.05, 0.006, 0.008, 0.028, 0.004, 0.12);
        let motion =
            Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: crate::SpeedSchedule::constant(0.0) };
        let tool = Tool::new("paddle", blade, motion, MaterialId(0), 3.0e-3);
        let reach = 1.0e-3;
        let mut dropped = 0;
        for (t, rec) in tool.records.iter().enumerate() {
            let [a, b, c] = tool.mesh.corners(t);
            assert_eq!(rec.corners, [a, b, c]);
            assert_eq!(rec.plane_margin, 1e-9, "the paddle has no sliver");
            let centre = (a + b + c) / 3.0;
            let ulp = f64::EPSILON;
            for along in [
                0.0,
                0.5,
                1.0 - 4.0 * ulp,
                1.0 - ulp,
                1.0,
                1.0 + ulp,
                1.0 + 4.0 * ulp,
                1.0 + 1e-6,
                2.0,
                -1.0,
                -1.0 - ulp,
            ] {
                for aside in [DVec3::ZERO, b - a, c - a, (a - c) * 1.3] {
                    let x = centre + rec.normal * (along * reach) + aside * 0.25;
                    let d2 = (x - closest_point_triangle(x, a, b, c).0).length_squared();
                    let drop = rec.plane_out_of_reach(x, reach);
                    if drop {
                        assert!(d2 >= reach * reach, "triangle {t} dropped at {x:?}, {} inside the reach", d2.sqrt());
                        dropped += 1;
                    }
                    let plane = (x - a).dot(rec.normal).abs();
                    if plane > reach * (1.0 + 1e-6) {
                        assert!(drop, "triangle {t}: a point {plane} m from the plane was not dropped");
                    }
                }
            }
        }
        assert!(dropped > 0);
        // A sliver: its angle at the first corner is 10⁻⁷ rad, the tip a micrometre off the line.
        let sliver = TriMesh {
            vertices: vec![DVec3::ZERO, DVec3::new(10.0, 0.0, 0.0), DVec3::new(5.0, 5e-7, 0.0)],
            triangles: vec![[0, 1, 2]],
        };
        let topology = MeshTopology::build(&sliver, DEFAULT_SMOOTH_ANGLE_DEG.to_radians());
        let rec = TriangleRecord::of(&sliver, &topology)[0];
        assert_eq!(rec.plane_margin, f64::INFINITY);
        for x in [DVec3::new(5.0, 0.0, 2e-3), DVec3::new(9.0, 0.0, 5e-3), DVec3::new(2.0, 0.0, -1e-3)] {
            assert!(!rec.plane_out_of_reach(x, 1.0), "the sliver was dropped at {x:?}");
        }
    }

    #[test]
    fn the_largest_displacement_of_a_turned_tool_is_the_chord_of_its_farthest_corner() {
        let motion =
            Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: crate::SpeedSchedule::constant(60.0) };
        let tool = Tool::new("floor", floor(4), motion, MaterialId(0), 0.1);
        let far = tool.mesh.vertices.iter().map(|v| v.truncate().length()).fold(0.0, f64::max);
        let (a, b) = (tool.motion.pose(0.0), tool.motion.pose(0.1));
        let chord = 2.0 * far * (0.5 * b.angle).sin();
        assert!((tool.largest_displacement(&a, &b) - chord).abs() < 1e-12 * far);
        assert_eq!(tool.largest_displacement(&a, &a), 0.0);
    }

    #[test]
    fn one_contact_on_a_tessellated_floor_at_faces_edges_and_vertices() {
        let tool = Tool::new("floor", floor(4), Motion::Fixed, MaterialId(0), 0.1);
        for p in [
            DVec3::new(0.3, 0.3, 0.05),
            DVec3::new(0.5, 0.3, 0.05),
            DVec3::new(0.5, 0.5, 0.05),
            DVec3::new(0.375, 0.375, 0.05),
        ] {
            let c = contacts_at(&tool, p, 0.06);
            assert_eq!(c.len(), 1, "at {p:?}: {c:?}");
            assert!((c[0].normal - DVec3::Z).length() < 1e-12);
            assert!((c[0].distance - 0.05).abs() < 1e-12);
        }
    }

    #[test]
    fn a_convex_edge_gives_one_contact_and_a_face_excludes_its_neighbours() {
        let cube = crate::mesh::tests::cube();
        let tool = Tool::new("cube", cube, Motion::Fixed, MaterialId(0), 0.2);
        // Beyond the top-front edge (y = 0, z = 1): one contact, normal along the diagonal.
        let c = contacts_at(&tool, DVec3::new(0.5, -0.05, 1.05), 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].normal - DVec3::new(0.0, -1.0, 1.0).normalize()).length() < 1e-12);
        // Above the top face near that edge: only the top face.
        let c = contacts_at(&tool, DVec3::new(0.5, 0.02, 1.05), 0.1);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].normal - DVec3::Z).length() < 1e-12);
        // A centre just inside the top face is pushed out, not through.
        let c = contacts_at(&tool, DVec3::new(0.5, 0.5, 0.98), 0.1);
        assert_eq!(c.len(), 1);
        assert!(c[0].distance < 0.0 && (c[0].normal - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn a_concave_corner_gives_one_contact_per_wall() {
        // Floor z = 0 and wall x = 0 (normal +x), meeting at a concave edge.
        let mut m = floor(2);
        let wall = TriMesh::from_triangle_soup(
            &[
                [DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.0, 1.0)],
                [DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 1.0), DVec3::new(0.0, 0.0, 1.0)],
            ],
            1e-9,
        );
        m.append(&wall);
        let m = TriMesh::from_triangle_soup(&(0..m.triangles.len()).map(|t| m.corners(t)).collect::<Vec<_>>(), 1e-9);
        let tool = Tool::new("corner", m, Motion::Fixed, MaterialId(0), 0.2);
        let c = contacts_at(&tool, DVec3::new(0.05, 0.3, 0.05), 0.08);
        assert_eq!(c.len(), 2, "{c:?}");
    }

    /// A parcel resting above a thin blade's broad face, near the narrow face beside it: the
    /// narrow face's far triangle has its closest point on the diagonal, whose pseudo-normal faces
    /// away, and would read "behind the surface" at nearly the radius (an overlap of almost a
    /// diameter, which kicked parcels to 58 m/s in the mixer). Only the broad face may act.
    #[test]
    fn a_sphere_above_a_thin_blade_feels_only_the_face_it_rests_on() {
        let (thickness, r, gap) = (0.004, 0.00345, 0.003);
        let blade = crate::shapes::box_solid(DVec3::ZERO, DVec3::new(0.1, 0.5 * thickness, 0.02));
        let tool = Tool::new("blade", blade, Motion::Fixed, MaterialId(0), 0.01);
        for i in 0..=40 {
            for j in 0..=40 {
                let x = -0.0999 + 0.1998 * i as f64 / 40.0;
                let z = -0.01999 + 0.03998 * j as f64 / 40.0;
                let c = contacts_at(&tool, DVec3::new(x, 0.5 * thickness + gap, z), r);
                assert_eq!(c.len(), 1, "at x {x} z {z}: {c:?}");
                assert!((c[0].distance - gap).abs() < 1e-12 && (c[0].normal - DVec3::Y).length() < 1e-12, "{c:?}");
            }
        }
    }
}
