//! What RMS_ang is made of: the final posture (at the window's last toe-off) minus the target,
//! angle by angle, as a bar chart (`final_posture_error.png`) and a table for `summary.json`.
//!
//! The thesis's RMS_ang (equation 6.1) is one number over 33 angles; a biomechanist wants to
//! see which segment and which plane make it, for example a left knee too straight at toe-off
//! (the left thigh extended and the left shank upright beyond the trial's).

use super::plot::{PALETTE, SIMULATION};
use plotters::prelude::*;
use runtime::walking::segment_angles::{AXES, SEGMENTS};
use runtime::walking::SegmentAngles;
use std::path::Path;

/// Plane of each of [`AXES`] (z, x, y of the Z-X-Y sequence).
pub const AXIS_NAMES: [&str; 3] = [
    "flexion-extension (z)",
    "bending / obliquity (x)",
    "axial rotation (y)",
];

/// One angle's error.
#[derive(Clone, Debug, PartialEq)]
pub struct AngleError {
    /// `<segment>_<axis>`, as in the target files' columns.
    pub name: String,
    pub segment: usize,
    pub axis: usize,
    /// Simulation minus target (deg).
    pub error_deg: f64,
}

/// The 33 errors in [`SEGMENTS`] × [`AXES`] order.
pub fn angle_errors(errors: &SegmentAngles) -> Vec<AngleError> {
    let mut out = Vec::with_capacity(33);
    for (s, seg) in SEGMENTS.iter().enumerate() {
        for (a, axis) in AXES.iter().enumerate() {
            out.push(AngleError {
                name: format!("{seg}_{axis}"),
                segment: s,
                axis: a,
                error_deg: errors[s][a],
            });
        }
    }
    out
}

/// The RMS (deg) of the errors: RMS_ang.
pub fn rms(errors: &[AngleError]) -> f64 {
    if errors.is_empty() {
        return f64::NAN;
    }
    let sum: f64 = errors.iter().map(|e| e.error_deg * e.error_deg).sum();
    (sum / errors.len() as f64).sqrt()
}

/// The errors as a JSON object `{ "<segment>_<axis>": deg }`, in order.
pub fn to_json(errors: &[AngleError]) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for e in errors {
        m.insert(e.name.clone(), serde_json::json!(e.error_deg));
    }
    serde_json::Value::Object(m)
}

/// `final_posture_error.png` in `dir`: one bar per angle, grouped by segment, coloured by
/// plane; `note` says which posture (the window's end) and the RMS.
pub fn draw(errors: &[AngleError], note: &str, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join("final_posture_error.png");
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw `{}`: {e}", path.display());
    let root = BitMapBackend::new(&path, (1100, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (head, body) = root.split_vertically(60);
    head.draw(&Text::new(
        format!(
            "RMS_ang by angle: final posture minus target (RMS {:.2}°)",
            rms(errors)
        ),
        (10, 6),
        ("sans-serif", 19),
    ))
    .map_err(|e| fail(&e))?;
    head.draw(&Text::new(note.to_string(), (10, 34), ("sans-serif", 13)))
        .map_err(|e| fail(&e))?;
    let finite = errors.iter().map(|e| e.error_deg).filter(|v| v.is_finite());
    let top = finite.clone().fold(5.0f64, |m, v| m.max(v)) * 1.1;
    let bottom = finite.fold(-5.0f64, |m, v| m.min(v)) * 1.1;
    let n = errors.len() as f64;
    let mut chart = ChartBuilder::on(&body)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5..n - 0.5, bottom..top)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(errors.len() + 1)
        .x_label_formatter(&|x| {
            // The segment's name under its middle bar.
            let k = x.round() as i64;
            if (x - k as f64).abs() < 1e-6 && k >= 0 && (k as usize) < errors.len() && k % 3 == 1 {
                SEGMENTS[k as usize / 3].to_string()
            } else {
                String::new()
            }
        })
        .y_desc("simulation − target (deg)")
        .label_style(("sans-serif", 11))
        .axis_desc_style(("sans-serif", 12))
        .draw()
        .map_err(|e| fail(&e))?;
    let colours = [SIMULATION, PALETTE[1], PALETTE[2]];
    for (a, name) in AXIS_NAMES.iter().enumerate() {
        let colour = colours[a];
        chart
            .draw_series(
                errors
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| e.axis == a && e.error_deg.is_finite())
                    .map(|(k, e)| {
                        let x = k as f64;
                        Rectangle::new(
                            [(x - 0.38, 0.0), (x + 0.38, e.error_deg)],
                            colour.mix(0.85).filled(),
                        )
                    }),
            )
            .map_err(|e| fail(&e))?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], colour.filled()));
    }
    // Segment separators and the zero line.
    for s in 1..SEGMENTS.len() {
        let x = 3.0 * s as f64 - 0.5;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, bottom), (x, top)],
                BLACK.mix(0.15),
            )))
            .map_err(|e| fail(&e))?;
    }
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(-0.5, 0.0), (n - 0.5, 0.0)],
            BLACK.mix(0.6),
        )))
        .map_err(|e| fail(&e))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_in_segment_axis_order_and_their_rms_is_rms_ang() {
        let mut e = [[0.0; 3]; 11];
        e[6][0] = 30.0; // shank_l_z
        e[3][1] = -24.0; // thigh_r_x
        let list = angle_errors(&e);
        assert_eq!(list.len(), 33);
        assert_eq!(list[6 * 3].name, "shank_l_z");
        assert_eq!(list[6 * 3].error_deg, 30.0);
        assert_eq!(list[3 * 3 + 1].name, "thigh_r_x");
        assert_eq!(list[3 * 3 + 1].error_deg, -24.0);
        assert!((rms(&list) - ((900.0 + 576.0) / 33.0f64).sqrt()).abs() < 1e-12);
        let json = to_json(&list);
        assert_eq!(json["shank_l_z"], 30.0);
        assert_eq!(json.as_object().unwrap().len(), 33);
    }
}
