//! Sweep manifests (TOML): parsing and validation with errors that name the file, the line
//! and the key. Nothing here runs or writes anything.

use crate::engine::observe::Schedule;
use crate::engine::params::ModelParams;
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::{Spanned, Value};

/// The manifest format this code reads.
pub const MANIFEST_SCHEMA_VERSION: i64 = 1;

/// A manifest error: where and what.
/// `line` 0 means the error has no line (the file cannot be read, a `--set`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", if *line > 0 { format!(":{line}") } else { String::new() })]
pub struct ManifestError {
    pub file: String,
    pub line: usize,
    pub message: String,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    schema_version: Spanned<i64>,
    sweep: Spanned<RawSweep>,
    #[serde(default)]
    model: BTreeMap<Spanned<String>, Spanned<Value>>,
    grid: Spanned<BTreeMap<Spanned<String>, Spanned<Value>>>,
    #[serde(default, rename = "override")]
    overrides: Vec<Spanned<RawOverride>>,
    #[serde(default)]
    output: Option<Spanned<RawOutput>>,
    #[serde(default)]
    mechanics: Option<Spanned<RawMechanics>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawMechanics {
    ages: Spanned<Vec<f64>>,
    omega: Spanned<RawOmega>,
    #[serde(default)]
    damping: Option<Spanned<String>>,
    /// Damping coefficient b (μ0 = 1 by default).
    #[serde(default)]
    b: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawOmega {
    from: f64,
    to: f64,
    n: i64,
}

/// The [mechanics] section: ages at which each replica's state is frozen and probed.
#[derive(Clone, Debug, PartialEq)]
pub struct MechanicsSpec {
    pub ages: Vec<f64>,
    pub omegas: Vec<f64>,
    pub damping: crate::mechanics::matrices::Damping,
    pub damping_name: String,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: Spanned<String>,
    seed: Spanned<i64>,
    #[serde(default)]
    description: String,
    #[serde(default)]
    pairing: Option<Spanned<String>>,
}

/// How replica seeds are shared between grid points ([sweep] pairing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Pairing {
    /// Seeds derive from what the preparation reads (n, φ, radii, protocol) and the replica
    /// index: points that differ only in κ, ε_K, the mean-field form, tolerances, dynamics
    /// mode, t_end or outputs start from the same packing, prepared once.
    #[default]
    Preparation,
    /// Seeds derive from every parameter: each grid point prepares its own packings.
    None,
}

impl Pairing {
    pub fn name(self) -> &'static str {
        match self {
            Pairing::Preparation => "preparation",
            Pairing::None => "none",
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawOverride {
    #[serde(rename = "where")]
    when: BTreeMap<Spanned<String>, Spanned<Value>>,
    set: BTreeMap<Spanned<String>, Spanned<Value>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    n_log: Option<Spanned<i64>>,
    t_first: Option<Spanned<f64>>,
    dt_linear: Option<Spanned<f64>>,
    distribution_times: Option<Spanned<Vec<f64>>>,
    snapshot_times: Option<Spanned<Vec<f64>>>,
}

/// One value of a grid axis, canonicalised so that equal numbers compare and hash equal.
#[derive(Clone, Debug, PartialEq, PartialOrd)]
pub enum AxisValue {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
}

impl AxisValue {
    pub fn to_toml(&self) -> Value {
        match self {
            AxisValue::Int(i) => Value::Integer(*i),
            AxisValue::Float(x) => Value::Float(*x),
            AxisValue::Str(s) => Value::String(s.clone()),
            AxisValue::Bool(b) => Value::Boolean(*b),
        }
    }
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Int(i) => write!(f, "{i}"),
            AxisValue::Float(x) => write!(f, "{x}"),
            AxisValue::Str(s) => write!(f, "{s}"),
            AxisValue::Bool(b) => write!(f, "{b}"),
        }
    }
}

/// Round to 13 significant digits: `0.82 + 5 * 0.01` and `0.87` become the same number.
pub fn canonical_f64(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0; // folds −0
    }
    format!("{x:.12e}").parse().expect("formatted float parses")
}

