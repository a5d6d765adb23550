//! Engine parameters, named as in docs/model.md. Defaults are the literature's protocol (docs/model.md, "Preparation").

use serde::{Deserialize, Serialize};

pub use super::gas::MeanField;

/// What a parameter's value contributes to a replica's identity (its run id) in one
/// dynamics mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InIdentity {
    /// Its value.
    Value,
    /// The default's value, whatever it is: the parameter plays no role in this mode.
    Default,
    /// Nothing: ids of builds that lacked the parameter stay valid.
    Omitted,
    /// Nothing at its default, its value otherwise (a choice added later, whose default
    /// keeps the ids of builds that had only that one).
    OmittedAtDefault,
    /// Nothing at this value (as TOML), its value otherwise: a choice whose default moved
    /// away from the value the first builds had, whose replicas keep their ids.
    OmittedAt(&'static str),
}

use InIdentity::{Default as AtDefault, Omitted, OmittedAt, OmittedAtDefault, Value};

/// One parameter, declared once: everything the columns of the runs table, run ids, the
/// preparation key and `wetfoam run --set` need besides the `ModelParams` field itself.
#[derive(Clone, Copy, Debug)]
pub struct Parameter {
    /// The field's name: its key in manifests, `--set` and its runs column.
    pub name: &'static str,
    /// Unit of its runs column (empty: a number without unit, a flag or a choice).
    pub unit: &'static str,
    /// Description of its runs column.
    pub doc: &'static str,
    /// Its part in run ids, overdamped and quasistatic.
    pub identity: [InIdentity; 2],
    /// Its position in the preparation key, if `prepare` reads it: two replicas that agree
    /// in these and their seed start from the same packing, bit for bit
    /// (tests/preparation.rs varies every other parameter and checks it); paired sweeps
    /// derive seeds from them alone, in this order.
    pub preparation: Option<u8>,
    /// The values it accepts on its own (`ModelParams::validate`; relations between
    /// parameters are checked there too), if it is a number with a bound.
    pub domain: Option<Domain>,
}

/// The values a numeric parameter accepts: the test and the phrase an error shows.
#[derive(Clone, Copy, Debug)]
pub struct Domain {
    pub ok: fn(f64) -> bool,
    pub expected: &'static str,
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}
fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}
fn open_unit(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x < 1.0
}
fn below_one(x: f64) -> bool {
    x.is_finite() && (0.0..1.0).contains(&x)
}
fn at_least_two(x: f64) -> bool {
    x >= 2.0
}
fn thread_count(x: f64) -> bool {
    (1.0..=1024.0).contains(&x)
}

const fn param(name: &'static str, unit: &'static str, doc: &'static str) -> Parameter {
    Parameter {
        name,
        unit,
        doc,
        identity: [Value, Value],
        preparation: None,
        domain: None,
    }
}

impl Parameter {
    const fn ids(self, overdamped: InIdentity, quasistatic: InIdentity) -> Parameter {
        Parameter {
            identity: [overdamped, quasistatic],
            ..self
        }
    }
    const fn prep(self, position: u8) -> Parameter {
        Parameter {
            preparation: Some(position),
            ..self
        }
    }
    const fn within(self, ok: fn(f64) -> bool, expected: &'static str) -> Parameter {
        Parameter {
            domain: Some(Domain { ok, expected }),
            ..self
        }
    }
}

