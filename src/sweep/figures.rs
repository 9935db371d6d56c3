//! A sweep's figures: per contender, where it converged (`success_<contender>.svg`), and every
//! run's camera path, one panel per contender (`paths.svg`).

use super::findings::contenders_of;
use super::outputs::OutputError;
use super::rows::Row;
use crate::camera::Marker;
use crate::scene::Scene;
use plotters::prelude::*;
use std::path::Path;

type Drawn = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// Green for a run that converged, red for one that did not (in the figures and `sweep.rrd`).
pub(super) fn outcome_colour(row: &Row) -> RGBColor {
    if row.converged() {
        RGBColor(30, 160, 60)
    } else {
        RGBColor(220, 40, 40)
    }
}

/// `lo..hi` of `values` padded by 5 % (a unit range when there are none).
fn padded(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad)..(hi + pad)
}

fn drawn(file: &Path, draw: impl FnOnce() -> Drawn) -> Result<(), OutputError> {
    draw().map_err(|source| OutputError::Recording {
        file: file.to_path_buf(),
        source,
    })
}

/// The two columns that vary most (largest spread relative to their mean magnitude), if any.
fn most_varied(columns: &[String], rows: &[Row]) -> Vec<usize> {
    let mut spread: Vec<(usize, f64)> = (0..columns.len())
        .map(|c| {
            let v: Vec<f64> = rows.iter().map(|r| r.values[c]).collect();
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
            let scale = v.iter().map(|x| x.abs()).sum::<f64>() / n;
            (c, std / scale.max(1e-12))
        })
        .collect();
    spread.sort_by(|a, b| b.1.total_cmp(&a.1));
    spread.into_iter().take(2).map(|(c, _)| c).collect()
}

/// One SVG per contender: each run a dot over the two most varied dimensions (the run index
/// when only one varies), green when it converged, red when not. None when nothing varies.
pub(super) fn success(out: &Path, columns: &[String], rows: &[Row]) -> Result<(), OutputError> {
    let dims = most_varied(columns, rows);
    if dims.is_empty() {
        return Ok(());
    }
    let axis = |r: &Row, k: usize| dims.get(k).map_or(r.run as f64, |&c| r.values[c]);
    let name = |k: usize| dims.get(k).map_or("run", |&c| columns[c].as_str());
    for contender in contenders_of(rows) {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.contender == contender).collect();
        let file = out.join(format!("success_{}.svg", contender.slug()));
        drawn(&file, || {
            let root = SVGBackend::new(&file, (640, 480)).into_drawing_area();
            root.fill(&WHITE)?;
            let k = mine.iter().filter(|r| r.converged()).count();
            let mut chart = ChartBuilder::on(&root)
                .caption(
                    format!("{contender}: {k} of {} converged (green)", mine.len()),
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(
                    padded(mine.iter().map(|r| axis(r, 0))),
                    padded(mine.iter().map(|r| axis(r, 1))),
                )?;
            chart
                .configure_mesh()
                .x_desc(name(0))
                .y_desc(name(1))
                .draw()?;
            chart
                .draw_series(mine.iter().map(|r| {
                    Circle::new((axis(r, 0), axis(r, 1)), 4, outcome_colour(r).filled())
                }))?;
            root.present()?;
            Ok(())
        })?;
    }
    Ok(())
}

/// `paths.svg`: every run's camera path seen from above (world x, y), one panel per contender
/// on the same axes, green when it converged, red when not, a dot at its start, beside the
/// marker's outline.
pub(super) fn paths(
    out: &Path,
    base: &Scene,
    rows: &[Row],
    paths: &[Vec<[f32; 3]>],
) -> Result<(), OutputError> {
    let contenders = contenders_of(rows);
    if contenders.is_empty() {
        return Ok(());
    }
    let file = out.join("paths.svg");
    let columns = contenders.len().min(4);
    let lines = contenders.len().div_ceil(columns);
    let mut marker: Vec<(f64, f64)> = Marker::from(&base.marker)
        .corners_in_world()
        .iter()
        .map(|p| (p.x, p.y))
        .collect();
    marker.push(marker[0]);
    let xy = |p: &[f32; 3]| (f64::from(p[0]), f64::from(p[1]));
    let all = || paths.iter().flatten().map(xy).chain(marker.iter().copied());
    let (x_range, y_range) = (padded(all().map(|p| p.0)), padded(all().map(|p| p.1)));
    drawn(&file, || {
        let size = (420 * columns as u32, 60 + 400 * lines as u32);
        let root = SVGBackend::new(&file, size).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(
            "The camera's path in every run, seen from above (green: converged; dot: start; square: the marker)",
            ("sans-serif", 20),
        )?;
        for (panel, contender) in root.split_evenly((lines, columns)).iter().zip(&contenders) {
            let mine: Vec<(&Row, &Vec<[f32; 3]>)> = rows
                .iter()
                .zip(paths)
                .filter(|(r, _)| r.contender == *contender)
                .collect();
            let k = mine.iter().filter(|(r, _)| r.converged()).count();
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{contender}: {k} of {} converged", mine.len()),
                    ("sans-serif", 17),
                )
                .margin(8)
                .x_label_area_size(32)
                .y_label_area_size(52)
                .build_cartesian_2d(x_range.clone(), y_range.clone())?;
            chart
                .configure_mesh()
                .x_desc("world x [m]")
                .y_desc("world y [m]")
                .light_line_style(WHITE)
                .draw()?;
            chart.draw_series(std::iter::once(PathElement::new(
                marker.clone(),
                BLACK.stroke_width(2),
            )))?;
            for (row, path) in &mine {
                let colour = outcome_colour(row);
                chart.draw_series(std::iter::once(PathElement::new(
                    path.iter().map(xy).collect::<Vec<_>>(),
                    colour.mix(0.7).stroke_width(1),
                )))?;
                if let Some(start) = path.first() {
                    chart.draw_series(std::iter::once(Circle::new(
                        xy(start),
                        3,
                        colour.filled(),
                    )))?;
                }
            }
        }
        root.present()?;
        Ok(())
    })
}
