//! PNG figures: colour maps of grid measures (figures 2.4 to 2.8), curves over the gait cycle,
//! and bar charts with error bars (figure 4.3).

use plotters::prelude::*;
use std::path::Path;

/// Errors of figure drawing, with the file that was being written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The PNG file.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Blue (0) to red (1) through cyan, green and yellow (MATLAB's "jet").
pub fn jet(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = |x: f64| (1.5 - (4.0 * t - x).abs()).clamp(0.0, 1.0);
    RGBColor(
        (f(3.0) * 255.0) as u8,
        (f(2.0) * 255.0) as u8,
        (f(1.0) * 255.0) as u8,
    )
}

/// A colour map of `values[row * n_col + col]` (row 1 at the top), with each cell's value
/// printed and a colour bar. `unit` labels the colour bar; columns are labelled
/// `{column_prefix}1`, `{column_prefix}2`, ….
pub fn heatmap(
    path: &Path,
    title: &str,
    values: &[f64],
    (n_row, n_col): (usize, usize),
    column_prefix: &str,
    unit: &str,
) -> Result<(), PlotError> {
    let finite: Vec<f64> = values.iter().cloned().filter(|v| v.is_finite()).collect();
    let lo = finite.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let cell = 70u32;
    let width = 140 + cell * n_col as u32 + 130;
    let height = 90 + cell * n_row as u32 + 60;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let (map_area, bar_area) = root.split_horizontally(width - 130);
    let mut chart = ChartBuilder::on(&map_area)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..n_col as f64 - 0.5, -0.5..n_row as f64 - 0.5)
        .map_err(|e| plot_error(path, e))?;
    // Cells are centred on whole numbers, so the ticks fall on cell centres.
    let column_prefix = column_prefix.to_string();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(n_col)
        .y_labels(n_row)
        .x_label_formatter(&|x| format!("{column_prefix}{}", x.round() as i64 + 1))
        .y_label_formatter(&|y| format!("R{}", n_row as i64 - y.round() as i64))
        .x_desc("column")
        .y_desc("row")
        .draw()
        .map_err(|e| plot_error(path, e))?;
    for r in 0..n_row {
        for c in 0..n_col {
            let v = values[r * n_col + c];
            let y0 = (n_row - 1 - r) as f64;
            let colour = if v.is_finite() {
                jet((v - lo) / (hi - lo))
            } else {
                RGBColor(200, 200, 200)
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(c as f64 - 0.5, y0 - 0.5), (c as f64 + 0.5, y0 + 0.5)],
                    colour.filled(),
                )))
                .map_err(|e| plot_error(path, e))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format_value(v),
                    (c as f64 - 0.28, y0 + 0.1),
                    ("sans-serif", 13)
                        .into_font()
                        .color(&text_colour(v, lo, hi)),
                )))
                .map_err(|e| plot_error(path, e))?;
        }
    }
    // Colour bar.
    let mut bar = ChartBuilder::on(&bar_area)
        .margin_top(45)
        .margin_bottom(45)
        .margin_right(50)
        .y_label_area_size(0)
        .right_y_label_area_size(55)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(|e| plot_error(path, e))?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .y_desc(unit)
        .draw()
        .map_err(|e| plot_error(path, e))?;
    let steps = 100;
    bar.draw_series((0..steps).map(|i| {
        let a = lo + (hi - lo) * i as f64 / steps as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            jet(i as f64 / (steps - 1) as f64).filled(),
        )
    }))
    .map_err(|e| plot_error(path, e))?;
    root.present().map_err(|e| plot_error(path, e))?;
    Ok(())
}

/// White on the dark ends of the colour scale, black in the middle.
fn text_colour(v: f64, lo: f64, hi: f64) -> RGBColor {
    let t = (v - lo) / (hi - lo);
    if !(0.2..=0.85).contains(&t) {
        WHITE
    } else {
        BLACK
    }
}

fn format_value(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// Series colours.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Curves `(name, points)` on shared axes.
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.1.iter().cloned())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (x0, x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (y0, y1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { (0.0, 1.0) };
    let pad = if y1 > y0 { 0.05 * (y1 - y0) } else { 1.0 };
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|e| plot_error(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| plot_error(path, e))?;
    for (i, (name, points)) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().cloned(),
                colour.stroke_width(2),
            ))
            .map_err(|e| plot_error(path, e))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_error(path, e))?;
    root.present().map_err(|e| plot_error(path, e))?;
    Ok(())
}

/// Bars with ± error bars (e.g. mean ± SD of AICc per model).
pub fn bars(
    path: &Path,
    title: &str,
    y_label: &str,
    labels: &[String],
    means: &[f64],
    errors: &[f64],
) -> Result<(), PlotError> {
    let hi = means
        .iter()
        .zip(errors)
        .map(|(m, e)| m + e.max(0.0))
        .fold(f64::NEG_INFINITY, f64::max);
    let lo = means
        .iter()
        .zip(errors)
        .map(|(m, e)| m - e.max(0.0))
        .fold(f64::INFINITY, f64::min);
    let span = (hi - lo).abs().max(1e-9);
    let (y0, y1) = (lo - 0.15 * span, hi + 0.15 * span);
    let root = BitMapBackend::new(path, (700, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(path, e))?;
    let n = labels.len();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, y0..y1)
        .map_err(|e| plot_error(path, e))?;
    let names = labels.to_vec();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&move |x| {
            let i = x.floor() as usize;
            names.get(i).cloned().unwrap_or_default()
        })
        .y_desc(y_label)
        .draw()
        .map_err(|e| plot_error(path, e))?;
    for i in 0..n {
        let colour = PALETTE[i % PALETTE.len()];
        let x = i as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x + 0.2, y0), (x + 0.8, means[i])],
                colour.filled(),
            )))
            .map_err(|e| plot_error(path, e))?;
        if errors[i] > 0.0 {
            let (a, b) = (means[i] - errors[i], means[i] + errors[i]);
            let segments = [
                vec![(x + 0.5, a), (x + 0.5, b)],
                vec![(x + 0.4, a), (x + 0.6, a)],
                vec![(x + 0.4, b), (x + 0.6, b)],
            ];
            chart
                .draw_series(
                    segments
                        .into_iter()
                        .map(|s| PathElement::new(s, BLACK.stroke_width(2))),
                )
                .map_err(|e| plot_error(path, e))?;
        }
    }
    root.present().map_err(|e| plot_error(path, e))?;
    Ok(())
}
