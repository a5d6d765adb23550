//! wetfoam: simulations of Durian's bubble model of wet foams with gas-diffusion coarsening,
//! and the tables and fits a paper needs. See docs/DESIGN.md for the layers.

pub mod engine;
pub mod fit;
pub mod mechanics;
pub mod out;
pub mod report;
pub mod store;
pub mod sweep;