/// A validated manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    pub file: String,
    pub name: String,
    pub seed: u64,
    pub description: String,
    pub pairing: Pairing,
    /// The engine parameters every replica starts from ([model] over the defaults).
    pub model: toml::Table,
    /// Axes in key order, each a sorted list of distinct values.
    pub axes: Vec<(String, Vec<AxisValue>)>,
    pub replicas: usize,
    pub overrides: Vec<Override>,
    pub schedule: Schedule,
    pub mechanics: Option<MechanicsSpec>,
    /// BLAKE3 of the manifest text.
    pub hash: String,
    /// Line of each user-given key, for errors found while expanding (0: none, e.g. set
    /// by `--set`).
    pub(crate) lines: BTreeMap<String, usize>,
    /// The `--set` argument that gave each key its value, for the same errors.
    pub(crate) set_by: BTreeMap<String, String>,
}

impl Manifest {
    /// An error about `key`: at `line` when an override gave it (that line), else at the
    /// key's own line or naming the `--set` that gave it.
    pub(crate) fn error_at(&self, key: &str, line: Option<usize>, message: String) -> ManifestError {
        let message = match self.set_by.get(key) {
            Some(s) if line.is_none() => format!("{message} (from --set {s})"),
            _ => message,
        };
        ManifestError {
            file: self.file.clone(),
            line: line.or_else(|| self.lines.get(key).copied()).unwrap_or(0),
            message,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub when: Vec<(String, AxisValue)>,
    pub set: toml::Table,
    pub line: usize,
}

struct Ctx<'a> {
    file: &'a str,
    /// Byte offsets of the newlines of the source, for line numbers in O(log n) each (a
    /// manifest of 10⁵ overrides stays linear to parse).
    newlines: Vec<usize>,
}

impl Ctx<'_> {
    fn new<'a>(file: &'a str, src: &str) -> Ctx<'a> {
        Ctx {
            file,
            newlines: src
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        }
    }
    fn line(&self, offset: usize) -> usize {
        self.newlines.partition_point(|&i| i < offset) + 1
    }
    fn err_at(&self, offset: usize, message: impl Into<String>) -> ManifestError {
        ManifestError {
            file: self.file.to_string(),
            line: self.line(offset),
            message: message.into(),
        }
    }
}

/// The names and default values of every engine parameter.
pub fn parameter_defaults() -> toml::Table {
    toml::Table::try_from(ModelParams::default()).expect("parameters serialise")
}

/// Parameters a manifest may not set: the seed comes from [sweep] seed.
const RESERVED: &[&str] = &["seed"];

