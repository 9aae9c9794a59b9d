//! One error type for everything the library does on behalf of a user: [`Error`].
//!
//! Each variant keeps the error of the layer that found the problem (a scenario field, a time
//! step, a file), so that a program can match on it, and [`Error::context`] adds what was being
//! done when it happened. [`std::error::Error::source`] walks from the outermost context to the
//! original cause; [`Error::chain`] prints that walk one cause per line, as the command line does:
//!
//! ```
//! use granmix::Error;
//! let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
//! let e = Error::io("runs/a/scenario.ron", "cannot read", io).context("resuming runs/a");
//! assert_eq!(e.to_string(), "resuming runs/a");
//! assert_eq!(e.chain(), "resuming runs/a\n  caused by: runs/a/scenario.ron: cannot read: no such file");
//! ```

use crate::gap::dataset::DatasetError;
use crate::gap::diagnose::DiagnoseError;
use crate::gap::observe::ObserveError;
use crate::io::atomic::AtomicWriteError;
use crate::io::charts::ChartError;
use crate::io::checkpoint::CheckpointError;
use crate::io::documents::DocumentError;
use crate::io::dump::DumpError;
use crate::io::positions::PositionsError;
use crate::io::stl::StlError;
use crate::io::tables::TableError;
use crate::io::vtk::VtkError;
use crate::scenario::ScenarioError;
use crate::sim::{StartMotionError, StepError};
use crate::study::StudyError;
use crate::tool::ScheduleError;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why granmix could not do what it was asked. The message of every variant names the file, the
/// field or the particle, and what to do; [`Error::chain`] gives it with its causes.
#[derive(Debug)]
#[non_exhaustive]
pub enum Error {
    /// A scenario file cannot be used (its file, field and fix).
    Scenario(ScenarioError),
    /// A study file cannot be used.
    Study(StudyError),
    /// An experiment dataset cannot be read.
    Dataset(DatasetError),
    /// A gap diagnosis cannot be made from the runs it was given.
    Diagnose(DiagnoseError),
    /// A run directory cannot be measured as the data were.
    Observe(ObserveError),
    /// The engine refused a step: time step above the Rayleigh limit, a non-finite position, a
    /// particle leaving the domain.
    Step(StepError),
    /// A tool's motion cannot be started.
    Motion(StartMotionError),
    /// A stirrer speed schedule is invalid.
    Schedule(ScheduleError),
    /// A checkpoint cannot be written or read.
    Checkpoint(CheckpointError),
    /// A mesh file cannot be read or used.
    Mesh(StlError),
    /// A file of particle positions cannot be read or written.
    Positions(PositionsError),
    /// A LIGGGHTS dump cannot be read or written.
    Dump(DumpError),
    /// A VTK file (ParaView frames, mixing maps) cannot be written or read.
    Vtk(VtkError),
    /// A chart cannot be drawn or written.
    Chart(ChartError),
    /// A CSV table cannot be read or written (file, line, column).
    Table(TableError),
    /// A RON or JSON document cannot be read or written (file, line, column).
    Document(DocumentError),
    /// A file could not be written; it keeps its old content.
    Write(AtomicWriteError),
    /// A file or folder could not be read, written or made.
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (`cannot read`, `cannot create the run directory`).
        action: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A run cannot go on, or its input is refused, for a reason no other variant names; the
    /// message says what to do.
    Run(String),
    /// What was being done when `source` happened.
    Context {
        /// What was being done (`resuming runs/a`, `study point 3 of 12`).
        context: String,
        /// What went wrong.
        source: Box<Error>,
    },
}

/// The result of the library's fallible operations.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A file-system error on `path` while doing `action`.
    pub fn io(path: impl AsRef<Path>, action: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), action: action.into(), source }
    }

    /// A refusal or failure described by `message` (which names what to do).
    pub fn run(message: impl Into<String>) -> Self {
        Error::Run(message.into())
    }

    /// This error as the cause of `context` (what was being done).
    pub fn context(self, context: impl Into<String>) -> Self {
        Error::Context { context: context.into(), source: Box::new(self) }
    }

    /// The message and every cause below it, one per line (`caused by: …`), as the command line
    /// prints an error.
    pub fn chain(&self) -> String {
        chain(self)
    }

    /// The innermost granmix error below every [`Error::Context`].
    pub fn root(&self) -> &Error {
        match self {
            Error::Context { source, .. } => source.root(),
            e => e,
        }
    }
}

