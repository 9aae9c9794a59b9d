//! Stirrer speed schedules: `rpm(t)` and its exact integral, the rotation angle `angle(t)`.
//!
//! A schedule is a list of phases (speed, duration). With a finite motor acceleration the speed
//! ramps linearly from its current value to each phase's speed at that rate, starting at the
//! phase boundary (and from rest at `t = 0`); a ramp longer than its phase carries on from where
//! it got to. Without an acceleration limit the speed jumps. After the last phase the speed stays
//! at its last value. Internally the schedule is a piecewise-linear speed curve, so `angle(t)` is
//! a sum of trapezoids: exact, not a quadrature.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

/// One phase of a schedule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// Target speed [rpm] (negative turns the other way).
    pub rpm: f64,
    /// Duration [s].
    pub duration: f64,
}

/// An invalid schedule.
#[derive(Debug, Clone, PartialEq)]
pub enum ScheduleError {
    /// No phases.
    Empty,
    /// A duration that is negative or not finite.
    BadDuration {
        /// Phase index.
        phase: usize,
        /// The value [s].
        value: f64,
    },
    /// A speed that is not finite.
    BadSpeed {
        /// Phase index.
        phase: usize,
    },
    /// An acceleration that is not positive.
    BadAcceleration(f64),
}

impl fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScheduleError::Empty => write!(f, "the speed schedule has no phases; give at least one `(rpm, duration)`"),
            ScheduleError::BadDuration { phase, value } => {
                write!(f, "phase {phase} of the speed schedule has duration {value} s; it must be at least 0 s")
            }
            ScheduleError::BadSpeed { phase } => {
                write!(f, "phase {phase} of the speed schedule has a non-finite speed")
            }
            ScheduleError::BadAcceleration(a) => {
                write!(f, "motor acceleration {a} rpm/s must be above 0 (leave it out for instant speed changes)")
            }
        }
    }
}

impl std::error::Error for ScheduleError {}

/// A stirrer speed schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedSchedule {
    phases: Vec<Phase>,
    /// Motor acceleration [rpm/s]; `None` = instant changes.
    acceleration: Option<f64>,
    /// Knots `(t [s], rpm)` of the piecewise-linear speed curve.
    knots: Vec<(f64, f64)>,
    /// Angle [rad] at each knot.
    angles: Vec<f64>,
}

const RPM_TO_RAD_PER_S: f64 = 2.0 * PI / 60.0;

impl SpeedSchedule {
    /// A constant speed [rpm].
    pub fn constant(rpm: f64) -> Self {
        Self::phases(vec![Phase { rpm, duration: 0.0 }], None).expect("a finite constant speed is valid")
    }

    /// Phases with an optional motor acceleration [rpm/s].
    pub fn phases(phases: Vec<Phase>, acceleration: Option<f64>) -> Result<Self, ScheduleError> {
        if phases.is_empty() {
            return Err(ScheduleError::Empty);
        }
        for (k, p) in phases.iter().enumerate() {
            if !(p.duration >= 0.0 && p.duration.is_finite()) {
                return Err(ScheduleError::BadDuration { phase: k, value: p.duration });
            }
            if !p.rpm.is_finite() {
                return Err(ScheduleError::BadSpeed { phase: k });
            }
        }
        if let Some(a) = acceleration {
            if !(a > 0.0 && a.is_finite()) {
                return Err(ScheduleError::BadAcceleration(a));
            }
        }
        let mut knots = Vec::new();
        let mut t = 0.0;
        let mut v = match acceleration {
            Some(_) => 0.0,
            None => phases[0].rpm,
        };
        knots.push((0.0, v));
        for p in &phases {
            // Hold the current speed up to the phase boundary.
            if knots.last() != Some(&(t, v)) {
                knots.push((t, v));
            }
            match acceleration {
                None => {
                    if p.rpm != v {
                        knots.push((t, p.rpm));
                        v = p.rpm;
                    }
                }
                Some(a) => {
                    let ramp = (p.rpm - v).abs() / a;
                    if ramp <= p.duration {
                        if ramp > 0.0 {
                            knots.push((t + ramp, p.rpm));
                        }
                        v = p.rpm;
                    } else {
                        v += (p.rpm - v).signum() * a * p.duration;
                        knots.push((t + p.duration, v));
                    }
                }
            }
            t += p.duration;
        }
        knots.push((t, v));
        let mut angles = vec![0.0; knots.len()];
        for k in 1..knots.len() {
            let (t0, r0) = knots[k - 1];
            let (t1, r1) = knots[k];
            angles[k] = angles[k - 1] + 0.5 * (r0 + r1) * (t1 - t0) * RPM_TO_RAD_PER_S;
        }
        Ok(Self { phases, acceleration, knots, angles })
    }