impl Ctx<'_> {
    /// Check that `key = value` is a valid engine parameter on its own.
    fn check_param(&self, key: &Spanned<String>, value: &Value, defaults: &toml::Table) -> Result<(), ManifestError> {
        let k = key.get_ref();
        if RESERVED.contains(&k.as_str()) {
            return Err(self.err_at(
                key.span().start,
                format!("`{k}` cannot be set here: replica seeds derive from [sweep] seed"),
            ));
        }
        if !defaults.contains_key(k) {
            let known: Vec<&str> = defaults
                .keys()
                .map(|s| s.as_str())
                .filter(|s| !RESERVED.contains(s))
                .collect();
            let hint = did_you_mean(k, known.iter().copied().chain(["replicas"]))
                .map(|s| {
                    if s == "replicas" {
                        " (did you mean `replicas`, in [grid]?)".to_string()
                    } else {
                        format!(" (did you mean `{s}`?)")
                    }
                })
                .unwrap_or_default();
            return Err(self.err_at(
                key.span().start,
                format!(
                    "unknown parameter `{}`{hint}; expected one of: {}",
                    crate::store::owned::shorten(k, 80),
                    known.join(", ")
                ),
            ));
        }
        let mut t = defaults.clone();
        t.insert(k.clone(), value.clone());
        if let Err(e) = ModelParams::deserialize(t) {
            return Err(self.err_at(key.span().start, format!("`{k}`: {}", e.message())));
        }
        Ok(())
    }

    fn scalar(&self, key: &str, v: &Spanned<Value>, float: bool) -> Result<AxisValue, ManifestError> {
        Ok(match v.get_ref() {
            Value::Integer(i) if float => AxisValue::Float(canonical_f64(*i as f64)),
            Value::Integer(i) => AxisValue::Int(*i),
            Value::Float(x) if x.is_finite() => AxisValue::Float(canonical_f64(*x)),
            Value::String(s) => AxisValue::Str(s.clone()),
            Value::Boolean(b) => AxisValue::Bool(*b),
            other => {
                return Err(self.err_at(
                    v.span().start,
                    format!(
                        "`{key}`: expected a finite number, a string or a boolean, found {}",
                        other.type_str()
                    ),
                ));
            }
        })
    }

    /// `{ from, to, step }` expanded, endpoints included.
    fn range(&self, key: &str, t: &toml::Table, at: usize, float: bool) -> Result<Vec<AxisValue>, ManifestError> {
        for k in t.keys() {
            if !["from", "to", "step"].contains(&k.as_str()) {
                return Err(self.err_at(
                    at,
                    format!("`{key}`: unknown range key `{k}`; a range is {{ from, to, step }}"),
                ));
            }
        }
        let get = |k: &str| -> Result<&Value, ManifestError> {
            t.get(k).ok_or_else(|| {
                self.err_at(
                    at,
                    format!("`{key}`: range needs `{k}`; a range is {{ from, to, step }}"),
                )
            })
        };
        let (from, to, step) = (get("from")?, get("to")?, get("step")?);
        let num = |v: &Value| match v {
            Value::Integer(i) => Some(*i as f64),
            Value::Float(x) if x.is_finite() => Some(*x),
            _ => None,
        };
        let (Some(a), Some(b), Some(s)) = (num(from), num(to), num(step)) else {
            return Err(self.err_at(at, format!("`{key}`: range from, to and step must be finite numbers")));
        };
        if s <= 0.0 {
            return Err(self.err_at(at, format!("`{key}`: range step must be > 0, got {s}")));
        }
        if b < a {
            return Err(self.err_at(at, format!("`{key}`: range has to = {b} < from = {a}")));
        }
        // counted as a float first: a tiny step must not overflow the count into an empty axis
        let count = ((b - a) / s * (1.0 + 1e-12) + 1e-9).floor() + 1.0;
        if count.is_nan() || count > 1e6 {
            return Err(self.err_at(
                at,
                format!("`{key}`: range has {count:.3e} values (at most 1000000): the step {s:?} is too small"),
            ));
        }
        let count = count as usize;
        let ints = !float && [from, step].iter().all(|v| matches!(v, Value::Integer(_)));
        Ok((0..count)
            .map(|k| {
                if ints {
                    AxisValue::Int((a + s * k as f64).round() as i64)
                } else {
                    AxisValue::Float(canonical_f64(a + s * k as f64))
                }
            })
            .collect())
    }

    fn axis(&self, key: &str, v: &Spanned<Value>, float: bool) -> Result<Vec<AxisValue>, ManifestError> {
        let at = v.span().start;
        let mut vals = match v.get_ref() {
            Value::Table(t) => self.range(key, t, at, float)?,
            Value::Array(items) => {
                let mut out = vec![];
                for item in items {
                    match item {
                        Value::Table(t) => out.extend(self.range(key, t, at, float)?),
                        other => out.push(self.scalar(key, &Spanned::new(at..at, other.clone()), float)?),
                    }
                }
                out
            }
            _ => vec![self.scalar(key, v, float)?],
        };
        if vals.is_empty() {
            return Err(self.err_at(at, format!("`{key}`: empty grid axis")));
        }
        vals.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        vals.dedup();
        Ok(vals)
    }
}

/// The known word closest to a mistyped one, when it is close (clap's rule for flags:
/// Jaro–Winkler similarity above 0.8).
pub fn did_you_mean<'a>(word: &str, known: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    known
        .map(|k| (strsim::jaro_winkler(word, k), k))
        .filter(|(s, _)| *s > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k)
}

