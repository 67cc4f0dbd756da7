//! Log–log line plots as PNG: the convergence plot (relMSE against render seconds and
//! against spp, one line per estimator and sampler, with a slope −1 guide: an unbiased
//! estimator's error ∝ 1/time), and any other set of panels (the scaling benchmark).

use crate::converge::Row;
use crate::image::write_srgb8_png;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

/// Width of one panel.
const PANEL_WIDTH: u32 = 600;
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

/// One named line: (x, y) points, drawn in order.
pub type Series = (String, Vec<(f64, f64)>);

/// One log–log panel.
pub struct Panel {
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// A guide of this slope through the last point drawn (−1 for error against time,
    /// 1 for time against work), if any.
    pub guide_slope: Option<f64>,
}

/// Writes the two convergence panels for `rows` (any number of estimators) to `path`.
pub fn plot_convergence(rows: &[Row], path: &Path) -> Result<()> {
    let y_label = rows.first().map_or("relMSE", |r| match r.error {
        crate::converge::ErrorKind::Reference => "relMSE vs reference",
        crate::converge::ErrorKind::HalfDifference => "relMSE (half-difference estimate)",
    });
    let mut names: Vec<(&str, &str)> = Vec::new();
    for r in rows {
        if !names.contains(&(r.estimator.as_str(), r.sampler)) {
            names.push((r.estimator.as_str(), r.sampler));
        }
    }
    let panel = |x_label: &str, x_of: fn(&Row) -> f64| Panel {
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        series: names
            .iter()
            .map(|name| {
                let label = if name.1 == "independent" {
                    name.0.to_string()
                } else {
                    format!("{} + {}", name.0, name.1)
                };
                let points = rows
                    .iter()
                    .filter(|r| (r.estimator.as_str(), r.sampler) == *name)
                    .map(|r| (x_of(r), r.relmse))
                    .collect();
                (label, points)
            })
            .collect(),
        guide_slope: Some(-1.0),
    };
    plot_panels(
        &[
            panel("render seconds", |r| r.seconds),
            panel("samples per pixel", |r| f64::from(r.spp)),
        ],
        path,
    )
}

/// Writes `panels` side by side to `path` as a PNG, each 600×500 pixels.
pub fn plot_panels(panels: &[Panel], path: &Path) -> Result<()> {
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
    let width = PANEL_WIDTH * panels.len().max(1) as u32;
    let mut buffer = vec![0u8; (width * HEIGHT * 3) as usize];
    draw(panels, width, &mut buffer).map_err(|e| anyhow!("cannot draw the plot: {e}"))?;
    write_srgb8_png(path, width, HEIGHT, &buffer)
}

type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

fn draw(panels: &[Panel], width: u32, buffer: &mut [u8]) -> DrawResult {
    let root = BitMapBackend::with_buffer(buffer, (width, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    root.present()?;
    Ok(())
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &Panel,
) -> DrawResult {
    let drawable = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0;
    let points: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|(_, p)| p.iter().copied())
        .filter(drawable)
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
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (i, (label, series)) in panel.series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let series: Vec<(f64, f64)> = series.iter().copied().filter(drawable).collect();
        chart
            .draw_series(LineSeries::new(
                series.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(series.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    if let (Some(slope), Some(&(x0, y0))) = (panel.guide_slope, points.last()) {
        let at = |x: f64| (x, y0 * (x / x0).powf(slope));
        chart
            .draw_series(LineSeries::new(
                [at(xs.start), at(xs.end)],
                BLACK.mix(0.4).stroke_width(1),
            ))?
            .label(format!("slope {slope}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.4)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
