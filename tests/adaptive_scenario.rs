//! The adaptive inner law through the scenario (issue 34, item 3): `robust.law = "adaptive"`
//! with `[robust.adaptive]` on the Zebra Zero cascade scenario (plant 20 % heavier than the
//! URDF), continuous and sampled at 1 ms; its estimates are the controller's last states,
//! named; bad keys are refused naming the key.

use std::path::Path;

use iivs::sim::{simulate, RunControl, Scenario, Status};

fn zebra(sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/zebra_zero_cascade.toml");
    let mut all: Vec<String> = vec![
        "sim.duration=12".into(),
        "robust.law=\"adaptive\"".into(),
        "robust.adaptive.gamma=0.1".into(),
    ];
    all.extend(sets.iter().map(|s| s.to_string()));
    Scenario::from_file(&path, &all).unwrap()
}

fn last_quarter(sets: &[&str]) -> f64 {
    let out = simulate(&zebra(sets), &RunControl::default()).unwrap();
    let sum = &out.summary;
    assert_eq!(sum.status, Status::Completed, "{sets:?}: {:?}", sum.message);
    sum.max_ec_norm_last_quarter
}

#[test]
fn the_adaptive_cascade_tracks_continuous_and_sampled_within_one_and_a_half() {
    let continuous = last_quarter(&[]);
    let sampled = last_quarter(&["sim.mode=\"sampled\"", "sim.control_period=0.001"]);
    // The scenario's tolerance is a tenth of the curve's extent (about 1.1e-2).
    assert!(continuous < 2e-3, "continuous: {continuous:e}");
    assert!(
        sampled <= 1.5 * continuous,
        "sampled at 1 ms: {sampled:e} against continuous {continuous:e}"
    );
}

#[test]
fn bad_adaptive_keys_are_refused_naming_the_key() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/zebra_zero_cascade.toml");
    for (set, key) in [
        ("robust.adaptive.gamma=-1.0", "robust.adaptive.gamma"),
        ("robust.adaptive.gamma=[1.0, 2.0]", "robust.adaptive.gamma"),
        (
            "robust.adaptive.box_scale=[2.0, 3.0]",
            "robust.adaptive.box_scale",
        ),
        ("robust.adaptive.k_r=-0.5", "robust.adaptive.k_r"),
        ("robust.law=\"learned\"", "law"),
    ] {
        let sets = vec![set.to_string(), "robust.law=\"adaptive\"".to_string()];
        let sets = if key == "law" {
            vec![set.to_string()]
        } else {
            sets
        };
        let err = match Scenario::from_file(&path, &sets) {
            Err(e) => e.to_string(),
            Ok(s) => match simulate(&s, &RunControl::default()) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("{set}: accepted"),
            },
        };
        assert!(err.contains(key), "{set}: {err}");
    }
}

/// The sampled form adapts as the continuous one does: over 12 s the estimates move from their
/// start (read from a 10 ms run, one output row) by the same amount and in the same
/// direction in both forms (the discrete update's adaptation, `InnerLaw::update` between
/// ticks: cargo-mutants found no test that failed with it switched off).
#[test]
fn the_sampled_adaptive_law_moves_its_estimates_as_the_continuous_one() {
    let mut plant = Vec::new();
    let mut estimates = |sets: &[&str]| -> Vec<f64> {
        let out = simulate(&zebra(sets), &RunControl::default()).unwrap();
        assert_eq!(out.summary.status, Status::Completed, "{sets:?}");
        let e = &out.summary.estimates;
        plant = e
            .iter()
            .map(|e| e.plant.expect("the plant's value"))
            .collect();
        e.iter().map(|e| e.final_value).collect()
    };
    let sampled = ["sim.mode=\"sampled\"", "sim.control_period=0.001"];
    let start = estimates(&["sim.duration=0.01"]);
    let continuous = estimates(&[]);
    let discrete = estimates(&sampled);
    assert!(!start.is_empty() && start.len() == discrete.len());
    let distance = |a: &[f64], b: &[f64]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let moved = distance(&continuous, &start);
    assert!(moved > 1e-3, "the continuous estimates moved {moved:e}");
    // The plant's true base parameters (the summary's `plant`, from the law's map): the
    // estimates end nearer them than they started (the scenario's plant is 20 % heavier).
    assert_eq!(plant.len(), start.len());
    assert!(
        distance(&continuous, &plant) < distance(&start, &plant),
        "{plant:?}"
    );
    let apart = distance(&discrete, &continuous);
    // Measured: moved 0.263, the two forms 9.8e-4 apart (0.4 % of it).
    assert!(
        apart < 0.02 * moved,
        "sampled {discrete:?} against continuous {continuous:?} (moved {moved:e} from {start:?})"
    );
}
