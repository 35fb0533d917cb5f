//! Typed errors of the library, one enum per layer, each saying where the problem is.

use std::path::PathBuf;
use thiserror::Error;

/// A case file that cannot be used.
#[derive(Debug, Error)]
pub enum CaseError {
    #[error("{file}: cannot read: {message}", file = .file.display())]
    Io { file: PathBuf, message: String },
    #[error("{file}:{line}:{column}: {message}", file = .file.display())]
    Syntax {
        file: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}{at}: {field}: {message}", file = .file.display(), at = .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        file: PathBuf,
        line: Option<usize>,
        field: String,
        message: String,
    },
}

/// A case field that is wrong: its path (`shafts[0].segments[2].length_m`) and what is wrong
/// with it. What [`crate::case::Case::validate`] returns; [`CaseError::Invalid`] adds the
/// file and line.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{path}: {problem}")]
pub struct FieldError {
    /// Field path in the case file.
    pub path: String,
    /// What is wrong with it.
    pub problem: String,
}

impl FieldError {
    /// The problem `problem` at the field path `path`.
    pub fn new(path: impl Into<String>, problem: impl Into<String>) -> Self {
        FieldError {
            path: path.into(),
            problem: problem.into(),
        }
    }
}

/// A model that cannot be assembled or solved from a valid case.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("{field}: {message}")]
    Input { field: String, message: String },
    #[error("linear algebra failed in {context}: {message}")]
    Numerics { context: String, message: String },
}

impl ModelError {
    pub(crate) fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        ModelError::Input {
            field: field.into(),
            message: message.into(),
        }
    }
    pub(crate) fn numerics(context: impl Into<String>, message: impl Into<String>) -> Self {
        ModelError::Numerics {
            context: context.into(),
            message: message.into(),
        }
    }
}
