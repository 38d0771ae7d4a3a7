//! The tidy platoon CSV: one row per vehicle per sample.
//!
//! Columns: `source, platoon_id, position_in_platoon, vehicle_id, t_s, x_m, v_mps, a_mps2,
//! length_m, lane, gap_m, v_src, a_src, driver` (see the shared data README). Rows of a span are
//! grouped (all rows of one `(source, platoon_id)` are contiguous) and, within a vehicle,
//! ordered by time; the reader checks both and reports the line that breaks them.

use crate::csvio::CsvFile;
use crate::error::{DataError, Result};
use crate::span::{Span, SpanVehicle};
use platoon_core::{Metres, MetresPerSecond, MetresPerSecondSquared, Seconds};
use std::io::Write;
use std::path::Path;

/// The tidy header, in order.
pub const COLUMNS: [&str; 14] = [
    "source",
    "platoon_id",
    "position_in_platoon",
    "vehicle_id",
    "t_s",
    "x_m",
    "v_mps",
    "a_mps2",
    "length_m",
    "lane",
    "gap_m",
    "v_src",
    "a_src",
    "driver",
];

/// Tolerance when matching sample times between vehicles of a span, seconds.
const TIME_TOL: f64 = 1e-6;

/// Reads every span of a tidy file (plain or gzip), streaming row by row.
///
/// Memory is that of the spans themselves (a few numbers per sample), never of the text.
pub fn read_spans(path: &Path) -> Result<Vec<Span>> {
    let mut spans = Vec::new();
    for_each_span(path, |s| {
        spans.push(s);
        Ok(())
    })?;
    Ok(spans)
}

/// Calls `f` with each span of a tidy file as soon as its last row has been read.
pub fn for_each_span(path: &Path, mut f: impl FnMut(Span) -> Result<()>) -> Result<()> {
    let mut csv = CsvFile::open(path)?;
    let mut col = [0usize; COLUMNS.len()];
    for (c, name) in col.iter_mut().zip(COLUMNS) {
        *c = csv.column(name)?;
    }
    let [
        c_src,
        c_pid,
        c_pos,
        c_vid,
        c_t,
        c_x,
        c_v,
        c_a,
        c_len,
        c_lane,
        _c_gap,
        c_vsrc,
        c_asrc,
        c_drv,
    ] = col;

    let mut cur: Option<Span> = None;
    let mut seen = std::collections::HashSet::new();
    while csv.next_record()? {
        let source = csv.str(c_src)?;
        if source.is_empty() {
            return Err(csv.field_error(c_src, "empty"));
        }
        let pid =
            u32::try_from(csv.u64(c_pid)?).map_err(|_| csv.field_error(c_pid, "too large"))?;
        let pos = csv.u64(c_pos)? as usize;
        if pos == 0 {
            return Err(csv.field_error(c_pos, "positions start at 1 (the leader)"));
        }
        let vid = csv.str(c_vid)?;
        if vid.is_empty() {
            return Err(csv.field_error(c_vid, "empty"));
        }
        let t = csv.f64(c_t)?;
        let x = csv.f64(c_x)?;
        let v = csv.f64(c_v)?;
        let a = csv.f64(c_a)?;
        let len = csv.opt_f64(c_len)?;
        if let Some(l) = len
            && l <= 0.0
        {
            return Err(csv.field_error(c_len, format!("`{l}` is not a positive length")));
        }
        let lane = match csv.raw(c_lane) {
            b"" => None,
            _ => Some(
                u32::try_from(csv.u64(c_lane)?)
                    .map_err(|_| csv.field_error(c_lane, "too large"))?,
            ),
        };

        let same = cur
            .as_ref()
            .is_some_and(|s| s.source == source && s.platoon_id == pid);
        if !same {
            if let Some(done) = cur.take() {
                check_span(&done, &csv)?;
                f(done)?;
            }
            if !seen.insert((source.to_string(), pid)) {
                return Err(csv.record_error(format!(
                    "rows of span {source}/{pid} are not contiguous (the span appeared earlier in the file)"
                )));
            }
            cur = Some(Span {
                source: source.to_string(),
                platoon_id: pid,
                lane,
                t: Vec::new(),
                vehicles: Vec::new(),
            });
        }
        let span = cur.as_mut().expect("set above");
        if pos > span.vehicles.len() + 1 {
            return Err(csv.field_error(
                c_pos,
                format!(
                    "position {pos} appears before position {}",
                    span.vehicles.len() + 1
                ),
            ));
        }
        if pos == span.vehicles.len() + 1 {
            span.vehicles.push(SpanVehicle {
                id: vid.to_string(),
                length: len.map(Metres),
                driver: csv.str(c_drv)?.to_string(),
                x: Vec::new(),
                v: Vec::new(),
                a: Vec::new(),
                v_src: csv.str(c_vsrc)?.to_string(),
                a_src: csv.str(c_asrc)?.to_string(),
            });
        } else if pos < span.vehicles.len() {
            return Err(csv.field_error(
                c_pos,
                format!(
                    "rows of position {pos} resume after position {}",
                    span.vehicles.len()
                ),
            ));
        }
        let veh = span.vehicles.last_mut().expect("pushed above");
        if veh.id != vid {
            return Err(csv.field_error(
                c_vid,
                format!(
                    "vehicle {vid} at position {pos}, which was vehicle {}",
                    veh.id
                ),
            ));
        }
        let k = veh.x.len();
        if pos == 1 {
            if let Some(prev) = span.t.last()
                && t <= prev.get() + TIME_TOL
            {
                return Err(csv.field_error(
                    c_t,
                    format!("time {t} s does not increase (previous {} s)", prev.get()),
                ));
            }
            span.t.push(Seconds(t));
        } else {
            match span.t.get(k) {
                Some(tk) if (tk.get() - t).abs() <= TIME_TOL => {}
                Some(tk) => {
                    return Err(csv.field_error(
                        c_t,
                        format!(
                            "time {t} s, but the leader's sample {k} is at {} s",
                            tk.get()
                        ),
                    ));
                }
                None => {
                    return Err(csv
                        .field_error(c_t, format!("time {t} s is past the leader's last sample")));
                }
            }
        }
        veh.x.push(Metres(x));
        veh.v.push(MetresPerSecond(v));
        veh.a.push(MetresPerSecondSquared(a));
    }
    if let Some(done) = cur.take() {
        check_span(&done, &csv)?;
        f(done)?;
    }
    Ok(())
}

