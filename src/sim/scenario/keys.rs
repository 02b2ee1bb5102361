//! The scenario key reference (`iivs scenario --keys`, docs/keys.md): every key of a scenario
//! file with its value in the embedded Section V scenario and its meaning.
//!
//! The meanings are written here; the keys are the scenario structs' own: `tests/scenario_keys.rs`
//! walks the serialised form of the embedded scenario and of every shipped scenario and variant
//! (each reference kind, each rho form, the pinhole camera, `[experiment]`) and fails when a key
//! they hold is not in [`KEYS`] or a key of [`KEYS`] is in none of them, and when docs/keys.md
//! is not this module's output.

use serde_json::Value;

/// Tables whose keys are the user's names (joint or link names), read as one key each.
pub const MAPS: [&str; 2] = ["robot.locked", "robot.plant_link_scale"];

/// Every key (dotted, as `--set` and `--vary` take it) and its meaning, in the reference's
/// order: the keys up to `[plant]`'s, the `[sensor]` keys (declared with the stages in
/// `sim/scenario/sensor.rs`), then the rest.
pub static KEYS: std::sync::LazyLock<Vec<(&str, &str)>> =
    std::sync::LazyLock::new(|| [BEFORE_SENSOR, super::sensor::KEYS, AFTER_SENSOR].concat());

