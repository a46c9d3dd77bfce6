//! Unit tests of the wire types: type names, codes, flags, the feed bounds.

use super::*;
use iceoryx2::prelude::ZeroCopySend;

#[test]
fn type_names_carry_the_layout_version() {
    // SAFETY: `type_name` is only unsafe to discourage implementing it by hand.
    let name = unsafe { <Setpoint as ZeroCopySend>::type_name() };
    assert_eq!(name, SETPOINT_TYPE_NAME);
    assert!(name.ends_with(&format!(".v{SETPOINT_LAYOUT_VERSION}")));
    let name = unsafe { <ControllerFeedback as ZeroCopySend>::type_name() };
    assert_eq!(name, FEEDBACK_TYPE_NAME);
    assert!(name.ends_with(&format!(".v{FEEDBACK_LAYOUT_VERSION}")));
    let name = unsafe { <FeedOverride as ZeroCopySend>::type_name() };
    assert_eq!(name, FEED_TYPE_NAME);
    assert!(name.ends_with(&format!(".v{FEED_LAYOUT_VERSION}")));
    let name = unsafe { <Telemetry as ZeroCopySend>::type_name() };
    assert_eq!(name, TELEMETRY_TYPE_NAME);
    assert!(name.ends_with(&format!(".v{TELEMETRY_LAYOUT_VERSION}")));
}

#[test]
fn a_feed_outside_1_to_100_is_an_error() {
    let feed = |percent| FeedOverride {
        percent,
        ..FeedOverride::default()
    };
    assert_eq!(feed(1).percent(), Ok(1));
    assert_eq!(feed(100).percent(), Ok(100));
    for bad in [0, 101, u32::MAX] {
        let e = feed(bad).percent().unwrap_err();
        assert_eq!(e, WireError::FeedOutOfRange(bad));
        assert!(e.to_string().contains("accepted: 1 to 100"), "{e}");
    }
}

#[test]
fn codes_round_trip_and_unknown_values_are_errors() {
    for s in [
        ReachStatusCode::Converged,
        ReachStatusCode::BudgetExhausted,
        ReachStatusCode::Singular,
        ReachStatusCode::OutsideJointLimits,
    ] {
        assert_eq!(ReachStatusCode::try_from(s.code()), Ok(s));
    }
    for s in [
        ControllerState::Waiting,
        ControllerState::Running,
        ControllerState::Holding,
        ControllerState::Finished,
    ] {
        assert_eq!(ControllerState::try_from(s.code()), Ok(s));
    }
    assert_eq!(
        ReachStatusCode::try_from(4),
        Err(WireError::UnknownReachStatus(4))
    );
    assert_eq!(
        ControllerState::try_from(u32::MAX),
        Err(WireError::UnknownControllerState(u32::MAX))
    );
    let sp = Setpoint {
        end_of_job: 7,
        status: 9,
        ..Setpoint::default()
    };
    assert_eq!(
        sp.is_end_of_job(),
        Err(WireError::InvalidFlag {
            field: "end_of_job",
            value: 7
        })
    );
    assert!(sp
        .status()
        .unwrap_err()
        .to_string()
        .contains("unknown reach status code 9"));
}

#[test]
fn telemetry_codes_are_checked() {
    let t = Telemetry::default();
    assert_eq!(t.setpoint(), None);
    assert_eq!(t.phase(), Ok(MotionPhase::Stopped));
    for p in [
        MotionPhase::Stopped,
        MotionPhase::Running,
        MotionPhase::Stopping,
    ] {
        assert_eq!(MotionPhase::try_from(p.code()), Ok(p));
    }
    let bad = Telemetry {
        state: 9,
        has_command: 2,
        ..t
    };
    assert_eq!(bad.phase(), Err(WireError::UnknownMotionPhase(9)));
    assert!(bad.has_command().is_err());
}

#[test]
fn feedback_none_yet() {
    let fb = ControllerFeedback::default();
    assert_eq!(fb.last_consumed(), None);
    assert_eq!(fb.last_executed(), None);
    assert_eq!(fb.next_seq(), 0);
    assert_eq!(fb.state(), Ok(ControllerState::Waiting));
    let fb = ControllerFeedback {
        last_consumed_seq: 41,
        last_executed_seq: 39,
        ..fb
    };
    assert_eq!(fb.next_seq(), 42);
    assert_eq!(fb.last_executed(), Some(39));
}
