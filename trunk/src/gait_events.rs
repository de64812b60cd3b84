//! Gait events from foot markers and time normalisation.
//!
//! Heel strike follows the foot-velocity algorithm of O'Connor et al. (2007): the midfoot
//! marker's vertical velocity (central differences of the trajectory low-passed at 8 Hz with
//! a zero-lag Butterworth filter, the thesis's cutoff) has, after each mid-swing (a peak of the
//! foot's forward speed), a trough as the foot drops onto the ground; the first trough
//! within `search_window` after mid-swing marks the contact. Toe-off is the highest peak of
//! the vertical velocity before mid-swing (the foot lifting off).
//!
//! On the Gait2392 walking trial the trough itself comes 1.2 to 1.8 frames (20 to 30 ms)
//! after the force-plate contact (Fy > 20 N): the dorsal midfoot marker keeps accelerating
//! down through the loading response. This module therefore places heel strike, by default,
//! where the downward velocity first reaches `onset_fraction` = 0.7 of the trough value on the
//! way down (linear interpolation between frames). That fraction was chosen on that trial;
//! set it to 1.0 for the trough itself ([`HeelStrike::trough_time`] is always reported).

use crate::markers::{MarkerData, MarkerError};
use nalgebra::Vector3;

/// Settings of the event detection.
#[derive(Debug, Clone, Copy)]
pub struct EventOptions {
    /// Index of the vertical axis (0 = x, 1 = y, 2 = z): 1 for OpenSim files, 2 for most C3D.
    pub up_axis: usize,
    /// Heel strike at this fraction of the trough velocity on the way down (1.0 = trough).
    pub onset_fraction: f64,
    /// Longest time from mid-swing to the contact trough (s).
    pub search_window: f64,
    /// Shortest time between two mid-swings (s).
    pub min_stride_part: f64,
    /// Cutoff (Hz) of the zero-lag Butterworth low-pass applied to the trajectory before
    /// differentiation; 0 disables it.
    pub filter_cutoff: f64,
}

impl Default for EventOptions {
    fn default() -> Self {
        EventOptions {
            up_axis: 1,
            onset_fraction: 0.7,
            search_window: 0.35,
            min_stride_part: 0.4,
            filter_cutoff: 8.0,
        }
    }
}

/// One detected heel strike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeelStrike {
    /// Event time (s), between frames.
    pub time: f64,
    /// Nearest frame.
    pub frame: usize,
    /// Time of the vertical-velocity trough (s).
    pub trough_time: f64,
}

/// Events of one foot.
#[derive(Debug, Clone, PartialEq)]
pub struct FootEvents {
    /// Heel strikes in time order.
    pub heel_strikes: Vec<HeelStrike>,
    /// Toe-off times (s) in time order.
    pub toe_offs: Vec<f64>,
    /// Mid-swing frames used to separate the events.
    pub mid_swings: Vec<usize>,
}

/// Central-difference derivative of a sampled signal (one-sided at the ends; `NaN` stays).
pub fn derivative(values: &[f64], rate: f64) -> Vec<f64> {
    let n = values.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                0.0
            } else if i == 0 {
                (values[1] - values[0]) * rate
            } else if i == n - 1 {
                (values[n - 1] - values[n - 2]) * rate
            } else {
                (values[i + 1] - values[i - 1]) * 0.5 * rate
            }
        })
        .collect()
}

fn local_maxima(values: &[f64]) -> Vec<usize> {
    (1..values.len().saturating_sub(1))
        .filter(|&i| values[i] > values[i - 1] && values[i] >= values[i + 1])
        .collect()
}