/// The keys before `[sensor]`'s, and their meanings.
const BEFORE_SENSOR: &[(&str, &str)] = &[
    ("name", "The scenario's name (summary.json, figure titles)."),
    ("description", "Free text (default empty)."),
    ("robot.urdf", "The controller's (nominal) URDF: a path (against the scenario's folder, then the working directory) or a built-in name (two_link_planar, zebra_zero)."),
    ("robot.link", "The controlled link, whose origin (or `robot.marker`) is y."),
    ("robot.marker", "The controlled point y in `robot.link`'s frame (m; default [0, 0, 0], the link's origin): a point off the last joint's axis where the origin lies on it."),
    ("robot.active_joints", "The joints that move the link in the plane, root first (the order of q): two, or three to six about parallel axes, which `iivs simulate` runs on the k-joint path (the redundant cascade, or the kinematic law on a velocity-controlled arm, in the continuous mode; `[posture]`, k-sized `q0` and `qd0`; what it does not run is refused naming the key: docs/redundant.md, \"In a scenario\"). `iivs sweep`, `iivs check` and Python's `iivs.simulate` run either; Python's `from_scenario` and the C API take two."),
    ("robot.locked", "{joint = angle} of the other joints; every joint not listed is locked at 0, refused where 0 is outside its limits."),
    ("robot.q0", "Start angles of the active joints (rad), one per joint; or `start_point`."),
    ("robot.start_point", "Start position in the task plane (m), solved by the nominal model's inverse kinematics from `ik_seed` (with three or more joints the solution nearest the seed); instead of `q0`."),
    ("robot.ik_seed", "The inverse kinematics' first guess for `start_point` (rad), one per joint (default [0.3, 1.2] for two joints; for three or more `posture.rest`, else the middle of each joint's limits); refused beside `q0`."),
    ("robot.qd0", "Start joint velocities (rad/s, one per joint; default 0)."),
    ("robot.plant_urdf", "The plant's URDF (default: the nominal one), so the plant can differ from the model."),
    ("robot.plant_mass_scale", "Factor on every moving body's mass and inertia in the plant (default 1)."),
    ("robot.plant_link_scale", "{link = factor} on the plant's masses and inertias, after the uniform one."),
    ("robot.singularity_threshold", "Below this smallest singular value of J the run stops as singular."),
    ("robot.torque_limits", "Saturate joint torques at the URDF effort limits (counted in the summary)."),
    ("robot.planar_angle_tolerance", "Largest angle (rad) between the active axes, or of an axis out of the plane, still planar (default 1e-4)."),
    ("robot.planar_distance_tolerance", "Largest out-of-plane motion (m) of the end link over the joints' range (default 1e-4)."),
    ("robot.position_limits", "The URDF position limits for the plant: \"stop\" (the run ends joint_limit; default), \"end_stop\" (stiff end stops) or \"ignore\"."),
    ("camera.phi", "K_p of (71): the rotation phi (rad), with `h`; or `kp`, or `pinhole`."),
    ("camera.h", "K_p of (71): the discrepancy h of the second image axis, with `phi`."),
    ("camera.kp", "K_p of (1) as a 2x2 matrix [[row 1], [row 2]], instead of phi and h."),
    ("camera.yc0", "The bias y_c0 of (1) (default [0, 0])."),
    ("camera.image_unit", "The unit of image coordinates in figures: \"image units\" (default) or \"px\"."),
    ("camera.pinhole", "A pinhole camera parallel to the task plane giving K_p and y_c0 (instead of kp or phi, h); its keys below."),
    ("camera.pinhole.focal_length", "f (m)."),
    ("camera.pinhole.pixel_pitch", "(p_u, p_v) (m per pixel)."),
    ("camera.pinhole.distance", "d (m), optical centre to task plane."),
    ("camera.pinhole.rotation", "phi (rad) about the optical axis."),
    ("camera.pinhole.principal_point", "c (px)."),
    ("camera.pinhole.axis_point", "y_a (m, task-plane coordinates), the point on the optical axis."),
    ("camera.pinhole.resolution", "Image size (px); frames whose centroid falls outside are lost."),
    ("reference.kind", "The desired curve r(t), through the model (66): \"paper\" ((67)-(68)) or \"ellipse\"."),
    ("reference.a", "kind = \"paper\": amplitude of r_1's main tone in (67)."),
    ("reference.b", "kind = \"paper\": amplitude of r_2's main tone in (68)."),
    ("reference.c", "kind = \"paper\": the offset c of both components."),
    ("reference.d", "kind = \"paper\": amplitude of the 1.5 w_r tone of both components."),
    ("reference.w_r", "kind = \"paper\": the base frequency w_r (rad/s)."),
    ("reference.sigma", "kind = \"paper\": the phase sigma of r_2 (rad); r(0) = (c, b sin(sigma) + c + d sin(sigma))."),
    ("reference.rate", "Time scale of the curve: r(rate t) (default 1)."),
    ("reference.anchor", "\"image\" (default: absolute image coordinates) or \"start\" (kind = \"ellipse\": the curve's point at t = 0 on the first measured image point, `centre` then an offset)."),
    ("reference.allow_unreachable", "Run a curve the pre-flight check finds outside the workspace (default false)."),
    ("reference.centre", "kind = \"ellipse\": the centre (anchor = \"image\", required) or the offset from y_c(0) (anchor = \"start\", default [0, 0])."),
    ("reference.radii", "kind = \"ellipse\": (r_x, r_y); r(t) = centre + [r_x cos(omega t + phase), r_y sin(omega t + phase)]."),
    ("reference.omega", "kind = \"ellipse\": angular rate (rad/s); > 0 runs counter-clockwise in image coordinates."),
    ("reference.phase", "kind = \"ellipse\": the phase at t = 0 (rad; default 0: the point centre + (r_x, 0))."),
    ("servo.form", "The controller kind (default \"cascade\"); the registered kinds (`sim::kinds::KINDS`) are:"),
    ("servo.velocity_bandwidth", "Bandwidth (rad/s) of the PD joint-velocity loop of \"kinematic_pd\" and \"ibvs\" (default 50)."),
    ("servo.gamma", "Gamma of (13)-(15): a diagonal [g1, g2] or a full 2x2 matrix."),
    ("servo.lambda_f", "lambda_f of the filters (4), (5), (11), (12)."),
    ("servo.theta0", "theta-hat(0), the row-major vec of Theta-hat(0) (= -K-hat_p^-1)."),
    ("servo.bias_columns", "Adapt two more bias columns (six parameters) for y_c0 != 0 (default false)."),
    ("servo.bias0", "The bias columns' b-hat(0) (default [0, 0])."),
    ("servo.bias_scale", "kappa, the bias-column entry (default 1; scale it to the signal size)."),
    ("servo.allow_condition15_failure", "Run even if Gamma fails condition (15) for the scenario's K_p (default false)."),
    ("servo.image_velocity", "Where the cascade takes dy_c/dt from: \"model\" (K-hat_p J qdot, the default), \"frames\", \"sensor\" (perfect), or \"auto\" (sensor when continuous, model when sampled); refused but \"auto\" for the kinematic forms and [experiment], which read none."),
    ("servo.image_velocity_cutoff", "Bandwidth (rad/s) of the \"frames\" estimate (default 20)."),
    ("servo.latency_compensation", "Predict the image point from each frame's capture stamp to the present with K-hat_p (y(q(t)) - y(q(stamp))), the joints' motion since the capture (default false; sampled mode, two or more joints, and experiment: control::watchdog)."),
    ("servo.frame_gate", "A frame farther than this (image units) from the prediction of the held frame to its stamp is an outlier: dropped and counted (summary outlier_frames; default none; sampled mode, two or more joints, and experiment)."),
    ("servo.max_frame_age", "The stale-frame watchdog (s): with no valid frame captured within it, the controller holds the arm (torque, two or more joints: nominal gravity and a damped joint stiffness about the angles of the engagement; velocity: zero) until a frame returns (summary watchdog). Default in the sampled mode: latency + jitter + max(5 frame periods, 0.1 s); inf for none; the experiment's only when given."),
    ("servo.desired_start", "\"reference\" (y*_c(0) = r(0), the default) or \"measured\" (y*_c(0) = y_c(0))."),
    ("robust.lambda", "lambda of the reference model (26) and of s in (28) (default 1)."),
    ("robust.k_d", "K_D = diag(k_d) of (31)/(69) (default [2, 2])."),
    ("robust.epsilon", "Boundary layer width epsilon of (69) (default 1e-2)."),
    ("robust.smoothing", "s/|s| of (31): \"boundary_layer\" (69, the default), \"tanh\", \"sign\", or \"implicit\" (the implicit discretisation; sampled mode only); only the default for the kinematic forms and [experiment], which have no sliding-mode law."),
    ("robust.nominal", "F-hat of (31): \"zero\" (the paper) or \"model\" (the nominal URDF's H, D, W)."),
    ("robust.implicit_alpha", "alpha in (0, 1] of the implicit law: the fraction of the dead-beat step (default 1); stable for alpha lambda_max(H^-1 H-hat) < 2."),
    ("robust.law", "The inner law: \"sliding_mode\" (31) (the default) or \"adaptive\" (Slotine-Li)."),
    ("robust.adaptive", "The adaptive law's gains (robust.law = \"adaptive\"); its keys below."),
    ("robust.adaptive.gamma", "Gamma of dpi-hat/dt = -Gamma Y_task^T s (diagonal; default 1)."),
    ("robust.adaptive.projection", "\"none\" or \"box\"."),
    ("robust.adaptive.box_scale", "The box holds every plant whose bodies are the URDF's scaled by a factor in [box_scale[0], box_scale[1]]; must contain 1."),
    ("robust.adaptive.box_floor", "The box's widening (in each parameter's unit; default 1e-3)."),
    ("robust.adaptive.k_r", "Gain of the robust term -k_r s / (|s| + epsilon) for what the regressor does not model (default 0: none)."),
    ("robust.adaptive.epsilon", "Its boundary layer (default 1e-2)."),
    ("robust.rho", "The bound rho of (32): a table whose `form` picks the kind (default paper70 with m_bar 20, k 0)."),
    ("robust.rho.form", "\"paper70\" ((70)), \"norm_bounds\" ((32) from given bounds), \"derived\" (bounds sampled from the nominal URDF) or \"per_body\" (per-link terms)."),
    ("robust.rho.m_bar", "form = \"paper70\": M-bar of (70)."),
    ("robust.rho.k", "form = \"paper70\": k of (70) (default 0)."),
    ("robust.rho.m_max", "form = \"norm_bounds\": |M| <= m_max."),
    ("robust.rho.m_min", "form = \"norm_bounds\": m_min I <= M, for the implicit law's stability check (optional); required for k joints (it bounds Jbar)."),
    ("robust.rho.c_max", "form = \"norm_bounds\": |C| <= c_max |qd|."),
    ("robust.rho.g_max", "form = \"norm_bounds\": |G| <= g_max."),
    ("robust.rho.fraction", "form = \"norm_bounds\", \"derived\", \"per_body\": the uncertainty fraction of the plant's terms (default 0)."),
    ("robust.rho.k_r", "form = \"norm_bounds\", \"derived\", \"per_body\": the margin k_r of (32) (default 0.1)."),
    ("robust.rho.viscous", "form = \"norm_bounds\", \"derived\", \"per_body\": b of the joint friction's part of rho (N m s/rad)."),
    ("robust.rho.coulomb", "form = \"norm_bounds\", \"derived\", \"per_body\": c of the joint friction's part of rho (N m)."),
    ("robust.rho.margin", "form = \"derived\": the relative margin added to the sampled bounds (default 0.1)."),
    ("robust.rho.grid", "form = \"derived\": samples per joint axis (default 41; grid^k points for k joints, at most 4e6)."),
    ("sim.duration", "Simulated time (s)."),
    ("sim.output_rate", "Rows per second in trajectory.csv."),
    ("sim.integrator", "The ODE method (default \"rodas4\"):"),
    ("sim.coordinates", "Integration coordinates of the continuous cascade: \"auto\" (default), \"sliding\" (s of (28)) or \"joint\"."),
    ("sim.rtol", "Relative tolerance of the adaptive integrators."),
    ("sim.atol", "Absolute tolerance of the adaptive integrators."),
    ("sim.max_step", "Largest step of the adaptive integrators (s)."),
    ("sim.step", "Step of \"rk4\" (default 1e-4 s), and the sampled mode's integration sub-step (default the control period)."),
    ("sim.mode", "\"continuous\" (default) or \"sampled\" (the controller at `control_period` with zero-order hold)."),
    ("sim.control_period", "The sampled controller's period (s)."),
    ("sim.camera_period", "Camera frame period in the sampled mode (default: every control tick)."),
    ("sim.max_evaluations", "Stop after this many closed-loop evaluations."),
    ("sim.allow_large_trajectory", "Write a trajectory.csv of more than 1 GiB (default false: refused before the run, with its size bound)."),
    ("sim.divergence_limit", "Stop as diverged when |e_c| exceeds this (default 1000 max(curve extent, |e_c(0)|))."),
    ("sim.tracking_tolerance", "The verdict's tolerance on the last-quarter max |e_c| (default a tenth of the curve's extent)."),
    ("initial.ystar_c", "y*_c(0) (default r(0))."),
    ("initial.y_cf", "y_cf(0) (default y_c(0)/lambda_f)."),
    ("initial.ystar_cf", "y*_cf(0) (default y*_c(0)/lambda_f)."),
    ("initial.y_m", "y_m(0) of (26) (default y(0))."),
    ("faults.drop_probability", "Probability that a camera frame is dropped (sampled mode)."),
    ("faults.blackouts", "[[start, end], ...] (s): frames due in [start, end) are lost."),
    ("faults.nan_frames_at", "Times at which the first frame due is NaN (a failed centroid)."),
    ("faults.seed", "Seed of the frame drops."),
    ("plant", "Joint friction and armature of the simulated plant (not of the controller's model); none given: the plant is its URDF alone. Its keys below."),
    ("plant.viscous", "Viscous friction b per active joint (N m s/rad, or N s/m for a prismatic joint)."),
    ("plant.coulomb", "Coulomb friction c per active joint (N m, or N), smooth: c tanh(qd / coulomb_velocity)."),
    ("plant.coulomb_velocity", "v_c of the smooth Coulomb model (rad/s): below it the friction is no longer its full value."),
    ("plant.armature", "Rotor armature (reflected rotor inertia) per active joint (kg m^2), added to M."),
];

