//! Named train/evaluation splits of the shared data, defined as data ([`SPLITS`], a table of
//! [`SplitSpec`]s: which files, which spans are evaluated), and any tidy file or folder scored
//! whole ([`load_path`]).
//!
//! Every split follows one rule: its files' spans that the spec's [`EvalSelector`] picks are
//! evaluation (windows at the evaluation stride); every other span of those files that shares no
//! vehicle (within its source) with an evaluation span is training; the rest is excluded and
//! counted. Training is divided into fit and validation as below.
//!
//! ## `i80-lane2` — the paper's protocol on our data
//!
//! The paper trains on lanes 1, 3, 4 of reconstructed NGSIM I-80 and evaluates on lane 2. Here:
//!
//! - **sources**: every tidy file under `DATA_DIR/platoons/` whose name starts with `ngsim_i80`
//!   (three processings of the same 15-minute recording ship with the data; a user's own
//!   `platoon data extract-ngsim` output joins by being named so);
//! - **evaluation**: the spans in lane 2, windows of 20 s at a stride of 20 s (non-overlapping);
//! - **training**: every other span of those sources that shares no vehicle (within its source)
//!   with an evaluation span, windows at a configurable stride (default 2 s);
//! - **excluded**: spans that share a vehicle with an evaluation span (counted, not used), so no
//!   recorded second of an evaluation vehicle leaks into training through an overlapping chain.
//!
//! For model selection the training spans are further divided, so that no choice is ever made on
//! the evaluation windows: spans sharing vehicles form groups (connected components, per source);
//! every [`VALIDATION_EVERY`]-th group, in order of its first span, is **validation**, the rest is
//! **fit**. No vehicle is in both.

use crate::error::DataError;
use crate::prepare::{self, PrepareError, PrepareOptions};
use crate::span::Span;
use crate::tidy;
use platoon_core::{PlatoonWindow, Seconds};
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// One training group in this many goes to validation (see the module doc).
pub const VALIDATION_EVERY: usize = 5;

/// Which spans of a split's files are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalSelector {
    /// The spans in this lane (NGSIM numbering, 1 = leftmost).
    Lane(u32),
    /// The spans of sources whose name starts with this.
    Source(&'static str),
    /// The spans of sources whose name starts with `source` and whose followers are all driven
    /// by `driver` (`human`) or any of whose followers is (`ACC`).
    SourceDriver {
        /// Source-name prefix.
        source: &'static str,
        /// `human` (every follower human) or `ACC` (some follower on ACC).
        driver: &'static str,
    },
    /// The spans in `lane` of sources whose name starts with `source`.
    SourceLane {
        /// Source-name prefix.
        source: &'static str,
        /// NGSIM lane (1 = leftmost).
        lane: u32,
    },
    /// The spans of sources whose name starts with `source` whose leader's id starts with one
    /// of `runs` (an OpenACC run: `040719_platoon10_`), whole runs held out.
    SourceRuns {
        /// Source-name prefix.
        source: &'static str,
        /// Vehicle-id prefixes, one per run.
        runs: &'static [&'static str],
    },
    /// The spans any of these pick.
    AnyOf(&'static [EvalSelector]),
    /// Every span.
    All,
}

impl EvalSelector {
    /// Whether `span` is evaluated.
    pub fn picks(&self, span: &Span) -> bool {
        match *self {
            EvalSelector::Lane(l) => span.lane == Some(l),
            EvalSelector::Source(p) => span.source.starts_with(p),
            EvalSelector::SourceDriver { source, driver } => {
                span.source.starts_with(source) && {
                    let acc = span.vehicles[1..].iter().any(|v| v.driver == "ACC");
                    if driver == "ACC" { acc } else { !acc }
                }
            }
            EvalSelector::SourceLane { source, lane } => {
                span.source.starts_with(source) && span.lane == Some(lane)
            }
            EvalSelector::SourceRuns { source, runs } => {
                span.source.starts_with(source)
                    && span
                        .vehicles
                        .first()
                        .is_some_and(|v| runs.iter().any(|r| v.id.starts_with(r)))
            }
            EvalSelector::AnyOf(any) => any.iter().any(|e| e.picks(span)),
            EvalSelector::All => true,
        }
    }
}

