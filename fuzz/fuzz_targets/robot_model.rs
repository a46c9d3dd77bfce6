//! Fuzz target: the robot model parser on arbitrary text. It must never panic, and a model it
//! accepts must hold what the checks promise: finite numbers, min < max, speed, acceleration and
//! jerk limits above 0.

#![no_main]

use deburr::kinematics::RobotModel;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = RobotModel::from_toml_str(text, "fuzz") else {
        return;
    };
    for j in &model.joints {
        for v in [
            j.a,
            j.d,
            j.alpha,
            j.min,
            j.max,
            j.max_speed,
            j.max_accel,
            j.max_jerk,
        ] {
            assert!(v.is_finite(), "an accepted model holds {v}");
        }
        assert!(
            j.min < j.max,
            "accepted crossed limits {} >= {}",
            j.min,
            j.max
        );
        assert!(j.max_speed > 0.0, "accepted speed {}", j.max_speed);
        assert!(j.max_accel > 0.0, "accepted acceleration {}", j.max_accel);
        assert!(j.max_jerk > 0.0, "accepted jerk {}", j.max_jerk);
    }
    assert!(model.tool_rotation.iter().all(|v| v.is_finite()));
    assert!(model.tool_translation.iter().all(|v| v.is_finite()));
});