/// The keys after `[sensor]`'s, and their meanings.
const AFTER_SENSOR: &[(&str, &str)] = &[
    ("experiment", "Section VI's velocity-controlled robot with a real camera's timing; when present, simulate runs that loop. Its keys below."),
    ("experiment.visual_period", "Period of the visual law (s); the paper's 35 ms."),
    ("experiment.controller_substeps", "RK4 steps of the visual law's ODE per visual period."),
    ("experiment.servo_period", "Period of the joint-velocity loop (s); the paper's 0.52 ms."),
    ("experiment.plant_substeps", "RK4 steps of the plant per servo period."),
    ("experiment.velocity_gain", "K_v of the proportional velocity loop, per active joint (N m s/rad)."),
    ("experiment.rotor_inertia", "Motor inertia reflected to each active joint (kg m^2), added to the plant's M."),
    ("experiment.gravity_compensation", "Add the nominal model's gravity torque to the velocity loop's output."),
    ("experiment.backlash", "Backlash dead band of each active joint (rad, full width)."),
    ("experiment.frame_rate", "Camera frames per second."),
    ("experiment.latency_frames", "Frames between capture and delivery to the controller."),
    ("experiment.quantization", "Resolution of the centroid (px); 0 = exact."),
    ("experiment.noise_std", "Standard deviation of Gaussian noise on the centroid (px), before quantization."),
    ("experiment.seed", "Seed of the noise."),
    ("experiment.cartesian_unit", "The controller's Cartesian length unit in metres (1e-3: v in mm/s, theta in mm/px)."),
    ("posture.rest", "Three or more active joints only: the null-space posture law's rest posture (rad, one per joint; default `robot.q0`)."),
    ("posture.stiffness", "Three or more active joints only: the posture law's attraction to the rest posture (N m/rad, >= 0; default 10)."),
    ("posture.damping", "Three or more active joints only: the posture law's joint damping (N m s/rad, > 0; default 2)."),
    ("posture.limit_margin", "Three or more active joints only: within this distance of a URDF limit (rad, > 0; default 0.2) a spring pushes the joint back."),
    ("posture.limit_gain", "Three or more active joints only: that spring's stiffness (N m/rad, > 0; default 50)."),
    ("posture.pinv_damping", "Three or more active joints with `servo.form = \"kinematic\"` only: the damping d of the pseudo-inverse J^T (J J^T + d^2 I)^-1 (m/rad, >= 0; default 0.01). The posture law's attraction and limit springs at zero velocity are then the null-space motion, read as velocities (gains in 1/s; `posture.damping` unused)."),
];

