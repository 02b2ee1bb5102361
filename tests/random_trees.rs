//! The loader and the dynamics on random URDF trees the repository does not hold (deep chains
//! with branches; revolute, continuous, prismatic and fixed joints; unnormalised tilted axes;
//! rotated joint and inertial origins; links without inertial), against references that share
//! no code with iivs: the kinetic energy of every link, summed from the `k` crate's link poses
//! (finite differences in time) and the inertials as written, gives v^T M v; the potential
//! energy's finite-difference gradient gives the gravity torques.

mod common;

use common::{k_oracle, Lcg};
use iivs::algorithms;
use iivs::{Data, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// A link's inertial as written: mass, origin (xyz, rpy), the inertia matrix (at the COM, in
/// the inertial frame).
struct Inertial {
    mass: f64,
    xyz: Vector3<f64>,
    rpy: Vector3<f64>,
    inertia: Matrix3<f64>,
}

struct Tree {
    text: String,
    /// Per joint name: the child link's inertial (None: no <inertial>).
    inertials: Vec<(String, Option<Inertial>)>,
}

fn random_rotation(rng: &mut Lcg) -> Rotation3<f64> {
    Rotation3::from_euler_angles(
        rng.uniform(-3.0, 3.0),
        rng.uniform(-1.5, 1.5),
        rng.uniform(-3.0, 3.0),
    )
}

/// A random tree of `n` joints: each new link hangs from the previous one with probability
/// 0.7 (deep chains), else from any earlier link (branches).
fn random_tree(seed: u64, n: usize) -> Tree {
    let mut rng = Lcg(seed);
    let mut text = String::from("<robot name=\"random\">\n<link name=\"l0\"/>\n");
    let mut inertials = Vec::new();
    for i in 1..=n {
        let parent = if rng.uniform(0.0, 1.0) < 0.7 {
            i - 1
        } else {
            (rng.uniform(0.0, i as f64) as usize).min(i - 1)
        };
        let kind = match rng.uniform(0.0, 1.0) {
            x if x < 0.4 => "revolute",
            x if x < 0.55 => "continuous",
            x if x < 0.75 => "prismatic",
            _ => "fixed",
        };
        // Unnormalised, tilted axes (the loader normalises).
        let scale = rng.uniform(0.2, 3.0);
        let axis = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ) * scale;
        let (ox, oy, oz) = (
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
            rng.uniform(-0.3, 0.3),
        );
        let (rr, rp, ry) = (
            rng.uniform(-3.0, 3.0),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-3.0, 3.0),
        );
        let limit = match kind {
            "prismatic" => "<limit lower=\"-0.5\" upper=\"0.5\" effort=\"1\" velocity=\"1\"/>",
            "revolute" => "<limit lower=\"-2\" upper=\"2\" effort=\"1\" velocity=\"1\"/>",
            _ => "",
        };
        text += &format!(
            "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{parent}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"{ox} {oy} {oz}\" rpy=\"{rr} {rp} {ry}\"/>\
             <axis xyz=\"{} {} {}\"/>{limit}</joint>\n",
            axis.x, axis.y, axis.z
        );
        let inertial = if rng.uniform(0.0, 1.0) < 0.1 {
            text += &format!("<link name=\"l{i}\"/>\n");
            None
        } else {
            // Principal moments that satisfy the triangle inequality, rotated.
            let (a, b) = (rng.uniform(0.01, 0.1), rng.uniform(0.01, 0.1));
            let c = rng.uniform((a - b).abs() + 1e-3, a + b);
            let r = random_rotation(&mut rng);
            let inertia =
                r.matrix() * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * r.transpose();
            let mass = rng.uniform(0.1, 2.0);
            let xyz = Vector3::new(
                rng.uniform(-0.2, 0.2),
                rng.uniform(-0.2, 0.2),
                rng.uniform(-0.2, 0.2),
            );
            let rpy = Vector3::new(
                rng.uniform(-3.0, 3.0),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-3.0, 3.0),
            );
            text += &format!(
                "<link name=\"l{i}\"><inertial><mass value=\"{mass}\"/>\
                 <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\
                 <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>\
                 </inertial></link>\n",
                xyz.x,
                xyz.y,
                xyz.z,
                rpy.x,
                rpy.y,
                rpy.z,
                inertia[(0, 0)],
                inertia[(0, 1)],
                inertia[(0, 2)],
                inertia[(1, 1)],
                inertia[(1, 2)],
                inertia[(2, 2)]
            );
            Some(Inertial {
                mass,
                xyz,
                rpy,
                inertia,
            })
        };
        inertials.push((format!("j{i}"), inertial));
    }
    text += "</robot>\n";
    Tree { text, inertials }
}

/// (mass, world COM, world rotation of the inertial frame, inertia in that frame).
type LinkPose = (f64, Vector3<f64>, Matrix3<f64>, Matrix3<f64>);

/// Per link with an inertial: (mass, world COM, world rotation of the inertial frame) at `q`
/// (ordered as iivs's joints), from the `k` crate.
fn link_poses(
    chain: &k::Chain<f64>,
    movable: &[String],
    model: &Model,
    tree: &Tree,
    q: &[f64],
) -> Vec<LinkPose> {
    let kq: Vec<f64> = movable
        .iter()
        .map(|n| q[model.joint_id(n).unwrap()])
        .collect();
    chain.set_joint_positions_unchecked(&kq);
    chain.update_transforms();
    let mut out = Vec::new();
    for node in chain.iter() {
        let name = node.joint().name.clone();
        let Some((_, Some(i))) = tree.inertials.iter().find(|(j, _)| *j == name) else {
            continue;
        };
        let (p, r) = k_oracle::pose(&node.world_transform().unwrap());
        let ri = Rotation3::from_euler_angles(i.rpy.x, i.rpy.y, i.rpy.z);
        let rot = r * ri.matrix();
        out.push((i.mass, p + r * i.xyz, rot, i.inertia));
    }
    out
}

