//! One file per coding tool: key frames (`intra`), the paper's octree and delta coders, the motion
//! field, the triangle list (`connectivity`) and the space-time predictive coder (`predict`).

pub mod connectivity;
pub mod delta;
pub mod field;
pub mod intra;
pub mod octree;
pub mod predict;
