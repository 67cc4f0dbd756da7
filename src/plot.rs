//! The convergence plot: relMSE against render seconds and against spp, log–log, one line
//! per estimator and sampler, with a slope −1 guide (an unbiased estimator's error ∝ 1/time).

use crate::converge::Row;
use crate::image::write_srgb8_png;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 500;

/// Line colours, one per estimator in order of appearance (the ten of Tableau's palette,
/// so that every `--estimator` of one run gets its own).
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// Writes the two panels for `rows` (any number of estimators) to `path` as a PNG.
pub fn plot_convergence(rows: &[Row], path: &Path) -> Result<()> {
    static FONT: Once = Once::new();
    // plotters draws text with ab_glyph from a registered font; DejaVu Sans is embedded
    // so the plot needs no system fonts.
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
    let mut buffer = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    draw(rows, &mut buffer).map_err(|e| anyhow!("cannot draw the plot: {e}"))?;
    write_srgb8_png(path, WIDTH, HEIGHT, &buffer)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(rows: &[Row], buffer: &mut [u8]) -> DrawResult {
    let root = BitMapBackend::with_buffer(buffer, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(WIDTH / 2);
    let kind = rows.first().map_or("reference", |r| match r.error {
        crate::converge::ErrorKind::Reference => "relMSE vs reference",
        crate::converge::ErrorKind::HalfDifference => "relMSE (half-difference estimate)",
    });
    panel(&left, rows, kind, "render seconds", |r| r.seconds)?;
    panel(&right, rows, kind, "samples per pixel", |r| {
        f64::from(r.spp)
    })?;
    root.present()?;
    Ok(())
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    rows: &[Row],
    y_label: &str,
    x_label: &str,
    x_of: impl Fn(&Row) -> f64,
) -> DrawResult {
    let points: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (x_of(r), r.relmse))
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .collect();
    if points.is_empty() {
        return Ok(());
    }
    let bounds = |f: fn(&(f64, f64)) -> f64| {
        let values = points.iter().map(f);
        let lo = values.clone().fold(f64::INFINITY, f64::min);
        let hi = values.fold(0.0, f64::max);
        (lo / 1.5)..(hi * 1.5)
    };
    let (xs, ys) = (bounds(|p| p.0), bounds(|p| p.1));
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(xs.clone().log_scale(), ys.clone().log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;

    let mut names: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !names.contains(&(r.estimator.as_str(), r.sampler)) {
            names.push((r.estimator.as_str(), r.sampler));
        }
    }
    for (i, name) in names.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let label = if name.1 == "independent" {
            name.0.to_string()
        } else {
            format!("{} + {}", name.0, name.1)
        };
        let series: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| (r.estimator.as_str(), r.sampler) == *name)
            .map(|r| (x_of(r), r.relmse))
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
            .collect();
        chart
            .draw_series(LineSeries::new(
                series.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(series.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    // Slope −1 through the last point drawn.
    if let Some(&(x0, y0)) = points.last() {
        let guide = [(xs.start, y0 * x0 / xs.start), (xs.end, y0 * x0 / xs.end)];
        chart
            .draw_series(LineSeries::new(guide, BLACK.mix(0.4).stroke_width(1)))?
            .label("slope -1")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.4)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
