//! The observer interfaces, the set of observers a run records, and the per-realization sums.
//!
//! # Observers
//! An observer is a kind ([`ObserverSpec`]: its name, how it starts recording a realization,
//! how it stages its outputs) and its recording of one realization ([`Observer`]: it sees the
//! [`Snapshot`] of every output time, then leaves its sums). The [`ObserverSet`] is built once
//! from the scene ([`ObserverSet::from_scene`]); both time loops start it for each
//! realization ([`ObserverSet::start`]) and feed it.
//!
//! # Sums
//! Each observer's sums of one realization are stored under its name in the realization's
//! [`RealizationSums`], through one trait ([`Sums`]): they serialize generically
//! ([`ObserverSums`], numbers in shortest round-trip form, so the journal reads them back bit
//! for bit) and are decoded by the observer that wrote them. Runs split over realization
//! ranges and merged give the same list of realizations, and each observer reduces it in
//! index order, so the result is the same bit for bit.

use std::any::Any;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

use crate::output::{OutputError, OutputSet};
use crate::scene::Scene;

use super::msd::MsdResult;

/// What the loop shows the observers at output time `t` (index `m`): every tracer's reported
/// displacement since `t = 0` (length), total and per effect.
pub struct Snapshot<'a> {
    /// Output index.
    pub m: usize,
    /// Output time (time).
    pub t: f64,
    /// Total displacement `[x, y, z]`, one entry per tracer.
    pub total: [&'a [f64]; 3],
    /// Per effect (empty with a single effect, whose channel is the total): name and
    /// displacement.
    pub channels: &'a [(&'static str, [&'a [f64]; 3])],
}

/// One observer's recording of one realization: fed in time order, then it leaves its sums.
pub trait Observer: Send {
    /// Record the snapshot.
    fn observe(&mut self, snap: &Snapshot);
    /// The sums (see [`Sums`]).
    fn finish(self: Box<Self>) -> ObserverSums;
}

/// An observer of the engine's runs: its name (the key of its sums), its recording of each
/// realization, and its outputs.
pub trait ObserverSpec: Send + Sync {
    /// The observer's name: its sums are stored under it.
    fn name(&self) -> &'static str;

    /// Start recording a realization whose effects are `channels` (in channel order).
    fn start(&self, channels: &[&'static str]) -> Box<dyn Observer>;

    /// Stage the observer's outputs for the run `result` of `scene` into `out` (from
    /// `result.per_realization`, in index order), and return its summary for the terminal.
    fn stage(
        &self,
        _scene: &Scene,
        _result: &MsdResult,
        _out: &mut OutputSet,
    ) -> Result<Option<String>, OutputError> {
        Ok(None)
    }
}

/// One observer's sums for one realization: the observer's own type while the run holds them,
/// JSON once written (numbers in shortest round-trip form, so they are read back bit for bit)
/// and when read back from a journal, until the observer decodes them ([`Sums::decode`]).
#[derive(Clone)]
pub struct ObserverSums(Stored);

#[derive(Clone)]
enum Stored {
    /// Nothing (an observer that keeps what it sees elsewhere).
    Empty,
    /// The observer's sums, and how they become JSON.
    Typed {
        value: Arc<dyn Any + Send + Sync>,
        json: fn(&(dyn Any + Send + Sync)) -> Box<RawValue>,
    },
    /// As read back.
    Json(Arc<RawValue>),
}

impl ObserverSums {
    /// No sums (an observer that keeps what it sees outside the realization's sums).
    pub fn empty() -> ObserverSums {
        ObserverSums(Stored::Empty)
    }

    /// The sums as JSON text.
    pub fn json(&self) -> Box<RawValue> {
        match &self.0 {
            Stored::Empty => null(),
            Stored::Typed { value, json } => json(value.as_ref()),
            Stored::Json(raw) => (**raw).to_owned(),
        }
    }
}

/// `null`, as JSON text.
fn null() -> Box<RawValue> {
    RawValue::from_string("null".to_string()).unwrap_or_else(|_| unreachable!("valid JSON"))
}

/// `value`, a `S`, as JSON text. Plain data (numbers, strings, vectors, maps with string keys)
/// always serializes; `null` would only stand for a type that cannot, which no observer's
/// sums are.
fn json_of<S: Sums>(value: &(dyn Any + Send + Sync)) -> Box<RawValue> {
    value
        .downcast_ref::<S>()
        .and_then(|v| serde_json::value::to_raw_value(v).ok())
        .unwrap_or_else(null)
}

impl PartialEq for ObserverSums {
    /// The same JSON text: the same numbers, bit for bit.
    fn eq(&self, other: &ObserverSums) -> bool {
        self.json().get() == other.json().get()
    }
}

impl std::fmt::Debug for ObserverSums {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.json().get())
    }
}

impl Serialize for ObserverSums {
    fn serialize<Z: serde::Serializer>(&self, z: Z) -> Result<Z::Ok, Z::Error> {
        match &self.0 {
            Stored::Json(raw) => raw.serialize(z),
            _ => self.json().serialize(z),
        }
    }
}

impl<'de> Deserialize<'de> for ObserverSums {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<ObserverSums, D::Error> {
        let raw = Box::<RawValue>::deserialize(d)?;
        Ok(ObserverSums(Stored::Json(Arc::from(raw))))
    }
}

/// The typed sums of an observer: stored under [`Sums::NAME`] in [`RealizationSums`].
pub trait Sums: Serialize + DeserializeOwned + Clone + Send + Sync + 'static {
    /// The observer's name.
    const NAME: &'static str;

    /// The sums as stored.
    fn into_stored(self) -> ObserverSums {
        ObserverSums(Stored::Typed {
            value: Arc::new(self),
            json: json_of::<Self>,
        })
    }

    /// The sums of `stored`, when they are sums of this type: borrowed while the run holds
    /// them, decoded from their JSON once read back.
    fn decode(stored: &ObserverSums) -> Option<Cow<'_, Self>> {
        match &stored.0 {
            Stored::Empty => None,
            Stored::Typed { value, .. } => value.downcast_ref::<Self>().map(Cow::Borrowed),
            Stored::Json(raw) => serde_json::from_str(raw.get()).ok().map(Cow::Owned),
        }
    }
}

