//! hymesh-viewer: plays back `.hym` animated-mesh streams with wgpu, shows each vertex's error
//! against the original as a heatmap, and the stream's structure on a timeline.
//!
//! The logic (playback clock, decoding worker, colour maps, timeline geometry, camera) lives in
//! modules that need no window; [`app`] puts them in an eframe window, and [`offscreen`] renders
//! with the same [`renderer`] without one.

pub mod app;
pub mod camera;
pub mod colormap;
pub mod mesh;
pub mod offscreen;
pub mod playback;
pub mod renderer;
pub mod scene;
pub mod settings;
pub mod stream;
pub mod timeline;
pub mod worker;