/// `e` and every cause below it, one per line: the format the command line and the xtask print.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        out.push_str("\n  caused by: ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Scenario(e) => e.fmt(f),
            Error::Study(e) => e.fmt(f),
            Error::Dataset(e) => e.fmt(f),
            Error::Diagnose(e) => e.fmt(f),
            Error::Observe(e) => e.fmt(f),
            Error::Step(e) => e.fmt(f),
            Error::Motion(e) => e.fmt(f),
            Error::Schedule(e) => e.fmt(f),
            Error::Checkpoint(e) => e.fmt(f),
            Error::Mesh(e) => e.fmt(f),
            Error::Positions(e) => e.fmt(f),
            Error::Dump(e) => e.fmt(f),
            Error::Vtk(e) => e.fmt(f),
            Error::Chart(e) => e.fmt(f),
            Error::Table(e) => e.fmt(f),
            Error::Document(e) => e.fmt(f),
            Error::Write(e) => e.fmt(f),
            // The operating system's reason is the source, printed by the chain; the message
            // alone says where and what.
            Error::Io { path, action, source } => write!(f, "{}: {action}: {source}", path.display()),
            Error::Run(m) => f.write_str(m),
            Error::Context { context, .. } => f.write_str(context),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            // A wrapped layer error is this error; its own cause, if any, comes next.
            Error::Scenario(e) => e.source(),
            Error::Study(e) => e.source(),
            Error::Dataset(e) => e.source(),
            Error::Diagnose(e) => e.source(),
            Error::Observe(e) => e.source(),
            Error::Step(e) => e.source(),
            Error::Motion(e) => e.source(),
            Error::Schedule(e) => e.source(),
            Error::Checkpoint(e) => e.source(),
            Error::Mesh(e) => e.source(),
            Error::Positions(e) => e.source(),
            Error::Dump(e) => e.source(),
            Error::Vtk(e) => e.source(),
            Error::Chart(e) => e.source(),
            Error::Table(e) => e.source(),
            Error::Document(e) => e.source(),
            Error::Write(e) => e.source(),
            Error::Io { .. } | Error::Run(_) => None,
            Error::Context { source, .. } => Some(source.as_ref()),
        }
    }
}

macro_rules! from_layer {
    ($($t:ty => $v:ident),* $(,)?) => {
        $(impl From<$t> for Error {
            fn from(e: $t) -> Self {
                Error::$v(e)
            }
        })*
    };
}

from_layer!(
    ScenarioError => Scenario,
    StudyError => Study,
    DatasetError => Dataset,
    DiagnoseError => Diagnose,
    ObserveError => Observe,
    StepError => Step,
    StartMotionError => Motion,
    ScheduleError => Schedule,
    CheckpointError => Checkpoint,
    StlError => Mesh,
    PositionsError => Positions,
    DumpError => Dump,
    VtkError => Vtk,
    ChartError => Chart,
    TableError => Table,
    DocumentError => Document,
    AtomicWriteError => Write,
);

/// A message of the program's own (a command's refusal) as [`Error::Run`].
impl From<String> for Error {
    fn from(message: String) -> Self {
        Error::Run(message)
    }
}

impl From<&str> for Error {
    fn from(message: &str) -> Self {
        Error::Run(message.to_string())
    }
}

/// Adds what was being done to the error of a fallible step: `read(path).context("resuming")?`.
pub trait Context<T> {
    /// The error, if any, as the cause of `context`.
    fn context(self, context: impl Into<String>) -> Result<T>;
    /// As [`Context::context`], the text made only when there is an error.
    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| e.into().context(context))
    }

    fn with_context<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| e.into().context(context()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn the_chain_runs_from_the_context_to_the_cause() {
        let step = StepError::NonFinite { id: crate::sim::ParticleId(7), step: 120 };
        let e: Error = Err::<(), _>(step.clone()).context("mixing at 400 rpm").unwrap_err();
        let e = e.context("study point 3");
        assert_eq!(e.to_string(), "study point 3");
        let lines: Vec<String> = e.chain().lines().map(str::to_string).collect();
        assert_eq!(lines.len(), 3, "{}", e.chain());
        assert_eq!(lines[1], "  caused by: mixing at 400 rpm");
        assert_eq!(lines[2], format!("  caused by: {step}"));
        assert!(matches!(e.root(), Error::Step(StepError::NonFinite { .. })));
        assert!(e.source().is_some());
    }

    #[test]
    fn an_io_error_names_the_path_and_the_action() {
        let e = Error::io("out/mixing.csv", "cannot write", std::io::Error::other("disk full"));
        assert_eq!(e.to_string(), "out/mixing.csv: cannot write: disk full");
        assert!(e.source().is_none());
    }
}