/// A named split: which tidy files it reads and which of their spans it evaluates.
#[derive(Clone, Copy, Debug)]
pub struct SplitSpec {
    /// The name (`--split`).
    pub name: &'static str,
    /// In words, for `--help` and `platoon data summary`.
    pub description: &'static str,
    /// File-name prefixes of the tidy files read from `DATA_DIR/platoons/`; empty = every file.
    pub files: &'static [&'static str],
    /// The evaluation spans.
    pub eval: EvalSelector,
}

/// The splits this crate knows: the paper's protocol and leave-one-source-group-out splits for
/// the cross-data table (evaluate on one group, train on every other).
pub const SPLITS: &[SplitSpec] = &[
    SplitSpec {
        name: "i80-lane2",
        description: "NGSIM I-80 16:00 (every processing): evaluation = lane 2, training = the other lanes (the paper's protocol)",
        files: &["ngsim_i80"],
        eval: EvalSelector::Lane(2),
    },
    SplitSpec {
        name: "i80-lane2-all",
        description: "evaluation = NGSIM I-80 16:00 lane 2 (the windows of i80-lane2), training = the other I-80 lanes and every OpenACC AstaZero run (human and ACC)",
        files: &[],
        eval: EvalSelector::SourceLane {
            source: "ngsim_i80",
            lane: 2,
        },
    },
    SplitSpec {
        name: "drop-in",
        description: "evaluation = NGSIM I-80 16:00 lane 2 (the windows of i80-lane2) and two whole OpenACC AstaZero runs, one human-driven (040719 platoon 10) and one on ACC (050719 platoon 2); training = every other span of every source: the drop-in model's split",
        files: &[],
        eval: EvalSelector::AnyOf(&[
            EvalSelector::SourceLane {
                source: "ngsim_i80",
                lane: 2,
            },
            EvalSelector::SourceRuns {
                source: "openacc_astazero",
                runs: &["040719_platoon10_", "050719_platoon2_"],
            },
        ]),
    },
    SplitSpec {
        name: "holdout-i80",
        description: "evaluation = NGSIM I-80 16:00 (every processing, every lane), training = every other source",
        files: &[],
        eval: EvalSelector::Source("ngsim_i80"),
    },
    SplitSpec {
        name: "holdout-astazero-human",
        description: "evaluation = the OpenACC AstaZero runs driven by humans only, training = every other span",
        files: &[],
        eval: EvalSelector::SourceDriver {
            source: "openacc_astazero",
            driver: "human",
        },
    },
    SplitSpec {
        name: "holdout-astazero",
        description: "evaluation = every OpenACC AstaZero test-track run (human and ACC followers), training = NGSIM I-80: a model fitted on a congested freeway, scored on a test track",
        files: &[],
        eval: EvalSelector::Source("openacc_astazero"),
    },
    SplitSpec {
        name: "holdout-astazero-acc",
        description: "evaluation = the OpenACC AstaZero runs with followers on commercial ACC, training = every other span",
        files: &[],
        eval: EvalSelector::SourceDriver {
            source: "openacc_astazero",
            driver: "ACC",
        },
    },
];

/// The spec of split `name`.
pub fn spec(name: &str) -> Result<&'static SplitSpec, SplitError> {
    SPLITS
        .iter()
        .find(|s| s.name == name)
        .ok_or_else(|| SplitError::Unknown(name.to_string()))
}

/// Options of a split.
#[derive(Clone, Copy, Debug)]
pub struct SplitOptions {
    /// Resampling and window length.
    pub prepare: PrepareOptions,
    /// Stride of evaluation windows.
    pub eval_stride: Seconds,
    /// Stride of training windows.
    pub train_stride: Seconds,
}

impl Default for SplitOptions {
    fn default() -> Self {
        Self {
            prepare: PrepareOptions::default(),
            eval_stride: Seconds(20.0),
            train_stride: Seconds(2.0),
        }
    }
}

