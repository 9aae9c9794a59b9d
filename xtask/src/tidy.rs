//! `cargo xtask tidy`: repository policy as code.
//!
//! * Dependency direction: physics kernel crates depend only on each other and on the allowed
//!   numeric crates, never on I/O, CLI or serialisation-format crates.
//! * Kernel sources never open files, print, read the environment or parse a command line.

use crate::project_root;
use std::path::Path;

/// Kernel crates and the workspace crates each may depend on (the arrow points down).
const KERNELS: &[(&str, &[&str])] = &[
    ("granmix-contact", &[]),
    ("granmix-grid", &[]),
    ("granmix-tool", &["granmix-contact"]),
    ("granmix-mixing", &[]),
    ("granmix-sim", &["granmix-contact", "granmix-grid", "granmix-tool"]),
];

/// External crates a kernel may use.
// `statrs` is numerics only (distributions and special functions), no I/O. `parry3d-f64` is
// geometry (the tool meshes' half-edge topology and pseudo-normals); the workspace builds it
// without its `wavefront` feature, so it brings no file format.
const ALLOWED_EXTERNAL: &[&str] = &["glam", "rayon", "serde", "statrs", "wide", "parry3d-f64", "criterion", "proptest"];

/// Calls a kernel source must not contain.
const FORBIDDEN: &[&str] = &["std::fs", "File::", "println!", "eprintln!", "std::env", "std::process", "print!("];

pub fn run() -> granmix::Result<()> {
    let root = project_root();
    let mut problems = Vec::new();
    for (name, allowed) in KERNELS {
        let dir = root.join("crates").join(name);
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).map_err(|e| format!("{name}: {e}"))?;
        let mut section = String::new();
        for line in manifest.lines() {
            let t = line.trim();
            if t.starts_with('[') {
                section = t.to_string();
                continue;
            }
            if !section.contains("dependencies") || t.is_empty() || t.starts_with('#') {
                continue;
            }
            let dep = t.split(['=', '.', ' ']).next().unwrap_or("").trim();
            let ok = if dep.starts_with("granmix-") { allowed.contains(&dep) } else { ALLOWED_EXTERNAL.contains(&dep) };
            if !ok {
                problems.push(format!(
                    "crates/{name}/Cargo.toml: `{dep}` is not an allowed dependency of a kernel crate (see ARCHITECTURE.md)"
                ));
            }
        }
        scan(&dir.join("src"), &mut problems)?;
    }
    if problems.is_empty() {
        println!("tidy: ok");
        Ok(())
    } else {
        for p in &problems {
            eprintln!("{p}");
        }
        Err(format!("{} policy violation(s)", problems.len()).into())
    }
}

fn scan(dir: &Path, problems: &mut Vec<String>) -> granmix::Result<()> {
    for entry in std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| e.to_string())?.path();
        if path.is_dir() {
            scan(&path, problems)?;
        } else if path.extension().is_some_and(|e| e == "rs") {
            let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            for (k, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                for f in FORBIDDEN {
                    if code.contains(f) {
                        problems.push(format!("{}:{}: `{f}` in a physics kernel", path.display(), k + 1));
                    }
                }
            }
        }
    }
    Ok(())
}
