//! The convergence plot of an optimisation run, drawn from its `history.csv`: the best
//! objective and each batch's median against evaluations (log scale), and below them the best
//! candidate's weighted terms `C1·RMS_ang`, `C2·WBE`, `C3·RSS_headacc`, `C4·S_headangdisp`
//! (which sum to the objective when it walked).
//!
//! [`draw_comparison`] puts several runs on one figure (for example the two parametrisations
//! on the same objective): their best objective, and the best candidates' RMS_ang and gross
//! energy per metre against the thesis's figures (7°, 8.5 J/(kg·m)), against simulations.

use std::path::Path;

use plotters::prelude::*;

/// Columns of `history.csv` by name, as numbers (unparsable cells NaN).
struct History {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl History {
    fn parse(text: &str) -> Self {
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                l.split(',')
                    .map(|c| c.trim().parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        History { header, rows }
    }

    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.header.iter().position(|h| h == name)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.get(j).copied().unwrap_or(f64::NAN))
                .collect(),
        )
    }
}

/// Draws `out` (PNG) from the run's `history` file with the objective's weights `C1..C4`.
/// Written beside and renamed, so a reader never sees half a file. Nothing is drawn before the
/// first batch.
pub fn draw(history: &Path, out: &Path, weights: [f64; 4]) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(history)
        .map_err(|e| anyhow::anyhow!("cannot read `{}`: {e}", history.display()))?;
    let h = History::parse(&text);
    let (Some(evals), Some(best), Some(median)) = (
        h.column("evaluations"),
        h.column("best"),
        h.column("batch_median"),
    ) else {
        anyhow::bail!(
            "`{}`: expected the columns evaluations, best and batch_median",
            history.display()
        );
    };
    if evals.is_empty() {
        return Ok(());
    }
    let terms = [
        ("C1·RMS_ang", "rms_ang_deg"),
        ("C2·WBE (gross)", "energy_gross_j_per_kg_m"),
        ("C3·RSS_headacc", "rss_head_acc_m_s2"),
        ("C4·S_headangdisp", "head_ang_disp_deg"),
    ];
    let weighted: Vec<(String, Vec<(f64, f64)>)> = terms
        .iter()
        .zip(weights)
        .filter_map(|((label, col), w)| {
            let v = h.column(col)?;
            let pts: Vec<(f64, f64)> = evals
                .iter()
                .zip(v)
                .filter(|(_, y)| y.is_finite())
                .map(|(x, y)| (*x, w * y))
                .collect();
            Some((label.to_string(), pts))
        })
        .collect();
    let tmp = out.with_extension("tmp.png");
    draw_panels(&tmp, &evals, &best, &median, &weighted)?;
    std::fs::rename(&tmp, out)
        .map_err(|e| anyhow::anyhow!("cannot write `{}`: {e}", out.display()))?;
    Ok(())
}

