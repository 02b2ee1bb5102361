//! The paper's Section V two-link arm: CRBA on robots/two_link_planar.urdf equals the paper's
//! closed-form M(q) (a1..a4) and C v equals the paper's C(q, qdot) qdot.

mod common;

use common::*;
use iivs::algorithms;
use iivs::{Data, Model};
use nalgebra::{Matrix2, Vector2};

const M1: f64 = 9.5;
const L1: f64 = 0.25;
const ME: f64 = 5.0;
const DELTA_E: f64 = 0.0;
const I1: f64 = 4.3e-3;
const IE: f64 = 6.1e-3;
const LC1: f64 = 0.2;
const LCE: f64 = 0.14;
const L2: f64 = 0.16;
const O: [f64; 2] = [-0.2, -0.2];

fn paper_m_c(q: &[f64], qd: &[f64]) -> (Matrix2<f64>, Matrix2<f64>) {
    let a1 = I1 + M1 * LC1 * LC1 + IE + ME * LCE * LCE + ME * L1 * L1;
    let a2 = IE + ME * LCE * LCE;
    let a3 = ME * L1 * LCE * DELTA_E.cos();
    let a4 = ME * L1 * LCE * DELTA_E.sin();
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let m11 = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2;
    let m12 = a2 + a3 * c2 + a4 * s2;
    let h2 = a3 * s2 - a4 * c2;
    let m = Matrix2::new(m11, m12, m12, a2);
    let c = Matrix2::new(-h2 * qd[1], -h2 * (qd[0] + qd[1]), h2 * qd[0], 0.0);
    (m, c)
}

#[test]
fn crba_and_coriolis_equal_the_papers_closed_forms() {
    let model = Model::from_urdf_file(robot_path("two_link_planar")).unwrap();
    let mut data = Data::new(&model);
    let mut rng = Lcg(42);
    for _ in 0..50 {
        let q = rng.vec(2, -3.0, 3.0);
        let qd = rng.vec(2, -3.0, 3.0);
        let (mp, cp) = paper_m_c(&q, &qd);
        let m = algorithms::crba(&model, &mut data, &q).unwrap();
        let m = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        assert!((m - mp).amax() < 1e-14, "M = {m}, paper {mp}");
        let c = algorithms::coriolis_matrix(&model, &mut data, &q, &qd).unwrap();
        let cv =
            Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]) * Vector2::new(qd[0], qd[1]);
        let cpv = cp * Vector2::new(qd[0], qd[1]);
        assert!((cv - cpv).amax() < 1e-13, "C v = {cv}, paper {cpv}");
        // Gravity is along the joint axes: it does no work.
        let g = algorithms::generalized_gravity(&model, &mut data, &q).unwrap();
        assert!(g.amax() < 1e-14);
    }
}

#[test]
fn end_effector_is_the_papers_64_65() {
    let model = Model::from_urdf_file(robot_path("two_link_planar")).unwrap();
    let mut data = Data::new(&model);
    let ee = model.frame_id("ee").unwrap();
    let mut rng = Lcg(7);
    for _ in 0..20 {
        let q = rng.vec(2, -3.0, 3.0);
        algorithms::forward_kinematics(&model, &mut data, &q).unwrap();
        let p = algorithms::frame_placement(&model, &data, ee)
            .unwrap()
            .trans;
        let y1 = L1 * q[0].cos() + L2 * (q[0] + q[1]).cos() + O[0];
        let y2 = L1 * q[0].sin() + L2 * (q[0] + q[1]).sin() + O[1];
        assert!((p.x - y1).abs() < 1e-15 && (p.y - y2).abs() < 1e-15);
    }
}
