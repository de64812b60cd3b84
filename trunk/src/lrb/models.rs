//! The linked-rigid-body trunk models of chapters 3 and 4.
//!
//! Segment bounds are grid rows (vertebral levels, see [`crate::layout::ROW_LEVELS`]):
//!
//! | model | segments (top to bottom)                            | DOF |
//! |-------|-----------------------------------------------------|-----|
//! | M1    | C7–S1                                               | 6   |
//! | M2    | C7–T9, T9–S1                                        | 9   |
//! | M3    | C7–T6, T6–T12, T12–S1                               | 12  |
//! | M6    | C7–T3, T3–T6, T6–T9, T9–T12, T12–L3, L3–S1          | 21  |
//!
//! A row at a bound belongs to both segments that meet there (so every segment of a model
//! holds the same number of markers, as chapter 4 asks); see [`crate::lrb::fit`] for how such
//! a marker is modelled.

use std::fmt;
use std::str::FromStr;

/// One of the four trunk models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ModelKind {
    /// One segment, C7–S1.
    M1,
    /// Two segments, C7–T9 and T9–S1.
    M2,
    /// Three segments, C7–T6, T6–T12, T12–S1.
    M3,
    /// Six segments, one per pair of adjacent grid rows.
    M6,
}

impl ModelKind {
    /// All four models, in order of size.
    pub const ALL: [ModelKind; 4] = [ModelKind::M1, ModelKind::M2, ModelKind::M3, ModelKind::M6];

    /// The bound rows (0-based, 0 = C7, 6 = S1), from top to bottom.
    pub fn bound_rows(self) -> &'static [usize] {
        match self {
            ModelKind::M1 => &[0, 6],
            ModelKind::M2 => &[0, 3, 6],
            ModelKind::M3 => &[0, 2, 4, 6],
            ModelKind::M6 => &[0, 1, 2, 3, 4, 5, 6],
        }
    }

    /// Number of rigid segments.
    pub fn n_segment(self) -> usize {
        self.bound_rows().len() - 1
    }

    /// Degrees of freedom: 6 for the lowest segment plus 3 per ball joint.
    pub fn dof(self) -> usize {
        6 + 3 * (self.n_segment() - 1)
    }

    /// Segments from the **bottom** (the root, next to the pelvis) up, each as
    /// `(top_row, bottom_row)`, 0-based.
    pub fn segments_bottom_up(self) -> Vec<(usize, usize)> {
        let b = self.bound_rows();
        (0..b.len() - 1).rev().map(|i| (b[i], b[i + 1])).collect()
    }

    /// The model's name ("M1", …).
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::M1 => "M1",
            ModelKind::M2 => "M2",
            ModelKind::M3 => "M3",
            ModelKind::M6 => "M6",
        }
    }

    /// Parses a comma-separated list such as `M1,M2,M3,M6`.
    pub fn parse_list(text: &str) -> Result<Vec<ModelKind>, String> {
        text.split(',')
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
            .map(ModelKind::from_str)
            .collect()
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_uppercase().as_str() {
            "M1" => Ok(ModelKind::M1),
            "M2" => Ok(ModelKind::M2),
            "M3" => Ok(ModelKind::M3),
            "M6" => Ok(ModelKind::M6),
            other => Err(format!(
                "unknown trunk model {other:?} (expected M1, M2, M3 or M6)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dofs_match_the_thesis() {
        let dofs: Vec<usize> = ModelKind::ALL.iter().map(|m| m.dof()).collect();
        assert_eq!(dofs, vec![6, 9, 12, 21]);
    }

    #[test]
    fn segments_run_bottom_up_and_share_bound_rows() {
        assert_eq!(ModelKind::M2.segments_bottom_up(), vec![(3, 6), (0, 3)]);
        assert_eq!(
            ModelKind::M3.segments_bottom_up(),
            vec![(4, 6), (2, 4), (0, 2)]
        );
    }

    #[test]
    fn parses_lists() {
        assert_eq!(
            ModelKind::parse_list("M1, m2,M6").unwrap(),
            vec![ModelKind::M1, ModelKind::M2, ModelKind::M6]
        );
        assert!(ModelKind::parse_list("M4").is_err());
    }
}
