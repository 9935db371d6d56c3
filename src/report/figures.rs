//! The paper's figure panels for one run, drawn with plotters as one SVG: (a) camera
//! acceleration with the switch instants marked, (b) e_p, (c) e_i while IBVS is active, (d) V_σ
//! with V_d and V_v on their own (logarithmic) axes; and the camera paths of runs with several
//! servo laws side by side.

use super::Trace;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const SIZE: (u32, u32) = (1400, 900);
const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

type Panel<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type PlotResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// Contiguous runs of `Some` samples, as (t, value) polylines.
fn segments(t: &[f64], values: &[Option<f64>]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for (time, value) in t.iter().zip(values) {
        match value {
            Some(v) if v.is_finite() => current.push((*time, *v)),
            _ => {
                if !current.is_empty() {
                    out.push(std::mem::take(&mut current));
                }
            }
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

fn series_panel(
    area: &Panel,
    title: &str,
    trace: &Trace,
    names: &[&str],
    column: &dyn Fn(usize, usize) -> Option<f64>,
) -> PlotResult {
    let t_end = trace.t.last().copied().unwrap_or(1.0);
    let rows = trace.t.len();
    let (lo, hi) =
        range((0..names.len()).flat_map(|c| (0..rows).filter_map(move |r| column(r, c))));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .light_line_style(WHITE)
        .draw()?;
    for &switch in &trace.switches {
        chart.draw_series(LineSeries::new(
            [(switch, lo), (switch, hi)],
            ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1),
        ))?;
    }
    for (c, name) in names.iter().enumerate() {
        let values: Vec<Option<f64>> = (0..rows).map(|r| column(r, c)).collect();
        let color = COLORS[c % COLORS.len()];
        for (k, segment) in segments(&trace.t, &values).into_iter().enumerate() {
            let series = chart.draw_series(LineSeries::new(segment, color.stroke_width(2)))?;
            if k == 0 {
                series
                    .label(*name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

fn log_range(values: &[Option<f64>]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite() && **v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    if lo.is_finite() {
        (lo / 2.0, hi * 2.0)
    } else {
        (1e-6, 1.0)
    }
}

fn lyapunov_panel(area: &Panel, trace: &Trace) -> PlotResult {
    let t_end = trace.t.last().copied().unwrap_or(1.0);
    let (d_lo, d_hi) = log_range(&trace.v_d);
    let (v_lo, v_hi) = log_range(&trace.v_v);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "(d) V_σ: V_d (left axis), V_v (right axis)",
            ("sans-serif", 20),
        )
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, (d_lo..d_hi).log_scale())?
        .set_secondary_coord(0.0..t_end, (v_lo..v_hi).log_scale());
    let scientific = |v: &f64| format!("{v:.0e}");
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("V_d")
        .y_label_formatter(&scientific)
        .light_line_style(WHITE)
        .draw()?;
    chart
        .configure_secondary_axes()
        .y_desc("V_v")
        .y_label_formatter(&scientific)
        .draw()?;
    let positive = |v: &Option<f64>| v.filter(|x| *x > 0.0);
    let v_d: Vec<Option<f64>> = trace.v_d.iter().map(positive).collect();
    let v_v: Vec<Option<f64>> = trace.v_v.iter().map(positive).collect();
    for (k, segment) in segments(&trace.t, &v_d).into_iter().enumerate() {
        let s = chart.draw_series(LineSeries::new(segment, COLORS[0].stroke_width(2)))?;
        if k == 0 {
            s.label("V_d")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], COLORS[0]));
        }
    }
    for (k, segment) in segments(&trace.t, &v_v).into_iter().enumerate() {
        let s = chart.draw_secondary_series(LineSeries::new(segment, COLORS[1].stroke_width(2)))?;
        if k == 0 {
            s.label("V_v")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], COLORS[1]));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Draw the four panels of one run into `file` (SVG).
pub fn draw(file: &Path, title: &str, trace: &Trace) -> PlotResult {
    let root = SVGBackend::new(file, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 24))?;
    let panels = root.split_evenly((2, 2));
    series_panel(
        &panels[0],
        "(a) camera acceleration ξ̇_c* (grey: switches)",
        trace,
        &["ax", "ay", "az", "αx", "αy", "αz"],
        &|r, c| Some(trace.accel[r][c]),
    )?;
    series_panel(
        &panels[1],
        "(b) pose error e_p",
        trace,
        &["tx", "ty", "tz", "rx", "ry", "rz"],
        &|r, c| Some(trace.e_p[r][c]),
    )?;
    series_panel(
        &panels[2],
        "(c) image error e_i while IBVS is active",
        trace,
        &["x1", "y1", "x2", "y2", "x3", "y3", "x4", "y4"],
        &|r, c| trace.e_i[r].map(|e| e[c]),
    )?;
    lyapunov_panel(&panels[3], trace)?;
    root.present()?;
    Ok(())
}

/// The camera's paths in the goal frame c* (`t_c^{c*}`, the first half of e_p) of runs that
/// differ in their servo law, seen along c*'s z axis (x, y) and from its side (x, z), each
/// with its switches marked: PBVS's nearly straight line beside IBVS's curve.
pub fn draw_paths(file: &Path, title: &str, runs: &[(&str, &Trace)]) -> PlotResult {
    let root = SVGBackend::new(file, (1400, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 24))?;
    let panels = root.split_evenly((1, 2));
    // Each legend in its panel's empty corner, off the goal and the paths (Experiment 1's).
    let views = [
        (
            "(a) seen along c*'s z axis",
            1,
            "y",
            SeriesLabelPosition::UpperRight,
        ),
        (
            "(b) seen from the side",
            2,
            "z",
            SeriesLabelPosition::UpperLeft,
        ),
    ];
    for (panel, (caption, axis, name, legend)) in panels.iter().zip(views) {
        let points = |trace: &Trace| -> Vec<(f64, f64)> {
            trace.e_p.iter().map(|e| (e[0], e[axis])).collect()
        };
        let all: Vec<(f64, f64)> = runs.iter().flat_map(|(_, t)| points(t)).collect();
        let (x_lo, x_hi) = range(all.iter().map(|p| p.0));
        let (y_lo, y_hi) = range(all.iter().map(|p| p.1));
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, ("sans-serif", 20))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)?;
        chart
            .configure_mesh()
            .x_desc("x in c* [m]")
            .y_desc(format!("{name} in c* [m]"))
            .light_line_style(WHITE)
            .draw()?;
        for (k, (name, trace)) in runs.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let path = points(trace);
            let switches: Vec<_> = trace
                .switches
                .iter()
                .filter_map(|&s| trace.t.iter().position(|&t| t >= s))
                .filter_map(|k| path.get(k).copied())
                .map(|at| Circle::new(at, 5, color.filled()))
                .collect();
            chart
                .draw_series(LineSeries::new(path, color.stroke_width(2)))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
            chart.draw_series(switches)?;
        }
        chart.draw_series([Cross::new((0.0, 0.0), 8, BLACK.stroke_width(2))])?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(legend)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
