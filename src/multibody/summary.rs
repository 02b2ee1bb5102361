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
        model.moving_mass(),
        model.base_mass
    );
    let _ = writeln!(s, "joints (depth-first order):");
    for (i, j) in model.joints.iter().enumerate() {
        let parent = j
            .parent
            .map_or("base".to_string(), |p| model.joints[p].name.clone());
        let a = *j.axis();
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

fn fmt_limit(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}
