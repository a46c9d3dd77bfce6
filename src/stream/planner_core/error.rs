//! Why the streaming planner stops without finishing the job, each with what to do about it.

use super::ledger::Unconfirmed;
use deburr_ipc::IpcError;

/// Why the streaming planner stopped without finishing the job.
#[derive(Debug, Clone, thiserror::Error)]
pub enum PlannerError {
    /// Service set-up or transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// No controller consumed setpoints within the timeout.
    #[error("no controller on {service} {what} within {timeout_s} s (waiting to send seq {seq}); start `deburr controller` with the same --service, or raise --controller-timeout")]
    NoController {
        /// The setpoint service.
        service: String,
        /// What the planner waited for.
        what: &'static str,
        /// The timeout in seconds.
        timeout_s: f64,
        /// The next sequence number to send.
        seq: u64,
    },
    /// The controller runs another job.
    #[error("the controller on {service} is executing another job (fingerprint {theirs:#018x}, this planner's is {ours:#018x}); start the planner with the same job options as the running job, or restart the controller")]
    OtherJob {
        /// The setpoint service.
        service: String,
        /// The controller's job fingerprint.
        theirs: u64,
        /// This planner's job fingerprint.
        ours: u64,
    },
    /// A row failed; the job was ended with an end-of-job marker instead.
    #[error("row {row} (turn {turn}, edge {edge}, index {index}) failed: {status}; the job was ended with an end-of-job marker at seq {row} and the failed setpoint was not published")]
    ReachFailed {
        /// Failed row.
        row: u64,
        /// Its turn.
        turn: u32,
        /// Its edge.
        edge: u32,
        /// Its index in the edge.
        index: u32,
        /// Why reach failed.
        status: &'static str,
    },
    /// A controller went away with setpoints it took, or may have taken, unconfirmed.
    #[error("{}", unaccounted_message(.service, .lookahead, .unconfirmed))]
    Unaccounted {
        /// The setpoint service.
        service: String,
        /// The ring's capacity.
        lookahead: u64,
        /// What is unaccounted for.
        unconfirmed: Unconfirmed,
    },
    /// `--resume-from` past the end of the job.
    #[error("--resume-from {seq}: the job has {total} rows (seq 0 to {last}); accepted a seq below {total}", last = .total.saturating_sub(1))]
    ResumeBeyondEnd {
        /// The seq asked for.
        seq: u64,
        /// Rows in the job.
        total: u64,
    },
    /// `--refill-below` outside 1..=lookahead.
    #[error("--refill-below {refill_below}: accepted 1 to {lookahead} (the lookahead): the planner solves a burst once fewer solved setpoints than this wait to be sent")]
    InvalidRefillMark {
        /// The mark asked for.
        refill_below: u64,
        /// The lookahead.
        lookahead: u64,
    },
    /// The source ran out of rows before the end of the job.
    #[error("the setpoint source ended at row {row}, before the job's {total} rows")]
    SourceEnded {
        /// The row asked for.
        row: u64,
        /// Rows in the job.
        total: u64,
    },
    /// SIGINT or SIGTERM.
    #[error("stopped by a signal at seq {seq}")]
    Interrupted {
        /// The next sequence number that would have been sent.
        seq: u64,
    },
}

fn unaccounted_message(service: &str, lookahead: &u64, u: &Unconfirmed) -> String {
    let took = match u.certainly_through {
        Some(c) => {
            let mut s = format!(
                "seqs {}..={c} were certainly taken from its ring (seq {} was delivered into a ring of {lookahead})",
                u.first,
                c + lookahead
            );
            if u.possibly_through > c {
                s.push_str(&format!(
                    " and {}..={} may have been",
                    c + 1,
                    u.possibly_through
                ));
            }
            s
        }
        None => format!(
            "seqs {}..={} were delivered and may have been taken",
            u.first, u.possibly_through
        ),
    };
    let said = match (u.published_feedback, u.confirmed) {
        (false, _) => "it published no feedback".to_string(),
        (true, None) => "its feedback confirmed none".to_string(),
        (true, Some(c)) => format!("its feedback confirmed up to seq {c}"),
    };
    let next = u.certainly_through.map_or(u.first, |c| c + 1);
    format!(
        "the controller on {service} went away without confirming setpoints: {took}, but {said}; they are not sent to another controller, because the arm may have executed them. Find out which setpoint the arm executed last, then continue with `deburr planner --resume-from SEQ` (SEQ = the first one it has not executed, e.g. {next} if it executed every one it certainly took)"
    )
}
