//! Raw NGSIM trajectories, as users download them, streamed into compact per-vehicle series.
//!
//! # Accepted files
//!
//! - **Per-period files** with the 18 standard columns `Vehicle_ID, Frame_ID, Total_Frames,
//!   Global_Time, Local_X, Local_Y, Global_X, Global_Y, v_Length, v_Width, v_Class, v_Vel, v_Acc,
//!   Lane_ID, Preceding, Following, Space_Headway, Time_Headway`;
//! - **the data portal's combined export**: the same columns (header case and order may differ)
//!   plus `Location` (`i-80`, `us-101`, `lankershim`, `peachtree`) and zone/direction columns, all
//!   sites and periods in one file, rows in no particular order, some rows duplicated.
//!
//! Plain or gzip-compressed (detected from the content). Columns are looked up by name, ASCII
//! case-insensitively; only these are read: `Vehicle_ID`, `Frame_ID`, `Local_Y`, `v_Length`,
//! `v_Vel`, `v_Acc`, `Lane_ID`, `Preceding` (required), `Global_Time` (optional: without it the
//! recording period is unknown) and `Location` (optional, required when
//! [`NgsimOptions::location`] is set). Everything else is ignored.
//!
//! # Units and definitions
//!
//! The series are kept **as published**, in NGSIM's units, so that nothing is rounded twice:
//!
//! - `Frame_ID`: 10 Hz frames ([`FRAME_INTERVAL`] = 0.1 s); the time of a frame is `Frame_ID / 10`
//!   seconds, the clock the shared tidy files use;
//! - `Local_Y`: longitudinal position of the **front bumper**, feet, increasing in the direction
//!   of travel;
//! - `v_Vel` ft/s (must be ≥ 0), `v_Acc` ft/s² (any sign), `v_Length` ft (must be ≥ 0; 0 = the
//!   source left it empty, i.e. unknown);
//! - `Lane_ID`: 1 = leftmost lane; `Preceding`: the `Vehicle_ID` of the vehicle ahead, 0 = none.
//!
//! The typed accessors ([`NgsimVehicle::x`], [`NgsimVehicle::speed`],
//! [`NgsimVehicle::acceleration`], [`NgsimVehicle::time`]) convert to SI on the way out.
//!
//! # Recording periods and vehicle identity
//!
//! In the combined export `Vehicle_ID` and `Frame_ID` restart in every recording period (and in
//! every site). A vehicle is therefore keyed by **(Location, Vehicle_ID, period)**, where the
//! period is derived from `Global_Time` (ms since the Unix epoch) when it is non-zero:
//! `Global_Time − 100 · Frame_ID` is the instant of frame 0, constant within a period. That
//! instant is taken to the whole minute (floor), and minutes that lie within
//! [`PERIOD_MERGE_MINUTES`] of each other (per site) are merged into one period, so jitter in
//! `Global_Time` never splits a vehicle while real periods (15 minutes or more apart) stay
//! separate. [`NgsimVehicle::period_ms`] is the first minute of the merged period, or `None`
//! where `Global_Time` is 0 (per-period files; the vehicle id alone is then the key). Vehicles
//! of different `(location, period_ms)` never interact: [`Preceding`](NgsimVehicle::preceding)
//! refers to a vehicle of the same site and period.
//!
//! # Order, duplicates, validation
//!
//! Each vehicle's rows are sorted by frame (stable, so the file order decides between equal
//! frames). Of several rows for the same vehicle and frame the first one read is kept and the
//! others are dropped and counted ([`ReadStats::duplicates`]); those among them that differ
//! from the kept row in a column read here are counted again in
//! [`ReadStats::conflicting_duplicates`] (the portal's duplicates are exact copies, so a
//! non-zero count points at a period-keying problem). Non-numbers, non-finite values, negative
//! speeds or lengths, and ids or lanes out of range are errors naming the file, line, column and
//! field ([`DataError::Field`](crate::DataError::Field)).
//!
//! # Memory
//!
//! Records are parsed in one reused buffer (no allocation per row); each kept row costs 26
//! bytes of struct-of-arrays storage: frame `u32`, `Local_Y` `f64` (feet; 3 decimals at
//! thousands of feet need more than an `f32`), `v_Vel` and `v_Acc` `f32`, lane `u16`,
//! preceding `u32`. While reading, vector growth can double that transiently; the vectors are
//! shrunk at the end. The 12 M-row combined export thus needs about 0.3–0.6 GB.