/// Parse and validate a manifest given its text; `file` names it in errors.
pub fn parse(file: &str, src: &str) -> Result<Manifest, ManifestError> {
    let cx = Ctx::new(file, src);
    let raw: RawManifest = toml::from_str(src).map_err(|e| {
        let at = e.span().map_or(0, |s| s.start);
        cx.err_at(at, e.message().trim().to_string())
    })?;
    if *raw.schema_version.get_ref() != MANIFEST_SCHEMA_VERSION {
        return Err(cx.err_at(
            raw.schema_version.span().start,
            format!(
                "`schema_version` = {}: this wetfoam reads version {MANIFEST_SCHEMA_VERSION}",
                raw.schema_version.get_ref()
            ),
        ));
    }
    let (name, pairing) = cx.sweep_section(raw.sweep.get_ref())?;
    let defaults = parameter_defaults();
    let mut lines = BTreeMap::new();
    let model = cx.model_section(&raw.model, &defaults, &mut lines)?;
    let (replicas, axes) = cx.grid_section(&raw.grid, &defaults, &mut lines)?;
    let overrides = cx.override_sections(&raw.overrides, &axes, &defaults)?;
    let mut schedule = cx.output_section(raw.output.as_ref(), &mut lines)?;
    let mechanics = match &raw.mechanics {
        Some(m) => Some(cx.mechanics_section(m, &mut schedule, &mut lines)?),
        None => None,
    };
    let sweep = raw.sweep.get_ref();
    Ok(Manifest {
        file: file.to_string(),
        name,
        seed: *sweep.seed.get_ref() as u64,
        description: sweep.description.clone(),
        pairing,
        model,
        axes,
        replicas,
        overrides,
        schedule,
        mechanics,
        hash: blake3::hash(src.as_bytes()).to_hex().to_string(),
        lines,
        set_by: BTreeMap::new(),
    })
}

/// The manifest's line of each key, for errors found after parsing.
type Lines = BTreeMap<String, usize>;

/// Whether `k` is a parameter whose values are numbers (an integer there means a float).
fn is_float(defaults: &toml::Table, k: &str) -> bool {
    matches!(defaults.get(k), Some(Value::Float(_)))
}

