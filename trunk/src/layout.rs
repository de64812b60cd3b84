//! The marker names the trunk tools expect.
//!
//! * Trunk grid (chapters 3 and 4): 7 rows × 5 columns on the back and on the front, named
//!   `B.R{row}C{col}` and `F.R{row}C{col}`. Row 1 is at C7, then T3, T6, T9, T12, L3, and row 7
//!   at S1 (see [`ROW_LEVELS`]). Column 1 is on the subject's **left**, column 5 on the right,
//!   column 3 on the midline.
//! * Back grid for the deformation measures (chapter 2): any rectangular block of `B.R{r}C{c}`
//!   names, rows and columns numbered from 1 without gaps (the thesis used 8 × 5).
//! * Pelvis: `R.ASIS`, `L.ASIS`, and either `R.PSIS` + `L.PSIS` or `V.Sacral` (OpenSim's
//!   Gait2392 name for the sacral marker); or the Plug-in-Gait `RASI`, `LASI`, `RPSI`, `LPSI`.
//! * Feet, for gait events: `R.Heel`, `R.Midfoot.Sup`, `R.Toe.Tip` and the `L.` equivalents
//!   (the Gait2392 names). Heel strike uses the midfoot marker alone.

use crate::markers::{MarkerData, MarkerError};

/// Vertebral level of each grid row, top to bottom.
pub const ROW_LEVELS: [&str; 7] = ["C7", "T3", "T6", "T9", "T12", "L3", "S1"];

/// Number of rows of the fitting grid.
pub const N_ROW: usize = 7;
/// Number of columns of the fitting grid.
pub const N_COL: usize = 5;

/// Which side of the trunk a grid marker is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// `B.` markers.
    Back,
    /// `F.` markers.
    Front,
}

/// Name of a grid marker; `row` and `col` count from 1.
pub fn grid_name(side: Side, row: usize, col: usize) -> String {
    let prefix = match side {
        Side::Back => "B",
        Side::Front => "F",
    };
    format!("{prefix}.R{row}C{col}")
}

/// The 70 names of the fitting grid in the order the fitting code uses: back rows 1..7
/// (columns 1..5 within a row), then front rows 1..7.
pub fn fitting_grid_names() -> Vec<String> {
    let mut names = Vec::with_capacity(2 * N_ROW * N_COL);
    for side in [Side::Back, Side::Front] {
        for row in 1..=N_ROW {
            for col in 1..=N_COL {
                names.push(grid_name(side, row, col));
            }
        }
    }
    names
}

/// Index in [`fitting_grid_names`] order; `row` and `col` count from 0.
pub fn grid_index(side: Side, row: usize, col: usize) -> usize {
    let side_offset = match side {
        Side::Back => 0,
        Side::Front => N_ROW * N_COL,
    };
    side_offset + row * N_COL + col
}

/// Pelvis marker names: the two ASIS and the two PSIS.
pub const PELVIS_PSIS: [&str; 4] = ["R.ASIS", "L.ASIS", "R.PSIS", "L.PSIS"];
/// Pelvis marker names with a single sacral marker in place of the PSIS pair.
pub const PELVIS_SACRAL: [&str; 3] = ["R.ASIS", "L.ASIS", "V.Sacral"];
/// Plug-in-Gait pelvis names (C3D files), accepted in place of [`PELVIS_PSIS`].
pub const PELVIS_PLUG_IN_GAIT: [&str; 4] = ["RASI", "LASI", "RPSI", "LPSI"];

/// Midfoot marker used for heel strike, per side.
pub const MIDFOOT: [&str; 2] = ["R.Midfoot.Sup", "L.Midfoot.Sup"];

/// Indices of the pelvis markers: `(right ASIS, left ASIS, posterior markers)`, where the
/// posterior markers are the two PSIS or the single sacral marker. Errors name what is missing.
pub fn pelvis_indices(data: &MarkerData) -> Result<(usize, usize, Vec<usize>), MarkerError> {
    let psis: Vec<String> = PELVIS_PSIS.iter().map(|s| s.to_string()).collect();
    if let Ok(ix) = data.require(&psis) {
        return Ok((ix[0], ix[1], vec![ix[2], ix[3]]));
    }
    let pig: Vec<String> = PELVIS_PLUG_IN_GAIT.iter().map(|s| s.to_string()).collect();
    if let Ok(ix) = data.require(&pig) {
        return Ok((ix[0], ix[1], vec![ix[2], ix[3]]));
    }
    let sacral: Vec<String> = PELVIS_SACRAL.iter().map(|s| s.to_string()).collect();
    match data.require(&sacral) {
        Ok(ix) => Ok((ix[0], ix[1], vec![ix[2]])),
        Err(_) => {
            // Report against the four-marker set, adding the alternative in the message.
            let mut missing: Vec<String> = psis
                .iter()
                .filter(|n| data.index_of(n).is_none())
                .cloned()
                .collect();
            if data.index_of("V.Sacral").is_none() {
                missing.push(
                    "(or V.Sacral in place of the PSIS pair, or RASI, LASI, RPSI, LPSI)".into(),
                );
            }
            Err(MarkerError::MissingMarkers {
                path: data.source.clone(),
                missing,
                available: data.names.clone(),
            })
        }
    }
}

/// A rectangular back grid found in a file: the marker index of each `(row, col)`.
#[derive(Debug, Clone)]
pub struct BackGrid {
    /// Number of rows.
    pub n_row: usize,
    /// Number of columns.
    pub n_col: usize,
    /// `indices[row * n_col + col]` is the marker's index in the data (rows/cols from 0).
    pub indices: Vec<usize>,
}

/// Finds the largest `B.R{r}C{c}` grid in the data: rows `1..=n_row`, columns `1..=n_col`,
/// every cell present. Needs at least 2 × 2.
pub fn find_back_grid(data: &MarkerData) -> Result<BackGrid, MarkerError> {
    let mut n_row = 0;
    let mut n_col = 0;
    for name in &data.names {
        if let Some((r, c)) = parse_grid_name(name, "B.") {
            n_row = n_row.max(r);
            n_col = n_col.max(c);
        }
    }
    if n_row < 2 || n_col < 2 {
        return Err(MarkerError::MissingMarkers {
            path: data.source.clone(),
            missing: vec![
                "a back grid B.R{row}C{col} of at least 2 rows × 2 columns (B.R1C1, B.R1C2, B.R2C1, B.R2C2, …)"
                    .into(),
            ],
            available: data.names.clone(),
        });
    }
    let mut wanted = Vec::new();
    for r in 1..=n_row {
        for c in 1..=n_col {
            wanted.push(grid_name(Side::Back, r, c));
        }
    }
    let indices = data.require(&wanted)?;
    Ok(BackGrid {
        n_row,
        n_col,
        indices,
    })
}

fn parse_grid_name(name: &str, prefix: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix(prefix)?.strip_prefix('R')?;
    let (r, c) = rest.split_once('C')?;
    Some((r.parse().ok()?, c.parse().ok()?))
}
