//! The multibody model: an immutable kinematic tree built from URDF ([`Model`]) and the scratch
//! buffers the algorithms write into ([`Data`]).

mod data;
mod model;
mod reduce;
mod summary;
mod urdf;

pub use data::Data;
pub use model::{BodyPart, Frame, Joint, JointKind, JointLimits, Model};
pub use summary::{signless_zero, summary};
// The URDF parse every reader shares (textures without filename blanked, errors located).
#[cfg(feature = "animation")]
#[cfg(feature = "animation")]
pub(crate) use urdf::parse_robot;
