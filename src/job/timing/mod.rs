//! The timing law along the edges: which spacing the rows get ([`Timing`]: the feed law, the
//! exact profile's default; the smooth rest-to-rest law over `points_per_edge` rows; or the first
//! version's uniform steps) and, for the smooth law, how long its ramps are, chosen from the
//! robot's joint limits.
//!
//!
//! How the smooth law's ramps are chosen is [`ramp`]'s; the feed-timed law (a job with a feed:
//! time-optimal under the joints' bounds where the path is, jerk-limited) is [`feed`]'s, on
//! [`topp`]'s profile.

pub(crate) mod feed;
mod joint_grid;
pub(crate) mod ramp;
pub(crate) mod topp;

pub use feed::{feed_law_cached, EdgeLaw, FeedLaw, DEFAULT_FEED_MM_S};
pub use ramp::{smooth_ramp_cached, RampChoice, TARGET_RATIO, TARGET_SPEED_RATIO};
pub use topp::ToppLaw;

use super::fingerprint::Fnv1a;
use super::path::{BlockPath, PathKey, Spacing};
use super::planner::{JobSpec, Profile};
use super::setting::InvalidValue;
use crate::kinematics::{ReachConfig, RobotModel, TaskMode, UnknownName};

/// How the rows are timed along each edge. Its names (job config, command line, reports) and
/// codes (the job fingerprint) are [`Timing::name`] and [`Timing::code`], parsed back by
/// `str::parse`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Timing {
    /// At rest at each corner, jerk-limited ramps sized for the robot's limits, constant feed
    /// (arc length per second) between, over `points_per_edge` rows an edge (the default before
    /// the feed law).
    Smooth,
    /// Row k of N at k/N of the x-y line between the corners: the first version's plans, byte
    /// for byte, kept for comparison (full feed at the corners).
    Uniform,
    /// The tool at the feed (`feed_mm_s`, default [`DEFAULT_FEED_MM_S`]) along the edge, at rest
    /// at each corner, time-optimal under the joints' limits where the path is: each edge gets
    /// the rows its time needs (the default).
    #[default]
    Feed,
}

impl Timing {
    /// Every timing, in the order of their codes.
    pub const ALL: [Timing; 3] = [Timing::Smooth, Timing::Uniform, Timing::Feed];

    /// The name in the job config, on the command line and in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Timing::Smooth => "smooth",
            Timing::Uniform => "uniform",
            Timing::Feed => "feed",
        }
    }

    /// What the timing is, in a few words (`--help`, the commented job config).
    pub const fn summary(self) -> &'static str {
        match self {
            Timing::Smooth => {
                "points-per-edge rows an edge, at rest at each corner, jerk-limited ramps sized for the robot's limits, constant feed between"
            }
            Timing::Uniform => {
                "points-per-edge equal x-y steps an edge, full feed at the corners: the first version's plans"
            }
            Timing::Feed => {
                "the tool at the feed (feed-mm-s, 66.6 mm/s by default) along the edge, slowed only where a joint limit binds, at rest at each corner (the default)"
            }
        }
    }

    /// The code hashed into a job's fingerprint; stable across versions (never renumber).
    pub const fn code(self) -> u64 {
        match self {
            Timing::Smooth => 0,
            Timing::Uniform => 1,
            Timing::Feed => 2,
        }
    }

    /// Whether the rows per edge are `points_per_edge` (smooth and uniform) rather than the
    /// feed law's own.
    pub const fn uses_points_per_edge(self) -> bool {
        !matches!(self, Timing::Feed)
    }
}

impl std::fmt::Display for Timing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Timing {
    type Err = UnknownName;

    fn from_str(name: &str) -> Result<Timing, UnknownName> {
        UnknownName::find("timing", name, &Timing::ALL, |t| t.name())
    }
}

/// `path` with the spacing `timing` gives its rows on `model` at time step `dt`, the reach in
/// `task`, the model's start guess if it has one, and everything else the job's defaults: the targets of a file planned so (for the
/// checks of `deburr check`, replay and the pictures, which know only the file and the flags).
pub fn timed_layout(
    model: &RobotModel,
    path: &BlockPath,
    dt: f64,
    task: TaskMode,
    timing: Timing,
) -> BlockPath {
    let defaults = JobSpec::default();
    JobSpec {
        path: *path,
        dt,
        reach: ReachConfig {
            task,
            ..ReachConfig::default()
        },
        timing,
        // The model's own start guess, as the plan took it (another arm, another branch).
        initial_guess: model.start_guess.unwrap_or(defaults.initial_guess),
        ..defaults
    }
    .path_for(model)
}

