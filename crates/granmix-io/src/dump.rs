//! LIGGGHTS / LAMMPS text dump files (`dump custom`), to compare granmix with reference runs.
//!
//! A file is a sequence of frames:
//!
//! ```text
//! ITEM: TIMESTEP
//! 1000
//! ITEM: NUMBER OF ATOMS
//! 2
//! ITEM: BOX BOUNDS pp pp ff
//! -0.05 0.05
//! -0.05 0.05
//! 0 0.1
//! ITEM: ATOMS id type x y z vx vy vz radius
//! 1 1 0.01 0.02 0.03 0 0 0 0.001
//! 2 2 0.02 0.01 0.05 0 0 -0.1 0.0015
//! ```
//!
//! Columns are found by name: `type`, `x`, `y`, `z` are required (`xu`, `yu`, `zu` are taken
//! when `x`, `y`, `z` are absent); `id` is optional (missing: 1, 2, … in line order); the radius
//! comes from `radius`, or from `diameter` halved (LAMMPS granular). Other columns and other items
//! (`ITEM: TIME`, `ITEM: UNITS`, …) are skipped. Values are in the units of the run (SI for
//! granmix comparisons).

use glam::DVec3;
use std::path::{Path, PathBuf};

/// A dump file that could not be read.
#[derive(Debug)]
pub struct DumpError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number where the problem was found, if it is about a line.
    pub line: Option<usize>,
    /// What is wrong.
    pub reason: String,
}

impl std::fmt::Display for DumpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.path.display(), self.reason),
            None => write!(f, "{}: {}", self.path.display(), self.reason),
        }
    }
}

impl std::error::Error for DumpError {}

/// One frame (time step) of a dump file, one entry per atom in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DumpFrame {
    /// Time step number [-].
    pub step: u64,
    /// Atom id [-] (column `id`; 1, 2, … in line order when the column is absent).
    pub id: Vec<u64>,
    /// Atom type [-] (the LAMMPS `type`, LIGGGHTS' species; 1-based there).
    pub species: Vec<i32>,
    /// Centre position [length unit of the run, m for SI runs].
    pub position: Vec<DVec3>,
    /// Radius [length unit of the run], when the dump has a `radius` or `diameter` column.
    pub radius: Option<Vec<f64>>,
}

/// Reads every frame of a `dump custom` text file.
pub fn read_dump(path: &Path) -> Result<Vec<DumpFrame>, DumpError> {
    let text = std::fs::read(path).map_err(|e| DumpError {
        path: path.to_path_buf(),
        line: None,
        reason: format!("cannot read ({e})"),
    })?;
    let text = String::from_utf8(text).map_err(|_| DumpError {
        path: path.to_path_buf(),
        line: None,
        reason: "not a text file (not UTF-8)".into(),
    })?;
    parse_dump(&text).map_err(|(line, reason)| DumpError { path: path.to_path_buf(), line, reason })
}

/// Parses the text of a dump file; errors carry the 1-based line where known.
pub fn parse_dump_text(text: &str) -> Result<Vec<DumpFrame>, (Option<usize>, String)> {
    parse_dump(text)
}

/// Columns of interest in an `ITEM: ATOMS` header.
struct Columns {
    count: usize,
    id: Option<usize>,
    species: usize,
    xyz: [usize; 3],
    radius: Option<(usize, f64)>,
}

impl Columns {
    fn from_header(names: &[&str]) -> Result<Self, String> {
        let col = |name: &str| names.iter().position(|n| *n == name);
        let need = |name: &str, alt: &str| {
            col(name)
                .or_else(|| col(alt))
                .ok_or_else(|| format!("ITEM: ATOMS has no column \"{name}\" (columns: {})", names.join(" ")))
        };
        Ok(Self {
            count: names.len(),
            id: col("id"),
            species: need("type", "type")?,
            xyz: [need("x", "xu")?, need("y", "yu")?, need("z", "zu")?],
            radius: col("radius").map(|c| (c, 1.0)).or_else(|| col("diameter").map(|c| (c, 0.5))),
        })
    }
}

type ParseError = (Option<usize>, String);

