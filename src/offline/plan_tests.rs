//! Unit tests of plan.

use super::*;
use crate::job::BlockPath;

fn job(points_per_edge: u32, centre: [f64; 3]) -> JobSpec {
    JobSpec {
        path: BlockPath {
            points_per_edge,
            turns: 1,
            centre,
            ..BlockPath::default()
        },
        ..JobSpec::default()
    }
}

#[test]
fn a_plan_is_written_read_back_and_judged_good() {
    let model = RobotModel::m16ib();
    // The default job, the feed timing at 66.6 mm/s: the rows its law gives a turn.
    let job = job(100, BlockPath::default().centre);
    let turn = job.path_for(&model).rows();
    assert!((400..500).contains(&turn), "{turn} rows a turn");
    let mut seen = Vec::new();
    let plan = plan(&model, job, |row| seen.push(row)).unwrap();
    assert_eq!((plan.rows.len() as u64, plan.failure), (turn, None));
    assert_eq!(seen, vec![0, 256], "progress every 256 rows");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.trj");
    plan.write(&out).unwrap();
    let back = trj::read_file(&out, Some(&model)).unwrap();
    assert_eq!(back.rows.len() as u64, turn);
    let report = plan.report(&model, &job, &out);
    assert_eq!(
        (report.task.as_str(), report.profile.as_str()),
        ("full", "exact")
    );
    assert!(report.max_position_error_m < 1e-4, "{report:?}");
    assert_eq!(report.trajectory.rows_out_of_tolerance, 0);
    plan.verdict(&report).unwrap();
    assert!(report.text().starts_with("plan of FANUC M-16iB"));
}

#[test]
fn an_unreachable_placement_is_refused_before_solving_with_every_candidate() {
    let model = RobotModel::m16ib();
    let job = job(10, [0.0, 3.0, 0.3]);
    let Err(PlanRequestError::NoConfiguration(e)) = plan(&model, job, |_| {}) else {
        panic!("a block 3 m away was not refused");
    };
    let text = e.to_string();
    assert!(
        text.contains(
            "branches 0, 1, 2, 3, 4, 5, 6, 7: row 0 (edge 0, 0 % along): the pose is out of reach"
        ),
        "{text}"
    );
    assert!(text.contains("block centre [0.0, 3.0, 0.3]"), "{text}");
}

#[test]
fn an_unreachable_row_stops_the_plan_and_the_header_keeps_the_job() {
    // The seed profile plans from its own guess, without the search.
    let model = RobotModel::m16ib();
    let job = JobSpec {
        profile: Profile::Seed,
        ..job(10, [0.0, 3.0, 0.3])
    };
    let plan = plan(&model, job, |_| {}).unwrap();
    let failed = plan.failure.map(|f| f.row).expect("a row fails");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.trj");
    plan.write(&out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("        40    0.04000 \n"), "{text}");
    assert_eq!(text.lines().count() as u64, 1 + failed);
    let report = plan.report(&model, &job, &out);
    let fault = plan.verdict(&report).unwrap_err().to_string();
    assert!(fault.contains(&format!("row {failed} (turn 0")), "{fault}");
}

#[test]
fn requests_the_file_cannot_hold_are_refused_before_solving() {
    let model = RobotModel::m16ib();
    let mut fine = job(10, BlockPath::default().centre);
    fine.dt = 0.000_001;
    assert!(matches!(
        plan(&model, fine, |_| {}),
        Err(PlanRequestError::DtNotInHeader { .. })
    ));
    let huge = JobSpec {
        path: BlockPath {
            points_per_edge: 1_000_000,
            turns: 4,
            ..BlockPath::default()
        },
        ..JobSpec::default()
    };
    assert!(matches!(
        plan(&model, huge, |_| {}),
        Err(PlanRequestError::TooManyRows {
            rows: 16_000_000,
            ..
        })
    ));
}
