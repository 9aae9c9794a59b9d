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
//! (`ITEM: TIME`, `ITEM: UNITS`, …) are skipped; `vx`, `vy`, `vz` and the box bounds are kept
//! when present. Values are in the units of the run (SI for granmix comparisons).
//!
//! [`write_dump`] writes frames in this format (e.g. [`DumpFrame::of_world`] of a granmix run,
//! for LIGGGHTS post-processing tools), and [`read_dump`] reads them back bit for bit.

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
    /// Velocity [length unit per time unit, m/s for SI runs], when the dump has the columns
    /// `vx`, `vy` and `vz`.
    pub velocity: Option<Vec<DVec3>>,
    /// Box `(lo, hi)` [length unit of the run] of `ITEM: BOX BOUNDS` (the first two numbers of
    /// each line: the bounding box for a triclinic box); `None` only for frames built in code.
    pub bounds: Option<(DVec3, DVec3)>,
}

impl DumpFrame {
    /// The particles of `world` as a frame of time step `step` [-]: id = particle id + 1, type
    /// = material id + 1 (LIGGGHTS counts from 1), positions, velocities and radii, the box
    /// `bounds` [m] (`None`: written as the particles' bounding box).
    pub fn of_world(world: &granmix_sim::World, step: u64, bounds: Option<(DVec3, DVec3)>) -> Self {
        let p = &world.particles;
        DumpFrame {
            step,
            id: p.id.iter().map(|i| u64::from(i.0) + 1).collect(),
            species: p.material.iter().map(|m| i32::from(m.0) + 1).collect(),
            position: p.position.clone(),
            radius: Some(p.radius.clone()),
            velocity: Some(p.velocity.clone()),
            bounds,
        }
    }
}

/// Writes `frames` as a LIGGGHTS `dump custom` text file, atomically (temporary file, fsync,
/// rename), each frame as
///
/// ```text
/// ITEM: TIMESTEP / ITEM: NUMBER OF ATOMS / ITEM: BOX BOUNDS ff ff ff / ITEM: ATOMS id type x y z vx vy vz radius
/// ```
///
/// with the columns `vx vy vz` and `radius` only where the frame has them, and the frame's
/// `bounds` (or, when `None`, the particles' bounding box, radii included). Numbers are written
/// in Rust's shortest round-trip form, so [`read_dump`] reads the frames back bit for bit.
///
/// ```
/// use glam::DVec3;
/// use granmix_io::dump::{read_dump, write_dump, DumpFrame};
/// let frame = DumpFrame {
///     step: 1000,
///     id: vec![1, 2],
///     species: vec![1, 2],
///     position: vec![DVec3::new(0.01, 0.02, 1.0 / 3.0), DVec3::new(-0.02, 0.0, 0.005)],
///     radius: Some(vec![2e-3, 1e-3]),
///     velocity: Some(vec![DVec3::ZERO, DVec3::new(0.0, 0.0, -0.1)]),
///     bounds: Some((DVec3::new(-0.06, -0.06, 0.0), DVec3::new(0.06, 0.06, 0.12))),
/// };
/// let path = std::env::temp_dir().join(format!("granmix-doc-{}.dump", std::process::id()));
/// write_dump(&path, std::slice::from_ref(&frame)).unwrap();
/// assert_eq!(read_dump(&path).unwrap(), vec![frame]);
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_dump(path: &Path, frames: &[DumpFrame]) -> Result<(), crate::atomic::AtomicWriteError> {
    crate::atomic::write(path, dump_text(frames))
}

