//! lumel: a baker of static terrain lighting.
//!
//! Two bakers compute the same quantity (docs/lumels.md): [`cpu`], a ray tracer over the exact
//! terrain surface through a maximum mipmap, and [`gpu`], the "texel mapping" method on
//! Vulkan. Both start from a [`scene::Scene`] and return a [`lightmap::Lightmap`].
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod bake;
pub mod colour;
pub mod cpu;
pub mod env;
pub mod error;
pub mod geometry;
pub mod gpu;
pub mod lightmap;
pub mod preview;
pub mod progress;
pub mod quality;
pub mod radiation;
pub mod scene;
pub mod tools;

pub use error::{Error, Result};
