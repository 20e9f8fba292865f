//! The user's side of the codec: the animation, the encoder and decoder, their options and errors,
//! checking a stream, and error measures.

pub mod animation;
pub mod decoder;
pub mod encoder;
pub mod error;
pub mod metrics;
pub mod verify;
