//! A sun path's keys (`[light] type = 4`, docs/scene-format.md): where and when for
//! `light` and `insolation`, and the period and turbidity radiation adds (SPEC §11).

use super::{Cx, Keys};
use crate::error::Result;
use crate::scene::lighting::SunPath;

impl Cx<'_> {
    /// A `type = 4` light's keys: `latitude` (required, −90 < φ < 90), `day` (required,
    /// 1–366), `from` and `to` (hours, 0 ≤ from < to ≤ 24, default 0 and 24), `step`
    /// (minutes, > 0, default 15).
    pub(super) fn sun_path(&self, line: usize, keys: &Keys) -> Result<SunPath> {
        let get = |k: &str, default: Option<f64>, ok: &dyn Fn(f64) -> bool, what: &str| match keys
            .get(k)
        {
            Some(e) => {
                let v = self.number(e, what)?;
                if ok(v) {
                    Ok(v)
                } else {
                    Err(self.err(e.line, format!("`{k} = {}`: expected {what}", e.value)))
                }
            }
            None => default.ok_or_else(|| {
                self.err(
                    line,
                    format!("a sun path (`type = 4`) has no `{k}`; expected {what}"),
                )
            }),
        };
        // Without `latitude`, a geographic heightmap's centre latitude (set in `parse`,
        // once the terrain is known): NaN until then.
        let latitude = get(
            "latitude",
            Some(f64::NAN),
            &|v| v > -90.0 && v < 90.0,
            "a latitude in degrees between −90 and 90 (both exclusive)",
        )?;
        let transmittance = get(
            "transmittance",
            Some(0.7),
            &|v| v > 0.0 && v <= 1.0,
            "an atmospheric transmittance τ above 0 and at most 1",
        )?;
        let days = self.days(keys)?;
        let day = get(
            "day",
            days.map(|d| d.0 as f64),
            &|v| (1.0..=366.0).contains(&v),
            "a day of the year from 1 to 366",
        )?;
        let day_step = get(
            "day_step",
            Some(1.0),
            &|v| (1.0..=365.0).contains(&v) && v.fract() == 0.0,
            "a whole number of days from 1 to 365",
        )? as u32;
        let linke = self.linke(keys)?;
        let hours = |v: f64| (0.0..=24.0).contains(&v);
        let from = get(
            "from",
            Some(0.0),
            &hours,
            "a local solar time in hours from 0 to 24",
        )?;
        let to = get(
            "to",
            Some(24.0),
            &hours,
            "a local solar time in hours from 0 to 24",
        )?;
        let step = get(
            "step",
            Some(15.0),
            &|v| v > 0.0,
            "a time step in minutes above 0",
        )?;
        if from >= to {
            let l = keys
                .get("to")
                .or_else(|| keys.get("from"))
                .map_or(line, |e| e.line);
            return Err(self.err(
                l,
                format!("`from = {from}`, `to = {to}`: expected from < to"),
            ));
        }
        let path = SunPath {
            latitude,
            transmittance,
            beam: false,
            day,
            from,
            to,
            step,
            days: days.unwrap_or_else(|| {
                let d = (day.round() as u32).clamp(1, 365);
                (d, d)
            }),
            day_step,
            linke,
        };
        let max = crate::scene::lighting::MAX_SUN_SAMPLES;
        if path.sample_count() > max {
            let e = keys.get("step").map_or(line, |e| e.line);
            return Err(self.err(
                e,
                format!(
                    "`step = {step}`: {from}–{to} h every {step} minutes is {} time samples; expected at most {max} (a step of at least {:.4} minutes)",
                    ((to - from) * 60.0 / step).floor(),
                    (to - from) * 60.0 / max as f64
                ),
            ));
        }
        Ok(path)
    }

    /// `days = D1-D2` (radiation, SPEC §11): whole days from 1 to 365, D2 < D1 wrapping.
    fn days(&self, keys: &Keys) -> Result<Option<(u32, u32)>> {
        let Some(e) = keys.get("days") else {
            return Ok(None);
        };
        let day = |t: &str| {
            t.trim()
                .parse::<u32>()
                .ok()
                .filter(|d| (1..=365).contains(d))
        };
        match e.value.split_once('-').map(|(a, b)| (day(a), day(b))) {
            Some((Some(a), Some(b))) => Ok(Some((a, b))),
            _ => Err(self.err(
                e.line,
                format!("`days = {}`: expected D1-D2, two whole days of the year from 1 to 365 (D2 < D1 wraps through 31 December)", e.value),
            )),
        }
    }

    /// `linke = T` or twelve comma-separated monthly values, each in (0, 10] (default 3.0).
    fn linke(&self, keys: &Keys) -> Result<[f64; 12]> {
        let Some(e) = keys.get("linke") else {
            return Ok([3.0; 12]);
        };
        let values: Option<Vec<f64>> = e
            .value
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| *v > 0.0 && *v <= 10.0)
            })
            .collect();
        match values.as_deref() {
            Some([t]) => Ok([*t; 12]),
            Some(v) if v.len() == 12 => Ok(std::array::from_fn(|m| v[m])),
            _ => Err(self.err(
                e.line,
                format!("`linke = {}`: expected a Linke turbidity above 0 and at most 10, or twelve of them (one a month) separated by commas", e.value),
            )),
        }
    }
}
