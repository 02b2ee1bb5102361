//! The summary's figures of a run, kept up to date as its rows arrive, so that a run whose rows
//! go to disk (or nowhere, in a sweep) holds none of them in memory: only a few numbers and the
//! part of the last quarter's error that can still be its maximum.

use std::collections::VecDeque;

use super::columns::{Column, EC1, EC2, RHO, S1, S2, T, TAU1, TAU2, THETA, YCD1, YCD2};

/// Column positions the figures read (None when a table lacks the column).
#[derive(Clone, Debug, Default)]
struct Positions {
    t: usize,
    ec: Option<(usize, usize)>,
    ycd: Option<(usize, usize)>,
    s: Option<(usize, usize)>,
    tau: Option<(usize, usize)>,
    rho: Option<usize>,
    theta: Vec<usize>,
}

impl Positions {
    fn new(columns: &[String], n_params: usize) -> Self {
        let at = |c: &Column| c.position(columns);
        let pair = |a: &Column, b: &Column| at(a).zip(at(b));
        Self {
            t: at(&T).unwrap_or(0),
            ec: pair(&EC1, &EC2),
            ycd: pair(&YCD1, &YCD2),
            s: pair(&S1, &S2),
            tau: pair(&TAU1, &TAU2),
            rho: at(&RHO),
            theta: (1..=n_params)
                .filter_map(|i| THETA.position(columns, i))
                .collect(),
        }
    }
}

/// max that keeps a NaN (f64::max drops it: a NaN torque would read as 0).
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The largest |e_c| over the rows with t >= 0.75 t_last, as t_last grows: a deque of the rows
/// that can still be the maximum (each larger than every later one), so its length stays far
/// below the row count unless the error falls monotonically.
#[derive(Clone, Debug, Default)]
struct LastQuarterMax {
    candidates: VecDeque<(f64, f64)>,
    /// The time of the last NaN error (it makes the maximum NaN while in the window).
    nan_at: Option<f64>,
}

impl LastQuarterMax {
    fn push(&mut self, t: f64, e: f64) {
        if e.is_nan() {
            self.nan_at = Some(t);
        } else {
            while self.candidates.back().is_some_and(|&(_, b)| b <= e) {
                self.candidates.pop_back();
            }
            self.candidates.push_back((t, e));
        }
        self.forget_before(0.75 * t);
    }

    fn forget_before(&mut self, start: f64) {
        while self.candidates.front().is_some_and(|&(t, _)| t < start) {
            self.candidates.pop_front();
        }
    }

    fn max(&self, t_last: f64) -> f64 {
        if self.nan_at.is_some_and(|t| t >= 0.75 * t_last) {
            return f64::NAN;
        }
        self.candidates.front().map_or(0.0, |&(_, e)| e)
    }
}

/// The running figures of one run's rows (see [`super::Summary`] for their meaning).
#[derive(Clone, Debug)]
pub struct Tally {
    at: Positions,
    epsilon: f64,
    rows: usize,
    last_t: f64,
    last_ec: f64,
    peak_ec: f64,
    sum_ec2: f64,
    last_quarter: LastQuarterMax,
    peak_tau: f64,
    peak_rho: f64,
    /// min and max of y*_c's two coordinates.
    desired_box: [(f64, f64); 2],
    /// The first row time of the current run of rows with |s| <= epsilon.
    inside_since: Option<f64>,
    theta_last: Vec<f64>,
}

impl Tally {
    /// A tally for rows with these `columns`, `n_params` theta-hat columns, and the boundary
    /// layer's `epsilon`.
    pub fn new(columns: &[String], n_params: usize, epsilon: f64) -> Self {
        Self {
            at: Positions::new(columns, n_params),
            epsilon,
            rows: 0,
            last_t: 0.0,
            last_ec: f64::NAN,
            peak_ec: 0.0,
            sum_ec2: 0.0,
            last_quarter: LastQuarterMax::default(),
            peak_tau: 0.0,
            peak_rho: 0.0,
            desired_box: [(f64::INFINITY, f64::NEG_INFINITY); 2],
            inside_since: None,
            theta_last: Vec::new(),
        }
    }

    /// Takes one row (rows arrive in time order).
    pub fn push(&mut self, row: &[f64]) {
        let get = |i: usize| row.get(i).copied().unwrap_or(f64::NAN);
        let t = get(self.at.t);
        self.rows += 1;
        self.last_t = t;
        if let Some((a, b)) = self.at.ec {
            let e = get(a).hypot(get(b));
            self.last_ec = e;
            self.peak_ec = nan_max(self.peak_ec, e);
            self.sum_ec2 += e * e;
            self.last_quarter.push(t, e);
        }
        if let Some((a, b)) = self.at.tau {
            self.peak_tau = nan_max(nan_max(self.peak_tau, get(a).abs()), get(b).abs());
        }
        if let Some(i) = self.at.rho {
            self.peak_rho = nan_max(self.peak_rho, get(i));
        }
        if let Some((a, b)) = self.at.ycd {
            for (k, v) in [get(a), get(b)].into_iter().enumerate() {
                let (lo, hi) = &mut self.desired_box[k];
                *lo = lo.min(v);
                *hi = hi.max(v);
            }
        }
        if let Some((a, b)) = self.at.s {
            // A NaN |s| is not inside the layer.
            if get(a).hypot(get(b)) <= self.epsilon {
                self.inside_since.get_or_insert(t);
            } else {
                self.inside_since = None;
            }
        }
        self.theta_last.clear();
        self.theta_last
            .extend(self.at.theta.iter().map(|&i| get(i)));
    }

