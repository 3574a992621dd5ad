//! aftc's verifier: claims of a stability proof, certificates on clarabel with an
//! independent a-posteriori check, interval branch-and-bound, and a falsifier.

pub mod budget;
pub mod campaign;
pub mod check;
pub mod claim;
pub mod diag;
pub mod interval;
pub mod models;
pub mod outdir;
pub mod poly;
pub mod progress;
pub mod report;
pub mod sample;
pub mod simulate;
pub mod sos;
pub mod stream;
pub mod theorem;
pub mod verify;