/// Every `ModelParams` field but the seed (its own column, zeroed in identities), in the
/// order of the runs table's columns; `tests` checks that it names each field once.
pub const PARAMETERS: &[Parameter] = &[
    param("phi", "", "target gas fraction φ0").prep(4).within(open_unit, "a number in (0, 1)"),
    param("kappa", "", "κ").within(non_negative, "a finite number >= 0"),
    param("n", "", "initial number of bubbles").prep(0).within(at_least_two, "an integer >= 2"),
    param("mean_radius", "length", "R̄").prep(1).within(positive, "a finite number > 0"),
    param("polydispersity", "", "sd of initial radii / R̄").prep(2).within(below_one, "a number in [0, 1)"),
    param("t_end", "t*", "requested end").within(positive, "a finite number > 0"),
    param("n_min", "", "run ends below this many bubbles"),
    param("tol", "length", "absolute tolerance of the overdamped integrator's step (max norm)").within(positive, "a finite number > 0"),
    param("mean_field", "", "R_c form: harmonic | arithmetic | free_perimeter"),
    param("removal", "", "vanishing threshold read as volume | radius"),
    param("removal_threshold", "length² or length", "vanishing threshold").within(positive, "a finite number > 0"),
    param("eps_k", "", "ε_K = K / R̄² per unit mechanical time").ids(Value, AtDefault).within(positive, "a finite number > 0"),
    param("films", "", "thin-film exchange on"),
    param("frozen_positions", "", "positions frozen during coarsening"),
    param("contact_tol", "", "overlap above which a pair is a contact").within(non_negative, "a finite number >= 0"),
    param("phi_initial", "", "gas fraction of the random placement").prep(3),
    param("compress_time", "mechanical time", "duration of the compression").prep(5).within(non_negative, "a finite number >= 0"),
    param("relax_dt", "mechanical time", "step of compression and relaxation").prep(6).within(positive, "a finite number > 0"),
    param("relax", "", "relaxation method: paper | fire").prep(7),
    param("skin", "R̄", "Verlet skin").prep(9).within(positive, "a finite number > 0 (in units of mean_radius)"),
    param(
        "dynamics",
        "",
        "overdamped (positions and volumes coupled by eps_k) | quasistatic (positions at force balance, eps_k plays no role)",
    )
    .ids(Omitted, Value),
    param(
        "balance",
        "",
        "quasistatic: the relaxation to force balance, fire | lbfgs; no role when overdamped",
    )
    .ids(Omitted, OmittedAtDefault),
    param(
        "error_norm",
        "",
        "quasistatic: the step's error, radius (largest radius error) | volume (largest volume error / 2πR̄); no role when overdamped",
    )
    .ids(Omitted, OmittedAtDefault),
    param(
        "integrator",
        "",
        "overdamped: rkc (stabilised Runge–Kutta–Chebyshev, the default) | heun (adaptive Heun, the default of earlier builds); no role when quasistatic",
    )
    .ids(OmittedAt("\"heun\""), Omitted),
    param(
        "force_tol",
        "",
        "quasistatic: force balance when max|F| <= force_tol × mean contact force",
    )
    .ids(Omitted, Value).within(open_unit, "a number in (0, 1) (max residual force / mean contact force)"),
    param("wall_time_limit", "s", "wall-time budget of the replica (0 = none)").within(non_negative, "seconds >= 0 (0 = no limit)"),
    param("relax_max_iter", "", "cap on the preparation's relaxation iterations").prep(8),
    param(
        "threads",
        "",
        "threads of the replica's pair sums (results are identical for any count)",
    )
    .ids(Omitted, Omitted).within(thread_count, "an integer in [1, 1024]"),
];

/// The parameter of this name.
pub fn parameter(name: &str) -> Option<&'static Parameter> {
    PARAMETERS.iter().find(|p| p.name == name)
}

/// The parameters `prepare` reads besides the seed, in the preparation key's order.
pub fn preparation_parameters() -> Vec<&'static str> {
    let mut v: Vec<(u8, &str)> = PARAMETERS
        .iter()
        .filter_map(|p| p.preparation.map(|k| (k, p.name)))
        .collect();
    v.sort();
    v.into_iter().map(|(_, n)| n).collect()
}

/// How the vanishing threshold of docs/model.md, "Vanishing bubbles" is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RemovalBy {
    /// Remove when V_i < threshold (default, threshold 1e-6).
    #[default]
    Volume,
    /// Remove when R_i < threshold.
    Radius,
}

/// Relaxation method of the preparation protocol (docs/model.md, "Preparation" step 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Relax {
    /// Overdamped steps until the energy changes by < 1e-6 (relative) over 1000 iterations.
    #[default]
    Paper,
    /// FIRE 2.0 (Guénolé et al. 2020) with LAMMPS's documented defaults.
    Fire,
}

