//! What a sweep varies: `KEY=RANGE` specifications parsed into grids and random draws, and the
//! runs they make, each a list of `--set` overrides. Run `k`'s values depend on the spec, the
//! seed and `k` only, never on the thread or the shard that runs it.

use serde::{Deserialize, Serialize};

/// How one scenario key varies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Range {
    /// `lo:hi:n`: n evenly spaced numbers from lo to hi, both included.
    Linspace { lo: f64, hi: f64, n: usize },
    /// `[v1, v2, ...]`: these TOML values (numbers, strings such as controller forms, arrays).
    List(Vec<String>),
    /// `uniform(a,b)`: a draw per run, uniform in [a, b).
    Uniform { lo: f64, hi: f64 },
    /// `loguniform(a,b)`: a draw per run, log-uniform in [a, b), 0 < a < b.
    LogUniform { lo: f64, hi: f64 },
}

/// One `--vary KEY=RANGE`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vary {
    pub key: String,
    pub range: Range,
}

/// Why a sweep specification was refused: about one `--vary` (`spec`), or about the sweep as a
/// whole (`spec` empty; the reason names its flags).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}{reason}", vary_prefix(.spec))]
pub struct SpecError {
    pub spec: String,
    pub reason: String,
}

/// The most runs a sweep may have.
pub const MAX_RUNS: usize = 10_000_000;

fn vary_prefix(spec: &str) -> String {
    if spec.is_empty() {
        String::new()
    } else {
        format!("--vary {spec}: ")
    }
}

fn err(spec: &str, reason: impl Into<String>) -> SpecError {
    SpecError {
        spec: spec.to_string(),
        reason: reason.into(),
    }
}

impl Vary {
    /// Parses `KEY=lo:hi:n`, `KEY=[v, ...]`, `KEY=uniform(a,b)` or `KEY=loguniform(a,b)`.
    pub fn parse(spec: &str) -> Result<Self, SpecError> {
        let (key, range) = spec
            .split_once('=')
            .ok_or_else(|| err(spec, "expected KEY=RANGE"))?;
        let (key, range) = (key.trim(), range.trim());
        check_key(key).map_err(|e| err(spec, e))?;
        let range = parse_range(spec, range)?;
        range.check().map_err(|e| err(spec, e))?;
        Ok(Self {
            key: key.to_string(),
            range,
        })
    }

    /// Whether the key is drawn at random per run.
    pub fn is_random(&self) -> bool {
        matches!(self.range, Range::Uniform { .. } | Range::LogUniform { .. })
    }

    /// The number of grid points (1 for a random key).
    pub fn grid_len(&self) -> usize {
        match &self.range {
            Range::Linspace { n, .. } => *n,
            Range::List(v) => v.len(),
            _ => 1,
        }
    }
}

impl Range {
    /// Checks a range however it was made (parsed from `--vary`, or read from a `sweep.json`):
    /// finite bounds whose width (and, for loguniform, ratio) is finite too, lo < hi (lo = hi
    /// for a one-point grid), 1 <= n <= [`MAX_RUNS`], a list that is not empty and whose items
    /// are TOML values.
    pub fn check(&self) -> Result<(), String> {
        let finite = |lo: f64, hi: f64| {
            if !(lo.is_finite() && hi.is_finite()) {
                Err("lo and hi must be finite numbers".to_string())
            } else if !(hi - lo).is_finite() {
                Err(format!(
                    "the width hi - lo = {hi:e} - ({lo:e}) overflows f64: narrow the range"
                ))
            } else {
                Ok(())
            }
        };
        match self {
            Range::Linspace { lo, hi, n } => {
                finite(*lo, *hi)?;
                if *n == 0 || (*n == 1 && lo != hi) {
                    return Err("n of lo:hi:n must be at least 2 (or 1 with lo = hi)".into());
                }
                if *n > MAX_RUNS {
                    return Err(format!("n = {n} is more than {MAX_RUNS} points"));
                }
                Ok(())
            }
            Range::Uniform { lo, hi } | Range::LogUniform { lo, hi } => {
                finite(*lo, *hi)?;
                if lo >= hi {
                    return Err("needs lo < hi".into());
                }
                if matches!(self, Range::LogUniform { .. }) {
                    if *lo <= 0.0 {
                        return Err("loguniform needs 0 < lo".into());
                    }
                    if !(hi / lo).ln().is_finite() {
                        return Err(format!("the ratio hi / lo = {hi:e} / {lo:e} overflows f64"));
                    }
                }
                Ok(())
            }
            Range::List(items) => {
                if items.is_empty() {
                    return Err("the list is empty".into());
                }
                match items
                    .iter()
                    .find(|v| toml::from_str::<toml::Value>(&format!("v = {v}")).is_err())
                {
                    Some(v) => Err(format!("the list item {v:?} is not a TOML value")),
                    None => Ok(()),
                }
            }
        }
    }
}

