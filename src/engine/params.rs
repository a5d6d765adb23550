//! Engine parameters, named as in docs/model.md. Defaults are the literature's protocol (docs/model.md, "Preparation").

use serde::{Deserialize, Serialize};

pub use super::gas::MeanField;

/// The parameters `prepare` reads besides the seed: two replicas that agree in these and
/// in their seed start from the same packing, bit for bit (tests/preparation.rs varies every
/// other parameter and checks it). Paired sweeps derive seeds from them alone.
pub const PREPARATION_PARAMETERS: [&str; 10] = [
    "n",
    "mean_radius",
    "polydispersity",
    "phi_initial",
    "phi",
    "compress_time",
    "relax_dt",
    "relax",
    "relax_max_iter",
    "skin",
];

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
    /// Adaptive Heun, the model's integrator (default).
    #[default]
    Heun,
    /// Runge–Kutta–Chebyshev (RKC2), stabilised: steps beyond Heun's stability limit
    /// (`engine::rkc`), with the same absolute tolerance.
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
            integrator: Integrator::Heun,
            force_tol: DEFAULT_FORCE_TOL,
            balance: Balance::Fire,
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
display_by_name!(MeanField, RemovalBy, Relax, Integrator, Balance, DynamicsMode);

/// Default ε_K, chosen by the convergence study in docs/eps_k-convergence.md.
pub const DEFAULT_EPS_K: f64 = 1.25e-4;

/// Default force-balance tolerance of the quasistatic mode, chosen by the study in
/// docs/quasistatic.md.
pub const DEFAULT_FORCE_TOL: f64 = 1e-3;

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

impl ModelParams {
    /// Check every parameter against its domain; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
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
        let fin = |x: f64| x.is_finite();
        // φ ≥ 1 is no foam, and the continuous-phase term (∝ 1 − φ) would change sign
        check(
            fin(self.phi) && self.phi > 0.0 && self.phi < 1.0,
            "phi",
            self.phi,
            "a number in (0, 1)",
        )?;
        check(
            fin(self.kappa) && self.kappa >= 0.0,
            "kappa",
            self.kappa,
            "a finite number >= 0",
        )?;
        check(self.n >= 2, "n", self.n as f64, "an integer >= 2")?;
        check(
            (1..=1024).contains(&self.threads),
            "threads",
            self.threads as f64,
            "an integer in [1, 1024]",
        )?;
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
        check(
            fin(self.mean_radius) && self.mean_radius > 0.0,
            "mean_radius",
            self.mean_radius,
            "a finite number > 0",
        )?;
        check(
            fin(self.polydispersity) && (0.0..1.0).contains(&self.polydispersity),
            "polydispersity",
            self.polydispersity,
            "a number in [0, 1)",
        )?;
        check(
            fin(self.t_end) && self.t_end > 0.0,
            "t_end",
            self.t_end,
            "a finite number > 0",
        )?;
        check(fin(self.tol) && self.tol > 0.0, "tol", self.tol, "a finite number > 0")?;
        check(
            fin(self.removal_threshold) && self.removal_threshold > 0.0,
            "removal_threshold",
            self.removal_threshold,
            "a finite number > 0",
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
            fin(self.eps_k) && self.eps_k > 0.0,
            "eps_k",
            self.eps_k,
            "a finite number > 0",
        )?;
        check(
            fin(self.contact_tol) && self.contact_tol >= 0.0,
            "contact_tol",
            self.contact_tol,
            "a finite number >= 0",
        )?;
        check(
            !(fin(self.phi_initial) && self.phi <= self.phi_initial),
            "phi",
            self.phi,
            "a gas fraction above phi_initial, the fraction the preparation compresses from (0.45 by default)",
        )?;
        check(
            fin(self.phi_initial) && self.phi_initial > 0.0 && self.phi_initial <= self.phi,
            "phi_initial",
            self.phi_initial,
            "a number in (0, phi]",
        )?;
        check(
            fin(self.compress_time) && self.compress_time >= 0.0,
            "compress_time",
            self.compress_time,
            "a finite number >= 0",
        )?;
        check(
            fin(self.relax_dt) && self.relax_dt > 0.0,
            "relax_dt",
            self.relax_dt,
            "a finite number > 0",
        )?;
        check(
            fin(self.skin) && self.skin > 0.0,
            "skin",
            self.skin,
            "a finite number > 0 (in units of mean_radius)",
        )?;
        check(
            fin(self.wall_time_limit) && self.wall_time_limit >= 0.0,
            "wall_time_limit",
            self.wall_time_limit,
            "seconds >= 0 (0 = no limit)",
        )?;
        check(
            fin(self.force_tol) && self.force_tol > 0.0 && self.force_tol < 1.0,
            "force_tol",
            self.force_tol,
            "a number in (0, 1) (max residual force / mean contact force)",
        )?;
        Ok(())
    }

    /// The parameters that decide a replica's results, as TOML, for identities (run ids):
    /// the seed is zeroed; ε_K plays no role in the quasistatic mode, so it is set to its
    /// default there; the quasistatic-only keys are left out for the overdamped mode, whose
    /// ids are therefore those of builds that had no quasistatic mode.
    pub fn identity_toml(&self) -> String {
        let mut canon = ModelParams {
            seed: 0,
            ..self.clone()
        };
        if canon.dynamics == DynamicsMode::Quasistatic {
            canon.eps_k = DEFAULT_EPS_K;
            canon.integrator = Integrator::Heun;
        }
        let text = toml::to_string(&canon).expect("parameters serialise");
        // a flat table: one `key = value` line per field; Heun's replicas keep the ids of
        // builds that had one integrator, FIRE's those of builds that had one relaxation;
        // the thread count changes no result
        let lines = text.lines().filter(|l| {
            !l.starts_with("integrator = \"heun\"")
                && !l.starts_with("balance = \"fire\"")
                && !l.starts_with("threads =")
        });
        if canon.dynamics == DynamicsMode::Quasistatic {
            return lines.map(|l| format!("{l}\n")).collect();
        }
        lines
            .filter(|l| !l.starts_with("dynamics =") && !l.starts_with("force_tol =") && !l.starts_with("balance ="))
            .map(|l| format!("{l}\n"))
            .collect()
    }

    /// Canonical `key = value` lines of the parameters the preparation reads
    /// (`PREPARATION_PARAMETERS`), seed excluded: what a paired sweep keys seeds on.
    pub fn preparation_toml(&self) -> String {
        let all = toml::Table::try_from(ModelParams {
            seed: 0,
            ..self.clone()
        })
        .expect("parameters serialise");
        PREPARATION_PARAMETERS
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