use crate::csvio::CsvFile;
use crate::error::Result;
use platoon_core::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use std::collections::HashMap;
use std::path::Path;

/// Time between NGSIM frames (10 Hz).
pub const FRAME_INTERVAL: Seconds = Seconds(0.1);

/// Milliseconds per NGSIM frame, as `Global_Time` counts them.
const MS_PER_FRAME: i64 = 100;

/// Frame-0 instants (whole minutes) at most this far apart are one recording period.
pub const PERIOD_MERGE_MINUTES: i64 = 2;

/// Decompressed bytes between two calls of the progress callback.
const PROGRESS_EVERY: u64 = 1 << 20;

/// How to read a raw NGSIM file.
#[derive(Clone, Debug, Default)]
pub struct NgsimOptions {
    /// Keep only the rows whose `Location` equals this (ASCII case-insensitive, surrounding
    /// spaces ignored), e.g. `i-80`. Requires a `Location` column. `None` keeps every row.
    pub location: Option<String>,
}

/// One vehicle of one recording period: its rows as parallel arrays sorted by frame, one entry
/// per frame, in NGSIM's units (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct NgsimVehicle {
    /// `Vehicle_ID`, unique within `(location, period_ms)`.
    pub id: u64,
    /// `Location` as first written in the file, `None` when the file has no such column.
    pub location: Option<String>,
    /// Start of the recording period (frame 0) to the minute, ms since the Unix epoch, derived
    /// from `Global_Time`; `None` where `Global_Time` is 0 or absent.
    pub period_ms: Option<i64>,
    /// `v_Length` (first non-zero value) in metres; `None` when every row has 0 (unknown).
    pub length: Option<Metres>,
    /// `Frame_ID`, strictly increasing (gaps are possible where the vehicle was not observed).
    pub frame: Vec<u32>,
    /// `Local_Y`, front-bumper position, feet.
    pub y_ft: Vec<f64>,
    /// `v_Vel`, ft/s, ≥ 0.
    pub v_ftps: Vec<f32>,
    /// `v_Acc`, ft/s².
    pub a_ftps2: Vec<f32>,
    /// `Lane_ID`.
    pub lane: Vec<u16>,
    /// `Preceding`: id of the vehicle ahead, 0 = none.
    pub preceding: Vec<u32>,
}

impl NgsimVehicle {
    /// Number of frames (rows kept).
    pub fn len(&self) -> usize {
        self.frame.len()
    }

    /// Whether the vehicle has no rows (never true for a vehicle returned by [`read_ngsim`]).
    pub fn is_empty(&self) -> bool {
        self.frame.is_empty()
    }

    /// Index of `frame` in the series, if the vehicle was observed then.
    pub fn find_frame(&self, frame: u32) -> Option<usize> {
        let first = *self.frame.first()?;
        // Frames are strictly increasing, so index ≤ frame − first; consecutive frames hit at once.
        let guess = frame.checked_sub(first)? as usize;
        if self.frame.get(guess) == Some(&frame) {
            return Some(guess);
        }
        self.frame.binary_search(&frame).ok()
    }

    /// Time of sample `k`: `Frame_ID / 10`.
    pub fn time(&self, k: usize) -> Seconds {
        frame_time(self.frame[k])
    }

    /// Front-bumper position of sample `k`, metres.
    pub fn x(&self, k: usize) -> Metres {
        Metres::from_feet(self.y_ft[k])
    }

    /// Speed of sample `k`, m/s.
    pub fn speed(&self, k: usize) -> MetresPerSecond {
        MetresPerSecond::from_feet_per_second(f64::from(self.v_ftps[k]))
    }

    /// Acceleration of sample `k`, m/s².
    pub fn acceleration(&self, k: usize) -> MetresPerSecondSquared {
        MetresPerSecondSquared::from_feet_per_second_squared(f64::from(self.a_ftps2[k]))
    }
}

/// The time of an NGSIM frame on the tidy files' clock: `Frame_ID / 10` seconds.
pub fn frame_time(frame: u32) -> Seconds {
    Seconds(f64::from(frame) / 10.0)
}

