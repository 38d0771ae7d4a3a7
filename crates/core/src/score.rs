//! Offline generation scored: a model drives every window (leader prescribed, followers from
//! their recorded initial state, [`crate::generate`](mod@crate::generate)) and the paper's metrics compare it with the
//! record ([`crate::metrics`]). Used by `platoon eval`, the experiments, training's validation and
//! the cross-data table, so the protocol is written once.

use crate::generate::{GenerateError, GenerationOptions, generate};
use crate::metrics::{Metrics, WindowErrors};
use crate::model::CarFollowingModel;
use crate::platoon::{PlatoonTrajectory, PlatoonWindow};

/// A model's offline generation of a set of windows, scored.
#[derive(Clone, Debug)]
pub struct Scored {
    /// One generated trajectory per window.
    pub generated: Vec<PlatoonTrajectory>,
    /// Per-window errors.
    pub errors: Vec<WindowErrors>,
    /// Metrics over all windows.
    pub metrics: Metrics,
    /// Metrics over the windows without artefact flags.
    pub unflagged: Metrics,
}

/// Generates every window with `model` (a leader length the data lacks:
/// [`crate::DEFAULT_LEADER_LENGTH`]) and scores it against the record.
pub fn score(
    model: &dyn CarFollowingModel,
    windows: &[PlatoonWindow],
) -> Result<Scored, GenerateError> {
    let generated = generate(
        model,
        windows,
        GenerationOptions {
            default_length: crate::DEFAULT_LEADER_LENGTH,
        },
    )?;
    let errors: Vec<WindowErrors> = windows
        .iter()
        .zip(&generated)
        .map(|(w, g)| WindowErrors::new(w, g))
        .collect();
    let clean: Vec<WindowErrors> = windows
        .iter()
        .zip(&errors)
        .filter(|(w, _)| w.flags.is_empty())
        .map(|(_, e)| e.clone())
        .collect();
    Ok(Scored {
        metrics: Metrics::from_errors(&errors),
        unflagged: Metrics::from_errors(&clean),
        errors,
        generated,
    })
}

/// The window whose leader's speed range is largest (a traffic oscillation, as in the paper's
/// Fig. 9), among the windows without artefact flags when there are any: a position jump in the
/// record would otherwise look like the largest oscillation. 0 for no windows.
pub fn oscillation_window(windows: &[PlatoonWindow]) -> usize {
    let ranges: Vec<(f64, bool)> = windows
        .iter()
        .map(|w| {
            (
                speed_range(w.v[0].iter().map(|s| s.get())),
                !w.flags.is_empty(),
            )
        })
        .collect();
    widest_oscillation(&ranges)
}

/// Max − min of a series of speeds.
pub fn speed_range(speeds: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = speeds.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
        (lo.min(s), hi.max(s))
    });
    hi - lo
}

/// [`oscillation_window`]'s rule on plain data: per window, its leader's speed range and whether
/// it is flagged.
pub fn widest_oscillation(windows: &[(f64, bool)]) -> usize {
    let any_clean = windows.iter().any(|&(_, flagged)| !flagged);
    (0..windows.len())
        .filter(|&k| !any_clean || !windows[k].1)
        .max_by(|&a, &b| windows[a].0.total_cmp(&windows[b].0))
        .unwrap_or(0)
}
