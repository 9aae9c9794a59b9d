//! Reading VTK XML files back: the particle files of [`crate::vtk::write_particles_vtu`]
//! (`.vtu`) and `.pvd` time series, for post-processing without re-running a case.
//!
//! Data arrays may be inline `binary` (base64 with a UInt32 or UInt64 byte-count header, as
//! granmix and VTK write them), `ascii` (as ParaView saves with "Data Mode: Ascii"), or
//! `appended` raw binary (ParaView's default "Data Mode: Appended" with "Encode Appended Data"
//! off). Compressed files are refused with a message saying how to save them uncompressed.
//! Arrays are found by their `Name` attribute; any integer or floating-point VTK type is accepted
//! where the value fits the field.

use crate::vtk::{base64_decode, VtkError};
use crate::xml::{self, Element};
use glam::DVec3;
use std::path::{Path, PathBuf};

/// The particle data of one `.vtu` file, one entry per particle in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleFrame {
    /// Centre position [m] (the `Points`).
    pub position: Vec<DVec3>,
    /// Radius [m] (point data `radius`).
    pub radius: Vec<f64>,
    /// Species, the material index [-] (point data `species`).
    pub species: Vec<i32>,
    /// Persistent particle identity [-] (point data `id`).
    pub id: Vec<u32>,
    /// Velocity [m/s] (point data `velocity`).
    pub velocity: Vec<DVec3>,
}

impl ParticleFrame {
    /// Number of particles [-].
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Values of one decoded data array, integers kept exact.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Numbers {
    /// Float32 or Float64 values.
    Float(Vec<f64>),
    /// Values of any integer type.
    Int(Vec<i128>),
}

impl Numbers {
    pub(crate) fn len(&self) -> usize {
        match self {
            Numbers::Float(v) => v.len(),
            Numbers::Int(v) => v.len(),
        }
    }

    /// All values as f64 (integers beyond 2^53 are rounded).
    pub(crate) fn into_f64(self) -> Vec<f64> {
        match self {
            Numbers::Float(v) => v,
            Numbers::Int(v) => v.into_iter().map(|x| x as f64).collect(),
        }
    }

    /// All values as integers of type `T`; fails on a value that is out of range or not whole.
    fn into_ints<T: TryFrom<i128>>(self) -> Result<Vec<T>, String> {
        let bad = |k: usize, v: String| format!("value {v} at index {k} does not fit {}", std::any::type_name::<T>());
        match self {
            Numbers::Int(v) => {
                v.into_iter().enumerate().map(|(k, x)| T::try_from(x).map_err(|_| bad(k, x.to_string()))).collect()
            }
            Numbers::Float(v) => v
                .into_iter()
                .enumerate()
                .map(|(k, x)| {
                    if x.fract() == 0.0 && x.abs() < 1e30 {
                        T::try_from(x as i128).map_err(|_| bad(k, x.to_string()))
                    } else {
                        Err(bad(k, x.to_string()))
                    }
                })
                .collect(),
        }
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Float,
    Signed,
    Unsigned,
}

fn scalar_type(name: &str) -> Option<(usize, Kind)> {
    Some(match name {
        "Int8" | "Char" => (1, Kind::Signed),
        "UInt8" | "UnsignedChar" => (1, Kind::Unsigned),
        "Int16" | "Short" => (2, Kind::Signed),
        "UInt16" | "UnsignedShort" => (2, Kind::Unsigned),
        "Int32" | "Int" => (4, Kind::Signed),
        "UInt32" | "UnsignedInt" => (4, Kind::Unsigned),
        "Int64" | "Long" | "LongLong" | "IdType" => (8, Kind::Signed),
        "UInt64" | "UnsignedLong" | "UnsignedLongLong" => (8, Kind::Unsigned),
        "Float32" | "Float" => (4, Kind::Float),
        "Float64" | "Double" => (8, Kind::Float),
        _ => return None,
    })
}

/// A VTK XML file read into memory and parsed.
pub(crate) struct VtkDoc {
    src: Vec<u8>,
    /// The `<VTKFile>` element.
    pub root: Element,
    header_bytes: usize,
    big_endian: bool,
    compressor: Option<String>,
    /// Byte range after the `_` marker of `<AppendedData>`, and whether it is base64.
    appended: Option<(std::ops::Range<usize>, bool)>,
}

impl VtkDoc {
    /// Reads and parses `path`, checking that it is a `<VTKFile>`.
    pub(crate) fn load(path: &Path) -> Result<Self, VtkError> {
        let src = std::fs::read(path).map_err(|e| VtkError::new(path, format!("cannot read ({e})")))?;
        let root = xml::parse(&src).map_err(|e| VtkError::new(path, format!("not a readable XML file: {e}")))?;
        if root.name != "VTKFile" {
            return Err(VtkError::new(path, format!("not a VTK XML file (root element <{}>)", root.name)));
        }
        let header_bytes = match root.attr("header_type").unwrap_or("UInt32") {
            "UInt32" => 4,
            "UInt64" => 8,
            other => return Err(VtkError::new(path, format!("unsupported header_type \"{other}\""))),
        };
        let big_endian = match root.attr("byte_order").unwrap_or("LittleEndian") {
            "LittleEndian" => false,
            "BigEndian" => true,
            other => return Err(VtkError::new(path, format!("unknown byte_order \"{other}\""))),
        };
        let compressor = root.attr("compressor").filter(|c| !c.is_empty()).map(str::to_string);
        let appended = match root.child("AppendedData") {
            None => None,
            Some(ad) => {
                let base64 = match ad.attr("encoding").unwrap_or("raw") {
                    "raw" => false,
                    "base64" => true,
                    other => return Err(VtkError::new(path, format!("unknown AppendedData encoding \"{other}\""))),
                };
                let body = &src[ad.content.clone()];
                let underscore = body
                    .iter()
                    .position(|&b| b == b'_')
                    .ok_or_else(|| VtkError::new(path, "<AppendedData> has no '_' marker"))?;
                Some((ad.content.start + underscore + 1..ad.content.end, base64))
            }
        };
        Ok(Self { src, root, header_bytes, big_endian, compressor, appended })
    }

