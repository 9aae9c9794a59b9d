//! `cargo xtask geometry [--check]`: writes the generated mixer parts to `geometry/` as binary
//! STL (millimetres) and their pictures to `docs/img/`; `--check` fails when the committed STL
//! files differ from what the generator produces.

use crate::project_root;
use crate::render;
use glam::DVec3;
use granmix_io::stl::{write_binary, LengthUnit};
use granmix_tool::mixer;

pub fn run(check: bool) -> granmix::Result<()> {
    let root = project_root();
    let dir = root.join("geometry");
    let tmp = root.join("target/geometry-check");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
    let mut stale = Vec::new();
    let mut index = String::from("| file | part | triangles | closed |\n|---|---|---|---|\n");
    for (name, mesh, closed, what) in mixer::all_parts() {
        let file = format!("{name}.stl");
        let target = if check { tmp.join(&file) } else { dir.join(&file) };
        write_binary(&target, &mesh, LengthUnit::Mm)?;
        if check {
            let fresh = std::fs::read(&target).map_err(|e| e.to_string())?;
            let committed = std::fs::read(dir.join(&file)).unwrap_or_default();
            if fresh != committed {
                stale.push(file.clone());
            }
        } else {
            let img = render::render(&mesh, DVec3::new(-1.0, -1.4, -0.8), 480, 360, [0.55, 0.62, 0.72]);
            render::write_png(&root.join("docs/img").join(format!("{name}.png")), &img, 480, 360)?;
        }
        index.push_str(&format!(
            "| `geometry/{file}` | {what} | {} | {} |\n",
            mesh.triangles.len(),
            if closed { "yes" } else { "no (open sheet)" }
        ));
    }
    if check {
        if stale.is_empty() {
            println!("geometry: up to date");
            Ok(())
        } else {
            Err(format!("geometry/ is stale ({}); run `cargo xtask geometry` and commit the result", stale.join(", "))
                .into())
        }
    } else {
        // An assembly picture: chamber and bottom cone cut open towards the viewer, paddle and
        // U-shape deflector inside.
        let cut = |m: granmix_tool::TriMesh| {
            let keep: Vec<[u32; 3]> = (0..m.triangles.len())
                .filter(|&t| {
                    let c = m.corners(t);
                    ((c[0] + c[1] + c[2]) / 3.0).dot(DVec3::new(1.0, 1.4, 0.0)) < 0.0
                })
                .map(|t| m.triangles[t])
                .collect();
            granmix_tool::TriMesh { vertices: m.vertices, triangles: keep }
        };
        let mut asm = cut(mixer::chamber());
        for m in [cut(mixer::bottom_cone()), mixer::paddle(), mixer::deflector_u()] {
            asm.append(&m);
        }
        let img = render::render(&asm, DVec3::new(-1.0, -1.4, -0.5), 480, 480, [0.6, 0.65, 0.7]);
        render::write_png(&root.join("docs/img/assembly_pa_u.png"), &img, 480, 480)?;
        granmix_io::atomic::write(
            &root.join("geometry/INDEX.md"),
            format!("# Generated parts (units: mm)\n\n{index}"),
        )?;
        println!("geometry: wrote {} parts to geometry/ and pictures to docs/img/", mixer::all_parts().len());
        Ok(())
    }
}
