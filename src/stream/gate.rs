//! The controller's check of each setpoint before it is accepted: the next sequence number, the
//! same job, a good reach, finite angles inside the limits, a step within each joint's speed
//! limit and a change of step (the second difference) within its acceleration limit. Both
//! differences are taken over the speed-check period (normally the tick period; the plan's dt in
//! a dry run faster than real time). Allocation-free: it runs inside the tick.

use crate::kinematics::{JointConvention, Joints, RobotModel, JOINTS};
use deburr_ipc::{ReachStatusCode, Setpoint};

/// Why a setpoint was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejection {
    /// A later sequence number than the next one: setpoints were lost.
    Gap {
        /// The sequence number the controller expected.
        expected: u64,
    },
    /// A setpoint of another job.
    OtherJob {
        /// The job this controller runs.
        expected: u64,
    },
    /// The planner marked it with a failed reach (on an end-of-job marker: the planner ended the job).
    FailedReach {
        /// The reach status code on the wire.
        code: u32,
    },
    /// A field holds an unknown code.
    Malformed,
    /// A joint angle is NaN or infinite.
    NonFinite {
        /// 0-based joint.
        joint: usize,
    },
    /// A joint angle is outside the model's limits.
    OutsideLimits {
        /// 0-based joint.
        joint: usize,
        /// The angle.
        value: f64,
    },
    /// The step from the last accepted setpoint is faster than the joint's limit.
    TooFast {
        /// 0-based joint.
        joint: usize,
        /// The step in radians.
        step: f64,
        /// The largest allowed step (max speed x period) in radians.
        limit: f64,
    },
    /// The step changes faster than the joint's acceleration limit allows: the second difference
    /// of the last two accepted setpoints and this one.
    AccelerationTooHigh {
        /// 0-based joint.
        joint: usize,
        /// `|q[k] - 2 q[k-1] + q[k-2]|` in radians.
        second_difference: f64,
        /// The largest allowed (max acceleration x period^2) in radians.
        limit: f64,
    },
    /// A joint is outside the robot controller's own stroke (the model's `[controller]`
    /// `min_deg`/`max_deg`, in the controller's convention).
    OutsideStroke {
        /// 0-based controller joint.
        joint: usize,
        /// The controller's angle, degrees.
        value_deg: f64,
    },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Rejection::Gap { expected } => write!(f, "gap: expected seq {expected}"),
            Rejection::OtherJob { expected } => {
                write!(f, "setpoint of another job (this controller runs job {expected:#018x})")
            }
            Rejection::FailedReach { code } => {
                write!(f, "reach failed ({})", super::codes::status_name(code))
            }
            Rejection::Malformed => write!(f, "malformed setpoint (unknown status or flag code)"),
            Rejection::NonFinite { joint } => write!(f, "joint {} is not a finite angle", joint + 1),
            Rejection::OutsideLimits { joint, value } => {
                write!(f, "joint {} = {value:.6} rad is outside its limits", joint + 1)
            }
            Rejection::TooFast { joint, step, limit } => write!(
                f,
                "joint {} steps {step:.6} rad in one tick, above its limit of {limit:.6} rad (max speed x period)",
                joint + 1
            ),
            Rejection::AccelerationTooHigh {
                joint,
                second_difference,
                limit,
            } => write!(
                f,
                "joint {} changes its step by {second_difference:.6} rad from one tick to the next, above its limit of {limit:.6} rad (max acceleration x period^2)",
                joint + 1
            ),
            Rejection::OutsideStroke { joint, value_deg } => write!(
                f,
                "controller joint J{} = {value_deg:.3} deg is outside the robot controller's stroke (the model's [controller] limits)",
                joint + 1
            ),
        }
    }
}

/// What to do with a received setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    /// Take it this tick.
    Accept,
    /// Already consumed (e.g. re-sent by a restarted planner), or, before the job starts, sent
    /// ahead of the planner's (re)start: drop it, count it, keep looking.
    Duplicate,
    /// Refuse it and fault.
    Reject(Rejection),
}

/// The controller's memory of the stream: what comes next and where the arm is.
pub struct SetpointGate {
    convention: JointConvention,
    min: [f64; JOINTS],
    max: [f64; JOINTS],
    max_step: [f64; JOINTS],
    max_second_difference: [f64; JOINTS],
    expected_seq: Option<u64>,
    job: Option<u64>,
    last: Option<[f64; JOINTS]>,
    before_last: Option<[f64; JOINTS]>,
}

