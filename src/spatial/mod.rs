//! Spatial algebra (Featherstone's 6-D vectors, in Pinocchio's conventions).
//!
//! Spatial vectors are ordered `[linear; angular]`. A [`Se3`] `aMb` maps coordinates of frame `b`
//! into frame `a`: `p_a = R p_b + t`. `act` moves a quantity from `b` to `a`, `act_inv` back.

mod body_coriolis;
mod force;
mod inertia;
mod motion;
mod origin_inertia;
mod se3;
pub mod trig;

pub use body_coriolis::BodyCoriolis;
pub use force::{Force, ForcePair};
pub use inertia::Inertia;
pub use motion::Motion;
pub use origin_inertia::OriginInertia;
pub use se3::Se3;

use nalgebra::{Matrix3, Vector3};
use wide::f64x2;

/// The skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Entries `i` and `i + 1` of a slice as one two-lane value (the kernels' loads).
#[inline(always)]
pub(crate) fn pair(s: &[f64], i: usize) -> f64x2 {
    f64x2::new([s[i], s[i + 1]])
}

/// `[f(0), f(1)]`, `[f(0), f(1), f(2)]` and `[f(0), .., f(8)]` written out: the two-lane
/// kernels build their lanes with these, because `std::array::from_fn` was left out of line
/// once a caller grew (crba on Panda: 5666 -> 6673 instructions per call).
#[inline(always)]
pub(crate) fn array2<T>(f: impl Fn(usize) -> T) -> [T; 2] {
    [f(0), f(1)]
}

#[inline(always)]
pub(crate) fn array3<T>(f: impl Fn(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

#[inline(always)]
pub(crate) fn array9<T>(f: impl Fn(usize) -> T) -> [T; 9] {
    [f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8)]
}