/// What reading a raw NGSIM file did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadStats {
    /// Data records in the file (header excluded).
    pub rows_read: u64,
    /// Records skipped because their `Location` is not the one asked for.
    pub rows_other_location: u64,
    /// Records dropped as repeats of an earlier (vehicle, frame).
    pub duplicates: u64,
    /// Those of [`ReadStats::duplicates`] that differ from the kept row in a column read here.
    pub conflicting_duplicates: u64,
    /// Records kept: `rows_read − rows_other_location − duplicates`.
    pub rows_kept: u64,
    /// Decompressed bytes read.
    pub bytes: u64,
    /// Distinct `Location` values in the file (first spelling seen, in order of appearance);
    /// empty when there is no `Location` column.
    pub locations: Vec<String>,
}

/// A raw NGSIM file, read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NgsimData {
    /// The vehicles, sorted by (location, period, id).
    pub vehicles: Vec<NgsimVehicle>,
    /// Counts of what was read, kept and dropped.
    pub stats: ReadStats,
}

/// Column indices of the fields read.
struct Columns {
    vid: usize,
    frame: usize,
    y: usize,
    len: usize,
    v: usize,
    a: usize,
    lane: usize,
    prec: usize,
    global_time: Option<usize>,
    location: Option<usize>,
}

impl Columns {
    fn find(csv: &CsvFile, opts: &NgsimOptions) -> Result<Self> {
        Ok(Self {
            vid: csv.column("Vehicle_ID")?,
            frame: csv.column("Frame_ID")?,
            y: csv.column("Local_Y")?,
            len: csv.column("v_Length")?,
            v: csv.column("v_Vel")?,
            a: csv.column("v_Acc")?,
            lane: csv.column("Lane_ID")?,
            prec: csv.column("Preceding")?,
            global_time: csv.find_column("Global_Time"),
            location: match opts.location {
                Some(_) => Some(csv.column("Location")?),
                None => csv.find_column("Location"),
            },
        })
    }
}

/// Key of a vehicle while reading: (location index, id, frame-0 minute).
type Key = (u16, u64, Option<i64>);

/// A vehicle being read, rows in file order.
#[derive(Default)]
struct Builder {
    key: Key,
    length_ft: f64,
    frame: Vec<u32>,
    y: Vec<f64>,
    v: Vec<f32>,
    a: Vec<f32>,
    lane: Vec<u16>,
    prec: Vec<u32>,
}

impl Builder {
    fn append(&mut self, other: Builder) {
        if self.length_ft == 0.0 {
            self.length_ft = other.length_ft;
        }
        self.frame.extend(other.frame);
        self.y.extend(other.y);
        self.v.extend(other.v);
        self.a.extend(other.a);
        self.lane.extend(other.lane);
        self.prec.extend(other.prec);
    }
}

