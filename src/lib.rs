//! lumel: a baker of static terrain lighting.
//!
//! Two bakers compute the same quantity (SPEC §4): [`cpu`], a ray tracer over the exact
//! terrain surface through a maximum mipmap, and [`gpu`], the "texel mapping" method on
//! Vulkan. Both start from a [`scene::Scene`] and return a [`lightmap::Lightmap`].
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod auto;
pub mod bake;
pub mod bvh;
pub mod camera;
pub mod chart;
pub mod compare;
pub mod cpu;
pub mod error;
pub mod generate;
pub mod gpu;
pub mod heatmap;
pub mod heightmap;
pub mod ini;
pub mod light_camera;
pub mod lighting;
pub mod lightmap;
pub mod maxmip;
pub mod mesh;
pub mod output;
pub mod preview;
pub mod profile;
pub mod progress;
pub mod quality;
pub mod quality_sweep;
pub mod scene;
pub mod terrain;

pub use error::{Error, Result};
