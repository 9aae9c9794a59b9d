//! Files of particle positions and species, to start a run from a given arrangement: LIGGGHTS /
//! LAMMPS data files (`read_data`, atom styles `granular`/`sphere` and `atomic`), the last frame
//! of a `dump custom` file, and CSV tables `id,species,x,y,z[,radius]`. A `.gz` ending on any of
//! them is read through gzip.
//!
//! ```text
//! LIGGGHTS data file
//!
//! 2 atoms
//! 2 atom types
//!
//! -0.06 0.06 xlo xhi
//! -0.06 0.06 ylo yhi
//! 0 0.12 zlo zhi
//!
//! Atoms # granular
//!
//! 1 1 0.004 1536 0.01 0.0 0.002
//! 2 2 0.004 1536 0.02 0.0 0.002
//! ```
//!
//! In a data file the `granular` columns are `id type diameter density x y z` (and optionally
//! three image flags), the `atomic` ones `id type x y z`; the style is taken from the comment
//! after `Atoms`, or else from the number of columns. Other sections (`Velocities`, `Masses`)
//! are skipped.

use glam::DVec3;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A positions file that could not be read: the file, the line where known, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionsError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, when the problem is about one.
    pub line: Option<usize>,
    /// What is wrong and what to do.
    pub reason: String,
}

impl std::fmt::Display for PositionsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.path.display(), self.reason),
            None => write!(f, "{}: {}", self.path.display(), self.reason),
        }
    }
}

impl std::error::Error for PositionsError {}

/// Particles read from a file, one entry per particle in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Positions {
    /// Identifier [-].
    pub id: Vec<u64>,
    /// Species: the LIGGGHTS atom type (1-based) of data and dump files; 0 (excipient) or 1
    /// (API) for CSV files.
    pub species: Vec<i32>,
    /// Centre [m].
    pub position: Vec<DVec3>,
    /// Radius [m], where the file gives one.
    pub radius: Option<Vec<f64>>,
    /// Density [kg/m³], where the file gives one (data files of style `granular`).
    pub density: Option<Vec<f64>>,
}

impl Positions {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
}

/// What kind of file a path holds, by its name (`.gz` stripped): `.csv` a CSV table, `.dump`,
/// `.lammpstrj` or a name starting with `dump` a dump, anything else a data file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PositionsFormat {
    /// LIGGGHTS / LAMMPS data file.
    Data,
    /// `dump custom` text file (its last frame).
    Dump,
    /// CSV table `id,species,x,y,z[,radius]`.
    Csv,
}

impl PositionsFormat {
    /// The format of `path`, by its name.
    pub fn of(path: &Path) -> Self {
        let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        let name = name.strip_suffix(".gz").unwrap_or(&name);
        if name.ends_with(".csv") {
            PositionsFormat::Csv
        } else if name.ends_with(".dump") || name.ends_with(".lammpstrj") || name.starts_with("dump") {
            PositionsFormat::Dump
        } else {
            PositionsFormat::Data
        }
    }
}

/// Reads the text of `path`, through gzip when its name ends in `.gz`.
pub fn read_text(path: &Path) -> Result<String, PositionsError> {
    let fail = |reason: String| PositionsError { path: path.to_path_buf(), line: None, reason };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read it ({e}); check the path")))?;
    let bytes = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gz")) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&bytes[..])
            .read_to_end(&mut out)
            .map_err(|e| fail(format!("not a readable gzip file ({e}); unpack it or save it again")))?;
        out
    } else {
        bytes
    };
    String::from_utf8(bytes).map_err(|_| fail("not a text file (not UTF-8)".into()))
}