/// The integrator of the overdamped dynamics (docs/model.md, "Integration").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Adaptive Heun, the model's second-order scheme, bounded by its stability limit.
    /// The default of builds before 2026-12-24, whose replicas keep their ids.
    Heun,
    /// Runge–Kutta–Chebyshev (RKC2), stabilised: steps beyond Heun's stability limit
    /// (`engine::rkc`), with the same absolute tolerance. The default: validated against
    /// Heun in docs/performance.md.
    #[default]
    Rkc,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Heun => "heun",
            Integrator::Rkc => "rkc",
        }
    }
}

/// How the quasistatic mode brings a packing to force balance at fixed radii
/// (docs/quasistatic.md: both reach the same criterion; L-BFGS takes about 1.9× fewer force
/// evaluations).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Balance {
    /// FIRE 2.0 with LAMMPS's defaults, warm-started.
    #[default]
    Fire,
    /// L-BFGS (memory 3) with a backtracking line search; FIRE finishes where the line
    /// search stalls at round-off.
    Lbfgs,
}

/// What the quasistatic mode's error control measures (docs/quasistatic.md, "The error
/// norm"). Gas is what it integrates; the radius norm weighs a bubble's volume error by
/// R̄/R, so the bubbles about to vanish (removed at a volume) set the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ErrorNorm {
    /// max_i |ΔR_i|, the overdamped integrators' norm.
    #[default]
    Radius,
    /// max_i |ΔV_i| / (2π R̄): the radius error a bubble of mean size would have for the
    /// same volume error (equal to the radius norm at R = R̄).
    Volume,
}

/// How positions follow the gas (docs/model.md, "Integration").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DynamicsMode {
    /// Positions and volumes integrated together, coupled by the rate ratio ε_K.
    #[default]
    Overdamped,
    /// The ε_K → 0 limit: only volumes are integrated, positions are relaxed to force
    /// balance after every volume update; ε_K plays no role.
    Quasistatic,
}

impl DynamicsMode {
    pub fn name(self) -> &'static str {
        match self {
            DynamicsMode::Overdamped => "overdamped",
            DynamicsMode::Quasistatic => "quasistatic",
        }
    }
}

/// Everything the engine needs to prepare and coarsen one replica.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// Target gas fraction φ0 after compression.
    pub phi: f64,
    /// Weight κ of liquid-mediated against film diffusion.
    pub kappa: f64,
    /// Number of bubbles.
    pub n: usize,
    /// Mean initial radius R̄ (also the force scale F0 = R̄, docs/model.md, "Repulsion").
    pub mean_radius: f64,
    /// Standard deviation of the initial radii relative to R̄.
    pub polydispersity: f64,
    /// Seed of the replica's ChaCha8 stream.
    pub seed: u64,
    /// End of the run in coarsening time t*.
    pub t_end: f64,
    /// The run ends when fewer bubbles than this are left.
    pub n_min: usize,
    /// Absolute local error tolerance of the Heun integrator (docs/model.md, "Integration").
    pub tol: f64,
    /// Continuous-phase reference radius.
    pub mean_field: MeanField,
    /// Whether the vanishing threshold is a volume or a radius.
    pub removal: RemovalBy,
    /// Vanishing threshold (a volume or a radius, per `removal`).
    pub removal_threshold: f64,
    /// ε_K = K / R̄²: coarsening rate per unit of mechanical time (docs/eps_k-convergence.md).
    pub eps_k: f64,
    /// Thin-film exchange on (off only for the mean-field limit, docs/model.md, "Limits the tests hold").
    pub films: bool,
    /// Freeze positions during coarsening (tests of the gas term alone).
    pub frozen_positions: bool,
    /// Overlap ε above which a pair counts as a contact in structure analysis (docs/model.md, "Structure").
    pub contact_tol: f64,
    /// Gas fraction of the random initial placement.
    pub phi_initial: f64,
    /// Duration of the constant-velocity compression, in mechanical time units.
    pub compress_time: f64,
    /// Fixed step of the overdamped steps during compression and paper relaxation.
    pub relax_dt: f64,
    /// Relaxation method.
    pub relax: Relax,
    /// Cap on relaxation iterations (the run records whether the criterion was met).
    pub relax_max_iter: usize,
    /// Verlet skin relative to R̄.
    pub skin: f64,
    /// Wall-time budget of the whole replica in seconds (0 = none).
    pub wall_time_limit: f64,
    /// Overdamped coupled integration, or the quasistatic limit.
    pub dynamics: DynamicsMode,
    /// Overdamped mode: Heun (default) or the stabilised RKC2 (no role in the quasistatic mode).
    pub integrator: Integrator,
    /// Quasistatic mode: positions count as at force balance when max_i |F_i| is at most
    /// this fraction of the mean contact force (docs/quasistatic.md).
    pub force_tol: f64,
    /// Quasistatic mode: the relaxation to force balance (no role when overdamped).
    pub balance: Balance,
    /// Quasistatic mode: what the step's error control measures (no role when overdamped).
    pub error_norm: ErrorNorm,
    /// Threads of one replica's pair sums (1 = serial; a sweep runs one replica per job).
    /// Results are bit-identical for any value, so it is not part of the run's identity.
    pub threads: usize,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            phi: 0.90,
            kappa: 0.1,
            n: 10_000,
            mean_radius: 0.006,
            polydispersity: 0.21,
            seed: 1,
            t_end: 50.0,
            n_min: 300,
            tol: 1e-6,
            mean_field: MeanField::Harmonic,
            removal: RemovalBy::Volume,
            removal_threshold: 1e-6,
            eps_k: DEFAULT_EPS_K,
            films: true,
            frozen_positions: false,
            contact_tol: 1e-6,
            phi_initial: 0.45,
            compress_time: 200.0,
            relax_dt: 0.1,
            relax: Relax::Paper,
            relax_max_iter: 2_000_000,
            skin: 0.3,
            wall_time_limit: 0.0,
            dynamics: DynamicsMode::Overdamped,
            integrator: Integrator::Rkc,
            force_tol: DEFAULT_FORCE_TOL,
            balance: Balance::Fire,
            error_norm: ErrorNorm::Radius,
            threads: 1,
        }
    }
}

