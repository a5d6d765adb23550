//! Mechanics: linear viscoelastic response of a frozen packing (docs/model.md, "Linear response",
//! docs/model.md, "Linear response"). `backbone` (force balance, rattlers out), `matrices` (stiffness K and
//! damping B by blocks), `modulus` (G*(ω) by the sparse Schur complement and its limits),
//! `modes` (dense mode sums for small systems, the independent second method).

pub mod backbone;
pub mod matrices;
pub mod modes;
pub mod modulus;
pub mod response;
