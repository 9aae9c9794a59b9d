//! granmix-io's `.vti` maps read by VTK itself (Python's `vtk` package, `pip install vtk`) with
//! identical values, NaN included; and the files VTK re-saves from ours (ascii, inline binary
//! with UInt64 headers, raw appended) read back by our readers with identical values.

use glam::DVec3;
use granmix_contact::MaterialId;
use granmix_io::vti::{read_cell_map_vti, write_cell_map_vti};
use granmix_io::vtk::write_particles_vtu;
use granmix_io::vtu_read::read_particles_vtu;
use granmix_sim::{ParticleInit, ParticleSet};
use std::process::Command;

fn line<'a>(out: &'a str, key: &str) -> Vec<&'a str> {
    let l = out.lines().find(|l| l.starts_with(&format!("{key} "))).unwrap_or_else(|| panic!("no {key} in {out}"));
    l.split_whitespace().skip(1).collect()
}

fn floats(v: &[&str]) -> Vec<f64> {
    v.iter().map(|s| s.parse().unwrap()).collect()
}

#[test]
fn vtk_reads_our_files_and_we_read_what_vtk_writes() {
    let dir = std::env::temp_dir().join(format!("granmix-io-vtk-compat-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut p = ParticleSet::new();
    for i in 0..23 {
        let f = i as f64;
        p.push(ParticleInit {
            position: DVec3::new(0.01 * f.sin(), 0.1 / (f + 3.0), -f * 1e-3 / 7.0),
            velocity: DVec3::new(f.cos(), 0.0, -0.3 * f),
            omega: DVec3::ZERO,
            radius: 1e-3 + f * 1.1e-5,
            density: 2500.0,
            material: MaterialId((i % 2) as u16),
        });
    }
    let vtu = dir.join("p.vtu");
    write_particles_vtu(&vtu, &p).unwrap();
    let dims = [3, 4, 2];
    let n = 24;
    let conc: Vec<f64> = (0..n).map(|i| if i % 5 == 2 { f64::NAN } else { (i as f64 / 7.0).sqrt() }).collect();
    let mass: Vec<f64> = (0..n).map(|i| i as f64 * 1.5e-6).collect();
    let origin = [-0.03, 0.0125, 1e-3 / 3.0];
    let spacing = [0.02, 0.0125 / 3.0, 0.005];
    let vti = dir.join("m.vti");
    write_cell_map_vti(&vti, origin, spacing, dims, &[("conc", &conc), ("mass", &mass)]).unwrap();

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/vtk_compat.py");
    let out = Command::new("python3")
        .args([script, vtu.to_str().unwrap(), vti.to_str().unwrap(), dir.to_str().unwrap()])
        .output()
        .expect("python3 is needed for this test");
    assert!(
        out.status.success(),
        "VTK could not read or write the files (install VTK with `pip install vtk`): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();

    // VTK sees our .vti: point dimensions one more than cells, same grid, same bits.
    assert_eq!(line(&text, "dims"), ["4", "5", "3"]);
    assert_eq!(floats(&line(&text, "origin")), origin);
    assert_eq!(floats(&line(&text, "spacing")), spacing);
    assert_eq!(line(&text, "cells"), ["24", "arrays", "2"]);
    let vals = line(&text, "array");
    assert_eq!(vals[0], "conc");
    let got = floats(&vals[1..]);
    assert_eq!(
        got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        conc.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );

    // We read what VTK wrote, in every mode.
    for (mode, marker) in
        [("ascii", "format=\"ascii\""), ("binary64", "header_type=\"UInt64\""), ("appended", "format=\"appended\"")]
    {
        for ext in ["vtu", "vti"] {
            let raw = std::fs::read(dir.join(format!("{mode}.{ext}"))).unwrap();
            assert!(String::from_utf8_lossy(&raw).contains(marker), "{mode}.{ext} lacks {marker}");
        }
        let f = read_particles_vtu(&dir.join(format!("{mode}.vtu"))).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert_eq!(f.position, p.position, "{mode}");
        assert_eq!(f.velocity, p.velocity, "{mode}");
        assert_eq!(f.radius, p.radius, "{mode}");
        assert_eq!(f.id, p.id.iter().map(|i| i.0).collect::<Vec<_>>(), "{mode}");
        assert_eq!(f.species, p.material.iter().map(|m| m.0 as i32).collect::<Vec<_>>(), "{mode}");
        let m = read_cell_map_vti(&dir.join(format!("{mode}.vti"))).unwrap_or_else(|e| panic!("{mode}: {e}"));
        assert_eq!((m.origin, m.spacing, m.dims), (origin, spacing, dims), "{mode}");
        let c = m.field("conc").unwrap();
        assert!(c.iter().zip(&conc).all(|(a, b)| a.to_bits() == b.to_bits()), "{mode}: {c:?}");
        assert_eq!(m.field("mass").unwrap(), mass.as_slice(), "{mode}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