fn parse_dump(text: &str) -> Result<Vec<DumpFrame>, ParseError> {
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.trim())).peekable();
    let at = |line: usize, reason: String| (Some(line), reason);
    let mut frames = Vec::new();
    // State of the frame being read.
    let mut step: Option<u64> = None;
    let mut atoms: Option<usize> = None;
    let mut last_line = 0;
    while let Some((no, line)) = lines.next() {
        last_line = no;
        if line.is_empty() {
            continue;
        }
        let item = line
            .strip_prefix("ITEM:")
            .ok_or_else(|| at(no, format!("expected an \"ITEM:\" line, found \"{}\"", shorten(line))))?
            .trim();
        let mut value_line = |what: &str| {
            lines.next().map(|(k, l)| (k, l.trim())).ok_or_else(|| at(no, format!("file ends before the {what} value")))
        };
        if item == "TIMESTEP" {
            if step.is_some() {
                return Err(at(no, "a second ITEM: TIMESTEP before the ITEM: ATOMS of this frame".into()));
            }
            let (k, v) = value_line("TIMESTEP")?;
            step = Some(v.parse().map_err(|_| at(k, format!("time step \"{}\" is not a whole number", shorten(v))))?);
        } else if item == "NUMBER OF ATOMS" {
            let (k, v) = value_line("NUMBER OF ATOMS")?;
            atoms = Some(
                v.parse().map_err(|_| at(k, format!("number of atoms \"{}\" is not a whole number", shorten(v))))?,
            );
        } else if item.starts_with("BOX BOUNDS") {
            for _ in 0..3 {
                let (k, v) = value_line("BOX BOUNDS")?;
                let n = v.split_ascii_whitespace().count();
                if !(2..=3).contains(&n) || v.split_ascii_whitespace().any(|t| t.parse::<f64>().is_err()) {
                    return Err(at(k, format!("expected 2 or 3 numbers of BOX BOUNDS, found \"{}\"", shorten(v))));
                }
            }
        } else if let Some(header) = item.strip_prefix("ATOMS") {
            let step = step.take().ok_or_else(|| at(no, "ITEM: ATOMS before ITEM: TIMESTEP".into()))?;
            let n = atoms.take().ok_or_else(|| at(no, "ITEM: ATOMS before ITEM: NUMBER OF ATOMS".into()))?;
            let names: Vec<&str> = header.split_ascii_whitespace().collect();
            let cols = Columns::from_header(&names).map_err(|e| at(no, e))?;
            let mut frame = DumpFrame {
                step,
                id: Vec::with_capacity(n.min(1 << 24)),
                species: Vec::with_capacity(n.min(1 << 24)),
                position: Vec::with_capacity(n.min(1 << 24)),
                radius: cols.radius.map(|_| Vec::with_capacity(n.min(1 << 24))),
            };
            let mut fields: Vec<&str> = Vec::with_capacity(cols.count);
            for a in 0..n {
                let (k, l) = lines.next().ok_or_else(|| {
                    at(last_line, format!("file ends after {a} of the {n} atoms of time step {step}"))
                })?;
                last_line = k;
                fields.clear();
                fields.extend(l.split_ascii_whitespace());
                if fields.len() != cols.count {
                    return Err(at(
                        k,
                        format!(
                            "{} values on an atom line, but ITEM: ATOMS names {} columns",
                            fields.len(),
                            cols.count
                        ),
                    ));
                }
                let num = |c: usize| {
                    fields[c].parse::<f64>().map_err(|_| {
                        at(k, format!("column \"{}\": \"{}\" is not a number", names[c], shorten(fields[c])))
                    })
                };
                let int = |c: usize| {
                    fields[c].parse::<i64>().map_err(|_| {
                        at(k, format!("column \"{}\": \"{}\" is not a whole number", names[c], shorten(fields[c])))
                    })
                };
                let id = match cols.id {
                    Some(c) => u64::try_from(int(c)?)
                        .map_err(|_| at(k, format!("column \"id\": \"{}\" is negative", fields[c])))?,
                    None => a as u64 + 1,
                };
                let species = int(cols.species)?;
                let species =
                    i32::try_from(species).map_err(|_| at(k, format!("column \"type\": {species} is out of range")))?;
                frame.id.push(id);
                frame.species.push(species);
                frame.position.push(DVec3::new(num(cols.xyz[0])?, num(cols.xyz[1])?, num(cols.xyz[2])?));
                if let (Some((c, scale)), Some(r)) = (cols.radius, frame.radius.as_mut()) {
                    r.push(num(c)? * scale);
                }
            }
            frames.push(frame);
        } else {
            // Another item (TIME, UNITS, …): skip its value lines.
            while lines.peek().is_some_and(|(_, l)| !l.starts_with("ITEM:")) {
                lines.next();
            }
        }
    }
    if step.is_some() || atoms.is_some() {
        return Err(at(last_line, "file ends before the ITEM: ATOMS of the last frame".into()));
    }
    if frames.is_empty() {
        return Err((None, "no frames (no ITEM: ATOMS section); is this a LAMMPS/LIGGGHTS text dump?".into()));
    }
    Ok(frames)
}

