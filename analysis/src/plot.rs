//! PNG figures with plotters: line charts with bands, heatmaps, landmark maps over walls.
//!
//! Text needs a TrueType font: there is no fontconfig on a fresh machine, so [`register_font`]
//! loads DejaVuSans from matplotlib's copy in the workspace's `.venv` (installed by
//! `make setup`) and registers it with plotters' `ab_glyph` backend as "sans-serif".
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::summary::{Band, Grid};
use crate::{Error, Result};

/// Font family name every figure uses.
const FONT: &str = "sans-serif";
static FONT_PATH: OnceLock<PathBuf> = OnceLock::new();

/// The bundled matplotlib DejaVuSans under `root/.venv/lib/python3*/...`, if present.
pub fn find_font(root: &Path) -> Option<PathBuf> {
    let lib = root.join(".venv").join("lib");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&lib)
        .ok()?
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("python3"))
        .map(|e| e.path())
        .collect();
    dirs.sort();
    dirs.into_iter()
        .map(|d| d.join("site-packages/matplotlib/mpl-data/fonts/ttf/DejaVuSans.ttf"))
        .find(|p| p.is_file())
}

/// The workspace root this crate was built in (the folder above `analysis/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

/// Register the figure font once per process. Looks in `LANDMARK_FONT` (a TTF file), then the
/// `.venv` of the current folder or the nearest folder above it that has one (tests run in a
/// member crate's folder), then the `.venv` of the workspace this crate was built in (which is
/// another checkout where two share one build folder).
pub fn register_font() -> Result<()> {
    if FONT_PATH.get().is_some() {
        return Ok(());
    }
    let candidates = [
        std::env::var_os("LANDMARK_FONT").map(PathBuf::from).filter(|p| p.is_file()),
        std::env::current_dir().ok().and_then(|d| d.ancestors().find_map(find_font)),
        find_font(&workspace_root()),
    ];
    let path = candidates.into_iter().flatten().next().ok_or_else(|| {
        Error::runtime(format!(
            "no font for the figures: expected matplotlib's DejaVuSans.ttf under {}/.venv/lib/python3*/site-packages/matplotlib/mpl-data/fonts/ttf/ (run `make setup`), or a TTF in LANDMARK_FONT",
            workspace_root().display()
        ))
    })?;
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font(FONT, FontStyle::Normal, bytes)
        .map_err(|_| Error::runtime(format!("{}: not a usable TrueType font", path.display())))?;
    let _ = FONT_PATH.set(path);
    Ok(())
}

fn draw_error(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::runtime(format!("{}: drawing failed: {e}", path.display()))
}

/// Colours for successive series.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// One labelled curve of a line chart.
#[derive(Clone, Debug)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// The curve and its band (drawn where two or more seeds reached a point). Where fewer than
    /// all seeds reached a point, the curve is drawn thin and pale.
    pub band: Band,
}

