//! STL meshes: reading (ASCII or binary) into a welded [`TriMesh`] in metres, checks on load,
//! and atomic binary writing.

use glam::DVec3;
use granmix_tool::{check_mesh, MeshIssue, TriMesh};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Length unit an STL file is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Metres.
    M,
    /// Centimetres.
    Cm,
    /// Millimetres (the usual CAD export).
    Mm,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Cm => 1e-2,
            LengthUnit::Mm => 1e-3,
        }
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LengthUnit::M => "m",
            LengthUnit::Cm => "cm",
            LengthUnit::Mm => "mm",
        })
    }
}

/// Why an STL file could not be used.
#[derive(Debug)]
pub enum StlError {
    /// The file could not be opened or parsed.
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The mesh fails a check that would make the simulation wrong.
    Invalid {
        /// The file.
        path: PathBuf,
        /// The problems (at most the first 10 are kept).
        issues: Vec<MeshIssue>,
        /// Total number of problems.
        count: usize,
    },
    /// The mesh reads, but cannot be used as the part it is meant to be (empty, inside out).
    Unusable {
        /// The file.
        path: PathBuf,
        /// What is wrong and how to fix it.
        reason: String,
    },
    /// Writing failed.
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

impl fmt::Display for StlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StlError::Read { path, reason } => {
                write!(
                    f,
                    "{}: cannot read STL ({reason}); check that the path is right and the file is STL",
                    path.display()
                )
            }
            StlError::Invalid { path, issues, count } => {
                write!(f, "{}: the mesh has {count} problem(s):", path.display())?;
                for i in issues {
                    write!(f, "\n  - {i}")?;
                }
                write!(f, "\n  Repair the part in CAD (or a mesh tool) and export it again.")
            }
            StlError::Unusable { path, reason } => write!(f, "{}: {reason}", path.display()),
            StlError::Write { path, reason } => write!(f, "{}: cannot write STL ({reason})", path.display()),
        }
    }
}

impl std::error::Error for StlError {}

/// What must hold for a loaded part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartRequirements {
    /// The part must be closed (a solid blade); a container open at the top is not.
    pub closed: bool,
}

/// A loaded, checked part.
#[derive(Debug, Clone)]
pub struct LoadedPart {
    /// The mesh in metres.
    pub mesh: TriMesh,
    /// Non-fatal findings (dropped degenerate triangles, a suspicious unit).
    pub warnings: Vec<String>,
}

/// Why the bytes of a file that should be STL cannot be read, in words a user can act on: an empty
/// file, a text file that is not ASCII STL, a binary file shorter than its header says, or a
/// header whose triangle count cannot be right. `None` when the bytes look like STL.
pub fn diagnose_stl_bytes(bytes: &[u8]) -> Option<String> {
    const HEADER: usize = 84;
    const FACET: u64 = 50;
    if bytes.is_empty() {
        return Some("the file is empty (0 bytes); export the part again".into());
    }
    let len = bytes.len() as u64;
    let binary_count = (bytes.len() >= HEADER).then(|| u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes")));
    // A binary file whose size matches its count is binary, even if its header starts with `solid`.
    if binary_count.is_some_and(|n| HEADER as u64 + FACET * n as u64 == len) {
        return None;
    }
    let start = bytes.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(bytes.len());
    let head = &bytes[start..bytes.len().min(start + 5)];
    let printable = bytes.iter().take(4096).all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace() || b >= 0x80);
    if head.eq_ignore_ascii_case(b"solid") && printable {
        return None; // ASCII STL: the parser names the line that is wrong
    }
    if printable {
        return Some(
            "it is a text file but not ASCII STL (which starts with `solid` and lists `facet` blocks); export the \
             part as STL"
                .into(),
        );
    }
    match binary_count {
        None => Some(format!(
            "it is {len} bytes long, shorter than the {HEADER}-byte header of a binary STL: the file is truncated"
        )),
        Some(n) => {
            let expected = HEADER as u64 + FACET * n as u64;
            let held = (len - HEADER as u64) / FACET;
            if expected > len && n as u64 > 16 * held.max(1) {
                Some(format!(
                    "its header claims {n} triangles ({:.1} MB) but the file holds {len} bytes ({held} triangles): the \
                     header is corrupt; export the part again",
                    expected as f64 / 1e6
                ))
            } else if expected > len {
                Some(format!(
                    "the file is truncated: it holds {held} of the {n} triangles its header announces ({len} of \
                     {expected} bytes); copy or export it again"
                ))
            } else {
                Some(format!(
                    "its header announces {n} triangles ({expected} bytes) but the file is {len} bytes long; export the \
                     part again"
                ))
            }
        }
    }
}

