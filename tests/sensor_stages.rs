//! The `[sensor]` keys: one set of camera effects in every mode (continuous, sampled, the
//! Section VI experiment), each a stage of the sensor's chain. What reaches the controller is
//! checked against the true image at the capture times the keys imply; the keys that restate
//! `[faults]` and `[experiment]` ones give the same runs; every key is checked with a message
//! naming it.

mod common;

use iivs::sim::{simulate, RunControl, Scenario, SimOutcome, Status, DEFAULT_SCENARIO};

fn parse_text(text: &str, sets: &[&str]) -> Result<Scenario, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::parse(text, "test scenario", &sets).map_err(|e| e.to_string())
}

fn run_text(text: &str, sets: &[&str]) -> SimOutcome {
    let s = parse_text(text, sets).unwrap();
    simulate(&s, &RunControl::default()).unwrap()
}

fn run(sets: &[&str]) -> SimOutcome {
    run_text(DEFAULT_SCENARIO, sets)
}

fn section6() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/zebra_zero_section6.toml"
    ))
    .unwrap()
}

fn col(o: &SimOutcome, name: &str) -> Vec<f64> {
    o.records.column(name).unwrap().to_vec()
}

/// The image point the controller held at each row (ecm = its frame minus y*_c, ec = the true
/// image minus y*_c) and the true image point, per coordinate.
fn measured_and_true(o: &SimOutcome, i: usize) -> (Vec<f64>, Vec<f64>) {
    let (ecm, ec, yc) = (
        col(o, &format!("ecm{i}")),
        col(o, &format!("ec{i}")),
        col(o, &format!("yc{i}")),
    );
    let measured = (0..yc.len()).map(|k| ecm[k] + yc[k] - ec[k]).collect();
    (measured, yc)
}

/// Continuous mode, 25 frames/s delivered 20 ms late: at every row t the controller holds the
/// true image of the capture at n / 25 s, n = floor((t - 0.02) 25), held between frames; the
/// integration stops at every frame event (the run completes, and tracks with the late frames).
#[test]
fn the_continuous_controller_holds_the_late_frame_of_its_capture_time() {
    let o = run(&[
        "sim.duration=4",
        "sensor.frame_rate=25",
        "sensor.latency=0.02",
    ]);
    assert_eq!(o.summary.status, Status::Completed);
    let t = col(&o, "t");
    for i in 1..=2 {
        let (measured, yc) = measured_and_true(&o, i);
        for k in 0..t.len() {
            if t[k] < 0.06 {
                continue;
            }
            let n = ((t[k] - 0.02) * 25.0 + 1e-9).floor() as usize;
            let row = 4 * n; // rows every 10 ms: the capture at n / 25 s is row 4 n
            assert!(
                (measured[k] - yc[row]).abs() < 1e-6,
                "t = {}: held {} vs the capture at {} s: {}",
                t[k],
                measured[k],
                t[row],
                yc[row]
            );
        }
    }
    // It is a held, late point: it differs from the live one while the arm moves.
    let (measured, yc) = measured_and_true(&o, 1);
    let lag = (0..t.len())
        .map(|k| (measured[k] - yc[k]).abs())
        .fold(0.0, f64::max);
    assert!(lag > 1e-3, "{lag}");
}

/// Sampled mode at 1 ms, 50 frames/s, 30 ms late, drop-outs in bursts of 3: every row holds the
/// true image of a capture on the 20 ms grid at least 30 ms old; the lost fraction is that of
/// bursts, p b / (1 + p (b - 1)).
#[test]
fn the_sampled_mode_takes_the_same_keys() {
    let o = run(&[
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.control_period=1e-3",
        "sim.duration=10",
        "sensor.frame_rate=50",
        "sensor.latency=0.03",
        "sensor.dropout_rate=0.2",
        "sensor.dropout_burst=3",
        "sensor.seed=9",
    ]);
    let t = col(&o, "t");
    let frames = 10.0 * 50.0;
    let lost = o.summary.dropped_frames as f64 / frames;
    let expected = 0.2 * 3.0 / (1.0 + 0.2 * 2.0);
    assert!((lost - expected).abs() < 0.08, "{lost} vs {expected}");
    for i in 1..=2 {
        let (measured, yc) = measured_and_true(&o, i);
        for k in 0..t.len() {
            if t[k] < 0.05 {
                continue;
            }
            let newest = ((t[k] - 0.03) * 50.0 + 1e-9).floor() as usize;
            let found = (0..=newest.min(40))
                .map(|back| 2 * (newest - back))
                .any(|row| (measured[k] - yc[row]).abs() < 1e-9);
            assert!(
                found,
                "t = {}: {} is no capture 30 ms old",
                t[k], measured[k]
            );
        }
    }
}

