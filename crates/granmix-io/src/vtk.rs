//! VTK XML output that ParaView opens directly: particles as unstructured grids (`.vtu`), tool
//! meshes as poly data (`.vtp`) at their current pose, and `.pvd` time series. Data arrays are
//! binary (base64, little endian, UInt32 headers). Every file is written to a temporary name and
//! renamed, so a run killed during output never leaves a truncated file behind.

use glam::DVec3;
use granmix_sim::ParticleSet;
use granmix_tool::{Pose, TriMesh};
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file that could not be written.
#[derive(Debug)]
pub struct VtkError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub reason: String,
}

impl std::fmt::Display for VtkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: cannot write VTK output ({})", self.path.display(), self.reason)
    }
}

impl std::error::Error for VtkError {}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

fn base64(bytes: &[u8], out: &mut String) {
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        out.push(B64[(n >> 18) as usize & 63] as char);
        out.push(B64[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 { B64[(n >> 6) as usize & 63] as char } else { '=' });
        out.push(if chunk.len() > 2 { B64[n as usize & 63] as char } else { '=' });
    }
}

/// One binary data array: `<DataArray>` with the UInt32 byte-count header, base64 encoded.
fn data_array(out: &mut String, vtk_type: &str, name: &str, components: usize, bytes: &[u8]) {
    let _ = write!(
        out,
        "<DataArray type=\"{vtk_type}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"binary\">"
    );
    let mut buf = (bytes.len() as u32).to_le_bytes().to_vec();
    buf.extend_from_slice(bytes);
    base64(&buf, out);
    out.push_str("</DataArray>\n");
}

fn f64s(v: impl Iterator<Item = f64>) -> Vec<u8> {
    v.flat_map(|x| x.to_le_bytes()).collect()
}

fn vec3s<'a>(v: impl Iterator<Item = &'a DVec3>) -> Vec<u8> {
    f64s(v.flat_map(|p| [p.x, p.y, p.z]))
}

/// Writes `text` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), VtkError> {
    let err = |e: std::io::Error| VtkError { path: path.to_path_buf(), reason: e.to_string() };
    let mut tmp_name = path.as_os_str().to_owned();
    tmp_name.push(".tmp");
    let tmp = PathBuf::from(tmp_name);
    {
        let mut f = std::fs::File::create(&tmp).map_err(err)?;
        f.write_all(text.as_bytes()).map_err(err)?;
        f.sync_all().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(err)
}

/// Writes the particles as a VTK unstructured grid of vertices with point data `id`, `species`
/// (material index), `radius` [m], `velocity` [m/s] and `omega` [rad/s].
pub fn write_particles_vtu(path: &Path, p: &ParticleSet) -> Result<(), VtkError> {
    let n = p.len();
    let mut s = String::with_capacity(n * 200 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<UnstructuredGrid>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    s.push_str("<PointData Scalars=\"species\" Vectors=\"velocity\">\n");
    data_array(&mut s, "UInt32", "id", 1, &p.id.iter().flat_map(|i| i.0.to_le_bytes()).collect::<Vec<u8>>());
    data_array(
        &mut s,
        "Int32",
        "species",
        1,
        &p.material.iter().flat_map(|m| (m.0 as i32).to_le_bytes()).collect::<Vec<u8>>(),
    );
    data_array(&mut s, "Float64", "radius", 1, &f64s(p.radius.iter().copied()));
    data_array(&mut s, "Float64", "velocity", 3, &vec3s(p.velocity.iter()));
    data_array(&mut s, "Float64", "omega", 3, &vec3s(p.omega.iter()));
    s.push_str("</PointData>\n<Points>\n");
    data_array(&mut s, "Float64", "Points", 3, &vec3s(p.position.iter()));
    s.push_str("</Points>\n<Cells>\n");
    data_array(&mut s, "Int64", "connectivity", 1, &(0..n as i64).flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>());
    data_array(&mut s, "Int64", "offsets", 1, &(1..=n as i64).flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>());
    data_array(&mut s, "UInt8", "types", 1, &vec![1u8; n]);
    s.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, &s)
}

/// Writes a tool mesh at `pose` as VTK poly data.
pub fn write_mesh_vtp(path: &Path, mesh: &TriMesh, pose: &Pose) -> Result<(), VtkError> {
    let nv = mesh.vertices.len();
    let nt = mesh.triangles.len();
    let mut s = String::with_capacity(nv * 40 + nt * 40 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<PolyData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{nv}\" NumberOfPolys=\"{nt}\">");
    s.push_str("<Points>\n");
    let world: Vec<DVec3> = mesh.vertices.iter().map(|v| pose.to_world(*v)).collect();
    data_array(&mut s, "Float64", "Points", 3, &vec3s(world.iter()));
    s.push_str("</Points>\n<Polys>\n");
    data_array(
        &mut s,
        "Int64",
        "connectivity",
        1,
        &mesh.triangles.iter().flatten().flat_map(|&i| (i as i64).to_le_bytes()).collect::<Vec<u8>>(),
    );
    data_array(
        &mut s,
        "Int64",
        "offsets",
        1,
        &(1..=nt as i64).flat_map(|i| (3 * i).to_le_bytes()).collect::<Vec<u8>>(),
    );
    s.push_str("</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomic(path, &s)
}

/// Writes a `.pvd` collection of `(time [s], file name relative to the .pvd)` entries.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), VtkError> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t:.9e}\" part=\"0\" file=\"{file}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, &s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        for (raw, enc) in [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foobar", "Zm9vYmFy")] {
            let mut s = String::new();
            base64(raw.as_bytes(), &mut s);
            assert_eq!(s, enc);
        }
    }
}
