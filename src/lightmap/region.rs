//! A window of a lightmap: what a part (`--region`, `--tiles`) holds.

/// A window of a `full`-sized lightmap: columns u0..u0+w, rows v0..v0+h.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    /// First column.
    pub u0: u32,
    /// First row.
    pub v0: u32,
    /// Columns.
    pub w: u32,
    /// Rows.
    pub h: u32,
}

impl Region {
    /// The whole of a `size` lightmap.
    pub fn whole(size: (u32, u32)) -> Self {
        Region {
            u0: 0,
            v0: 0,
            w: size.0,
            h: size.1,
        }
    }

    /// Parses `U0,V0,W,H`.
    pub fn parse(s: &str) -> Option<Self> {
        let v: Vec<u32> = s
            .split(',')
            .map(|p| p.trim().parse().ok())
            .collect::<Option<_>>()?;
        match v[..] {
            [u0, v0, w, h] if w > 0 && h > 0 => Some(Region { u0, v0, w, h }),
            _ => None,
        }
    }

    /// Whether it lies inside a `size` lightmap.
    pub fn fits(&self, size: (u32, u32)) -> bool {
        self.u0 as u64 + self.w as u64 <= size.0 as u64
            && self.v0 as u64 + self.h as u64 <= size.1 as u64
    }

    /// `U0,V0,W,H`.
    pub fn text(&self) -> String {
        format!("{},{},{},{}", self.u0, self.v0, self.w, self.h)
    }
}