/// `[sensor]` keys that restate `[faults]` (sampled) and `[experiment]` ones give the same run.
#[test]
fn sensor_keys_restating_faults_and_experiment_keys_give_the_same_runs() {
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.control_period=1e-3",
        "sim.duration=3",
    ];
    fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
        base.iter().chain(more).copied().collect()
    }
    let a = run(&with(
        &sampled,
        &["faults.drop_probability=0.3", "faults.seed=4"],
    ));
    let b = run(&with(
        &sampled,
        &["sensor.dropout_rate=0.3", "sensor.seed=4"],
    ));
    assert!(a.summary.dropped_frames > 100);
    assert_eq!(a.summary.dropped_frames, b.summary.dropped_frames);
    assert_eq!(a.records.rows, b.records.rows);
    let text = section6();
    let a = run_text(
        &text,
        &[
            "sim.duration=5",
            "experiment.noise_std=0.5",
            "experiment.quantization=0.5",
            "experiment.seed=3",
        ],
    );
    let b = run_text(
        &text,
        &[
            "sim.duration=5",
            "sensor.noise_px=0.5",
            "sensor.quantisation_px=0.5",
            "sensor.seed=3",
        ],
    );
    assert_eq!(a.records.rows, b.records.rows);
    // Two frames of latency as seconds: the same to rounding (2 / 30 against 2 (1 / 30)).
    let a = run_text(&text, &["sim.duration=5", "experiment.latency_frames=2"]);
    let b = run_text(
        &text,
        &["sim.duration=5", "sensor.latency=0.0666666666666666667"],
    );
    let (ea, eb) = (col(&a, "ec1"), col(&b, "ec1"));
    for (x, y) in ea.iter().zip(&eb) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}");
    }
}

/// Outliers in the experiment: the wrong detections reach the controller (its error jumps) and
/// the run stays bounded; with a zero rate the run is the plain one.
#[test]
fn outliers_reach_the_controller_at_their_rate() {
    let text = section6();
    let plain = run_text(&text, &["sim.duration=5"]);
    let zero = run_text(&text, &["sim.duration=5", "sensor.outlier_rate=0"]);
    assert_eq!(plain.records.rows, zero.records.rows);
    let o = run_text(
        &text,
        &["sim.duration=5", "sensor.outlier_rate=0.2", "sensor.seed=1"],
    );
    let (m, y) = measured_and_true(&o, 1);
    let jump = (0..m.len())
        .map(|k| (m[k] - y[k]).abs())
        .fold(0.0, f64::max);
    let (m0, y0) = measured_and_true(&plain, 1);
    let jump0 = (0..m0.len())
        .map(|k| (m0[k] - y0[k]).abs())
        .fold(0.0, f64::max);
    assert!(jump > 10.0 * jump0 && jump > 30.0, "{jump} vs {jump0}");
}

