//! Where the streaming planner's setpoints come from: the planner solving the path as it goes,
//! or (for production) a pre-recorded, checked trajectory. Both can restart at any row.

use crate::job::{JobSpec, PlannedRow, Planner};
use crate::kinematics::RobotModel;
use deburr_ipc::Setpoint;

/// A restartable, deterministic sequence of planned rows.
pub trait SetpointSource {
    /// Rows in the whole job.
    fn total_rows(&self) -> u64;
    /// Fingerprint of the job, carried in every setpoint.
    fn fingerprint(&self) -> u64;
    /// Positions the source so that the next row it yields is `row` (recomputed, never cached,
    /// so a resumed stream is bit-identical to an uninterrupted one).
    fn seek(&mut self, row: u64);
    /// The next row, `None` at the end of the job. Must not allocate.
    fn next_row(&mut self) -> Option<PlannedRow>;
    /// Does the work of the next row once without yielding it or changing what comes next,
    /// bringing code and data into the caches before a burst; returns how long it took, ns
    /// (0: this source has nothing to warm up). Must not allocate.
    fn warm_up(&mut self) -> u64 {
        0
    }
}

/// The planner as a source: solves each row with reach as it is asked for.
pub struct PlanSource<'m> {
    job: JobSpec,
    planner: Planner<'m>,
    fingerprint: u64,
}

impl<'m> PlanSource<'m> {
    /// A source at row 0 of `job` (which must have passed validation).
    pub fn new(model: &'m RobotModel, job: JobSpec) -> Self {
        PlanSource {
            job,
            planner: Planner::new(model, job),
            fingerprint: job.fingerprint(model),
        }
    }
}

impl SetpointSource for PlanSource<'_> {
    fn total_rows(&self) -> u64 {
        self.job.path.rows()
    }

    fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    fn seek(&mut self, row: u64) {
        if row != self.planner.next_row() {
            // Keeps the planner's closed turn (the free spin's): no new search.
            self.planner.seek(row);
        }
    }

    fn next_row(&mut self) -> Option<PlannedRow> {
        self.planner.next()
    }

    fn warm_up(&mut self) -> u64 {
        self.planner.warm_up()
    }
}

/// The setpoint that carries `row` (publish time and end-of-job flag are set by the caller).
pub fn setpoint_of(row: &PlannedRow, total_rows: u64, fingerprint: u64) -> Setpoint {
    let mut sp = Setpoint {
        seq: row.row,
        publish_time_ns: 0,
        total_rows,
        job_fingerprint: fingerprint,
        solve_ns: row.solve_ns,
        joints: std::array::from_fn(|i| row.outcome.joints[i]),
        position_error_m: row.outcome.position_error,
        orientation_error_rad: row.outcome.orientation_error,
        turn: row.place.turn,
        edge: row.place.edge,
        index_in_edge: row.place.index_in_edge,
        iterations: row.outcome.iterations,
        status: 0,
        end_of_job: 0,
        stream_start: 0,
        reserved: 0,
    };
    sp.set_status(row.outcome.status.into());
    sp.set_end_of_job(row.row + 1 == total_rows);
    sp
}