/// What a job's timing law is, for reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TimingSummary {
    /// `feed`, `smooth`, `uniform`, or `seed` (the seed profile's own rows).
    pub law: &'static str,
    /// Feed law: the commanded feed, m/s.
    pub feed_m_s: Option<f64>,
    /// Feed law: each edge's rows.
    pub edge_rows: Option<[u32; 4]>,
    /// Feed law: each edge's duration, s.
    pub edge_s: Option<[f64; 4]>,
    /// Feed law: each edge's jerk window, s.
    pub jerk_window_s: Option<[f64; 4]>,
    /// Feed law: each edge's predicted largest speed, acceleration and jerk ratio.
    pub edge_predicted: Option<[[f64; 3]; 4]>,
    /// Arc length of one edge, metres.
    pub edge_length_m: f64,
    /// Smooth law: the share of each edge's time each ramp takes.
    pub ramp_fraction: Option<f64>,
    /// Smooth law: each ramp's duration, seconds.
    pub ramp_s: Option<f64>,
    /// Smooth law: the feed (arc length per second) between the ramps, m/s.
    pub cruise_feed_m_s: Option<f64>,
    /// The mean feed over an edge, m/s (edge length / edge time).
    pub mean_feed_m_s: f64,
}

impl JobSpec {
    /// Checks the feed against the timing: a feed times the rows by the feed law, which is the
    /// exact profile's `feed` timing only (the path checks its value).
    pub fn validate_feed(&self) -> Result<(), InvalidValue> {
        let Some(feed) = self.path.feed_mm_s else {
            return Ok(());
        };
        let why = match (self.profile, self.timing) {
            (Profile::Exact, Timing::Feed) => return Ok(()),
            (Profile::Seed, _) => {
                "times the rows by the feed law, which the seed profile does not have (it keeps the 2006 program's --points-per-edge rows); leave the feed out for --profile seed"
            }
            (Profile::Exact, Timing::Smooth) => {
                "times the rows by the feed law (--timing feed, the exact profile's default); --timing smooth spaces --points-per-edge rows with ramps sized for the limits: leave the feed out, or leave --timing smooth out"
            }
            (Profile::Exact, Timing::Uniform) => {
                "times the rows by the feed law (--timing feed, the exact profile's default); --timing uniform spaces --points-per-edge equal steps: leave the feed out, or leave --timing uniform out"
            }
        };
        Err(InvalidValue::new(
            PathKey::FeedMmS.dotted(),
            feed.to_string(),
            why,
        ))
    }

    /// Checks a `points_per_edge` the user gave (a flag or a config key, not the default):
    /// only the timings over `points_per_edge` rows (smooth, uniform) and the seed profile use
    /// it, so with the exact profile's feed timing it is refused rather than left unused.
    pub fn validate_points_per_edge_given(&self) -> Result<(), InvalidValue> {
        if self.profile == Profile::Seed || self.timing.uses_points_per_edge() {
            return Ok(());
        }
        Err(InvalidValue::new(
            PathKey::PointsPerEdge.dotted(),
            self.path.points_per_edge,
            "sets the rows per edge of --timing smooth and uniform and of the seed profile; the feed timing (the exact profile's default) gives each edge the rows its time needs at --feed-mm-s: add --timing smooth (timing = \"smooth\") for that many rows an edge, or leave it out",
        ))
    }

    /// The feed the rows are timed by, mm/s: the job's (or [`DEFAULT_FEED_MM_S`]) for the exact
    /// profile's feed timing, `None` for the timings over `points_per_edge` rows.
    pub fn feed_mm_s(&self) -> Option<f64> {
        (self.profile == Profile::Exact && self.timing == Timing::Feed)
            .then(|| self.path.feed_mm_s.unwrap_or(DEFAULT_FEED_MM_S))
    }

    /// Hashes the timing into a fingerprint: the law's code and the spacing it gives the rows.
    pub(crate) fn hash_timing(&self, model: &RobotModel, h: &mut Fnv1a) {
        h.ints(&[self.timing.code()]);
        match self.spacing_for(model) {
            Spacing::Smooth { ramp_fraction } => h.floats(&[ramp_fraction]),
            Spacing::Feed(law) => {
                h.floats(&[law.feed_m_s]);
                for e in &law.edges {
                    h.ints(&[e.rows as u64]);
                }
            }
            Spacing::Uniform => {}
        }
    }

    /// What the rows' timing is for this robot, for reports.
    pub fn timing_summary(&self, model: &RobotModel) -> TimingSummary {
        let length = self.path.edge_arc(0).length();
        let spacing = self.spacing_for(model);
        let law = match (self.profile, self.timing, spacing) {
            (Profile::Seed, _, _) => "seed",
            (_, _, Spacing::Feed(_)) => "feed",
            (_, t, _) => t.name(),
        };
        let ramp = match spacing {
            Spacing::Smooth { ramp_fraction } => Some(ramp_fraction),
            Spacing::Uniform | Spacing::Feed(_) => None,
        };
        let feed = match spacing {
            Spacing::Feed(law) => Some(law),
            _ => None,
        };
        let each =
            |f: &dyn Fn(&EdgeLaw) -> f64| feed.map(|l| std::array::from_fn(|e| f(&l.edges[e])));
        let duration = match feed {
            Some(l) => l.rows_per_turn() as f64 * self.dt / 4.0,
            None => self.path.points_per_edge as f64 * self.dt,
        };
        TimingSummary {
            law,
            feed_m_s: feed.map(|l| l.feed_m_s),
            edge_rows: feed.map(|l| std::array::from_fn(|e| l.edges[e].rows)),
            edge_s: each(&|e| e.duration_s()),
            jerk_window_s: each(&|e| e.filter_s),
            edge_predicted: feed.map(|l| std::array::from_fn(|e| l.edges[e].predicted)),
            edge_length_m: length,
            ramp_fraction: ramp,
            ramp_s: ramp.map(|r| r * duration),
            cruise_feed_m_s: ramp.map(|r| length / ((1.0 - r) * duration)),
            mean_feed_m_s: length / duration,
        }
    }

