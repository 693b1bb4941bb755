//! Error classes: every library error says whether it is bad input, a failure while running,
//! or an interruption ([`ErrorClass`]), and that class sets the exit code of the binary
//! ([`ErrorClass::exit_code`]).

use crate::interrupt::EXIT_INTERRUPTED;

/// The class of an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// The input is wrong (a scene key, a flag, a journal of another run, an output folder that
    /// may not be used): exit code 2.
    BadInput,
    /// A failure while running (files, threads): exit code 1.
    Runtime,
    /// The run was interrupted by SIGINT or SIGTERM (its journal is valid): exit code
    /// [`EXIT_INTERRUPTED`] (3).
    Interrupted,
}

impl ErrorClass {
    /// The exit code of this class: 2, 1 or [`EXIT_INTERRUPTED`].
    pub fn exit_code(self) -> u8 {
        match self {
            ErrorClass::BadInput => 2,
            ErrorClass::Runtime => 1,
            ErrorClass::Interrupted => EXIT_INTERRUPTED,
        }
    }
}

/// An error that knows its [`ErrorClass`]. Every error type of the library implements it;
/// an error that wraps another (`#[error(transparent)]`) answers with the wrapped one's class.
pub trait Classify {
    /// The class of this error.
    fn class(&self) -> ErrorClass;
}

/// An interrupted run (SIGINT or SIGTERM): what was kept and how to continue.
#[derive(Debug, thiserror::Error)]
#[error("interrupted {0}")]
pub struct Interrupted(pub String);

impl Classify for Interrupted {
    fn class(&self) -> ErrorClass {
        ErrorClass::Interrupted
    }
}
