//! Timing of the dynamics algorithms behind `iivs bench` (a harness of the CLI, not part of the
//! library's API; `benches/dynamics.rs` includes this file for its states reader).
//!
//! [`bench()`] times each operation over a fixed set of states cycled through (1000 random states
//! from a fixed seed, or the rows of a states CSV shared with the Pinocchio benchmark in
//! `benches/pinocchio/`), after a warm-up, and reports the median time per call over several
//! repetitions. `cli/bench.rs` only parses arguments and prints the [`BenchReport`].

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use iivs::algorithms::{self, ReferenceFrame};
use iivs::multibody::{Data, Model};

/// One state the benchmark cycles through; every vector has `model.nv()` entries.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchState {
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub tau: Vec<f64>,
}

/// Median nanoseconds per call of each timed operation (`None`: not timed, left out of the JSON).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct NsPerCall {
    /// Joint placements (`forward_kinematics`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fk: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rnea: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crba: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nle: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coriolis: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aba: Option<f64>,
    /// One frame's Jacobian, LOCAL_WORLD_ALIGNED.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame_jacobian: Option<f64>,
    /// The same frame's Jacobian time derivative (and the Jacobian), LOCAL_WORLD_ALIGNED.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jacobian_dot: Option<f64>,
}

/// What `iivs bench` prints: `{"urdf": ..., "nv": N, "ns_per_call": {...}, "cpu": {...}}`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BenchReport {
    pub urdf: String,
    pub nv: usize,
    pub ns_per_call: NsPerCall,
    /// The fastest repetition of each operation: on a shared machine, whose interference only
    /// ever slows a repetition down, the steadier figure.
    pub ns_per_call_min: NsPerCall,
    /// The machine the timings were taken on.
    pub cpu: CpuInfo,
}

/// The CPU a benchmark ran on (from `/proc/cpuinfo`, first processor), and the SIMD extensions
/// the binary itself was compiled for (the plain release build: `sse2` only on x86-64).
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct CpuInfo {
    /// `model name` (empty where `/proc/cpuinfo` is not available).
    pub model: String,
    /// `flags`, as listed.
    pub flags: Vec<String>,
    /// The SIMD flags among them (sse*, ssse3, avx*, fma, ...), for a quick look.
    pub simd: Vec<String>,
    /// The SIMD target features enabled at compile time.
    pub compiled_for: Vec<String>,
}

/// Whether a `/proc/cpuinfo` flag names a SIMD extension.
fn is_simd_flag(flag: &str) -> bool {
    ["sse", "ssse3", "avx", "fma", "neon", "asimd", "sve"]
        .iter()
        .any(|p| flag.starts_with(p))
}

/// [`CpuInfo`] from the text of `/proc/cpuinfo` (the first processor's block).
pub fn parse_cpuinfo(text: &str) -> CpuInfo {
    let field = |name: &str| {
        text.lines()
            .take_while(|l| !l.trim().is_empty())
            .find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == name).then(|| v.trim().to_string())
            })
    };
    let flags: Vec<String> = field("flags")
        .or_else(|| field("Features"))
        .unwrap_or_default()
        .split_whitespace()
        .map(str::to_string)
        .collect();
    CpuInfo {
        model: field("model name").unwrap_or_default(),
        simd: flags.iter().filter(|f| is_simd_flag(f)).cloned().collect(),
        flags,
        compiled_for: compiled_simd(),
    }
}

/// The CPU this process runs on.
pub fn cpu_info() -> CpuInfo {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    parse_cpuinfo(&text)
}

fn compiled_simd() -> Vec<String> {
    let features = [
        ("sse2", cfg!(target_feature = "sse2")),
        ("sse4.1", cfg!(target_feature = "sse4.1")),
        ("avx", cfg!(target_feature = "avx")),
        ("avx2", cfg!(target_feature = "avx2")),
        ("fma", cfg!(target_feature = "fma")),
        ("avx512f", cfg!(target_feature = "avx512f")),
        ("neon", cfg!(target_feature = "neon")),
    ];
    features
        .iter()
        .filter(|(_, on)| *on)
        .map(|(name, _)| name.to_string())
        .collect()
}

