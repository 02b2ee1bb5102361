//! `robust.law` and `[robust.adaptive]`: the cascade's inner law, the sliding-mode law (31)
//! of the paper or the Slotine-Li adaptive law (`control::adaptive_law`, docs/adaptive.md).

use nalgebra::{DVector, Vector2};
use serde::{Deserialize, Serialize};

use super::{invalid, positive, ScenarioError};
use crate::control::adaptive_law::{
    AdaptiveError, AdaptiveGains, AdaptiveLaw, Projection, RobustTerm, TaskRegressor,
};

choice! {
    /// `robust.law`: the cascade's inner law.
    InnerLawChoice {
        /// The robust sliding-mode law (31)/(69) with rho of `[robust.rho]` (the paper's).
        #[default]
        SlidingMode = "sliding_mode",
        /// The Slotine-Li adaptive law on the base parameters of the nominal URDF, with
        /// `robust.k_d` and the gains of `[robust.adaptive]` (`robust.smoothing`, `nominal`,
        /// `epsilon` and `[robust.rho]` are not used).
        Adaptive = "adaptive",
    } default SlidingMode
}

choice! {
    /// `robust.adaptive.projection`: the projection of the adaptation.
    ProjectionChoice {
        /// None.
        #[default]
        None = "none",
        /// A box around the nominal URDF's base parameters (`box_scale`, `box_floor`).
        Box = "box",
    } default None
}

/// Gamma of the adaptation: one number for every base parameter, or one per parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AdaptiveGamma {
    /// Gamma = g I.
    Scalar(f64),
    /// Gamma = diag(g), one entry per base parameter (in `adaptive.names` of the summary).
    Diagonal(Vec<f64>),
}

/// `[robust.adaptive]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSection {
    /// Gamma of dpi-hat/dt = -Gamma Y_task^T s (diagonal; default 1).
    #[serde(default = "default_gamma")]
    pub gamma: AdaptiveGamma,
    /// "none" or "box".
    #[serde(default)]
    pub projection: ProjectionChoice,
    /// The box holds every plant whose bodies are the URDF's scaled by a factor in
    /// \[box_scale\[0\], box_scale\[1\]\] (each base parameter between those multiples of its
    /// nominal value), widened by `box_floor` on each side. Must contain 1 (the start).
    #[serde(default = "default_box_scale")]
    pub box_scale: [f64; 2],
    /// The box's widening (in each parameter's unit; default 1e-3).
    #[serde(default = "default_box_floor")]
    pub box_floor: f64,
    /// Gain of the robust term -k_r s / (|s| + epsilon) for what the regressor does not model
    /// (0, the default: none).
    #[serde(default)]
    pub k_r: f64,
    /// Its boundary layer (default 1e-2).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
}

fn default_gamma() -> AdaptiveGamma {
    AdaptiveGamma::Scalar(1.0)
}

fn default_box_scale() -> [f64; 2] {
    [0.25, 4.0]
}

fn default_box_floor() -> f64 {
    1e-3
}

fn default_epsilon() -> f64 {
    1e-2
}

impl Default for AdaptiveSection {
    fn default() -> Self {
        Self {
            gamma: default_gamma(),
            projection: ProjectionChoice::default(),
            box_scale: default_box_scale(),
            box_floor: default_box_floor(),
            k_r: 0.0,
            epsilon: default_epsilon(),
        }
    }
}

impl AdaptiveSection {
    /// Positive gains, a box around the start; the length of a Gamma list is checked
    /// against the task's base parameters when the law is built.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match &self.gamma {
            AdaptiveGamma::Scalar(g) => positive("robust.adaptive.gamma", *g)?,
            AdaptiveGamma::Diagonal(v) => {
                for (i, g) in v.iter().enumerate() {
                    positive(&format!("robust.adaptive.gamma[{i}]"), *g)?;
                }
            }
        }
        let [lo, hi] = self.box_scale;
        if !(lo > 0.0 && lo <= 1.0 && hi >= 1.0 && hi.is_finite()) {
            return Err(invalid(
                "robust.adaptive.box_scale",
                format!("must be [low, high] with 0 < low <= 1 <= high (the nominal start inside the box), got [{lo}, {hi}]"),
            ));
        }
        if !(self.box_floor >= 0.0 && self.box_floor.is_finite()) {
            return Err(invalid(
                "robust.adaptive.box_floor",
                format!("must be finite and >= 0, got {}", self.box_floor),
            ));
        }
        if !(self.k_r >= 0.0 && self.k_r.is_finite()) {
            return Err(invalid(
                "robust.adaptive.k_r",
                format!("must be finite and >= 0, got {}", self.k_r),
            ));
        }
        positive("robust.adaptive.epsilon", self.epsilon)
    }

    /// Whether every field has its default (the section is then left out of a written
    /// scenario).
    pub fn is_default(&self) -> bool {
        self.gamma == default_gamma()
            && self.projection == ProjectionChoice::None
            && self.box_scale == default_box_scale()
            && self.box_floor == default_box_floor()
            && self.k_r == 0.0
            && self.epsilon == default_epsilon()
    }
}

impl InnerLawChoice {
    /// The default, left out of a written scenario.
    pub fn is_sliding_mode(&self) -> bool {
        *self == InnerLawChoice::SlidingMode
    }
}

impl AdaptiveSection {
    /// The adaptive law of this section on the nominal task, with K_D = diag(`k_d`)
    /// (`robust.k_d`), starting from the nominal URDF's base parameters.
    pub fn law(
        &self,
        nominal: &crate::task::PlanarTask,
        k_d: [f64; 2],
    ) -> Result<AdaptiveLaw, ScenarioError> {
        let refused = |e: AdaptiveError| invalid("robust.adaptive", e.to_string());
        let regressor = TaskRegressor::new(nominal).map_err(refused)?;
        let p = regressor.n_params();
        let gamma = match &self.gamma {
            AdaptiveGamma::Scalar(g) => DVector::repeat(p, *g),
            AdaptiveGamma::Diagonal(v) if v.len() == p => DVector::from_column_slice(v),
            AdaptiveGamma::Diagonal(v) => {
                return Err(invalid(
                    "robust.adaptive.gamma",
                    format!(
                    "has {} entries, the task has {p} base parameters (one number sets them all)",
                    v.len()
                ),
                ))
            }
        };
        let initial = regressor.nominal();
        let projection = match self.projection {
            ProjectionChoice::None => Projection::None,
            ProjectionChoice::Box => {
                let [lo, hi] = self.box_scale;
                Projection::scaled_box(&initial, lo, hi, self.box_floor)
            }
        };
        let robust = (self.k_r > 0.0).then_some(RobustTerm {
            k_r: self.k_r,
            epsilon: self.epsilon,
        });
        let gains = AdaptiveGains {
            gamma,
            k_d: Vector2::from(k_d),
            projection,
            robust,
        };
        AdaptiveLaw::with_initial(regressor, gains, initial).map_err(refused)
    }
}