/// A key as `--vary` and a `sweep.json` must give it: dotted, no empty part.
fn check_key(key: &str) -> Result<(), String> {
    if key.is_empty() || !key.split('.').all(|p| !p.is_empty()) {
        return Err("the key is a dotted scenario key such as camera.phi".into());
    }
    Ok(())
}

fn numbers(spec: &str, args: &str) -> Result<(f64, f64), SpecError> {
    let parts: Vec<&str> = args.split(',').map(str::trim).collect();
    let num = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| err(spec, format!("'{s}' is not a finite number")))
    };
    match parts.as_slice() {
        [a, b] => Ok((num(a)?, num(b)?)),
        _ => Err(err(spec, "takes two numbers, (lo, hi)")),
    }
}

fn parse_range(spec: &str, r: &str) -> Result<Range, SpecError> {
    let call = |name: &str| {
        r.strip_prefix(name)
            .and_then(|x| x.trim().strip_prefix('('))
            .and_then(|x| x.strip_suffix(')'))
    };
    if let Some(args) = call("loguniform") {
        let (lo, hi) = numbers(spec, args)?;
        return Ok(Range::LogUniform { lo, hi });
    }
    if let Some(args) = call("uniform") {
        let (lo, hi) = numbers(spec, args)?;
        return Ok(Range::Uniform { lo, hi });
    }
    if r.starts_with('[') {
        let value: toml::Value = toml::from_str(&format!("v = {r}"))
            .map_err(|e| err(spec, format!("not a TOML list: {e}")))?;
        let items = value["v"].as_array().cloned().unwrap_or_default();
        return Ok(Range::List(items.iter().map(|v| v.to_string()).collect()));
    }
    let parts: Vec<&str> = r.split(':').map(str::trim).collect();
    if let [lo, hi, n] = parts.as_slice() {
        let num = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
        let (Some(lo), Some(hi)) = (num(lo), num(hi)) else {
            return Err(err(spec, "lo and hi of lo:hi:n must be finite numbers"));
        };
        let n: usize = n
            .parse()
            .map_err(|_| err(spec, "n of lo:hi:n must be a whole number"))?;
        return Ok(Range::Linspace { lo, hi, n });
    }
    Err(err(
        spec,
        "expected lo:hi:n, [v1, v2, ...], uniform(lo, hi) or loguniform(lo, hi)",
    ))
}

/// A sweep: the keys it varies and how many random samples per grid point. Read from a file
/// (`sweep.json`), it goes through the checks of [`SweepSpec::new`] and [`Range::check`], as
/// the command line's spec does: a spec that could not be given on the command line is refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "UncheckedSpec")]
pub struct SweepSpec {
    pub vary: Vec<Vary>,
    /// Runs per grid point (the random keys are drawn anew for each).
    pub samples: usize,
    pub seed: u64,
}

/// A [`SweepSpec`] as a file gives it, before its checks.
#[derive(Deserialize)]
struct UncheckedSpec {
    vary: Vec<Vary>,
    samples: usize,
    seed: u64,
}

impl TryFrom<UncheckedSpec> for SweepSpec {
    type Error = String;
    fn try_from(u: UncheckedSpec) -> Result<Self, String> {
        for v in &u.vary {
            check_key(&v.key)
                .and_then(|()| v.range.check())
                .map_err(|e| format!("vary {}: {e}", v.key))?;
        }
        SweepSpec::new(u.vary, u.samples, u.seed).map_err(|e| e.to_string())
    }
}