/// How long and how often to time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchOptions {
    /// Calls per timed repetition (the states are cycled through).
    pub iters: usize,
    /// Timed repetitions per operation; the report gives their median.
    pub repetitions: usize,
}

/// The names of the timed operations, in report order.
pub const OPERATIONS: [&str; 9] = [
    "fk",
    "rnea",
    "crba",
    "nle",
    "gravity",
    "coriolis",
    "aba",
    "frame_jacobian",
    "jacobian_dot",
];

/// The most calls per timed repetition `iivs bench --iters` takes (50 times the default).
pub const MAX_ITERS: usize = 1_000_000;
/// The most timed repetitions `iivs bench --reps` takes.
pub const MAX_REPETITIONS: usize = 1_000;

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            iters: 20_000,
            repetitions: 15,
        }
    }
}

/// Number of random states, and their seed, when no states file is given.
pub const RANDOM_STATES: usize = 1000;
pub const RANDOM_SEED: u64 = 7;

/// `n` random states: q uniform within the joint limits (within [-pi, pi] where a limit is
/// infinite or wider), v, a and tau uniform in [-1, 1].
pub fn random_states(model: &Model, n: usize, seed: u64) -> Vec<BenchState> {
    let mut rng = SmallRng::seed_from_u64(seed);
    let nv = model.nv();
    let pi = std::f64::consts::PI;
    (0..n)
        .map(|_| {
            let q = model
                .joints
                .iter()
                .map(|j| {
                    let lo = j.limits.lower.max(-pi);
                    let hi = j.limits.upper.min(pi);
                    if hi > lo {
                        rng.gen_range(lo..hi)
                    } else {
                        lo
                    }
                })
                .collect();
            let unit = |rng: &mut SmallRng| -> Vec<f64> {
                (0..nv).map(|_| rng.gen_range(-1.0..1.0)).collect()
            };
            let v = unit(&mut rng);
            let a = unit(&mut rng);
            let tau = unit(&mut rng);
            BenchState { q, v, a, tau }
        })
        .collect()
}

/// Reads a states CSV: a header `q_<joint>,..., v_<joint>,..., a_<joint>,..., tau_<joint>,...`
/// (any joint order; columns are matched to the model's joints by name), then one state per row.
pub fn read_states(model: &Model, path: &Path) -> Result<Vec<BenchState>, String> {
    let text = iivs::files::read_text_limited(path, iivs::files::MAX_INPUT_BYTES)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse_states(model, &text).map_err(|e| format!("{}: {e}", path.display()))
}

/// [`read_states`] on the text of the file.
pub fn parse_states(model: &Model, text: &str) -> Result<Vec<BenchState>, String> {
    let nv = model.nv();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().ok_or("empty states file")?;
    // For each column: (which vector, our joint index).
    let mut columns = Vec::new();
    let mut seen = vec![[false; 4]; nv];
    for name in header.split(',').map(str::trim) {
        let (which, joint) = ["q_", "v_", "a_", "tau_"]
            .iter()
            .enumerate()
            .find_map(|(w, p)| name.strip_prefix(p).map(|j| (w, j)))
            .ok_or_else(|| format!("column '{name}' is not q_, v_, a_ or tau_<joint>"))?;
        let id = model
            .joint_id(joint)
            .ok_or_else(|| format!("column '{name}': the model has no joint '{joint}'"))?;
        if seen[id][which] {
            return Err(format!("column '{name}' appears twice"));
        }
        seen[id][which] = true;
        columns.push((which, id));
    }
    if let Some(id) = seen.iter().position(|s| s.iter().any(|x| !x)) {
        return Err(format!(
            "joint '{}' lacks one of its q_, v_, a_, tau_ columns",
            model.joints[id].name
        ));
    }
    let mut states = Vec::new();
    for (row, line) in lines.enumerate() {
        let mut s = BenchState {
            q: vec![0.0; nv],
            v: vec![0.0; nv],
            a: vec![0.0; nv],
            tau: vec![0.0; nv],
        };
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != columns.len() {
            return Err(format!(
                "row {}: {} cells, the header has {}",
                row + 1,
                cells.len(),
                columns.len()
            ));
        }
        for (cell, &(which, id)) in cells.iter().zip(&columns) {
            let x: f64 = cell
                .trim()
                .parse()
                .map_err(|_| format!("row {}: '{cell}' is not a number", row + 1))?;
            if !x.is_finite() {
                return Err(format!("row {}: non-finite value", row + 1));
            }
            [&mut s.q, &mut s.v, &mut s.a, &mut s.tau][which][id] = x;
        }
        states.push(s);
    }
    if states.is_empty() {
        return Err("no states".into());
    }
    Ok(states)
}

