//! The key reference cannot drift from the scenario structs (issue 33): every key that the
//! serialised scenarios hold (the embedded one, every shipped scenario, and variants for each
//! reference kind, anchor, rho form) is in `keys::KEYS`, every key of `KEYS` is in one of them,
//! and docs/keys.md is `iivs scenario --keys`'s output.

mod common;

use std::collections::BTreeSet;

use iivs::sim::scenario::keys;
use iivs::sim::scenario::{AnyScenario, PostureSection, RedundantScenario};
use iivs::sim::{Scenario, DEFAULT_SCENARIO};

/// A scenario's TOML text with `sets` (dotted key, TOML value) applied, deserialised without the
/// validation (the walk needs the structs' shape, not a runnable scenario), then serialised.
fn serialised(text: &str, sets: &[(&str, &str)]) -> serde_json::Value {
    let mut value: toml::Value = toml::from_str(text).unwrap();
    for (key, v) in sets {
        let parts: Vec<&str> = key.split('.').collect();
        let mut table = value.as_table_mut().unwrap();
        for p in &parts[..parts.len() - 1] {
            table = table.get_mut(*p).unwrap().as_table_mut().unwrap();
        }
        let parsed: toml::Value =
            toml::from_str::<toml::Table>(&format!("x = {v}")).unwrap()["x"].clone();
        table.insert(parts[parts.len() - 1].to_string(), parsed);
    }
    let s: Scenario = value.try_into().unwrap();
    serde_json::to_value(&s).unwrap()
}

/// The keys of a k-joint scenario: its shared sections and `[posture]`, every posture key
/// present (`pinv_damping` is the kinematic form's).
fn redundant_keys(r: &RedundantScenario) -> serde_json::Value {
    let mut v = serde_json::to_value(&r.common).unwrap();
    let posture = PostureSection {
        rest: r.q0.clone(),
        pinv_damping: Some(0.01),
        ..r.posture.clone()
    };
    v.as_object_mut()
        .unwrap()
        .insert("posture".into(), serde_json::to_value(posture).unwrap());
    v
}

fn walked_keys() -> BTreeSet<String> {
    let mut texts = vec![DEFAULT_SCENARIO.to_string()];
    let dir = common::repo_path("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut values: Vec<serde_json::Value> = Vec::new();
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "toml"))
    {
        let text = std::fs::read_to_string(f).unwrap();
        match AnyScenario::parse(&text, "walk", &[]).unwrap() {
            // Three or more joints (issue 37): the shared sections and `[posture]` (its rest
            // given, so that the walk sees the key).
            AnyScenario::Redundant(r) => values.push(redundant_keys(&r)),
            AnyScenario::Planar(_) => texts.push(text),
        }
    }
    let ur5 = std::fs::read_to_string(dir.join("ur5_planar.toml")).unwrap();
    values.extend(texts.iter().map(|t| serialised(t, &[])));
    let anchored = [
        ("reference.anchor", "\"start\""),
        ("reference.allow_unreachable", "true"),
    ];
    values.push(serialised(&ur5, &anchored));
    values.push(serialised(DEFAULT_SCENARIO, &anchored));
    for rho in [
        "{form = \"norm_bounds\", m_max = 1.0, m_min = 0.5, c_max = 1.0, g_max = 1.0}",
        "{form = \"derived\"}",
        "{form = \"per_body\"}",
    ] {
        values.push(serialised(DEFAULT_SCENARIO, &[("robust.rho", rho)]));
    }
    // Every [sensor] key (each is left out of the serialised form when not given).
    let sensor = "{frame_rate = 30.0, latency = 0.01, latency_jitter = 0.001, exposure = 0.005, dropout_rate = 0.1, \
                  dropout_burst = 2, noise_px = 0.1, quantisation_px = 1.0, outlier_rate = 0.01, \
                  backlash = [0.01, 0.01], pixel_size = 1e-3, seed = 1}";
    values.push(serialised(DEFAULT_SCENARIO, &[("sensor", sensor)]));
    let plant = "{viscous = [0.1, 0.1], coulomb = [0.1, 0.1], coulomb_velocity = 0.01, \
                 armature = [0.01, 0.01]}";
    values.push(serialised(DEFAULT_SCENARIO, &[("plant", plant)]));
    let adaptive = "{gamma = 2.0, projection = \"box\", box_scale = [0.5, 2.0], box_floor = 1e-3, \
                    k_r = 0.1, epsilon = 1e-2}";
    let law = [
        ("robust.law", "\"adaptive\""),
        ("robust.adaptive", adaptive),
    ];
    values.push(serialised(DEFAULT_SCENARIO, &law));
    let frames = [
        ("sim.mode", "\"sampled\""),
        ("servo.latency_compensation", "true"),
        ("servo.frame_gate", "0.1"),
        ("servo.max_frame_age", "0.2"),
    ];
    values.push(serialised(DEFAULT_SCENARIO, &frames));
    // Keys left out of the serialised form when not set.
    let optional = [
        ("robot.marker", "[0.01, 0.0, 0.0]"),
        ("sim.allow_large_trajectory", "true"),
    ];
    values.push(serialised(DEFAULT_SCENARIO, &optional));
    values
        .iter()
        .flat_map(|v| keys::walk(v).into_iter().map(|(k, _)| k))
        .collect()
}