    fn header(&self, bytes: &[u8]) -> Result<usize, String> {
        let h = bytes.get(..self.header_bytes).ok_or("data shorter than its byte-count header")?;
        let n = if self.header_bytes == 4 {
            let b = [h[0], h[1], h[2], h[3]];
            (if self.big_endian { u32::from_be_bytes(b) } else { u32::from_le_bytes(b) }) as u64
        } else {
            let b = [h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7]];
            if self.big_endian {
                u64::from_be_bytes(b)
            } else {
                u64::from_le_bytes(b)
            }
        };
        usize::try_from(n).map_err(|_| format!("byte count {n} is too large"))
    }

    /// Decodes the `<DataArray>` `el`; returns its values and number of components.
    pub(crate) fn decode(&self, el: &Element) -> Result<(Numbers, usize), String> {
        let type_name = el.attr("type").ok_or("no type attribute")?;
        let (size, kind) = scalar_type(type_name).ok_or_else(|| format!("unsupported type \"{type_name}\""))?;
        let components = match el.attr("NumberOfComponents") {
            None => 1,
            Some(c) => c
                .trim()
                .parse::<usize>()
                .ok()
                .filter(|&c| c > 0)
                .ok_or_else(|| format!("bad NumberOfComponents \"{c}\""))?,
        };
        let format = el.attr("format").unwrap_or("ascii");
        if format != "ascii" && self.compressor.is_some() {
            return Err(format!(
                "the file is compressed ({}), which is not supported; save it uncompressed \
                 (ParaView: Compressor Type None) or as ascii",
                self.compressor.as_deref().unwrap_or_default()
            ));
        }
        let values = match format {
            "ascii" => {
                let raw = el.text(&self.src);
                let text = std::str::from_utf8(&raw).map_err(|_| "ascii data is not UTF-8")?;
                let tokens = text.split_ascii_whitespace().enumerate();
                if kind == Kind::Float {
                    let v: Result<Vec<f64>, String> = tokens
                        .map(|(k, t)| t.parse::<f64>().map_err(|_| format!("value {k} \"{t}\" is not a number")))
                        .collect();
                    Numbers::Float(v?)
                } else {
                    let v: Result<Vec<i128>, String> = tokens
                        .map(|(k, t)| t.parse::<i128>().map_err(|_| format!("value {k} \"{t}\" is not an integer")))
                        .collect();
                    Numbers::Int(v?)
                }
            }
            "binary" => {
                let bytes = base64_decode(&el.text(&self.src)).map_err(|e| format!("broken base64 data: {e}"))?;
                let count = self.header(&bytes)?;
                let data = bytes.get(self.header_bytes..self.header_bytes.saturating_add(count)).ok_or_else(|| {
                    format!("header says {count} bytes, but only {} follow", bytes.len() - self.header_bytes)
                })?;
                self.numbers(data, size, kind)?
            }
            "appended" => {
                let (range, base64) =
                    self.appended.clone().ok_or("format is appended, but there is no <AppendedData>")?;
                if base64 {
                    return Err("base64-encoded appended data is not supported; save with \
                                \"Encode Appended Data\" off, or inline binary, or ascii"
                        .into());
                }
                let offset = el
                    .attr("offset")
                    .and_then(|o| o.trim().parse::<usize>().ok())
                    .ok_or("appended array without a valid offset attribute")?;
                let block = self.src[range].get(offset..).ok_or_else(|| format!("offset {offset} is past the data"))?;
                let count = self.header(block)?;
                let data = block
                    .get(self.header_bytes..self.header_bytes.saturating_add(count))
                    .ok_or_else(|| format!("header says {count} bytes, but the appended data ends first"))?;
                self.numbers(data, size, kind)?
            }
            other => return Err(format!("unknown format \"{other}\"")),
        };
        if values.len() % components != 0 {
            return Err(format!("{} values are not a whole number of {components}-component tuples", values.len()));
        }
        Ok((values, components))
    }

