//! Cell maps on a regular grid as VTK XML image data (`.vti`), e.g. binned concentration or
//! mixing-index fields, for ParaView (open, then "Slice" or "Threshold"). The values are CELL
//! data, x fastest: cell `(ix, iy, iz)` is at index `ix + dims[0] * (iy + dims[1] * iz)` and
//! spans `origin + (ix, iy, iz) * spacing` to `origin + (ix + 1, iy + 1, iz + 1) * spacing`.
//! NaN marks an empty cell and is written as NaN (ParaView shows it in its "NaN colour").

use crate::vtk::{data_array, f64s, xml_escape, VtkError};
use crate::vtu_read::VtkDoc;
use std::fmt::Write as _;
use std::path::Path;

/// Checks a grid: finite origin, positive finite spacing, at least one cell along each axis.
/// Returns the number of cells.
pub(crate) fn check_grid(origin: [f64; 3], spacing: [f64; 3], dims: [usize; 3]) -> Result<usize, String> {
    if origin.iter().any(|o| !o.is_finite()) {
        return Err(format!("origin {origin:?} is not finite"));
    }
    if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(format!("spacing {spacing:?} must be positive and finite"));
    }
    if dims.contains(&0) {
        return Err(format!("dims {dims:?} must all be at least 1"));
    }
    dims.iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .filter(|&n| n <= u32::MAX as usize / 8)
        .ok_or_else(|| format!("dims {dims:?} give more cells than a VTK array with a UInt32 header can hold"))
}

