//! Zero-phase low-pass filtering of marker trajectories: a second-order Butterworth section
//! run forwards and backwards (a fourth-order zero-lag filter, as in the thesis's data
//! processing), with odd reflection at both ends to limit start-up transients.

/// Filters `values` sampled at `rate` with cutoff `cutoff` (Hz). Gaps (`NaN`) are bridged by
/// linear interpolation for the filtering and stay `NaN` in the output. Signals shorter than
/// 4 samples, or a cutoff at or above the Nyquist frequency, are returned unchanged.
pub fn low_pass(values: &[f64], rate: f64, cutoff: f64) -> Vec<f64> {
    let n = values.len();
    if n < 4 || cutoff.is_nan() || cutoff <= 0.0 || cutoff >= 0.5 * rate {
        return values.to_vec();
    }
    let filled = fill_gaps(values);
    if filled.iter().any(|v| !v.is_finite()) {
        return values.to_vec();
    }
    let k = (std::f64::consts::PI * cutoff / rate).tan();
    let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm;
    let pad = ((3.0 * rate / cutoff).round() as usize).min(n - 1);
    let mut x = Vec::with_capacity(n + 2 * pad);
    for i in (1..=pad).rev() {
        x.push(2.0 * filled[0] - filled[i]);
    }
    x.extend_from_slice(&filled);
    for i in 1..=pad {
        x.push(2.0 * filled[n - 1] - filled[n - 1 - i]);
    }
    let run = |input: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; input.len()];
        let (mut x1, mut x2) = (input[0], input[0]);
        let (mut y1, mut y2) = (input[0], input[0]);
        for (i, &x0) in input.iter().enumerate() {
            let y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            out[i] = y0;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
        }
        out
    };
    let forward = run(&x);
    let mut reversed: Vec<f64> = forward.into_iter().rev().collect();
    reversed = run(&reversed);
    reversed.reverse();
    reversed[pad..pad + n]
        .iter()
        .zip(values)
        .map(|(y, v)| if v.is_finite() { *y } else { f64::NAN })
        .collect()
}

/// Linear interpolation over `NaN` gaps; leading and trailing gaps take the nearest value.
fn fill_gaps(values: &[f64]) -> Vec<f64> {
    let known: Vec<usize> = (0..values.len())
        .filter(|&i| values[i].is_finite())
        .collect();
    if known.is_empty() {
        return values.to_vec();
    }
    let mut out = values.to_vec();
    for i in 0..values.len() {
        if out[i].is_finite() {
            continue;
        }
        let after = known.iter().position(|&k| k > i);
        out[i] = match after {
            None => values[*known.last().unwrap_or(&0)],
            Some(0) => values[known[0]],
            Some(j) => {
                let (a, b) = (known[j - 1], known[j]);
                let w = (i - a) as f64 / (b - a) as f64;
                values[a] * (1.0 - w) + values[b] * w
            }
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_slow_signals_and_removes_fast_ones() {
        let rate = 100.0;
        let slow: Vec<f64> = (0..400)
            .map(|i| (2.0 * std::f64::consts::PI * 1.0 * i as f64 / rate).sin())
            .collect();
        let fast: Vec<f64> = (0..400)
            .map(|i| (2.0 * std::f64::consts::PI * 30.0 * i as f64 / rate).sin())
            .collect();
        let mixed: Vec<f64> = slow.iter().zip(&fast).map(|(a, b)| a + b).collect();
        let out = low_pass(&mixed, rate, 8.0);
        // Away from the ends the 1 Hz wave comes through with no lag and the 30 Hz is gone.
        for i in 50..350 {
            assert!(
                (out[i] - slow[i]).abs() < 0.02,
                "{i}: {} vs {}",
                out[i],
                slow[i]
            );
        }
    }

    #[test]
    fn keeps_gaps_and_constants() {
        let mut v = vec![2.0; 50];
        v[20] = f64::NAN;
        let out = low_pass(&v, 100.0, 6.0);
        assert!(out[20].is_nan());
        for (i, y) in out.iter().enumerate() {
            if i != 20 {
                assert!((y - 2.0).abs() < 1e-12);
            }
        }
    }
}