/// The text [`write_dump`] writes.
pub fn dump_text(frames: &[DumpFrame]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    for f in frames {
        let n = f.position.len();
        let radius = f.radius.as_deref();
        let (lo, hi) = f.bounds.unwrap_or_else(|| {
            (0..n).fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), k| {
                let r = radius.map_or(0.0, |r| r[k]);
                (lo.min(f.position[k] - r), hi.max(f.position[k] + r))
            })
        });
        let _ = write!(
            s,
            "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n{:?} {:?}\n{:?} {:?}\n{:?} {:?}\nITEM: ATOMS id type x y z{}{}\n",
            f.step,
            lo.x,
            hi.x,
            lo.y,
            hi.y,
            lo.z,
            hi.z,
            if f.velocity.is_some() { " vx vy vz" } else { "" },
            if radius.is_some() { " radius" } else { "" },
        );
        for k in 0..n {
            let x = f.position[k];
            let id = f.id.get(k).copied().unwrap_or(k as u64 + 1);
            let _ = write!(s, "{id} {} {:?} {:?} {:?}", f.species.get(k).copied().unwrap_or(1), x.x, x.y, x.z);
            if let Some(v) = &f.velocity {
                let _ = write!(s, " {:?} {:?} {:?}", v[k].x, v[k].y, v[k].z);
            }
            if let Some(r) = radius {
                let _ = write!(s, " {:?}", r[k]);
            }
            s.push('\n');
        }
    }
    s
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
    velocity: Option<[usize; 3]>,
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
            velocity: match (col("vx"), col("vy"), col("vz")) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            },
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
    let mut bounds: Option<(DVec3, DVec3)> = None;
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
            let (mut lo, mut hi) = (DVec3::ZERO, DVec3::ZERO);
            for axis in 0..3 {
                let (k, v) = value_line("BOX BOUNDS")?;
                let nums: Vec<f64> = v.split_ascii_whitespace().map_while(|t| t.parse::<f64>().ok()).collect();
                if !(2..=3).contains(&nums.len()) || nums.len() != v.split_ascii_whitespace().count() {
                    return Err(at(k, format!("expected 2 or 3 numbers of BOX BOUNDS, found \"{}\"", shorten(v))));
                }
                (lo[axis], hi[axis]) = (nums[0], nums[1]);
            }
            bounds = Some((lo, hi));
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
                velocity: cols.velocity.map(|_| Vec::with_capacity(n.min(1 << 24))),
                bounds: bounds.take(),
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
                if let (Some([cx, cy, cz]), Some(v)) = (cols.velocity, frame.velocity.as_mut()) {
                    v.push(DVec3::new(num(cx)?, num(cy)?, num(cz)?));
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
    fn written_frames_read_back_bit_for_bit() {
        let awkward = [1.0 / 3.0, -0.0, 1e-300, 5e-324, 123456.789e10, -2.5e-7];
        let mut frames = Vec::new();
        for (step, n) in [(0u64, 5usize), (1000, 3)] {
            let x = |k: usize, c: usize| awkward[(k + c) % awkward.len()] + 0.01 * k as f64;
            frames.push(DumpFrame {
                step,
                id: (0..n as u64).map(|k| 10 + k).collect(),
                species: (0..n).map(|k| 1 + (k % 2) as i32).collect(),
                position: (0..n).map(|k| DVec3::new(x(k, 0), x(k, 1), x(k, 2))).collect(),
                radius: Some((0..n).map(|k| 1e-3 + k as f64 / 7e4).collect()),
                velocity: Some((0..n).map(|k| DVec3::new(x(k, 3), -x(k, 4), x(k, 5))).collect()),
                bounds: Some((DVec3::new(-0.06, -1.0 / 7.0, 0.0), DVec3::new(0.06, 1.0 / 7.0, 0.12))),
            });
        }
        // A frame without velocities, radii and box: the box comes back as the particles' extent.
        let bare = DumpFrame {
            step: 7,
            id: vec![1],
            species: vec![3],
            position: vec![DVec3::splat(0.1)],
            ..Default::default()
        };
        frames.push(bare);
        let dir = std::env::temp_dir().join(format!("granmix-io-dump-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.dump");
        write_dump(&path, &frames).unwrap();
        let back = read_dump(&path).unwrap();
        assert_eq!(back.len(), 3);
        let bits = |v: &[DVec3]| v.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        for (a, b) in frames.iter().zip(&back).take(2) {
            assert_eq!((a.step, &a.id, &a.species), (b.step, &b.id, &b.species));
            assert_eq!(bits(&a.position), bits(&b.position));
            assert_eq!(bits(a.velocity.as_ref().unwrap()), bits(b.velocity.as_ref().unwrap()));
            let r = |f: &DumpFrame| f.radius.as_ref().unwrap().iter().map(|r| r.to_bits()).collect::<Vec<_>>();
            assert_eq!(r(a), r(b));
            assert_eq!(a.bounds, b.bounds);
        }
        assert_eq!((back[2].radius.as_ref(), back[2].velocity.as_ref()), (None, None));
        assert_eq!(back[2].bounds, Some((DVec3::splat(0.1), DVec3::splat(0.1))));
        assert_eq!(back[2].position, frames[2].position);
        assert!(!dir.join("out.dump.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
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
