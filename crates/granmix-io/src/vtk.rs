//! VTK XML output that ParaView opens directly: particles as unstructured grids (`.vtu`), tool
//! meshes as poly data (`.vtp`) at their current pose, and `.pvd` time series. Data arrays are
//! binary (base64, little endian, UInt32 headers). Every file is written to a temporary name and
//! renamed, so a run killed during output never leaves a truncated file behind.

use glam::DVec3;
use granmix_sim::ParticleSet;
use granmix_tool::{Pose, TriMesh};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A file that could not be written or read (VTK files, and the pictures of [`crate::maps`]).
#[derive(Debug)]
pub struct VtkError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong (for reading: which array or element, and why).
    pub reason: String,
}

impl VtkError {
    pub(crate) fn new(path: &Path, reason: impl Into<String>) -> Self {
        Self { path: path.to_path_buf(), reason: reason.into() }
    }
}

impl std::fmt::Display for VtkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for VtkError {}

impl From<crate::atomic::AtomicWriteError> for VtkError {
    fn from(e: crate::atomic::AtomicWriteError) -> Self {
        VtkError::new(&e.path, format!("cannot write ({})", e.source))
    }
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Appends the standard (RFC 4648, padded) base64 encoding of `bytes` to `out`.
pub(crate) fn base64(bytes: &[u8], out: &mut String) {
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        out.push(B64[(n >> 18) as usize & 63] as char);
        out.push(B64[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 { B64[(n >> 6) as usize & 63] as char } else { '=' });
        out.push(if chunk.len() > 2 { B64[n as usize & 63] as char } else { '=' });
    }
}

/// Decodes standard base64, ignoring ASCII white space. Padding may also end any group of four
/// characters inside the text (VTK encodes the byte-count header and the data as separate blocks
/// when it writes some files), so concatenated padded blocks decode to their concatenated bytes.
pub(crate) fn base64_decode(text: &[u8]) -> Result<Vec<u8>, String> {
    fn value(c: u8) -> Option<u32> {
        match c {
            b'A'..=b'Z' => Some((c - b'A') as u32),
            b'a'..=b'z' => Some((c - b'a') as u32 + 26),
            b'0'..=b'9' => Some((c - b'0') as u32 + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut group = [0u8; 4];
    let mut len = 0;
    let chars = text.iter().copied().filter(|c| !c.is_ascii_whitespace());
    for (pos, c) in chars.enumerate() {
        group[len] = c;
        len += 1;
        if len < 4 {
            continue;
        }
        len = 0;
        let pads = group.iter().rev().take_while(|&&c| c == b'=').count();
        if pads > 2 {
            return Err(format!("invalid base64 padding near character {}", pos + 1));
        }
        let mut n = 0u32;
        for (k, &c) in group[..4 - pads].iter().enumerate() {
            let v = value(c)
                .ok_or_else(|| format!("invalid base64 character {:?} near character {}", c as char, pos + 1))?;
            n |= v << (18 - 6 * k);
        }
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pads]);
    }
    if len != 0 {
        return Err("base64 text length is not a multiple of 4".into());
    }
    Ok(out)
}

/// Escapes `&`, `<`, `>` and `"` for use in XML attribute values and text.
pub(crate) fn xml_escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            _ => s.push(c),
        }
    }
    s
}

/// One binary data array: `<DataArray>` with the UInt32 byte-count header, base64 encoded.
/// `name` is written as given (escape it with [`xml_escape`] if it comes from a user).
pub(crate) fn data_array(out: &mut String, vtk_type: &str, name: &str, components: usize, bytes: &[u8]) {
    let _ = write!(
        out,
        "<DataArray type=\"{vtk_type}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"binary\">"
    );
    let mut buf = (bytes.len() as u32).to_le_bytes().to_vec();
    buf.extend_from_slice(bytes);
    base64(&buf, out);
    out.push_str("</DataArray>\n");
}