/// Reads the particles of `path` in the format its name says ([`PositionsFormat::of`]).
pub fn read_positions(path: &Path) -> Result<Positions, PositionsError> {
    let text = read_text(path)?;
    let at = |(line, reason): (Option<usize>, String)| PositionsError { path: path.to_path_buf(), line, reason };
    let p = match PositionsFormat::of(path) {
        PositionsFormat::Data => parse_data(&text).map_err(at)?,
        PositionsFormat::Csv => parse_csv(&text).map_err(at)?,
        PositionsFormat::Dump => {
            let frames = crate::dump::parse_dump_text(&text).map_err(at)?;
            let f = frames.into_iter().last().ok_or_else(|| at((None, "the dump holds no frame".into())))?;
            Positions { id: f.id, species: f.species, position: f.position, radius: f.radius, density: None }
        }
    };
    if p.is_empty() {
        return Err(at((None, "the file holds no particles".into())));
    }
    Ok(p)
}

type ParseError = (Option<usize>, String);

/// Parses the text of a LIGGGHTS / LAMMPS data file.
pub fn parse_data(text: &str) -> Result<Positions, ParseError> {
    let lines: Vec<&str> = text.lines().collect();
    let strip = |l: &str| l.split('#').next().unwrap_or("").trim().to_string();
    let mut atoms: Option<usize> = None;
    let mut k = 1; // the first line is a title
                   // Header: "N atoms", "N atom types", box bounds …, up to the first section keyword.
    while k < lines.len() {
        let l = strip(lines[k]);
        let words: Vec<&str> = l.split_ascii_whitespace().collect();
        if words.is_empty() {
            k += 1;
            continue;
        }
        if words[0].chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            break; // a section
        }
        if words.len() == 2 && words[1] == "atoms" {
            atoms = Some(
                words[0].parse().map_err(|_| (Some(k + 1), format!("\"{}\" is not a number of atoms", words[0])))?,
            );
        }
        k += 1;
    }
    let n = atoms.ok_or((None, "the header has no \"N atoms\" line: is this a LIGGGHTS data file?".to_string()))?;
    let mut out = Positions::default();
    while k < lines.len() {
        let l = lines[k].trim();
        let section = strip(l);
        if section.is_empty() {
            k += 1;
            continue;
        }
        if section != "Atoms" {
            k += 1; // another section's keyword or rows: skipped
            continue;
        }
        let style = l.split_once('#').map(|(_, c)| c.trim().to_ascii_lowercase());
        k += 1;
        while k < lines.len() && lines[k].trim().is_empty() {
            k += 1;
        }
        let mut granular: Option<bool> = match style.as_deref() {
            Some("granular") | Some("sphere") => Some(true),
            Some("atomic") => Some(false),
            Some(other) if !other.is_empty() => {
                return Err((
                    Some(k),
                    format!("atom style \"{other}\" is not read; write the file with atom_style granular or atomic"),
                ))
            }
            _ => None,
        };
        let (mut radius, mut density) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for a in 0..n {
            let no = k + 1;
            let l = lines.get(k).ok_or((Some(k), format!("file ends after {a} of the {n} atoms")))?;
            let stripped = strip(l);
            let f: Vec<&str> = stripped.split_ascii_whitespace().collect();
            if f.is_empty() || f[0].chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
                return Err((
                    Some(no),
                    format!(
                        "the Atoms section ends after {a} of the {n} atoms the header announces; fix \"{n} atoms\""
                    ),
                ));
            }
            let is_granular = *granular.get_or_insert(match f.len() {
                7 | 10 => true,
                5 | 8 => false,
                c => {
                    return Err((
                        Some(no),
                        format!("{c} columns: expected id type diameter density x y z (granular) or id type x y z"),
                    ))
                }
            });
            let expected: &[usize] = if is_granular { &[7, 10] } else { &[5, 8] };
            if !expected.contains(&f.len()) {
                return Err((Some(no), format!("{} columns on an atom line, expected {:?}", f.len(), expected)));
            }
            let num = |c: usize, what: &str| {
                f[c].parse::<f64>().map_err(|_| (Some(no), format!("{what} \"{}\" is not a number", f[c])))
            };
            let id: u64 = f[0].parse().map_err(|_| (Some(no), format!("id \"{}\" is not a whole number", f[0])))?;
            let species: i32 =
                f[1].parse().map_err(|_| (Some(no), format!("type \"{}\" is not a whole number", f[1])))?;
            let c = if is_granular { 4 } else { 2 };
            let p = DVec3::new(num(c, "x")?, num(c + 1, "y")?, num(c + 2, "z")?);
            if !p.is_finite() {
                return Err((Some(no), "x, y and z must be finite".into()));
            }
            if is_granular {
                let (d, rho) = (num(2, "diameter")?, num(3, "density")?);
                if !(d > 0.0 && d.is_finite() && rho > 0.0 && rho.is_finite()) {
                    return Err((Some(no), format!("diameter {d} and density {rho} must be positive")));
                }
                radius.push(0.5 * d);
                density.push(rho);
            }
            out.id.push(id);
            out.species.push(species);
            out.position.push(p);
            k += 1;
        }
        if granular == Some(true) {
            out.radius = Some(radius);
            out.density = Some(density);
        }
        return Ok(out);
    }
    Err((None, "no \"Atoms\" section".into()))
}