    fn numbers(&self, data: &[u8], size: usize, kind: Kind) -> Result<Numbers, String> {
        if !data.chunks_exact(size).remainder().is_empty() {
            return Err(format!("{} bytes are not a whole number of {size}-byte values", data.len()));
        }
        let big = self.big_endian;
        // The value's bytes in little-endian order, zero-extended to 8 bytes.
        let word = |c: &[u8]| {
            let mut buf = [0u8; 8];
            for (k, &b) in c.iter().enumerate() {
                buf[if big { size - 1 - k } else { k }] = b;
            }
            buf
        };
        let chunks = data.chunks_exact(size);
        Ok(match (kind, size) {
            (Kind::Float, 4) => {
                Numbers::Float(chunks.map(|c| f32::from_bits(u64::from_le_bytes(word(c)) as u32) as f64).collect())
            }
            (Kind::Float, _) => Numbers::Float(chunks.map(|c| f64::from_le_bytes(word(c))).collect()),
            (Kind::Unsigned, _) => Numbers::Int(chunks.map(|c| u64::from_le_bytes(word(c)) as i128).collect()),
            (Kind::Signed, _) => Numbers::Int(
                chunks
                    .map(|c| {
                        // Sign-extend from `size` bytes.
                        let shift = 64 - 8 * size as u32;
                        ((u64::from_le_bytes(word(c)) << shift) as i64 >> shift) as i128
                    })
                    .collect(),
            ),
        })
    }
}

/// The `<DataArray>` child of `parent` whose `Name` is `name`.
pub(crate) fn named_array<'a>(parent: &'a Element, name: &str) -> Option<&'a Element> {
    parent.children_named("DataArray").find(|a| a.attr("Name") == Some(name))
}

fn vec3s(v: Vec<f64>) -> Vec<DVec3> {
    v.chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect()
}

