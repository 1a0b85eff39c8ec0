//! Turning recorded samples into curves the analysis can use: a uniform time
//! base (gaps from lost messages kept as gaps, timestamps off the grid
//! resampled), the CFC filter of the channel, and thinning for plots.

use sled_analysis::cfc::{Cfc, FilterOptions, filter_cfc};

/// A channel on a uniform time base: sample `k` is at `t0_s + k·dt_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Uniform {
    pub t0_s: f64,
    pub dt_s: f64,
    /// NaN where no sample was recorded (a gap).
    pub values: Vec<f64>,
    /// Grid points without a sample.
    pub gaps: usize,
    /// The timestamps were off the grid and the values were interpolated onto it.
    pub resampled: bool,
}

impl Uniform {
    /// The time of sample `k`, s.
    pub fn time_s(&self, k: usize) -> f64 {
        self.t0_s + k as f64 * self.dt_s
    }

    /// Every time of the grid, s.
    pub fn times_s(&self) -> Vec<f64> {
        (0..self.values.len()).map(|k| self.time_s(k)).collect()
    }

    /// Samples per second.
    pub fn rate_hz(&self) -> f64 {
        1.0 / self.dt_s
    }
}

/// Timestamps further than this (as a fraction of the step) from the grid
/// are resampled onto it.
const OFF_GRID: f64 = 0.05;
/// Two samples further apart than this many steps leave a gap between them.
const GAP_STEPS: f64 = 1.5;

/// Puts recorded samples on a uniform grid whose step is the median step.
/// Non-finite values count as missing. `None` with fewer than 3 samples.
pub fn uniform(time_s: &[f64], values: &[f64]) -> Option<Uniform> {
    let pairs: Vec<(f64, f64)> = time_s
        .iter()
        .zip(values)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(t, v)| (*t, *v))
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let mut steps: Vec<f64> = pairs
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let t0 = pairs[0].0;
    let t_last = pairs[pairs.len() - 1].0;
    let n = ((t_last - t0) / dt).round() as usize + 1;
    let on_grid = pairs.iter().all(|(t, _)| {
        let k = ((t - t0) / dt).round();
        (t - (t0 + k * dt)).abs() <= OFF_GRID * dt
    });
    let mut out = vec![f64::NAN; n];
    if on_grid {
        for (t, v) in &pairs {
            let k = ((t - t0) / dt).round() as usize;
            if k < n && out[k].is_nan() {
                out[k] = *v;
            }
        }
    } else {
        let mut j = 0usize;
        for (k, slot) in out.iter_mut().enumerate() {
            let tk = t0 + k as f64 * dt;
            while j + 1 < pairs.len() && pairs[j + 1].0 < tk {
                j += 1;
            }
            let (ta, va) = pairs[j];
            if (tk - ta).abs() <= 1e-9 * dt {
                *slot = va;
            } else if let Some(&(tb, vb)) = pairs.get(j + 1)
                && tb - ta <= GAP_STEPS * dt
                && tk >= ta
            {
                *slot = va + (vb - va) * (tk - ta) / (tb - ta);
            }
        }
    }
    let gaps = out.iter().filter(|v| v.is_nan()).count();
    Some(Uniform {
        t0_s: t0,
        dt_s: dt,
        values: out,
        gaps,
        resampled: !on_grid,
    })
}

/// The values with every gap (NaN run) filled by linear interpolation
/// between its neighbours (the nearest value at the ends).
pub fn fill_gaps(values: &[f64]) -> Vec<f64> {
    let mut out = values.to_vec();
    let known: Vec<usize> = (0..out.len()).filter(|&i| out[i].is_finite()).collect();
    let (Some(&first), Some(&last)) = (known.first(), known.last()) else {
        return out;
    };
    for v in &mut out[..first] {
        *v = values[first];
    }
    for v in &mut out[last + 1..] {
        *v = values[last];
    }
    for w in known.windows(2) {
        let (a, b) = (w[0], w[1]);
        for (i, slot) in out.iter_mut().enumerate().take(b).skip(a + 1) {
            *slot = values[a] + (values[b] - values[a]) * (i - a) as f64 / (b - a) as f64;
        }
    }
    out
}

/// A channel ready for analysis: uniform, gaps filled, filtered with its class.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    pub time_s: Vec<f64>,
    pub values: Vec<f64>,
    pub rate_hz: f64,
    /// The class it was filtered with (`None`: not filtered).
    pub cfc: Option<f64>,
    /// What was done to it, and any filter warning, one sentence each.
    pub notes: Vec<String>,
    /// Spans filled by interpolation across missing samples, s: from the last
    /// sample before each gap to the first after it (figures shade them).
    pub filled_spans_s: Vec<(f64, f64)>,
}

/// The spans of `u` that [`fill_gaps`] fills: from the grid time before each
/// run of missing samples to the one after it (clamped to the grid), s.
pub fn filled_spans(u: &Uniform) -> Vec<(f64, f64)> {
    let n = u.values.len();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < n {
        if u.values[k].is_nan() {
            let start = k;
            while k < n && u.values[k].is_nan() {
                k += 1;
            }
            let from = start.saturating_sub(1);
            let to = k.min(n - 1);
            spans.push((u.time_s(from), u.time_s(to)));
        } else {
            k += 1;
        }
    }
    spans
}

