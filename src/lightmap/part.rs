//! A part of a lightmap (`--region`, `--tiles`): an EXR of the window's lumels whose
//! header says where they go (`lumel.window`, U0,V0,W,H), in what (`lumel.full`, W,H),
//! from what (`lumel.hash`, the scene's and flags' hash) and what merge then applies
//! (`lumel.blur`, σ). Blur is not applied to parts.

use super::bands::Bands;
use super::region::Region;
use crate::error::{Error, Result};
use crate::lightmap::meta::{FileMeta, NodataLumels};
use crate::lightmap::Lightmap;
use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::*;
use std::path::Path;

/// What a part's header holds.
#[derive(Debug, Clone, PartialEq)]
pub struct PartHeader {
    /// Its window.
    pub window: Region,
    /// The whole lightmap's size.
    pub full: (u32, u32),
    /// The scene and flags hash.
    pub hash: String,
    /// The blur merge applies.
    pub blur: f32,
    /// What the whole file carries (bands, georeferencing, nodata) and the window's
    /// nodata lumels.
    pub meta: PartMeta,
}

/// A part's share of the whole lightmap's [`FileMeta`]: stored in the header as JSON
/// (`lumel.meta`), its nodata lumels as the alpha channel (0 = nodata).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PartMeta {
    /// One band.
    pub one_band: bool,
    /// The whole lightmap's georeferencing.
    pub geo: Option<crate::scene::heightmap::GeoReference>,
    /// With nodata lumels: the value they are written as (None inside: NaN).
    pub nodata: Option<Option<f64>>,
    /// The window's nodata lumels, row-major (empty without nodata).
    #[serde(skip)]
    pub holes: Vec<bool>,
}

impl PartMeta {
    /// The part of `meta` (of a lightmap `full_width` lumels wide) for window `r`.
    pub fn of(meta: &FileMeta, full_width: u32, r: Region) -> Self {
        PartMeta {
            one_band: meta.one_band,
            geo: meta.geo.clone(),
            nodata: meta.nodata.as_ref().map(|n| n.value),
            holes: meta.nodata_window(full_width, [r.u0, r.v0, r.w, r.h]),
        }
    }
}

/// A part: its header and lumels (window-sized).
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// The header.
    pub header: PartHeader,
    /// The window's lumels.
    pub lumels: Lumels,
}

/// What a part's lumels hold: light (RGB) or named bands (`output = radiation`'s five,
/// stored as channels of those names, the band list in `lumel.bands`).
#[derive(Debug, Clone, PartialEq)]
pub enum Lumels {
    /// RGB light (every output but radiation).
    Light(Lightmap),
    /// Named float bands.
    Bands(Bands),
}

impl Lumels {
    /// Width and height.
    pub fn size(&self) -> (u32, u32) {
        match self {
            Lumels::Light(l) => (l.width, l.height),
            Lumels::Bands(b) => (b.width, b.height),
        }
    }

    /// What the lumels are, for messages: "RGB light" or the band names.
    fn kind(&self) -> String {
        match self {
            Lumels::Light(_) => "RGB light".into(),
            Lumels::Bands(b) => format!("the bands {}", b.names.join(", ")),
        }
    }

    /// Every value, lumel after lumel (a lumel's channels or bands in order).
    fn values(&self) -> Box<dyn Iterator<Item = f32> + '_> {
        match self {
            Lumels::Light(l) => Box::new(l.data.iter().flatten().copied()),
            Lumels::Bands(b) => Box::new(b.data.iter().copied()),
        }
    }

    /// Values a lumel.
    fn per_lumel(&self) -> usize {
        match self {
            Lumels::Light(_) => 3,
            Lumels::Bands(b) => b.names.len(),
        }
    }

    /// An all-zero map of `w`×`h` lumels of the same kind.
    fn zeros_like(&self, w: u32, h: u32) -> Lumels {
        match self {
            Lumels::Light(_) => Lumels::Light(Lightmap::filled(w, h, [0.0; 3])),
            Lumels::Bands(b) => Lumels::Bands(Bands::zeros(w, h, b.names)),
        }
    }

    /// Whether `other` holds the same kind (light, or the same bands).
    fn same_kind(&self, other: &Lumels) -> bool {
        match (self, other) {
            (Lumels::Light(_), Lumels::Light(_)) => true,
            (Lumels::Bands(a), Lumels::Bands(b)) => a.names == b.names,
            _ => false,
        }
    }

    /// Copies lumel (su, sv) of `src` (the same kind) to (u, v).
    fn copy_lumel(&mut self, src: &Lumels, (su, sv): (u32, u32), (u, v): (u32, u32)) {
        match (self, src) {
            (Lumels::Light(d), Lumels::Light(s)) => {
                let i = (v * d.width + u) as usize;
                d.data[i] = s.get(su, sv);
            }
            (Lumels::Bands(d), Lumels::Bands(s)) => {
                let n = d.names.len();
                let i = (v * d.width + u) as usize * n;
                let j = (sv * s.width + su) as usize * n;
                d.data[i..i + n].copy_from_slice(&s.data[j..j + n]);
            }
            _ => {}
        }
    }

    /// Refuses a non-finite value (a bug in lumel: nothing written).
    fn check_finite(&self) -> Result<()> {
        match self {
            Lumels::Light(l) => l.check_finite(),
            Lumels::Bands(b) => b.check_finite(),
        }
    }
}