fn check_span(span: &Span, csv: &CsvFile) -> Result<()> {
    for (i, v) in span.vehicles.iter().enumerate() {
        if v.x.len() != span.t.len() {
            return Err(DataError::Inconsistent {
                path: csv.path().to_path_buf(),
                line: csv.line(),
                message: format!(
                    "span {}/{}: vehicle {} (position {}) has {} samples, the leader {}",
                    span.source,
                    span.platoon_id,
                    v.id,
                    i + 1,
                    v.x.len(),
                    span.t.len()
                ),
            });
        }
    }
    Ok(())
}

/// A time stamp as the tidy format writes it: milliseconds at most, trailing zeros dropped but
/// one decimal kept (`757.1`, `757.0`, `12.033` for 30 Hz data).
fn time_text(t: f64) -> String {
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0');
    if s.ends_with('.') {
        format!("{s}0")
    } else {
        s.to_string()
    }
}

/// Writes spans in the tidy format (plain CSV; gzip it yourself if you like).
///
/// `gap_m` is written where both lengths are known: spacing − leader length.
pub fn write_spans<W: Write>(out: W, spans: &[Span]) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(COLUMNS)?;
    for s in spans {
        for (p, veh) in s.vehicles.iter().enumerate() {
            let leader = p.checked_sub(1).map(|q| &s.vehicles[q]);
            for k in 0..s.t.len() {
                let gap = leader.and_then(|l| l.length.map(|len| (l.x[k] - veh.x[k] - len).get()));
                w.write_record([
                    s.source.clone(),
                    s.platoon_id.to_string(),
                    (p + 1).to_string(),
                    veh.id.to_string(),
                    time_text(s.t[k].get()),
                    format!("{:.4}", veh.x[k].get()),
                    format!("{:.4}", veh.v[k].get()),
                    format!("{:.4}", veh.a[k].get()),
                    veh.length
                        .map(|l| format!("{:.3}", l.get()))
                        .unwrap_or_default(),
                    s.lane.map(|l| l.to_string()).unwrap_or_default(),
                    gap.map(|g| format!("{g:.4}")).unwrap_or_default(),
                    veh.v_src.clone(),
                    veh.a_src.clone(),
                    veh.driver.clone(),
                ])?;
            }
        }
    }
    w.flush()
}