/// Reads an STL file (ASCII or binary) as a triangle soup in metres.
pub fn read_soup(path: &Path, unit: LengthUnit) -> Result<Vec<[DVec3; 3]>, StlError> {
    let read = |reason: String| StlError::Read { path: path.to_path_buf(), reason };
    let bytes = std::fs::read(path).map_err(|e| read(e.to_string()))?;
    if let Some(reason) = diagnose_stl_bytes(&bytes) {
        return Err(read(reason));
    }
    let mut reader = std::io::Cursor::new(bytes);
    let stl = stl_io::create_stl_reader(&mut reader).map_err(|e| read(e.to_string()))?;
    let s = unit.metres();
    let mut soup = Vec::new();
    for t in stl {
        let t = t.map_err(|e| read(e.to_string()))?;
        let v = |k: usize| DVec3::new(t.vertices[k][0] as f64, t.vertices[k][1] as f64, t.vertices[k][2] as f64) * s;
        let tri = [v(0), v(1), v(2)];
        if !tri.iter().all(|p| p.is_finite()) {
            return Err(read(format!("triangle {} has a vertex that is not a finite number", soup.len())));
        }
        soup.push(tri);
    }
    if soup.is_empty() {
        return Err(read("the file holds no triangles".into()));
    }
    Ok(soup)
}

/// Reads and checks a part: vertices are welded (tolerance 1e-7 of the part size), degenerate
/// triangles dropped with a warning, a bounding box that looks like the wrong unit warned about,
/// and open edges (when the part must be closed), non-manifold edges and inconsistent winding
/// refused.
pub fn load_part(path: &Path, unit: LengthUnit, req: PartRequirements) -> Result<LoadedPart, StlError> {
    let soup = read_soup(path, unit)?;
    let (lo, hi) = soup
        .iter()
        .flatten()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), v| (a.min(*v), b.max(*v)));
    let size = (hi - lo).length();
    let mut mesh = TriMesh::from_triangle_soup(&soup, 1e-7 * size.max(f64::MIN_POSITIVE));
    let mut warnings = Vec::new();
    if let Some(w) = unit_warning(size, unit) {
        warnings.push(format!("{}: {w}", path.display()));
    }
    let degenerate: Vec<usize> = check_mesh(&mesh, false)
        .iter()
        .filter_map(|i| if let MeshIssue::Degenerate { triangle } = i { Some(*triangle) } else { None })
        .collect();
    if !degenerate.is_empty() {
        warnings.push(format!("{}: dropped {} degenerate triangle(s) of zero area", path.display(), degenerate.len()));
        let mut k = 0;
        mesh.triangles.retain(|_| {
            let keep = degenerate.binary_search(&k).is_err();
            k += 1;
            keep
        });
    }
    if mesh.triangles.is_empty() {
        return Err(StlError::Unusable {
            path: path.to_path_buf(),
            reason: format!(
                "all {} triangles are degenerate (zero area after welding at 1e-7 of the part size): the part is \
                 empty; export it again with its real geometry (check the unit and the export resolution)",
                degenerate.len()
            ),
        });
    }
    let issues = check_mesh(&mesh, req.closed);
    if !issues.is_empty() {
        let count = issues.len();
        return Err(StlError::Invalid {
            path: path.to_path_buf(),
            issues: issues.into_iter().take(10).collect(),
            count,
        });
    }
    // A closed solid's triangles are wound counter-clockwise seen from outside (normals out, to
    // the powder); wound the other way it pushes particles into itself.
    let volume = mesh.signed_volume();
    if req.closed && volume < 0.0 {
        return Err(StlError::Unusable {
            path: path.to_path_buf(),
            reason: format!(
                "the part is inside out: its normals point inward (signed volume {:.4} L), so particles would be pushed \
                 into the solid. Flip the normals (reverse the triangles' vertex order) in CAD or a mesh tool and \
                 export it again",
                volume * 1e3
            ),
        });
    }
    if req.closed && volume == 0.0 {
        return Err(StlError::Unusable {
            path: path.to_path_buf(),
            reason: "the closed part encloses no volume; export it again with its real geometry".into(),
        });
    }
    Ok(LoadedPart { mesh, warnings })
}

