//! One error type for the whole master. Every error carries what a user needs to find the
//! cause: the FMU instance (component) it concerns, the variable, the simulation time and the
//! file, each where it applies, and the FMU's own log messages when the FMU returned a status.

use std::fmt;
use std::path::{Path, PathBuf};

/// An error of the master, with its context.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// What went wrong, in words.
    pub message: String,
    /// The component (FMU instance) concerned.
    pub instance: Option<String>,
    /// The variable concerned (the FMU's variable name).
    pub variable: Option<String>,
    /// The simulation time at which it happened (s).
    pub time: Option<f64>,
    /// The file concerned (an archive, an .ssd, an .ssv, a modelDescription.xml).
    pub file: Option<PathBuf>,
    /// What the FMU logged just before (for status errors).
    pub fmu_log: Vec<String>,
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn new(message: impl Into<String>) -> Self {
        Error {
            message: message.into(),
            instance: None,
            variable: None,
            time: None,
            file: None,
            fmu_log: Vec::new(),
        }
    }
    pub fn instance(mut self, name: impl Into<String>) -> Self {
        self.instance = Some(name.into());
        self
    }
    pub fn variable(mut self, name: impl Into<String>) -> Self {
        self.variable = Some(name.into());
        self
    }
    pub fn at(mut self, time: f64) -> Self {
        self.time = Some(time);
        self
    }
    pub fn file(mut self, path: impl AsRef<Path>) -> Self {
        self.file = Some(path.as_ref().to_path_buf());
        self
    }
    /// Adds the context only where it is not set yet.
    pub fn or_instance(mut self, name: &str) -> Self {
        self.instance.get_or_insert_with(|| name.to_string());
        self
    }
    pub fn or_at(mut self, time: f64) -> Self {
        self.time.get_or_insert(time);
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.message)?;
        let mut context = Vec::new();
        if let Some(i) = &self.instance {
            context.push(format!("instance '{i}'"));
        }
        if let Some(v) = &self.variable {
            context.push(format!("variable '{v}'"));
        }
        if let Some(t) = self.time {
            context.push(format!("time {} s", seconds(t)));
        }
        if let Some(p) = &self.file {
            context.push(format!("file {}", p.display()));
        }
        if !context.is_empty() {
            write!(f, " [{}]", context.join(", "))?;
        }
        for line in &self.fmu_log {
            write!(f, "\n  FMU log: {line}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {}

impl Error {
    /// An I/O failure, naming what was being done and the file: there is deliberately no
    /// `From<io::Error>`, since a bare `?` would lose the path.
    pub fn io(doing: &str, path: impl AsRef<Path>, e: std::io::Error) -> Self {
        let path = path.as_ref();
        Error::new(format!("cannot {doing} {}: {e}", path.display())).file(path)
    }
}

/// A simulation time as messages show it: 12 decimals, trailing zeros dropped (6 * 0.1
/// shows as 0.6, not 0.6000000000000001).
pub(crate) fn seconds(t: f64) -> String {
    let shown = format!("{t:.12}");
    shown
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}
