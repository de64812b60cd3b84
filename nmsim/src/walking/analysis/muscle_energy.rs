//! Where the energy goes: each muscle's metabolic energy (Umberger et al. 2003, thesis
//! 6.2.1.2) over the objective's window, per kilogram of body mass and metre travelled, as a
//! bar chart (`energy_by_muscle.png`) and a table for `summary.json`.
//!
//! The objective's energy term is one number; a biomechanist judging a gait that costs twice
//! the measured human figure wants to see which muscles spend it (co-contraction of the vasti
//! and hamstrings, say, or a trunk held by its erectors). The parts are computed exactly as the
//! objective computes the whole ([`runtime::walking::evaluate`]): the same muscle power at
//! every energy sample (the output rows and the integrator's accepted steps between them,
//! [`runtime::walking::Trajectory::energy_times`]), the same trapezoid over `[0, t_end]` with
//! the last interval cut at the window's end, the same distance (the centre of mass's forward displacement), so the muscles'
//! parts add up to the net energy per metre and, with the basal rate, to the gross.

use super::plot::{PALETTE, SIMULATION};
use crate::walking::WalkRecord;
use plotters::prelude::*;
use runtime::muscle::energy::{
    energy_per_metre, muscle_power, with_energy_masses, EnergyParams, MusclePower,
};
use runtime::muscle::{evaluate_at, MuscleState};
use runtime::walking::window_trapezoid;
use std::path::Path;

/// One muscle's share of the energy.
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleEnergy {
    pub name: String,
    /// Metabolic energy over the window per body mass and metre (J/(kg·m)).
    pub j_per_kg_m: f64,
    /// Mean activation over the window's rows.
    pub mean_activation: f64,
}

/// The muscles' energy per metre split by the terms of the energy model (J/(kg·m)), summed
/// over all muscles: what the energy is spent on. Heat that only holds (activation and
/// maintenance) against heat and work of moving fibres says whether a gait is expensive by
/// co-contraction or by doing work.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyComponents {
    /// Activation and maintenance heat.
    pub activation_maintenance: f64,
    /// Shortening heat (samples where the CE shortens).
    pub shortening_heat: f64,
    /// Lengthening heat (samples where the CE lengthens).
    pub lengthening_heat: f64,
    /// What the 1 W/kg floor of each muscle's heat rate adds.
    pub heat_floor: f64,
    /// Positive CE work (shortening under load).
    pub positive_work: f64,
    /// Negative CE work (lengthening under load; zero or below), counted by the 2003 model.
    pub negative_work: f64,
}

impl EnergyComponents {
    /// Number of terms, the length of [`EnergyComponents::parts`].
    const LEN: usize = 6;

    /// One muscle's power (W) split into the terms, in the order of [`Self::from_slice`]:
    /// its shortening-or-lengthening heat by the sign of `v_ce` (as [`muscle_power`] chose
    /// it), its work by its own sign.
    fn parts(p: &MusclePower, v_ce: f64) -> [f64; Self::LEN] {
        let (shortening, lengthening) = if v_ce <= 0.0 {
            (p.shortening_lengthening, 0.0)
        } else {
            (0.0, p.shortening_lengthening)
        };
        let (positive, negative) = if p.work >= 0.0 {
            (p.work, 0.0)
        } else {
            (0.0, p.work)
        };
        [
            p.activation_maintenance,
            shortening,
            lengthening,
            p.heat_floor,
            positive,
            negative,
        ]
    }

    /// Their sum: the muscles' (net) energy per metre.
    pub fn total(&self) -> f64 {
        self.activation_maintenance
            + self.shortening_heat
            + self.lengthening_heat
            + self.heat_floor
            + self.positive_work
            + self.negative_work
    }

    fn from_slice(v: &[f64]) -> Self {
        EnergyComponents {
            activation_maintenance: v[0],
            shortening_heat: v[1],
            lengthening_heat: v[2],
            heat_floor: v[3],
            positive_work: v[4],
            negative_work: v[5],
        }
    }

    fn to_json(self) -> serde_json::Value {
        serde_json::json!({
            "activation_maintenance_heat": self.activation_maintenance,
            "shortening_heat": self.shortening_heat,
            "lengthening_heat": self.lengthening_heat,
            "heat_floor": self.heat_floor,
            "positive_work": self.positive_work,
            "negative_work": self.negative_work,
            "muscles_total": self.total(),
        })
    }
}

/// The energy per metre of a walk, muscle by muscle.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyBreakdown {
    /// In the model's muscle order.
    pub muscles: Vec<MuscleEnergy>,
    /// The muscles' energy by term of the energy model the objective uses (Umberger et al.
    /// 2003, `EnergyParams::default`).
    pub components: EnergyComponents,
    /// The same motion under Umberger (2010)'s parameters (lengthening heat `0.3 α_ST`
    /// instead of `4 α_ST`, negative work not counted): how much of the cost is the 2003
    /// model's choice, not the gait's.
    pub components_umberger2010: EnergyComponents,
    /// The basal rate's part (J/(kg·m)).
    pub basal_j_per_kg_m: f64,
    /// End of the window (s) and the centre of mass's forward displacement over it (m).
    pub t_end: f64,
    pub distance_m: f64,
}

