//! A time in a message, with the digits it needs.

use std::fmt;

/// A time in seconds for a message: four decimals from 0.01 s up (or at 0), and at least three
/// significant digits below, so that a fault at 2e-5 s reads "t = 0.0000200 s", not
/// "t = 0.0000 s". Non-finite times print as they are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seconds(pub f64);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.0;
        let decimals = if t == 0.0 || !t.is_finite() || t.abs() >= 0.01 {
            4
        } else {
            // 2 - floor(log10 |t|) decimals give three significant digits; below 1e-12 s a
            // time is round-off, and twelve decimals show that.
            (2.0 - t.abs().log10().floor()).min(14.0) as usize
        };
        write!(f, "{t:.decimals$}")
    }
}

#[cfg(test)]
mod tests {
    use super::Seconds;

    #[test]
    fn small_times_keep_three_significant_digits() {
        assert_eq!(Seconds(2e-5).to_string(), "0.0000200");
        assert_eq!(Seconds(1e-4).to_string(), "0.000100");
        assert_eq!(Seconds(0.0052).to_string(), "0.00520");
        assert_eq!(Seconds(-3.5e-3).to_string(), "-0.00350");
        assert_eq!(Seconds(1e-300).to_string(), format!("{:.14}", 1e-300));
    }

    #[test]
    fn ordinary_times_keep_four_decimals() {
        assert_eq!(Seconds(0.0).to_string(), "0.0000");
        assert_eq!(Seconds(0.052).to_string(), "0.0520");
        assert_eq!(Seconds(12.34567).to_string(), "12.3457");
        assert_eq!(Seconds(f64::NAN).to_string(), "NaN");
        assert_eq!(Seconds(f64::INFINITY).to_string(), "inf");
    }
}