/// The observers of a run, in order.
#[derive(Clone, Default)]
pub struct ObserverSet {
    observers: Vec<Arc<dyn ObserverSpec>>,
}

impl std::fmt::Debug for ObserverSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("ObserverSet").field(&self.names()).finish()
    }
}

impl ObserverSet {
    /// No observer.
    pub fn empty() -> ObserverSet {
        ObserverSet::default()
    }

    /// The observers `scene`'s `[measure.msd]` run records: the MSD, and the displacement
    /// histograms with `[measure.pdf]`.
    pub fn from_scene(scene: &Scene) -> ObserverSet {
        let times = scene
            .measures
            .msd
            .as_ref()
            .map(super::output_times)
            .unwrap_or_default();
        let mut set = ObserverSet::empty();
        set.push(Arc::new(super::msd::MsdSpec { times: times.len() }));
        if let Some(p) = &scene.measures.pdf {
            let exceed = p.exceed.as_deref().unwrap_or(&[]);
            let plan = super::pdf::PdfPlan::new(&p.times, &times, scene.swimmer.radius, exceed);
            set.push(Arc::new(super::pdf::PdfSpec { plan }));
        }
        set
    }

    /// Add `o` after the others.
    pub fn push(&mut self, o: Arc<dyn ObserverSpec>) -> &mut ObserverSet {
        self.observers.push(o);
        self
    }

    /// [`ObserverSet::push`], by value.
    pub fn with(mut self, o: Arc<dyn ObserverSpec>) -> ObserverSet {
        self.push(o);
        self
    }

    /// The observers' names, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.observers.iter().map(|o| o.name()).collect()
    }

    /// Start recording a realization whose effects are `channels`.
    pub fn start(&self, channels: &[&'static str]) -> Recording {
        Recording {
            observers: self
                .observers
                .iter()
                .map(|o| (o.name(), o.start(channels)))
                .collect(),
        }
    }

    /// Stage every observer's outputs for the run `result` of `scene` into `out`; returns
    /// their summaries, in order.
    pub fn stage(
        &self,
        scene: &Scene,
        result: &MsdResult,
        out: &mut OutputSet,
    ) -> Result<Vec<String>, OutputError> {
        let mut texts = Vec::new();
        for o in &self.observers {
            texts.extend(o.stage(scene, result, out)?);
        }
        Ok(texts)
    }
}

/// The recordings of one realization by every observer of a set.
pub struct Recording {
    observers: Vec<(&'static str, Box<dyn Observer>)>,
}

impl Recording {
    /// Every observer records the snapshot.
    pub fn observe(&mut self, snap: &Snapshot) {
        for (_, o) in self.observers.iter_mut() {
            o.observe(snap);
        }
    }

    /// The realization's sums: index `r`, `tracers` tracers, its work `counters`, and every
    /// observer's sums.
    pub fn finish(self, r: u64, tracers: u64, counters: Counters) -> RealizationSums {
        RealizationSums {
            index: r,
            tracers,
            counters,
            sums: self
                .observers
                .into_iter()
                .map(|(name, o)| (name.to_string(), o.finish()))
                .collect(),
        }
    }
}

/// Work counters by name (`events`, `pair_evaluations`, …; see `summary.csv`), summed exactly.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters(pub BTreeMap<String, u64>);

impl Counters {
    /// Every counter of `names` at 0.
    pub fn with_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Counters {
        let mut c = Counters::default();
        for name in names {
            c.add(name, 0);
        }
        c
    }

    /// The count named `name` (0 when it was never counted).
    pub fn get(&self, name: &str) -> u64 {
        self.0.get(name).copied().unwrap_or(0)
    }

    /// Add `v` to the count named `name`.
    pub fn add(&mut self, name: &str, v: u64) {
        *self.0.entry(name.to_string()).or_insert(0) += v;
    }

    /// Add every count of `o` (exact).
    pub fn merge(&mut self, o: &Counters) {
        for (k, v) in &o.0 {
            self.add(k, *v);
        }
    }
}

/// What one realization (box) contributes: every observer's sums and the work counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealizationSums {
    /// Realization index (its random streams are derived from it).
    pub index: u64,
    /// Tracers in the box.
    pub tracers: u64,
    /// Work done.
    pub counters: Counters,
    /// Every observer's sums, by the observer's name.
    pub sums: BTreeMap<String, ObserverSums>,
}

impl RealizationSums {
    /// The sums of type `S` (stored under `S::NAME`), when this realization has them.
    pub fn get<S: Sums>(&self) -> Option<Cow<'_, S>> {
        self.sums.get(S::NAME).and_then(S::decode)
    }

    /// Store `sums` under `S::NAME`.
    pub fn put<S: Sums>(&mut self, sums: S) {
        self.sums.insert(S::NAME.to_string(), sums.into_stored());
    }
}
