//! # stir
//!
//! Tracer stirring by dilute suspensions of run-and-tumble dipole swimmers (spherical
//! squirmers), in open space and in confined boxes, after Pushkin & Yeomans, *Stirring by
//! swimmers in confined microenvironments*.
//!
//! Layers, bottom to top (none calls anything above it):
//! - [`kernel`]: far-field (stresslet) and squirmer velocity fields and their closed-form
//!   run displacements; quadrature used to check them.
//! - [`domain`]: unbounded / periodic / antipodal cubes and run folding.
//! - [`run`]: one run's effect on one tracer in a domain (fold + kernel + closest approach),
//!   shared by every estimator and engine.
//! - [`swimmer`]: parameters `(a, V, β)`, run-length laws and tumble laws.
//! - [`rng`], [`stats`]: index-seeded random streams; tallies and estimates.
//! - [`scene`]: TOML → validated [`scene::Scene`]; [`grid`]: log-spaced grids; [`units`]:
//!   values with physical units and the swimmer units scenes are converted to.
//! - [`model`]: the model every method shares, built from a scene.
//! - [`driver`]: units of work indexed by `u64` on a pool, with progress callbacks,
//!   interrupts, resumed units, shards, a journal of units and relative-error rounds.
//! - [`estimate`]: the time-free estimators (`D_rr`, sweeps, the split, the displacement
//!   distribution), on the driver.
//! - [`engine`]: the event-driven time-domain engine.
//! - [`output`]: atomic CSV/SVG/TOML writers; [`numfmt`]: numbers as text for files and people.
//! - [`cost`]: the work a command will do, estimated before it starts, and its limits;
//!   [`progress`]: progress reports on standard error; [`interrupt`]: the SIGINT/SIGTERM flag.
//! - [`ops`]: long runs: the journaled runs of every measure, `--resume`, shards and
//!   `stir merge`.

pub mod cost;
pub mod domain;
pub mod driver;
pub mod effects;
pub mod engine;
pub mod estimate;
pub mod grid;
pub mod interrupt;
pub mod kernel;
pub mod measure;
pub mod model;
pub mod numfmt;
pub mod ops;
pub mod output;
pub mod progress;
pub mod rng;
pub mod run;
pub mod scene;
pub mod simd;
pub mod stats;
pub mod swimmer;
pub mod tails;
pub mod timestep;
pub mod units;
