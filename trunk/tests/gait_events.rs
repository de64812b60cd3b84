//! Heel strikes from the midfoot marker agree with the force plate (Gait2392 walking trial)
//! and with the known events of synthetic walking.

use std::path::{Path, PathBuf};
use trunk::gait_events::{detect, EventOptions};
use trunk::markers::trc::read_trc;
use trunk::synth::{generate, SynthConfig};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/opensim-models/Pipelines/Gait2392_Simbody")
}

/// Times where column `column` of an OpenSim .mot file rises through `threshold`.
fn force_onsets(path: &Path, column: &str, threshold: f64) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .skip_while(|l| !l.starts_with("endheader"))
        .skip(1);
    let header: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let j = header.iter().position(|h| h.trim() == column).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('\t').map(|v| v.trim().parse().unwrap()).collect())
        .collect();
    rows.windows(2)
        .filter(|w| w[0][j] <= threshold && w[1][j] > threshold)
        .map(|w| w[1][0])
        .collect()
}

#[test]
fn gait2392_heel_strikes_within_one_frame_of_the_force_plate() {
    let dir = data_dir();
    let trc = dir.join("subject01_walk1.trc");
    if !trc.exists() {
        eprintln!("skipping: {} not found", trc.display());
        return;
    }
    let data = read_trc(&trc).unwrap();
    let frame = 1.0 / data.rate;
    let grf = dir.join("subject01_walk1_grf.mot");
    for (marker, column) in [
        ("R.Midfoot.Sup", "ground_force_vy"),
        ("L.Midfoot.Sup", "1_ground_force_vy"),
    ] {
        let plate = force_onsets(&grf, column, 20.0);
        let events = detect(&data, marker, &EventOptions::default()).unwrap();
        // Every force-plate contact at least 0.1 s before the end of the marker data (so that
        // the foot's drop after contact is recorded) has a detected heel strike within one
        // frame, and there are no extra detections.
        let end = data.times[data.n_frame() - 1] - 0.1;
        let inside: Vec<f64> = plate.into_iter().filter(|t| *t < end).collect();
        assert!(!inside.is_empty());
        assert_eq!(
            events.heel_strikes.len(),
            inside.len(),
            "{marker}: {:?} vs {inside:?}",
            events.heel_strikes
        );
        for (hs, t) in events.heel_strikes.iter().zip(&inside) {
            assert!(
                (hs.time - t).abs() <= frame,
                "{marker}: {} vs plate {t}",
                hs.time
            );
            assert!(
                (data.times[hs.frame] - t).abs() <= frame,
                "{marker}: frame {} vs plate {t}",
                hs.frame
            );
        }
    }
}

#[test]
fn gait2392_right_heel_strikes_match_sources_md() {
    let trc = data_dir().join("subject01_walk1.trc");
    if !trc.exists() {
        return;
    }
    let data = read_trc(&trc).unwrap();
    let events = detect(&data, "R.Midfoot.Sup", &EventOptions::default()).unwrap();
    let times: Vec<f64> = events.heel_strikes.iter().map(|h| h.time).collect();
    assert_eq!(times.len(), 2, "{times:?}");
    assert!((times[0] - 0.618).abs() <= 1.0 / 60.0);
    assert!((times[1] - 1.853).abs() <= 1.0 / 60.0);
    // Left toe-offs (force plate 0.788 s and 2.018 s) within two frames.
    let left = detect(&data, "L.Midfoot.Sup", &EventOptions::default()).unwrap();
    for plate in [0.788, 2.018] {
        assert!(
            left.toe_offs
                .iter()
                .any(|t| (t - plate).abs() <= 2.0 / 60.0),
            "{:?} vs {plate}",
            left.toe_offs
        );
    }
    // Right toe-off at about 1.41 s.
    assert!(
        events
            .toe_offs
            .iter()
            .any(|t| (t - 1.41).abs() <= 2.0 / 60.0),
        "{:?}",
        events.toe_offs
    );
}

#[test]
fn synthetic_heel_strikes_are_found_near_the_truth() {
    let synth = generate(&SynthConfig {
        n_frame: 500,
        ..SynthConfig::default()
    });
    let events = detect(&synth.data, "R.Midfoot.Sup", &EventOptions::default()).unwrap();
    let found: Vec<f64> = events.heel_strikes.iter().map(|h| h.time).collect();
    // Heel strikes after the first mid-swing of the trial are detectable.
    let expected: Vec<f64> = synth
        .right_heel_strikes
        .iter()
        .cloned()
        .filter(|t| *t > 0.8)
        .collect();
    assert_eq!(found.len(), expected.len(), "{found:?} vs {expected:?}");
    for (a, b) in found.iter().zip(&expected) {
        assert!((a - b).abs() < 0.03, "{found:?} vs {expected:?}");
    }
}

#[test]
fn rajagopal_heel_strikes_from_the_foot_centre_match_the_force_plate() {
    // An independent trial (100 Hz, no midfoot marker: the heel–toe midpoint stands in),
    // not used to choose the onset fraction.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/opensim-models/Pipelines/Rajagopal/ExpData");
    let trc = dir.join("motion_capture_walk.trc");
    if !trc.exists() {
        return;
    }
    let data = read_trc(&trc).unwrap();
    let end = data.times[data.n_frame() - 1] - 0.1;
    for (marker, column) in [
        ("R.Heel+R.Toe", "ground_force_r_vy"),
        ("L.Heel+L.Toe", "ground_force_l_vy"),
    ] {
        let plate: Vec<f64> = force_onsets(&dir.join("grf_walk.mot"), column, 20.0)
            .into_iter()
            .filter(|t| *t < end)
            .collect();
        let events = detect(&data, marker, &EventOptions::default()).unwrap();
        let found: Vec<f64> = events.heel_strikes.iter().map(|h| h.time).collect();
        let troughs: Vec<f64> = events.heel_strikes.iter().map(|h| h.trough_time).collect();
        eprintln!("{marker}: plate {plate:?} found {found:?} troughs {troughs:?}");
        // Each force-plate contact has a detection within one frame (10 ms). The foot may also
        // land off the plates, so further detections are not errors here.
        assert!(!plate.is_empty());
        for b in &plate {
            assert!(
                found.iter().any(|a| (a - b).abs() <= 1.0 / data.rate),
                "{marker}: plate {b} vs {found:?}"
            );
        }
    }
}