fn axpy(x: &[f64], h: f64, d: &[f64]) -> Vec<f64> {
    x.iter().zip(d).map(|(a, b)| a + h * b).collect()
}

/// Twice the kinetic energy at (q, v), by central differences of the link poses along v.
fn twice_kinetic_energy(
    chain: &k::Chain<f64>,
    movable: &[String],
    model: &Model,
    tree: &Tree,
    q: &[f64],
    v: &[f64],
) -> f64 {
    let h = 1e-5;
    let plus = link_poses(chain, movable, model, tree, &axpy(q, h, v));
    let minus = link_poses(chain, movable, model, tree, &axpy(q, -h, v));
    let at = link_poses(chain, movable, model, tree, q);
    let mut t2 = 0.0;
    for ((p, m), c) in plus.iter().zip(&minus).zip(&at) {
        let vc = (p.1 - m.1) / (2.0 * h);
        let d = p.2 * m.2.transpose();
        let w = Vector3::new(
            d[(2, 1)] - d[(1, 2)],
            d[(0, 2)] - d[(2, 0)],
            d[(1, 0)] - d[(0, 1)],
        ) / (2.0 * 2.0 * h);
        let i_world = c.2 * c.3 * c.2.transpose();
        t2 += c.0 * vc.norm_squared() + w.dot(&(i_world * w));
    }
    t2
}

#[test]
fn random_trees_match_energy_references() {
    for seed in 1..=12u64 {
        let n = if seed % 3 == 0 { 60 } else { 25 };
        let tree = random_tree(seed, n);
        let model = Model::from_urdf_str(&tree.text)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{}", tree.text));
        let mut data = Data::new(&model);
        let path = std::env::temp_dir().join(format!("iivs_random_tree_{seed}.urdf"));
        std::fs::write(&path, &tree.text).unwrap();
        let chain = k::Chain::<f64>::from_urdf_file(&path).unwrap();
        let movable: Vec<String> = chain
            .iter_joints()
            .filter(|j| j.is_movable())
            .map(|j| j.name.clone())
            .collect();
        assert_eq!(movable.len(), model.nv(), "seed {seed}");
        let mut rng = Lcg(seed + 100);
        for _ in 0..3 {
            let q: Vec<f64> = model
                .joints
                .iter()
                .map(|j| rng.uniform(j.limits.lower.max(-3.0), j.limits.upper.min(3.0)))
                .collect();
            let m = algorithms::crba(&model, &mut data, &q).unwrap().clone();
            for _ in 0..3 {
                let v = rng.vec(model.nv(), -1.0, 1.0);
                let vv = DVector::from_column_slice(&v);
                let ours = vv.dot(&(&m * &vv));
                let reference = twice_kinetic_energy(&chain, &movable, &model, &tree, &q, &v);
                assert!(
                    (ours - reference).abs() < 1e-7 * reference.max(1.0),
                    "seed {seed}: v^T M v = {ours}, kinetic energy gives {reference}"
                );
            }
            // Gravity: the gradient of V(q) = -sum m g . c.
            let g = algorithms::generalized_gravity(&model, &mut data, &q)
                .unwrap()
                .clone();
            let potential = |q: &[f64]| -> f64 {
                link_poses(&chain, &movable, &model, &tree, q)
                    .iter()
                    .map(|(m, c, _, _)| -m * model.gravity.dot(c))
                    .sum()
            };
            let h = 1e-6;
            let fd = DVector::from_fn(model.nv(), |i, _| {
                let mut e = vec![0.0; model.nv()];
                e[i] = 1.0;
                (potential(&axpy(&q, h, &e)) - potential(&axpy(&q, -h, &e))) / (2.0 * h)
            });
            let err = (&g - &fd).amax();
            assert!(
                err < 1e-6 * g.amax().max(1.0),
                "seed {seed}: gravity differs from dV/dq by {err:e}"
            );
            // C by dM/dt = C + C^T, and rnea = M a + C v + g, on the same trees.
            let v = rng.vec(model.nv(), -1.0, 1.0);
            let a = rng.vec(model.nv(), -1.0, 1.0);
            let hq = 1e-6;
            let mp = algorithms::crba(&model, &mut data, &axpy(&q, hq, &v))
                .unwrap()
                .clone();
            let mm = algorithms::crba(&model, &mut data, &axpy(&q, -hq, &v))
                .unwrap()
                .clone();
            let mdot: DMatrix<f64> = (mp - mm) / (2.0 * hq);
            let c = algorithms::coriolis_matrix(&model, &mut data, &q, &v)
                .unwrap()
                .clone();
            let err = (&mdot - (&c + c.transpose())).amax();
            assert!(
                err < 1e-6 * mdot.amax().max(1.0),
                "seed {seed}: dM/dt - (C + C^T) = {err:e}"
            );
            let tau = algorithms::rnea(&model, &mut data, &q, &v, &a)
                .unwrap()
                .clone();
            let rebuilt =
                &m * DVector::from_column_slice(&a) + &c * DVector::from_column_slice(&v) + &g;
            let err = (&tau - rebuilt).amax();
            assert!(
                err < 1e-10 * tau.amax().max(1.0),
                "seed {seed}: rnea - (M a + C v + g) = {err:e}"
            );
        }
    }
}