/// Little-endian bytes of `v`.
pub(crate) fn f64s(v: impl Iterator<Item = f64>) -> Vec<u8> {
    v.flat_map(|x| x.to_le_bytes()).collect()
}

fn vec3s<'a>(v: impl Iterator<Item = &'a DVec3>) -> Vec<u8> {
    f64s(v.flat_map(|p| [p.x, p.y, p.z]))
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
    Ok(crate::atomic::write(path, s)?)
}

/// Size of the file [`write_particles_vtu`] writes for `n` particles [bytes], for disk estimates:
/// 105 bytes of arrays per particle, base64 encoded, and the XML around them.
pub fn particles_vtu_bytes(n: usize) -> u64 {
    (105 * n as u64 + 9 * 4).div_ceil(3) * 4 + 1200
}

/// Size of the file [`write_mesh_vtp`] writes for a mesh [bytes], for disk estimates.
pub fn mesh_vtp_bytes(vertices: usize, triangles: usize) -> u64 {
    (24 * vertices as u64 + 32 * triangles as u64 + 3 * 4).div_ceil(3) * 4 + 800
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
    Ok(crate::atomic::write(path, s)?)
}

/// Writes a `.pvd` collection of `(time [s], file name relative to the .pvd)` entries.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), VtkError> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t:.9e}\" part=\"0\" file=\"{}\"/>", xml_escape(file));
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    Ok(crate::atomic::write(path, s)?)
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
            assert_eq!(base64_decode(enc.as_bytes()).unwrap(), raw.as_bytes());
        }
    }

    #[test]
    fn base64_round_trips_every_length_and_accepts_padded_blocks_and_white_space() {
        let raw: Vec<u8> = (0..=255u8).rev().collect();
        for n in 0..raw.len() {
            let mut s = String::new();
            base64(&raw[..n], &mut s);
            assert_eq!(base64_decode(s.as_bytes()).unwrap(), &raw[..n], "length {n}");
        }
        // Two separately padded blocks, with line breaks, as VTK writes header and data.
        let (mut a, mut b) = (String::new(), String::new());
        base64(&[1, 2, 3, 4], &mut a);
        base64(&[5, 6], &mut b);
        let joined = format!("  {a}\n {b}\n");
        assert_eq!(base64_decode(joined.as_bytes()).unwrap(), [1, 2, 3, 4, 5, 6]);
        assert!(base64_decode(b"Zm9").is_err());
        assert!(base64_decode(b"Zm9*").is_err());
        assert!(base64_decode(b"Z===").is_err());
    }

    #[test]
    fn the_disk_estimates_match_the_files_written() {
        let dir = std::env::temp_dir().join(format!("granmix-io-size-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut p = ParticleSet::new();
        for k in 0..1000 {
            p.push(granmix_sim::ParticleInit {
                position: DVec3::new(k as f64 * 1e-3, 0.0, 0.0),
                velocity: DVec3::ZERO,
                omega: DVec3::ZERO,
                radius: 1e-3,
                density: 1500.0,
                material: granmix_contact::MaterialId(0),
            });
        }
        let path = dir.join("p.vtu");
        write_particles_vtu(&path, &p).unwrap();
        let written = std::fs::metadata(&path).unwrap().len() as f64;
        let estimate = particles_vtu_bytes(p.len()) as f64;
        assert!((estimate / written - 1.0).abs() < 0.05, "{estimate} against {written}");
        let mesh = granmix_tool::shapes::cylinder_vessel(0.06, 0.12, 36, true, false);
        let path = dir.join("m.vtp");
        write_mesh_vtp(&path, &mesh, &granmix_tool::Pose::IDENTITY).unwrap();
        let written = std::fs::metadata(&path).unwrap().len() as f64;
        let estimate = mesh_vtp_bytes(mesh.vertices.len(), mesh.triangles.len()) as f64;
        assert!((estimate / written - 1.0).abs() < 0.1, "{estimate} against {written}");
    }
}
