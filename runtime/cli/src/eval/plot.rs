//! Pictures of the navigation evaluation: each test environment's ground-truth top-down
//! (the simulator's rendering of its terrains, rocks and walls) with every method's planned
//! paths drawn in and a legend (`DIR/E1.png` ...), and the 2.5-D map itself (elevation and
//! traversability layers side by side, the planned path on both: `docs/map-*.png`).

use std::path::Path;

use plotters::prelude::*;

use cotrate_core::map::ElevationMap;
use cotrate_sim::{Scenario, SimConfig};

use crate::plot::{plot_err, PALETTE};
use cotrate_runtime::RuntimeError;

/// Pixels per metre of the top-down pictures.
pub const PX_PER_M: f64 = 10.0;

/// One method's paths for the picture.
pub struct MethodPaths<'a> {
    pub name: &'a str,
    /// Each path as points (m, `world`).
    pub paths: Vec<Vec<[f64; 2]>>,
}

/// The ground-truth top-down of `scenario` / `seed` with `methods`' paths, written to `out`.
pub fn env_png(
    out: &Path,
    scenario: Scenario,
    seed: u64,
    methods: &[MethodPaths],
) -> Result<(), RuntimeError> {
    let sim_err = |e: cotrate_sim::SimError| plot_err(out, e);
    cotrate_sim::render_top_down(scenario, seed, PX_PER_M, out).map_err(sim_err)?;
    let img = image::open(out).map_err(|e| plot_err(out, e))?.to_rgb8();
    let (w, h) = img.dimensions();
    let mut buf = img.into_raw();
    let (_, world) = cotrate_sim::record::build_world(&SimConfig {
        scenario,
        seed,
        ..SimConfig::default()
    });
    let top = world.origin[1] + world.ny as f64 * world.res;
    let px = |p: [f64; 2]| {
        (
            ((p[0] - world.origin[0]) * PX_PER_M) as i32,
            ((top - p[1]) * PX_PER_M) as i32,
        )
    };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |e| plot_err(out, e);
        for (k, m) in methods.iter().enumerate() {
            let colour = PALETTE[k % PALETTE.len()];
            for p in &m.paths {
                let pts: Vec<(i32, i32)> = p.iter().map(|&q| px(q)).collect();
                root.draw(&PathElement::new(pts, colour.stroke_width(3)))
                    .map_err(e)?;
            }
            let y = 14 + 26 * k as i32;
            root.draw(&Rectangle::new(
                [(8, y - 10), (200, y + 12)],
                WHITE.filled(),
            ))
            .map_err(e)?;
            root.draw(&PathElement::new(
                vec![(14, y + 1), (44, y + 1)],
                colour.stroke_width(4),
            ))
            .map_err(e)?;
            root.draw(&Text::new(
                m.name.to_string(),
                (52, y - 8),
                ("sans-serif", 18).into_font().color(&BLACK),
            ))
            .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    image::save_buffer(out, &buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| plot_err(out, e))
}

/// A colour of the blue-to-yellow ramp for `v` in [0, 1].
fn ramp(v: f64) -> RGBColor {
    let v = v.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, t: f64| (a + (b - a) * t) as u8;
    if v < 0.5 {
        let t = v * 2.0;
        RGBColor(
            lerp(68.0, 33.0, t),
            lerp(1.0, 145.0, t),
            lerp(84.0, 140.0, t),
        )
    } else {
        let t = (v - 0.5) * 2.0;
        RGBColor(
            lerp(33.0, 253.0, t),
            lerp(145.0, 231.0, t),
            lerp(140.0, 37.0, t),
        )
    }
}

/// A panel: its caption and the cell value in [0, 1] (`None` unknown).
type Layer<'a> = (&'a str, &'a dyn Fn(usize) -> Option<f64>);

/// The 2.5-D map's elevation and traversability layers side by side (unknown cells grey),
/// `paths` (m, `odom`) drawn on both.
pub fn map_png(
    out: &Path,
    title: &str,
    map: &ElevationMap,
    paths: &[Vec<[f64; 2]>],
) -> Result<(), RuntimeError> {
    let e = |e| plot_err(out, e);
    let (n, r) = (map.cells(), map.resolution());
    let [ox, oy] = map.origin_m();
    let extent = n as f64 * r;
    let elev = map.elevation();
    let (lo, hi) = elev
        .iter()
        .filter(|z| z.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &z| {
            (a.min(z), b.max(z))
        });
    let span = f64::from((hi - lo).max(1e-3));
    let root = BitMapBackend::new(out, (1400, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(e)?;
    let panels = root.split_evenly((1, 2));
    let layers: [Layer; 2] = [
        ("elevation (m, blue low - yellow high)", &|i| {
            elev[i].is_finite().then(|| f64::from(elev[i] - lo) / span)
        }),
        ("traversability (blue 0 - yellow 1)", &|i| {
            let t = map.traversability()[i];
            t.is_finite().then_some(f64::from(t))
        }),
    ];
    for (panel, (caption, value)) in panels.iter().zip(layers) {
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(ox..ox + extent, oy..oy + extent)
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m, odom)")
            .y_desc("y (m, odom)")
            .draw()
            .map_err(e)?;
        chart
            .draw_series((0..n * n).map(|i| {
                let (c, row) = ((i % n) as f64, (i / n) as f64);
                let colour = value(i).map_or(RGBColor(200, 200, 200), ramp);
                Rectangle::new(
                    [
                        (ox + c * r, oy + row * r),
                        (ox + (c + 1.0) * r, oy + (row + 1.0) * r),
                    ],
                    colour.filled(),
                )
            }))
            .map_err(e)?;
        for p in paths {
            chart
                .draw_series(LineSeries::new(
                    p.iter().map(|q| (q[0], q[1])),
                    RED.stroke_width(3),
                ))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)
}