/// What can go wrong loading a split.
#[derive(Debug, thiserror::Error)]
pub enum SplitError {
    /// No split of that name.
    #[error("unknown split `{0}` (known: {known})", known = SPLITS.iter().map(|s| s.name).collect::<Vec<_>>().join(", "))]
    Unknown(String),
    /// The data folder holds no file the split needs.
    #[error("{}: no tidy platoon files matching `{pattern}` (set --data-dir or PLATOON_DATA_DIR)", dir.display())]
    NoData {
        /// The folder searched.
        dir: PathBuf,
        /// The file-name pattern.
        pattern: String,
    },
    /// A file could not be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// A span could not be resampled.
    #[error("{}: {source}", file.display())]
    Prepare {
        /// The file the span was read from.
        file: PathBuf,
        /// What is wrong with it.
        source: PrepareError,
    },
    /// A path given to score is neither a tidy file nor a folder holding some.
    #[error("{}: {why}", path.display())]
    Path {
        /// The path.
        path: PathBuf,
        /// Why it cannot be read.
        why: String,
    },
}

/// Counts of one source within a split.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SourceCounts {
    /// Source name.
    pub source: String,
    /// Spans in the source.
    pub spans: usize,
    /// Spans used for evaluation.
    pub eval_spans: usize,
    /// Spans used for training.
    pub train_spans: usize,
    /// Spans left out because they share a vehicle with an evaluation span.
    pub excluded_spans: usize,
    /// Used spans too short to give one window after resampling.
    pub too_short_spans: usize,
    /// Evaluation windows.
    pub eval_windows: usize,
    /// Training windows.
    pub train_windows: usize,
    /// Training windows in the fit part.
    pub fit_windows: usize,
    /// Training windows in the validation part.
    pub validation_windows: usize,
    /// Evaluation windows with artefact flags.
    pub eval_flagged: usize,
    /// Training windows with artefact flags.
    pub train_flagged: usize,
    /// Distinct vehicles in evaluation spans.
    pub eval_vehicles: usize,
    /// Distinct vehicles in training spans.
    pub train_vehicles: usize,
}

/// A loaded split.
#[derive(Clone, Debug)]
pub struct Split {
    /// Its name.
    pub name: String,
    /// Evaluation windows.
    pub eval: Vec<PlatoonWindow>,
    /// Training windows (fit and validation together).
    pub train: Vec<PlatoonWindow>,
    /// The training windows used to fit parameters.
    pub fit: Vec<PlatoonWindow>,
    /// The training windows held out for model selection.
    pub validation: Vec<PlatoonWindow>,
    /// Per-source counts.
    pub counts: Vec<SourceCounts>,
}

/// The tidy platoon files of a data folder (`DATA_DIR/platoons/*.csv[.gz]`, index excluded), sorted.
pub fn tidy_files(data_dir: &Path) -> Result<Vec<PathBuf>, DataError> {
    let dir = data_dir.join("platoons");
    let rd = std::fs::read_dir(&dir).map_err(|source| DataError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            (n.ends_with(".csv") || n.ends_with(".csv.gz")) && !n.starts_with("platoon_index")
        })
        .collect();
    files.sort();
    Ok(files)
}

/// The tidy files of `data_dir` that split `name` reads (its `files` prefixes; every file when
/// it names none).
pub fn split_files(data_dir: &Path, name: &str) -> Result<Vec<PathBuf>, SplitError> {
    let spec = spec(name)?;
    Ok(tidy_files(data_dir)?
        .into_iter()
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            spec.files.is_empty() || spec.files.iter().any(|pre| n.starts_with(pre))
        })
        .collect())
}

/// Loads the split `name` from `data_dir`.
pub fn load_split(data_dir: &Path, name: &str, opts: &SplitOptions) -> Result<Split, SplitError> {
    let spec = spec(name)?;
    let files = split_files(data_dir, name)?;
    if files.is_empty() {
        return Err(SplitError::NoData {
            dir: data_dir.join("platoons"),
            pattern: if spec.files.is_empty() {
                "*.csv[.gz]".into()
            } else {
                format!("{}*.csv[.gz]", spec.files.join("*|"))
            },
        });
    }
    build(name, &files, opts, &|s: &Span| spec.eval.picks(s))
}

