//! PNG pictures of results people look at: score distributions per terrain (score-eval) and
//! score time series (run). Drawn with plotters' bitmap backend.

use std::path::Path;

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

use cotrate_runtime::RuntimeError;

pub(crate) const PALETTE: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
    RGBColor(255, 215, 0),
];

pub(crate) fn plot_err(path: &Path, e: impl std::fmt::Display) -> RuntimeError {
    RuntimeError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// Normalised 50-bin histograms on [0, 1] of each terrain's scores, overlaid, with the
/// terrain mean as a vertical line.
pub fn score_distributions(
    path: &Path,
    title: &str,
    series: &[(String, Vec<f32>)],
) -> Result<(), RuntimeError> {
    const BINS: usize = 50;
    let hists: Vec<Vec<f64>> = series
        .iter()
        .map(|(_, v)| {
            let mut h = vec![0.0; BINS];
            for &x in v {
                let b = ((x.clamp(0.0, 1.0) * BINS as f32) as usize).min(BINS - 1);
                h[b] += 1.0;
            }
            let n = v.len().max(1) as f64;
            h.iter().map(|c| c / n).collect()
        })
        .collect();
    let ymax = hists.iter().flatten().cloned().fold(0.05, f64::max) * 1.1;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0f64..1.0, 0.0..ymax)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("traversability score")
        .y_desc("fraction of windows")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (k, ((name, v), h)) in series.iter().zip(&hists).enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = h
            .iter()
            .enumerate()
            .flat_map(|(b, &y)| {
                let x0 = b as f64 / BINS as f64;
                [(x0, y), (x0 + 1.0 / BINS as f64, y)]
            })
            .collect();
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64;
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(|e| plot_err(path, e))?
            .label(format!("{name} (mean {mean:.2}, n {})", v.len()))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
        chart
            .draw_series(LineSeries::new([(mean, 0.0), (mean, ymax)], color.mix(0.5)))
            .map_err(|e| plot_err(path, e))?;
    }
    legend_and_present(&mut chart, &root, path)
}

