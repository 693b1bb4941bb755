//! # stir
//!
//! Tracer stirring by dilute suspensions of run-and-tumble dipole swimmers (spherical
//! squirmers), in open space and in confined boxes, after Pushkin & Yeomans, *Stirring by
//! swimmers in confined microenvironments*.
//!
//! Layers, bottom to top: a module uses only modules listed before it (`tests/layers.rs`
//! checks it).
//! - [`numfmt`]: numbers as text for files and people; [`rng`], [`stats`]: index-seeded random
//!   streams; tallies and estimates; [`interrupt`]: the SIGINT/SIGTERM flag.
//! - [`swimmer`]: parameters `(a, V, β)`, run-length laws and tumble laws.
//! - [`simd`]: the vector paths; [`kernel`]: far-field (stresslet) and squirmer velocity fields
//!   and their closed-form run displacements, and quadrature used to check them.
//! - [`domain`]: unbounded / periodic / antipodal cubes and run folding.
//! - [`run`]: one run's effect on one tracer in a domain (fold + kernel + closest approach),
//!   shared by every estimator and engine.
//! - [`grid`]: log-spaced grids; [`units`]: values with physical units and the swimmer units
//!   scenes are converted to.
//! - [`scene`]: TOML → validated [`scene::Scene`].
//! - [`model`]: the model every method shares, built from a scene.
//! - [`output`]: atomic CSV/SVG/TOML writers, output sets and plots.
//! - [`driver`]: units of work indexed by `u64` on a pool, with progress callbacks,
//!   interrupts, resumed units, shards, a journal of units and relative-error rounds;
//!   [`progress`]: its progress reports on standard error.
//! - [`tails`]: tail fits of displacement distributions.
//! - [`estimate`]: the time-free estimators (`D_rr`, sweeps, the split, the displacement
//!   distribution), on the driver.
//! - [`work`]: the work ledger: kinds of work, their weights, the shape of an engine run.
//! - [`measure`]: the engine's observers, their per-realization sums, statistics and files.
//! - [`world`]: what both time loops simulate: the plan, swimmers, tracers and pairs, and the
//!   interfaces of effects and time loops.
//! - [`effects`]: far field, near field, thermal noise, and their registry.
//! - [`timestep`]: the time-stepping loop; [`engine`]: the event loop, and the runs of
//!   realizations under either loop (on the driver).
//! - [`cost`]: the work a command will do, estimated before it starts, and its limits.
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
pub mod work;
pub mod world;
