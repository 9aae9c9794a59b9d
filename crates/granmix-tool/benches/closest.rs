//! Criterion micro-benchmarks of the mesh geometry in the contact loop, hand-written against
//! parry3d-f64: the closest point of a triangle with its feature, and the candidate search of
//! one sphere (the body-frame triangle grid against a walk of parry's BVH), and the one-off
//! topology build and load check of a mesh.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use glam::DVec3;
use granmix_contact::MaterialId;
use granmix_tool::parry::closest_point_triangle_parry;
use granmix_tool::{
    check_mesh, closest_point_triangle, shapes, MeshContact, MeshTopology, Motion, Pose, Tool, TriMesh,
    MAX_CONTACTS_PER_TOOL,
};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector;
use parry3d_f64::shape::TriMesh as ParryMesh;

/// Particle radius [m] and grid margin [m] of the stirred reference case.
const RADIUS: f64 = 2.0e-3;
const MARGIN: f64 = 3.0e-3;

/// A paddle inside a vessel, as in the stirred case.
fn mixer() -> TriMesh {
    let mut m = shapes::cylinder_vessel(0.06, 0.12, 144, true, false);
    m.append(&shapes::paddle(0.05, 0.006, 0.008, 0.028, 0.004, 0.12));
    m
}

/// Points in the vessel, reproducible.
fn points(n: usize) -> Vec<DVec3> {
    let mut s = 7u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| DVec3::new(0.12 * rnd() - 0.06, 0.12 * rnd() - 0.06, 0.04 * rnd())).collect()
}

fn bench(c: &mut Criterion) {
    let mesh = mixer();
    // (point, triangle) pairs as the contact loop sees them: triangles whose box, widened by
    // the margin, holds the point.
    let mut pairs: Vec<(DVec3, [DVec3; 3])> = Vec::new();
    for p in points(20_000) {
        for t in 0..mesh.triangles.len() {
            let [a, b, cc] = mesh.corners(t);
            let (lo, hi) = (a.min(b).min(cc) - DVec3::splat(MARGIN), a.max(b).max(cc) + DVec3::splat(MARGIN));
            if p.cmpge(lo).all() && p.cmple(hi).all() {
                pairs.push((p, [a, b, cc]));
            }
        }
    }
    let mut g = c.benchmark_group(format!("closest_point_triangle ({} pairs)", pairs.len()));
    g.bench_function("hand-written", |bench| {
        bench.iter(|| {
            let mut s = 0.0;
            for (p, [a, b, cc]) in black_box(&pairs) {
                let (q, f) = closest_point_triangle(*p, *a, *b, *cc);
                s += q.x + matches!(f, granmix_tool::Feature::Face) as u8 as f64;
            }
            s
        })
    });
    g.bench_function("parry3d-f64", |bench| {
        bench.iter(|| {
            let mut s = 0.0;
            for (p, [a, b, cc]) in black_box(&pairs) {
                let (q, f) = closest_point_triangle_parry(*p, *a, *b, *cc);
                s += q.x + matches!(f, granmix_tool::Feature::Face) as u8 as f64;
            }
            s
        })
    });
    g.finish();

    let pts = points(10_000);
    let tool = Tool::new("mixer", mesh.clone(), Motion::Fixed, MaterialId(0), MARGIN);
    let verts: Vec<Vector> = mesh.vertices.iter().map(|v| Vector::new(v.x, v.y, v.z)).collect();
    let pmesh = ParryMesh::new(verts, mesh.triangles.clone()).expect("the mixer mesh has triangles");
    let mut g = c.benchmark_group(format!("one sphere against the mixer ({} spheres)", pts.len()));
    g.bench_function("grid lookup + closest points + exclusions (Tool::contacts)", |bench| {
        let mut out = [MeshContact::NONE; MAX_CONTACTS_PER_TOOL];
        bench.iter(|| pts.iter().map(|p| tool.contacts(*p, RADIUS, &Pose::IDENTITY, &mut out)).sum::<usize>())
    });
    g.bench_function("parry BVH walk only (candidate triangles)", |bench| {
        bench.iter(|| {
            pts.iter()
                .map(|p| {
                    let box_ = Aabb::from_half_extents(Vector::new(p.x, p.y, p.z), Vector::splat(RADIUS));
                    pmesh.bvh().intersect_aabb(&box_).count()
                })
                .sum::<usize>()
        })
    });
    g.finish();

    let mut g = c.benchmark_group(format!("mesh build ({} triangles)", mesh.triangles.len()));
    g.bench_function("MeshTopology::build", |bench| bench.iter(|| MeshTopology::build(black_box(&mesh), 0.26)));
    g.bench_function("check_mesh", |bench| bench.iter(|| check_mesh(black_box(&mesh), false)));
    g.finish();
}

#[allow(missing_docs)]
mod harness {
    use super::*;
    criterion_group!(benches, bench);
}
use harness::benches;
criterion_main!(benches);
