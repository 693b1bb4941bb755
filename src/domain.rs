//! Domains: unbounded space and the tracer-centred cube of side `L` with periodic or antipodal
//! re-injection. One function, [`Domain::fold_run`], folds a straight run into its pieces
//! inside the cube.
//!
//! Positions are those of the swimmer relative to the tracer, `p = x_swimmer − x_tracer`; the
//! cube is `[−L/2, L/2]³` centred on the tracer.
//!
//! IMPLEMENTATION PENDING (owned by the domain helper).

use nalgebra::Vector3;

/// Re-injection convention at the faces of the cube.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Boundary {
    /// No box: all space.
    Unbounded,
    /// Leaving at `p` through a face re-enters at `p − L e_face` (minimum image).
    Periodic,
    /// Leaving at `p` re-enters at `−p` ("diametrically opposite"), same direction.
    Antipodal,
}

impl Boundary {
    /// Name used in scenes and CSV output.
    pub fn name(&self) -> &'static str {
        match self {
            Boundary::Unbounded => "unbounded",
            Boundary::Periodic => "periodic",
            Boundary::Antipodal => "antipodal",
        }
    }
}

/// One straight piece of a folded run, inside the cube.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// Start (swimmer relative to tracer), length.
    pub start: Vector3<f64>,
    /// End, `start + length k` (clamped into the cube).
    pub end: Vector3<f64>,
    /// Length of the piece (≥ 0).
    pub length: f64,
}

/// A domain: boundary convention and box side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    bc: Boundary,
    side: f64,
}
