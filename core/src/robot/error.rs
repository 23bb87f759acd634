//! The error type of robot loading. Every variant names the file at fault and, where a TOML
//! key is at fault, that key, so a message like
//! ``robots/hrp2.toml: key `cop_margin_m`: must be smaller than half the sole width (0.069 m), got 0.08``
//! points at the line to fix.

use std::path::{Path, PathBuf};

/// Why a robot description could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// The robot TOML file could not be read (missing file, permissions, not UTF-8).
    #[error("{}: cannot read the robot file: {source}", .path.display())]
    Io {
        /// The TOML file.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },

    /// The TOML file is not valid TOML or does not match the schema: syntax error (the message
    /// gives line and column), unknown key, missing required key or wrong value type. The
    /// message is toml's own and names the key.
    #[error("{}: {message}", .path.display())]
    Toml {
        /// The TOML file.
        path: PathBuf,
        /// toml's message (with line, column and key where toml knows them).
        message: String,
    },

    /// A value is well-typed but not acceptable (out of range, inconsistent with another value
    /// or with the URDF).
    #[error("{}: key `{key}`: {reason}", .path.display())]
    Invalid {
        /// The TOML file.
        path: PathBuf,
        /// The offending key, dotted for tables (`timing.single_support_s`).
        key: String,
        /// What is wrong, with the value found.
        reason: String,
    },

    /// The URDF named by the TOML key `urdf` could not be read.
    #[error("{}: key `urdf`: cannot read the URDF {}: {source}", .path.display(), .urdf.display())]
    UrdfIo {
        /// The TOML file.
        path: PathBuf,
        /// The URDF path, resolved relative to the TOML file.
        urdf: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },

    /// The URDF could not be parsed by urdf-rs, or its kinematic tree is malformed (no single
    /// root, a joint naming a missing link, a zero joint axis, a negative mass, ...).
    #[error("{}: invalid URDF{}: {message}", .path.display(), named_by_suffix(.referenced_by.as_deref()))]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The TOML file whose key `urdf` names this URDF, when loading a robot file.
        referenced_by: Option<PathBuf>,
        /// urdf-rs's message, or what is wrong with the tree.
        message: String,
    },

    /// A link named in the TOML file is not in the URDF.
    #[error(
        "{}: key `{key}`: link `{link}` is not in {}; available links: {}",
        .path.display(), .urdf.display(), .available.join(", ")
    )]
    MissingLink {
        /// The TOML file.
        path: PathBuf,
        /// The key naming the link (`left_sole_link` or `right_sole_link`).
        key: String,
        /// The URDF file.
        urdf: PathBuf,
        /// The link that was asked for.
        link: String,
        /// The links the URDF does have, in file order.
        available: Vec<String>,
    },

    /// A sole link has no `<box>` in its collision (or, failing that, visual) geometry, or the
    /// box is not aligned with the sole frame, so the sole rectangle cannot be read from it.
    #[error("{}: key `{key}`: sole link `{link}` in {}: {reason}", .path.display(), .urdf.display())]
    SoleGeometry {
        /// The TOML file.
        path: PathBuf,
        /// The key naming the link.
        key: String,
        /// The URDF file.
        urdf: PathBuf,
        /// The sole link.
        link: String,
        /// What is missing or wrong.
        reason: String,
    },
}

fn named_by_suffix(toml: Option<&Path>) -> String {
    match toml {
        Some(p) => format!(" (named by key `urdf` in {})", p.display()),
        None => String::new(),
    }
}

impl RobotError {
    /// Shorthand for [`RobotError::Invalid`].
    pub(crate) fn invalid(path: &Path, key: &str, reason: impl Into<String>) -> Self {
        RobotError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            reason: reason.into(),
        }
    }

    /// The TOML key at fault, when one is.
    pub fn key(&self) -> Option<&str> {
        match self {
            RobotError::Invalid { key, .. }
            | RobotError::MissingLink { key, .. }
            | RobotError::SoleGeometry { key, .. } => Some(key),
            RobotError::UrdfIo { .. } => Some("urdf"),
            RobotError::Urdf { referenced_by, .. } => referenced_by.as_ref().map(|_| "urdf"),
            RobotError::Io { .. } | RobotError::Toml { .. } => None,
        }
    }
}