/// `s`, cut to at most 40 characters for messages.
fn shorten(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(40).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_FRAMES: &str = "ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp pp ff
-5.0000000000000003e-02 5.0000000000000003e-02
-0.05 0.05
0 0.1
ITEM: ATOMS id type x y z ix iy iz vx vy vz fx fy fz omegax omegay omegaz radius 
1 1 0.01 0.02 0.03 0 0 0 0 0 0 0 0 0 0 0 0 0.001 
3 2 -0.01 0 5e-2 0 0 0 0 0 -1 0 0 0 0 0 0 0.0015 
2 1 0 0 0.001 0 0 0 0 0 0 0 0 0 0 0 0 0.001 
ITEM: TIMESTEP
1000
ITEM: TIME
0.001
ITEM: NUMBER OF ATOMS
2
ITEM: BOX BOUNDS xy xz yz pp pp ff
-0.05 0.05 0
-0.05 0.05 0
0 0.1 0
ITEM: ATOMS type id z y x
2 3 0.049 0 -0.01
1 1 0.029 0.02 0.01
";

    #[test]
    fn reads_two_frames_with_columns_in_any_order() {
        let frames = parse_dump(TWO_FRAMES).unwrap();
        assert_eq!(frames.len(), 2);
        let a = &frames[0];
        assert_eq!(a.step, 0);
        assert_eq!(a.id, vec![1, 3, 2]);
        assert_eq!(a.species, vec![1, 2, 1]);
        assert_eq!(a.position[1], DVec3::new(-0.01, 0.0, 0.05));
        assert_eq!(a.radius, Some(vec![0.001, 0.0015, 0.001]));
        let b = &frames[1];
        assert_eq!(b.step, 1000);
        assert_eq!(b.id, vec![3, 1]);
        assert_eq!(b.species, vec![2, 1]);
        assert_eq!(b.position, vec![DVec3::new(-0.01, 0.0, 0.049), DVec3::new(0.01, 0.02, 0.029)]);
        assert_eq!(b.radius, None);
    }

    #[test]
    fn diameter_is_halved_and_unwrapped_coordinates_are_accepted() {
        let text = concat!(
            "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n",
            "ITEM: ATOMS type xu yu zu diameter\n4 0.1 0.2 0.3 0.004\n"
        );
        let f = parse_dump(text).unwrap();
        assert_eq!(f[0].id, vec![1]);
        assert_eq!(f[0].species, vec![4]);
        assert_eq!(f[0].position, vec![DVec3::new(0.1, 0.2, 0.3)]);
        assert_eq!(f[0].radius, Some(vec![0.002]));
    }

    #[test]
    fn errors_name_the_file_the_line_and_the_problem() {
        let dir = std::env::temp_dir().join(format!("granmix-io-dump-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.dump");
        for (from, to, line, needle) in [
            ("ATOMS type id z y x", "ATOMS type id z x", 23, "no column \"y\""),
            ("ATOMS id type x y", "ATOMS id kind x y", 9, "no column \"type\""),
            ("3 2 -0.01 0 5e-2", "3 2 -0.01 0 zz", 11, "column \"z\": \"zz\" is not a number"),
            ("1 1 0.029 0.02 0.01\n", "1 1 0.029 0.02\n", 25, "4 values on an atom line, but ITEM: ATOMS names 5"),
            ("1 1 0.029 0.02 0.01\n", "", 24, "file ends after 1 of the 2 atoms of time step 1000"),
            ("TIMESTEP\n1000", "TIMESTEP\n1e3", 14, "time step \"1e3\""),
            ("0 0.1 0\n", "0 0.1 zero\n", 22, "BOX BOUNDS"),
            ("ITEM: NUMBER OF ATOMS\n2\n", "", 21, "ITEM: ATOMS before ITEM: NUMBER OF ATOMS"),
            ("\n3 2", "\n3 2.5", 11, "column \"type\": \"2.5\" is not a whole number"),
            ("\n3 2", "\n-3 2", 11, "column \"id\": \"-3\" is negative"),
        ] {
            assert!(TWO_FRAMES.contains(from), "{from}");
            std::fs::write(&path, TWO_FRAMES.replacen(from, to, 1)).unwrap();
            let e = read_dump(&path).unwrap_err();
            assert_eq!(e.line, Some(line), "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("bad.dump:{line}: ")) && msg.contains(needle),
                "{msg}\nshould contain {needle}"
            );
        }
        std::fs::write(&path, "hello\n").unwrap();
        assert!(read_dump(&path).unwrap_err().to_string().contains("bad.dump:1: expected an \"ITEM:\" line"));
        std::fs::write(&path, "").unwrap();
        assert!(read_dump(&path).unwrap_err().to_string().contains("no frames"));
        assert!(read_dump(&dir.join("none.dump")).unwrap_err().to_string().contains("cannot read"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
