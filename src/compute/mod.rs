//! Where the data-parallel stages run: the backend trait, the GPU backend (WGSL kernels of
//! `shaders/`), and `kernels/`, each kernel's CPU twin of the same name.

pub mod backend;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod kernels;
pub mod synthetic;