/// Every span of a tidy file, or of every tidy file in a folder (`PATH/*.csv[.gz]`, or
/// `PATH/platoons/*.csv[.gz]` for a data folder), as evaluation windows: a user's own data,
/// scored whole. The split is named after the path.
pub fn load_path(path: &Path, opts: &SplitOptions) -> Result<Split, SplitError> {
    let files = if path.is_dir() {
        let inner = if path.join("platoons").is_dir() {
            path.to_path_buf()
        } else {
            // tidy_files looks in DIR/platoons; a folder of tidy files is read as is.
            let mut f: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| SplitError::Path {
                    path: path.to_path_buf(),
                    why: e.to_string(),
                })?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                    (n.ends_with(".csv") || n.ends_with(".csv.gz"))
                        && !n.starts_with("platoon_index")
                })
                .collect();
            f.sort();
            if f.is_empty() {
                return Err(SplitError::Path {
                    path: path.to_path_buf(),
                    why: "no tidy platoon files (*.csv, *.csv.gz) in this folder".into(),
                });
            }
            return build(&path.display().to_string(), &f, opts, &|_| true);
        };
        tidy_files(&inner)?
    } else if path.is_file() {
        vec![path.to_path_buf()]
    } else {
        return Err(SplitError::Path {
            path: path.to_path_buf(),
            why: "no such file or folder".into(),
        });
    };
    if files.is_empty() {
        return Err(SplitError::Path {
            path: path.to_path_buf(),
            why: "no tidy platoon files (*.csv, *.csv.gz)".into(),
        });
    }
    build(&path.display().to_string(), &files, opts, &|_| true)
}

/// The split rule of the module documentation over `files`, `is_eval` picking the evaluation
/// spans.
fn build(
    name: &str,
    files: &[PathBuf],
    opts: &SplitOptions,
    is_eval: &dyn Fn(&Span) -> bool,
) -> Result<Split, SplitError> {
    let mut by_source: BTreeMap<String, Vec<(Span, usize)>> = BTreeMap::new();
    for (fi, f) in files.iter().enumerate() {
        for s in tidy::read_spans(f)? {
            by_source.entry(s.source.clone()).or_default().push((s, fi));
        }
    }
    let p = &opts.prepare;
    let (eval_stride, train_stride) = (
        p.stride_samples(opts.eval_stride),
        p.stride_samples(opts.train_stride),
    );
    let mut split = Split {
        name: name.to_string(),
        eval: Vec::new(),
        train: Vec::new(),
        fit: Vec::new(),
        validation: Vec::new(),
        counts: Vec::new(),
    };
    for (source, tagged) in by_source {
        let (spans, file_of): (Vec<Span>, Vec<usize>) = tagged.into_iter().unzip();
        let eval_vehicles: HashSet<String> = spans
            .iter()
            .filter(|s| is_eval(s))
            .flat_map(|s| s.vehicle_ids())
            .collect();
        let mut c = SourceCounts {
            source,
            spans: spans.len(),
            ..Default::default()
        };
        let mut train_vehicles = HashSet::new();
        let held_out = validation_spans(&spans, &|s| {
            !is_eval(s) && !s.vehicles.iter().any(|v| eval_vehicles.contains(&v.id))
        });
        for (si, s) in spans.iter().enumerate() {
            let evaluated = is_eval(s);
            if !evaluated && s.vehicles.iter().any(|v| eval_vehicles.contains(&v.id)) {
                c.excluded_spans += 1;
                continue;
            }
            let r = prepare::resample(s, p).map_err(|source| SplitError::Prepare {
                file: files[file_of[si]].clone(),
                source,
            })?;
            let w = prepare::windows(s, &r, p, if evaluated { eval_stride } else { train_stride });
            if w.is_empty() {
                c.too_short_spans += 1;
            }
            let flagged = w.iter().filter(|w| !w.flags.is_empty()).count();
            if evaluated {
                c.eval_spans += 1;
                c.eval_windows += w.len();
                c.eval_flagged += flagged;
                split.eval.extend(w);
            } else {
                c.train_spans += 1;
                c.train_windows += w.len();
                c.train_flagged += flagged;
                train_vehicles.extend(s.vehicle_ids());
                if held_out[si] {
                    c.validation_windows += w.len();
                    split.validation.extend(w.iter().cloned());
                } else {
                    c.fit_windows += w.len();
                    split.fit.extend(w.iter().cloned());
                }
                split.train.extend(w);
            }
        }
        c.eval_vehicles = eval_vehicles.len();
        c.train_vehicles = train_vehicles.len();
        split.counts.push(c);
    }
    Ok(split)
}