/// The window of `whole` (a full-size radiation bake) as bands of its own.
pub fn crop_bands(whole: &Bands, r: Region) -> Bands {
    let n = whole.names.len();
    let data = (r.v0..r.v0 + r.h)
        .flat_map(|v| (r.u0..r.u0 + r.w).map(move |u| (u, v)))
        .flat_map(|(u, v)| {
            let i = (v * whole.width + u) as usize * n;
            whole.data[i..i + n].iter().copied()
        })
        .collect();
    Bands {
        width: r.w,
        height: r.h,
        names: whole.names,
        data,
    }
}

/// The window of `whole` (a full-size bake) as a lightmap of its own.
pub fn crop(whole: &Lightmap, r: Region) -> Lightmap {
    let data = (r.v0..r.v0 + r.h)
        .flat_map(|v| (r.u0..r.u0 + r.w).map(move |u| (u, v)))
        .map(|(u, v)| whole.get(u, v))
        .collect();
    Lightmap {
        width: r.w,
        height: r.h,
        data,
    }
}

fn text(s: &str) -> AttributeValue {
    AttributeValue::Text(Text::from(s))
}

/// Writes `part` to `path` (not atomically; see [`super::files::write_atomic`]); a
/// part holding a non-finite lumel is refused ([`Lightmap::check_finite`]) like every
/// lightmap.
pub fn encode(part: &Part, path: &Path) -> Result<()> {
    part.lumels.check_finite()?;
    let (w, h) = part.lumels.size();
    let (w, h) = (w as usize, h as usize);
    let holes = &part.header.meta.holes;
    let alpha = |i: usize| match holes.get(i).copied().unwrap_or(false) {
        true => 0.0f32,
        false => 1.0,
    };
    let attributes = header_attributes(part)?;
    let written = match &part.lumels {
        Lumels::Light(lm) => {
            let pixels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
                let p = lm.data[y * w + x];
                (p[0], p[1], p[2], alpha(y * w + x))
            });
            let mut image = Image::from_layer(Layer::new(
                (w, h),
                LayerAttributes::default(),
                Encoding::FAST_LOSSLESS,
                pixels,
            ));
            image.attributes.other.extend(attributes);
            image.write().to_file(path)
        }
        Lumels::Bands(b) => {
            let mut image = bands_image(b, (0..w * h).map(alpha).collect());
            image.attributes.other.extend(attributes);
            image.write().to_file(path)
        }
    };
    written.map_err(|e| Error::Io {
        context: format!("writing part {}", path.display()),
        cause: std::io::Error::other(e.to_string()),
    })
}

/// The header attributes of `part`: window, whole size, hash, blur, meta, (bands) and
/// the checksum over them and its lumels.
fn header_attributes(part: &Part) -> Result<Vec<(Text, AttributeValue)>> {
    let hd = &part.header;
    let meta = serde_json::to_string(&hd.meta).map_err(|e| Error::Internal(e.to_string()))?;
    let mut out = vec![
        (Text::from("lumel.window"), text(&hd.window.text())),
        (
            Text::from("lumel.full"),
            text(&format!("{},{}", hd.full.0, hd.full.1)),
        ),
        (Text::from("lumel.hash"), text(&hd.hash)),
        (Text::from("lumel.blur"), text(&format!("{:?}", hd.blur))),
    ];
    if let Lumels::Bands(b) = &part.lumels {
        out.push((Text::from("lumel.bands"), text(&b.names.join(","))));
    }
    let check = checksum(&fields(hd, &meta), &part.lumels, &hd.meta.holes);
    out.push((Text::from("lumel.meta"), text(&meta)));
    out.push((Text::from("lumel.check"), text(&check)));
    Ok(out)
}

