//! The `[plant]` section: what the simulated plant has beyond its URDF (joint friction and
//! rotor armature per active joint), which no URDF lists and the nominal model does not know.

use serde::{Deserialize, Serialize};

use super::{invalid, non_negative, positive, Scenario, ScenarioError};

/// Joint friction and armature of the plant's active joints (`[plant]`), in the task's order
/// (root first). Friction torque tau_f = b qd + c tanh(qd / v_c) opposes the motion; armature a
/// adds diag(a) to the joint-space inertia M.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Viscous friction b per active joint (N m s/rad, or N s/m for a prismatic joint).
    #[serde(default)]
    pub viscous: [f64; 2],
    /// Coulomb friction c per active joint (N m, or N).
    #[serde(default)]
    pub coulomb: [f64; 2],
    /// v_c of the smooth Coulomb model c tanh(qd / v_c) (rad/s): the velocity below which the
    /// friction is no longer its full value.
    #[serde(default = "default_coulomb_velocity")]
    pub coulomb_velocity: f64,
    /// Rotor armature (reflected rotor inertia) per active joint (kg m^2), added to M.
    #[serde(default)]
    pub armature: [f64; 2],
}

fn default_coulomb_velocity() -> f64 {
    0.01
}

impl Default for PlantSection {
    fn default() -> Self {
        Self {
            viscous: [0.0; 2],
            coulomb: [0.0; 2],
            coulomb_velocity: default_coulomb_velocity(),
            armature: [0.0; 2],
        }
    }
}

impl PlantSection {
    /// Whether the plant is its URDF alone.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Range checks, each naming its key.
    pub(crate) fn validate(&self, s: &Scenario) -> Result<(), ScenarioError> {
        for i in 0..2 {
            non_negative(&format!("plant.viscous[{i}]"), self.viscous[i])?;
            non_negative(&format!("plant.coulomb[{i}]"), self.coulomb[i])?;
            non_negative(&format!("plant.armature[{i}]"), self.armature[i])?;
        }
        positive("plant.coulomb_velocity", self.coulomb_velocity)?;
        if s.experiment.is_some() && !self.is_empty() {
            return Err(invalid(
                "plant",
                "the [experiment] drives its own plant (its rotor inertia is \
                 experiment.rotor_inertia); [plant] applies to the continuous and sampled modes",
            ));
        }
        Ok(())
    }
}
