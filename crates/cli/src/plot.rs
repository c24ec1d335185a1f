//! Figures with plotters, as PNG and SVG: time series in stacked panels (the paper's Fig. 4, 5,
//! 7, 11, 12), the 3-D trajectory with the influence sphere (Fig. 6), and the field-of-view
//! domain (Fig. 8).
//!
//! Text is drawn with DejaVu Sans (Debian's `fonts-dejavu-core`, which `cargo xtask setup`
//! installs); `OFSIM_FONT` names another TrueType file.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Register the font once; a clear error when none is found.
pub fn init_fonts() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let candidates: Vec<PathBuf> = std::env::var_os("OFSIM_FONT")
            .map(PathBuf::from)
            .into_iter()
            .chain(FONT_PATHS.iter().map(PathBuf::from))
            .collect();
        let path = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
            "no font for the figures: install fonts-dejavu-core (cargo xtask setup) or set OFSIM_FONT".to_owned()
        })?;
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{}: not a usable TrueType font", path.display()))
    })
    .clone()
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend.
    pub name: String,
    /// Abscissae.
    pub xs: Vec<f64>,
    /// Ordinates.
    pub ys: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
}

/// One panel of stacked time series.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Y-axis label.
    pub y_label: String,
    /// X-axis label.
    pub x_label: String,
    /// Lines.
    pub series: Vec<Series>,
}

/// Colours for x, y, z.
pub const XYZ: [RGBColor; 3] = [
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x1f, 0x77, 0xb4),
];
/// A grey for references.
pub const GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);

fn bounds(it: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in it.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad, hi + pad)
}

type DrawResult = Result<(), String>;

/// A figure that could not be drawn or written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotError(pub String);

impl std::fmt::Display for PlotError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "figure: {}", self.0)
    }
}

impl std::error::Error for PlotError {}

impl From<PlotError> for crate::exit::CliError {
    fn from(e: PlotError) -> Self {
        Self::output(e)
    }
}

/// The legend box every figure uses.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> DrawResult {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)
}

fn e<T: std::fmt::Debug>(x: T) -> String {
    format!("{x:?}")
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (x0, x1) = bounds(panel.series.iter().flat_map(|s| s.xs.iter().copied()));
        let (y0, y1) = bounds(panel.series.iter().flat_map(|s| s.ys.iter().copied()));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for s in &panel.series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(
                    s.xs.iter()
                        .zip(&s.ys)
                        .filter(|(_, y)| y.is_finite())
                        .map(|(x, y)| (*x, *y)),
                    color.stroke_width(2),
                ))
                .map_err(e)?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        legend(&mut chart)?;
    }
    root.present().map_err(e)
}

