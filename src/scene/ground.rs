//! `size = auto` (docs/gis.md): a georeferenced raster's sides in metres, read from its
//! GeoTIFF tags and GeoKey directory alone (no PROJ): a projected CRS in metres gives
//! the sides from the pixel size; a geographic CRS (degrees) converts its spans to
//! metres on the WGS84 ellipsoid at the raster's centre latitude. Anything else —
//! projected CRSs in feet, geocentric, user-defined without units — is refused by name.

use super::heightmap::GeoReference;

/// GTModelTypeGeoKey and its values.
const MODEL_TYPE: u16 = 1024;
const MODEL_PROJECTED: u16 = 1;
const MODEL_GEOGRAPHIC: u16 = 2;
/// GeographicTypeGeoKey, GeogAngularUnitsGeoKey, ProjectedCSTypeGeoKey,
/// ProjLinearUnitsGeoKey.
const GEOGRAPHIC_TYPE: u16 = 2048;
const ANGULAR_UNITS: u16 = 2054;
const PROJECTED_TYPE: u16 = 3072;
const LINEAR_UNITS: u16 = 3076;
/// EPSG unit codes.
const METRE: u16 = 9001;
const RADIAN: u16 = 9101;
const DEGREE: u16 = 9102;
/// WGS84: semi-major axis and flattening.
const WGS84_A: f64 = 6_378_137.0;
const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// What `size = auto` found.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundSize {
    /// SX, SZ in metres.
    pub size: [f64; 2],
    /// The raster's centre latitude in degrees, for a geographic CRS (a sun path's
    /// default `latitude`).
    pub centre_latitude: Option<f64>,
    /// The CRS in a few words, for messages ("projected EPSG:32617, metres").
    pub crs: String,
}

/// The sides of an `n × m`-pixel raster georeferenced by `g`, in metres; Err names
/// what lumel cannot size.
pub fn ground_size(g: &GeoReference, n: usize, m: usize) -> Result<GroundSize, String> {
    let (pw, ph) = pixel_size(g).ok_or(
        "its georeferencing has no pixel size (several tie points without a transformation)",
    )?;
    let spans = [(n - 1) as f64 * pw, (m - 1) as f64 * ph];
    match g.geokey(MODEL_TYPE) {
        Some(MODEL_PROJECTED) => projected(g, spans),
        Some(MODEL_GEOGRAPHIC) => geographic(g, spans, n, m),
        Some(other) => Err(format!(
            "its model type (GTModelTypeGeoKey) is {other}; lumel sizes projected (1) and geographic (2) rasters"
        )),
        None => Err("it has no GTModelTypeGeoKey (no CRS)".into()),
    }
}

fn projected(g: &GeoReference, spans: [f64; 2]) -> Result<GroundSize, String> {
    let code = g.geokey(PROJECTED_TYPE);
    let name = match code {
        Some(c) if c != 32767 => format!("projected EPSG:{c}"),
        _ => "a user-defined projected CRS".to_string(),
    };
    let metres = match g.geokey(LINEAR_UNITS) {
        Some(METRE) => true,
        Some(u) => {
            return Err(format!(
                "{name} has linear units {u} ({}); lumel sizes projected CRSs in metres (9001)",
                unit_name(u)
            ))
        }
        // GDAL writes the units; without them, the EPSG families known to be in metres.
        None => code.is_some_and(metre_family),
    };
    if !metres {
        return Err(format!(
            "{name} names no linear units (ProjLinearUnitsGeoKey); lumel sizes projected CRSs in metres"
        ));
    }
    Ok(GroundSize {
        size: spans,
        centre_latitude: None,
        crs: format!("{name}, metres"),
    })
}

fn geographic(g: &GeoReference, spans: [f64; 2], n: usize, m: usize) -> Result<GroundSize, String> {
    let to_deg = match g.geokey(ANGULAR_UNITS) {
        None | Some(DEGREE) => 1.0,
        Some(RADIAN) => 180.0 / std::f64::consts::PI,
        Some(u) => {
            return Err(format!(
            "geographic CRS with angular units {u}; lumel reads degrees (9102) and radians (9101)"
        ))
        }
    };
    let c = if g.pixel_is_point() { 0.0 } else { 0.5 };
    let centre = model_point(g, (n - 1) as f64 / 2.0 + c, (m - 1) as f64 / 2.0 + c)
        .ok_or("its georeferencing has no model point")?;
    let lat = centre.1 * to_deg;
    if !(-90.0..=90.0).contains(&lat) {
        return Err(format!("its centre latitude is {lat}°; expected −90 to 90"));
    }
    let [east, north] = metres_per_degree(lat);
    let code = g
        .geokey(GEOGRAPHIC_TYPE)
        .map_or("geographic".to_string(), |c| format!("geographic EPSG:{c}"));
    Ok(GroundSize {
        size: [spans[0] * to_deg * east, spans[1] * to_deg * north],
        centre_latitude: Some(lat),
        crs: format!("{code}, degrees at {lat:.4}°"),
    })
}

/// Metres per degree of longitude and of latitude at latitude `lat` (degrees) on
/// WGS84: the prime vertical radius N·cos φ and the meridian radius M, per degree.
pub fn metres_per_degree(lat: f64) -> [f64; 2] {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let s = lat.to_radians().sin();
    let w = 1.0 - e2 * s * s;
    let n = WGS84_A / w.sqrt();
    let m = WGS84_A * (1.0 - e2) / (w * w.sqrt());
    let rad = std::f64::consts::PI / 180.0;
    [n * lat.to_radians().cos() * rad, m * rad]
}

