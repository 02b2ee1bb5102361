//! URDF fuzzing: mutations of the real URDFs in `robots/` (deleted attributes, removed, swapped
//! and duplicated tags, random and non-finite numbers, huge values, truncation, byte flips) must
//! never panic, and every error must name the element it is about (and the file, when loaded from
//! one). Inputs that ever crashed are kept under `tests/data/fuzz_regressions/` and replayed.
//!
//! The case count is `IIVS_FUZZ_CASES` (default 10 000 over all robots); the generator is seeded,
//! so a failure names the seed and case that reproduce it.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use iivs::{Model, ModelError};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};

const ROBOTS: [&str; 5] = [
    "two_link_planar.urdf",
    "double_pendulum.urdf",
    "zebra_zero.urdf",
    "ur5.urdf",
    "panda.urdf",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Byte ranges of every `<...>` tag.
fn tags(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(s) = text[i..].find('<').map(|k| k + i) {
        match text[s..].find('>') {
            Some(e) => {
                if b.get(s + 1) != Some(&b'!') && b.get(s + 1) != Some(&b'?') {
                    out.push((s, s + e + 1));
                }
                i = s + e + 1;
            }
            None => break,
        }
    }
    out
}

/// Byte ranges of every attribute ` name="value"` (leading space included).
fn attributes(text: &str) -> Vec<(usize, usize, usize)> {
    let mut out = Vec::new();
    for (s, e) in tags(text) {
        let tag = &text[s..e];
        let mut i = 0;
        while let Some(eq) = tag[i..].find("=\"").map(|k| k + i) {
            let name_start = tag[..eq].rfind(' ').unwrap_or(eq);
            let Some(close) = tag[eq + 2..].find('"').map(|k| k + eq + 2) else {
                break;
            };
            out.push((s + name_start, s + eq + 2, s + close));
            i = close + 1;
        }
    }
    out
}

const NUMBERS: [&str; 16] = [
    "NaN", "nan", "inf", "-inf", "1e308", "-1e308", "1e400", "0", "-1", "-0", "", "abc", "1 2",
    "1e-320", "0x10", "  3  ",
];

/// One random mutation of `text`.
fn mutate(text: &str, rng: &mut SmallRng) -> String {
    let mut t = text.to_string();
    let rounds = 1 + rng.gen_range(0..3);
    for _ in 0..rounds {
        let attrs = attributes(&t);
        let tg = tags(&t);
        match rng.gen_range(0..9) {
            // Delete an attribute.
            0 if !attrs.is_empty() => {
                let (a, _, e) = attrs[rng.gen_range(0..attrs.len())];
                t.replace_range(a..e + 1, "");
            }
            // Replace an attribute value by a special number or garbage.
            1 if !attrs.is_empty() => {
                let (_, v, e) = attrs[rng.gen_range(0..attrs.len())];
                let n = NUMBERS[rng.gen_range(0..NUMBERS.len())];
                t.replace_range(v..e, n);
            }
            // Replace a value by a random number, possibly a list of them.
            2 if !attrs.is_empty() => {
                let (_, v, e) = attrs[rng.gen_range(0..attrs.len())];
                let k = rng.gen_range(1..4);
                let xs: Vec<String> = (0..k)
                    .map(|_| {
                        let m: f64 = rng.gen_range(-10.0..10.0);
                        let p: i32 = rng.gen_range(-12..12);
                        format!("{}", m * 10f64.powi(p))
                    })
                    .collect();
                t.replace_range(v..e, &xs.join(" "));
            }
            // Remove a tag.
            3 if !tg.is_empty() => {
                let (s, e) = tg[rng.gen_range(0..tg.len())];
                t.replace_range(s..e, "");
            }
            // Swap two tags.
            4 if tg.len() >= 2 => {
                let i = rng.gen_range(0..tg.len());
                let j = rng.gen_range(0..tg.len());
                let (a, b) = if tg[i].0 < tg[j].0 {
                    (tg[i], tg[j])
                } else {
                    (tg[j], tg[i])
                };
                if a.1 <= b.0 {
                    let (ta, tb) = (t[a.0..a.1].to_string(), t[b.0..b.1].to_string());
                    t.replace_range(b.0..b.1, &ta);
                    t.replace_range(a.0..a.1, &tb);
                }
            }
            // Duplicate a tag in place.
            5 if !tg.is_empty() => {
                let (s, e) = tg[rng.gen_range(0..tg.len())];
                let dup = t[s..e].to_string();
                t.insert_str(e, &dup);
            }
            // Truncate.
            6 if !t.is_empty() => {
                let mut n = rng.gen_range(0..t.len());
                while !t.is_char_boundary(n) {
                    n -= 1;
                }
                t.truncate(n);
            }
            // Copy one attribute value over another (a link name into a joint's parent, ...).
            7 if attrs.len() >= 2 => {
                let (_, v1, e1) = attrs[rng.gen_range(0..attrs.len())];
                let (_, v2, e2) = attrs[rng.gen_range(0..attrs.len())];
                let src = t[v1..e1].to_string();
                t.replace_range(v2..e2, &src);
            }
            // Flip random bytes to random printable ASCII (keeps the text UTF-8).
            _ => {
                let mut bytes = t.into_bytes();
                let flips = rng.gen_range(1..8);
                for _ in 0..flips {
                    if bytes.is_empty() {
                        break;
                    }
                    let i = rng.gen_range(0..bytes.len());
                    if bytes[i].is_ascii() {
                        bytes[i] = rng.gen_range(0x20u8..0x7f);
                    }
                }
                t = String::from_utf8(bytes).expect("ASCII flips keep UTF-8");
            }
        }
    }
    t
}

/// Whether an error message names what it is about: a link or joint (quoted), or, for documents
/// that are not URDF at all, the XML element or position the parser stopped at.
fn names_the_element(e: &ModelError) -> bool {
    let inner = match e {
        ModelError::InFile { source, .. } => source.as_ref(),
        other => other,
    };
    let msg = inner.to_string();
    match inner {
        ModelError::Empty | ModelError::NoRoot => true,
        ModelError::MultipleRoots(names) => names.iter().all(|n| msg.contains(n.as_str())),
        ModelError::Parse(_) => {
            if std::env::var_os("IIVS_FUZZ_SHOW").is_some() {
                eprintln!("PARSE: {msg}");
            }
            msg.contains("line ")
        }
        _ => msg.contains("link '") || msg.contains("joint '") || msg.contains(" name '"),
    }
}

/// Loads `text`; panics (with the input saved) if the loader panicked or the error is anonymous.
/// Returns the outcome's kind (`loaded` or the error variant), for the closing tally.
fn check(text: &str, label: &str, file: Option<&Path>) -> String {
    let result = catch_unwind(AssertUnwindSafe(|| match file {
        Some(p) => {
            std::fs::write(p, text).unwrap();
            Model::from_urdf_file(p)
        }
        None => Model::from_urdf_str(text),
    }));
    let saved = || {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz_failures");
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(format!("{label}.urdf"));
        std::fs::write(&p, text).unwrap();
        p
    };
    match result {
        Err(_) => panic!(
            "{label}: the URDF loader panicked; input saved to {} (copy it to tests/data/fuzz_regressions/)",
            saved().display()
        ),
        Ok(Ok(model)) => {
            // A model that loads must also summarise without panicking.
            let s = catch_unwind(AssertUnwindSafe(|| iivs::multibody::summary(&model)));
            assert!(s.is_ok(), "{label}: summary panicked; input saved to {}", saved().display());
            "loaded".to_string()
        }
        Ok(Err(e)) => {
            let msg = e.to_string();
            assert!(
                names_the_element(&e),
                "{label}: the error does not name its element: {msg}\n(input saved to {})",
                saved().display()
            );
            if let Some(p) = file {
                assert!(
                    msg.contains(&p.display().to_string()),
                    "{label}: the error does not name the file: {msg}"
                );
            }
            let inner = match e {
                ModelError::InFile { source, .. } => *source,
                other => other,
            };
            format!("{inner:?}").split([' ', '(', '{']).next().unwrap().to_string()
        }
    }
}

#[test]
fn mutated_robots_never_panic_and_errors_name_the_element() {
    let cases: usize = std::env::var("IIVS_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("urdf_fuzz");
    std::fs::create_dir_all(&tmp).unwrap();
    let file = tmp.join(format!("case-{}.urdf", std::process::id()));
    let mut failures_by_kind = std::collections::BTreeMap::<String, usize>::new();
    let per_robot = cases.div_ceil(ROBOTS.len());
    for (r, robot) in ROBOTS.iter().enumerate() {
        let text = std::fs::read_to_string(root().join("robots").join(robot)).unwrap();
        Model::from_urdf_str(&text).expect("the unmutated robot loads");
        let seed = 0x5eed_0000 + r as u64;
        let mut rng = SmallRng::seed_from_u64(seed);
        for case in 0..per_robot {
            let m = mutate(&text, &mut rng);
            let label = format!("{robot}-seed{seed:x}-case{case}");
            // Every tenth case goes through a file, so the message must name the file too.
            let through_file = case % 10 == 0;
            let kind = check(&m, &label, through_file.then_some(file.as_path()));
            *failures_by_kind.entry(kind).or_default() += 1;
        }
    }
    let _ = std::fs::remove_file(&file);
    eprintln!(
        "{} URDF fuzz cases: {failures_by_kind:?}",
        per_robot * ROBOTS.len()
    );
}

#[test]
fn regression_corpus_replays_without_panic() {
    let dir = root().join("tests/data/fuzz_regressions");
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("urdf_fuzz");
    std::fs::create_dir_all(&tmp).unwrap();
    let tmp_file = tmp.join(format!("corpus-{}.urdf", std::process::id()));
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "urdf") {
            let text = std::fs::read_to_string(&p).unwrap();
            check(&text, &p.file_stem().unwrap().to_string_lossy(), None);
            check(
                &text,
                &p.file_stem().unwrap().to_string_lossy(),
                Some(&tmp_file),
            );
            n += 1;
        }
    }
    assert!(n > 0, "the corpus in {} is empty", dir.display());
}

#[test]
fn invalid_utf8_file_is_an_error_naming_the_file() {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("urdf_fuzz");
    std::fs::create_dir_all(&tmp).unwrap();
    let p = tmp.join("not-utf8.urdf");
    let mut bytes = std::fs::read(root().join("robots/two_link_planar.urdf")).unwrap();
    bytes[200] = 0xff;
    std::fs::write(&p, &bytes).unwrap();
    let e = Model::from_urdf_file(&p).unwrap_err().to_string();
    assert!(e.contains("not-utf8.urdf"), "{e}");
}