/// Reads a particle file written by [`crate::vtk::write_particles_vtu`] (or saved by ParaView
/// from one): positions [m], `radius` [m], `species`, `id` and `velocity` [m/s]. Files with
/// several pieces are concatenated in piece order. Errors name the file and the missing or
/// broken array.
pub fn read_particles_vtu(path: &Path) -> Result<ParticleFrame, VtkError> {
    let doc = VtkDoc::load(path)?;
    if let Some(t) = doc.root.attr("type").filter(|&t| t != "UnstructuredGrid") {
        return Err(VtkError::new(path, format!("a VTK {t} file, not an UnstructuredGrid (.vtu)")));
    }
    let grid =
        doc.root.child("UnstructuredGrid").ok_or_else(|| VtkError::new(path, "no <UnstructuredGrid> element"))?;
    let mut frame = ParticleFrame::default();
    for (k, piece) in grid.children_named("Piece").enumerate() {
        let err = |what: String| VtkError::new(path, format!("piece {k}: {what}"));
        let n: usize = piece
            .attr("NumberOfPoints")
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| err("no valid NumberOfPoints attribute".into()))?;
        let get = |parent: Option<&Element>, section: &str, name: &str, want_components: usize| {
            let el = parent
                .and_then(|p| if section == "Points" { p.child("DataArray") } else { named_array(p, name) })
                .ok_or_else(|| err(format!("no {section} array named \"{name}\"")))?;
            let (values, c) = doc.decode(el).map_err(|e| err(format!("{section} array \"{name}\": {e}")))?;
            if c != want_components || n.checked_mul(c) != Some(values.len()) {
                return Err(err(format!(
                    "{section} array \"{name}\" has {} values in {c} components, expected {n} points x {want_components}",
                    values.len()
                )));
            }
            Ok(values)
        };
        let points = piece.child("Points");
        let data = piece.child("PointData");
        frame.position.extend(vec3s(get(points, "Points", "Points", 3)?.into_f64()));
        frame.radius.extend(get(data, "PointData", "radius", 1)?.into_f64());
        frame.velocity.extend(vec3s(get(data, "PointData", "velocity", 3)?.into_f64()));
        let species = get(data, "PointData", "species", 1)?;
        frame.species.extend(species.into_ints::<i32>().map_err(|e| err(format!("PointData array \"species\": {e}")))?);
        let id = get(data, "PointData", "id", 1)?;
        frame.id.extend(id.into_ints::<u32>().map_err(|e| err(format!("PointData array \"id\": {e}")))?);
    }
    if grid.children_named("Piece").next().is_none() {
        return Err(VtkError::new(path, "no <Piece> in <UnstructuredGrid>"));
    }
    Ok(frame)
}