/// Detects heel strikes and toe-offs from one midfoot marker trajectory (metres, `NaN` for
/// missing samples) sampled at `rate`.
pub fn detect_from_trajectory(
    midfoot: &[Vector3<f64>],
    rate: f64,
    options: &EventOptions,
) -> FootEvents {
    let up = options.up_axis.min(2);
    let filtered: Vec<Vector3<f64>> = if options.filter_cutoff > 0.0 {
        let axis = |d: usize| {
            crate::filter::low_pass(
                &midfoot.iter().map(|p| p[d]).collect::<Vec<_>>(),
                rate,
                options.filter_cutoff,
            )
        };
        let (x, y, z) = (axis(0), axis(1), axis(2));
        (0..midfoot.len())
            .map(|i| Vector3::new(x[i], y[i], z[i]))
            .collect()
    } else {
        midfoot.to_vec()
    };
    let midfoot = &filtered[..];
    let vertical: Vec<f64> = midfoot.iter().map(|p| p[up]).collect();
    let v_up = derivative(&vertical, rate);
    // Forward speed: the horizontal velocity projected on its main direction, with the sign
    // for which the foot is highest at the peaks (swing, not stance on a treadmill belt).
    let horizontal: Vec<[f64; 2]> = {
        let axes: Vec<usize> = (0..3).filter(|&a| a != up).collect();
        let a: Vec<f64> = derivative(
            &midfoot.iter().map(|p| p[axes[0]]).collect::<Vec<_>>(),
            rate,
        );
        let b: Vec<f64> = derivative(
            &midfoot.iter().map(|p| p[axes[1]]).collect::<Vec<_>>(),
            rate,
        );
        a.into_iter().zip(b).map(|(x, y)| [x, y]).collect()
    };
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for h in horizontal
        .iter()
        .filter(|h| h[0].is_finite() && h[1].is_finite())
    {
        sxx += h[0] * h[0];
        sxy += h[0] * h[1];
        syy += h[1] * h[1];
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let direction = [angle.cos(), angle.sin()];
    let project = |sign: f64| -> Vec<f64> {
        horizontal
            .iter()
            .map(|h| {
                let s = sign * (h[0] * direction[0] + h[1] * direction[1]);
                if s.is_finite() {
                    s
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect()
    };
    let min_gap = (options.min_stride_part * rate).round().max(1.0) as usize;
    let pick_peaks = |speed: &[f64]| -> Vec<usize> {
        let top = speed.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut peaks: Vec<usize> = local_maxima(speed)
            .into_iter()
            .filter(|&i| speed[i] > 0.5 * top)
            .collect();
        // Keep the higher of two peaks closer than `min_gap`.
        let mut kept: Vec<usize> = Vec::new();
        peaks.sort();
        for i in peaks {
            match kept.last() {
                Some(&last) if i - last < min_gap => {
                    if speed[i] > speed[last] {
                        kept.pop();
                        kept.push(i);
                    }
                }
                _ => kept.push(i),
            }
        }
        kept
    };
    let mean_height = |frames: &[usize]| -> f64 {
        let vals: Vec<f64> = frames
            .iter()
            .map(|&f| vertical[f])
            .filter(|v| v.is_finite())
            .collect();
        vals.iter().sum::<f64>() / vals.len().max(1) as f64
    };
    let forward = project(1.0);
    let backward = project(-1.0);
    let peaks_f = pick_peaks(&forward);
    let peaks_b = pick_peaks(&backward);
    let mid_swings = if mean_height(&peaks_b) > mean_height(&peaks_f) {
        peaks_b
    } else {
        peaks_f
    };
    let n = vertical.len();
    let window = (options.search_window * rate).round() as usize;
    let mut heel_strikes = Vec::new();
    let mut toe_offs = Vec::new();
    let troughs: Vec<usize> = {
        let neg: Vec<f64> = v_up
            .iter()
            .map(|v| if v.is_finite() { -v } else { f64::NEG_INFINITY })
            .collect();
        let top = neg.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        local_maxima(&neg)
            .into_iter()
            .filter(|&i| neg[i] > 0.1 * top)
            .collect()
    };
    let peaks_up: Vec<usize> = {
        let top = v_up
            .iter()
            .cloned()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        local_maxima(&v_up)
            .into_iter()
            .filter(|&i| v_up[i] > 0.1 * top)
            .collect()
    };
    for (k, &ms) in mid_swings.iter().enumerate() {
        if let Some(&trough) = troughs
            .iter()
            .find(|&&i| i > ms && i <= ms + window && i < n)
        {
            let trough_time = trough as f64 / rate + 0.0;
            let trough_v = v_up[trough];
            let mut time = trough as f64 / rate;
            if options.onset_fraction < 1.0 {
                let level = options.onset_fraction * trough_v;
                // Walk back from the trough to where the velocity was still above `level`.
                let mut i = trough;
                while i > ms && v_up[i - 1] <= level {
                    i -= 1;
                }
                if i > ms {
                    let (a, b) = (v_up[i - 1], v_up[i]);
                    let frac = if (b - a).abs() > 0.0 {
                        (level - a) / (b - a)
                    } else {
                        0.0
                    };
                    time = (i as f64 - 1.0 + frac.clamp(0.0, 1.0)) / rate;
                }
            }
            heel_strikes.push(HeelStrike {
                time,
                frame: (time * rate).round() as usize,
                trough_time,
            });
        }
        // Toe-off: the highest upward-velocity peak between the previous mid-swing and this
        // one (the lift-off; smaller bumps come from the foot's roll-over).
        let previous = if k > 0 { mid_swings[k - 1] } else { 0 };
        if let Some(&peak) = peaks_up
            .iter()
            .filter(|&&i| i < ms && i > previous)
            .max_by(|&&a, &&b| v_up[a].total_cmp(&v_up[b]))
        {
            toe_offs.push(peak as f64 / rate);
        }
    }
    FootEvents {
        heel_strikes,
        toe_offs,
        mid_swings,
    }
}

/// Detects the events of one foot of a trial from its midfoot marker (e.g. `R.Midfoot.Sup`),
/// or from the mean of several markers joined by `+` (e.g. `R.Heel+R.Toe`, O'Connor's foot
/// centre, for marker sets without a midfoot marker). Times are trial times.
pub fn detect(
    data: &MarkerData,
    midfoot_marker: &str,
    options: &EventOptions,
) -> Result<FootEvents, MarkerError> {
    let names: Vec<String> = midfoot_marker
        .split('+')
        .map(|s| s.trim().to_string())
        .collect();
    let indices = data.require(&names)?;
    let trajectory: Vec<Vector3<f64>> = (0..data.n_frame())
        .map(|f| {
            indices
                .iter()
                .map(|&i| data.position(f, i))
                .sum::<Vector3<f64>>()
                / indices.len() as f64
        })
        .collect();
    let mut events = detect_from_trajectory(&trajectory, data.rate, options);
    let t0 = data.times.first().copied().unwrap_or(0.0);
    for hs in &mut events.heel_strikes {
        hs.time += t0;
        hs.trough_time += t0;
    }
    for to in &mut events.toe_offs {
        *to += t0;
    }
    Ok(events)
}

/// Gait cycles as frame ranges `[start, end)` from consecutive heel strikes of one foot.
pub fn cycles(heel_strikes: &[HeelStrike]) -> Vec<(usize, usize)> {
    heel_strikes
        .windows(2)
        .map(|w| (w[0].frame, w[1].frame))
        .filter(|(a, b)| b > a)
        .collect()
}

/// Resamples `values` (sampled at `times`) over `[start, end]` to `n_point` evenly spaced
/// points, 0 % to 100 % of the cycle, by linear interpolation.
pub fn time_normalise(
    times: &[f64],
    values: &[f64],
    start: f64,
    end: f64,
    n_point: usize,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(n_point);
    let mut j = 0;
    for k in 0..n_point {
        let t = start + (end - start) * k as f64 / (n_point.max(2) - 1) as f64;
        while j + 2 < times.len() && times[j + 1] < t {
            j += 1;
        }
        if times.len() < 2 {
            out.push(values.first().copied().unwrap_or(f64::NAN));
            continue;
        }
        let (t0, t1) = (times[j], times[j + 1]);
        let w = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(values[j] * (1.0 - w) + values[j + 1] * w);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_of_a_parabola_is_exact_inside() {
        let v: Vec<f64> = (0..10).map(|i| (i as f64).powi(2)).collect();
        let d = derivative(&v, 1.0);
        for i in 1..9 {
            assert!((d[i] - 2.0 * i as f64).abs() < 1e-12);
        }
    }

    #[test]
    fn time_normalisation_of_a_line_is_a_line() {
        let times: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        let values: Vec<f64> = times.iter().map(|t| 3.0 * t + 1.0).collect();
        let out = time_normalise(&times, &values, 0.2, 0.8, 101);
        assert_eq!(out.len(), 101);
        for (k, v) in out.iter().enumerate() {
            let t = 0.2 + 0.6 * k as f64 / 100.0;
            assert!((v - (3.0 * t + 1.0)).abs() < 1e-12);
        }
    }
}