/// A part's image of named bands: a 32-bit float channel a band and `A` (0 = nodata).
fn bands_image(b: &Bands, alpha: Vec<f32>) -> Image<Layer<AnyChannels<FlatSamples>>> {
    let mut channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = (0..b.names.len())
        .map(|k| AnyChannel::new(b.names[k], FlatSamples::F32(b.band(k))))
        .collect();
    channels.push(AnyChannel::new("A", FlatSamples::F32(alpha)));
    Image::from_layer(Layer::new(
        (b.width as usize, b.height as usize),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(channels),
    ))
}

/// The header fields merge uses, as the text [`checksum`] covers: the window, the
/// whole size, the hash, the blur and the meta JSON, as they are stored.
fn fields(hd: &PartHeader, meta_json: &str) -> String {
    format!(
        "{}|{},{}|{}|{:?}|{meta_json}",
        hd.window.text(),
        hd.full.0,
        hd.full.1,
        hd.hash,
        hd.blur
    )
}

/// FNV-1a over `fields` and every lumel's bits and nodata flag: what `lumel.check`
/// holds, so that a part changed after the bake (its lumels, its `lumel.full`, …) is
/// told from one the bake wrote. An integrity check, not a signature.
fn checksum(fields: &str, lm: &Lumels, holes: &[bool]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= *b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(fields.as_bytes());
    if let Lumels::Bands(b) = lm {
        eat(b.names.join(",").as_bytes());
    }
    let n = lm.per_lumel();
    for (k, c) in lm.values().enumerate() {
        eat(&c.to_bits().to_le_bytes());
        if k % n == n - 1 {
            eat(&[holes.get(k / n).copied().unwrap_or(false) as u8]);
        }
    }
    format!("{h:016x}")
}

/// `lumel.full`'s text as W,H: two whole numbers from 1 to the largest lightmap side.
fn full_size(s: &str) -> Option<(u32, u32)> {
    let (w, h) = s.split_once(',')?;
    let side = |t: &str| {
        t.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (1..=crate::scene::MAX_LIGHTMAP_SIDE).contains(v))
    };
    Some((side(w)?, side(h)?))
}