/// Reads a `.pvd` collection: `(time [s], data file)` for every `<DataSet>` in file order, file
/// names resolved relative to the folder holding the `.pvd` (absolute names are kept).
pub fn read_pvd(path: &Path) -> Result<Vec<(f64, PathBuf)>, VtkError> {
    let doc = VtkDoc::load(path)?;
    if let Some(t) = doc.root.attr("type").filter(|&t| t != "Collection") {
        return Err(VtkError::new(path, format!("a VTK {t} file, not a Collection (.pvd)")));
    }
    let coll = doc.root.child("Collection").ok_or_else(|| VtkError::new(path, "no <Collection> element"))?;
    let folder = path.parent().unwrap_or(Path::new(""));
    coll.children_named("DataSet")
        .enumerate()
        .map(|(k, ds)| {
            let line = xml::line_of(&doc.src, ds.offset);
            let err = |what: &str| VtkError::new(path, format!("line {line}: DataSet {k}: {what}"));
            let t = ds.attr("timestep").ok_or_else(|| err("no timestep attribute"))?;
            let t: f64 = t.trim().parse().map_err(|_| err(&format!("timestep \"{t}\" is not a number")))?;
            let file = ds.attr("file").filter(|f| !f.is_empty()).ok_or_else(|| err("no file attribute"))?;
            Ok((t, folder.join(file)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::write as write_atomic;
    use crate::vtk::{write_particles_vtu, write_pvd};
    use granmix_contact::MaterialId;
    use granmix_sim::{ParticleInit, ParticleSet};

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granmix-io-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn sample_set(n: usize) -> ParticleSet {
        let mut p = ParticleSet::new();
        for i in 0..n {
            let f = i as f64;
            p.push(ParticleInit {
                position: DVec3::new(0.1 * f + 1e-17, -f / 3.0, std::f64::consts::PI * f),
                velocity: DVec3::new(f.sin(), -0.1 / (f + 1.0), 1e-300 * f),
                omega: DVec3::new(1.0, 2.0, f),
                radius: 1e-3 * (1.0 + f / 7.0),
                density: 2500.0,
                material: MaterialId((i % 3) as u16),
            });
        }
        p
    }

    #[test]
    fn particles_round_trip_bit_for_bit() {
        let dir = temp_dir("vtu-rt");
        for n in [0, 1, 2, 37] {
            let p = sample_set(n);
            let path = dir.join(format!("p{n}.vtu"));
            write_particles_vtu(&path, &p).unwrap();
            let f = read_particles_vtu(&path).unwrap();
            assert_eq!(f.len(), n);
            let bits = |v: &[DVec3]| v.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(&f.position), bits(&p.position));
            assert_eq!(bits(&f.velocity), bits(&p.velocity));
            assert_eq!(
                f.radius.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
                p.radius.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(f.id, p.id.iter().map(|i| i.0).collect::<Vec<_>>());
            assert_eq!(f.species, p.material.iter().map(|m| m.0 as i32).collect::<Vec<_>>());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A two-particle file as ParaView saves it in ascii mode, with the arrays in another order.
    const ASCII_VTU: &str = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="2" NumberOfCells="2">
      <PointData Scalars="species" Vectors="velocity">
        <DataArray type="Float64" Name="velocity" NumberOfComponents="3" format="ascii" RangeMin="0" RangeMax="1">
          0 0 1 -0.5 0.25 0
        </DataArray>
        <DataArray type="Int64" Name="id" format="ascii">7 4294967295</DataArray>
        <DataArray type="Float64" Name="radius" format="ascii">0.001 0.0015</DataArray>
        <DataArray type="Int32" Name="species" format="ascii">0 -2</DataArray>
      </PointData>
      <Points>
        <DataArray type="Float32" Name="Points" NumberOfComponents="3" format="ascii">1 2 3 0.5 0.25 -4</DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">0 1</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;

    #[test]
    fn reads_ascii_arrays_of_any_numeric_type() {
        let dir = temp_dir("vtu-ascii");
        let path = dir.join("a.vtu");
        write_atomic(&path, ASCII_VTU).unwrap();
        let f = read_particles_vtu(&path).unwrap();
        assert_eq!(f.position, vec![DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.5, 0.25, -4.0)]);
        assert_eq!(f.velocity, vec![DVec3::Z, DVec3::new(-0.5, 0.25, 0.0)]);
        assert_eq!(f.radius, vec![0.001, 0.0015]);
        assert_eq!(f.species, vec![0, -2]);
        assert_eq!(f.id, vec![7, u32::MAX]);

        // Broken and missing arrays are named.
        for (from, to, needle) in [
            ("Name=\"radius\"", "Name=\"r\"", "no PointData array named \"radius\""),
            ("0 -2", "0 x", "array \"species\": value 1 \"x\" is not an integer"),
            ("7 4294967295", "7 4294967296", "array \"id\": value 4294967296 at index 1 does not fit"),
            ("0.001 0.0015", "0.001", "array \"radius\" has 1 values"),
            (
                "<Points>",
                "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"2\" format=\"ascii\">1 2 3 4</DataArray>",
                "array \"Points\" has 4 values in 2 components",
            ),
            ("</VTKFile>", "", "<VTKFile> is not closed"),
            ("type=\"Float32\"", "type=\"Complex\"", "unsupported type \"Complex\""),
        ] {
            assert!(ASCII_VTU.contains(from), "{from}");
            write_atomic(&path, ASCII_VTU.replacen(from, to, 1)).unwrap();
            let e = read_particles_vtu(&path).unwrap_err().to_string();
            assert!(e.contains("a.vtu") && e.contains(needle), "{e}\nshould contain {needle}");
        }
        let e = read_particles_vtu(&dir.join("missing.vtu")).unwrap_err().to_string();
        assert!(e.contains("missing.vtu") && e.contains("cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reads_raw_appended_and_big_endian_data() {
        // One particle, all arrays in a raw appended block with UInt32 headers, big endian.
        let mut block = Vec::new();
        let mut offsets = Vec::new();
        let mut put = |bytes: Vec<u8>| {
            offsets.push(block.len());
            block.extend_from_slice(&(bytes.len() as u32).to_be_bytes());
            block.extend_from_slice(&bytes);
        };
        let be = |v: &[f64]| v.iter().flat_map(|x| x.to_be_bytes()).collect::<Vec<u8>>();
        put(be(&[0.1, 0.2, 0.3]));
        put(be(&[2e-3]));
        put(be(&[-1.0, 0.0, 1.0]));
        put(9u16.to_be_bytes().to_vec());
        put(3i8.to_be_bytes().to_vec());
        let head = format!(
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"BigEndian\" header_type=\"UInt32\">\n\
             <UnstructuredGrid><Piece NumberOfPoints=\"1\" NumberOfCells=\"1\">\n\
             <PointData>\n\
             <DataArray type=\"Float64\" Name=\"radius\" format=\"appended\" offset=\"{}\"/>\n\
             <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{}\"/>\n\
             <DataArray type=\"UInt16\" Name=\"id\" format=\"appended\" offset=\"{}\"/>\n\
             <DataArray type=\"Int8\" Name=\"species\" format=\"appended\" offset=\"{}\"/>\n\
             </PointData>\n\
             <Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{}\"/></Points>\n\
             </Piece></UnstructuredGrid>\n<AppendedData encoding=\"raw\">\n_",
            offsets[1], offsets[2], offsets[3], offsets[4], offsets[0]
        );
        let assemble = |head: &str| {
            let mut file = head.as_bytes().to_vec();
            file.extend_from_slice(&block);
            file.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
            file
        };
        let file = assemble(&head);
        let dir = temp_dir("vtu-appended");
        let path = dir.join("b.vtu");
        std::fs::write(&path, &file).unwrap();
        let f = read_particles_vtu(&path).unwrap();
        assert_eq!(f.position, vec![DVec3::new(0.1, 0.2, 0.3)]);
        assert_eq!(f.radius, vec![2e-3]);
        assert_eq!(f.velocity, vec![DVec3::new(-1.0, 0.0, 1.0)]);
        assert_eq!(f.id, vec![9]);
        assert_eq!(f.species, vec![3]);
        // A compressed file is refused with advice.
        let compressed = assemble(&head.replacen("header_type", "compressor=\"vtkZLibDataCompressor\" header_type", 1));
        std::fs::write(&path, compressed).unwrap();
        let e = read_particles_vtu(&path).unwrap_err().to_string();
        assert!(e.contains("b.vtu") && e.contains("compressed") && e.contains("Compressor Type None"), "{e}");
        // An offset past the data is reported, not a panic.
        let moved = assemble(&head.replacen(&format!("offset=\"{}\"", offsets[1]), "offset=\"100000\"", 1));
        std::fs::write(&path, moved).unwrap();
        let e = read_particles_vtu(&path).unwrap_err().to_string();
        assert!(e.contains("array \"radius\": offset 100000 is past the data"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn signed_and_float32_binary_values_decode_exactly() {
        let dir = temp_dir("vtu-types");
        let path = dir.join("t.vtu");
        let mut s = String::from("<VTKFile type=\"UnstructuredGrid\" header_type=\"UInt32\"><X>");
        crate::vtk::data_array(
            &mut s,
            "Int16",
            "a",
            1,
            &[-3i16, 300, i16::MIN].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(),
        );
        crate::vtk::data_array(
            &mut s,
            "Float32",
            "b",
            1,
            &[0.1f32, -2.5].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(),
        );
        crate::vtk::data_array(&mut s, "UInt64", "c", 1, &u64::MAX.to_le_bytes());
        s.push_str("</X></VTKFile>");
        write_atomic(&path, &s).unwrap();
        let doc = VtkDoc::load(&path).unwrap();
        let x = doc.root.child("X").unwrap();
        assert_eq!(doc.decode(named_array(x, "a").unwrap()).unwrap(), (Numbers::Int(vec![-3, 300, -32768]), 1));
        assert_eq!(doc.decode(named_array(x, "b").unwrap()).unwrap(), (Numbers::Float(vec![0.1f32 as f64, -2.5]), 1));
        assert_eq!(doc.decode(named_array(x, "c").unwrap()).unwrap().0, Numbers::Int(vec![u64::MAX as i128]));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pvd_round_trip_resolves_files_next_to_the_pvd() {
        let dir = temp_dir("pvd-rt");
        let entries =
            vec![(0.0, "p_0000.vtu".to_string()), (0.001, "p_0001.vtu".into()), (2.5e-3, "sub/p&q_0002.vtu".into())];
        let path = dir.join("run.pvd");
        write_pvd(&path, &entries).unwrap();
        let back = read_pvd(&path).unwrap();
        assert_eq!(back.len(), 3);
        for ((t, f), (tb, fb)) in entries.iter().zip(&back) {
            assert_eq!(t.to_bits(), tb.to_bits());
            assert_eq!(*fb, dir.join(f));
        }
        write_atomic(
            &path,
            "<VTKFile type=\"Collection\"><Collection>\n<DataSet file=\"a.vtu\"/></Collection></VTKFile>",
        )
        .unwrap();
        let e = read_pvd(&path).unwrap_err().to_string();
        assert!(e.contains("run.pvd") && e.contains("line 2") && e.contains("no timestep"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
