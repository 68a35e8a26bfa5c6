//! Exit codes that say what happened, so that scripts can tell a bad input from an unstable
//! gait from a walk that fell. Documented in README.md ("Exit codes").

use biped::design::DesignFailure;

/// 0: done. 1: an error (bad input, a file, a design that found no gait; nothing written for
/// it). 2: a command-line usage error (from the argument parser).
pub const ERROR: i32 = 1;
/// 3: the gait is not stable in full order (no gains found, or the gains given do not
/// stabilize it); `--allow-unstable` goes on anyway.
pub const UNSTABLE: i32 = 3;
/// 4: the walk failed: it fell, hit an invalid impact or walked fewer steps than asked.
pub const WALK_FAILED: i32 = 4;

/// A result that is not an error of the input, with its own exit code.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// The gait is not stable.
    #[error("{0}")]
    Unstable(String),
    /// The walk did not finish.
    #[error("{0}")]
    WalkFailed(String),
}

/// The exit code of an error.
pub fn code(error: &anyhow::Error) -> i32 {
    for cause in error.chain() {
        match cause.downcast_ref::<Failure>() {
            Some(Failure::Unstable(_)) => return UNSTABLE,
            Some(Failure::WalkFailed(_)) => return WALK_FAILED,
            None => {}
        }
        let unstable = |e: &biped::Error| matches!(e, biped::Error::Design(DesignFailure::Unstable { .. }));
        if cause.downcast_ref::<biped::Error>().is_some_and(unstable)
            || cause.downcast_ref::<DesignFailure>().is_some_and(|f| matches!(f, DesignFailure::Unstable { .. }))
        {
            return UNSTABLE;
        }
    }
    ERROR
}
