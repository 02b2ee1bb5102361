//! The camera model of the paper: a fixed, uncalibrated camera whose image plane is parallel to the
//! task plane, so that image and workspace coordinates are related by the affine map (1).

mod camera;

pub(crate) use camera::singular_for_its_scale;
pub use camera::{Camera, VisionError};
