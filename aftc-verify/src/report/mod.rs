//! Reports built from simulation results: publication figures and more.
pub mod figures;
pub mod plot;