impl SetpointGate {
    /// A gate for `model`, with steps and their changes checked over `speed_check_period_s`
    /// seconds.
    pub fn new(model: &RobotModel, speed_check_period_s: f64) -> Self {
        let p = speed_check_period_s;
        SetpointGate {
            convention: model.convention,
            min: std::array::from_fn(|i| model.joints[i].min),
            max: std::array::from_fn(|i| model.joints[i].max),
            max_step: std::array::from_fn(|i| model.joints[i].max_speed * p),
            max_second_difference: std::array::from_fn(|i| model.joints[i].max_accel * p * p),
            expected_seq: None,
            job: None,
            last: None,
            before_last: None,
        }
    }

    /// The next sequence number expected (None before the first setpoint).
    pub fn expected_seq(&self) -> Option<u64> {
        self.expected_seq
    }

    /// Judges `sp` without changing the gate.
    pub fn check(&self, sp: &Setpoint) -> Verdict {
        if let Some(job) = self.job {
            if sp.job_fingerprint != job {
                return Verdict::Reject(Rejection::OtherJob { expected: job });
            }
        }
        match self.expected_seq {
            Some(expected) if sp.seq < expected => return Verdict::Duplicate,
            Some(expected) if sp.seq > expected => {
                return Verdict::Reject(Rejection::Gap { expected })
            }
            Some(_) => {}
            // Before the job starts, only a planner's (re)start may begin it: anything earlier
            // was meant for a controller that went away, and the planner sends it again.
            None => match sp.is_stream_start() {
                Ok(true) => {}
                Ok(false) => return Verdict::Duplicate,
                Err(_) => return Verdict::Reject(Rejection::Malformed),
            },
        }
        match (sp.status(), sp.is_end_of_job()) {
            (Ok(ReachStatusCode::Converged), Ok(_)) => {}
            (Ok(_), Ok(_)) => return Verdict::Reject(Rejection::FailedReach { code: sp.status }),
            _ => return Verdict::Reject(Rejection::Malformed),
        }
        for j in 0..JOINTS {
            let v = sp.joints[j];
            if !v.is_finite() {
                return Verdict::Reject(Rejection::NonFinite { joint: j });
            }
            if v < self.min[j] || v > self.max[j] {
                return Verdict::Reject(Rejection::OutsideLimits { joint: j, value: v });
            }
            if let Some(last) = &self.last {
                let step = (v - last[j]).abs();
                if step > self.max_step[j] {
                    return Verdict::Reject(Rejection::TooFast {
                        joint: j,
                        step,
                        limit: self.max_step[j],
                    });
                }
                if let Some(before) = &self.before_last {
                    let second_difference = (v - 2.0 * last[j] + before[j]).abs();
                    if second_difference > self.max_second_difference[j] {
                        return Verdict::Reject(Rejection::AccelerationTooHigh {
                            joint: j,
                            second_difference,
                            limit: self.max_second_difference[j],
                        });
                    }
                }
            }
        }
        if let Some((joint, value_deg)) = self
            .convention
            .first_outside_limits(&Joints::from(sp.joints))
        {
            return Verdict::Reject(Rejection::OutsideStroke { joint, value_deg });
        }
        Verdict::Accept
    }

