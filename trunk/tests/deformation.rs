//! Chapter 2's deformation measures on grids whose answer is known by hand.

use nalgebra::{Matrix3, Rotation3, Vector3};
use trunk::deformation::deformation;
use trunk::layout::{find_back_grid, grid_name, Side};
use trunk::markers::MarkerData;

/// An 8 × 5 back grid (x forward, y up, z right; the back faces −x) and pelvis markers, over
/// frames given by `grid_at(frame, row, col)` and `pelvis_at(frame, point)`.
fn make_data(
    n_frame: usize,
    grid_at: impl Fn(usize, Vector3<f64>) -> Vector3<f64>,
    pelvis_at: impl Fn(usize, Vector3<f64>) -> Vector3<f64>,
) -> MarkerData {
    let mut names = Vec::new();
    let mut neutral = Vec::new();
    for r in 1..=8 {
        for c in 1..=5 {
            names.push(grid_name(Side::Back, r, c));
            neutral.push(Vector3::new(
                -0.1,
                1.5 - 0.07 * r as f64,
                -0.12 + 0.06 * c as f64,
            ));
        }
    }
    let n_grid = names.len();
    for (name, p) in [
        ("R.ASIS", Vector3::new(0.12, 0.95, 0.12)),
        ("L.ASIS", Vector3::new(0.12, 0.95, -0.12)),
        ("R.PSIS", Vector3::new(-0.08, 0.98, 0.04)),
        ("L.PSIS", Vector3::new(-0.08, 0.98, -0.04)),
    ] {
        names.push(name.to_string());
        neutral.push(p);
    }
    let mut positions = Vec::new();
    for f in 0..n_frame {
        for (m, p) in neutral.iter().enumerate() {
            positions.push(if m < n_grid {
                grid_at(f, *p)
            } else {
                pelvis_at(f, *p)
            });
        }
    }
    MarkerData {
        names,
        rate: 100.0,
        times: (0..n_frame).map(|f| f as f64 / 100.0).collect(),
        positions,
        source: "test".into(),
    }
}

#[test]
fn a_rigidly_moving_trunk_has_zero_deformation() {
    // Grid and pelvis move together: rotation about a tilted axis plus translation.
    let motion = |f: usize, p: Vector3<f64>| {
        let t = f as f64 * 0.05;
        let r = Rotation3::new(Vector3::new(0.2 * t.sin(), 0.3 * t.cos(), 0.1 * t)).into_inner();
        r * p + Vector3::new(1.2 * t, 0.02 * (3.0 * t).sin(), 0.0)
    };
    let data = make_data(50, motion, motion);
    let grid = find_back_grid(&data).unwrap();
    assert_eq!((grid.n_row, grid.n_col), (8, 5));
    let d = deformation(&data, &grid, &[(0, 25), (25, 50)]).unwrap();
    assert_eq!(d.horizontal_cv.len(), 32);
    assert_eq!(d.vertical_cv.len(), 35);
    assert_eq!(d.normal_sd[0].len(), 56);
    for v in d.horizontal_cv.iter().chain(&d.vertical_cv) {
        assert!(v.abs() < 1e-9, "CV {v}");
    }
    for plane in &d.normal_sd {
        for v in plane {
            assert!(v.abs() < 1e-9, "SD {v}");
        }
    }
}

#[test]
fn a_horizontally_stretched_grid_matches_the_hand_computation() {
    // Lateral spacing scaled by 1, 1.1, 0.9, 1 in four frames: every horizontal distance has
    // mean h and SD h·sqrt(0.02/3), so CV = 100·sqrt(0.02/3) = 8.165 %; vertical distances and
    // normals do not change.
    let scales = [1.0, 1.1, 0.9, 1.0];
    let data = make_data(4, |f, p| Vector3::new(p.x, p.y, p.z * scales[f]), |_, p| p);
    let grid = find_back_grid(&data).unwrap();
    let d = deformation(&data, &grid, &[(0, 4)]).unwrap();
    let expected = 100.0 * (0.02f64 / 3.0).sqrt();
    for v in &d.horizontal_cv {
        assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
    }
    for v in &d.vertical_cv {
        assert!(v.abs() < 1e-9);
    }
    for plane in &d.normal_sd {
        for v in plane {
            assert!(v.abs() < 1e-9);
        }
    }
}

#[test]
fn a_vertically_stretched_column_and_a_tilting_grid_match_the_hand_computation() {
    // Only column 1's vertical spacing changes (scale 1, 1.2 in two frames): CV of those
    // distances = 100 · SD([1, 1.2]) / 1.1 = 100 · 0.1414 / 1.1.
    let data = make_data(
        2,
        |f, p| {
            if (p.z + 0.06).abs() < 1e-9 {
                Vector3::new(p.x, 1.5 + (p.y - 1.5) * [1.0, 1.2][f], p.z)
            } else {
                p
            }
        },
        |_, p| p,
    );
    let grid = find_back_grid(&data).unwrap();
    let d = deformation(&data, &grid, &[(0, 2)]).unwrap();
    let expected = 100.0 * (0.02f64).sqrt() / 1.1;
    for r in 0..7 {
        assert!((d.vertical_cv[r * 5] - expected).abs() < 1e-9);
        for c in 1..5 {
            assert!(d.vertical_cv[r * 5 + c].abs() < 1e-9);
        }
    }
    // The whole grid pitches about the pelvic left–right axis by 0, +0.1, −0.1, 0 rad while
    // the pelvis stays still: the sagittal angle of every normal has SD = sqrt(0.02/3), the
    // transverse angle does not move.
    let pitch = [0.0, 0.1, -0.1, 0.0];
    let data = make_data(4, |f, p| rotate_about_z(pitch[f]) * p, |_, p| p);
    let grid = find_back_grid(&data).unwrap();
    let d = deformation(&data, &grid, &[(0, 4)]).unwrap();
    let expected = (0.02f64 / 3.0).sqrt();
    for v in &d.normal_sd[1] {
        assert!((v - expected).abs() < 1e-9, "sagittal {v} vs {expected}");
    }
    for v in &d.normal_sd[0] {
        assert!(v.abs() < 1e-9, "transverse {v}");
    }
}

/// Rotation about the data's z axis (left–right in these x-forward, y-up, z-right data),
/// which is the pelvic frame's y axis.
fn rotate_about_z(a: f64) -> Matrix3<f64> {
    Rotation3::new(Vector3::new(0.0, 0.0, a)).into_inner()
}
