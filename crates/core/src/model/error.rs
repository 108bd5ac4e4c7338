//! Errors of model loading: each names the file, the element and the problem.

use std::fmt;

/// A URDF that cannot become a [`super::Model`].
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// The file could not be read.
    Io {
        /// File name.
        source_name: String,
        /// What the OS said.
        message: String,
    },
    /// The XML is not a URDF robot.
    Parse {
        /// File name.
        source_name: String,
        /// What the parser said.
        message: String,
    },
    /// The text exceeds a limit checked before parsing (size, nesting depth; see
    /// [`super::MAX_URDF_BYTES`], [`super::MAX_URDF_DEPTH`]).
    Limit {
        /// File name.
        source_name: String,
        /// Which limit, and where.
        problem: String,
    },
    /// A joint or link is wrong; `element` is e.g. `joint 'Neck_1_Pitch'`.
    Invalid {
        /// File name.
        source_name: String,
        /// The offending element.
        element: String,
        /// The problem.
        problem: String,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io {
                source_name,
                message,
            } => write!(f, "{source_name}: cannot read: {message}"),
            ModelError::Parse {
                source_name,
                message,
            } => write!(f, "{source_name}: not a valid URDF: {message}"),
            ModelError::Limit {
                source_name,
                problem,
            } => write!(f, "{source_name}: refused before parsing: {problem}"),
            ModelError::Invalid {
                source_name,
                element,
                problem,
            } => write!(f, "{source_name}: {element}: {problem}"),
        }
    }
}

impl std::error::Error for ModelError {}