/// Writes a `.vti` file with the given cell `fields` `(name, values)` on the grid with lower
/// corner `origin` [m], cell size `spacing` [m] and `dims` cells along x, y, z. Each field must
/// hold `dims[0] * dims[1] * dims[2]` values, x fastest, then y, then z; NaN marks empty cells.
/// The first field is the active scalar.
pub fn write_cell_map_vti(
    path: &Path,
    origin: [f64; 3],
    spacing: [f64; 3],
    dims: [usize; 3],
    fields: &[(&str, &[f64])],
) -> Result<(), VtkError> {
    let cells = check_grid(origin, spacing, dims).map_err(|e| VtkError::new(path, e))?;
    for (k, (name, values)) in fields.iter().enumerate() {
        if name.is_empty() {
            return Err(VtkError::new(path, format!("field {k} has an empty name")));
        }
        if fields[..k].iter().any(|(other, _)| other == name) {
            return Err(VtkError::new(path, format!("field \"{name}\" is given twice")));
        }
        if values.len() != cells {
            return Err(VtkError::new(
                path,
                format!("field \"{name}\" has {} values, but dims {dims:?} have {cells} cells", values.len()),
            ));
        }
    }
    let [nx, ny, nz] = dims;
    let mut s = String::with_capacity(fields.len() * (cells * 11 + 200) + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n");
    let _ = writeln!(
        s,
        "<ImageData WholeExtent=\"0 {nx} 0 {ny} 0 {nz}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\" Direction=\"1 0 0 0 1 0 0 0 1\">",
        origin[0], origin[1], origin[2], spacing[0], spacing[1], spacing[2]
    );
    let _ = writeln!(s, "<Piece Extent=\"0 {nx} 0 {ny} 0 {nz}\">\n<PointData>\n</PointData>");
    match fields.first() {
        Some((first, _)) => {
            let _ = writeln!(s, "<CellData Scalars=\"{}\">", xml_escape(first));
        }
        None => s.push_str("<CellData>\n"),
    }
    for (name, values) in fields {
        data_array(&mut s, "Float64", &xml_escape(name), 1, &f64s(values.iter().copied()));
    }
    s.push_str("</CellData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    Ok(crate::atomic::write(path, s)?)
}

/// A cell map read back from a `.vti` file.
#[derive(Debug, Clone, PartialEq)]
pub struct CellMap {
    /// Lower corner of the grid [m].
    pub origin: [f64; 3],
    /// Cell size [m].
    pub spacing: [f64; 3],
    /// Number of cells along x, y, z [-].
    pub dims: [usize; 3],
    /// Cell fields `(name, values)` in file order, x fastest (NaN: empty cell).
    pub fields: Vec<(String, Vec<f64>)>,
}

impl CellMap {
    /// The values of field `name`.
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
    }
}

fn numbers<T: std::str::FromStr>(text: Option<&str>, what: &str) -> Result<Vec<T>, String> {
    let text = text.ok_or_else(|| format!("<ImageData> has no {what} attribute"))?;
    let v: Vec<T> = text.split_ascii_whitespace().filter_map(|t| t.parse().ok()).collect();
    if v.len() != text.split_ascii_whitespace().count() {
        return Err(format!("{what} \"{text}\" holds something that is not a number"));
    }
    Ok(v)
}

/// Reads a single-piece `.vti` file with Float64 or other numeric CELL data, such as those of
/// [`write_cell_map_vti`] (extents must start at 0 and the Direction must be the identity).
pub fn read_cell_map_vti(path: &Path) -> Result<CellMap, VtkError> {
    let err = |e: String| VtkError::new(path, e);
    let doc = VtkDoc::load(path)?;
    let image = doc.root.child("ImageData").ok_or_else(|| err("no <ImageData> element (not a .vti file?)".into()))?;
    let extent: Vec<i64> = numbers(image.attr("WholeExtent"), "WholeExtent").map_err(err)?;
    let origin: Vec<f64> = numbers(image.attr("Origin").or(Some("0 0 0")), "Origin").map_err(err)?;
    let spacing: Vec<f64> = numbers(image.attr("Spacing").or(Some("1 1 1")), "Spacing").map_err(err)?;
    if extent.len() != 6 || origin.len() != 3 || spacing.len() != 3 {
        return Err(err("WholeExtent needs 6 numbers, Origin and Spacing 3".into()));
    }
    if extent[0] != 0 || extent[2] != 0 || extent[4] != 0 || extent[1] < 1 || extent[3] < 1 || extent[5] < 1 {
        return Err(err(format!("WholeExtent {extent:?} must be 0 nx 0 ny 0 nz with at least one cell each")));
    }
    if image.attr("Direction").is_some() {
        let d: Vec<f64> = numbers(image.attr("Direction"), "Direction").map_err(err)?;
        if d != [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] {
            return Err(err(format!("rotated images (Direction {d:?}) are not supported")));
        }
    }
    let dims = [extent[1] as usize, extent[3] as usize, extent[5] as usize];
    let (origin, spacing) = ([origin[0], origin[1], origin[2]], [spacing[0], spacing[1], spacing[2]]);
    let cells = check_grid(origin, spacing, dims).map_err(err)?;
    let mut pieces = image.children_named("Piece");
    let piece = pieces.next().ok_or_else(|| err("no <Piece> in <ImageData>".into()))?;
    if pieces.next().is_some() {
        return Err(err("several pieces are not supported".into()));
    }
    let mut fields = Vec::new();
    if let Some(cd) = piece.child("CellData") {
        for a in cd.children_named("DataArray") {
            let name = a.attr("Name").unwrap_or_default().to_string();
            let (values, components) = doc.decode(a).map_err(|e| err(format!("CellData array \"{name}\": {e}")))?;
            if components != 1 || values.len() != cells {
                return Err(err(format!(
                    "CellData array \"{name}\" has {} values in {components} components, expected {cells} cells x 1",
                    values.len()
                )));
            }
            fields.push((name, values.into_f64()));
        }
    }
    Ok(CellMap { origin, spacing, dims, fields })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vtk::base64_decode;
    use std::path::PathBuf;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granmix-io-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The base64 text of the `<DataArray>` called `name`, found by plain string search.
    fn array_text<'a>(file: &'a str, name: &str) -> &'a str {
        let start = file.find(&format!("Name=\"{name}\"")).unwrap();
        let open = start + file[start..].find('>').unwrap() + 1;
        let close = open + file[open..].find("</DataArray>").unwrap();
        &file[open..close]
    }

    #[test]
    fn cell_data_decode_to_the_values_written_nan_included() {
        let dir = temp_dir("vti");
        let path = dir.join("map.vti");
        let dims = [3, 2, 2];
        let conc: Vec<f64> = (0..12).map(|i| if i == 4 { f64::NAN } else { i as f64 * 0.1 }).collect();
        let count: Vec<f64> = (0..12).map(|i| (i * i) as f64).collect();
        write_cell_map_vti(&path, [-0.05, 0.0, 1e-3], [0.01, 0.02, 0.005], dims, &[("conc", &conc), ("n", &count)])
            .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains(
                "<ImageData WholeExtent=\"0 3 0 2 0 2\" Origin=\"-0.05 0 0.001\" Spacing=\"0.01 0.02 0.005\""
            ),
            "{text}"
        );
        assert!(
            text.contains("<Piece Extent=\"0 3 0 2 0 2\">") && text.contains("<CellData Scalars=\"conc\">"),
            "{text}"
        );
        // Decode the base64 by hand: UInt32 byte count, then little-endian f64.
        for (name, want) in [("conc", &conc), ("n", &count)] {
            let bytes = base64_decode(array_text(&text, name).as_bytes()).unwrap();
            assert_eq!(u32::from_le_bytes(bytes[..4].try_into().unwrap()), 96);
            assert_eq!(bytes.len(), 4 + 96);
            let got: Vec<u64> = bytes[4..].chunks(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect();
            assert_eq!(got, want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "{name}");
        }
        // And with the reader.
        let map = read_cell_map_vti(&path).unwrap();
        assert_eq!((map.origin, map.spacing, map.dims), ([-0.05, 0.0, 1e-3], [0.01, 0.02, 0.005], dims));
        assert_eq!(map.fields.len(), 2);
        let c = map.field("conc").unwrap();
        assert!(c[4].is_nan());
        // x fastest: cell (ix=2, iy=1, iz=1) is index 2 + 3 * (1 + 2 * 1) = 11.
        assert_eq!(c[11], 1.1);
        assert_eq!(map.field("n").unwrap(), count.as_slice());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn refuses_bad_fields_and_grids_naming_them() {
        let path = std::env::temp_dir().join("granmix-io-never-written.vti");
        let ok = vec![0.0; 8];
        let short = vec![0.0; 7];
        let e =
            write_cell_map_vti(&path, [0.0; 3], [1.0; 3], [2, 2, 2], &[("good", &ok), ("mass", &short)]).unwrap_err();
        assert!(
            e.to_string().contains("field \"mass\" has 7 values") && e.to_string().contains("never-written"),
            "{e}"
        );
        let e = write_cell_map_vti(&path, [0.0; 3], [1.0, 0.0, 1.0], [2, 2, 2], &[("good", &ok)]).unwrap_err();
        assert!(e.reason.contains("spacing"), "{e}");
        let e = write_cell_map_vti(&path, [0.0; 3], [1.0; 3], [2, 0, 2], &[]).unwrap_err();
        assert!(e.reason.contains("dims"), "{e}");
        let e = write_cell_map_vti(&path, [0.0; 3], [1.0; 3], [2, 2, 2], &[("a", &ok), ("a", &ok)]).unwrap_err();
        assert!(e.reason.contains("twice"), "{e}");
        assert!(!path.exists());
    }

    #[test]
    fn field_names_are_escaped() {
        let dir = temp_dir("vti-names");
        let path = dir.join("m.vti");
        write_cell_map_vti(&path, [0.0; 3], [1.0; 3], [1, 1, 1], &[("a<b & \"c\"", &[2.0])]).unwrap();
        let map = read_cell_map_vti(&path).unwrap();
        assert_eq!(map.fields, vec![("a<b & \"c\"".to_string(), vec![2.0])]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
