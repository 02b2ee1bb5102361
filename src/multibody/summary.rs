//! The human-readable view of a model that `iivs inspect` prints.

use std::fmt::Write;

use super::Model;

/// A readable summary: joints in order with kind, axis and limits; links; total mass; warnings.
pub fn summary(model: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "robot '{}': {} moving joints, {} links, root '{}'",
        model.name,
        model.nv(),
        model.frames.len(),
        model.root_link
    );
    let _ = writeln!(
        s,
        "moving mass {:.4} kg (fixed to the base: {:.4} kg)",
        signless_zero(model.moving_mass(), 4),
        signless_zero(model.base_mass, 4)
    );
    let _ = writeln!(s, "joints (depth-first order):");
    for (i, j) in model.joints.iter().enumerate() {
        let parent = j
            .parent
            .map_or("base".to_string(), |p| model.joints[p].name.clone());
        let a = j.axis().map(|c| signless_zero(c, 3));
        let l = &j.limits;
        let _ = writeln!(
            s,
            "  {i:>2} {:<24} {:<10} axis ({:+.3}, {:+.3}, {:+.3})  q [{}, {}]  effort {}  velocity {}  parent {parent}  moves '{}'",
            j.name, j.kind.as_str(), a.x, a.y, a.z, fmt_limit(l.lower), fmt_limit(l.upper), fmt_limit(l.effort), fmt_limit(l.velocity), j.child_link
        );
    }
    let _ = writeln!(s, "links:");
    for f in &model.frames {
        let carrier = f
            .parent_joint
            .map_or("base".to_string(), |j| model.joints[j].name.clone());
        let _ = writeln!(s, "  {:<24} on {carrier}", f.name);
    }
    let end = &model.frames[model.default_end_frame()].name;
    let _ = writeln!(s, "default end link: {end}");
    if model.warnings.is_empty() {
        let _ = writeln!(s, "warnings: none");
    } else {
        let _ = writeln!(s, "warnings:");
        for w in &model.warnings {
            let _ = writeln!(s, "  - {w}");
        }
    }
    s
}

/// `x`, or +0 if it rounds to zero at `decimals` places: round-off (-1e-17) and -0.0 print as
/// "0.000", not "-0.000".
pub fn signless_zero(x: f64, decimals: i32) -> f64 {
    if (x * 10f64.powi(decimals)).round() == 0.0 {
        0.0
    } else {
        x
    }
}

fn fmt_limit(x: f64) -> String {
    if x.is_finite() {
        // Printed in full: only -0.0 is made +0 (x + 0.0), so a limit of -0 reads "0".
        format!("{}", x + 0.0)
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}
