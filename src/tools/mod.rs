//! What is built around the bakers: comparison and heat maps, scene generation,
//! profiling (with one exporter per format) and the quality sweep with its charts.

pub mod chart;
pub mod compare;
pub mod csv;
pub mod export;
pub mod generate;
pub mod heatmap;
pub mod material;
pub mod profile;
pub mod quality_sweep;
pub mod sky;
