//! SVG plots a person looks at: error distributions, the error heat map (the paper's Fig. 5) and
//! recorded vs generated trajectories (Fig. 9 style).
//!
//! SVG keeps the text as text (no font files needed, sharp at any zoom, opens in any browser).

use anyhow::{Result, anyhow};
use platoon_core::{PlatoonTrajectory, PlatoonWindow};
use plotters::prelude::*;
use std::path::Path;

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing plot: {e:?}")
}

/// Series colours, readable on white and distinct for the colour-blind (Okabe–Ito).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// Empirical cumulative distributions of several *sorted* samples, one line each.
pub fn cdf(path: &Path, title: &str, x_label: &str, series: &[(String, Vec<f64>)]) -> Result<()> {
    let xmax = series
        .iter()
        .filter_map(|(_, s)| s.last().copied())
        .fold(1.0f64, f64::max)
        * 1.02;
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..xmax, 0f64..1.0f64)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("cumulative fraction")
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for (i, (name, s)) in series.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let n = s.len().max(1) as f64;
        // A step function, thinned to at most ~2000 points so large samples stay light.
        let every = (s.len() / 2000).max(1);
        let pts = std::iter::once((0.0, 0.0)).chain(
            s.iter()
                .enumerate()
                .filter(|(k, _)| k % every == 0 || *k + 1 == s.len())
                .map(|(k, &x)| (x, (k + 1) as f64 / n)),
        );
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(3)))
            .map_err(err)?
            .label(format!("{name} (n = {})", s.len()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)
}

#[cfg(feature = "train")]
/// Training loss and closed-loop validation MAE per epoch (the paper's Fig. 4 shows why both
/// matter: the one-step loss can fall while the generated trajectories do not improve).
pub fn training_curve(
    path: &Path,
    title: &str,
    log: &[platoon_train::EpochLog],
    best_epoch: usize,
) -> Result<()> {
    let root = SVGBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically(320);
    let n = log.len().max(1) as f64;
    let panel = |area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
                 caption: &str,
                 y_desc: &str,
                 ys: Vec<f64>,
                 color: RGBColor|
     -> Result<()> {
        let finite: Vec<f64> = ys.iter().copied().filter(|y| y.is_finite()).collect();
        let hi = finite.iter().copied().fold(1e-9, f64::max) * 1.05;
        let lo = finite
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .min(hi * 0.5)
            .max(0.0);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5f64..n + 0.5, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc(y_desc)
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                ys.iter()
                    .enumerate()
                    .filter(|(_, y)| y.is_finite())
                    .map(|(k, &y)| ((k + 1) as f64, y)),
                color.stroke_width(2),
            ))
            .map_err(err)?;
        if let Some(&y) = ys.get(best_epoch.wrapping_sub(1)).filter(|y| y.is_finite()) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (best_epoch as f64, y),
                    5,
                    BLACK.filled(),
                )))
                .map_err(err)?;
        }
        Ok(())
    };
    panel(
        &top,
        &format!("{title}: training loss (position MSE, fed states per the schedule)"),
        "loss (m²)",
        log.iter().map(|e| e.train_loss).collect(),
        PALETTE[0],
    )?;
    panel(
        &bottom,
        "closed-loop validation MAE (ε = 0, as at inference); dot = kept epoch",
        "MAE (m)",
        log.iter().map(|e| e.val_mae_m).collect(),
        PALETTE[1],
    )?;
    root.present().map_err(err)
}