/// The name a value of one of the parameter enums has in manifests and on the command line
/// (its serde name, e.g. `free_perimeter`): one spelling for every reader.
pub fn value_name<T: Serialize>(v: &T) -> String {
    match toml::Value::try_from(v) {
        Ok(toml::Value::String(s)) => s,
        other => format!("{other:?}"),
    }
}

macro_rules! display_by_name {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&value_name(self))
            }
        }
    )*};
}
display_by_name!(
    MeanField,
    RemovalBy,
    Relax,
    Integrator,
    Balance,
    ErrorNorm,
    DynamicsMode
);

/// Default ε_K, chosen by the convergence study in docs/eps_k-convergence.md.
pub const DEFAULT_EPS_K: f64 = 1.25e-4;

/// Default force-balance tolerance of the quasistatic mode, chosen by the study in
/// docs/quasistatic.md.
pub const DEFAULT_FORCE_TOL: f64 = 1e-3;

/// The most dilute random placement: below it the box grows as 1/√phi_initial into sizes no
/// compression of 2000 steps can bring back.
pub const MIN_PHI_INITIAL: f64 = 1e-3;

/// The most steps of `relax_dt` a compression may take (the default is 2000).
pub const MAX_COMPRESS_STEPS: f64 = 1e8;

/// The largest bubble count accepted (a replica's state is then about 1 GB).
pub const MAX_BUBBLES: usize = 10_000_000;

/// The literature's bubble count: 3000 for κ = 0, 10000 otherwise (docs/model.md, "Preparation").
pub fn protocol_n(kappa: f64) -> usize {
    if kappa == 0.0 { 3000 } else { 10_000 }
}

/// A parameter outside its domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {value}: expected {expected}")]
pub struct ParamError {
    pub name: &'static str,
    pub value: String,
    pub expected: &'static str,
}

/// `Ok` when `ok`, otherwise the error naming the parameter, its value and what it expects.
fn check(ok: bool, name: &'static str, value: f64, expected: &'static str) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value: value.to_string(),
            expected,
        })
    }
}