#[test]
fn every_key_of_the_scenario_structs_is_in_the_reference_and_no_other() {
    let walked = walked_keys();
    let listed: BTreeSet<String> = keys::KEYS.iter().map(|(k, _)| k.to_string()).collect();
    assert_eq!(listed.len(), keys::KEYS.len(), "a key is listed twice");
    let missing: Vec<&String> = walked.difference(&listed).collect();
    assert!(
        missing.is_empty(),
        "keys of the scenario structs missing from keys::KEYS: {missing:?}"
    );
    // A table key (robust.rho, camera.pinhole, experiment) counts when a key under it is held.
    let stale: Vec<&String> = listed
        .iter()
        .filter(|k| !walked.contains(*k) && !walked.iter().any(|w| w.starts_with(&format!("{k}."))))
        .collect();
    assert!(
        stale.is_empty(),
        "keys::KEYS lists keys no scenario holds: {stale:?}"
    );
    assert!(keys::KEYS.iter().all(|(_, m)| m.len() > 3));
    assert!(walked.len() > 100, "{} keys", walked.len());
}

/// The fields a table of the scenario structs accepts, as serde's refusal of an unknown one
/// lists them ("unknown field `x`, expected one of `a`, `b`, ..."): every field, whether or
/// not a serialised scenario holds it (optional keys skipped when unset included).
fn accepted_fields(text: &str, sets: &[(&str, &str)], table: &str) -> Vec<String> {
    let probe = if table.is_empty() {
        "zzz_probe".to_string()
    } else {
        format!("{table}.zzz_probe")
    };
    let mut all: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
    all.push(format!("{probe}=0"));
    let e = Scenario::parse(text, "probe", &all)
        .unwrap_err()
        .to_string();
    let at = e.find("expected").unwrap_or_else(|| panic!("{table}: {e}"));
    let list = e[at..].split("\nin ").next().unwrap();
    list.split('`')
        .skip(1)
        .step_by(2)
        .map(|f| {
            if table.is_empty() {
                f.to_string()
            } else {
                format!("{table}.{f}")
            }
        })
        .collect()
}

/// A probe: scenario text, overrides, the table probed.
type Probe<'a> = (&'a str, Vec<(&'a str, &'a str)>, &'a str);

/// Every field of every table, probed on a scenario that has the table's variant, is in the
/// reference; a section not probed here (a new one) fails the test by name.
#[test]
fn every_field_the_parser_accepts_is_in_the_reference() {
    let dir = common::repo_path("scenarios");
    let ur5 = std::fs::read_to_string(dir.join("ur5_planar.toml")).unwrap();
    let zebra6 = std::fs::read_to_string(dir.join("zebra_zero_section6.toml")).unwrap();
    let d = DEFAULT_SCENARIO;
    let mut probes: Vec<Probe> = vec![(d, vec![], "")];
    for table in [
        "robot",
        "camera",
        "reference",
        "servo",
        "robust",
        "robust.rho",
        "sim",
    ] {
        probes.push((d, vec![], table));
    }
    for table in [
        "initial",
        "faults",
        "plant",
        "sensor",
        "camera.pinhole",
        "robust.adaptive",
    ] {
        probes.push((d, vec![], table));
    }
    probes.push((&ur5, vec![], "reference"));
    probes.push((&zebra6, vec![], "experiment"));
    for form in ["norm_bounds", "derived", "per_body"] {
        let rho = match form {
            "norm_bounds" => "{form = \"norm_bounds\", m_max = 1.0, c_max = 1.0, g_max = 1.0}",
            "derived" => "{form = \"derived\"}",
            _ => "{form = \"per_body\"}",
        };
        probes.push((d, vec![("robust.rho", rho)], "robust.rho"));
    }
    // `[posture]` (three or more joints), probed on the k-joint scenario.
    let three = std::fs::read_to_string(dir.join("ur5_three_joint.toml")).unwrap();
    let e = iivs::sim::scenario::RedundantScenario::parse(
        &three,
        "probe",
        &["posture.zzz_probe=0".into()],
    )
    .unwrap_err()
    .to_string();
    let at = e.find("expected").unwrap_or_else(|| panic!("posture: {e}"));
    let posture: Vec<String> = (e[at..].split("\nin ").next().unwrap().split('`'))
        .skip(1)
        .step_by(2)
        .map(|f| format!("posture.{f}"))
        .collect();
    assert_eq!(posture.len(), 6, "{posture:?}");
    let probed_tables: BTreeSet<&str> = probes.iter().map(|(_, _, t)| *t).collect();
    let listed: BTreeSet<&str> = keys::KEYS.iter().map(|(k, _)| *k).collect();
    let mut fields = BTreeSet::new();
    for (text, sets, table) in &probes {
        fields.extend(accepted_fields(text, sets, table));
    }
    fields.extend(posture);
    let mut missing = Vec::new();
    for f in &fields {
        let table = probed_tables.contains(f.as_str());
        if !table && !listed.contains(f.as_str()) {
            missing.push(f.clone());
        }
    }
    assert!(
        missing.is_empty(),
        "accepted by the parser, missing from keys::KEYS (or a table not probed here): {missing:?}"
    );
    assert!(fields.len() > 110, "{} fields", fields.len());
}