/// Viridis-like colour map on [0, 1] (five anchor colours of matplotlib's viridis, interpolated).
fn viridis(t: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (A[i], A[i + 1]);
    let m = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The error heat map: mean AE per follower (rows, vehicle 2..I) and time step (columns, t = dt..).
///
/// `heat`: `[followers][steps]`, metres, steps starting at the second sample.
pub fn heat_map(path: &Path, title: &str, heat: &[Vec<f64>], dt: f64) -> Result<()> {
    heat_maps_with(path, &[(title.to_string(), heat)], dt, 420)
}

#[cfg(feature = "train")]
/// Several heat maps, one above the other, on one colour scale (to compare models).
pub fn heat_maps(path: &Path, maps: &[(String, &Vec<Vec<f64>>)], dt: f64) -> Result<()> {
    let maps: Vec<(String, &[Vec<f64>])> = maps
        .iter()
        .map(|(t, m)| (format!("{t}: mean AE"), m.as_slice()))
        .collect();
    heat_maps_with(path, &maps, dt, 260)
}

fn heat_maps_with(
    path: &Path,
    maps: &[(String, &[Vec<f64>])],
    dt: f64,
    row_height: u32,
) -> Result<()> {
    let vmax = maps
        .iter()
        .flat_map(|(_, m)| m.iter().flatten().copied())
        .fold(1e-9, f64::max);
    let height = row_height * maps.len().max(1) as u32;
    let root = SVGBackend::new(path, (1000, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (main, bar) = root.split_horizontally(880);
    for (area, (title, heat)) in main.split_evenly((maps.len().max(1), 1)).iter().zip(maps) {
        draw_heat(area, title, heat, dt, vmax)?;
    }
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(50)
        .margin_bottom(64)
        .margin_right(10)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..1f64, 0f64..vmax)
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("AE (m)")
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let steps = 100;
    cb.draw_series((0..steps).map(|k| {
        let (a, b) = (
            k as f64 / steps as f64 * vmax,
            (k + 1) as f64 / steps as f64 * vmax,
        );
        Rectangle::new([(0.0, a), (1.0, b)], viridis((a + b) / 2.0 / vmax).filled())
    }))
    .map_err(err)?;
    root.present().map_err(err)
}

fn draw_heat(area: &Area, title: &str, heat: &[Vec<f64>], dt: f64, vmax: f64) -> Result<()> {
    let rows = heat.len();
    let cols = heat.first().map_or(0, Vec::len);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(90)
        .build_cartesian_2d(0f64..cols as f64 * dt, 1.5f64..(rows as f64 + 1.5))
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time in window (s)")
        .y_desc("vehicle in platoon")
        .y_labels(rows)
        .y_label_formatter(&|y| format!("{}", y.round() as i64))
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(heat.iter().enumerate().flat_map(|(r, row)| {
            row.iter().enumerate().map(move |(c, &v)| {
                let y = r as f64 + 2.0;
                let x0 = c as f64 * dt;
                Rectangle::new(
                    [(x0, y - 0.5), (x0 + dt, y + 0.5)],
                    viridis(v / vmax).filled(),
                )
            })
        }))
        .map_err(err)?;
    Ok(())
}

/// Recorded (solid) and generated (dashed) positions of every vehicle of one window.
pub fn trajectories(
    path: &Path,
    model: &str,
    rec: &PlatoonWindow,
    gen_: &PlatoonTrajectory,
) -> Result<()> {
    let root = SVGBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = format!(
        "{model}: window {} (t0 = {:.1} s), recorded — vs generated - -",
        rec.id,
        rec.t0.get()
    );
    draw_traj(&root, &title, rec, gen_, 20)?;
    root.present().map_err(err)
}

#[cfg(feature = "train")]
/// One panel per model, each with the record (solid) and that model's generation (dashed), on
/// one window (the paper's Figs. 9 and 11).
pub fn trajectory_panels(
    path: &Path,
    rec: &PlatoonWindow,
    models: &[(String, &PlatoonTrajectory)],
) -> Result<()> {
    let cols = 2usize;
    let rows = models.len().div_ceil(cols).max(1);
    let root = SVGBackend::new(path, (1200, 430 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    for (area, (name, g)) in root.split_evenly((rows, cols)).iter().zip(models) {
        draw_traj(area, &format!("{name} — window {}", rec.id), rec, g, 17)?;
    }
    root.present().map_err(err)
}

fn draw_traj(
    area: &Area,
    title: &str,
    rec: &PlatoonWindow,
    gen_: &PlatoonTrajectory,
    font: u32,
) -> Result<()> {
    let t: Vec<f64> = (0..rec.samples())
        .map(|k| k as f64 * rec.dt.get())
        .collect();
    let all = rec.x.iter().chain(&gen_.x).flatten().map(|m| m.get());
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
        (l.min(x), h.max(x))
    });
    let pad = (hi - lo).max(1.0) * 0.04;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", font))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(0f64..*t.last().unwrap_or(&1.0), (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time in window (s)")
        .y_desc("position (m)")
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for i in 0..rec.vehicles() {
        let c = PALETTE[i % PALETTE.len()];
        let name = if i == 0 {
            format!("1 (leader, id {})", rec.vehicle_ids[0])
        } else {
            format!("{} (id {})", i + 1, rec.vehicle_ids[i])
        };
        chart
            .draw_series(LineSeries::new(
                t.iter().copied().zip(rec.x[i].iter().map(|m| m.get())),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
        if i > 0 {
            chart
                .draw_series(DashedLineSeries::new(
                    t.iter().copied().zip(gen_.x[i].iter().map(|m| m.get())),
                    8,
                    5,
                    c.stroke_width(2),
                ))
                .map_err(err)?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    Ok(())
}