#[derive(serde::Deserialize)]
struct CsvRow {
    id: u64,
    species: String,
    x: f64,
    y: f64,
    z: f64,
    #[serde(default)]
    radius: Option<f64>,
}

/// Parses a CSV table `id,species,x,y,z[,radius]`; species `excipient` (or 0) and `api` (or 1);
/// lines starting with `#` are comments.
pub fn parse_csv(text: &str) -> Result<Positions, ParseError> {
    let mut out = Positions::default();
    let mut radius = Vec::new();
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    for row in reader.deserialize::<CsvRow>() {
        let row = row.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            (line, format!("{e}; the columns are id,species,x,y,z and optionally radius [m]"))
        })?;
        let line = Some(out.len() + 2);
        let species = match row.species.to_ascii_lowercase().as_str() {
            "excipient" | "0" => 0,
            "api" | "1" => 1,
            other => return Err((line, format!("species `{other}`: write `excipient` (or 0) or `api` (or 1)"))),
        };
        let p = DVec3::new(row.x, row.y, row.z);
        if !p.is_finite() {
            return Err((line, "x, y and z must be finite numbers [m]".into()));
        }
        match row.radius {
            Some(r) if r.is_finite() && r > 0.0 => radius.push(r),
            Some(_) => return Err((line, "radius must be a positive number [m]".into())),
            None if !radius.is_empty() => return Err((line, "give a radius on every row or on none".into())),
            None => {}
        }
        if row.radius.is_some() && radius.len() != out.len() + 1 {
            return Err((line, "give a radius on every row or on none".into()));
        }
        out.id.push(row.id);
        out.species.push(species);
        out.position.push(p);
    }
    if !radius.is_empty() {
        out.radius = Some(radius);
    }
    Ok(out)
}

