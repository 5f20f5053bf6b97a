//! Instance rectangles packed into one atlas: shelves, tallest first.

/// Packs rectangles of `sizes` `[w, h]` (each already padded) into shelves across an
/// atlas about as wide as it is tall; returns the atlas size and each rectangle's
/// corner, in input order. The same sizes give the same layout.
pub fn shelves(sizes: &[[u32; 2]]) -> ([u32; 2], Vec<[u32; 2]>) {
    if sizes.is_empty() {
        return ([0, 0], Vec::new());
    }
    let area: u64 = sizes.iter().map(|s| s[0] as u64 * s[1] as u64).sum();
    let widest = sizes.iter().map(|s| s[0]).max().unwrap_or(1);
    // Shelves waste some height; a side 10 % above √area keeps the atlas near square.
    let width = widest.max(((area as f64).sqrt() * 1.1).ceil() as u32);
    let mut order: Vec<usize> = (0..sizes.len()).collect();
    order.sort_by_key(|&i| {
        (
            std::cmp::Reverse(sizes[i][1]),
            std::cmp::Reverse(sizes[i][0]),
            i,
        )
    });
    let mut corners = vec![[0u32; 2]; sizes.len()];
    let (mut x, mut y, mut shelf) = (0u32, 0u32, 0u32);
    let mut used_width = 0u32;
    for i in order {
        let [w, h] = sizes[i];
        if x + w > width {
            y += shelf;
            x = 0;
            shelf = 0;
        }
        corners[i] = [x, y];
        x += w;
        used_width = used_width.max(x);
        shelf = shelf.max(h);
    }
    ([used_width, y + shelf], corners)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangles_do_not_overlap_and_fit() {
        let sizes: Vec<[u32; 2]> = (0..40u32)
            .map(|k| [3 + k % 7 * 5, 4 + k * 13 % 11])
            .collect();
        let (atlas, at) = shelves(&sizes);
        for (i, (a, s)) in at.iter().zip(&sizes).enumerate() {
            assert!(a[0] + s[0] <= atlas[0] && a[1] + s[1] <= atlas[1]);
            for (b, t) in at.iter().zip(&sizes).skip(i + 1) {
                let apart = a[0] + s[0] <= b[0]
                    || b[0] + t[0] <= a[0]
                    || a[1] + s[1] <= b[1]
                    || b[1] + t[1] <= a[1];
                assert!(apart, "{a:?} {s:?} and {b:?} {t:?}");
            }
        }
        // Not wasteful: the rectangles fill more than half of the atlas.
        let area: u32 = sizes.iter().map(|s| s[0] * s[1]).sum();
        assert!(area * 2 > atlas[0] * atlas[1], "{atlas:?} for {area}");
    }
}
