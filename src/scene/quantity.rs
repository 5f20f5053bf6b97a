//! What a bake's lumels hold (`[bake] output`, `--output`; docs/gis.md).

use serde::Serialize;

/// The quantity a bake computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// E of docs/lumels.md: every light, RGB.
    #[default]
    Light,
    /// The sky-view factor, the GIS definition: the fraction of the sky hemisphere's
    /// solid angle (above the horizontal plane) the point sees, meshes included; one
    /// band from 0 to 1. The scene's lights play no part.
    Svf,
    /// Direct beam energy in Wh/m² over every sun path (`type = 4`), attenuated by each
    /// path's `transmittance`; one band. Other lights play no part.
    Insolation,
    /// Solar radiation under r.sun's clear sky (SPEC §11): five bands — global, beam,
    /// diffuse, reflected (Wh/m²) and sun hours — over every sun path's period.
    Radiation,
}

impl Quantity {
    /// The `[bake] output` value.
    pub fn parse(s: &str) -> Option<Quantity> {
        match s.trim().to_ascii_lowercase().as_str() {
            "light" => Some(Quantity::Light),
            "svf" => Some(Quantity::Svf),
            "insolation" => Some(Quantity::Insolation),
            "radiation" => Some(Quantity::Radiation),
            _ => None,
        }
    }

    /// The value as written in a scene.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Light => "light",
            Quantity::Svf => "svf",
            Quantity::Insolation => "insolation",
            Quantity::Radiation => "radiation",
        }
    }

    /// Whether the output has one band (written as a grey or one-channel image).
    pub fn one_band(self) -> bool {
        matches!(self, Quantity::Svf | Quantity::Insolation)
    }

    /// Whether its lumels are Wh/m² or hours, beyond what a PNG holds.
    pub fn energy(self) -> bool {
        matches!(self, Quantity::Insolation | Quantity::Radiation)
    }
}
