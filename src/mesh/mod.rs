//! Geometry every coder shares: the mesh adjacency the predictors walk, and the lattice that
//! carries the guarantee.

pub mod adjacency;
pub mod lattice;