    /// The paper's three-phase scheme: 400, 100, 400 rpm for 20 s each, durations multiplied by
    /// `time_scale` (e.g. 0.01 for a short run), instant speed changes.
    pub fn three_phase_400_100_400(time_scale: f64) -> Self {
        let d = 20.0 * time_scale;
        Self::phases(
            vec![
                Phase { rpm: 400.0, duration: d },
                Phase { rpm: 100.0, duration: d },
                Phase { rpm: 400.0, duration: d },
            ],
            None,
        )
        .expect("the preset is valid")
    }

    /// The same schedule started `t0` [s] later: the stirrer rests until `t0`, then runs this
    /// schedule (with its motor ramp, from rest) as if `t0` were its time 0. It is how a motion
    /// is started after a settle of a length known only once it is over (see
    /// `World::start_motion` in `granmix-sim`).
    ///
    /// ```
    /// use granmix_tool::SpeedSchedule;
    /// let s = SpeedSchedule::constant(60.0).delayed(0.5).unwrap();
    /// assert_eq!(s.rpm(0.25), 0.0);
    /// assert_eq!(s.rpm(0.75), 60.0);
    /// assert!((s.angle(1.5) - std::f64::consts::TAU).abs() < 1e-12); // one turn in the second after 0.5 s
    /// ```
    pub fn delayed(&self, t0: f64) -> Result<Self, ScheduleError> {
        let mut phases = Vec::with_capacity(self.phases.len() + 1);
        phases.push(Phase { rpm: 0.0, duration: t0 });
        phases.extend_from_slice(&self.phases);
        Self::phases(phases, self.acceleration).map_err(|e| match e {
            ScheduleError::BadDuration { phase, value } if phase > 0 => {
                ScheduleError::BadDuration { phase: phase - 1, value }
            }
            ScheduleError::BadSpeed { phase } if phase > 0 => ScheduleError::BadSpeed { phase: phase - 1 },
            e => e,
        })
    }

    /// The phases as given.
    pub fn phase_list(&self) -> &[Phase] {
        &self.phases
    }

    /// Motor acceleration [rpm/s], if limited.
    pub fn acceleration(&self) -> Option<f64> {
        self.acceleration
    }

    /// Total duration of the phases [s].
    pub fn duration(&self) -> f64 {
        self.phases.iter().map(|p| p.duration).sum()
    }

    /// Index of the knot segment containing `t` (the last one at or before `t`).
    fn segment(&self, t: f64) -> usize {
        // Last knot with time <= t; at a jump (two knots at one time) the later one wins.
        let k = self.knots.partition_point(|&(tk, _)| tk <= t);
        k.saturating_sub(1)
    }

    /// Speed at time `t` [rpm] (for `t < 0`, the speed at 0).
    pub fn rpm(&self, t: f64) -> f64 {
        let t = t.max(0.0);
        let k = self.segment(t);
        if k + 1 >= self.knots.len() {
            return self.knots[k].1;
        }
        let (t0, r0) = self.knots[k];
        let (t1, r1) = self.knots[k + 1];
        if t1 <= t0 {
            return r1;
        }
        r0 + (r1 - r0) * (t - t0) / (t1 - t0)
    }

