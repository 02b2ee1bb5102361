//! `sweep.csv`: one header line, one line per run; fields with a comma, a quote or a newline are
//! quoted (RFC 4180), numbers in Rust's shortest round-trip form, so reading a file back gives
//! the same rows.

use std::fmt::Write as _;

use super::{SweepRow, SweepSpec};

/// The figure columns after the varied keys.
const COLUMNS: [&str; 15] = [
    "status",
    "verdict",
    "max_ec_last_quarter",
    "rms_ec",
    "final_ec",
    "peak_tau",
    "theta_error",
    "saturated_fraction",
    "condition15",
    "certificate",
    "steps",
    "evaluations",
    "wall_seconds",
    "image_velocity",
    "message",
];

/// The header: `run`, the varied keys, then the figures.
pub fn header(spec: &SweepSpec) -> String {
    let mut cols = vec!["run".to_string()];
    cols.extend(spec.vary.iter().map(|v| field(&v.key)));
    cols.extend(COLUMNS.iter().map(|c| c.to_string()));
    cols.join(",")
}

/// A field, quoted when it must be.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn flag(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => "true",
        Some(false) => "false",
        None => "",
    }
}

/// One row as a CSV line (no newline).
pub fn line(r: &SweepRow) -> String {
    let mut o = r.run.to_string();
    for v in &r.values {
        let _ = write!(o, ",{}", field(v));
    }
    let _ = write!(
        o,
        ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        r.status,
        r.verdict,
        r.max_ec_last_quarter,
        r.rms_ec,
        r.final_ec,
        r.peak_tau,
        r.theta_error,
        r.saturated_fraction,
        flag(r.condition15),
        flag(r.certificate),
        r.steps,
        r.evaluations,
        r.wall_seconds,
        field(&r.image_velocity),
        field(&r.message)
    );
    o
}

/// The whole file.
pub fn to_string(spec: &SweepSpec, rows: &[SweepRow]) -> String {
    let mut o = header(spec);
    o.push('\n');
    for r in rows {
        o.push_str(&line(r));
        o.push('\n');
    }
    o
}

/// Splits CSV text into records of fields (quoted fields may hold commas, quotes, newlines).
pub fn records(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let (mut rec, mut cur) = (Vec::new(), String::new());
    let (mut quoted, mut chars) = (false, text.chars().peekable());
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => cur.push(c),
            (false, '"') => quoted = true,
            (false, ',') => rec.push(std::mem::take(&mut cur)),
            (false, '\r') => {}
            (false, '\n') => {
                rec.push(std::mem::take(&mut cur));
                out.push(std::mem::take(&mut rec));
            }
            (false, c) => cur.push(c),
        }
    }
    if !cur.is_empty() || !rec.is_empty() {
        rec.push(cur);
        out.push(rec);
    }
    out
}

/// Reads rows back from a file's text made by [`to_string`] for a spec with `n_keys` keys.
pub fn parse_rows(text: &str, n_keys: usize) -> Result<Vec<SweepRow>, String> {
    let recs = records(text);
    let want = 1 + n_keys + COLUMNS.len();
    let num = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
    let flag = |s: &str| match s {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    };
    recs.iter()
        .skip(1)
        .enumerate()
        .map(|(i, f)| {
            if f.len() != want {
                return Err(format!(
                    "line {}: {} fields, expected {want}",
                    i + 2,
                    f.len()
                ));
            }
            let c = &f[1 + n_keys..];
            Ok(SweepRow {
                run: f[0]
                    .parse()
                    .map_err(|_| format!("line {}: bad run index", i + 2))?,
                values: f[1..1 + n_keys].to_vec(),
                status: c[0].clone(),
                verdict: c[1].clone(),
                max_ec_last_quarter: num(&c[2]),
                rms_ec: num(&c[3]),
                final_ec: num(&c[4]),
                peak_tau: num(&c[5]),
                theta_error: num(&c[6]),
                saturated_fraction: num(&c[7]),
                condition15: flag(&c[8]),
                certificate: flag(&c[9]),
                steps: c[10].parse().unwrap_or(0),
                evaluations: c[11].parse().unwrap_or(0),
                wall_seconds: num(&c[12]),
                image_velocity: c[13].clone(),
                message: c[14].clone(),
            })
        })
        .collect()
}

/// The rows of a `sweep.csv` that may have been cut anywhere (a sweep killed while it wrote
/// a line, a full disk): its header must be `spec`'s and its whole lines rows of it; a last
/// line without its newline is a row not finished and is left out. Returns the rows and the
/// length of the text they take (the header and the whole lines).
pub fn finished_rows(text: &str, spec: &SweepSpec) -> Result<(Vec<SweepRow>, usize), String> {
    let whole = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    let want = header(spec);
    match records(whole).first() {
        None => return Err("it has no header line".into()),
        Some(h) if records(&want).first() != Some(h) => {
            return Err(format!("its header is not this sweep's ({want})"))
        }
        Some(_) => {}
    }
    Ok((parse_rows(whole, spec.vary.len())?, whole.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::Vary;

    #[test]
    fn rows_survive_a_round_trip_through_the_file() {
        let spec = SweepSpec::new(
            vec![Vary::parse("robot.q0=[[0.1,1.2],[0.2,1.3]]").unwrap()],
            1,
            1,
        )
        .unwrap();
        let row = SweepRow {
            message: "t = 1 s: \"bad\", really\nbad".into(),
            condition15: Some(true),
            ..SweepRow::refused(3, vec!["[0.1, 1.2]".into()], "singular", String::new())
        };
        let text = to_string(&spec, std::slice::from_ref(&row));
        let back = parse_rows(&text, 1).unwrap();
        assert_eq!(back.len(), 1);
        let b = &back[0];
        assert_eq!(
            (b.run, &b.values, &b.message),
            (3, &row.values, &row.message)
        );
        assert!(b.max_ec_last_quarter.is_nan() && b.condition15 == Some(true));
        assert_eq!(b.certificate, None);
    }
}
