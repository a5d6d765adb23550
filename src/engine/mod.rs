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
//! | the pair kernel, vectorised     | `gather`                       |
//! | chord A_ij                      | `chord`                        |
//! | thin-film term, R_c forms       | `gas`                          |
//! | equations of motion             | `dynamics`                     |
//! | vanishing bubbles               | `removal`                      |
//! | Heun integrator                 | `integrate`                    |
//! | quasistatic limit, arrest       | `quasistatic`                  |
//! | preparation, FIRE               | `prepare`, `minimize`          |
//! | contacts, rattler rule, z       | `structure`                    |
//! | observables                     | `observe`                      |
//! | one replica end to end          | `run`                          |

pub mod chord;
pub mod dynamics;
pub mod energy;
pub mod foam;
pub mod gas;
pub mod gather;
pub mod integrate;
pub mod minimize;
pub mod observe;
pub mod params;
pub mod partition;
pub mod prepare;
pub mod quasistatic;
pub mod removal;
pub mod rkc;
pub mod run;
pub mod space;
pub mod structure;
