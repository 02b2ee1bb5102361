//! The key reference cannot drift from the scenario structs (issue 33): every key that the
//! serialised scenarios hold (the embedded one, every shipped scenario, and variants for each
//! reference kind, anchor, rho form) is in `keys::KEYS`, every key of `KEYS` is in one of them,
//! and docs/keys.md is `iivs scenario --keys`'s output.

mod common;

use std::collections::BTreeSet;

use iivs::sim::scenario::keys;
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

fn walked_keys() -> BTreeSet<String> {
    let mut texts = vec![DEFAULT_SCENARIO.to_string()];
    let dir = common::repo_path("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "toml"))
    {
        texts.push(std::fs::read_to_string(f).unwrap());
    }
    let ur5 = std::fs::read_to_string(dir.join("ur5_planar.toml")).unwrap();
    let mut values: Vec<serde_json::Value> = texts.iter().map(|t| serialised(t, &[])).collect();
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
