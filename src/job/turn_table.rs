//! One turn's targets, computed once when a planner is built and shared by its copies: every
//! turn of a job aims at the first turn's targets again, so turns 2.. read them instead of
//! computing each row's arc-length target (a sine, square roots and the tool frame) anew.

use super::path::BlockPath;
use crate::kinematics::Target;
use std::sync::Arc;

/// The largest turn kept, in rows: 65 536 targets are 6 MiB. Longer turns are computed row by
/// row, as are jobs of one turn (nothing to reuse).
const MAX_KEPT_ROWS: u64 = 1 << 16;

/// The targets of one turn of a path, or nothing where the path computes them row by row.
/// Cloning shares the table (no allocation: a planner's copy for its warm-up is one).
#[derive(Clone, Debug)]
pub(super) struct TurnTargets {
    turn: Option<Arc<[Target]>>,
}

impl TurnTargets {
    /// With `wanted`, the table of `path`'s turn if it has more than one turn of at most
    /// [`MAX_KEPT_ROWS`] rows (allocated here, once); else none.
    pub(super) fn new(path: &BlockPath, wanted: bool) -> TurnTargets {
        let rows = path.rows_per_turn();
        let keep = wanted && path.turns > 1 && rows <= MAX_KEPT_ROWS;
        TurnTargets {
            turn: keep.then(|| {
                let mut turn = Vec::with_capacity(rows as usize);
                turn.extend(path.turn_targets());
                Arc::from(turn)
            }),
        }
    }

    /// Row `row`'s target: `path.target(row)`, to the bit. No allocation.
    #[inline]
    pub(super) fn target(&self, path: &BlockPath, row: u64) -> Target {
        match &self.turn {
            Some(turn) => turn[(row % turn.len() as u64) as usize],
            None => path.target(row),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::path::Spacing;

    #[test]
    fn the_table_holds_each_rows_target_to_the_bit() {
        for spacing in [Spacing::Uniform, Spacing::Smooth { ramp_fraction: 0.2 }] {
            for turns in [1, 3] {
                let path = BlockPath {
                    points_per_edge: 25,
                    turns,
                    spacing,
                    ..BlockPath::default()
                };
                let table = TurnTargets::new(&path, true);
                assert!(TurnTargets::new(&path, false).turn.is_none());
                assert_eq!(table.turn.is_some(), turns > 1);
                assert_eq!(path.turn_targets().count() as u64, path.rows_per_turn());
                for (row, target) in path.turn_targets().enumerate() {
                    assert_eq!(target, path.target(row as u64), "{spacing:?} row {row}");
                }
                for row in 0..path.rows() {
                    assert_eq!(table.target(&path, row), path.target(row), "row {row}");
                }
            }
        }
    }
}