/// Prepares recorded samples: onto a uniform grid, gaps filled, CFC filtered
/// (left unfiltered, with a note, when the class cannot be realised at the
/// channel's rate). `None` with fewer than 3 finite samples.
pub fn prepare(
    what: &str,
    time_s: &[f64],
    values: &[f64],
    cfc: Option<f64>,
    options: &FilterOptions,
) -> Option<Prepared> {
    let u = uniform(time_s, values)?;
    let mut notes = Vec::new();
    if u.resampled {
        notes.push(format!(
            "{what}: timestamps off the {:.6} s grid, linearly resampled onto it",
            u.dt_s
        ));
    }
    if u.gaps > 0 {
        notes.push(format!(
            "{what}: {} missing samples filled by linear interpolation before filtering",
            u.gaps
        ));
    }
    let filled = fill_gaps(&u.values);
    let filled_spans_s = filled_spans(&u);
    let rate = u.rate_hz();
    let (values, used) = match cfc.map(Cfc::new) {
        Some(Ok(class)) => match filter_cfc(&filled, rate, class, options) {
            Ok(f) => {
                notes.extend(f.warnings.iter().map(|w| format!("{what}: {w}")));
                (f.values, Some(class.class()))
            }
            Err(e) => {
                notes.push(format!("{what}: not filtered ({e})"));
                (filled, None)
            }
        },
        Some(Err(e)) => {
            notes.push(format!("{what}: not filtered ({e})"));
            (filled, None)
        }
        None => (filled, None),
    };
    Some(Prepared {
        time_s: u.times_s(),
        values,
        rate_hz: rate,
        cfc: used,
        notes,
        filled_spans_s,
    })
}

/// Thins a curve for plotting: within `[from_s, to_s]`, at most about
/// `max_points` points, keeping each bucket's minimum and maximum in time
/// order so peaks survive.
pub fn thin(
    time_s: &[f64],
    values: &[f64],
    from_s: f64,
    to_s: f64,
    max_points: usize,
) -> Vec<(f64, f64)> {
    let lo = time_s.partition_point(|&t| t < from_s);
    let hi = time_s.partition_point(|&t| t <= to_s);
    if lo >= hi {
        return Vec::new();
    }
    let (t, v) = (&time_s[lo..hi], &values[lo..hi]);
    let buckets = (max_points / 2).max(1);
    if t.len() <= max_points {
        return t
            .iter()
            .zip(v)
            .filter(|(_, y)| y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
    }
    let per = t.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for start in (0..t.len()).step_by(per) {
        let end = (start + per).min(t.len());
        let mut imin = None::<usize>;
        let mut imax = None::<usize>;
        for i in start..end {
            if !v[i].is_finite() {
                continue;
            }
            if imin.is_none_or(|j| v[i] < v[j]) {
                imin = Some(i);
            }
            if imax.is_none_or(|j| v[i] > v[j]) {
                imax = Some(i);
            }
        }
        match (imin, imax) {
            (Some(a), Some(b)) if a == b => out.push((t[a], v[a])),
            (Some(a), Some(b)) => {
                let (first, second) = if a < b { (a, b) } else { (b, a) };
                out.push((t[first], v[first]));
                out.push((t[second], v[second]));
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_keeps_gaps_and_resamples_jitter() {
        let t: Vec<f64> = (0..10)
            .filter(|k| *k != 4)
            .map(|k| k as f64 * 0.001)
            .collect();
        let v: Vec<f64> = t.iter().map(|t| t * 1000.0).collect();
        let u = uniform(&t, &v).unwrap();
        assert_eq!(u.values.len(), 10);
        assert_eq!(u.gaps, 1);
        assert!(u.values[4].is_nan() && !u.resampled);
        assert_eq!(fill_gaps(&u.values)[4], 4.0);
        // The filled span runs from the sample before the gap to the one after.
        assert_eq!(filled_spans(&u), vec![(u.time_s(3), u.time_s(5))]);
        // Jittered stamps are interpolated onto the grid.
        let t: Vec<f64> = (0..10)
            .map(|k| k as f64 * 0.001 + if k % 2 == 1 { 0.0003 } else { 0.0 })
            .collect();
        let v: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let u = uniform(&t, &v).unwrap();
        assert!(u.resampled);
        for (k, x) in u.values.iter().enumerate() {
            if x.is_finite() {
                assert!((x - 2.0 * u.time_s(k)).abs() < 1e-12, "{k}: {x}");
            }
        }
        assert!(uniform(&[0.0, 1.0], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn thinning_keeps_the_extremes() {
        let t: Vec<f64> = (0..10_000).map(|k| k as f64 * 1e-4).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&x| {
                if (x - 0.5).abs() < 1e-9 {
                    100.0
                } else {
                    (x * 50.0).sin()
                }
            })
            .collect();
        let p = thin(&t, &v, 0.0, 1.0, 500);
        assert!(p.len() <= 502, "{}", p.len());
        assert!(p.iter().any(|(_, y)| *y == 100.0));
        assert!(p.windows(2).all(|w| w[1].0 > w[0].0));
        assert_eq!(thin(&t, &v, 0.2, 0.2001, 500).len(), 2);
    }

    #[test]
    fn prepare_filters_and_says_when_it_cannot() {
        let t: Vec<f64> = (0..2000).map(|k| k as f64 * 1e-3).collect();
        let v: Vec<f64> = t.iter().map(|x| (x * 3.0).sin()).collect();
        let p = prepare("x", &t, &v, Some(60.0), &FilterOptions::default()).unwrap();
        assert_eq!(p.cfc, Some(60.0));
        assert!(p.notes.is_empty(), "{:?}", p.notes);
        // CFC 1000 cannot be realised at 1 kHz.
        let p = prepare("x", &t, &v, Some(1000.0), &FilterOptions::default()).unwrap();
        assert_eq!(p.cfc, None);
        assert!(p.notes[0].contains("not filtered"), "{:?}", p.notes);
        assert_eq!(p.values, v);
    }
}
