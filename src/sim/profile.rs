//! Piecewise-linear time profiles: throttle and commanded clutch pressures.

/// A piecewise-linear signal through (t, value) points, held constant before
/// the first and after the last point. Its corners are breakpoints the
/// integrator lands on, so the kinks never fall inside a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    points: Vec<(f64, f64)>,
}

impl Profile {
    /// A constant signal.
    pub fn constant(value: f64) -> Self {
        Profile {
            points: vec![(0.0, value)],
        }
    }

    /// A profile through `points`; times must be non-decreasing (a repeated
    /// time is a jump) and every number finite.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, String> {
        if points.is_empty() {
            return Err("a profile needs at least one [time, value] point".into());
        }
        for (i, &(t, v)) in points.iter().enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(format!("point {} is not finite", i + 1));
            }
            if i > 0 && t < points[i - 1].0 {
                return Err(format!(
                    "times must not decrease: point {} at t = {t} comes after t = {}",
                    i + 1,
                    points[i - 1].0
                ));
            }
        }
        Ok(Profile { points })
    }

    /// The (t, value) points.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Value and right derivative at t.
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let p = &self.points;
        if t < p[0].0 {
            return (p[0].1, 0.0);
        }
        // The last segment starting at or before t.
        let i = p.partition_point(|&(ti, _)| ti <= t);
        if i >= p.len() {
            return (p[p.len() - 1].1, 0.0);
        }
        let (t0, v0) = p[i - 1];
        let (t1, v1) = p[i];
        if t1 <= t0 {
            return (v1, 0.0);
        }
        let slope = (v1 - v0) / (t1 - t0);
        (v0 + slope * (t - t0), slope)
    }

    /// The first corner strictly after t.
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.points.iter().map(|p| p.0).find(|&ti| ti > t)
    }

    /// Replaces the profile from `t` on: keeps the signal up to t, continues
    /// from its current value at t, then through `points` (absolute times, all
    /// after t). What a shift controller does when it starts a ramp.
    pub fn rebase(&mut self, t: f64, points: &[(f64, f64)]) {
        let (now, _) = self.eval(t);
        self.points.retain(|p| p.0 < t);
        self.points.push((t, now));
        self.points
            .extend(points.iter().copied().filter(|p| p.0 > t));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let p = Profile::new(vec![(0.0, 1.5), (1.0, 15.0), (1.5, 20.0)]).unwrap();
        assert_eq!(p.eval(-1.0), (1.5, 0.0));
        assert_eq!(p.eval(0.5), (8.25, 13.5));
        assert_eq!(p.eval(1.0), (15.0, 10.0));
        assert_eq!(p.eval(2.0), (20.0, 0.0));
        assert_eq!(p.next_breakpoint(0.0), Some(1.0));
        assert_eq!(p.next_breakpoint(1.5), None);
    }

    #[test]
    fn rejects_decreasing_times() {
        let e = Profile::new(vec![(1.0, 0.0), (0.5, 1.0)]).unwrap_err();
        assert!(e.contains("must not decrease"), "{e}");
    }

    #[test]
    fn rebase_continues_from_the_current_value() {
        let mut p = Profile::constant(20.0);
        p.rebase(2.0, &[(2.1, 6.0), (2.4, 0.0)]);
        assert_eq!(p.eval(1.0).0, 20.0);
        assert_eq!(p.eval(2.0).0, 20.0);
        assert!((p.eval(2.05).0 - 13.0).abs() < 1e-12);
        assert_eq!(p.eval(3.0).0, 0.0);
    }
}
