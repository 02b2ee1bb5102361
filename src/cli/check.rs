use std::fmt::Write as _;
use std::path::PathBuf;

use iivs::sim::check::check;
use iivs::sim::scenario::AnyScenario;
use iivs::sim::{RedundantPlan, Scenario};

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// A TOML scenario (default: the embedded Section V scenario).
    scenario: Option<PathBuf>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Also check condition (15) over this range of phi of (71) (rad): --phi MIN MAX.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], allow_negative_numbers = true)]
    phi: Option<Vec<f64>>,
    /// ... and of h of (71): --h MIN MAX (default: the scenario's h).
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], allow_negative_numbers = true)]
    h: Option<Vec<f64>>,
    /// Grid points per axis for the range check; at most 2000 (4e6 points, the cap of a
    /// scenario's robust.rho.grid).
    #[arg(long, default_value_t = 41)]
    grid: usize,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Refuses an empty or non-finite range and a grid too small or too large, before any work.
fn refuse_bad_flags(args: &Args) -> CliResult {
    for (flag, r) in [("--phi", &args.phi), ("--h", &args.h)] {
        if let Some(v) = r {
            if v[0] > v[1] || v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "{flag} {} {}: MIN must not exceed MAX, both finite",
                    v[0], v[1]
                )
                .into());
            }
        }
    }
    super::refuse_large_grid(args.grid)?;
    if (args.phi.is_some() || args.h.is_some()) && args.grid < 2 {
        return Err(format!(
            "--grid {}: a range check needs at least 2 points per axis",
            args.grid
        )
        .into());
    }
    Ok(())
}

/// What the pre-flight checks leave: the scenario's two-joint sections, the warnings, and for
/// k joints a line on the resolved start.
type Checked<'a> = (&'a Scenario, Vec<String>, Option<String>);

/// The pre-flight checks of `iivs simulate` on a scenario of either path (a scenario that
/// would be refused is refused here as it would be, before any certificate).
fn preflight(any: &AnyScenario) -> Result<Checked<'_>, Box<dyn std::error::Error>> {
    Ok(match any {
        AnyScenario::Planar(s) => (s, iivs::sim::preflight::run(s)?, None),
        AnyScenario::Redundant(r) => {
            let plan = RedundantPlan::new(r)?;
            let q0: Vec<String> = plan.q0.iter().map(|v| format!("{v:.4}")).collect();
            let start = format!(
                "  {} joints [{}]: start q0 = [{}]{}",
                r.k(),
                r.active_joints.join(", "),
                q0.join(", "),
                if r.q0.is_none() {
                    " (robot.start_point solved nearest robot.ik_seed)"
                } else {
                    ""
                }
            );
            (&r.common, plan.warnings.clone(), Some(start))
        }
    })
}

pub fn run(args: Args) -> CliResult {
    refuse_bad_flags(&args)?;
    let any = AnyScenario::load(args.scenario.as_deref(), &args.sets)?;
    let (s, warnings, start) = preflight(&any)?;
    let range = match (&args.phi, &args.h) {
        (None, None) => None,
        (phi, h) => {
            let phi = phi
                .clone()
                .map(|v| [v[0], v[1]])
                .unwrap_or_else(|| [s.camera.phi.unwrap_or(0.0); 2]);
            let h = h
                .clone()
                .map(|v| [v[0], v[1]])
                .unwrap_or_else(|| [s.camera.h.unwrap_or(1.0); 2]);
            Some((phi, h, args.grid))
        }
    };
    for w in warnings {
        super::note(&format!("warning: {w}\n"));
    }
    let r = check(s, range)?;
    // Built whole, then written once: a closed pipe ends the command quietly.
    let mut o = String::new();
    if args.json {
        writeln!(o, "{}", serde_json::to_string_pretty(&r)?)?;
    } else {
        writeln!(
            o,
            "scenario {}: K_p = {:?}, Gamma = {:?}",
            r.scenario, r.kp, r.gamma
        )?;
        if let Some(line) = &start {
            writeln!(o, "{line}")?;
        }
        writeln!(
            o,
            "  condition (15) K_p Gamma^T + Gamma K_p^T > 0: {} (smallest eigenvalue {:.4e})",
            if r.condition15_holds {
                "holds"
            } else {
                "FAILS"
            },
            r.condition15_min_eig
        )?;
        if let Some(g) = &r.range {
            writeln!(
            o,
                "  worst case over phi in [{}, {}], h in [{}, {}] ({}x{} grid): {} (smallest eigenvalue {:.4e} at phi = {:.4}, h = {:.4})",
                g.phi_range[0], g.phi_range[1], g.h_range[0], g.h_range[1], g.grid, g.grid,
                if g.holds { "holds" } else { "FAILS" }, g.min_eig, g.at_phi, g.at_h
            )?;
        }
        match (&r.failure, r.alpha, r.delta, r.gamma_v, r.b_min_eig) {
            (None, Some(a), Some(d), Some(g), Some(b)) => writeln!(
                o,
                "  certificate (59)-(62): alpha = {a:.4e}, delta = {d:.4e}, gamma = {g:.4e}; B of (55) positive definite, smallest eigenvalue {b:.4e}"
            )?,
            (Some(f), ..) => writeln!(o, "  certificate: none: {f}")?,
            _ => {}
        }
    }
    super::emit(&o)?;
    if r.passes() {
        Ok(())
    } else {
        Err("the stability conditions do not all hold".into())
    }
}
