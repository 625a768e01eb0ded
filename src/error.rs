//! One error type for everything a user can get wrong, so every message names where.

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong and where: the file, the 1-based line and the field when known.
#[derive(Debug)]
pub struct Error {
    pub path: Option<PathBuf>,
    pub line: Option<usize>,
    pub field: Option<String>,
    pub message: String,
    /// A usage error (a flag's value, flags that contradict each other): exit status 2, where
    /// an error in the data or at run time is 1.
    pub usage: bool,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn new(message: impl Into<String>) -> Self {
        Error {
            path: None,
            line: None,
            field: None,
            message: message.into(),
            usage: false,
        }
    }

    /// An error in an input file at a line (1-based) and, optionally, a named field.
    pub fn at(path: &Path, line: usize, field: Option<&str>, message: impl Into<String>) -> Self {
        Error {
            path: Some(path.to_path_buf()),
            line: Some(line),
            field: field.map(str::to_string),
            message: message.into(),
            usage: false,
        }
    }

    /// An error about a whole file (missing, unreadable, empty).
    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        Error {
            path: Some(path.to_path_buf()),
            line: None,
            field: None,
            message: message.into(),
            usage: false,
        }
    }

    /// A usage error: what the user asked for cannot be done as asked.
    pub fn usage(message: impl Into<String>) -> Self {
        Error {
            usage: true,
            ..Error::new(message)
        }
    }

    /// The same error, counted as a usage error.
    pub fn as_usage(self) -> Self {
        Error {
            usage: true,
            ..self
        }
    }

    pub fn io(path: &Path, err: std::io::Error) -> Self {
        Error::file(path, err.to_string())
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}", p.display())?;
            if let Some(l) = self.line {
                write!(f, ":{l}")?;
            }
            if let Some(c) = &self.field {
                write!(f, ": field '{c}'")?;
            }
            write!(f, ": ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for Error {}