/// The meaning of `key`, if it is one.
pub fn meaning(key: &str) -> Option<&'static str> {
    KEYS.iter().find(|(k, _)| *k == key).map(|(_, m)| *m)
}

/// The ODE methods as the reference's `sim.integrator` lists them.
fn integrators() -> String {
    let list: Vec<String> = crate::ode::IntegratorKind::ALL
        .iter()
        .map(|k| format!("\"{}\" ({})", k.name(), k.about()))
        .collect();
    list.join("; ")
}

/// The keys a serialised scenario holds, dotted, with their values: tables are walked into,
/// but for [`MAPS`] and a key of [`KEYS`] whose value is not a table; `null` (an optional key
/// not given) is a value.
pub fn walk(v: &Value) -> Vec<(String, Value)> {
    let mut out = Vec::new();
    walk_into(v, "", &mut out);
    out
}

fn walk_into(v: &Value, prefix: &str, out: &mut Vec<(String, Value)>) {
    let Value::Object(map) = v else { return };
    for (k, x) in map {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match x {
            Value::Object(_) if !MAPS.contains(&key.as_str()) => walk_into(x, &key, out),
            _ => out.push((key, x.clone())),
        }
    }
}

/// The reference as markdown: a row per key of [`KEYS`] with its value in `default` (the
/// serialised embedded scenario; "-" where it has none) and its meaning.
pub fn reference(default: &Value) -> String {
    let values = walk(default);
    let mut o = String::from(
        "# Scenario keys\n\nGenerated by `iivs scenario --keys` (tests/scenario_keys.rs checks that this file is its \
         output and that it lists every key of the scenario structs). The middle column is the \
         key's value in the embedded Section V scenario that `iivs simulate` runs (\"-\": not \
         set there); defaults that differ are in the meaning. Keys are dotted as `--set` and \
         `--vary` take them.\n\n| key | Section V (`iivs simulate`) | meaning |\n|---|---|---|\n",
    );
    for (key, meaning) in KEYS.iter() {
        let value = values
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v)
            .filter(|v| !v.is_null());
        let shown = value.map_or("-".to_string(), |v| format!("`{v}`"));
        // The kinds are listed from their registration, not here.
        let meaning = match *key {
            "servo.form" => format!("{meaning} {}.", crate::sim::kinds::described()),
            "sim.integrator" => format!("{meaning} {}.", integrators()),
            _ => meaning.to_string(),
        };
        o.push_str(&format!(
            "| `{key}` | {shown} | {} |\n",
            meaning.replace('|', "\\|")
        ));
    }
    o
}