/// Score over time of one replay, time axis from the first score.
pub fn score_timeline(path: &Path, title: &str, scores: &[[f64; 2]]) -> Result<(), RuntimeError> {
    let root = BitMapBackend::new(path, (1000, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let (t0, t1) = match (scores.first(), scores.last()) {
        (Some(a), Some(b)) if b[0] > a[0] => (a[0], b[0]),
        (Some(a), _) => (a[0], a[0] + 1.0),
        _ => (0.0, 1.0),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t1 - t0, 0.0f64..1.0)
        .map_err(|e| plot_err(path, e))?;
    let x_desc = format!("seconds after the first score (log time {t0:.2} s)");
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("score")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(LineSeries::new(
            scores.iter().map(|p| (p[0] - t0, p[1])),
            PALETTE[0].stroke_width(2),
        ))
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// The forgetting figure of the vision evaluation. Top row: the 2-D mIoU after every
/// increment, one line per method, with the paper's bands (`miou`) and with the labels'
/// bands (`band`); below, a panel per method (`panels`) with each test terrain's mean
/// prediction after every increment (solid) and the mean label it is trained towards
/// (dashed, same colour; `levels[i]` for panel `i`, by terrain name). `names` label the
/// increments on the x axis.
pub fn forgetting_figure(
    path: &Path,
    title: &str,
    names: &[String],
    curves: [&[(String, Vec<f64>)]; 2],
    panels: &[(String, Series)],
    levels: &[Vec<f64>],
) -> Result<(), RuntimeError> {
    let rows = 1 + panels.len().div_ceil(2);
    let root = BitMapBackend::new(path, (1600, 420 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let (top, rest) = root.split_vertically(420);
    let halves = top.split_evenly((1, 2));
    let titles = [
        format!("{title}: 2-D mIoU (bands of the prediction)"),
        format!("{title}: 2-D mIoU (bands of the labels)"),
    ];
    for ((area, series), t) in halves.iter().zip(curves).zip(&titles) {
        let axes = IncrementAxes {
            title: t,
            names,
            y_desc: "2-D mIoU, all test terrains",
            y: 0.0..1.0,
        };
        axes.draw(area, series, &[], path)?;
    }
    let cells = rest.split_evenly((rows - 1, 2));
    for (i, (area, (method, series))) in cells.iter().zip(panels).enumerate() {
        let t = format!("{method}: prediction (solid) and label (dashed)");
        let axes = IncrementAxes {
            title: &t,
            names,
            y_desc: "traversability",
            y: 0.0..1.0,
        };
        axes.draw(area, series, levels.get(i).map_or(&[], Vec::as_slice), path)?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// Named lines of a chart: each a name and a value per increment.
pub type Series = Vec<(String, Vec<f64>)>;

/// What the head learns, increment by increment: one panel per method (`panels`: name and
/// its series), one line per test terrain (its mean prediction after each increment).
pub fn terrain_ratings(
    path: &Path,
    names: &[String],
    panels: &[(String, Series)],
) -> Result<(), RuntimeError> {
    let rows = panels.len().div_ceil(2).max(1);
    let root = BitMapBackend::new(path, (1600, 420 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let lowest = panels
        .iter()
        .flat_map(|(_, s)| s.iter().flat_map(|(_, ys)| ys.iter().copied()))
        .filter(|v| v.is_finite())
        .fold(1.0f64, f64::min);
    let y = ((lowest - 0.05) * 10.0).floor().clamp(0.0, 9.0) / 10.0..1.0;
    for (area, (method, series)) in root.split_evenly((rows, 2)).iter().zip(panels) {
        let title = format!("{method}: mean prediction per test terrain");
        let axes = IncrementAxes {
            title: &title,
            names,
            y_desc: "traversability",
            y: y.clone(),
        };
        axes.draw(area, series, &[], path)?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// A chart with the increments on the x axis.
struct IncrementAxes<'a> {
    title: &'a str,
    names: &'a [String],
    y_desc: &'a str,
    y: std::ops::Range<f64>,
}

impl IncrementAxes<'_> {
    /// One line per series (name, a value per increment; a shorter series ends at the last
    /// increment), with a key beside the plot; `levels[k]` (when given and finite) is drawn
    /// as a dashed level line in series `k`'s colour.
    fn draw(
        &self,
        area: &DrawingArea<BitMapBackend<'_>, Shift>,
        series: &[(String, Vec<f64>)],
        levels: &[f64],
        path: &Path,
    ) -> Result<(), RuntimeError> {
        // The key goes right of the plot, so that it hides no line.
        let width = area.dim_in_pixel().0 as i32;
        let (plot, key) = area.split_horizontally(width - KEY_WIDTH);
        let names = self.names;
        let n = names.len().max(2);
        let mut chart = ChartBuilder::on(&plot)
            .caption(self.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(120)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..(n - 1) as f64, self.y.clone())
            .map_err(|e| plot_err(path, e))?;
        // The names are drawn below by hand, turned upright: level, eleven terrains would
        // overlap in ~800 px.
        chart
            .configure_mesh()
            .x_labels(n)
            .x_label_formatter(&|_| String::new())
            .x_desc("after training on terrain")
            .y_desc(self.y_desc)
            .draw()
            .map_err(|e| plot_err(path, e))?;
        let base = plot.get_base_pixel();
        let style = ("sans-serif", 13)
            .into_font()
            .transform(FontTransform::Rotate90);
        for (i, name) in names.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(i as f64, self.y.start));
            plot.draw(&Text::new(
                name.clone(),
                (x - base.0 + 7, y - base.1 + 6),
                style.clone(),
            ))
            .map_err(|e| plot_err(path, e))?;
        }
        for (k, (name, ys)) in series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let offset = names.len().saturating_sub(ys.len());
            chart
                .draw_series(LineSeries::new(
                    ys.iter()
                        .enumerate()
                        .map(|(i, &y)| ((i + offset) as f64, y)),
                    color.stroke_width(2),
                ))
                .map_err(|e| plot_err(path, e))?;
            if let Some(&level) = levels.get(k).filter(|l| l.is_finite()) {
                // Dashes a quarter of an increment long.
                let dashes = (0..4 * (n - 1)).step_by(2).map(|d| {
                    let x = d as f64 / 4.0;
                    PathElement::new(vec![(x, level), (x + 0.25, level)], color.stroke_width(1))
                });
                chart.draw_series(dashes).map_err(|e| plot_err(path, e))?;
            }
            let y = 50 + 22 * k as i32;
            key.draw(&PathElement::new(
                vec![(5, y), (30, y)],
                color.stroke_width(3),
            ))
            .map_err(|e| plot_err(path, e))?;
            key.draw(&Text::new(
                name.clone(),
                (36, y - 8),
                ("sans-serif", 15).into_font(),
            ))
            .map_err(|e| plot_err(path, e))?;
        }
        Ok(())
    }
}

/// Pixels right of an [`IncrementAxes`] plot for its key.
const KEY_WIDTH: i32 = 190;

/// Draw the series legend of `chart` and write `root`'s picture to `path`.
fn legend_and_present<'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, CT>,
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    path: &Path,
) -> Result<(), RuntimeError> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))
}
