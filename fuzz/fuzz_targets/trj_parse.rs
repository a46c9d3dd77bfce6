//! Fuzz target: the strict `.trj` reader on arbitrary bytes. It must never panic; whatever it
//! accepts must be exactly what the writer writes (the format is canonical), must read back to
//! the same rows, and the limit check with a model must agree with the reader without one.

#![no_main]

use deburr::kinematics::RobotModel;
use deburr::trj;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn model() -> &'static RobotModel {
    static MODEL: OnceLock<RobotModel> = OnceLock::new();
    MODEL.get_or_init(RobotModel::m16ib)
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let model = model();
    let plain = trj::parse(text, "fuzz", None);
    let limited = trj::parse(text, "fuzz", Some(model));
    match (&plain, &limited) {
        (Ok(p), Ok(l)) => assert_eq!(p, l, "the model changed the rows it accepted"),
        (Err(_), Ok(_)) => panic!("accepted with the model's limits but rejected without"),
        (Ok(p), Err(_)) => assert!(
            p.rows
                .iter()
                .any(|q| model.first_joint_outside_limits(q).is_some()),
            "rejected with the model although every row is inside its limits"
        ),
        (Err(_), Err(_)) => {}
    }
    if let Ok(t) = plain {
        let mut written = Vec::new();
        trj::write_to(&mut written, t.dt, &t.rows).expect("writing to memory cannot fail");
        assert_eq!(
            written.as_slice(),
            data,
            "the reader accepted text the writer would not write"
        );
        let back = trj::parse(std::str::from_utf8(&written).unwrap(), "fuzz", None)
            .expect("the writer's output reads back");
        assert_eq!(back.rows, t.rows);
        assert_eq!(back.dt.to_bits(), t.dt.to_bits());
    }
});
