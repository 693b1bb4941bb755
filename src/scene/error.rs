//! Scene errors: every one names the file (or `command line`), the key as a dotted path
//! (`swimmer.run.length`), the value and the allowed range, on one line.
//!
//! The binary prints them as `error: {err}` and exits with code 2.

use std::fmt;

/// Why a scene could not be loaded. `Display` gives the full one-line message, starting with
/// the file label (the path as given, or `command line`).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    // The cause is the error's source, which error reports print after it: not repeated here.
    #[error("{file}: cannot read the scene file")]
    Io {
        /// File label.
        file: String,
        /// The operating-system error.
        #[source]
        os_error: std::io::Error,
    },
    /// The path is not a regular file.
    #[error("{file}: not a regular file (a scene is a TOML text file)")]
    NotAFile {
        /// File label.
        file: String,
    },
    /// The file is larger than a scene can be.
    #[error("{file}: {bytes} bytes, more than the {max} a scene file may have")]
    TooLarge {
        /// File label.
        file: String,
        /// Its size (bytes).
        bytes: u64,
        /// [`super::MAX_SCENE_BYTES`].
        max: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{file}: not UTF-8 text (a scene is a TOML text file)")]
    NotText {
        /// File label.
        file: String,
    },
    /// The text is not valid TOML.
    #[error("{file}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// File label.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What the TOML parser expected.
        message: String,
    },
    /// The TOML is valid but does not have the scene's shape: an unknown key, a wrong type, a
    /// missing required key, an unknown name.
    #[error("{file}{}: {key}: {message}", fmt_pos(*.line, *.column))]
    Shape {
        /// File label.
        file: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// 1-based column, when known.
        column: Option<usize>,
        /// Dotted key path (`swimmer.run.length`; `(top level)` for the document).
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("{file}: {key} = {value}: {rule}")]
    Value {
        /// File label.
        file: String,
        /// Dotted key path.
        key: String,
        /// The value as the user wrote it (numbers in TOML notation: `nan`, `inf`).
        value: String,
        /// The allowed range, e.g. `must be a finite number > 0`.
        rule: String,
    },
    /// A rule that involves a whole table or several keys (e.g. exactly one of three keys).
    #[error("{file}: {key}: {message}")]
    Rule {
        /// File label.
        file: String,
        /// Dotted key path of the table or key concerned.
        key: String,
        /// The rule that was broken.
        message: String,
    },
}

impl crate::error::Classify for SceneError {
    /// Every scene error is of the input (an unreadable file included: it names the scene).
    fn class(&self) -> crate::error::ErrorClass {
        crate::error::ErrorClass::BadInput
    }
}

fn fmt_pos(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

impl SceneError {
    /// The file label the error names.
    pub fn file(&self) -> &str {
        match self {
            SceneError::Io { file, .. }
            | SceneError::NotAFile { file }
            | SceneError::TooLarge { file, .. }
            | SceneError::NotText { file }
            | SceneError::Syntax { file, .. }
            | SceneError::Shape { file, .. }
            | SceneError::Value { file, .. }
            | SceneError::Rule { file, .. } => file,
        }
    }

    /// The dotted key path the error names, if any (`None` for I/O and syntax errors).
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Io { .. }
            | SceneError::NotAFile { .. }
            | SceneError::TooLarge { .. }
            | SceneError::NotText { .. }
            | SceneError::Syntax { .. } => None,
            SceneError::Shape { key, .. }
            | SceneError::Value { key, .. }
            | SceneError::Rule { key, .. } => Some(key),
        }
    }

    /// Rename the key with `rename` (return `None` to keep a key as it is). For the command
    /// line, which builds a [`super::raw::RawScene`] from flags: map `swimmer.run.length` to
    /// `--lambda` so that messages name the flag the user typed. Key names inside a
    /// [`SceneError::Rule`] message are left as they are.
    pub fn rename_key(mut self, rename: impl Fn(&str) -> Option<String>) -> Self {
        match &mut self {
            SceneError::Shape { key, .. }
            | SceneError::Value { key, .. }
            | SceneError::Rule { key, .. } => {
                if let Some(k) = rename(key) {
                    *key = k;
                }
            }
            SceneError::Io { .. }
            | SceneError::NotAFile { .. }
            | SceneError::TooLarge { .. }
            | SceneError::NotText { .. }
            | SceneError::Syntax { .. } => {}
        }
        self
    }
}

/// A number as TOML would write it (see [`crate::numfmt::short`]).
pub use crate::numfmt::short as fmt_num;

/// Wrapper that displays an `f64` with [`fmt_num`].
pub(crate) struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&fmt_num(self.0))
    }
}