/// Axis titles and ranges of a chart.
#[derive(Clone, Debug)]
pub struct Axes {
    /// Chart title.
    pub title: String,
    /// x-axis title.
    pub x: String,
    /// y-axis title.
    pub y: String,
    /// Fixed y range (e.g. `0..1` for success rates); `None` fits the data.
    pub y_range: Option<(f64, f64)>,
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Draw `lines` (mean curves with their bootstrap bands) to a PNG at `path`.
pub fn line_chart(path: &Path, axes: &Axes, lines: &[Line]) -> Result<()> {
    register_font()?;
    let e = draw_error(path);
    let points = || lines.iter().flat_map(|l| l.band.x.iter().copied());
    let (x0, x1) = padded(points().fold(f64::INFINITY, f64::min), points().fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) = axes.y_range.unwrap_or_else(|| {
        let ys = || {
            lines.iter().flat_map(|l| l.band.lo.iter().chain(&l.band.hi).copied()).filter(|v| v.is_finite())
        };
        padded(ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max))
    });
    let root = BitMapBackend::new(path, (900, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&axes.title, (FONT, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(axes.x.as_str())
        .y_desc(axes.y.as_str())
        .label_style((FONT, 14))
        .x_label_formatter(&|v| crate::text::steps(*v))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (i, line) in lines.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let b = &line.band;
        // The band needs two seeds at a point; `n` only falls along the curve.
        let banded = b.n.iter().take_while(|&&k| k > 1).count();
        if banded > 0 {
            let mut poly: Vec<(f64, f64)> =
                b.x.iter().copied().zip(b.hi.iter().copied()).take(banded).collect();
            poly.extend(b.x.iter().copied().zip(b.lo.iter().copied()).take(banded).rev());
            chart
                .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
                .map_err(|x| e(x.to_string()))?;
        }
        let pts: Vec<(f64, f64)> = b.x.iter().copied().zip(b.mean.iter().copied()).collect();
        let full = b.full_len();
        // Past the shortest seed: a thin, pale line over the seeds still there.
        if full < pts.len() {
            let faint = color.mix(0.45);
            chart
                .draw_series(LineSeries::new(pts[full.saturating_sub(1)..].to_vec(), faint.stroke_width(1)))
                .map_err(|x| e(x.to_string()))?;
            chart
                .draw_series(pts[full..].iter().map(|&p| Circle::new(p, 1, faint.filled())))
                .map_err(|x| e(x.to_string()))?;
        }
        chart
            .draw_series(LineSeries::new(pts[..full].to_vec(), color.stroke_width(2)))
            .map_err(|x| e(x.to_string()))?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart
            .draw_series(pts[..full].iter().map(|&p| Circle::new(p, 2, color.filled())))
            .map_err(|x| e(x.to_string()))?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// Blue (0) → yellow (1) colour scale.
fn heat(v: f64) -> RGBColor {
    let t = v.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(38.0, 253.0), lerp(70.0, 231.0), lerp(140.0, 37.0))
}

/// Draw a τ × landmarks grid of success rates as a heatmap PNG (value printed in each cell).
pub fn heatmap(path: &Path, title: &str, grid: &Grid) -> Result<()> {
    use plotters::coord::ranged1d::SegmentValue;
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    register_font()?;
    let e = draw_error(path);
    let (rows, cols) = (grid.taus.len().max(1), grid.landmarks.len().max(1));
    let root = BitMapBackend::new(path, (160 + 90 * cols as u32, 140 + 60 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        // A segmented `0..n` has n + 1 segments.
        .build_cartesian_2d((0..cols as i32 - 1).into_segmented(), (0..rows as i32 - 1).into_segmented())
        .map_err(|x| e(x.to_string()))?;
    let key = |v: &SegmentValue<i32>, labels: &[String]| match v {
        SegmentValue::CenterOf(i) => labels.get(*i as usize).cloned().unwrap_or_default(),
        _ => String::new(),
    };
    let landmarks: Vec<String> = grid.landmarks.iter().map(|n| n.to_string()).collect();
    let taus: Vec<String> = grid.taus.iter().map(|t| format!("{t}")).collect();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("landmarks")
        .y_desc("τ")
        .label_style((FONT, 14))
        .x_labels(cols + 1)
        .y_labels(rows + 1)
        .x_label_formatter(&|v| key(v, &landmarks))
        .y_label_formatter(&|v| key(v, &taus))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (r, row) in grid.cells.iter().enumerate() {
        for (c, cell) in row.iter().enumerate() {
            let (x, y) = (c as i32, r as i32);
            let fill = cell.map_or(RGBColor(220, 220, 220), heat);
            let corners = [
                (SegmentValue::Exact(x), SegmentValue::Exact(y)),
                (SegmentValue::Exact(x + 1), SegmentValue::Exact(y + 1)),
            ];
            chart
                .draw_series(std::iter::once(Rectangle::new(corners, fill.filled())))
                .map_err(|x| e(x.to_string()))?;
            let ink = if cell.is_some_and(|v| v > 0.6) { BLACK } else { WHITE };
            let style = (FONT, 15).into_font().color(&ink).pos(Pos::new(HPos::Center, VPos::Center));
            let text = Text::new(
                crate::text::num(*cell, 2),
                (SegmentValue::CenterOf(x), SegmentValue::CenterOf(y)),
                style,
            );
            chart.draw_series(std::iter::once(text)).map_err(|x| e(x.to_string()))?;
        }
    }
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// An axis-aligned rectangle `[x0, x1] × [y0, y1]` in goal space.
pub type Rect = [[f64; 2]; 2];

/// What a landmark map figure shows.
#[derive(Clone, Debug, Default)]
pub struct MapFigure {
    /// Title.
    pub title: String,
    /// The env's bounding box.
    pub bounds: Rect,
    /// Wall or obstacle rectangles.
    pub walls: Vec<Rect>,
    /// Landmark positions (goal-space xy).
    pub landmarks: Vec<[f64; 2]>,
    /// Kept edges as landmark index pairs.
    pub edges: Vec<(usize, usize)>,
}

/// Draw landmarks (points) and kept edges (lines) over the walls to a PNG at `path`.
pub fn landmark_map(path: &Path, fig: &MapFigure) -> Result<()> {
    register_font()?;
    let e = draw_error(path);
    let [[x0, y0], [x1, y1]] = fig.bounds;
    let (w, h) = ((x1 - x0).max(1e-6), (y1 - y0).max(1e-6));
    let side = 640.0;
    let (pw, ph) = if w >= h { (side, side * h / w) } else { (side * w / h, side) };
    let root = BitMapBackend::new(path, (pw as u32 + 90, ph as u32 + 90)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&fig.title, (FONT, 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart.configure_mesh().disable_mesh().label_style((FONT, 12)).draw().map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(
            fig.walls.iter().map(|r| {
                Rectangle::new([(r[0][0], r[0][1]), (r[1][0], r[1][1])], RGBColor(90, 90, 90).filled())
            }),
        )
        .map_err(|x| e(x.to_string()))?;
    let edge_color = RGBColor(31, 119, 180).mix(0.35);
    chart
        .draw_series(fig.edges.iter().filter_map(|&(a, b)| {
            let (p, q) = (fig.landmarks.get(a)?, fig.landmarks.get(b)?);
            Some(PathElement::new(vec![(p[0], p[1]), (q[0], q[1])], edge_color.stroke_width(1)))
        }))
        .map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(
            fig.landmarks.iter().map(|p| Circle::new((p[0], p[1]), 3, RGBColor(214, 39, 40).filled())),
        )
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

/// Goal-space bounds and walls of the envs whose goal is a plane position, by registry name:
/// the plane envs (`reach2d`, `push2d`, `plane-open`) and the mazes (`pointmaze`, `antmaze*`),
/// a maze with the layout and scale its run's `[env_config]` gives (`env_config`, the run's
/// config table of that name, if any). `Ok(None)` for envs whose goal space is not the plane
/// (fourroom, acrobot, fetch-*); an error for a layout the config holds that does not parse.
pub fn env_walls(env: &str, env_config: Option<&toml::Value>) -> Result<Option<(Rect, Vec<Rect>)>> {
    use landmark_core::geometry::{Arena, Rect as R};
    use landmark_core::maze::Maze;
    use landmark_core::tasks::{LayoutSpec, MazeOptions, MazeTask, plane};
    let rect = |r: &R| [[r.min[0] as f64, r.min[1] as f64], [r.max[0] as f64, r.max[1] as f64]];
    let arena = |a: &Arena| Some((rect(a.bounds()), a.obstacles().iter().map(rect).collect()));
    let maze = |m: &Maze| {
        Some((rect(&m.bounds()), m.layout().wall_cells().map(|c| rect(&m.cell_rect(c))).collect()))
    };
    Ok(match env {
        "reach2d" | "push2d" => arena(&plane::u_arena()),
        "plane-open" => arena(&plane::open_arena()),
        name => match MazeTask::by_name(name) {
            None => None,
            Some(task) => {
                let get = |k: &str| env_config.and_then(|t| t.get(k));
                let layout: Option<LayoutSpec> = get("layout")
                    .map(|v| v.clone().try_into())
                    .transpose()
                    .map_err(|e| Error::input(format!("`env_config.layout` of a `{name}` run: {e}")))?;
                let options = MazeOptions {
                    preset: get("preset").and_then(|v| v.as_str()),
                    layout: layout.as_ref(),
                    scale: get("scale")
                        .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                        .map(|s| s as f32),
                    ..MazeOptions::default()
                };
                // The walls do not depend on the agent's clearance: none is assumed.
                maze(&task.with_options(&options, 0.0)?.maze)
            }
        },
    })
}

#[cfg(test)]
mod wall_tests {
    use super::*;

    #[test]
    fn maze_walls_follow_the_runs_layout_and_scale() {
        let u = env_walls("pointmaze", None).unwrap().unwrap();
        assert_eq!((u.0, u.1.len()), ([[-6.0, -6.0], [14.0, 14.0]], 18), "the U-maze at scale 4");
        let config: toml::Value = toml::from_str(
            "layout = [\"1111111\", \"1r00001\", \"1011101\", \"1000g01\", \"1111111\"]\nscale = 2.0",
        )
        .unwrap();
        let (bounds, walls) = env_walls("antmaze", Some(&config)).unwrap().unwrap();
        assert_eq!(walls.len(), 35 - 12, "the layout's wall cells (12 free)");
        assert_eq!(bounds, [[-3.0, -3.0], [11.0, 7.0]], "7 × 5 cells of side 2, the start at the origin");
        let bad: toml::Value = toml::from_str("layout = [\"111\", \"101\", \"111\"]").unwrap();
        assert!(env_walls("pointmaze", Some(&bad)).unwrap_err().to_string().contains("exactly one start"));
        assert_eq!(env_walls("fourroom", Some(&config)).unwrap(), None);
    }
}