impl EnergyBreakdown {
    /// Sum of the muscles' parts: the net energy per metre (J/(kg·m)).
    pub fn net(&self) -> f64 {
        self.muscles.iter().map(|m| m.j_per_kg_m).sum()
    }

    /// The muscles' parts plus the basal rate's: the gross energy per metre.
    pub fn gross(&self) -> f64 {
        self.net() + self.basal_j_per_kg_m
    }

    /// The muscles from the most to the least expensive.
    pub fn ranked(&self) -> Vec<&MuscleEnergy> {
        let mut v: Vec<&MuscleEnergy> = self.muscles.iter().collect();
        v.sort_by(|a, b| b.j_per_kg_m.total_cmp(&a.j_per_kg_m));
        v
    }

    /// For `summary.json`: the totals and `muscles`, an array of `{ muscle, j_per_kg_m,
    /// mean_activation }` from the most to the least expensive.
    pub fn to_json(&self) -> serde_json::Value {
        let muscles: Vec<serde_json::Value> = self
            .ranked()
            .iter()
            .map(|e| {
                serde_json::json!({
                    "muscle": e.name,
                    "j_per_kg_m": e.j_per_kg_m,
                    "mean_activation": e.mean_activation,
                })
            })
            .collect();
        serde_json::json!({
            "window_end_s": self.t_end,
            "distance_m": self.distance_m,
            "gross_j_per_kg_m": self.gross(),
            "net_j_per_kg_m": self.net(),
            "basal_j_per_kg_m": self.basal_j_per_kg_m,
            "components_j_per_kg_m": self.components.to_json(),
            "umberger2010": {
                "components_j_per_kg_m": self.components_umberger2010.to_json(),
                "gross_j_per_kg_m": self.components_umberger2010.total() + self.basal_j_per_kg_m,
            },
            "muscles": muscles,
        })
    }
}

/// The breakdown of `rec` over its objective's window; `None` when the walk made no forward
/// progress (no energy per metre) or has fewer than two rows.
pub fn breakdown(rec: &WalkRecord) -> Option<EnergyBreakdown> {
    let sys = rec.sys;
    let layout = rec.layout;
    let (n, m) = (layout.n_q, layout.n_muscle);
    let t_end = rec.terms.t_end;
    let distance = rec.terms.distance;
    if rec.len() < 2 || distance.is_nan() || distance <= 0.0 {
        return None;
    }
    let energy = EnergyParams::default();
    let energy_2010 = EnergyParams::umberger2010();
    let params = with_energy_masses(sys.muscle_params());
    let cos: Vec<f64> = params.iter().map(|p| p.pennation.cos()).collect();
    let (mut length, mut speed) = (vec![0.0; m], vec![0.0; m]);
    let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
    // Muscle power (W) at row k: per muscle (`out[..m]`), then summed over the muscles by
    // term, under the 2003 parameters and then the 2010 ones (`EnergyComponents::LEN` each).
    let mut power_at = |k: usize, out: &mut [f64]| {
        let x = &rec.energy_states[k];
        sys.muscle_paths(&x[..n], &x[n..2 * n], &mut length, &mut speed, &mut lines);
        let (per_muscle, terms) = out.split_at_mut(m);
        terms.fill(0.0);
        for i in 0..m {
            let state = MuscleState {
                activation: x[2 * n + i],
                l_ce: x[2 * n + m + i],
            };
            let stim = rec.energy_stim[k][i];
            let o = evaluate_at(&params[i], cos[i], &state, stim, length[i]);
            let power = |e: &EnergyParams| {
                muscle_power(
                    &params[i],
                    e,
                    stim,
                    state.activation,
                    state.l_ce,
                    &o.contraction,
                )
            };
            let p = power(&energy);
            per_muscle[i] = p.total();
            let v_ce = o.contraction.v_ce;
            let parts = EnergyComponents::parts(&p, v_ce)
                .into_iter()
                .chain(EnergyComponents::parts(&power(&energy_2010), v_ce));
            for (t, part) in terms.iter_mut().zip(parts) {
                *t += part;
            }
        }
    };
    // The objective's samples and rule: the energy samples (rows and integrator steps) up to
    // the first at or after t_end.
    let times = &rec.trajectory.energy_times;
    let k_end = times.partition_point(|&t| t < t_end).min(times.len() - 1);
    let mut joules = vec![0.0; m + 2 * EnergyComponents::LEN];
    window_trapezoid(times, k_end, t_end, &mut power_at, &mut joules);
    let rows = rec.times.iter().filter(|&&t| t <= t_end).count();
    let mut activation_sum = vec![0.0; m];
    for x in &rec.states[..rows] {
        for (s, a) in activation_sum.iter_mut().zip(&x[2 * n..2 * n + m]) {
            *s += a;
        }
    }
    let body_mass = rec.trajectory.body_mass;
    let per_metre = |j: f64| energy_per_metre(j, body_mass, distance).unwrap_or(f64::NAN);
    let split: Vec<f64> = joules[m..].iter().map(|&j| per_metre(j)).collect();
    let (split_2003, split_2010) = split.split_at(EnergyComponents::LEN);
    let muscles = sys
        .muscle_names()
        .iter()
        .enumerate()
        .map(|(i, name)| MuscleEnergy {
            name: name.to_string(),
            j_per_kg_m: per_metre(joules[i]),
            mean_activation: activation_sum[i] / rows.max(1) as f64,
        })
        .collect();
    Some(EnergyBreakdown {
        muscles,
        components: EnergyComponents::from_slice(split_2003),
        components_umberger2010: EnergyComponents::from_slice(split_2010),
        basal_j_per_kg_m: per_metre(rec.terms.energy.basal),
        t_end,
        distance_m: distance,
    })
}