/// Every key is checked, and the message names it.
#[test]
fn every_sensor_key_is_checked_naming_it() {
    let continuous = ["sim.duration=3", "sensor.frame_rate=30"];
    let cases: &[(&[&str], &str)] = &[
        (&["sensor.frame_rate=nan"], "sensor.frame_rate"),
        (&["sensor.frame_rate=-30"], "sensor.frame_rate"),
        (
            &["sim.duration=3", "sensor.frame_rate=0.2"],
            "sensor.frame_rate",
        ),
        (
            &[continuous[0], continuous[1], "sensor.latency=-0.01"],
            "sensor.latency",
        ),
        (
            &[continuous[0], continuous[1], "sensor.latency=3.5"],
            "sensor.latency",
        ),
        (
            &[continuous[0], continuous[1], "sensor.latency_jitter=nan"],
            "sensor.latency_jitter",
        ),
        (
            &[
                continuous[0],
                continuous[1],
                "sensor.latency=1",
                "sensor.latency_jitter=2",
            ],
            "sensor.latency_jitter",
        ),
        (
            &[continuous[0], continuous[1], "sensor.dropout_rate=1.5"],
            "sensor.dropout_rate",
        ),
        (
            &[continuous[0], continuous[1], "sensor.dropout_burst=0"],
            "sensor.dropout_burst",
        ),
        (
            &[continuous[0], continuous[1], "sensor.dropout_burst=1.5"],
            "dropout_burst",
        ),
        (
            &[continuous[0], continuous[1], "sensor.noise_px=-1"],
            "sensor.noise_px",
        ),
        (
            &[continuous[0], continuous[1], "sensor.quantisation_px=inf"],
            "sensor.quantisation_px",
        ),
        (
            &[continuous[0], continuous[1], "sensor.outlier_rate=-0.1"],
            "sensor.outlier_rate",
        ),
        (
            &[continuous[0], continuous[1], "sensor.backlash=[0.01, 0.01]"],
            "sensor.backlash",
        ),
        (
            &[continuous[0], continuous[1], "sim.coordinates=\"sliding\""],
            "sim.coordinates",
        ),
        (&["sensor.noise_px=1"], "sensor.noise_px"),
        (&["sensor.latency=0.03"], "frame_rate"),
        (
            &[
                "sim.mode=\"sampled\"",
                "sim.camera_period=0.01",
                "sensor.frame_rate=50",
            ],
            "sensor.frame_rate",
        ),
        (
            &[
                "sim.mode=\"sampled\"",
                "faults.drop_probability=0.1",
                "sensor.dropout_rate=0.1",
            ],
            "sensor.dropout_rate",
        ),
        (&["sensor.exposure=1"], "exposure"),
    ];
    for (sets, key) in cases {
        let e = parse_text(DEFAULT_SCENARIO, sets).expect_err(&format!("{sets:?} accepted"));
        assert!(e.contains(key), "{sets:?}: '{e}' does not name {key}");
    }
}

/// `sensor.exposure` (sampled, 25 frames/s, 20 ms exposure): every row holds the centroid of the
/// true image over the 20 ms before its capture, the mean Simpson's rule gives from the rows at
/// the capture, 10 ms and 20 ms before it (the driver's trapezoid over 1 ms stops differs from
/// it by about 1e-3^2 / 12 times the image's acceleration), not the image at the capture.
#[test]
fn an_exposure_delivers_the_centroid_of_the_motion_during_it() {
    let o = run(&[
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.control_period=1e-3",
        "sim.duration=3",
        "sensor.frame_rate=25",
        "sensor.exposure=0.02",
    ]);
    assert_eq!(o.summary.status, Status::Completed);
    let t = col(&o, "t");
    let mut apart: f64 = 0.0;
    for i in 1..=2 {
        let (measured, yc) = measured_and_true(&o, i);
        for k in 0..t.len() {
            if t[k] < 0.04 {
                continue;
            }
            let r = 4 * ((t[k] * 25.0 + 1e-9).floor() as usize); // the capture's row
            let centroid = (yc[r - 2] + 4.0 * yc[r - 1] + yc[r]) / 6.0;
            assert!(
                (measured[k] - centroid).abs() < 1e-7,
                "t = {}: held {} vs the exposure's centroid {}",
                t[k],
                measured[k],
                centroid
            );
            apart = apart.max((measured[k] - yc[r]).abs());
        }
    }
    assert!(
        apart > 1e-4,
        "the centroid is not the capture's instant: {apart}"
    );
    // The continuous driver sees no motion during an exposure, and an exposure longer than a
    // frame period is no camera's.
    for (sets, says) in [
        (
            vec!["sensor.frame_rate=25", "sensor.exposure=0.01"],
            "sampled",
        ),
        (
            vec![
                "sim.mode=\"sampled\"",
                "sensor.frame_rate=25",
                "sensor.exposure=0.05",
            ],
            "frame period",
        ),
        (vec!["sim.mode=\"sampled\"", "sensor.exposure=-1"], ">= 0"),
    ] {
        let e = parse_text(DEFAULT_SCENARIO, &sets).unwrap_err();
        assert!(e.contains("sensor.exposure") && e.contains(says), "{e}");
    }
}

