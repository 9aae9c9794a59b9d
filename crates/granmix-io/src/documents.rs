//! RON and JSON documents: scenarios, studies and datasets are read as RON (a UTF-8 byte-order
//! mark skipped, errors at their line and column), run manifests, summaries and analyses are
//! written as pretty JSON, and both are written atomically ([`crate::atomic`]). The types
//! stay with their owners; this module only knows the formats.
//!
//! ```
//! #[derive(serde::Serialize, serde::Deserialize, Debug, PartialEq)]
//! struct Spec { name: String, speed: f64 }
//! let path = std::env::temp_dir().join(format!("granmix-documents-doc-{}.ron", std::process::id()));
//! granmix_io::documents::write_ron(&path, &Spec { name: "a".into(), speed: 400.0 }).unwrap();
//! let back: Spec = granmix_io::documents::read_ron(&path).unwrap();
//! assert_eq!(back.speed, 400.0);
//! let e = granmix_io::documents::parse_ron::<Spec>("(name: \"a\",\n speed: fast)", &path).unwrap_err();
//! assert_eq!(e.at, Some((2, 8)));
//! # std::fs::remove_file(&path).unwrap();
//! ```

use crate::atomic;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A document that could not be read, parsed or written.
#[derive(Debug)]
pub struct DocumentError {
    /// The file.
    pub path: PathBuf,
    /// Line and column (1-based) where the problem is, when it is at a place in the text.
    pub at: Option<(usize, usize)>,
    /// What is wrong.
    pub reason: String,
}

impl std::fmt::Display for DocumentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.at {
            Some((line, col)) => write!(f, "{}: line {line}, column {col}: {}", self.path.display(), self.reason),
            None => write!(f, "{}: {}", self.path.display(), self.reason),
        }
    }
}

impl std::error::Error for DocumentError {}

impl From<atomic::AtomicWriteError> for DocumentError {
    fn from(e: atomic::AtomicWriteError) -> Self {
        Self { path: e.path, at: None, reason: format!("cannot write ({})", e.source) }
    }
}

/// The text of `path`, which must be UTF-8; an invalid byte is reported at its line and column.
pub fn read_text(path: &Path) -> Result<String, DocumentError> {
    let bytes = std::fs::read(path).map_err(|e| DocumentError {
        path: path.to_path_buf(),
        at: None,
        reason: format!("cannot read it ({e}); check the path"),
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = good.iter().filter(|&&b| b == b'\n').count() + 1;
        let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
        let col = String::from_utf8_lossy(&good[start..]).chars().count() + 1;
        DocumentError {
            path: path.to_path_buf(),
            at: Some((line, col)),
            reason: format!(
                "byte 0x{:02x} is not valid UTF-8 (a Latin-1 or Windows-1252 character?); save the file as UTF-8",
                e.as_bytes()[good.len()]
            ),
        }
    })
}

/// Parses `text`, the contents of `path`, as RON (a UTF-8 byte-order mark is skipped; the
/// line and column of an error count from after it).
pub fn parse_ron<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, DocumentError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    ron::from_str(text).map_err(|e| DocumentError {
        path: path.to_path_buf(),
        at: Some((e.span.start.line, e.span.start.col)),
        reason: e.code.to_string(),
    })
}

/// Reads and parses the RON document `path`.
pub fn read_ron<T: DeserializeOwned>(path: &Path) -> Result<T, DocumentError> {
    parse_ron(&read_text(path)?, path)
}

/// `value` as pretty RON, the form granmix writes its documents in.
pub fn ron_string<T: Serialize + ?Sized>(value: &T) -> Result<String, String> {
    ron::ser::to_string_pretty(value, ron::ser::PrettyConfig::default()).map_err(|e| e.to_string())
}

/// Writes `value` to `path` as pretty RON, atomically.
pub fn write_ron<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), DocumentError> {
    let text = ron_string(value).map_err(|reason| DocumentError { path: path.to_path_buf(), at: None, reason })?;
    Ok(atomic::write(path, text)?)
}

/// Writes `value` to `path` as pretty JSON, atomically.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), DocumentError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| DocumentError {
        path: path.to_path_buf(),
        at: None,
        reason: format!("cannot encode it as JSON ({e})"),
    })?;
    Ok(atomic::write(path, text)?)
}

/// Reads the JSON document `path`.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, DocumentError> {
    let text = read_text(path)?;
    serde_json::from_str(&text).map_err(|e| DocumentError {
        path: path.to_path_buf(),
        at: Some((e.line(), e.column())),
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Spec {
        name: String,
        speed: f64,
        #[serde(default)]
        note: Option<String>,
    }

    fn folder(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("granmix-io-documents-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn ron_and_json_round_trip() {
        let dir = folder("round-trip");
        let spec = Spec { name: "tiny".into(), speed: 0.1 + 0.2, note: None };
        write_ron(&dir.join("a.ron"), &spec).unwrap();
        assert_eq!(read_ron::<Spec>(&dir.join("a.ron")).unwrap(), spec);
        write_json(&dir.join("a.json"), &spec).unwrap();
        assert_eq!(read_json::<Spec>(&dir.join("a.json")).unwrap(), spec);
        assert!(std::fs::read_to_string(dir.join("a.json")).unwrap().contains("\n  \"name\": \"tiny\""));
        std::fs::write(dir.join("bom.ron"), "\u{feff}(name: \"b\", speed: 1.0)").unwrap();
        assert_eq!(read_ron::<Spec>(&dir.join("bom.ron")).unwrap().name, "b");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_give_the_file_line_and_column() {
        let dir = folder("errors");
        let path = dir.join("bad.ron");
        std::fs::write(&path, "(\n    name: \"b\",\n    speed: \"fast\",\n)").unwrap();
        let e = read_ron::<Spec>(&path).unwrap_err();
        assert_eq!(e.at, Some((3, 11)), "{e}");
        assert!(e.to_string().starts_with(&format!("{}: line 3, column 11: ", path.display())), "{e}");
        std::fs::write(&path, b"(name: \"caf\xe9\", speed: 1.0)").unwrap();
        let e = read_ron::<Spec>(&path).unwrap_err();
        assert_eq!(e.at, Some((1, 12)), "{e}");
        assert!(e.reason.contains("0xe9"), "{e}");
        let e = read_ron::<Spec>(&dir.join("none.ron")).unwrap_err().to_string();
        assert!(e.contains("none.ron: cannot read it"), "{e}");
        std::fs::write(dir.join("bad.json"), "{\n  \"name\": 3\n}").unwrap();
        let e = read_json::<Spec>(&dir.join("bad.json")).unwrap_err();
        assert_eq!(e.at.map(|a| a.0), Some(2), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