    /// The spacing the rows of this job get with this robot: the feed-timed law for
    /// `Timing::Feed`, the smooth law's ramps for `Timing::Smooth`, uniform steps for
    /// `Timing::Uniform` and for the seed profile (which keeps the 2006 program's own rows).
    pub fn spacing_for(&self, model: &RobotModel) -> Spacing {
        match (self.profile, self.timing) {
            (Profile::Exact, Timing::Feed) => {
                let feed = self.path.feed_mm_s.unwrap_or(DEFAULT_FEED_MM_S);
                Spacing::Feed(feed_law_cached(model, &self.configured(model), feed))
            }
            (Profile::Exact, Timing::Smooth) => Spacing::Smooth {
                ramp_fraction: smooth_ramp_cached(model, &self.configured(model)).ramp_fraction,
            },
            _ => Spacing::Uniform,
        }
    }

    /// The job's path with the spacing of [`JobSpec::spacing_for`]: the targets its rows aim at.
    pub fn path_for(&self, model: &RobotModel) -> BlockPath {
        let job = self.configured(model);
        BlockPath {
            spacing: job.spacing_for(model),
            ..job.path
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_their_inverses() {
        for t in Timing::ALL {
            assert_eq!(t.name().parse::<Timing>(), Ok(t));
            assert_eq!(t.to_string(), t.name());
        }
        let e = "fast".parse::<Timing>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown timing; accepted: \"smooth\", \"uniform\", \"feed\""
        );
        assert_eq!(Timing::default(), Timing::Feed);
        assert_eq!(Timing::ALL.map(Timing::code), [0, 1, 2]);
    }

    #[test]
    fn the_feed_is_the_default_and_a_layout_flag_its_timing_does_not_use_is_refused() {
        let job = JobSpec::default();
        assert_eq!(job.feed_mm_s(), Some(DEFAULT_FEED_MM_S));
        let with = |timing, profile, feed| {
            let mut j = JobSpec {
                timing,
                profile,
                ..JobSpec::default()
            };
            j.path.feed_mm_s = feed;
            j
        };
        // A feed: the exact profile's feed timing only.
        assert_eq!(
            with(Timing::Feed, Profile::Exact, Some(150.0)).validate_feed(),
            Ok(())
        );
        for (timing, profile, names) in [
            (Timing::Smooth, Profile::Exact, "--timing smooth"),
            (Timing::Uniform, Profile::Exact, "--timing uniform"),
            (Timing::Feed, Profile::Seed, "--profile seed"),
        ] {
            let e = with(timing, profile, Some(66.6))
                .validate_feed()
                .unwrap_err();
            assert_eq!(e.key, "path.feed_mm_s");
            assert!(e.accepted.contains(names), "{e}");
            assert_eq!(with(timing, profile, None).validate_feed(), Ok(()));
        }
        // Rows per edge: the timings over them and the seed profile only.
        let e = job.validate_points_per_edge_given().unwrap_err();
        assert_eq!(e.key, "path.points_per_edge");
        assert!(e.accepted.contains("add --timing smooth"), "{e}");
        for (timing, profile) in [
            (Timing::Smooth, Profile::Exact),
            (Timing::Uniform, Profile::Exact),
            (Timing::Feed, Profile::Seed),
        ] {
            let j = with(timing, profile, None);
            assert_eq!(j.validate_points_per_edge_given(), Ok(()));
            assert_eq!(j.feed_mm_s(), None);
        }
    }

    #[test]
    fn the_default_feed_plans_and_fingerprints_as_the_feed_given() {
        let model = RobotModel::m16ib();
        let default = JobSpec::default();
        let mut given = default;
        given.path.feed_mm_s = Some(DEFAULT_FEED_MM_S);
        let smooth = JobSpec {
            timing: Timing::Smooth,
            ..default
        };
        assert_eq!(
            default.path_for(&model).rows(),
            given.path_for(&model).rows()
        );
        assert_eq!(default.fingerprint(&model), given.fingerprint(&model));
        assert_ne!(default.fingerprint(&model), smooth.fingerprint(&model));
        // The feed law's turn: the four edges at 66.6 mm/s and their rests, not 4 x 100.
        let path = default.path_for(&model);
        assert!(matches!(path.spacing, Spacing::Feed(_)));
        assert_eq!(smooth.path_for(&model).rows_per_turn(), 400);
        assert!(
            (401..500).contains(&path.rows_per_turn()),
            "{}",
            path.rows_per_turn()
        );
        let words = path.turn_rows_words();
        assert_eq!(words.split(" + ").count(), 4, "{words}");
    }
}
