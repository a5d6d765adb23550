//! Fits: the numbers a paper needs, computed from a results directory's tables (never from
//! engine structs), with uncertainties. Long-form rows, one per quantity and group.
//!
//! | quantity            | level      | method |
//! |---------------------|------------|--------|
//! | `tau_c`, `tau_c_nr` | replica    | first t* with ⟨R⟩ ≥ 1.5 ⟨R⟩(0), interpolated in ln t*; a lower bound (the last t*) when the replica ended first |
//! | `alpha`, `nu`       | replica    | OLS of ln⟨R⟩ (ln N) on ln t* over t* ≥ max(3τ_c, t_end/10), N ≥ n_min; null where τ_c was not reached |
//! | `alpha_plus_nu_over_d` | replica | α + ν/D: 0 in a scaling state (N ∝ t*^(−Dα)) |
//! | `z_cross`, `z_below_fraction` | replica | first t* with z < 4 (a bound when never); t* fraction with z < 4 |
//! | `tau_c`, `tau_c_nr`, `tau_c_n` (from N), `z_cross` | grid point | Kaplan–Meier median (`censoring`), bootstrap interval; a bound when fewer than half saw the event |
//! | the others          | grid point | mean over replicas, standard error, 95% t interval |
//! | `jamming`           | grid point | stays_jammed / unjams / fluctuates (z crossings; an arrested replica has unjammed for good) |
//! | `phi_c_bracket_low/high` | per κ | highest φ that unjams, lowest that stays jammed |
//! | `phi_c`, `beta` (`_nr`) | κ = 0   | τ_c = A(φ−φ_c)^(−β), censored maximum likelihood profiled over φ_c, profile-likelihood intervals, seeded bootstrap, leave-one-φ-out (`jamming`) |
//! | `tau_c_amplitude` (`_nr`) | κ = 0 | the prefactor A of that fit (for drawing the fitted curve; no interval) |
//! | `arrest_fraction`   | grid point (quasistatic) | fraction of replicas that arrested, Clopper–Pearson interval (`arrest`) |
//! | `arrest_boundary`   | family across φ (quasistatic) | φ_a where that fraction falls through ½: logistic maximum likelihood, profile-likelihood interval (`arrest`) |
//! | `stopped_fraction`  | grid point (every mode) | fraction of replicas whose coarsening stopped by the record's rule (ran to t_end or arrested, exchange per bubble < 10⁻³ R̄²/t* at the last record), Clopper–Pearson interval (`arrest::stopped`) |
//! | `stopped_boundary`  | family across φ | φ where `stopped_fraction` falls through ½, as `arrest_boundary` (`arrest`) |
//! | `ks_successive`     | grid point, pair of distribution times | Kolmogorov–Smirnov distance of the pooled R/⟨R⟩ at two successive times (`window_lo`, `window_hi`), asymptotic p-value in `gof` (`scaling`) |
//!
//! `Censoring::Ignore` (`wetfoam fit --censoring ignore`) restores the earlier rules for the
//! event times (replicas without the event dropped, means, least squares) for comparison.
//! | `beta_collapse`     | sweep      | β collapsing τ_r(t*) curves of the mechanics tables (`collapse`) |

pub mod arrest;
pub mod censoring;
pub mod coarsening;
pub mod collapse;
pub mod directory;
pub mod jamming;
mod jamming_summary;
pub mod load;
pub mod lsq;
mod point;
pub mod reference;
mod replica;
mod rows;
pub mod scaling;

pub use crate::store::fits::FitRow;
pub use censoring::Censoring;
pub use directory::fit_directory;
