//! What the planner knows of the setpoints one controller took: what it delivered, what the ring
//! holds at most, and what the controller's feedback confirmed.
//!
//! The ring is the controller's subscriber buffer of `lookahead` setpoints, with no safe
//! overflow: a send waits while it is full. So a delivery of seq S proves that the ring had room,
//! that is, at most `lookahead - 1` of the earlier deliveries were still in it: every seq up to
//! `S - lookahead` of this controller's stream had been taken out. (Setpoints an earlier planner
//! left in the ring sit in front of ours and only make the bound safer.)

use deburr_ipc::ControllerFeedback;

/// Setpoints a controller took, or may have taken, that its feedback never confirmed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unconfirmed {
    /// The first seq not confirmed.
    pub first: u64,
    /// The last seq certainly taken (`None`: none is certain, but the controller never published
    /// feedback, so any delivered one may have been).
    pub certainly_through: Option<u64>,
    /// The last seq delivered to it (it may have taken up to here).
    pub possibly_through: u64,
    /// The last seq its feedback confirmed consumed (`None`: none, or no feedback at all).
    pub confirmed: Option<u64>,
    /// Whether it published any feedback.
    pub published_feedback: bool,
}

/// One controller's account, from the planner's (re)start of the stream for it.
#[derive(Clone, Copy, Debug)]
pub struct Ledger {
    lookahead: u64,
    first_delivered: Option<u64>,
    last_delivered: Option<u64>,
    confirmed: Option<u64>,
    executed: Option<u64>,
    feedback_seen: bool,
    controller_id: Option<u32>,
}

impl Ledger {
    /// An empty account for a ring of `lookahead` setpoints.
    pub fn new(lookahead: u64) -> Self {
        Ledger {
            lookahead: lookahead.max(1),
            first_delivered: None,
            last_delivered: None,
            confirmed: None,
            executed: None,
            feedback_seen: false,
            controller_id: None,
        }
    }

    /// The controller's process id, once its feedback has named it.
    pub fn controller_id(&self) -> Option<u32> {
        self.controller_id
    }

    /// Whether `fb` comes from another controller than the one this account is about.
    pub fn is_other_controller(&self, fb: &ControllerFeedback) -> bool {
        matches!(self.controller_id, Some(id) if fb.controller_id != 0 && fb.controller_id != id)
    }

    /// `seq` was delivered into the controller's ring (sends are in order, without gaps).
    pub fn delivered(&mut self, seq: u64) {
        self.first_delivered.get_or_insert(seq);
        self.last_delivered = Some(seq);
    }

    /// Whether anything was delivered to it.
    pub fn delivered_any(&self) -> bool {
        self.last_delivered.is_some()
    }

    /// Takes in the controller's feedback (of this job).
    pub fn feedback(&mut self, fb: &ControllerFeedback) {
        self.feedback_seen = true;
        if fb.controller_id != 0 {
            self.controller_id = Some(fb.controller_id);
        }
        if let Some(c) = fb.last_consumed() {
            self.confirmed = Some(self.confirmed.map_or(c, |old| old.max(c)));
            // Executed beyond consumed would contradict itself: never trust more than consumed.
            if let Some(e) = fb.last_executed() {
                let e = e.min(c);
                self.executed = Some(self.executed.map_or(e, |old| old.max(e)));
            }
        }
    }

    /// The last seq the controller certainly took out of the ring.
    pub fn certainly_taken(&self) -> Option<u64> {
        let (first, last) = (self.first_delivered?, self.last_delivered?);
        last.checked_sub(self.lookahead).filter(|&s| s >= first)
    }

    /// The last seq its feedback says the commanded motion reached.
    pub fn executed(&self) -> Option<u64> {
        self.executed
    }

    /// What it took, or may have taken, without confirming: `None` when everything it may
    /// have consumed is confirmed. A controller that published feedback is trusted for what it
    /// did not take (it announces each take before the next); one that published none may have
    /// taken anything it was delivered.
    pub fn unconfirmed(&self) -> Option<Unconfirmed> {
        let (first_delivered, last_delivered) = (self.first_delivered?, self.last_delivered?);
        let certain = self.certainly_taken();
        let beyond_confirmed = match (certain, self.confirmed) {
            (Some(t), Some(c)) => t > c,
            (Some(_), None) => true,
            (None, _) => false,
        };
        (beyond_confirmed || !self.feedback_seen).then(|| Unconfirmed {
            first: self
                .confirmed
                .map_or(first_delivered, |c| (c + 1).max(first_delivered)),
            certainly_through: certain,
            possibly_through: last_delivered,
            confirmed: self.confirmed,
            published_feedback: self.feedback_seen,
        })
    }
}
