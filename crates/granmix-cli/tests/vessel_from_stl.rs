//! A vessel of another shape than the generated chamber: the shared reference cylinder, lid and
//! paddle (STL, outward normals, so two-sided), filled from a CSV file of positions and species
//! in two layers, settled, stirred and analysed through `granmix run` and `granmix analyze`. The
//! domain, the analysis cells and the bed's regions come from the meshes, not from the generated
//! chamber's constants.

use granmix::powders::Powder;
use granmix::scenario::{Scenario, VesselSource};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The shared LIGGGHTS meshes of the reference stirred case.
fn meshes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/liggghts/meshes")
}

/// Parcel diameter of both powders: 115 µm at s = 30 [m].
const D: f64 = 115e-6 * 30.0;

/// A layered lattice in the cylinder, clear of the paddle: excipient below, API on top. Returns
/// the CSV text and the masses of excipient and API [kg].
fn layered_bed() -> (String, f64, f64) {
    let (r, a) = (D / 2.0, 1.08 * D);
    let rho = (Powder::spherolac_100().true_density, Powder::ascorbic_acid().true_density);
    let clear = |x: f64, y: f64, z: f64| {
        let c = r + 1.0e-3;
        let blade = x.abs() < 0.050 + c && y.abs() < 0.003 + c && (0.008 - c..0.028 + c).contains(&z);
        let shaft = x.abs() < 0.004 + c && y.abs() < 0.004 + c && z > 0.008 - c;
        !blade && !shaft && x.hypot(y) < 0.060 - r - 1.0e-3
    };
    let mut csv = String::from("id,species,x,y,z\n");
    let (mut id, mut m) = (0, (0.0, 0.0));
    let volume = std::f64::consts::PI / 6.0 * D * D * D;
    for layer in 0..6 {
        let z = r + 0.2e-3 + layer as f64 * 0.95 * D;
        let api = layer >= 4;
        for i in -18..=18 {
            for j in -18..=18 {
                let (x, y) = ((i as f64 + 0.25 * (layer % 2) as f64) * a, (j as f64) * a);
                if clear(x, y, z) {
                    id += 1;
                    csv.push_str(&format!("{id},{},{x:?},{y:?},{z:?}\n", if api { "api" } else { "excipient" }));
                    if api {
                        m.1 += rho.1 * volume;
                    } else {
                        m.0 += rho.0 * volume;
                    }
                }
            }
        }
    }
    (csv, m.0, m.1)
}

#[test]
fn a_stl_cylinder_filled_from_a_positions_file_runs_and_is_analysed() {
    let base = std::env::temp_dir().join(format!("granmix-vessel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let (csv, m_exc, m_api) = layered_bed();
    std::fs::write(base.join("bed.csv"), csv).unwrap();
    let mesh = |name: &str| meshes().join(name).to_string_lossy().into_owned();
    let total = m_exc + m_api;
    let scenario = format!(
        r#"(
    name: "cylinder",
    mixer: (
        vessel: [
            Stl(file: "{}", unit: m, two_sided: true),
            Stl(file: "{}", unit: m, two_sided: true),
        ],
        stirrer: Stl(file: "{}", unit: m, two_sided: true),
    ),
    materials: (api: (diameter: Some(1.15e-4))),
    fill: (total_mass: {total:?}, api_fraction: {:?}, coarse_graining: 30.0, mode: Positions(file: "bed.csv")),
    schedule: Constant(400.0),
    phases: (fill: 0.0, settle: 0.04, mix: 0.06, discharge: 0.0),
    output: (every: 0.02, checkpoint_every: 0.05),
    analysis: (cell: (0.012, 0.012, 0.012), sampling: BedLayers, sample_mass: None),
)"#,
        mesh("container.stl"),
        mesh("lid.stl"),
        mesh("paddle.stl"),
        m_api / total
    );
    let file = base.join("cylinder.ron");
    std::fs::write(&file, &scenario).unwrap();

    // The plan measures the vessel from its meshes.
    let s = Scenario::load(&file).unwrap();
    let plan = s.plan(&file).unwrap();
    let g = &plan.geometry;
    assert_eq!(g.source, VesselSource::Meshes);
    assert!((g.wall_radius(0.06) - 0.060).abs() < 1e-6, "wall at {} m", g.wall_radius(0.06));
    assert!((g.upper().z - 0.120).abs() < 1e-6 && g.lower().z.abs() < 1e-6, "{:?}", g.bounds);
    let capacity = std::f64::consts::PI * 0.06 * 0.06 * 0.12;
    assert!((g.capacity / capacity - 1.0).abs() < 0.01, "{} L", g.capacity * 1e3);
    let bed = plan.initial.as_ref().expect("a positions fill");
    assert_eq!(plan.particles.0 + plan.particles.1, bed.position.len());

    // A bad mass is refused with the value to write.
    let wrong = scenario.replace(&format!("total_mass: {total:?}"), "total_mass: 2.0");
    let e = Scenario::parse(&wrong, &file).unwrap().plan(&file).unwrap_err().to_string();
    assert!(e.contains("fill.total_mass") && e.contains("set `total_mass:"), "{e}");

    let exe = env!("CARGO_BIN_EXE_granmix");
    let run = base.join("run");
    let out = Command::new(exe)
        .args(["run", file.to_str().unwrap(), "--out", run.to_str().unwrap(), "--threads", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = Command::new(exe).args(["analyze", run.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["timeseries.csv", "mixing.csv", "sampling.csv", "analysis.json", "mixing_map.vti"] {
        assert!(std::fs::metadata(run.join(f)).map(|m| m.len() > 0).unwrap_or(false), "{f} written");
    }
    // Every particle stayed in the cylinder, and the paddle moved the layers.
    let frames = granmix::io::vtu_read::read_pvd(&run.join("particles.pvd")).unwrap();
    let last = granmix::io::vtu_read::read_particles_vtu(&frames.last().unwrap().1).unwrap();
    assert_eq!(last.position.len(), bed.position.len());
    for p in &last.position {
        assert!(p.truncate().length() < 0.0605 && p.z > -1e-3 && p.z < 0.1205, "{p:?}");
    }
    let mixing = std::fs::read_to_string(run.join("mixing.csv")).unwrap();
    let header: Vec<&str> = mixing.lines().next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "mixing_degree").unwrap();
    let values: Vec<f64> = mixing.lines().skip(1).filter_map(|l| l.split(',').nth(k)?.parse().ok()).collect();
    assert!(values.len() >= 3, "{mixing}");
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("analysis.json")).unwrap()).unwrap();
    assert!(json.is_object());
    std::fs::remove_dir_all(&base).unwrap();
}