/// splitmix64: a fixed, portable generator (the same numbers on every machine and version).
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A full-precision number as a TOML value (never `inf` or an integer where a float is meant).
fn toml_number(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

impl SweepSpec {
    /// Checks the spec: at least one key, no key twice, samples >= 1, at most [`MAX_RUNS`].
    pub fn new(vary: Vec<Vary>, samples: usize, seed: u64) -> Result<Self, SpecError> {
        if vary.is_empty() {
            return Err(err("", "give at least one --vary KEY=RANGE"));
        }
        for (i, v) in vary.iter().enumerate() {
            if vary[..i].iter().any(|w| w.key == v.key) {
                return Err(err(&v.key, "the key is varied twice"));
            }
        }
        if samples == 0 {
            return Err(err("", "--samples must be at least 1"));
        }
        let spec = Self {
            vary,
            samples,
            seed,
        };
        let runs = spec
            .vary
            .iter()
            .try_fold(samples, |n, v| n.checked_mul(v.grid_len()));
        match runs {
            Some(n) if n <= MAX_RUNS => Ok(spec),
            _ => Err(err(
                "",
                format!("the --vary grid points times --samples make more than {MAX_RUNS} runs"),
            )),
        }
    }

    /// The number of runs: the grid points times the samples.
    pub fn runs(&self) -> usize {
        self.vary.iter().map(Vary::grid_len).product::<usize>() * self.samples
    }

    /// The keys with two or more grid points.
    pub fn grid_keys(&self) -> Vec<&Vary> {
        self.vary
            .iter()
            .filter(|v| !v.is_random() && v.grid_len() > 1)
            .collect()
    }

    /// Run `k`'s value of each key, as TOML text: grid keys by k's position in the grid (the
    /// first key varies slowest), random keys drawn from (seed, k).
    pub fn values(&self, k: usize) -> Vec<String> {
        let mut grid_index = k / self.samples;
        let mut state = self.seed ^ (k as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let mut out = vec![String::new(); self.vary.len()];
        for (i, v) in self.vary.iter().enumerate().rev() {
            if let Range::Linspace { .. } | Range::List(_) = v.range {
                let n = v.grid_len();
                let j = grid_index % n;
                grid_index /= n;
                out[i] = match &v.range {
                    Range::Linspace { lo, hi, n } if *n > 1 => {
                        toml_number(lo + (hi - lo) * j as f64 / (*n - 1) as f64)
                    }
                    Range::Linspace { lo, .. } => toml_number(*lo),
                    Range::List(items) => items[j].clone(),
                    _ => unreachable!(),
                };
            }
        }
        for (i, v) in self.vary.iter().enumerate() {
            let u = (splitmix(&mut state) >> 11) as f64 / (1u64 << 53) as f64;
            out[i] = match v.range {
                Range::Uniform { lo, hi } => toml_number(lo + (hi - lo) * u),
                Range::LogUniform { lo, hi } => toml_number((lo.ln() + (hi / lo).ln() * u).exp()),
                _ => continue,
            };
        }
        out
    }

    /// Run `k`'s overrides, `KEY=VALUE` as `--set` takes them.
    pub fn sets(&self, k: usize) -> Vec<String> {
        self.vary
            .iter()
            .zip(self.values(k))
            .map(|(v, x)| format!("{}={x}", v.key))
            .collect()
    }
}

/// `--shard I/N`: the I-th (1-based) of N contiguous, disjoint blocks of the runs, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The most shards a sweep can be split into (a Slurm array's size is capped lower by default).
pub const MAX_SHARDS: usize = 1_000_000;

impl Shard {
    /// Parses `I/N` with 1 <= I <= N <= [`MAX_SHARDS`].
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad =
            || format!("--shard {s}: expected I/N with 1 <= I <= N <= {MAX_SHARDS}, e.g. 3/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count || count > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The whole sweep.
    pub fn whole() -> Self {
        Self { index: 1, count: 1 }
    }

    /// The run indices of this shard out of `runs`.
    pub fn runs(&self, runs: usize) -> std::ops::Range<usize> {
        let at = |i: usize| ((runs as u128 * i as u128) / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_and_bad_ones_say_why() {
        let v = Vary::parse("camera.phi=-1.5:1.5:31").unwrap();
        assert_eq!(
            v.range,
            Range::Linspace {
                lo: -1.5,
                hi: 1.5,
                n: 31
            }
        );
        let v = Vary::parse("servo.form=[\"cascade\", \"fixed\"]").unwrap();
        assert_eq!(
            v.range,
            Range::List(vec!["\"cascade\"".into(), "\"fixed\"".into()])
        );
        assert!(Vary::parse("camera.h=uniform(0.2, 2.0)")
            .unwrap()
            .is_random());
        for bad in [
            "camera.h",
            "=1:2:3",
            "camera.h=2:1:1",
            "camera.h=uniform(2,1)",
            "camera.h=loguniform(0,1)",
            "camera.h=1:2:x",
            "camera.h=[]",
            "camera.h=normal(0,1)",
            "camera.h=uniform(-1e308,1e308)",
            "camera.h=-1e308:1e308:3",
            "camera.h=loguniform(1e-300,1e300)",
        ] {
            assert!(Vary::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn grid_values_are_row_major_and_draws_depend_on_seed_and_run_only() {
        let spec = SweepSpec::new(
            vec![
                Vary::parse("a=0:1:3").unwrap(),
                Vary::parse("b=[10, 20]").unwrap(),
                Vary::parse("c=uniform(0,1)").unwrap(),
            ],
            2,
            7,
        )
        .unwrap();
        assert_eq!(spec.runs(), 12);
        assert_eq!(spec.values(0)[..2], ["0.0".to_string(), "10".into()]);
        assert_eq!(spec.values(3)[..2], ["0.0".to_string(), "20".into()]);
        assert_eq!(spec.values(11)[..2], ["1.0".to_string(), "20".into()]);
        let draws: Vec<f64> = (0..12)
            .map(|k| spec.values(k)[2].parse().unwrap())
            .collect();
        assert!(draws.iter().all(|u| (0.0..1.0).contains(u)));
        // Every run's draw differs, and a second spec with the same seed repeats them.
        let mut sorted = draws.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.dedup();
        assert_eq!(sorted.len(), 12);
        assert_eq!(spec.clone().values(5), spec.values(5));
        let other = SweepSpec {
            seed: 8,
            ..spec.clone()
        };
        assert_ne!(other.values(5)[2], spec.values(5)[2]);
    }

    #[test]
    fn shards_are_disjoint_contiguous_and_cover_the_runs() {
        for runs in [0, 1, 7, 40, 1001] {
            for count in 1..=9 {
                let mut next = 0;
                for index in 1..=count {
                    let r = Shard { index, count }.runs(runs);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, runs);
            }
        }
        assert!(Shard::parse("0/4").is_err() && Shard::parse("5/4").is_err());
        assert!(Shard::parse("1/1000001").is_err() && Shard::parse("1/1000000").is_ok());
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
    }

    /// A spec read from a file is checked as the command line's is (issue 31, item 6: a
    /// sweep.json with "vary": [] made sweep-merge panic).
    #[test]
    fn a_spec_read_from_a_file_is_checked_as_one_given_on_the_command_line() {
        let good = r#"{"vary":[{"key":"camera.h","range":{"uniform":{"lo":0.5,"hi":2.0}}}],"samples":2,"seed":1}"#;
        let spec: SweepSpec = serde_json::from_str(good).unwrap();
        assert_eq!(spec.runs(), 2);
        for (bad, why) in [
            (r#"{"vary":[],"samples":1,"seed":1}"#, "at least one --vary"),
            (
                r#"{"vary":[{"key":"a","range":{"list":[]}}],"samples":1,"seed":1}"#,
                "empty",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"linspace":{"lo":0,"hi":1,"n":0}}}],"samples":1,"seed":1}"#,
                "at least 2",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"uniform":{"lo":-1e308,"hi":1e308}}}],"samples":1,"seed":1}"#,
                "overflows",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"uniform":{"lo":2,"hi":1}}}],"samples":1,"seed":1}"#,
                "lo < hi",
            ),
            (
                r#"{"vary":[{"key":"","range":{"list":["1"]}}],"samples":1,"seed":1}"#,
                "dotted",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"list":["= ["]}}],"samples":1,"seed":1}"#,
                "TOML value",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"list":["1"]}}],"samples":0,"seed":1}"#,
                "--samples",
            ),
            (
                r#"{"vary":[{"key":"a","range":{"linspace":{"lo":0,"hi":1,"n":10000}}},{"key":"b","range":{"linspace":{"lo":0,"hi":1,"n":10000}}}],"samples":1,"seed":1}"#,
                "more than",
            ),
        ] {
            let e = serde_json::from_str::<SweepSpec>(bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
