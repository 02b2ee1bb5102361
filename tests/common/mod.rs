//! Shared helpers of the integration tests: robot paths, Pinocchio reference data, the binary
//! and scratch folders.
#![allow(dead_code)]

pub mod paper_two_link;

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use serde_json::Value;

pub fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

pub fn robot_path(name: &str) -> PathBuf {
    repo_path(&format!("robots/{name}.urdf"))
}

pub fn load_reference(name: &str) -> Value {
    let text = std::fs::read_to_string(repo_path(&format!("tests/data/{name}.json")))
        .expect("reference data present");
    serde_json::from_str(&text).expect("reference data is JSON")
}

pub fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(vector).collect();
    let (r, c) = (rows.len(), rows.first().map_or(0, |x| x.len()));
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

/// Largest deviation, absolute where |reference| <= 1 and relative above.
pub fn deviation(ours: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    assert_eq!(ours.shape(), reference.shape(), "shapes differ");
    ours.iter()
        .zip(reference.iter())
        .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
        .fold(0.0, f64::max)
}

pub fn dvec(x: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(x.len(), 1, x)
}

pub fn col(x: &DVector<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(x.len(), 1, x.as_slice())
}

/// A small deterministic generator (tests need no seeds from outside).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// The `k` crate, the tests' independent kinematics oracle, is built on nalgebra 0.30, not on
/// the nalgebra of iivs's API: its vectors and matrices cross over through slices, as a user on
/// another nalgebra version converts ours.
pub mod k_oracle {
    use nalgebra::{Matrix3, Vector3};

    pub fn vector3(v: &k::nalgebra::Vector3<f64>) -> Vector3<f64> {
        Vector3::from_column_slice(v.as_slice())
    }

    pub fn matrix3(m: &k::nalgebra::Matrix3<f64>) -> Matrix3<f64> {
        Matrix3::from_column_slice(m.as_slice())
    }

    /// World translation and rotation matrix of a k pose.
    pub fn pose(t: &k::nalgebra::Isometry3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        (
            vector3(&t.translation.vector),
            matrix3(t.rotation.to_rotation_matrix().matrix()),
        )
    }
}

/// The `iivs` binary of this build.
pub fn iivs() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_iivs"))
}

/// A fresh, empty folder `group/name` under the build's temporary directory.
pub fn scratch_dir(group: &str, name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sweep CSV's records without its `wall_seconds` column (the one column that differs between
/// two runs of the same sweep).
pub fn csv_without_wall(path: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let recs = iivs::sweep::csv::records(&text);
    let col = recs[0].iter().position(|c| c == "wall_seconds").unwrap();
    recs.into_iter()
        .map(|mut r| {
            r.remove(col);
            r
        })
        .collect()
}

/// A fixed pseudo-random walk (xorshift64 from `seed`): each call gives a number in [-0.5, 0.5),
/// so that a check does not depend on a special point and still repeats exactly.
pub fn centred_noise(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// The relative tolerance of [`summary_differences`]: where the arithmetic is the same, a
/// committed figure is reproduced to rounding.
pub const SUMMARY_RTOL: f64 = 1e-9;

/// Where the run summary `ours` and a committed one differ (numbers beyond [`SUMMARY_RTOL`]
/// relative, anything else at all), as "path: ours vs committed" lines appended to `out`; keys
/// named in `skip` are not compared.
pub fn summary_differences(
    path: &str,
    ours: &Value,
    committed: &Value,
    skip: &[&str],
    out: &mut Vec<String>,
) {
    match (ours, committed) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, vb) in b {
                if skip.contains(&k.as_str()) {
                    continue;
                }
                match a.get(k) {
                    Some(va) => summary_differences(&format!("{path}.{k}"), va, vb, skip, out),
                    None => out.push(format!("{path}.{k}: missing (committed {vb})")),
                }
            }
            for k in a.keys().filter(|k| !b.contains_key(*k)) {
                out.push(format!("{path}.{k}: not in the committed summary"));
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (va, vb)) in a.iter().zip(b).enumerate() {
                summary_differences(&format!("{path}[{i}]"), va, vb, skip, out);
            }
        }
        (Value::Number(a), Value::Number(b)) => {
            let (x, y) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            if !numbers_agree(x, y) {
                out.push(format!("{path}: {x:e} vs committed {y:e}"));
            }
        }
        (Value::String(a), Value::String(b)) if same_file(a, b) => {}
        _ if ours == committed => {}
        _ => out.push(format!("{path}: {ours} vs committed {committed}")),
    }
}

/// Two absolute paths to the same file of two checkouts (the summary's model file is named
/// with the checkout's path; its content is compared by the FNV-1a hash beside it).
fn same_file(a: &str, b: &str) -> bool {
    let (pa, pb) = (Path::new(a), Path::new(b));
    pa.is_absolute() && pb.is_absolute() && pa.file_name() == pb.file_name()
}

/// Two numbers equal, or within [`SUMMARY_RTOL`] of each other relative to the larger.
pub fn numbers_agree(x: f64, y: f64) -> bool {
    x == y || (x - y).abs() <= SUMMARY_RTOL * x.abs().max(y.abs())
}
