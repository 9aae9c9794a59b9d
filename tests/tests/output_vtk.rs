//! VTK output read back by VTK itself (Python's `vtk` package, installed by `.ci/run`) with
//! identical values.

use glam::DVec3;
use granmix_io::vtk::{write_mesh_vtp, write_particles_vtu, write_pvd};
use granmix_sim::{settle, Pipeline};
use granmix_tool::{shapes, Motion, SpeedSchedule};
use std::process::Command;

fn values(out: &str, name: &str) -> Vec<f64> {
    let line = out.lines().find(|l| l.starts_with(&format!("{name} "))).unwrap_or_else(|| panic!("no {name} in {out}"));
    line.split_whitespace().skip(1).map(|v| v.parse().unwrap()).collect()
}

#[test]
fn vtk_reads_back_exactly_what_granmix_wrote() {
    let (mut w, params) = settle::settle_case(3, true);
    Pipeline::new().run(&mut w, &params, 300).unwrap();
    let dir = std::env::temp_dir().join(format!("granmix-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (vtu, vtp, pvd) = (dir.join("particles_0001.vtu"), dir.join("paddle_0001.vtp"), dir.join("run.pvd"));
    write_particles_vtu(&vtu, &w.particles).unwrap();
    let mesh = shapes::paddle(0.02, 0.004, 0.0, 0.01, 0.003, 0.05);
    let motion = Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: SpeedSchedule::constant(400.0) };
    let pose = motion.pose(0.01);
    write_mesh_vtp(&vtp, &mesh, &pose).unwrap();
    write_pvd(&pvd, &[(w.time, "particles_0001.vtu".into())]).unwrap();

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/read_vtk.py");
    let out = Command::new("python3")
        .args([script, vtu.to_str().unwrap(), vtp.to_str().unwrap(), pvd.to_str().unwrap()])
        .output();
    let out = out.expect("python3 is needed for this test");
    assert!(
        out.status.success(),
        "VTK could not read the files (install VTK with `pip install vtk`): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let n = w.particles.len();
    assert!(text.contains(&format!("points {n} cells {n}")), "{text}");
    let pts = values(&text, "Points");
    let vel = values(&text, "velocity");
    let p = &w.particles;
    for i in 0..n {
        assert_eq!([pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]], p.position[i].to_array());
        assert_eq!([vel[3 * i], vel[3 * i + 1], vel[3 * i + 2]], p.velocity[i].to_array());
    }
    assert_eq!(values(&text, "radius"), p.radius);
    assert_eq!(values(&text, "id"), p.id.iter().map(|i| i.0 as f64).collect::<Vec<_>>());
    assert_eq!(values(&text, "species"), p.material.iter().map(|m| m.0 as f64).collect::<Vec<_>>());
    let om = values(&text, "omega");
    assert_eq!(om.len(), 3 * n);
    assert!(text.contains(&format!("mesh {} {}", mesh.vertices.len(), mesh.triangles.len())), "{text}");
    let mp = values(&text, "MeshPoints");
    for (k, v) in mesh.vertices.iter().enumerate() {
        assert_eq!([mp[3 * k], mp[3 * k + 1], mp[3 * k + 2]], pose.to_world(*v).to_array());
    }
    assert!(text.contains("pvd particles_0001.vtu"), "{text}");
    // No temporary file is left behind.
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp")));
}
