//! The deburr side of the wire's codes: the one mapping between the reach's [`ReachStatus`] and
//! the setpoint's [`ReachStatusCode`] (`deburr-ipc` owns the codes and knows nothing of deburr;
//! the reach owns the names).

use crate::kinematics::ReachStatus;
use deburr_ipc::ReachStatusCode;

impl From<ReachStatus> for ReachStatusCode {
    fn from(status: ReachStatus) -> ReachStatusCode {
        match status {
            ReachStatus::Converged => ReachStatusCode::Converged,
            ReachStatus::BudgetExhausted => ReachStatusCode::BudgetExhausted,
            ReachStatus::Singular => ReachStatusCode::Singular,
            ReachStatus::OutsideJointLimits => ReachStatusCode::OutsideJointLimits,
        }
    }
}

impl From<ReachStatusCode> for ReachStatus {
    fn from(code: ReachStatusCode) -> ReachStatus {
        match code {
            ReachStatusCode::Converged => ReachStatus::Converged,
            ReachStatusCode::BudgetExhausted => ReachStatus::BudgetExhausted,
            ReachStatusCode::Singular => ReachStatus::Singular,
            ReachStatusCode::OutsideJointLimits => ReachStatus::OutsideJointLimits,
        }
    }
}

/// The name of the reach status a setpoint carries as `code`, or `unknown status`.
pub fn status_name(code: u32) -> &'static str {
    ReachStatusCode::try_from(code).map_or("unknown status", |c| ReachStatus::from(c).as_str())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_maps_there_and_back_to_distinct_codes() {
        let mut codes: Vec<u32> = ReachStatus::ALL
            .into_iter()
            .map(|s| {
                let code = ReachStatusCode::from(s);
                assert_eq!(ReachStatus::from(code), s);
                assert_eq!(status_name(code.code()), s.as_str());
                code.code()
            })
            .collect();
        codes.dedup();
        assert_eq!(codes.len(), ReachStatus::ALL.len());
        assert_eq!(status_name(9), "unknown status");
    }
}
