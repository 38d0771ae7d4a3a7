//! `platoon model …`: inspect a checkpoint and record its operating domain.

use crate::{DataDir, PrepArgs};
use anyhow::{Context, Result, ensure};
use platoon_core::OperatingDomain;
use platoon_core::drive::{DOMAIN_QUANTILE, InputRange, window_inputs};
use platoon_data::split;
use platoon_model::checkpoint;

/// Checkpoint tools.
#[derive(clap::Subcommand, Debug)]
pub enum ModelCommand {
    /// Measure the region of inputs a checkpoint's training data covers (per-input quantiles of
    /// speed, Δv and spacing over every follower and step of the split's training windows, fit and
    /// validation, and the spacing's quantiles every 2 m/s of speed, each over the inputs within
    /// ±3 m/s) and record it in the checkpoint's model.json (the content hash changes, the
    /// weights do not). `platoon train` records it by itself; this is for older checkpoints.
    ///
    /// The server reports the domain (`GetModel`); drop-in sessions (the SUMO bridge's scenario
    /// mode) let the model drive inside it (the spacing judged by the range at the vehicle's
    /// speed) and IDM with the vehicle's parameters outside, blended over a margin of a quarter
    /// of each range.
    Domain {
        /// The checkpoint: a shipped model's name or a checkpoint folder.
        #[arg(long, default_value = crate::models::SHIPPED_MODEL)]
        model: String,
        /// The split whose training windows the model was trained on.
        #[arg(long, default_value = "i80-lane2")]
        split: String,
        /// The lower quantile level (the upper one is 1 − this).
        #[arg(long, default_value_t = DOMAIN_QUANTILE)]
        quantile: f64,
        #[command(flatten)]
        data: DataDir,
        #[command(flatten)]
        prep: PrepArgs,
    },
}

/// Runs a model command.
pub fn run(c: ModelCommand) -> Result<()> {
    match c {
        ModelCommand::Domain {
            model,
            split: name,
            quantile,
            data,
            prep,
        } => {
            ensure!(
                quantile > 0.0 && quantile < 0.5,
                "--quantile must be in (0, 0.5)"
            );
            let dir = crate::models::resolve(&model)?;
            let ck = checkpoint::load(&dir)
                .with_context(|| format!("loading checkpoint {}", dir.display()))?;
            let sp = split::load_split(&data.data_dir, &name, &prep.split_options()?)
                .with_context(|| {
                    format!("loading split `{name}` from {}", data.data_dir.display())
                })?;
            let inputs = sp.fit.iter().chain(&sp.validation).flat_map(window_inputs);
            let domain = OperatingDomain::measure(inputs, quantile)
                .with_context(|| format!("split `{name}` has no training windows"))?;
            print_domain(&domain);
            let hash = checkpoint::save(&dir, &ck.with_domain(domain))
                .with_context(|| format!("saving checkpoint {}", dir.display()))?;
            println!(
                "recorded in {} (content hash {})",
                dir.join(checkpoint::META_FILE).display(),
                &hash[..16]
            );
            Ok(())
        }
    }
}

fn print_domain(d: &OperatingDomain) {
    println!(
        "operating domain: {:.0} % – {:.0} % quantiles of {} training inputs",
        d.quantile * 100.0,
        (1.0 - d.quantile) * 100.0,
        d.samples
    );
    println!("{:<10} {:>9} {:>9} {:>9}", "input", "low", "high", "margin");
    let row = |name: &str, r: &InputRange| {
        println!(
            "{name:<10} {:>9.2} {:>9.2} {:>9.2}",
            r.low, r.high, r.margin
        )
    };
    row("v m/s", &d.speed_mps);
    row("Δv m/s", &d.delta_v_mps);
    row("spacing m", &d.spacing_m);
    if !d.spacing_by_speed.is_empty() {
        println!("spacing m by speed (the model's spacing weight at each speed):");
        println!(
            "{:<12} {:>9} {:>9} {:>9} {:>9}",
            "v m/s (of)", "low", "high", "margin", "inputs"
        );
        for b in &d.spacing_by_speed {
            println!(
                "{:<12} {:>9.2} {:>9.2} {:>9.2} {:>9}",
                format!(
                    "{:.0} ({:.0}–{:.0})",
                    b.speed_mps, b.speed_low_mps, b.speed_high_mps
                ),
                b.spacing_m.low,
                b.spacing_m.high,
                b.spacing_m.margin,
                b.samples
            );
        }
    }
}