/// The Section VI experiment's committed figures (docs/zebra_section6 and
/// docs/zebra_section6_backlash, 60 s) from a camera composed of `[sensor]` stages alone: the
/// `[experiment]`'s camera keys are set to other values (15 frames/s, 3 frames late, noisy,
/// unquantised, a wider backlash), which the `[sensor]` keys replace with the committed ones
/// (30 frames/s, 1/30 s late, the centroid on the pixel grid, no noise). Both summaries equal
/// the committed ones to 1e-9 relative: nothing of the experiment's camera is wired outside
/// the sensor's stages.
#[test]
fn the_section6_figures_are_reproduced_by_the_sensor_stages() {
    let text = section6();
    let other_camera = [
        "sim.duration=60",
        "experiment.frame_rate=15",
        "experiment.latency_frames=3",
        "experiment.noise_std=2.0",
        "experiment.quantization=0",
        "experiment.seed=7",
        "experiment.backlash=[0.05,0.05]",
        "sensor.frame_rate=30",
        "sensor.latency=0.0333333333333333333",
        "sensor.quantisation_px=1",
        "sensor.noise_px=0",
        "sensor.seed=1",
    ];
    for (folder, backlash) in [
        ("zebra_section6", "sensor.backlash=[0.0,0.0]"),
        ("zebra_section6_backlash", "sensor.backlash=[0.03,0.03]"),
    ] {
        let mut sets = other_camera.to_vec();
        sets.push(backlash);
        let ours = serde_json::to_value(run_text(&text, &sets).summary).unwrap();
        let path = format!("{}/docs/{folder}/summary.json", env!("CARGO_MANIFEST_DIR"));
        let committed: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let mut report = Vec::new();
        // The model files are another checkout's paths.
        let skip = ["wall_seconds", "model_files"];
        common::summary_differences(folder, &ours, &committed, &skip, &mut report);
        assert!(report.is_empty(), "{}", report.join("\n"));
    }
}

/// `sensor.pixel_size` gives the pixel keys in pixels on a camera whose image unit is not one
/// (K_p of (71) here): noise and quantisation in px times the pixel size are the same run as
/// the image-unit values given directly, the frames lie on the grid of the quantisation step in
/// image units, and the key is refused where it cannot mean anything.
#[test]
fn the_pixel_size_turns_the_pixel_keys_into_image_units() {
    let base = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.duration=2",
        "sensor.frame_rate=50",
        "sensor.seed=4",
    ];
    let with = |more: &[&str]| run(&[&base[..], more].concat());
    let px = with(&[
        "sensor.pixel_size=1e-3",
        "sensor.noise_px=2.0",
        "sensor.quantisation_px=0.5",
    ]);
    let units = with(&["sensor.noise_px=2e-3", "sensor.quantisation_px=5e-4"]);
    let plain = with(&[]);
    for i in 1..=2 {
        let (measured, _) = measured_and_true(&px, i);
        assert_eq!(measured, measured_and_true(&units, i).0);
        assert_ne!(measured, measured_and_true(&plain, i).0);
        // From the first frame after t = 0 (the reading the controller is reset on, at t = 0,
        // is the true image).
        let t = col(&px, "t");
        for m in (0..t.len()).filter(|&k| t[k] >= 0.02).map(|k| measured[k]) {
            let steps = m / 5e-4;
            assert!((steps - steps.round()).abs() < 1e-6, "{m} is off the grid");
        }
    }
    for (sets, key) in [
        (vec!["sensor.pixel_size=0"], "sensor.pixel_size"),
        (vec!["sensor.pixel_size=nan"], "sensor.pixel_size"),
    ] {
        let e = parse_text(DEFAULT_SCENARIO, &[&base[..], &sets].concat()).unwrap_err();
        assert!(e.contains(key), "{e}");
    }
    let e = parse_text(&section6(), &["sensor.pixel_size=2e-3"]).unwrap_err();
    assert!(
        e.contains("sensor.pixel_size") && e.contains("pinhole"),
        "{e}"
    );
    assert!(parse_text(&section6(), &["sensor.pixel_size=1"]).is_ok());
}
