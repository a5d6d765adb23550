//! The engine: Durian's bubble model with gas-diffusion coarsening (sections cited as MODEL.md §N).
//!
//! A library of small pieces named after the model's notions; it opens no file and knows
//! nothing of manifests. Data flows `prepare` → `run::coarsen` → `RunOutput`.
//!
//! | notion (MODEL.md)               | where                          |
//! |---------------------------------|--------------------------------|
//! | periodic box, minimum image §1  | `space`                        |
//! | neighbour (Verlet) list         | `partition`                    |
//! | pair force, energy, stress §2   | `energy`                       |
//! | the pair kernel, vectorised     | `gather`                       |
//! | chord A_ij §3                   | `chord`                        |
//! | thin-film term, R_c forms §3    | `gas`                          |
//! | equations of motion §2–3        | `dynamics`                     |
//! | vanishing bubbles §4            | `removal`                      |
//! | Heun integrator §5              | `integrate`                    |
//! | quasistatic limit, arrest §5a   | `quasistatic`                  |
//! | preparation §6, FIRE            | `prepare`, `minimize`          |
//! | contacts, rattler rule, z §7    | `structure`                    |
//! | observables §8                  | `observe`                      |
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