/// Write `stem.png` and `stem.svg` by drawing with `f` on both backends.
fn both(
    stem: &Path,
    size: (u32, u32),
    f: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> DrawResult,
    g: impl Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult,
) -> DrawResult {
    init_fonts()?;
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|x| format!("{}: {x}", dir.display()))?;
    }
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    // Draw to temporary names and rename, so that an interrupted run leaves no broken figure.
    let tmp_png = stem.with_extension("partial.png");
    let tmp_svg = stem.with_extension("partial.svg");
    {
        let root = BitMapBackend::new(&tmp_png, size).into_drawing_area();
        f(&root).map_err(|x| format!("{}: {x}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&tmp_svg, size).into_drawing_area();
        g(&root).map_err(|x| format!("{}: {x}", svg.display()))?;
    }
    std::fs::rename(&tmp_png, &png).map_err(|x| format!("{}: {x}", png.display()))?;
    std::fs::rename(&tmp_svg, &svg).map_err(|x| format!("{}: {x}", svg.display()))
}

/// Stacked time-series panels.
pub fn panels(stem: &Path, title: &str, panels: &[Panel]) -> Result<(), PlotError> {
    let h = 300 * panels.len().max(1) as u32 + 40;
    both(
        stem,
        (1000, h),
        |r| draw_panels(r, title, panels),
        |r| draw_panels(r, title, panels),
    )
    .map_err(PlotError)
}

/// The 3-D trajectory with influence spheres (centre, radius) drawn as three great circles.
pub fn trajectory_3d(
    stem: &Path,
    title: &str,
    path_ned: &[[f64; 3]],
    spheres: &[([f64; 3], f64)],
    zoom: Option<f64>,
) -> Result<(), PlotError> {
    both(
        stem,
        (900, 800),
        |r| draw_3d(r, title, path_ned, spheres, zoom),
        |r| draw_3d(r, title, path_ned, spheres, zoom),
    )
    .map_err(PlotError)
}

fn draw_3d<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    path_ned: &[[f64; 3]],
    spheres: &[([f64; 3], f64)],
    zoom: Option<f64>,
) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    // Axes: north, east, altitude (up).
    let pts: Vec<(f64, f64, f64)> = path_ned.iter().map(|p| (p[0], -p[2], p[1])).collect();
    let (mut rx, mut ry, mut rz) = (
        bounds(pts.iter().map(|p| p.0)),
        bounds(pts.iter().map(|p| p.1)),
        bounds(pts.iter().map(|p| p.2)),
    );
    if let (Some(half), Some((c, _))) = (zoom, spheres.first()) {
        rx = (c[0] - half, c[0] + half);
        ry = (-c[2] - half, -c[2] + half);
        rz = (c[1] - half, c[1] + half);
    }
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(20)
        .build_cartesian_3d(rx.0..rx.1, ry.0..ry.1, rz.0..rz.1)
        .map_err(e)?;
    chart.with_projection(|mut p| {
        p.yaw = 0.6;
        p.pitch = 0.35;
        p.scale = 0.9;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let inside = |p: &(f64, f64, f64)| {
        p.0 >= rx.0 && p.0 <= rx.1 && p.1 >= ry.0 && p.1 <= ry.1 && p.2 >= rz.0 && p.2 <= rz.1
    };
    chart
        .draw_series(LineSeries::new(
            pts.iter().copied().filter(inside),
            XYZ[2].stroke_width(2),
        ))
        .map_err(e)?
        .label("trajectory (north, altitude, east)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], XYZ[2].stroke_width(2)));
    for (c, r) in spheres {
        for plane in 0..3 {
            let circle: Vec<(f64, f64, f64)> = (0..=72)
                .map(|k| {
                    let a = k as f64 / 72.0 * std::f64::consts::TAU;
                    let (s, co) = (a.sin() * r, a.cos() * r);
                    let d = match plane {
                        0 => [co, s, 0.0],
                        1 => [co, 0.0, s],
                        _ => [0.0, co, s],
                    };
                    (c[0] + d[0], -(c[2] + d[2]), c[1] + d[1])
                })
                .collect();
            chart
                .draw_series(LineSeries::new(circle, XYZ[0].stroke_width(1)))
                .map_err(e)?;
        }
    }
    legend(&mut chart)?;
    root.present().map_err(e)
}

/// The field-of-view domain: starts that kept the target in view (green) or lost it (red).
pub fn fov_domain(stem: &Path, title: &str, starts: &[(f64, f64, bool)]) -> Result<(), PlotError> {
    both(
        stem,
        (800, 800),
        |r| draw_domain(r, title, starts),
        |r| draw_domain(r, title, starts),
    )
    .map_err(PlotError)
}

fn draw_domain<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    starts: &[(f64, f64, bool)],
) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    let (x0, x1) = bounds(starts.iter().map(|s| s.0));
    let (y0, y1) = bounds(starts.iter().map(|s| s.1));
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(y0..y1, x0..x1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("start east y (m)")
        .y_desc("start north x (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    let green = RGBColor(0x2c, 0xa0, 0x2c);
    chart
        .draw_series(
            starts
                .iter()
                .filter(|s| s.2)
                .map(|s| Circle::new((s.1, s.0), 4, green.filled())),
        )
        .map_err(e)?
        .label("target kept in view, landed")
        .legend(move |(x, y)| Circle::new((x + 8, y), 4, green.filled()));
    chart
        .draw_series(
            starts
                .iter()
                .filter(|s| !s.2)
                .map(|s| Circle::new((s.1, s.0), 3, XYZ[0].mix(0.6).filled())),
        )
        .map_err(e)?
        .label("target lost or not landed")
        .legend(|(x, y)| Circle::new((x + 8, y), 3, XYZ[0].filled()));
    legend(&mut chart)?;
    root.present().map_err(e)
}
