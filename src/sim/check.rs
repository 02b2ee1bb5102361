//! `iivs check`: the stability certificate of a scenario (Section IV-B), before running it.

use nalgebra::Vector2;
use serde::Serialize;

use super::scenario::{Scenario, ScenarioError};
use crate::control::{
    condition15_min_eig, condition15_worst_over_grid, stability_certificate, CertificateOptions,
};

/// The worst case of condition (15) over a (phi, h) range of K_p by (71).
#[derive(Clone, Debug, Serialize)]
pub struct RangeCheck {
    pub phi_range: [f64; 2],
    pub h_range: [f64; 2],
    pub grid: usize,
    pub min_eig: f64,
    pub at_phi: f64,
    pub at_h: f64,
    pub holds: bool,
}

/// What `iivs check` reports.
#[derive(Clone, Debug, Serialize)]
pub struct CheckReport {
    pub scenario: String,
    pub kp: [[f64; 2]; 2],
    pub gamma: [[f64; 2]; 2],
    /// Smallest eigenvalue of K_p Gamma^T + Gamma K_p^T for the scenario's K_p (15).
    pub condition15_min_eig: f64,
    pub condition15_holds: bool,
    pub range: Option<RangeCheck>,
    /// alpha, delta, gamma of (59)-(62) and the smallest eigenvalue of B of (55), or why not.
    pub alpha: Option<f64>,
    pub delta: Option<f64>,
    pub gamma_v: Option<f64>,
    pub b_min_eig: Option<f64>,
    pub failure: Option<String>,
}

impl CheckReport {
    /// Whether every checked condition holds.
    pub fn passes(&self) -> bool {
        self.condition15_holds
            && self.failure.is_none()
            && !matches!(&self.range, Some(r) if !r.holds)
    }
}

/// Checks condition (15) and builds the certificate of Section IV-B for the scenario's camera,
/// Gamma, lambda_f and K_D; `range` adds the worst case of (15) over phi, h ranges of (71).
pub fn check(
    s: &Scenario,
    range: Option<([f64; 2], [f64; 2], usize)>,
) -> Result<CheckReport, ScenarioError> {
    let camera = super::build::scenario_camera(s)?;
    let kp = camera.kp();
    let g = s.gamma();
    let c15 = condition15_min_eig(&kp, &g);
    let range = match range {
        Some((phi, h, n)) => {
            let w = condition15_worst_over_grid(&g, (phi[0], phi[1]), (h[0], h[1]), n, n)
                .map_err(|e| super::scenario::invalid("--phi/--h", e.to_string()))?;
            Some(RangeCheck {
                phi_range: phi,
                h_range: h,
                grid: n,
                min_eig: w.min_eig,
                at_phi: w.phi,
                at_h: w.h,
                holds: w.min_eig > 0.0,
            })
        }
        None => None,
    };
    let k_d = Vector2::from(s.robust.k_d);
    let cert = stability_certificate(
        &kp,
        &g,
        s.servo.lambda_f,
        &k_d,
        CertificateOptions::default(),
    );
    let m = |a: &nalgebra::Matrix2<f64>| [[a[(0, 0)], a[(0, 1)]], [a[(1, 0)], a[(1, 1)]]];
    let mut report = CheckReport {
        scenario: s.name.clone(),
        kp: m(&kp),
        gamma: m(&g),
        condition15_min_eig: c15,
        condition15_holds: c15 > 0.0,
        range,
        alpha: None,
        delta: None,
        gamma_v: None,
        b_min_eig: None,
        failure: None,
    };
    match cert {
        Ok(c) => {
            report.alpha = Some(c.alpha);
            report.delta = Some(c.delta);
            report.gamma_v = Some(c.gamma);
            report.b_min_eig = Some(c.min_eig_b);
        }
        Err(e) => report.failure = Some(e.to_string()),
    }
    Ok(report)
}
