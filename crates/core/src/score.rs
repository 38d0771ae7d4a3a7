//! Offline generation scored: a model drives every window (leader prescribed, followers from
//! their recorded initial state, [`crate::generate`]) and the paper's metrics compare it with the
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
    let range = |w: &PlatoonWindow| {
        let (lo, hi) = w.v[0]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.get()), hi.max(s.get()))
            });
        hi - lo
    };
    let any_clean = windows.iter().any(|w| w.flags.is_empty());
    (0..windows.len())
        .filter(|&k| !any_clean || windows[k].flags.is_empty())
        .max_by(|&a, &b| range(&windows[a]).total_cmp(&range(&windows[b])))
        .unwrap_or(0)
}