/// Which training spans of one source are validation: groups of spans linked by shared
/// vehicles, every [`VALIDATION_EVERY`]-th group (0-based index % N == N − 1) in order of first span.
fn validation_spans(spans: &[Span], is_train: &dyn Fn(&Span) -> bool) -> Vec<bool> {
    // Union-find over span indices, joined through vehicle ids.
    let mut parent: Vec<usize> = (0..spans.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut owner: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    for (i, s) in spans.iter().enumerate().filter(|(_, s)| is_train(s)) {
        for v in &s.vehicles {
            if let Some(&j) = owner.get(v.id.as_str()) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            } else {
                owner.insert(&v.id, i);
            }
        }
    }
    let mut group_index: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    let mut out = vec![false; spans.len()];
    for i in 0..spans.len() {
        if !is_train(&spans[i]) {
            continue;
        }
        let r = root(&mut parent, i);
        let next = group_index.len();
        let g = *group_index.entry(r).or_insert(next);
        out[i] = g % VALIDATION_EVERY == VALIDATION_EVERY - 1;
    }
    out
}

/// Per-source description of the whole data folder, independent of any split.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SourceSummary {
    /// Source name.
    pub source: String,
    /// The file it was read from.
    pub file: PathBuf,
    /// Spans.
    pub spans: usize,
    /// Distinct vehicles.
    pub vehicles: usize,
    /// Total span duration, seconds.
    pub seconds: f64,
    /// Lanes and their span counts (`None` = unknown).
    pub lanes: BTreeMap<String, usize>,
    /// Windows (default length and dt) at a stride equal to the window length.
    pub windows_disjoint: usize,
    /// Windows at a stride of 2 s.
    pub windows_stride_2s: usize,
}

/// Describes every tidy file of the data folder.
pub fn summarize(data_dir: &Path, p: &PrepareOptions) -> Result<Vec<SourceSummary>, SplitError> {
    let files = tidy_files(data_dir)?;
    if files.is_empty() {
        return Err(SplitError::NoData {
            dir: data_dir.join("platoons"),
            pattern: "*.csv[.gz]".into(),
        });
    }
    let mut out: Vec<SourceSummary> = Vec::new();
    for f in files {
        let mut by_source: BTreeMap<String, Vec<Span>> = BTreeMap::new();
        for s in tidy::read_spans(&f)? {
            by_source.entry(s.source.clone()).or_default().push(s);
        }
        for (source, spans) in by_source {
            let mut sum = SourceSummary {
                source,
                file: f.clone(),
                spans: spans.len(),
                vehicles: spans
                    .iter()
                    .flat_map(|s| s.vehicle_ids())
                    .collect::<HashSet<_>>()
                    .len(),
                seconds: spans.iter().map(|s| s.duration().get()).sum(),
                lanes: BTreeMap::new(),
                windows_disjoint: 0,
                windows_stride_2s: 0,
            };
            for s in &spans {
                let lane = s
                    .lane
                    .map_or_else(|| "unknown".to_string(), |l| l.to_string());
                *sum.lanes.entry(lane).or_default() += 1;
                let r = prepare::resample(s, p).map_err(|source| SplitError::Prepare {
                    file: f.clone(),
                    source,
                })?;
                sum.windows_disjoint += prepare::windows(s, &r, p, p.window_samples - 1).len();
                sum.windows_stride_2s +=
                    prepare::windows(s, &r, p, p.stride_samples(Seconds(2.0))).len();
            }
            out.push(sum);
        }
    }
    Ok(out)
}