    /// Rows taken.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The last row's time (None before the first row).
    pub fn last_t(&self) -> Option<f64> {
        (self.rows > 0).then_some(self.last_t)
    }

    /// (final, peak, max over the last quarter of the time reached, RMS) of |e_c|; the final
    /// value is NaN without rows.
    pub fn error_figures(&self) -> (f64, f64, f64, f64) {
        let rms = if self.rows == 0 {
            0.0
        } else {
            (self.sum_ec2 / self.rows as f64).sqrt()
        };
        let max_last = self.last_quarter.max(self.last_t);
        (self.last_ec, self.peak_ec, max_last, rms)
    }

    /// The largest |tau_i| (NaN if a torque was NaN).
    pub fn peak_tau(&self) -> f64 {
        self.peak_tau
    }

    /// The largest rho.
    pub fn peak_rho(&self) -> f64 {
        self.peak_rho
    }

    /// The diagonal of the box that holds y*_c over the rows (0 without rows).
    pub fn desired_extent(&self) -> f64 {
        let side = |(lo, hi): (f64, f64)| if hi >= lo { hi - lo } else { 0.0 };
        side(self.desired_box[0]).hypot(side(self.desired_box[1]))
    }

    /// The verdict's default tolerance: a tenth of [`Tally::desired_extent`], but at least a
    /// thousandth of the peak |e_c|, so that a fixed target (a desired curve of no extent, a
    /// regulation task) is "tracked" once the error has fallen a thousandfold, not never.
    pub fn default_tolerance(&self) -> f64 {
        0.1 * self.desired_extent().max(1e-2 * self.peak_ec)
    }

    /// The first row time after which |s| stays within epsilon to the last row.
    pub fn boundary_layer_entry(&self) -> Option<f64> {
        self.inside_since
    }

    /// theta-hat in the last row (empty without rows).
    pub fn final_theta(&self) -> &[f64] {
        &self.theta_last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols() -> Vec<String> {
        let mut c: Vec<String> = [&T, &EC1, &EC2, &S1, &S2, &TAU1, &TAU2, &RHO]
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        c.push(THETA.name(1));
        c
    }

    /// The running figures equal the ones computed over all rows at once, on rows whose error
    /// rises and falls (the last-quarter maximum moves as t grows).
    #[test]
    fn matches_whole_table_figures() {
        let mut tally = Tally::new(&cols(), 1, 0.05);
        let mut rows = Vec::new();
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let e = (0.7 * t).sin().abs() * (-0.05 * t).exp() + 0.01 * (13.0 * t).cos();
            let s = if t > 12.5 { 0.01 } else { 0.2 };
            let row = vec![t, e, 0.5 * e, s, 0.0, -3.0 * e, e, 2.0 + e, t];
            tally.push(&row);
            rows.push(row);
        }
        let en: Vec<f64> = rows.iter().map(|r| r[1].hypot(r[2])).collect();
        let t_last = rows.last().unwrap()[0];
        let max_last = rows
            .iter()
            .zip(&en)
            .filter(|(r, _)| r[0] >= 0.75 * t_last)
            .map(|(_, e)| *e)
            .fold(0.0, f64::max);
        let rms = (en.iter().map(|e| e * e).sum::<f64>() / en.len() as f64).sqrt();
        let (last, peak, ml, r) = tally.error_figures();
        assert_eq!(last, *en.last().unwrap());
        assert_eq!(peak, en.iter().copied().fold(0.0, f64::max));
        assert_eq!(ml, max_last);
        assert!((r - rms).abs() <= 1e-15 * rms);
        let peak_tau = rows
            .iter()
            .map(|r| r[5].abs().max(r[6].abs()))
            .fold(0.0, f64::max);
        assert_eq!(tally.peak_tau(), peak_tau);
        let first_inside = rows.iter().find(|r| r[0] > 12.5).unwrap()[0];
        assert_eq!(tally.boundary_layer_entry(), Some(first_inside));
        assert_eq!(tally.final_theta(), &[t_last]);
        // A falling error keeps every row as a candidate, but only those of the last quarter.
        assert!(tally.last_quarter.candidates.len() <= 500);
    }

    /// A NaN in the last quarter makes its maximum NaN; an earlier one only the peak.
    #[test]
    fn nan_is_reported_not_dropped() {
        let mut tally = Tally::new(&cols(), 1, 0.05);
        for k in 0..100 {
            let e = if k == 10 { f64::NAN } else { 1.0 };
            tally.push(&[k as f64, e, 0.0, 1.0, 0.0, e, 0.0, 0.0, 0.0]);
        }
        let (_, peak, last_quarter, _) = tally.error_figures();
        assert!(peak.is_nan() && tally.peak_tau().is_nan());
        assert_eq!(last_quarter, 1.0);
        tally.push(&[100.0, f64::NAN, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(tally.error_figures().2.is_nan());
        assert_eq!(tally.boundary_layer_entry(), None);
    }
}
