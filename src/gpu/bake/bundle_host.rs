//! `--reduce readback` for the bounces (docs/bounces.md): one direction's pixel lists,
//! read back, sorted and paired on the host exactly as `glsl/bundle_pairs.comp` does on
//! the device. Both sum the same 32-bit fixed-point values (the shader's arithmetic is
//! `precise`, this one has no fused multiply-adds, and both round the same way) with
//! integer additions, so the sums, and the lightmaps, are identical bit for bit.

/// The shader's node flags and limits (`glsl/bundle_pairs.comp`).
const BLOCKER: u32 = 0x3FFF_FFFF;
const FRONT: u32 = 0x8000_0000;
const MAX_LIST: usize = 64;
const UNIT: f32 = 1_048_576.0;
/// u32 words of sums per id: for +v then −v three channels' (low, high) words, then
/// the two counts.
pub const WORDS: usize = 14;

/// One direction's lists as the raster left them.
pub struct Lists<'a> {
    /// Each framebuffer pixel's first node (u32::MAX: none), rows `fb_width` long.
    pub heads: &'a [u32],
    /// Nodes: depth bits, id | FRONT, terrain lumel coordinates as f32 bits.
    pub nodes: &'a [[u32; 4]],
    /// Each node's successor in its pixel's list.
    pub next: &'a [u32],
    /// The framebuffer's row length.
    pub fb_width: u32,
    /// This direction's pixels along x and y.
    pub view: [u32; 2],
}

/// What a surface reflects: E_{k−1} (xyz of each vec4) and ρ per id, over a W×H
/// lightmap whose ids come first.
pub struct Surfaces<'a> {
    /// E_{k−1} per id (vec4s, w unused).
    pub prev: &'a [[f32; 4]],
    /// ρ per id.
    pub albedo: &'a [[f32; 4]],
    /// Lightmap W, H.
    pub grid: [u32; 2],
    /// The first bounce's sun map over (F·W)×(F·H) and F (`glsl/bundle_pairs.comp`).
    pub suns: Option<(&'a [[f32; 4]], u32)>,
}

/// What one direction's pairing counted.
#[derive(Debug, Default, Clone, Copy)]
pub struct Paired {
    /// Pixel lists longer than the shader keeps.
    pub long_lists: u32,
    /// Fragments that received from a facing neighbour.
    pub pairs: u64,
}

/// Pairs every pixel of `lists` into `sums` (`WORDS` per id).
pub fn pair(lists: &Lists, s: &Surfaces, sums: &mut [u32]) -> Paired {
    let mut long = 0;
    let mut pairs = 0;
    let mut list: Vec<[u32; 4]> = Vec::with_capacity(MAX_LIST);
    for n in 0..lists.view[0] * lists.view[1] {
        let px = ((n / lists.view[0]) * lists.fb_width + n % lists.view[0]) as usize;
        list.clear();
        let mut i = lists.heads[px];
        while i != u32::MAX && (i as usize) < lists.nodes.len() {
            if list.len() == MAX_LIST {
                long += 1;
                break;
            }
            let v = lists.nodes[i as usize];
            let at = list.partition_point(|w| (w[0], w[1]) <= (v[0], v[1]));
            list.insert(at, v);
            i = lists.next[i as usize];
        }
        pairs += receive_along(&list, s, sums);
    }
    Paired {
        long_lists: long,
        pairs,
    }
}

/// Every surface on one pixel's sorted line receives from its neighbour; returns how
/// many saw one.
fn receive_along(list: &[[u32; 4]], s: &Surfaces, sums: &mut [u32]) -> u64 {
    let mut pairs = 0;
    let surface = |n: &[u32; 4]| (n[1] & !FRONT) != BLOCKER;
    let front = |n: &[u32; 4]| (n[1] & FRONT) != 0;
    for (i, a) in list.iter().enumerate() {
        if !surface(a) {
            continue;
        }
        let id = (a[1] & !FRONT) as usize;
        let (sign, from) = if front(a) {
            (1, i.checked_sub(1).map(|j| &list[j]))
        } else {
            (0, list.get(i + 1))
        };
        let from = from.filter(|b| surface(b) && front(b) != front(a));
        pairs += from.is_some() as u64;
        receive(id, sign, from, s, sums);
    }
    pairs
}

/// Counts one fragment of `to` for `sign` (0: +v, 1: −v) and adds what it sees.
fn receive(to: usize, sign: usize, from: Option<&[u32; 4]>, s: &Surfaces, sums: &mut [u32]) {
    let at = to * WORDS;
    sums[at + 12 + sign] = sums[at + 12 + sign].wrapping_add(1);
    let Some(from) = from else {
        return;
    };
    let rho = s.albedo[(from[1] & !FRONT) as usize];
    let e = light_at(from, s);
    for c in 0..3 {
        let v = rho[c] * e[c];
        let x = (v.clamp(0.0, 4095.0) * UNIT + 0.5) as u32;
        if x == 0 {
            continue;
        }
        let k = at + sign * 6 + c * 2;
        let old = sums[k];
        sums[k] = old.wrapping_add(x);
        if old > u32::MAX - x {
            sums[k + 1] = sums[k + 1].wrapping_add(1);
        }
    }
}

/// E_{k−1} where node `n` lies: a texel's own, a terrain point's bilinear between
/// lumel centres (plus, with a sun map, the suns bilinear between its finer centres).
fn light_at(n: &[u32; 4], s: &Surfaces) -> [f32; 3] {
    let id = (n[1] & !FRONT) as usize;
    let [w, h] = s.grid;
    if id >= (w * h) as usize {
        let p = s.prev[id];
        return [p[0], p[1], p[2]];
    }
    let at = [f32::from_bits(n[2]), f32::from_bits(n[3])];
    let out = bilinear(s.prev, [w, h], at);
    let Some((suns, f)) = s.suns else {
        return out;
    };
    let k = f as f32;
    let fine = bilinear(
        suns,
        [w * f, h * f],
        [(at[0] + 0.5) * k - 0.5, (at[1] + 0.5) * k - 0.5],
    );
    [out[0] + fine[0], out[1] + fine[1], out[2] + fine[2]]
}

/// `map` (W×H, row-major) bilinear between its centres at `at` (clamped to them).
fn bilinear(map: &[[f32; 4]], [w, h]: [u32; 2], at: [f32; 2]) -> [f32; 3] {
    let sx = at[0].max(0.0).min(w as f32 - 1.0);
    let sy = at[1].max(0.0).min(h as f32 - 1.0);
    let (cx, cy) = (sx.floor() as i32, sy.floor() as i32);
    let (dx, dy) = ((cx + 1).min(w as i32 - 1), (cy + 1).min(h as i32 - 1));
    let (fx, fy) = (sx - cx as f32, sy - cy as f32);
    let at = |x: i32, y: i32| map[y as usize * w as usize + x as usize];
    let (a, b, e, g) = (at(cx, cy), at(dx, cy), at(cx, dy), at(dx, dy));
    let mut out = [0.0; 3];
    for c in 0..3 {
        let top = a[c] * (1.0 - fx) + b[c] * fx;
        let bottom = e[c] * (1.0 - fx) + g[c] * fx;
        out[c] = top * (1.0 - fy) + bottom * fy;
    }
    out
}