impl ModelParams {
    /// Check every parameter against its domain (its `PARAMETERS` row), then the relations
    /// between parameters; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        // the seed (a u64, beyond TOML's integers) has no domain
        let numbers = ModelParams {
            seed: 0,
            ..self.clone()
        };
        let values = toml::Table::try_from(numbers).unwrap_or_else(|e| panic!("parameters serialise: {e}"));
        for p in PARAMETERS {
            let Some(domain) = p.domain else { continue };
            let value = match values.get(p.name) {
                Some(toml::Value::Float(x)) => *x,
                Some(toml::Value::Integer(i)) => *i as f64,
                other => panic!("parameter {} with a domain is not a number: {other:?}", p.name),
            };
            check((domain.ok)(value), p.name, value, domain.expected)?;
        }
        self.validate_relations()
    }

    /// The bounds that involve more than one parameter, or the machine.
    fn validate_relations(&self) -> Result<(), ParamError> {
        let fin = |x: f64| x.is_finite();
        check(
            self.n <= MAX_BUBBLES,
            "n",
            self.n as f64,
            "at most 10000000 bubbles (MAX_BUBBLES)",
        )?;
        check(
            self.n >= self.n_min,
            "n",
            self.n as f64,
            "at least n_min (a run ends as soon as fewer than n_min bubbles are left)",
        )?;
        // a threshold at or above the mean bubble would remove the whole packing at t* = 0
        let mean_bubble = match self.removal {
            RemovalBy::Volume => std::f64::consts::PI * self.mean_radius * self.mean_radius,
            RemovalBy::Radius => self.mean_radius,
        };
        check(
            !(fin(self.mean_radius) && self.removal_threshold >= mean_bubble),
            "removal_threshold",
            self.removal_threshold,
            "below the mean initial bubble (π R̄² for removal = volume, R̄ for removal = radius)",
        )?;
        check(
            !(fin(self.phi_initial) && self.phi <= self.phi_initial),
            "phi",
            self.phi,
            "a gas fraction above phi_initial, the fraction the preparation compresses from (0.45 by default)",
        )?;
        check(
            fin(self.phi_initial) && self.phi_initial >= MIN_PHI_INITIAL && self.phi_initial <= self.phi,
            "phi_initial",
            self.phi_initial,
            "a gas fraction in [0.001, phi] (the random placement's; 0.45 by default)",
        )?;
        // NaN-safe: both have passed their domains
        check(
            self.compress_time / self.relax_dt <= MAX_COMPRESS_STEPS,
            "compress_time",
            self.compress_time,
            "at most 1e8 steps of relax_dt (compress_time / relax_dt: 2000 by default); a longer compression would prepare for days",
        )
    }

    /// The parameters that decide a replica's results, as TOML, for identities (run ids):
    /// one `key = value` line per field in the field order, the seed zeroed, each
    /// parameter's part as its `PARAMETERS` row says for this dynamics mode (ε_K plays no
    /// role in the quasistatic mode; the quasistatic-only keys are left out for the
    /// overdamped mode, whose ids are therefore those of builds that had no quasistatic
    /// mode; the thread count changes no result).
    pub fn identity_toml(&self) -> String {
        let mode = match self.dynamics {
            DynamicsMode::Overdamped => 0,
            DynamicsMode::Quasistatic => 1,
        };
        let lines = |p: &ModelParams| -> Vec<(String, String)> {
            let text = toml::to_string(&ModelParams { seed: 0, ..p.clone() }).expect("parameters serialise");
            text.lines()
                .map(|l| (l.split(" = ").next().unwrap_or_default().to_string(), format!("{l}\n")))
                .collect()
        };
        let defaults = lines(&ModelParams::default());
        let default_of = |key: &str| defaults.iter().find(|(k, _)| k == key).map(|(_, l)| l.clone());
        lines(self)
            .into_iter()
            .filter_map(|(key, line)| {
                let role = parameter(&key).map_or(Value, |p| p.identity[mode]);
                match role {
                    Value => Some(line),
                    AtDefault => default_of(&key),
                    Omitted => None,
                    OmittedAtDefault => (default_of(&key).as_ref() != Some(&line)).then_some(line),
                    OmittedAt(v) => (line.trim_end() != format!("{key} = {v}")).then_some(line),
                }
            })
            .collect()
    }

    /// Canonical `key = value` lines of the parameters the preparation reads
    /// (`preparation_parameters`), seed excluded: what a paired sweep keys seeds on.
    pub fn preparation_toml(&self) -> String {
        let all = toml::Table::try_from(ModelParams {
            seed: 0,
            ..self.clone()
        })
        .expect("parameters serialise");
        preparation_parameters()
            .iter()
            .map(|k| format!("{k} = {}\n", all[*k]))
            .collect()
    }

    /// The Verlet skin as a length: `skin` is stored relative to R̄.
    pub fn skin_length(&self) -> f64 {
        self.skin * self.mean_radius
    }

    /// Gas exchange constant K = ε_K R̄² (docs/model.md, "Gas exchange", mechanical time units).
    pub fn k_gas(&self) -> f64 {
        self.eps_k * self.mean_radius * self.mean_radius
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    /// `PARAMETERS` declares every field but the seed, once each, and its preparation
    /// positions are 0, 1, … without gaps.
    #[test]
    fn every_field_is_declared_once() {
        let fields: Vec<String> = toml::Table::try_from(ModelParams::default())
            .unwrap()
            .keys()
            .filter(|k| k.as_str() != "seed")
            .cloned()
            .collect();
        let mut declared: Vec<String> = PARAMETERS.iter().map(|p| p.name.to_string()).collect();
        declared.sort();
        let mut sorted = fields.clone();
        sorted.sort();
        assert_eq!(declared, sorted);
        let mut prep: Vec<u8> = PARAMETERS.iter().filter_map(|p| p.preparation).collect();
        prep.sort();
        assert_eq!(prep, (0..prep.len() as u8).collect::<Vec<_>>());
    }

    /// Every parameter with a domain is refused, by its name and with its domain's phrase,
    /// when it alone leaves that domain (NaN for a real number, 0 for a count).
    #[test]
    fn each_domain_refuses_its_parameter() {
        let defaults = toml::Table::try_from(ModelParams {
            seed: 0,
            ..ModelParams::default()
        })
        .unwrap();
        let mut checked = 0;
        for p in PARAMETERS {
            let Some(domain) = p.domain else { continue };
            let mut t = defaults.clone();
            let bad = match t[p.name] {
                toml::Value::Float(_) => toml::Value::Float(f64::NAN),
                toml::Value::Integer(_) => toml::Value::Integer(0),
                ref other => panic!("{}: {other:?}", p.name),
            };
            t.insert(p.name.to_string(), bad);
            let params: ModelParams = t.try_into().unwrap();
            let e = params.validate().expect_err(p.name);
            assert_eq!((e.name, e.expected), (p.name, domain.expected));
            checked += 1;
        }
        assert!(checked >= 16, "{checked} parameters with a domain");
        ModelParams::default().validate().unwrap();
    }

    /// The identity and preparation keys of four configurations (both modes, both
    /// integrators, choices at and off their defaults, threads, a seed), as the builds
    /// before `PARAMETERS` wrote them: run ids and paired seeds stay valid.
    #[test]
    fn identity_and_preparation_keys_are_pinned() {
        let cases = [
            // Heun, named: its ids stay those of the builds where it was the default.
            ModelParams {
                integrator: Integrator::Heun,
                ..ModelParams::default()
            },
            ModelParams {
                integrator: Integrator::Rkc,
                threads: 4,
                balance: Balance::Lbfgs,
                force_tol: 0.5,
                ..ModelParams::default()
            },
            ModelParams {
                dynamics: DynamicsMode::Quasistatic,
                eps_k: 1e-5,
                integrator: Integrator::Rkc,
                threads: 3,
                ..ModelParams::default()
            },
            ModelParams {
                dynamics: DynamicsMode::Quasistatic,
                balance: Balance::Lbfgs,
                seed: 9,
                ..ModelParams::default()
            },
            // the volume norm is part of a quasistatic identity; the radius norm (above) is not
            ModelParams {
                dynamics: DynamicsMode::Quasistatic,
                balance: Balance::Lbfgs,
                error_norm: ErrorNorm::Volume,
                seed: 9,
                ..ModelParams::default()
            },
            // and no part of an overdamped one
            ModelParams {
                error_norm: ErrorNorm::Volume,
                ..ModelParams::default()
            },
        ];
        let got: String = cases
            .iter()
            .map(|c| format!("CASE\n{}\nPREP\n{}\n", c.identity_toml(), c.preparation_toml()))
            .collect();
        let pinned = include_str!("../../tests/fixtures/identity-keys.txt");
        assert_eq!(got, pinned);
    }
}
