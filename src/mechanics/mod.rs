//! Mechanics: linear viscoelastic response of a frozen packing (MODEL.md §9,
//! MECHANICS.md). `backbone` (force balance, rattlers out), `matrices` (stiffness K and
//! damping B by blocks), `modulus` (G*(ω) by the sparse Schur complement and its limits),
//! `modes` (dense mode sums for small systems, the independent second method).

pub mod backbone;
pub mod matrices;
pub mod modes;
pub mod modulus;
pub mod response;
