//! The engine: Durian's bubble model with gas-diffusion coarsening (sections cited by name from docs/model.md).
//!
//! A library of small pieces named after the model's notions; it opens no file and knows
//! nothing of manifests. Data flows `prepare` → `run::coarsen` → `RunOutput`.
//!
//! | notion (docs/model.md)          | where                          |
//! |---------------------------------|--------------------------------|
//! | periodic box, minimum image     | `space`                        |
//! | neighbour (Verlet) list         | `partition`                    |
//! | pair force, energy, stress      | `energy`                       |
//! | the pair kernels, vectorised    | `gather`                       |
//! | the serial half-list loop       | `fused`                        |
//! | instruction set, threads        | `simd` (chosen by the binary)  |
//! | chord A_ij                      | `chord`                        |
//! | thin-film term, R_c forms       | `gas`                          |
//! | equations of motion             | `dynamics`                     |
//! | vanishing bubbles               | `removal`                      |
//! | a dynamics mode's stepping      | `stepper` (trait), `registry`  |
//! | Heun integrator                 | `integrate`                    |
//! | RKC2 integrator                 | `rkc`                          |
//! | quasistatic limit, arrest       | `quasistatic`                  |
//! | preparation, FIRE               | `prepare`, `minimize`          |
//! | contacts, rattler rule, z       | `structure`                    |
//! | observables                     | `observe`                      |
//! | one replica end to end          | `run`                          |

pub mod chord;
pub mod dynamics;
pub mod energy;
pub mod foam;
pub mod fused;
pub mod gas;
pub mod gather;
pub mod integrate;
pub mod minimize;
pub mod observe;
pub mod params;
pub mod partition;
pub mod prepare;
pub mod quasistatic;
pub mod registry;
pub mod removal;
pub mod rkc;
pub mod run;
pub mod simd;
pub mod space;
pub mod stepper;
pub mod structure;
