//! `platoon safety-audit`: would the drop-in frame have changed what real drivers did?
//!
//! Every follower step of the recorded platoons (every tidy file of the data folder, or the
//! files given) is treated as if the record were the model's command: at each sample k of a span
//! resampled to dt, the follower's recorded acceleration a = (v[k+1] − v[k]) / dt (Euler, the
//! project's kinematics) goes through [`platoon_core::drive::audit`] — the server's full frame
//! (vehicle limits, allowed speed, the safe speed behind the leader, the bumper gap at the end of
//! the step) with the command at full weight — against the leader as recorded at k. The table
//! counts, per source, the steps the frame would have changed and the limit that bound.
//!
//! Steps whose record is implausible ([`MIN_PLAUSIBLE_SPACING`] front-to-front, |a| >
//! [`MAX_PLAUSIBLE_ACCEL`]: NGSIM's overlaps and position jumps) are counted apart and left out of
//! the rate: no driver did them.

use crate::eval::write_atomically;
use anyhow::{Context, Result, ensure};
use platoon_core::drive::{Change, Situation, VehicleLimits, audit};
use platoon_core::{FollowerInput, Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use platoon_data::prepare::{MAX_PLAUSIBLE_ACCEL, MIN_PLAUSIBLE_SPACING, PrepareOptions, resample};
use platoon_data::{split, tidy};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Flags of `platoon safety-audit`.
#[derive(clap::Args, Debug)]
pub struct SafetyAuditArgs {
    #[command(flatten)]
    data: crate::DataDir,
    /// Tidy platoon files to audit instead of every file of the data folder.
    #[arg(long = "file", value_name = "PATH")]
    files: Vec<PathBuf>,
    /// Decision interval (s): spans are resampled to it, as the model and SUMO step.
    #[arg(long, default_value_t = 0.5)]
    dt: f64,
    /// The followers' vType: accel (m/s²). Default: SUMO's passenger car.
    #[arg(long, default_value_t = 2.6)]
    accel: f64,
    /// The followers' vType: comfortable decel (m/s², positive). Default: SUMO's passenger car.
    #[arg(long, default_value_t = 4.5)]
    decel: f64,
    /// The followers' vType: emergencyDecel (m/s²).
    #[arg(long, default_value_t = 9.0)]
    emergency_decel: f64,
    /// The followers' vType: minGap (m), the bumper gap kept to a standing leader.
    #[arg(long, default_value_t = 2.5)]
    min_gap: f64,
    /// The deceleration the frame assumes of the leader when it brakes (m/s²; its vType decel).
    #[arg(long, default_value_t = 4.5)]
    leader_decel: f64,
    /// Leader length where the data gives none (m).
    #[arg(long, default_value_t = 4.7)]
    default_length: f64,
    /// Write the table as JSON here too.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Default, Clone, Serialize)]
struct Count {
    /// Follower steps judged (plausible records).
    steps: u64,
    /// Steps whose record is implausible (left out of `steps`).
    implausible: u64,
    /// Spans that could not be resampled to dt (too short, a hole in time): not stepped.
    unusable_spans: u64,
    /// Judged steps by the limit that changed them (`unchanged` included).
    by_change: BTreeMap<&'static str, u64>,
    /// Sum of |frame − record| over the changed steps (m/s²).
    change_sum_mps2: f64,
}

impl Count {
    fn changed(&self) -> u64 {
        self.steps
            - self
                .by_change
                .get(Change::None.name())
                .copied()
                .unwrap_or(0)
    }
    fn add(&mut self, other: &Count) {
        self.steps += other.steps;
        self.implausible += other.implausible;
        self.unusable_spans += other.unusable_spans;
        for (k, v) in &other.by_change {
            *self.by_change.entry(k).or_default() += v;
        }
        self.change_sum_mps2 += other.change_sum_mps2;
    }
}

#[derive(Debug, Serialize)]
struct Report {
    dt_s: f64,
    limits: VehicleLimits,
    leader_decel_mps2: f64,
    /// Rows by source and follower driver, "SOURCE (human)", "SOURCE (ACC)".
    by_source: BTreeMap<String, Count>,
    /// Totals by follower driver: "all human", "all ACC".
    by_driver: BTreeMap<String, Count>,
    all: Count,
}

/// A table row: the source and who drove the follower (`human`, `ACC`).
type Row = (String, String);

fn row(span: &platoon_data::Span, follower: usize) -> Row {
    let driver = span
        .vehicles
        .get(follower)
        .map_or("?", |v| v.driver.as_str());
    (span.source.clone(), driver.to_string())
}

/// Audits one span into `rows` (one per source and follower driver, [`row`]).
fn audit_span(
    span: &platoon_data::Span,
    a: &SafetyAuditArgs,
    limits: &VehicleLimits,
    rows: &mut BTreeMap<Row, Count>,
) {
    let opts = PrepareOptions {
        dt: Seconds(a.dt),
        ..PrepareOptions::default()
    };
    let Ok(r) = resample(span, &opts) else {
        // Too short or uneven: it cannot be stepped (counted, and said in the table).
        rows.entry(row(span, 1)).or_default().unusable_spans += 1;
        return;
    };
    let dt = a.dt;
    for f in 1..r.x.len() {
        let count = rows.entry(row(span, f)).or_default();
        let leader_length = span.vehicles[f - 1]
            .length
            .unwrap_or(Metres(a.default_length));
        // Sample 0's speed is not a backward difference: start at 1; a[k] needs v[k + 1].
        for k in 1..r.x[f].len().saturating_sub(1) {
            let v = r.v[f][k].get();
            let command = (r.v[f][k + 1].get() - v) / dt;
            let spacing = r.x[f - 1][k] - r.x[f][k];
            if spacing < MIN_PLAUSIBLE_SPACING
                || command.abs() > MAX_PLAUSIBLE_ACCEL
                || v < 0.0
                || r.v[f - 1][k].get() < 0.0
            {
                count.implausible += 1;
                continue;
            }
            let situation = Situation {
                input: FollowerInput {
                    speed: MetresPerSecond(v),
                    leader_speed: r.v[f - 1][k],
                    spacing,
                    leader_length,
                },
                has_leader: true,
                leader_decel: MetresPerSecondSquared(a.leader_decel),
                stop_distance: None,
                pass_by: None,
                limits: *limits,
            };
            let (d, change) = audit(command, &situation, Seconds(dt));
            count.steps += 1;
            *count.by_change.entry(change.name()).or_default() += 1;
            if change != Change::None {
                count.change_sum_mps2 += (d.accel.get() - command).abs();
            }
        }
    }
}

fn pct(n: u64, d: u64) -> String {
    if d == 0 {
        "-".into()
    } else {
        format!("{:.2}", 100.0 * n as f64 / d as f64)
    }
}

/// Runs the audit and prints the table.
pub fn run(a: &SafetyAuditArgs) -> Result<()> {
    ensure!(
        a.dt > 0.0 && a.dt.is_finite(),
        "--dt {}: must be a positive number of seconds",
        a.dt
    );
    for (flag, x) in [
        ("--accel", a.accel),
        ("--decel", a.decel),
        ("--emergency-decel", a.emergency_decel),
        ("--leader-decel", a.leader_decel),
        ("--default-length", a.default_length),
    ] {
        ensure!(x > 0.0 && x.is_finite(), "{flag} {x}: must be positive");
    }
    ensure!(
        a.min_gap >= 0.0 && a.min_gap.is_finite(),
        "--min-gap {}: must be ≥ 0",
        a.min_gap
    );
    let limits = VehicleLimits {
        // No road limit in the records: the frame's speed limit plays no part.
        allowed_speed: MetresPerSecond(1e3),
        accel: MetresPerSecondSquared(a.accel),
        decel: MetresPerSecondSquared(a.decel),
        emergency_decel: MetresPerSecondSquared(a.emergency_decel.max(a.decel)),
        min_gap: Metres(a.min_gap),
        time_headway: Seconds(1.0),
    };
    let files = if a.files.is_empty() {
        split::tidy_files(&a.data.data_dir)
            .with_context(|| format!("listing {}", a.data.data_dir.display()))?
    } else {
        a.files.clone()
    };
    ensure!(!files.is_empty(), "no tidy platoon files to audit");
    let bar = crate::progress::files(files.len() as u64);
    let mut rows: BTreeMap<Row, Count> = BTreeMap::new();
    for path in &files {
        bar.set_message(path.display().to_string());
        let spans =
            tidy::read_spans(path).with_context(|| format!("reading {}", path.display()))?;
        for span in &spans {
            audit_span(span, a, &limits, &mut rows);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut all = Count::default();
    let mut by_source: BTreeMap<String, Count> = BTreeMap::new();
    let mut by_driver: BTreeMap<String, Count> = BTreeMap::new();
    for ((source, driver), c) in rows {
        all.add(&c);
        by_driver
            .entry(format!("all {driver}"))
            .or_default()
            .add(&c);
        by_source.insert(format!("{source} ({driver})"), c);
    }
    let causes = &Change::ALL[1..];
    println!(
        "The drop-in frame on recorded drivers: every follower step (dt {} s) as if the record were \
         the command; followers' vType accel {} decel {} emergencyDecel {} minGap {} m, leader \
         assumed to brake at {} m/s².\n",
        a.dt,
        a.accel,
        a.decel,
        limits.emergency_decel.get(),
        a.min_gap,
        a.leader_decel
    );
    print!("| source (follower's driver) | steps | changed % |");
    for c in causes {
        print!(" {} % |", c.name());
    }
    println!(" mean change m/s² | implausible steps (left out) | spans not steppable |");
    println!("|---|---|---|{}---|---|---|", "---|".repeat(causes.len()));
    for (name, c) in by_source
        .iter()
        .chain(&by_driver)
        .chain([(&"all".to_string(), &all)])
    {
        print!("| {name} | {} | {} |", c.steps, pct(c.changed(), c.steps));
        for cause in causes {
            let n = c.by_change.get(cause.name()).copied().unwrap_or(0);
            print!(" {} |", pct(n, c.steps));
        }
        let mean = if c.changed() > 0 {
            format!("{:.3}", c.change_sum_mps2 / c.changed() as f64)
        } else {
            "-".into()
        };
        println!(" {mean} | {} | {} |", c.implausible, c.unusable_spans);
    }
    if let Some(path) = &a.json {
        let report = Report {
            dt_s: a.dt,
            limits,
            leader_decel_mps2: a.leader_decel,
            by_source,
            by_driver,
            all,
        };
        write_atomically(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &report)?;
            writeln!(w)?;
            Ok(())
        })?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
