//! Entropy coding: the binary range coder and the adaptive integer and bit-tree models on it.

pub mod intcoder;
pub mod rangecoder;