/// `energy_by_muscle.png` in `dir`: the `shown` most expensive muscles as horizontal bars
/// (J/(kg·m); right side red, left blue), each labelled with its mean activation, and in the
/// title the gross and net totals and the share of the muscles shown.
pub fn draw(b: &EnergyBreakdown, shown: usize, dir: &Path) -> anyhow::Result<()> {
    let path = dir.join("energy_by_muscle.png");
    let fail = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot draw `{}`: {e}", path.display());
    let ranked = b.ranked();
    let top = &ranked[..shown.min(ranked.len())];
    let top_sum: f64 = top.iter().map(|e| e.j_per_kg_m).sum();
    let height = 132 + 22 * top.len() as u32;
    let root = BitMapBackend::new(&path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (head, body) = root.split_vertically(84);
    head.draw(&Text::new(
        format!(
            "Metabolic energy by muscle: {:.2} J/(kg·m) gross = {:.2} muscles + {:.2} basal",
            b.gross(),
            b.net(),
            b.basal_j_per_kg_m
        ),
        (10, 6),
        ("sans-serif", 18),
    ))
    .map_err(|e| fail(&e))?;
    head.draw(&Text::new(
        format!(
            "0–{:.3} s (the objective's window), {:.3} m forward; the {} most expensive of {} muscles spend {:.0} % of the muscles' energy",
            b.t_end,
            b.distance_m,
            top.len(),
            b.muscles.len(),
            100.0 * top_sum / b.net()
        ),
        (10, 34),
        ("sans-serif", 12),
    ))
    .map_err(|e| fail(&e))?;
    let c = &b.components;
    head.draw(&Text::new(
        format!(
            "by term: activation-maintenance heat {:.2}, shortening heat {:.2}, lengthening heat {:.2}, floor {:.2}, work {:+.2} / {:+.2}; Umberger 2010 on this motion: {:.2} gross",
            c.activation_maintenance,
            c.shortening_heat,
            c.lengthening_heat,
            c.heat_floor,
            c.positive_work,
            c.negative_work,
            b.components_umberger2010.total() + b.basal_j_per_kg_m
        ),
        (10, 56),
        ("sans-serif", 12),
    ))
    .map_err(|e| fail(&e))?;
    let highest = top.first().map_or(1.0, |e| e.j_per_kg_m).max(1e-9) * 1.12;
    let n = top.len() as f64;
    let mut chart = ChartBuilder::on(&body)
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(120)
        .build_cartesian_2d(0.0..highest, -0.5..n - 0.5)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(top.len() + 1)
        .y_label_formatter(&|y| {
            // Rank 1 at the top.
            let k = y.round() as i64;
            if (y - k as f64).abs() < 1e-6 && k >= 0 && (k as usize) < top.len() {
                top[top.len() - 1 - k as usize].name.clone()
            } else {
                String::new()
            }
        })
        .x_desc("J/(kg·m) over the window (label: mean activation)")
        .label_style(("sans-serif", 11))
        .axis_desc_style(("sans-serif", 12))
        .draw()
        .map_err(|e| fail(&e))?;
    let colour = |name: &str| {
        if name.ends_with("_l") {
            PALETTE[1]
        } else {
            SIMULATION
        }
    };
    let row = |k: usize| (top.len() - 1 - k) as f64;
    chart
        .draw_series(top.iter().enumerate().map(|(k, e)| {
            Rectangle::new(
                [(0.0, row(k) - 0.36), (e.j_per_kg_m.max(0.0), row(k) + 0.36)],
                colour(&e.name).mix(0.85).filled(),
            )
        }))
        .map_err(|e| fail(&e))?;
    chart
        .draw_series(top.iter().enumerate().map(|(k, e)| {
            Text::new(
                format!("{:.2}", e.mean_activation),
                (e.j_per_kg_m.max(0.0) + 0.01 * highest, row(k) + 0.3),
                ("sans-serif", 11),
            )
        }))
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}