/// Median ns per call of `f` over the states, cycled through: one warm-up pass of
/// `opts.iters` calls, then `opts.repetitions` timed passes.
// Never inlined, so that benches/callgrind.sh can count the instructions of the timing loops.
#[inline(never)]
fn time_op(
    only: Option<&[String]>,
    name: &str,
    states: &[BenchState],
    opts: &BenchOptions,
    data: &mut Data,
    mut f: impl FnMut(&mut Data, &BenchState),
) -> Option<[f64; 2]> {
    if only.is_some_and(|o| !o.iter().any(|x| x == name)) {
        return None;
    }
    let iters = opts.iters.max(1);
    let mut run = |data: &mut Data| {
        let mut k = 0;
        let t0 = Instant::now();
        for _ in 0..iters {
            f(black_box(&mut *data), black_box(&states[k]));
            k += 1;
            if k == states.len() {
                k = 0;
            }
        }
        t0.elapsed().as_secs_f64() * 1e9 / iters as f64
    };
    run(data);
    let mut per_call: Vec<f64> = (0..opts.repetitions.max(1)).map(|_| run(data)).collect();
    per_call.sort_by(f64::total_cmp);
    let tenth = |ns: f64| (ns * 10.0).round() / 10.0;
    Some([tenth(per_call[per_call.len() / 2]), tenth(per_call[0])])
}

/// The operations named in `only` exist, there are states, and `frame` is one of the model's.
fn check_inputs(
    model: &Model,
    frame: usize,
    states: &[BenchState],
    only: Option<&[String]>,
) -> Result<(), String> {
    if let Some(name) = only
        .into_iter()
        .flatten()
        .find(|n| !OPERATIONS.contains(&n.as_str()))
    {
        return Err(format!(
            "unknown operation '{name}' (one of {OPERATIONS:?})"
        ));
    }
    if states.is_empty() {
        return Err("no states to time".into());
    }
    if frame >= model.frames.len() {
        return Err(format!("frame index {frame} is out of range"));
    }
    Ok(())
}