/// A warning when a part's size [m] after conversion from `unit` looks like the wrong unit for
/// lab or production mixer equipment (1 mm to 10 m).
pub fn unit_warning(size: f64, unit: LengthUnit) -> Option<String> {
    if size > 10.0 {
        Some(format!(
            "the part is {size:.1} m across when read in {unit}; is the file in millimetres? Set its unit to \"mm\"."
        ))
    } else if size < 1e-3 {
        Some(format!(
            "the part is {:.3} mm across when read in {unit}; is the file in metres? Set its unit to \"m\".",
            size * 1e3
        ))
    } else {
        None
    }
}

/// Writes `mesh` (metres) as binary STL, atomically ([`crate::atomic`]), so that a crash never
/// leaves a truncated file.
pub fn write_binary(path: &Path, mesh: &TriMesh, unit: LengthUnit) -> Result<(), StlError> {
    let s = 1.0 / unit.metres();
    let tris: Vec<stl_io::Triangle> = (0..mesh.triangles.len())
        .map(|t| {
            let c = mesh.corners(t);
            let n = mesh.area_normal(t).normalize_or_zero();
            let v = |p: DVec3| stl_io::Vertex::new([(p.x * s) as f32, (p.y * s) as f32, (p.z * s) as f32]);
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: [v(c[0]), v(c[1]), v(c[2])],
            }
        })
        .collect();
    crate::atomic::write_with(path, |w| stl_io::write_stl(w, tris.iter()))
        .map_err(|e| StlError::Write { path: e.path, reason: e.source.to_string() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use granmix_tool::shapes;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granmix-io-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn binary_round_trip_in_millimetres() {
        let d = tmp("rt");
        let m = shapes::cylinder_vessel(0.06, 0.12, 36, true, false);
        let p = d.join("vessel.stl");
        write_binary(&p, &m, LengthUnit::Mm).unwrap();
        let back = load_part(&p, LengthUnit::Mm, PartRequirements { closed: false }).unwrap();
        assert!(back.warnings.is_empty(), "{:?}", back.warnings);
        assert_eq!(back.mesh.triangles.len(), m.triangles.len());
        assert_eq!(back.mesh.vertices.len(), m.vertices.len());
        assert!((back.mesh.signed_volume() - m.signed_volume()).abs() < 1e-9);
        // The same file read as metres is 1000 times too big, and says so.
        let wrong = load_part(&p, LengthUnit::M, PartRequirements { closed: false }).unwrap();
        assert!(wrong.warnings.iter().any(|w| w.contains("millimetres")), "{:?}", wrong.warnings);
    }

    #[test]
    fn ascii_is_read_and_bad_parts_are_refused_with_the_file_name() {
        let d = tmp("ascii");
        let p = d.join("tri.stl");
        std::fs::write(
            &p,
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\nendsolid t\n",
        )
        .unwrap();
        let ok = load_part(&p, LengthUnit::Mm, PartRequirements { closed: false }).unwrap();
        assert_eq!(ok.mesh.triangles.len(), 1);
        let err = load_part(&p, LengthUnit::Mm, PartRequirements { closed: true }).unwrap_err().to_string();
        assert!(err.contains("tri.stl") && err.contains("not closed"), "{err}");
        let missing = load_part(&d.join("nope.stl"), LengthUnit::Mm, PartRequirements { closed: false }).unwrap_err();
        assert!(missing.to_string().contains("nope.stl"));
    }
}