    /// Angular speed at time `t` [rad/s].
    pub fn omega(&self, t: f64) -> f64 {
        self.rpm(t) * RPM_TO_RAD_PER_S
    }

    /// Rotation angle at time `t` [rad], the exact integral of `omega` from 0.
    pub fn angle(&self, t: f64) -> f64 {
        let t = t.max(0.0);
        let k = self.segment(t);
        let (t0, r0) = self.knots[k];
        let r = self.rpm(t);
        self.angles[k] + 0.5 * (r0 + r) * (t - t0) * RPM_TO_RAD_PER_S
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fine trapezoidal quadrature of `omega`, to check `angle`.
    fn quadrature(s: &SpeedSchedule, t: f64) -> f64 {
        let n = 200_000;
        let h = t / n as f64;
        (0..n).map(|k| 0.5 * (s.omega(k as f64 * h) + s.omega((k + 1) as f64 * h)) * h).sum()
    }

    #[test]
    fn constant_speed_angle_is_linear() {
        let s = SpeedSchedule::constant(400.0);
        assert_eq!(s.rpm(3.0), 400.0);
        assert!((s.angle(0.15) - 2.0 * PI).abs() < 1e-12, "400 rpm turns once in 0.15 s");
    }

    #[test]
    fn preset_gives_400_100_400_at_the_right_times() {
        let s = SpeedSchedule::three_phase_400_100_400(1.0);
        for (t, rpm) in
            [(0.0, 400.0), (19.99, 400.0), (20.0, 100.0), (39.99, 100.0), (40.0, 400.0), (59.9, 400.0), (70.0, 400.0)]
        {
            assert_eq!(s.rpm(t), rpm, "t = {t}");
        }
        assert_eq!(s.duration(), 60.0);
        // 20 s × (400 + 100 + 400) rpm = 300 revolutions.
        assert!((s.angle(60.0) - 300.0 * 2.0 * PI).abs() < 1e-9);
        let short = SpeedSchedule::three_phase_400_100_400(0.01);
        assert_eq!(short.rpm(0.21), 100.0);
        assert_eq!(short.rpm(0.41), 400.0);
    }

    #[test]
    fn ramps_respect_the_motor_acceleration() {
        let a = 1000.0; // rpm/s
        let s = SpeedSchedule::phases(
            vec![
                Phase { rpm: 400.0, duration: 1.0 },
                Phase { rpm: 100.0, duration: 1.0 },
                Phase { rpm: 400.0, duration: 0.2 },
            ],
            Some(a),
        )
        .unwrap();
        assert_eq!(s.rpm(0.0), 0.0);
        assert!((s.rpm(0.2) - 200.0).abs() < 1e-9);
        assert_eq!(s.rpm(0.5), 400.0);
        assert!((s.rpm(1.15) - 250.0).abs() < 1e-9);
        assert_eq!(s.rpm(1.5), 100.0);
        // The last phase is shorter than its 0.3 s ramp: it ends at 100 + 200 = 300 rpm.
        assert!((s.rpm(2.2) - 300.0).abs() < 1e-9);
        assert!((s.rpm(5.0) - 300.0).abs() < 1e-9);
        let dt = 1e-4;
        for k in 0..25_000 {
            let t = k as f64 * dt;
            assert!((s.rpm(t + dt) - s.rpm(t)).abs() <= a * dt * (1.0 + 1e-9), "t = {t}");
        }
        for t in [0.1, 0.37, 1.0, 1.2, 2.05, 2.5] {
            assert!((s.angle(t) - quadrature(&s, t)).abs() < 1e-6, "t = {t}");
        }
    }

    #[test]
    fn bad_schedules_are_refused() {
        assert_eq!(SpeedSchedule::phases(vec![], None).unwrap_err(), ScheduleError::Empty);
        assert!(SpeedSchedule::phases(vec![Phase { rpm: 1.0, duration: -1.0 }], None).is_err());
        assert!(SpeedSchedule::phases(vec![Phase { rpm: 1.0, duration: 1.0 }], Some(0.0)).is_err());
    }
}