impl Ctx<'_> {
    /// [sweep]: the name (a directory name), the seed, the pairing.
    fn sweep_section(&self, sweep: &RawSweep) -> Result<(String, Pairing), ManifestError> {
        let name = sweep.name.get_ref().clone();
        let name_ok = !name.is_empty()
            && name.len() <= 100
            && name != "."
            && name != ".."
            && name.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
            && !name.starts_with('.');
        if !name_ok {
            return Err(self.err_at(
                sweep.name.span().start,
                format!("`name` = {:?}: expected 1–100 characters from A–Z a–z 0–9 . _ - not starting with '.' (it becomes a directory name)", crate::store::owned::shorten(&name, 80)),
            ));
        }
        if *sweep.seed.get_ref() < 0 {
            return Err(self.err_at(sweep.seed.span().start, "`seed`: expected an integer >= 0"));
        }
        let pairing = match &sweep.pairing {
            None => Pairing::default(),
            Some(v) => match v.get_ref().as_str() {
                "preparation" => Pairing::Preparation,
                "none" => Pairing::None,
                other => {
                    return Err(self.err_at(
                        v.span().start,
                        format!("`pairing` = {other:?}: expected \"preparation\" (the default) or \"none\""),
                    ));
                }
            },
        };
        Ok((name, pairing))
    }

    /// [model]: every key a parameter with a valid value, over the defaults.
    fn model_section(
        &self,
        raw: &BTreeMap<Spanned<String>, Spanned<Value>>,
        defaults: &toml::Table,
        lines: &mut Lines,
    ) -> Result<toml::Table, ManifestError> {
        let mut model = defaults.clone();
        for (k, v) in raw {
            self.check_param(k, v.get_ref(), defaults)?;
            lines.insert(k.get_ref().clone(), self.line(k.span().start));
            model.insert(k.get_ref().clone(), v.get_ref().clone());
        }
        Ok(model)
    }

    /// [grid]: the replica count and the axes, each value a valid one of its parameter.
    #[allow(clippy::type_complexity)]
    fn grid_section(
        &self,
        grid: &Spanned<BTreeMap<Spanned<String>, Spanned<Value>>>,
        defaults: &toml::Table,
        lines: &mut Lines,
    ) -> Result<(usize, Vec<(String, Vec<AxisValue>)>), ManifestError> {
        let mut replicas = None;
        let mut axes = vec![];
        for (k, v) in grid.get_ref() {
            let key = k.get_ref();
            if key == "replicas" {
                match v.get_ref() {
                    Value::Integer(r) if *r >= 1 && *r <= 100_000 => replicas = Some(*r as usize),
                    _ => return Err(self.err_at(k.span().start, "`replicas`: expected an integer from 1 to 100000")),
                }
                continue;
            }
            let vals = self.axis(key, v, is_float(defaults, key))?;
            for val in &vals {
                self.check_param(k, &val.to_toml(), defaults)?;
            }
            lines.insert(key.clone(), self.line(k.span().start));
            axes.push((key.clone(), vals));
        }
        let replicas = replicas.ok_or_else(|| self.err_at(grid.span().start, "[grid] needs `replicas = <count>`"))?;
        lines.insert("[grid]".into(), self.line(grid.span().start));
        Ok((replicas, axes))
    }

    /// [[override]]: each a condition on parameters and values to set, never a grid axis.
    fn override_sections(
        &self,
        raw: &[Spanned<RawOverride>],
        axes: &[(String, Vec<AxisValue>)],
        defaults: &toml::Table,
    ) -> Result<Vec<Override>, ManifestError> {
        let mut overrides = vec![];
        for o in raw {
            let line = self.line(o.span().start);
            let r = o.get_ref();
            if r.set.is_empty() {
                return Err(self.err_at(o.span().start, "[[override]] `set` is empty"));
            }
            let mut when = vec![];
            for (k, v) in &r.when {
                if !defaults.contains_key(k.get_ref()) {
                    return Err(self.err_at(
                        k.span().start,
                        format!("[[override]] `where` names unknown parameter `{}`", k.get_ref()),
                    ));
                }
                when.push((
                    k.get_ref().clone(),
                    self.scalar(k.get_ref(), v, is_float(defaults, k.get_ref()))?,
                ));
            }
            let mut set = toml::Table::new();
            for (k, v) in &r.set {
                if axes.iter().any(|(a, _)| a == k.get_ref()) {
                    return Err(self.err_at(
                        k.span().start,
                        format!(
                            "[[override]] `set` changes the grid axis `{}`: two grid points would become one replica set; change the axis values instead",
                            k.get_ref()
                        ),
                    ));
                }
                self.check_param(k, v.get_ref(), defaults)?;
                set.insert(k.get_ref().clone(), v.get_ref().clone());
            }
            overrides.push(Override { when, set, line });
        }
        Ok(overrides)
    }

    /// [output]: the output schedule over its defaults.
    fn output_section(&self, raw: Option<&Spanned<RawOutput>>, lines: &mut Lines) -> Result<Schedule, ManifestError> {
        let mut schedule = Schedule::default();
        if let Some(o) = raw {
            lines.insert("[output]".into(), self.line(o.span().start));
            let o = o.get_ref();
            if let Some(n) = &o.n_log {
                lines.insert("n_log".into(), self.line(n.span().start));
                if *n.get_ref() < 0 {
                    return Err(self.err_at(n.span().start, "`n_log`: expected an integer >= 0"));
                }
                schedule.n_log = *n.get_ref() as usize;
            }
            for (name, v, target) in [
                ("t_first", &o.t_first, &mut schedule.t_first),
                ("dt_linear", &o.dt_linear, &mut schedule.dt_linear),
            ] {
                if let Some(x) = v {
                    lines.insert(name.into(), self.line(x.span().start));
                    let ok =
                        x.get_ref().is_finite() && (*x.get_ref() > 0.0 || (name == "dt_linear" && *x.get_ref() == 0.0));
                    if !ok {
                        return Err(self.err_at(
                            x.span().start,
                            format!(
                                "`{name}`: expected a finite number > 0{}",
                                if name == "dt_linear" { " (or 0 for none)" } else { "" }
                            ),
                        ));
                    }
                    *target = *x.get_ref();
                }
            }
            for (name, v, target) in [
                (
                    "distribution_times",
                    &o.distribution_times,
                    &mut schedule.distribution_times,
                ),
                ("snapshot_times", &o.snapshot_times, &mut schedule.snapshot_times),
            ] {
                if let Some(ts) = v {
                    lines.insert(name.into(), self.line(ts.span().start));
                    if let Some(t) = ts.get_ref().iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
                        return Err(self.err_at(
                            ts.span().start,
                            format!("`{name}`: times must be finite and >= 0, found {t}"),
                        ));
                    }
                    *target = ts.get_ref().clone();
                }
            }
        }
        Ok(schedule)
    }

    /// [mechanics]: the ages, the frequency grid and the damping; each age is added to the
    /// snapshot times, since the response is measured on snapshots.
    fn mechanics_section(
        &self,
        mspec: &Spanned<RawMechanics>,
        schedule: &mut Schedule,
        lines: &mut Lines,
    ) -> Result<MechanicsSpec, ManifestError> {
        let r = mspec.get_ref();
        lines.insert("ages".into(), self.line(r.ages.span().start));
        if r.ages.get_ref().is_empty() {
            return Err(self.err_at(r.ages.span().start, "`ages`: expected at least one age"));
        }
        if let Some(t) = r.ages.get_ref().iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(self.err_at(
                r.ages.span().start,
                format!("`ages`: ages must be finite and >= 0, found {t}"),
            ));
        }
        let o = r.omega.get_ref();
        if !(o.from > 0.0 && o.to >= o.from && o.to.is_finite() && (1..=10_000).contains(&o.n)) {
            return Err(self.err_at(
                r.omega.span().start,
                "`omega`: expected { from > 0, to >= from, n from 1 to 10000 }",
            ));
        }
        let b = match &r.b {
            Some(b) if !(b.get_ref().is_finite() && *b.get_ref() > 0.0) => {
                return Err(self.err_at(b.span().start, "`b`: expected a finite number > 0"));
            }
            Some(b) => *b.get_ref(),
            None => 1.0,
        };
        let name = r
            .damping
            .as_ref()
            .map_or("contact".to_string(), |d| d.get_ref().clone());
        let damping = match name.as_str() {
            "contact" => crate::mechanics::matrices::Damping::contact(b),
            "mean_field" => crate::mechanics::matrices::Damping::MeanField { b },
            other => {
                let at = r.damping.as_ref().map_or(mspec.span().start, |d| d.span().start);
                return Err(self.err_at(
                    at,
                    format!("`damping` = {other:?}: expected \"contact\" or \"mean_field\""),
                ));
            }
        };
        // the engine records a snapshot at every mechanics age
        schedule.snapshot_times.extend(r.ages.get_ref().iter().copied());
        Ok(MechanicsSpec {
            ages: r.ages.get_ref().clone(),
            omegas: crate::mechanics::modulus::log_grid(o.from, o.to, o.n as usize),
            damping,
            damping_name: name,
        })
    }
}

/// Read a manifest file's text (size-capped): its name as errors show it, and the text.
pub fn read(path: &std::path::Path) -> Result<(String, String), ManifestError> {
    let file = path.display().to_string();
    let src = crate::store::owned::read_capped(path).map_err(|e| ManifestError {
        file: file.clone(),
        line: 0,
        message: format!("cannot read: {}", e.trim_start_matches(&format!("{file}: "))),
    })?;
    Ok((file, src))
}

/// Read and parse a manifest file (with `--set` values: `sets::load_with_sets`).
pub fn load(path: &std::path::Path) -> Result<(Manifest, String), ManifestError> {
    let (file, src) = read(path)?;
    Ok((parse(&file, &src)?, src))
}