/// Reads a raw NGSIM file (per-period or the portal's combined export, plain or gzip).
///
/// `progress`, when given, is called with the decompressed bytes read so far about every MiB,
/// and once more at the end.
///
/// # Errors
///
/// - [`DataError::Io`](crate::DataError::Io), [`DataError::Empty`](crate::DataError::Empty);
/// - [`DataError::MissingColumn`](crate::DataError::MissingColumn), including `Location` when
///   [`NgsimOptions::location`] is set and the file has none;
/// - [`DataError::FieldCount`](crate::DataError::FieldCount) for a truncated or overlong record;
/// - [`DataError::Field`](crate::DataError::Field) for a value that does not parse or is
///   impossible;
/// - [`DataError::Inconsistent`](crate::DataError::Inconsistent) when a requested location
///   matches no row (the message lists the locations found).
pub fn read_ngsim(
    path: &Path,
    opts: &NgsimOptions,
    mut progress: Option<&mut dyn FnMut(u64)>,
) -> Result<NgsimData> {
    let mut csv = CsvFile::open(path)?;
    let col = Columns::find(&csv, opts)?;
    let wanted = opts.location.as_deref().map(str::trim);

    let mut stats = ReadStats::default();
    // Distinct locations (raw bytes as first seen) and whether each is kept.
    let mut locations: Vec<(Vec<u8>, bool)> = Vec::new();
    let mut last_loc: Option<u16> = None;
    let mut builders: Vec<Builder> = Vec::new();
    let mut index: HashMap<Key, usize> = HashMap::new();
    let mut last: Option<(Key, usize)> = None;
    let mut next_report = PROGRESS_EVERY;

    while csv.next_record()? {
        stats.rows_read += 1;
        if let Some(report) = progress.as_mut() {
            let pos = csv.byte_position();
            if pos >= next_report {
                report(pos);
                next_report = pos + PROGRESS_EVERY;
            }
        }

        let loc = match col.location {
            None => 0,
            Some(c) => {
                let raw = csv.raw(c);
                let known = |i: u16| locations[usize::from(i)].0.eq_ignore_ascii_case(raw);
                let i = match last_loc.filter(|&i| known(i)) {
                    Some(i) => i,
                    None => {
                        let i = match (0..locations.len())
                            .find(|&i| locations[i].0.eq_ignore_ascii_case(raw))
                        {
                            Some(i) => i,
                            None => {
                                let keep =
                                    wanted.is_none_or(|w| w.as_bytes().eq_ignore_ascii_case(raw));
                                locations.push((raw.to_vec(), keep));
                                locations.len() - 1
                            }
                        };
                        u16::try_from(i).map_err(|_| {
                            csv.field_error(c, "more than 65 535 distinct locations")
                        })?
                    }
                };
                last_loc = Some(i);
                if !locations[usize::from(i)].1 {
                    stats.rows_other_location += 1;
                    continue;
                }
                i
            }
        };

        let vid = csv.u64(col.vid)?;
        if vid > u64::from(u32::MAX) {
            return Err(csv.field_error(
                col.vid,
                format!("vehicle id {vid} is too large (at most {})", u32::MAX),
            ));
        }
        let frame = to_u32(&csv, col.frame)?;
        let y = csv.f64(col.y)?;
        let len = csv.f64(col.len)?;
        if len < 0.0 {
            return Err(csv.field_error(col.len, format!("`{len}` is a negative length")));
        }
        let v = csv.f64(col.v)?;
        if v < 0.0 {
            return Err(csv.field_error(col.v, format!("`{v}` is a negative speed")));
        }
        let v = to_f32(&csv, col.v, v)?;
        let a = csv.f64(col.a)?;
        let a = to_f32(&csv, col.a, a)?;
        let lane = u16::try_from(csv.u64(col.lane)?)
            .map_err(|_| csv.field_error(col.lane, "lane number too large"))?;
        let prec = to_u32(&csv, col.prec)?;
        let minute = match col.global_time {
            Some(c) => match csv.u64(c)? {
                0 => None,
                gt => {
                    let gt = i64::try_from(gt)
                        .map_err(|_| csv.field_error(c, "time stamp too large"))?;
                    Some((gt - i64::from(frame) * MS_PER_FRAME).div_euclid(60_000))
                }
            },
            None => None,
        };

        let key = (loc, vid, minute);
        let b = match last {
            Some((k, i)) if k == key => i,
            _ => {
                let i = *index.entry(key).or_insert_with(|| {
                    builders.push(Builder {
                        key,
                        ..Builder::default()
                    });
                    builders.len() - 1
                });
                last = Some((key, i));
                i
            }
        };
        let b = &mut builders[b];
        if b.length_ft == 0.0 {
            b.length_ft = len;
        }
        b.frame.push(frame);
        b.y.push(y);
        b.v.push(v);
        b.a.push(a);
        b.lane.push(lane);
        b.prec.push(prec);
    }
    stats.bytes = csv.byte_position();
    if let Some(report) = progress.as_mut() {
        report(stats.bytes);
    }
    stats.locations = locations
        .iter()
        .map(|(l, _)| String::from_utf8_lossy(l).into_owned())
        .collect();
    if let Some(w) = wanted
        && !locations.iter().any(|(_, keep)| *keep)
    {
        return Err(csv.record_error(format!(
            "no row has Location `{w}` (locations in the file: {})",
            stats.locations.join(", ")
        )));
    }
    drop(index);

    let builders = merge_periods(builders);
    let mut vehicles = Vec::with_capacity(builders.len());
    for b in builders {
        let location = col
            .location
            .map(|_| stats.locations[usize::from(b.key.0)].clone());
        vehicles.push(finish(b, location, &mut stats));
    }
    vehicles
        .sort_by(|p, q| (&p.location, p.period_ms, p.id).cmp(&(&q.location, q.period_ms, q.id)));
    stats.rows_kept = vehicles.iter().map(|v| v.len() as u64).sum();
    Ok(NgsimData { vehicles, stats })
}

fn to_u32(csv: &CsvFile, col: usize) -> Result<u32> {
    let v = csv.u64(col)?;
    u32::try_from(v)
        .map_err(|_| csv.field_error(col, format!("{v} is too large (at most {})", u32::MAX)))
}