#[test]
fn docs_keys_md_is_the_commands_output() {
    let default = serde_json::to_value(Scenario::load(None, &[]).unwrap()).unwrap();
    let ours = keys::reference(&default);
    let path = common::repo_path("docs/keys.md");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == ours,
        "docs/keys.md is not `iivs scenario --keys`'s output: regenerate it with \
         `cargo run -- scenario --keys > docs/keys.md`"
    );
    let out = common::iivs()
        .args(["scenario", "--keys"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(String::from_utf8(out.stdout).unwrap(), ours);
    // The value column is the scenario's: Section V's epsilon and rho form.
    assert!(ours.contains("| `robust.epsilon` | `0.01` |"), "{ours}");
    assert!(
        ours.contains("| `robust.rho.form` | `\"paper70\"` |"),
        "{ours}"
    );
}

/// A key given, not at its default, that the run does not read is a warning naming it and what
/// reads it (`Scenario::inert_keys`, in the plan's warnings); the same key where the run reads
/// it, or at its default (a run's own scenario.toml writes every key), is none.
#[test]
fn keys_the_run_does_not_read_are_warned_of() {
    let parse = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Scenario::parse(DEFAULT_SCENARIO, "embedded", &sets).unwrap()
    };
    let sampled = ["sim.mode=\"sampled\"", "robust.smoothing=\"implicit\""];
    // (the key's setting, what makes the key act, what reads it).
    let cases: [(&str, &[&str], &str); 7] = [
        (
            "servo.velocity_bandwidth=7.0",
            &["servo.form=\"kinematic_pd\""],
            "kinematic_pd",
        ),
        (
            "servo.bias_scale=2.0",
            &["servo.bias_columns=true"],
            "bias_columns",
        ),
        (
            "servo.image_velocity_cutoff=5.0",
            &["servo.image_velocity=\"frames\""],
            "\"frames\"",
        ),
        (
            "robust.implicit_alpha=0.5",
            &sampled,
            "robust.smoothing = \"implicit\"",
        ),
        (
            "robust.adaptive.gamma=2.0",
            &["robust.law=\"adaptive\""],
            "robust.law = \"adaptive\"",
        ),
        (
            "sim.control_period=0.002",
            &["sim.mode=\"sampled\""],
            "sim.mode = \"sampled\"",
        ),
        ("sim.step=0.0005", &["sim.integrator=\"rk4\""], "\"rk4\""),
    ];
    assert!(parse(&[]).inert_keys().is_empty());
    for (set, acting, reader) in cases {
        let key = set.split('=').next().unwrap();
        let w = parse(&[set]).inert_keys();
        // The warning names the key (a table's, for robust.adaptive's entries).
        let named = w.first().and_then(|w| w.split(':').next()).unwrap_or("");
        assert!(
            w.len() == 1 && key.starts_with(named) && !named.is_empty() && w[0].contains(reader),
            "{set}: {w:?}"
        );
        let mut read: Vec<&str> = acting.to_vec();
        read.push(set);
        assert!(
            parse(&read).inert_keys().is_empty(),
            "{set} with {acting:?}"
        );
    }
    // At its default the key is no warning, given or not.
    let defaults = parse(&["sim.control_period=0.001", "robust.implicit_alpha=1.0"]);
    assert!(defaults.inert_keys().is_empty());
    // A k-joint scenario's too.
    let text =
        std::fs::read_to_string(common::repo_path("scenarios/ur5_three_joint.toml")).unwrap();
    let r = RedundantScenario::parse(
        &text,
        "ur5_three_joint",
        &["sim.control_period=0.002".into()],
    )
    .unwrap();
    let w = r.common.inert_keys();
    assert!(
        w.len() == 1 && w[0].starts_with("sim.control_period"),
        "{w:?}"
    );
}