/// Reads a part written by [`encode`]; a file without the header is bad input.
pub fn read(path: &Path) -> Result<Part> {
    let bad = |what: String| Error::input(path, 0, what);
    crate::scene::inputs::regular(path).map_err(|m| bad(format!("{m}; expected a part")))?;
    let cannot = |e: String| {
        bad(format!(
            "cannot read part: {e}; expected an EXR part of `lumel bake --region`"
        ))
    };
    let header = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| cannot(e.to_string()))?
        .headers
        .into_iter()
        .next()
        .ok_or_else(|| cannot("no header".into()))?;
    // A single-part file keeps custom attributes in its one header, which the reader
    // may hand back as image or as layer attributes: look in both.
    let attr = |k: &str| -> Option<String> {
        let key = Text::from(k);
        let v = header
            .shared_attributes
            .other
            .get(&key)
            .or_else(|| header.own_attributes.other.get(&key));
        match v {
            Some(AttributeValue::Text(t)) => Some(t.to_string()),
            _ => None,
        }
    };
    let (lumels, holes) = match attr("lumel.bands") {
        None => read_light(path).map_err(cannot)?,
        Some(names) => read_bands(path, &names).map_err(cannot)?,
    };
    let missing = |k: &str| {
        bad(format!(
            "no `{k}` in the header; expected a part written by `lumel bake --region` or `--tiles`"
        ))
    };
    let window = attr("lumel.window")
        .and_then(|s| Region::parse(&s))
        .ok_or_else(|| missing("lumel.window"))?;
    let full_text = attr("lumel.full").ok_or_else(|| missing("lumel.full"))?;
    let full = full_size(&full_text).ok_or_else(|| {
        bad(format!(
            "lumel.full is {full_text:?}; expected W,H, two whole numbers from 1 to {}",
            crate::scene::MAX_LIGHTMAP_SIDE
        ))
    })?;
    let window_text = attr("lumel.window").unwrap_or_default();
    if !window.fits(full) {
        return Err(bad(format!(
            "lumel.window {window_text} lies outside the {}x{} lightmap of lumel.full",
            full.0, full.1
        )));
    }
    let hash = attr("lumel.hash").ok_or_else(|| missing("lumel.hash"))?;
    let blur_text = attr("lumel.blur").ok_or_else(|| missing("lumel.blur"))?;
    let blur = blur_text
        .parse::<f32>()
        .ok()
        .filter(|b| b.is_finite() && (0.0..=MAX_BLUR).contains(b))
        .ok_or_else(|| {
            bad(format!(
                "lumel.blur is {blur_text:?}; expected a blur σ from 0 to {MAX_BLUR} lumels"
            ))
        })?;
    let meta_json = attr("lumel.meta").ok_or_else(|| missing("lumel.meta"))?;
    let meta: PartMeta = serde_json::from_str(&meta_json)
        .map_err(|e| bad(format!("lumel.meta is not what `lumel bake` writes: {e}")))?;
    let check = attr("lumel.check").ok_or_else(|| missing("lumel.check"))?;
    if lumels.size() != (window.w, window.h) {
        let (w, h) = lumels.size();
        return Err(bad(format!(
            "{w}x{h} lumels for a {}x{} window",
            window.w, window.h
        )));
    }
    if let Some((k, value)) = lumels.values().enumerate().find(|(_, v)| !v.is_finite()) {
        let at = k / lumels.per_lumel();
        let (u, v) = (at as u32 % window.w, at as u32 / window.w);
        return Err(bad(format!(
            "lumel ({u}, {v}) of the part is {value:?}; expected finite values (a bake writes no other)"
        )));
    }
    let header = PartHeader {
        window,
        full,
        hash,
        blur,
        meta: PartMeta {
            // The alpha as written: the window's nodata lumels (all 1 without nodata).
            holes: if meta.nodata.is_some() {
                holes.clone()
            } else {
                Vec::new()
            },
            ..meta
        },
    };
    // The checksum covers the alpha as read, as `encode` covered it as written.
    let expected = checksum(&fields(&header, &meta_json), &lumels, &holes);
    if expected != check {
        return Err(bad(format!(
            "its lumels or header were changed after the bake (lumel.check {check}, the file's contents give {expected}); expected a part as `lumel bake` wrote it: bake it again"
        )));
    }
    Ok(Part { header, lumels })
}

/// A light part's RGB lumels and nodata flags (alpha 0).
fn read_light(path: &Path) -> std::result::Result<(Lumels, Vec<bool>), String> {
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| {
            let n = res.width() * res.height();
            (res.width(), vec![[0.0f32; 3]; n], vec![false; n])
        },
        |(w, px, holes): &mut (usize, Vec<[f32; 3]>, Vec<bool>),
         pos,
         (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
            holes[pos.y() * *w + pos.x()] = a == 0.0;
        },
    )
    .map_err(|e| e.to_string())?;
    let size = image.layer_data.size;
    let (_, px, holes) = image.layer_data.channel_data.pixels;
    let lm = Lightmap {
        width: size.width() as u32,
        height: size.height() as u32,
        data: px,
    };
    Ok((Lumels::Light(lm), holes))
}

/// A bands part's lumels (`names`, from `lumel.bands`: radiation's five) and nodata
/// flags (its `A` channel 0).
fn read_bands(path: &Path, names: &str) -> std::result::Result<(Lumels, Vec<bool>), String> {
    let known = super::bands::RADIATION;
    if names != known.join(",") {
        return Err(format!(
            "lumel.bands is {names:?}; expected {:?} (radiation's bands)",
            known.join(",")
        ));
    }
    let mut wanted = known.to_vec();
    wanted.push("A");
    let (w, h, channels) = super::bands::read_channels(path, &wanted)?;
    let bands = Bands::interleaved(w as u32, h as u32, known, &channels);
    let holes = channels[known.len()].iter().map(|&a| a == 0.0).collect();
    Ok((Lumels::Bands(bands), holes))
}

/// The largest blur σ in lumels, for `--blur`, `[bake] blur` and a part's header.
pub const MAX_BLUR: f32 = 256.0;

