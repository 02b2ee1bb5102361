//! `scenario.toml` (the scenario a run records) and `iivs animate` (the animated GIF of a run).

use std::path::{Path, PathBuf};

use iivs::sim::{output, simulate, RunControl, Scenario};

fn scenario(name: &str, sets: &[&str]) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scenario::from_file(&path, &sets).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("iivs-animate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_recorded_scenario_reads_back_and_reruns_the_same_run() {
    for (name, sets) in [
        (
            "paper_section5.toml",
            vec!["sim.duration=0.5", "robot.q0=[0.3,1.5]"],
        ),
        ("zebra_zero_cascade.toml", vec!["sim.duration=0.5"]),
        ("zebra_zero_section6.toml", vec!["sim.duration=0.5"]),
    ] {
        let s = scenario(name, &sets);
        let out = simulate(&s, &RunControl::default()).unwrap();
        let dir = scratch(name);
        let path = output::write_scenario(&dir, &s, &out.summary.model_files).unwrap();
        assert_eq!(path, dir.join("scenario.toml"));
        let back = Scenario::from_file(&path, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The URDF is the file the run read, absolute: the copy needs no scenarios/ beside it.
        assert_eq!(back.robot.urdf, out.summary.model_files.urdf, "{name}");
        assert!(Path::new(&back.robot.urdf).is_absolute(), "{name}");
        // Everything else as it ran, the override included.
        let mut expected = s.clone();
        expected.robot.urdf = back.robot.urdf.clone();
        assert_eq!(
            toml::to_string(&back).unwrap(),
            toml::to_string(&expected).unwrap(),
            "{name}"
        );
        let again = simulate(&back, &RunControl::default()).unwrap();
        assert_eq!(again.records.rows, out.records.rows, "{name}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn the_embedded_scenario_records_its_built_in_urdf_by_name() {
    let mut s = Scenario::default_scenario();
    s.sim.duration = 0.2;
    let out = simulate(&s, &RunControl::default()).unwrap();
    let dir = scratch("embedded");
    let path = output::write_scenario(&dir, &s, &out.summary.model_files).unwrap();
    let back = Scenario::from_file(&path, &[]).unwrap();
    let files = &out.summary.model_files;
    match files.urdf.strip_prefix("built-in:") {
        Some(name) => assert_eq!(back.robot.urdf, name),
        None => assert_eq!(back.robot.urdf, files.urdf),
    }
    let again = simulate(&back, &RunControl::default()).unwrap();
    assert_eq!(again.records.rows, out.records.rows);
    std::fs::remove_dir_all(&dir).unwrap();
}