/// Writes particles as a LIGGGHTS data file of atom style `granular` (`id type diameter
/// density x y z`), with the box `lo`–`hi` [m] and `types` atom types, atomically.
pub fn write_data(
    path: &Path,
    p: &Positions,
    density: &[f64],
    lo: DVec3,
    hi: DVec3,
    types: usize,
) -> Result<(), crate::vtk::VtkError> {
    use std::fmt::Write as _;
    let radius = p.radius.clone().unwrap_or_default();
    let mut s = String::with_capacity(p.len() * 80 + 256);
    let _ = write!(
        s,
        "LIGGGHTS data file (granmix)\n\n{} atoms\n{types} atom types\n\n{:?} {:?} xlo xhi\n{:?} {:?} ylo yhi\n{:?} {:?} zlo zhi\n\nAtoms # granular\n\n",
        p.len(),
        lo.x,
        hi.x,
        lo.y,
        hi.y,
        lo.z,
        hi.z
    );
    for k in 0..p.len() {
        let q = p.position[k];
        let _ = writeln!(
            s,
            "{} {} {:?} {:?} {:?} {:?} {:?}",
            p.id[k],
            p.species[k],
            2.0 * radius.get(k).copied().unwrap_or(0.0),
            density.get(k).copied().unwrap_or(0.0),
            q.x,
            q.y,
            q.z
        );
    }
    Ok(crate::atomic::write(path, s)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DATA: &str = "LIGGGHTS data file\n\n2 atoms\n2 atom types\n\n-0.06 0.06 xlo xhi\n-0.06 0.06 ylo yhi\n\
                        0 0.12 zlo zhi\n\nAtoms # granular\n\n1 1 0.004 1536 0.01 0.0 0.002\n\
                        2 2 0.004 1500 0.02 0.0 0.003 0 0 0\n\nVelocities\n\n1 0 0 0 0 0 0\n2 0 0 0 0 0 0\n";

    #[test]
    fn a_granular_data_file_is_read() {
        let p = parse_data(DATA).unwrap();
        assert_eq!(p.id, vec![1, 2]);
        assert_eq!(p.species, vec![1, 2]);
        assert_eq!(p.position[1], DVec3::new(0.02, 0.0, 0.003));
        assert_eq!(p.radius, Some(vec![0.002, 0.002]));
        assert_eq!(p.density, Some(vec![1536.0, 1500.0]));
    }

    #[test]
    fn an_atomic_data_file_without_style_comment_is_read() {
        let text =
            "title\n3 atoms\n1 atom types\n0 1 xlo xhi\nAtoms\n\n1 1 0.1 0.2 0.3\n2 1 0.2 0.2 0.3\n3 1 0.3 0.2 0.3\n";
        let p = parse_data(text).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p.radius, None);
    }

    #[test]
    fn bad_data_files_name_the_line() {
        let short = DATA.replace("2 atoms", "3 atoms");
        let e = parse_data(&short).unwrap_err();
        assert!(e.1.contains("atom"), "{e:?}");
        let bad = DATA.replace("0.01 0.0 0.002", "0.01 zero 0.002");
        let e = parse_data(&bad).unwrap_err();
        assert_eq!(e.0, Some(12), "{e:?}");
        assert!(e.1.contains("\"zero\""), "{e:?}");
        assert!(parse_data("title\n\nAtoms\n\n1 1 0 0 0\n").unwrap_err().1.contains("atoms"));
    }

    #[test]
    fn csv_rows_are_read_with_species_names() {
        let p = parse_csv("id,species,x,y,z,radius\n1,excipient,0,0,0.01,0.002\n2,api,0.01,0,0.01,0.001\n").unwrap();
        assert_eq!(p.species, vec![0, 1]);
        assert_eq!(p.radius, Some(vec![0.002, 0.001]));
        let e = parse_csv("id,species,x,y,z\n1,sugar,0,0,0\n").unwrap_err();
        assert_eq!(e.0, Some(2));
    }

    #[test]
    fn a_written_data_file_reads_back_bit_for_bit_and_through_gzip() {
        let p = Positions {
            id: vec![1, 2],
            species: vec![1, 2],
            position: vec![DVec3::new(0.1, 1.0 / 3.0, 2e-3), DVec3::new(-0.0, 0.5, 0.25)],
            radius: Some(vec![1.0 / 700.0, 0.002]),
            density: None,
        };
        let dir = std::env::temp_dir().join(format!("granmix-positions-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bed.data");
        write_data(&path, &p, &[1536.0, 1536.0], DVec3::splat(-1.0), DVec3::splat(1.0), 2).unwrap();
        let back = read_positions(&path).unwrap();
        assert_eq!(back.position, p.position);
        assert_eq!(back.radius, p.radius);
        let gz = dir.join("bed.data.gz");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut enc, &std::fs::read(&path).unwrap()).unwrap();
        std::fs::write(&gz, enc.finish().unwrap()).unwrap();
        assert_eq!(read_positions(&gz).unwrap(), back);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