/// |pixel width|, |pixel height| in model units: the transformation's column lengths,
/// else the pixel scale (with one tie point).
fn pixel_size(g: &GeoReference) -> Option<(f64, f64)> {
    if let Some(t) = g.transformation.as_ref().filter(|t| t.len() == 16) {
        return Some((t[0].hypot(t[4]), t[1].hypot(t[5])));
    }
    match (&g.pixel_scale, &g.tiepoints) {
        (Some(s), Some(tp)) if s.len() >= 2 && tp.len() == 6 => Some((s[0].abs(), s[1].abs())),
        _ => None,
    }
}

/// The model (X, Y) of raster point (i, j).
fn model_point(g: &GeoReference, i: f64, j: f64) -> Option<(f64, f64)> {
    if let Some(t) = g.transformation.as_ref().filter(|t| t.len() == 16) {
        return Some((t[0] * i + t[1] * j + t[3], t[4] * i + t[5] * j + t[7]));
    }
    match (&g.pixel_scale, &g.tiepoints) {
        (Some(s), Some(tp)) if s.len() >= 2 && tp.len() == 6 => {
            Some((tp[3] + (i - tp[0]) * s[0], tp[4] - (j - tp[1]) * s[1]))
        }
        _ => None,
    }
}

/// EPSG projected CRS families in metres: WGS84 UTM north and south, ETRS89 UTM,
/// NAD83 UTM, Web Mercator.
fn metre_family(c: u16) -> bool {
    matches!(c, 32601..=32660 | 32701..=32760 | 25828..=25838 | 26901..=26923 | 3857)
}

fn unit_name(u: u16) -> &'static str {
    match u {
        9002 => "foot",
        9003 => "US survey foot",
        9036 => "kilometre",
        _ => "not metres",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(entries: &[(u16, u16)]) -> Vec<u16> {
        let mut k = vec![1, 1, 0, entries.len() as u16];
        for &(id, v) in entries {
            k.extend([id, 0, 1, v]);
        }
        k
    }

    #[test]
    fn the_shipped_dem_sizes_as_its_scene_says() {
        // jacksboro: 403×344 samples of 1/1200° centred at 36.59 N, PixelIsArea; the
        // scene's hand-typed size is 29978 × 31719 m.
        let d = 1.0 / 1200.0;
        let g = GeoReference {
            pixel_scale: Some(vec![d, d, 0.0]),
            tiepoints: Some(vec![0.0, 0.0, 0.0, -84.41, 36.59 + 172.0 * d, 0.0]),
            geokeys: keys(&[(MODEL_TYPE, 2), (GEOGRAPHIC_TYPE, 4326)]),
            ..Default::default()
        };
        let s = ground_size(&g, 403, 344).unwrap();
        assert!((s.centre_latitude.unwrap() - 36.59).abs() < 1e-9);
        assert!((s.size[0] - 29978.0).abs() < 5.0, "{:?}", s.size);
        assert!((s.size[1] - 31719.0).abs() < 5.0, "{:?}", s.size);
    }

    #[test]
    fn metres_per_degree_matches_the_textbook_values() {
        // At the equator: 111 319.5 m per degree of longitude, 110 574.3 of latitude;
        // at 60°: 55 799.98 and 111 412.2 (WGS84 tables).
        let [e, n] = metres_per_degree(0.0);
        assert!(
            (e - 111_319.49).abs() < 0.1 && (n - 110_574.27).abs() < 0.1,
            "{e} {n}"
        );
        let [e, n] = metres_per_degree(60.0);
        assert!(
            (e - 55_799.98).abs() < 0.5 && (n - 111_412.24).abs() < 0.5,
            "{e} {n}"
        );
    }

    #[test]
    fn projected_metres_size_and_feet_are_refused_by_name() {
        let mut g = GeoReference {
            pixel_scale: Some(vec![30.0, 20.0, 0.0]),
            tiepoints: Some(vec![0.0, 0.0, 0.0, 500_000.0, 4e6, 0.0]),
            geokeys: keys(&[
                (MODEL_TYPE, 1),
                (PROJECTED_TYPE, 32617),
                (LINEAR_UNITS, 9001),
            ]),
            ..Default::default()
        };
        let s = ground_size(&g, 101, 51).unwrap();
        assert_eq!(s.size, [3000.0, 1000.0]);
        assert_eq!(s.centre_latitude, None);
        g.geokeys = keys(&[
            (MODEL_TYPE, 1),
            (PROJECTED_TYPE, 2264),
            (LINEAR_UNITS, 9002),
        ]);
        let e = ground_size(&g, 101, 51).unwrap_err();
        assert!(e.contains("EPSG:2264") && e.contains("foot"), "{e}");
        g.geokeys = keys(&[(MODEL_TYPE, 1), (PROJECTED_TYPE, 2264)]);
        assert!(ground_size(&g, 101, 51)
            .unwrap_err()
            .contains("no linear units"));
        g.geokeys = keys(&[(MODEL_TYPE, 3)]);
        assert!(ground_size(&g, 101, 51).unwrap_err().contains("model type"));
    }
}
