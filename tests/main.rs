//! lumel's integration tests, one binary (docs/testing.md): one link instead of one a
//! file, and one harness that keeps both cores busy to the last test (as separate
//! binaries, each file's slowest test ran alone at its end). Each file is a module:
//! `cargo test --release --test suite quality::` runs one.

mod common;

mod bounces;
mod cli;
mod compare;
mod cpu_analytic;
mod deploy;
mod docs;
mod export;
mod exposed;
mod fuzz;
mod generate;
mod gis;
mod hardening;
mod hardening_three;
mod image_sky;
mod lamps;
mod layering;
mod meshes;
mod objects;
mod preview;
mod profile;
mod quality;
mod radiation;
mod rasters;
mod regions;
mod saga;
mod sky;
mod sky_maps;
mod sun_path;
mod vulkan;