fn to_f32(csv: &CsvFile, col: usize, v: f64) -> Result<f32> {
    let f = v as f32;
    if f.is_finite() {
        Ok(f)
    } else {
        Err(csv.field_error(col, format!("`{v}` is out of range")))
    }
}

/// Maps every frame-0 minute to the first minute of its period (minutes within
/// [`PERIOD_MERGE_MINUTES`] of the previous one, per location, chain into one period), then merges
/// the builders that now share a key.
fn merge_periods(mut builders: Vec<Builder>) -> Vec<Builder> {
    let mut minutes: Vec<(u16, i64)> = builders
        .iter()
        .filter_map(|b| b.key.2.map(|m| (b.key.0, m)))
        .collect();
    minutes.sort_unstable();
    minutes.dedup();
    let mut canonical: HashMap<(u16, i64), i64> = HashMap::with_capacity(minutes.len());
    let mut start: Option<(u16, i64, i64)> = None; // (location, first minute, previous minute)
    for &(loc, m) in &minutes {
        let first = match start {
            Some((l, first, prev)) if l == loc && m - prev <= PERIOD_MERGE_MINUTES => first,
            _ => m,
        };
        start = Some((loc, first, m));
        canonical.insert((loc, m), first);
    }
    if canonical.iter().all(|(&(_, m), &c)| m == c) {
        return builders; // nothing to merge (the usual case)
    }
    for b in &mut builders {
        if let Some(m) = b.key.2 {
            b.key.2 = canonical.get(&(b.key.0, m)).copied().or(Some(m));
        }
    }
    // Stable: rows of a merged vehicle stay in file order of their first builder.
    builders.sort_by_key(|b| b.key);
    let mut merged: Vec<Builder> = Vec::with_capacity(builders.len());
    for b in builders {
        match merged.last_mut() {
            Some(prev) if prev.key == b.key => prev.append(b),
            _ => merged.push(b),
        }
    }
    merged
}

/// Sorts a builder's rows by frame (stable), drops repeated frames (keeping the first) and
/// counts them.
fn finish(b: Builder, location: Option<String>, stats: &mut ReadStats) -> NgsimVehicle {
    let mut out = NgsimVehicle {
        id: b.key.1,
        location,
        period_ms: b.key.2.map(|m| m * 60_000),
        length: (b.length_ft > 0.0).then(|| Metres::from_feet(b.length_ft)),
        frame: Vec::new(),
        y_ft: Vec::new(),
        v_ftps: Vec::new(),
        a_ftps2: Vec::new(),
        lane: Vec::new(),
        preceding: Vec::new(),
    };
    if b.frame.windows(2).all(|w| w[0] < w[1]) {
        // Already in order without repeats (per-period files): keep the vectors as they are.
        out.frame = b.frame;
        out.y_ft = b.y;
        out.v_ftps = b.v;
        out.a_ftps2 = b.a;
        out.lane = b.lane;
        out.preceding = b.prec;
    } else {
        let n = b.frame.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| b.frame[i]); // stable: file order decides between equal frames
        out.frame.reserve_exact(n);
        out.y_ft.reserve_exact(n);
        out.v_ftps.reserve_exact(n);
        out.a_ftps2.reserve_exact(n);
        out.lane.reserve_exact(n);
        out.preceding.reserve_exact(n);
        let mut kept = 0; // index in `b` of the last row kept
        for i in order {
            if out.frame.last() == Some(&b.frame[i]) {
                stats.duplicates += 1;
                let same = b.y[kept] == b.y[i]
                    && b.v[kept] == b.v[i]
                    && b.a[kept] == b.a[i]
                    && b.lane[kept] == b.lane[i]
                    && b.prec[kept] == b.prec[i];
                if !same {
                    stats.conflicting_duplicates += 1;
                }
                continue;
            }
            kept = i;
            out.frame.push(b.frame[i]);
            out.y_ft.push(b.y[i]);
            out.v_ftps.push(b.v[i]);
            out.a_ftps2.push(b.a[i]);
            out.lane.push(b.lane[i]);
            out.preceding.push(b.prec[i]);
        }
    }
    out.frame.shrink_to_fit();
    out.y_ft.shrink_to_fit();
    out.v_ftps.shrink_to_fit();
    out.a_ftps2.shrink_to_fit();
    out.lane.shrink_to_fit();
    out.preceding.shrink_to_fit();
    out
}