/// Times every operation on `model` over `states` (only those named in `only`, if given);
/// `frame` is the frame of the Jacobians.
pub fn bench(
    model: &Model,
    urdf: &str,
    frame: usize,
    states: &[BenchState],
    opts: &BenchOptions,
    only: Option<&[String]>,
) -> Result<BenchReport, String> {
    check_inputs(model, frame, states, only)?;
    let mut data = Data::new(model);
    // Check once that every call succeeds, so the timed loops may ignore the results.
    let s = &states[0];
    algorithms::rnea(model, &mut data, &s.q, &s.v, &s.a).map_err(|e| e.to_string())?;
    algorithms::aba(model, &mut data, &s.q, &s.v, &s.tau).map_err(|e| e.to_string())?;
    let lwa = ReferenceFrame::LocalWorldAligned;
    let d = &mut data;
    let timed = [
        time_op(only, "fk", states, opts, d, |d, s| {
            let _ = algorithms::forward_kinematics(model, d, &s.q);
        }),
        time_op(only, "rnea", states, opts, d, |d, s| {
            let _ = black_box(algorithms::rnea(model, d, &s.q, &s.v, &s.a).is_ok());
        }),
        time_op(only, "crba", states, opts, d, |d, s| {
            let _ = black_box(algorithms::crba(model, d, &s.q).is_ok());
        }),
        time_op(only, "nle", states, opts, d, |d, s| {
            let _ = black_box(algorithms::nonlinear_effects(model, d, &s.q, &s.v).is_ok());
        }),
        time_op(only, "gravity", states, opts, d, |d, s| {
            let _ = black_box(algorithms::generalized_gravity(model, d, &s.q).is_ok());
        }),
        time_op(only, "coriolis", states, opts, d, |d, s| {
            let _ = black_box(algorithms::coriolis_matrix(model, d, &s.q, &s.v).is_ok());
        }),
        time_op(only, "aba", states, opts, d, |d, s| {
            let _ = black_box(algorithms::aba(model, d, &s.q, &s.v, &s.tau).is_ok());
        }),
        time_op(only, "frame_jacobian", states, opts, d, |d, s| {
            let _ = black_box(algorithms::frame_jacobian(model, d, &s.q, frame, lwa).is_ok());
        }),
        time_op(only, "jacobian_dot", states, opts, d, |d, s| {
            let r = algorithms::frame_jacobian_time_variation(model, d, &s.q, &s.v, frame, lwa);
            let _ = black_box(r.is_ok());
        }),
    ];
    let pick = |k: usize| {
        let at = |op: usize| timed[op].map(|t| t[k]);
        NsPerCall {
            fk: at(0),
            rnea: at(1),
            crba: at(2),
            nle: at(3),
            gravity: at(4),
            coriolis: at(5),
            aba: at(6),
            frame_jacobian: at(7),
            jacobian_dot: at(8),
        }
    };
    Ok(BenchReport {
        urdf: urdf.to_string(),
        nv: model.nv(),
        ns_per_call: pick(0),
        ns_per_call_min: pick(1),
        cpu: cpu_info(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5.urdf")).unwrap()
    }

    #[test]
    fn random_states_are_reproducible_and_within_limits() {
        let m = model();
        let a = random_states(&m, 10, RANDOM_SEED);
        assert_eq!(a, random_states(&m, 10, RANDOM_SEED));
        for s in &a {
            for (j, q) in m.joints.iter().zip(&s.q) {
                assert!(*q >= j.limits.lower && *q <= j.limits.upper);
            }
        }
    }

    #[test]
    fn states_file_columns_are_matched_by_name() {
        let m = model();
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/benches/pinocchio/states_ur5.csv"
        );
        let states = read_states(&m, Path::new(path)).unwrap();
        assert_eq!(states.len(), 1000);
        assert!(parse_states(&m, "q_nope\n1\n").is_err());
    }

    #[test]
    fn cpuinfo_gives_model_and_flags() {
        let text = "processor\t: 0\nmodel name\t: Intel(R) Xeon(R) CPU @ 2.60GHz\n\
                    flags\t\t: fpu sse sse2 ssse3 fma avx avx2 avx512f bmi2\n\nprocessor\t: 1\n\
                    model name\t: other\n";
        let cpu = parse_cpuinfo(text);
        assert_eq!(cpu.model, "Intel(R) Xeon(R) CPU @ 2.60GHz");
        assert_eq!(cpu.flags.len(), 9);
        assert_eq!(
            cpu.simd,
            ["sse", "sse2", "ssse3", "fma", "avx", "avx2", "avx512f"]
        );
        assert_eq!(
            parse_cpuinfo(""),
            CpuInfo {
                compiled_for: compiled_simd(),
                ..CpuInfo::default()
            }
        );
    }

    #[test]
    fn report_has_every_operation() {
        let m = model();
        let states = random_states(&m, 3, 1);
        let opts = BenchOptions {
            iters: 3,
            repetitions: 1,
        };
        let r = bench(&m, "ur5.urdf", m.default_end_frame(), &states, &opts, None).unwrap();
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["nv"], 6);
        assert_eq!(json["ns_per_call"].as_object().unwrap().len(), 9);
        assert!(json["cpu"]["flags"].is_array() && json["cpu"]["model"].is_string());
        let only = ["crba".to_string()];
        let r = bench(&m, "", 0, &states, &opts, Some(&only)).unwrap();
        assert!(r.ns_per_call.crba.is_some() && r.ns_per_call.rnea.is_none());
    }
}