    /// Records `sp` as accepted.
    pub fn accept(&mut self, sp: &Setpoint) {
        self.expected_seq = Some(sp.seq + 1);
        self.job = Some(sp.job_fingerprint);
        self.before_last = self.last;
        self.last = Some(sp.joints);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setpoint(seq: u64, start: bool) -> Setpoint {
        let mut sp = Setpoint {
            seq,
            joints: [1.8639, -0.70875, -3.381, -0.73032, 1.8847, 2.0493],
            ..Setpoint::default()
        };
        sp.set_stream_start(start);
        sp
    }

    #[test]
    fn a_job_starts_only_at_a_stream_start_then_runs_in_sequence() {
        let mut gate = SetpointGate::new(&RobotModel::m16ib(), 0.04);
        // Sent ahead of a planner's rewind, meant for a controller that went away.
        assert_eq!(gate.check(&setpoint(865, false)), Verdict::Duplicate);
        let first = setpoint(801, true);
        assert_eq!(gate.check(&first), Verdict::Accept);
        gate.accept(&first);
        assert_eq!(gate.check(&setpoint(801, false)), Verdict::Duplicate);
        assert_eq!(gate.check(&setpoint(802, false)), Verdict::Accept);
        assert_eq!(
            gate.check(&setpoint(803, false)),
            Verdict::Reject(Rejection::Gap { expected: 802 })
        );
    }

    #[test]
    fn bad_setpoints_are_refused_with_the_joint() {
        let mut gate = SetpointGate::new(&RobotModel::m16ib(), 0.04);
        let first = setpoint(0, true);
        gate.accept(&first);
        let mut sp = setpoint(1, false);
        sp.joints[2] = f64::NAN;
        assert_eq!(
            gate.check(&sp),
            Verdict::Reject(Rejection::NonFinite { joint: 2 })
        );
        let mut sp = setpoint(1, false);
        sp.joints[0] += 0.2; // 165 deg/s x 40 ms = 0.115 rad at most
        assert!(matches!(
            gate.check(&sp),
            Verdict::Reject(Rejection::TooFast { joint: 0, .. })
        ));
        let mut sp = setpoint(1, false);
        sp.status = 1;
        assert_eq!(
            gate.check(&sp),
            Verdict::Reject(Rejection::FailedReach { code: 1 })
        );
        let mut sp = setpoint(1, false);
        sp.status = 9;
        assert_eq!(gate.check(&sp), Verdict::Reject(Rejection::Malformed));
    }

    /// The second difference against max acceleration x period^2: J4's 700 deg/s^2 over 40 ms
    /// allow 0.0195 rad; over a dry run's speed-check period the same rule, at that period.
    #[test]
    fn a_change_of_step_above_the_acceleration_limit_is_refused() {
        let model = RobotModel::m16ib();
        let limit = model.joints[3].max_accel * 0.04 * 0.04;
        assert!((limit - 700f64.to_radians() * 0.0016).abs() < 1e-12);
        let at = |seq: u64, j4: f64| {
            let mut sp = setpoint(seq, seq == 0);
            sp.joints[3] += j4;
            sp
        };
        let mut gate = SetpointGate::new(&model, 0.04);
        // Two setpoints give a step but no second difference: not judged.
        gate.accept(&at(0, 0.0));
        assert_eq!(gate.check(&at(1, 0.1)), Verdict::Accept);
        gate.accept(&at(1, 0.1));
        // Steady steps of 0.1 rad: no acceleration.
        assert_eq!(gate.check(&at(2, 0.2)), Verdict::Accept);
        // A step of 0.1 + 0.9 limit: accepted; 0.1 + 1.1 limit: refused, naming J4.
        assert_eq!(gate.check(&at(2, 0.2 + 0.9 * limit)), Verdict::Accept);
        let Verdict::Reject(why) = gate.check(&at(2, 0.2 + 1.1 * limit)) else {
            panic!("accepted");
        };
        assert!(
            matches!(why, Rejection::AccelerationTooHigh { joint: 3, second_difference, limit: l }
                if (second_difference - 1.1 * limit).abs() < 1e-12 && l == limit),
            "{why:?}"
        );
        assert!(
            why.to_string().contains("joint 4 changes its step"),
            "{why}"
        );
        // Braking hard is an acceleration too.
        assert!(matches!(
            gate.check(&at(2, 0.1 + 0.5 * limit)),
            Verdict::Reject(Rejection::AccelerationTooHigh { joint: 3, .. })
        ));
        // Over a 4x longer speed-check period the same change is 16x within the rule.
        let mut slow = SetpointGate::new(&model, 0.16);
        slow.accept(&at(0, 0.0));
        slow.accept(&at(1, 0.1));
        assert_eq!(slow.check(&at(2, 0.2 + 1.1 * limit)), Verdict::Accept);
        assert!(matches!(
            slow.check(&at(2, 0.2 + 17.0 * limit)),
            Verdict::Reject(Rejection::AccelerationTooHigh { .. })
        ));
    }

    #[test]
    fn a_setpoint_outside_the_robot_controllers_stroke_is_refused() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/robots/m16ib20.toml");
        let model =
            RobotModel::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
        let inside = [1.8642, -0.7073, 0.0285, -0.6933, -1.6816, -0.9122];
        let gate = SetpointGate::new(&model, 0.04);
        let mut sp = setpoint(0, true);
        sp.joints = inside;
        assert_eq!(gate.check(&sp), Verdict::Accept);
        // A J3 inside its DH limits whose controller angle (from the ground) is past the stroke.
        let j = model.joints[2];
        let theta3 = (0..=1000)
            .map(|k| j.min + (j.max - j.min) * k as f64 / 1000.0)
            .find(|t| {
                let mut q = inside;
                q[2] = *t;
                model
                    .convention
                    .first_outside_limits(&Joints::from(q))
                    .is_some()
            })
            .expect("a J3 past the controller's stroke within the DH limits");
        sp.joints[2] = theta3;
        match gate.check(&sp) {
            Verdict::Reject(Rejection::OutsideStroke { joint, value_deg }) => {
                assert_eq!(joint, 2);
                let why = Rejection::OutsideStroke { joint, value_deg }.to_string();
                assert!(why.contains("J3") && why.contains("stroke"), "{why}");
            }
            other => panic!("{other:?}"),
        }
    }
}
