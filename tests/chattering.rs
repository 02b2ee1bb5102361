//! The chattering figure and verdict (issue 31): summary.json's `chattering`, mean
//! |tau_k - tau_(k-1)| / max |tau_k| over the controller's ticks (sampled) or the rows
//! (continuous), and the verdict `tracked_chattering` for a run that tracked with a figure
//! above iivs::sim::chatter::CHATTER_THRESHOLD.

use iivs::sim::chatter::CHATTER_THRESHOLD;
use iivs::sim::{simulate, RunControl, Scenario, Verdict, DEFAULT_SCENARIO};

fn run(sets: &[&str]) -> iivs::sim::SimOutcome {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let s = Scenario::parse(DEFAULT_SCENARIO, "chatter", &sets).unwrap();
    simulate(&s, &RunControl::default()).unwrap()
}

/// Continuous: the figure is the rows' own, recomputed here from trajectory's tau columns;
/// Section V's smooth boundary-layer law is far below the threshold and tracked.
#[test]
fn the_continuous_figure_is_the_rows_mean_torque_step_over_the_peak() {
    let out = run(&["sim.duration=10"]);
    let (t1, t2) = (
        out.records.column("tau1").unwrap(),
        out.records.column("tau2").unwrap(),
    );
    let norm = |k: usize| t1[k].hypot(t2[k]);
    let steps: f64 = (1..t1.len())
        .map(|k| (t1[k] - t1[k - 1]).hypot(t2[k] - t2[k - 1]))
        .sum();
    let peak = (0..t1.len()).map(norm).fold(0.0, f64::max);
    let expected = steps / (t1.len() - 1) as f64 / peak;
    let figure = out.summary.chattering.unwrap();
    assert!(
        (figure - expected).abs() <= 1e-12 * expected,
        "{figure} against {expected}"
    );
    assert!(figure < 0.1 * CHATTER_THRESHOLD, "{figure}");
    assert_eq!(out.summary.verdict, Verdict::Tracked);
}

/// Sampled: the digital (implicit) law on clean frames is smooth and tracked; with 0.01 px of
/// pixel noise its dead-beat step turns the noise into torque jumps (a third of the peak a
/// tick, peak torque over 3000 N m) while |e_c| stays within the tolerance: the verdict says
/// `tracked_chattering`, not `tracked`.
#[test]
fn a_run_that_tracks_with_a_chattering_torque_says_so() {
    let sampled = [
        "sim.mode=\"sampled\"",
        "robust.smoothing=\"implicit\"",
        "sim.duration=5",
    ];
    let clean = run(&sampled);
    let c = clean.summary.chattering.unwrap();
    assert!(c < 0.1 * CHATTER_THRESHOLD, "{c}");
    assert_eq!(clean.summary.verdict, Verdict::Tracked);
    let mut noisy_sets = sampled.to_vec();
    noisy_sets.push("sensor={noise_px=0.01, seed=1}");
    let noisy = run(&noisy_sets);
    let s = &noisy.summary;
    let c = s.chattering.unwrap();
    assert!(c > CHATTER_THRESHOLD, "{c}");
    assert!(s.max_ec_norm_last_quarter <= s.tracking_tolerance, "{s:?}");
    assert_eq!(s.verdict, Verdict::TrackedChattering);
    let json = serde_json::to_value(s).unwrap();
    assert_eq!(json["verdict"], "tracked_chattering");
    assert_eq!(json["chattering"].as_f64(), Some(c));
}