/// Assembles `parts` into the whole lightmap: they must share the hash and the full
/// size and cover every lumel exactly once (else bad input naming the first file that
/// differs, or the gap's or overlap's lumel rectangle). Returns it with the blur σ and
/// what the whole file carries.
pub fn assemble(parts: &[(std::path::PathBuf, Part)]) -> Result<(Lumels, f32, FileMeta)> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::Usage("merge needs at least one part".into()));
    };
    let hd = &first.header;
    for (p, part) in &parts[1..] {
        let h = &part.header;
        if h.hash != hd.hash {
            return Err(Error::input(
                p,
                0,
                format!(
                    "part of another scene or other flags (hash {} vs {} in {})",
                    h.hash,
                    hd.hash,
                    first_path.display()
                ),
            ));
        }
        if !part.lumels.same_kind(&first.lumels) {
            return Err(Error::input(
                p,
                0,
                format!(
                    "part holds {} but {} holds {}; expected parts of one bake",
                    part.lumels.kind(),
                    first_path.display(),
                    first.lumels.kind()
                ),
            ));
        }
        if h.blur.to_bits() != hd.blur.to_bits() {
            return Err(Error::input(
                p,
                0,
                format!(
                    "part blurred with σ = {} but {} with σ = {}; expected parts of one bake",
                    h.blur,
                    first_path.display(),
                    hd.blur
                ),
            ));
        }
        if h.full != hd.full {
            return Err(Error::input(
                p,
                0,
                format!(
                    "part of a {}x{} lightmap; {} is of {}x{}",
                    h.full.0,
                    h.full.1,
                    first_path.display(),
                    hd.full.0,
                    hd.full.1
                ),
            ));
        }
    }
    let (w, h) = hd.full;
    let mut owner: Vec<u32> = vec![u32::MAX; w as usize * h as usize];
    let mut out = first.lumels.zeros_like(w, h);
    let mut holes = vec![false; w as usize * h as usize];
    for (k, (p, part)) in parts.iter().enumerate() {
        let r = part.header.window;
        if !r.fits((w, h)) {
            return Err(Error::input(
                p,
                0,
                format!("window {} lies outside the {w}x{h} lightmap", r.text()),
            ));
        }
        for v in r.v0..r.v0 + r.h {
            for u in r.u0..r.u0 + r.w {
                let i = (v * w + u) as usize;
                if owner[i] != u32::MAX {
                    let other = &parts[owner[i] as usize];
                    let o = overlap(r, other.1.header.window);
                    return Err(Error::input(
                        p,
                        0,
                        format!(
                            "overlaps {} in lumels {} (U0,V0,W,H)",
                            other.0.display(),
                            o.text()
                        ),
                    ));
                }
                owner[i] = k as u32;
                out.copy_lumel(&part.lumels, (u - r.u0, v - r.v0), (u, v));
                let j = ((v - r.v0) * r.w + u - r.u0) as usize;
                holes[i] = part.header.meta.holes.get(j).copied().unwrap_or(false);
            }
        }
    }
    if let Some(i) = owner.iter().position(|&o| o == u32::MAX) {
        let gap = gap_rect(&owner, w, h, i);
        return Err(Error::Usage(format!(
            "the parts leave lumels {} (U0,V0,W,H) uncovered",
            gap.text()
        )));
    }
    let meta = FileMeta {
        one_band: hd.meta.one_band,
        geo: hd.meta.geo.clone(),
        nodata: hd.meta.nodata.map(|value| NodataLumels {
            value,
            lumels: holes,
        }),
    };
    Ok((out, hd.blur, meta))
}

fn overlap(a: Region, b: Region) -> Region {
    let (u0, v0) = (a.u0.max(b.u0), a.v0.max(b.v0));
    let u1 = (a.u0 + a.w).min(b.u0 + b.w);
    let v1 = (a.v0 + a.h).min(b.v0 + b.h);
    Region {
        u0,
        v0,
        w: u1 - u0,
        h: v1 - v0,
    }
}

/// The uncovered rectangle starting at lumel `i`: as wide as the run of uncovered lumels
/// in its row, as tall as the rows below that are uncovered over that run.
fn gap_rect(owner: &[u32], w: u32, h: u32, i: usize) -> Region {
    let (u0, v0) = (i as u32 % w, i as u32 / w);
    let free = |u: u32, v: u32| owner[(v * w + u) as usize] == u32::MAX;
    let mut u1 = u0;
    while u1 < w && free(u1, v0) {
        u1 += 1;
    }
    let mut v1 = v0;
    while v1 < h && (u0..u1).all(|u| free(u, v1)) {
        v1 += 1;
    }
    Region {
        u0,
        v0,
        w: u1 - u0,
        h: v1 - v0,
    }
}