fn draw_panels(
    path: &Path,
    evals: &[f64],
    best: &[f64],
    median: &[f64],
    weighted: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw `{}`: {e}", path.display());
    let root = BitMapBackend::new(path, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (top, bottom) = root.split_vertically(480);
    let x1 = evals.last().copied().unwrap_or(1.0).max(1.0);
    let finite = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|y| y.is_finite() && *y > 0.0)
            .collect::<Vec<_>>()
    };
    let all: Vec<f64> = finite(best).into_iter().chain(finite(median)).collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(0.0, f64::max);
    if lo.is_finite() && hi > 0.0 {
        let (lo, hi) = (lo * 0.8, hi * 1.25);
        let mut builder = ChartBuilder::on(&top);
        builder
            .caption("objective J against evaluations", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70);
        // The same panel on a log axis, or a linear one when J spans less than a decade (a log
        // axis would then have no labelled tick).
        macro_rules! j_panel {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc("evaluations")
                    .y_desc("J")
                    .draw()
                    .map_err(|e| fail(&e))?;
                for (label, values, colour) in [("best", best, RED), ("batch median", median, BLUE)]
                {
                    let pts: Vec<(f64, f64)> = evals
                        .iter()
                        .zip(values)
                        .filter(|(_, y)| y.is_finite() && **y > 0.0)
                        .map(|(x, y)| (*x, *y))
                        .collect();
                    chart
                        .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                        .map_err(|e| fail(&e))?
                        .label(label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                        });
                }
                legend(&mut chart).map_err(|e| fail(&e))?;
            }};
        }
        if log_axis_labelled(lo, hi) {
            j_panel!(builder
                .build_cartesian_2d(0.0..x1, (lo..hi).log_scale())
                .map_err(|e| fail(&e))?);
        } else {
            j_panel!(builder
                .build_cartesian_2d(0.0..x1, lo..hi)
                .map_err(|e| fail(&e))?);
        }
    }
    let ys: Vec<f64> = weighted
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .collect();
    if !ys.is_empty() {
        let hi = ys.iter().copied().fold(0.0, f64::max).max(1e-6) * 1.1;
        let lo = ys.iter().copied().fold(0.0, f64::min);
        let mut chart = ChartBuilder::on(&bottom)
            .caption("weighted terms of the best candidate", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x1, lo..hi)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("evaluations")
            .y_desc("weighted term")
            .draw()
            .map_err(|e| fail(&e))?;
        let palette = [RED, BLUE, GREEN, MAGENTA];
        for (i, (label, pts)) in weighted.iter().enumerate() {
            let colour = palette[i % palette.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        legend(&mut chart).map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

/// A run in a comparison: its label and the history read from its folder.
pub struct RunHistory {
    pub label: String,
    history: History,
    file: std::path::PathBuf,
}

impl RunHistory {
    /// Reads `dir/history.csv`; the label is the folder's parent and name
    /// (`kudo2seg-thesis/run`).
    pub fn read(dir: &Path) -> anyhow::Result<RunHistory> {
        let file = dir.join("history.csv");
        let text = std::fs::read_to_string(&file)
            .map_err(|e| anyhow::anyhow!("cannot read `{}`: {e}", file.display()))?;
        let history = History::parse(&text);
        for col in [
            "evaluations",
            "best",
            "rms_ang_deg",
            "energy_gross_j_per_kg_m",
        ] {
            if history.column(col).is_none() {
                anyhow::bail!(
                    "`{}`: no column `{col}`; expected the history of `nmsim optimize` (evaluations, best, rms_ang_deg, energy_gross_j_per_kg_m, ...)",
                    file.display()
                );
            }
        }
        if history.rows.is_empty() {
            anyhow::bail!("`{}`: no generations yet", file.display());
        }
        let canonical = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        let name = |p: Option<&Path>| {
            p.and_then(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let label = format!(
            "{}/{}",
            name(canonical.parent()),
            name(Some(canonical.as_path()))
        );
        Ok(RunHistory {
            label,
            history,
            file,
        })
    }

    fn series(&self, name: &str) -> Vec<(f64, f64)> {
        let x = self.history.column("evaluations").unwrap_or_default();
        let y = self.history.column(name).unwrap_or_default();
        x.into_iter()
            .zip(y)
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *y > 0.0)
            .collect()
    }

    /// The history file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Where the run stands: simulations, best J and its RMS_ang, energy and steps.
    pub fn summary(&self) -> String {
        let last = |name: &str| {
            self.history
                .column(name)
                .and_then(|c| c.last().copied())
                .unwrap_or(f64::NAN)
        };
        format!(
            "{} simulations, best J {:.3} (RMS_ang {:.2} deg, {:.2} J/(kg m) gross, {} steps)",
            last("evaluations"),
            last("best"),
            last("rms_ang_deg"),
            last("energy_gross_j_per_kg_m"),
            last("n_steps")
        )
    }
}

/// The series legend of every panel here: upper right, on a translucent white box.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// Whether a log axis over `[lo, hi]` gets labelled ticks: plotters labels the powers of ten,
/// and a range spanning a factor of ten always holds one.
fn log_axis_labelled(lo: f64, hi: f64) -> bool {
    lo > 0.0 && hi / lo >= 10.0
}

/// Draws `out` (PNG): for each run its best objective (log scale when it spans a decade), and the best candidate's
/// RMS_ang and gross energy per metre with the thesis's 7° and 8.5 J/(kg·m) dashed, against
/// simulations. Written beside and renamed.
pub fn draw_comparison(runs: &[RunHistory], out: &Path) -> anyhow::Result<()> {
    let tmp = out.with_extension("tmp.png");
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw `{}`: {e}", out.display());
    {
        let root = BitMapBackend::new(&tmp, (1000, 1100)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let panels = root.split_evenly((3, 1));
        let palette = [RED, BLUE, GREEN, MAGENTA, CYAN, BLACK];
        let x1 = runs
            .iter()
            .flat_map(|r| r.series("best"))
            .map(|p| p.0)
            .fold(1.0, f64::max);
        let specs: [(&str, &str, &str, Option<f64>, bool); 3] = [
            ("best objective J", "best", "J", None, true),
            (
                "RMS_ang of the best candidate (thesis: 7°)",
                "rms_ang_deg",
                "RMS_ang (deg)",
                Some(7.0),
                false,
            ),
            (
                "gross energy per metre of the best candidate (thesis: 8.5 J/(kg·m))",
                "energy_gross_j_per_kg_m",
                "J/(kg·m)",
                Some(8.5),
                false,
            ),
        ];
        for (panel, (caption, column, y_desc, reference, log)) in panels.iter().zip(specs) {
            let all: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| r.series(column)).collect();
            let ys: Vec<f64> = all.iter().flatten().map(|p| p.1).chain(reference).collect();
            if ys.is_empty() {
                continue;
            }
            let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ys.iter().copied().fold(0.0, f64::max);
            let mut chart = ChartBuilder::on(panel);
            chart
                .caption(caption, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(70);
            macro_rules! finish {
                ($chart:expr) => {{
                    let mut chart = $chart;
                    chart
                        .configure_mesh()
                        .light_line_style(WHITE)
                        .y_labels(8)
                        .x_desc("simulations")
                        .y_desc(y_desc)
                        .draw()
                        .map_err(|e| fail(&e))?;
                    for (i, (run, pts)) in runs.iter().zip(&all).enumerate() {
                        let colour = palette[i % palette.len()];
                        chart
                            .draw_series(LineSeries::new(
                                pts.iter().copied(),
                                colour.stroke_width(2),
                            ))
                            .map_err(|e| fail(&e))?
                            .label(run.label.clone())
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                            });
                    }
                    if let Some(r) = reference {
                        chart
                            .draw_series(DashedLineSeries::new(
                                [(0.0, r), (x1, r)],
                                6,
                                4,
                                BLACK.stroke_width(1),
                            ))
                            .map_err(|e| fail(&e))?
                            .label("thesis")
                            .legend(|(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1))
                            });
                    }
                    legend(&mut chart).map_err(|e| fail(&e))?;
                }};
            }
            if log && log_axis_labelled(lo * 0.8, hi * 1.25) {
                finish!(chart
                    .build_cartesian_2d(0.0..x1, (lo * 0.8..hi * 1.25).log_scale())
                    .map_err(|e| fail(&e))?);
            } else if log {
                // Less than a decade: a log axis would have no labelled tick.
                finish!(chart
                    .build_cartesian_2d(0.0..x1, lo * 0.95..hi * 1.05)
                    .map_err(|e| fail(&e))?);
            } else {
                finish!(chart
                    .build_cartesian_2d(0.0..x1, 0.0..hi * 1.1)
                    .map_err(|e| fail(&e))?);
            }
        }
        root.present().map_err(|e| fail(&e))?;
    }
    std::fs::rename(&tmp, out)
        .map_err(|e| anyhow::anyhow!("cannot write `{}`: {e}", out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::log_axis_labelled;

    #[test]
    fn a_log_axis_only_when_it_spans_a_decade() {
        // A walking run late on: J 18 to 60, no power of ten inside, so a linear axis.
        assert!(!log_axis_labelled(14.4, 75.0));
        // Early on, with falls at 1000 and more.
        assert!(log_axis_labelled(15.0, 3750.0));
        assert!(log_axis_labelled(10.0, 100.0));
        assert!(!log_axis_labelled(0.0, 100.0));
    }
}
