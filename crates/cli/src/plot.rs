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

/// How a line is drawn: solid, or dashed (so that a curve that coincides with another stays
/// visible under it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// A solid line.
    #[default]
    Solid,
    /// A dashed line.
    Dashed,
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
    /// Solid or dashed.
    pub dash: Dash,
}

impl Series {
    /// A solid line.
    pub fn line(name: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>, color: RGBColor) -> Self {
        Self {
            name: name.into(),
            xs,
            ys,
            color,
            dash: Dash::Solid,
        }
    }

    /// The same line, dashed.
    pub fn dashed(self) -> Self {
        Self {
            dash: Dash::Dashed,
            ..self
        }
    }
}

/// A shaded band between two curves (an envelope of runs).
#[derive(Debug, Clone)]
pub struct Band {
    /// Legend.
    pub name: String,
    /// Abscissae.
    pub xs: Vec<f64>,
    /// Lower curve.
    pub lo: Vec<f64>,
    /// Upper curve.
    pub hi: Vec<f64>,
    /// Colour (drawn translucent).
    pub color: RGBColor,
}

/// A vertical line at an abscissa, with its label (an event: entering a sphere of influence).
#[derive(Debug, Clone)]
pub struct Marker {
    /// Abscissa.
    pub x: f64,
    /// Label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
}

/// One panel of stacked time series.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Y-axis label.
    pub y_label: String,
    /// X-axis label.
    pub x_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Bands, drawn under the lines.
    pub bands: Vec<Band>,
    /// Vertical event lines.
    pub markers: Vec<Marker>,
}

impl Panel {
    /// A panel of lines.
    pub fn new(
        y_label: impl Into<String>,
        x_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            y_label: y_label.into(),
            x_label: x_label.into(),
            series,
            ..Self::default()
        }
    }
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

/// The legend box every figure uses, in the corner `at`.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    at: SeriesLabelPosition,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)
}

/// The corner of the plot `(x0..x1, y0..y1)` with the fewest of `points` (a third of the
/// width and height from it): where the legend covers the least data.
fn emptiest_corner(
    points: impl Iterator<Item = (f64, f64)>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (wx, wy) = ((x1 - x0) / 3.0, (y1 - y0) / 3.0);
    let mut count = [0usize; 4];
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        let left = x < x0 + wx;
        let right = x > x1 - wx;
        let bottom = y < y0 + wy;
        let top = y > y1 - wy;
        for (k, hit) in [top && right, top && left, bottom && right, bottom && left]
            .into_iter()
            .enumerate()
        {
            if let (true, Some(c)) = (hit, count.get_mut(k)) {
                *c += 1;
            }
        }
    }
    let corners = [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ];
    let best = (0..4).min_by_key(|k| count.get(*k).copied().unwrap_or(usize::MAX));
    best.and_then(|k| corners.get(k).cloned())
        .unwrap_or(SeriesLabelPosition::UpperRight)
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
        draw_panel(area, panel)?;
    }
    root.present().map_err(e)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> DrawResult {
    let xs = panel
        .series
        .iter()
        .flat_map(|s| s.xs.iter().copied())
        .chain(panel.bands.iter().flat_map(|b| b.xs.iter().copied()));
    let ys = panel
        .series
        .iter()
        .flat_map(|s| s.ys.iter().copied())
        .chain(
            panel
                .bands
                .iter()
                .flat_map(|b| b.lo.iter().chain(&b.hi).copied()),
        );
    let (x0, x1) = bounds(xs);
    let (y0, y1) = bounds(ys);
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
    for b in &panel.bands {
        let color = b.color;
        let upper = b.xs.iter().zip(&b.hi).map(|(x, y)| (*x, *y));
        let lower = b.xs.iter().zip(&b.lo).rev().map(|(x, y)| (*x, *y));
        let outline: Vec<(f64, f64)> = upper
            .chain(lower)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline,
                color.mix(0.25).filled(),
            )))
            .map_err(e)?
            .label(b.name.as_str())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.mix(0.25).filled())
            });
    }
    for m in &panel.markers {
        let color = m.color;
        chart
            .draw_series(DashedLineSeries::new(
                [(m.x, y0), (m.x, y1)],
                4,
                4,
                color.stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                m.label.clone(),
                (m.x, y1 - (y1 - y0) * 0.02),
                ("sans-serif", 12).into_font().color(&color),
            )))
            .map_err(e)?;
    }
    for s in &panel.series {
        draw_series(&mut chart, s)?;
    }
    let points = panel
        .series
        .iter()
        .flat_map(|s| s.xs.iter().copied().zip(s.ys.iter().copied()));
    legend(&mut chart, emptiest_corner(points, (x0, x1), (y0, y1)))
}

fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    s: &Series,
) -> DrawResult {
    let color = s.color;
    let pts =
        s.xs.iter()
            .zip(&s.ys)
            .filter(|(_, y)| y.is_finite())
            .map(|(x, y)| (*x, *y));
    let anno = match s.dash {
        Dash::Solid => chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(e)?,
        Dash::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(2)))
            .map_err(e)?,
    };
    let dash = s.dash;
    anno.label(s.name.as_str())
        .legend(move |(x, y)| match dash {
            Dash::Solid => PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)),
            Dash::Dashed => PathElement::new(vec![(x, y), (x + 7, y)], color.stroke_width(2)),
        });
    Ok(())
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

/// A path in a 3-D figure (NED, m).
#[derive(Debug, Clone)]
pub struct Path3d {
    /// Legend.
    pub name: String,
    /// Points, NED, m.
    pub points: Vec<[f64; 3]>,
    /// Colour.
    pub color: RGBColor,
    /// Solid or dashed.
    pub dash: Dash,
}

/// A named sphere in a 3-D figure (drawn as three great circles).
#[derive(Debug, Clone)]
pub struct Sphere3d {
    /// Its name, written beside it.
    pub name: String,
    /// Centre, NED, m.
    pub centre: [f64; 3],
    /// Radius, m.
    pub radius: f64,
    /// Colour.
    pub color: RGBColor,
}

/// What a 3-D figure shows: paths, spheres, the start and the target.
#[derive(Debug, Clone)]
pub struct Scene3d {
    /// The paths.
    pub paths: Vec<Path3d>,
    /// The spheres.
    pub spheres: Vec<Sphere3d>,
    /// The start, NED, m.
    pub start: [f64; 3],
    /// The target, NED, m.
    pub target: [f64; 3],
}

/// The 3-D trajectory with its spheres, start and target, axes named (north, altitude, east);
/// `zoom` (a centre and a half side, m) frames a cube around it.
pub fn trajectory_3d(
    stem: &Path,
    title: &str,
    scene: &Scene3d,
    zoom: Option<([f64; 3], f64)>,
) -> Result<(), PlotError> {
    both(
        stem,
        (900, 800),
        |r| draw_3d(r, title, scene, zoom),
        |r| draw_3d(r, title, scene, zoom),
    )
    .map_err(PlotError)
}

/// NED to the figure's (north, altitude, east).
fn up(p: &[f64; 3]) -> (f64, f64, f64) {
    (p[0], -p[2], p[1])
}

type Ranges = ((f64, f64), (f64, f64), (f64, f64));

fn ranges_3d(scene: &Scene3d, zoom: Option<([f64; 3], f64)>) -> Ranges {
    if let Some((c, half)) = zoom {
        let (x, y, z) = up(&c);
        return (
            (x - half, x + half),
            (y - half, y + half),
            (z - half, z + half),
        );
    }
    let pts: Vec<(f64, f64, f64)> = scene
        .paths
        .iter()
        .flat_map(|p| p.points.iter().map(up))
        .chain([up(&scene.start), up(&scene.target)])
        .collect();
    (
        bounds(pts.iter().map(|p| p.0)),
        bounds(pts.iter().map(|p| p.1)),
        bounds(pts.iter().map(|p| p.2)),
    )
}

fn draw_3d<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    scene: &Scene3d,
    zoom: Option<([f64; 3], f64)>,
) -> DrawResult {
    root.fill(&WHITE).map_err(e)?;
    let (rx, ry, rz) = ranges_3d(scene, zoom);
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
    let font = ("sans-serif", 15).into_font();
    for (label, at) in [
        ("north x (m)", (rx.1, ry.0, rz.0)),
        ("altitude -z (m)", (rx.0, ry.1, rz.0)),
        ("east y (m)", (rx.0, ry.0, rz.1)),
    ] {
        chart
            .draw_series(std::iter::once(Text::new(label, at, font.clone())))
            .map_err(e)?;
    }
    let inside = move |p: &(f64, f64, f64)| {
        p.0 >= rx.0 && p.0 <= rx.1 && p.1 >= ry.0 && p.1 <= ry.1 && p.2 >= rz.0 && p.2 <= rz.1
    };
    for path in &scene.paths {
        let color = path.color;
        let pts: Vec<(f64, f64, f64)> = path.points.iter().map(up).filter(inside).collect();
        let anno = match path.dash {
            Dash::Solid => chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?,
            Dash::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(2)))
                .map_err(e)?,
        };
        anno.label(path.name.as_str()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
        });
    }
    for sph in &scene.spheres {
        draw_sphere(&mut chart, sph)?;
    }
    for (label, p, color) in [
        ("start", scene.start, GREY),
        ("target", scene.target, BLACK),
    ] {
        let at = up(&p);
        if inside(&at) {
            chart
                .draw_series([EmptyElement::at(at)
                    + Circle::new((0, 0), 5, color.filled())
                    + Text::new(label, (8, -8), font.clone())])
                .map_err(e)?;
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(e)
}

fn draw_sphere<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        plotters::coord::cartesian::Cartesian3d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    sph: &Sphere3d,
) -> DrawResult {
    let (c, r) = (sph.centre, sph.radius);
    for plane in 0..3 {
        let circle: Vec<(f64, f64, f64)> = (0..=72)
            .map(|k| {
                let a = f64::from(k) / 72.0 * std::f64::consts::TAU;
                let (s, co) = (a.sin() * r, a.cos() * r);
                let d = match plane {
                    0 => [co, s, 0.0],
                    1 => [co, 0.0, s],
                    _ => [0.0, co, s],
                };
                up(&[c[0] + d[0], c[1] + d[1], c[2] + d[2]])
            })
            .collect();
        chart
            .draw_series(LineSeries::new(circle, sph.color.stroke_width(1)))
            .map_err(e)?;
    }
    let top = up(&[c[0], c[1], c[2] - r]);
    chart
        .draw_series(std::iter::once(Text::new(
            sph.name.clone(),
            top,
            ("sans-serif", 13).into_font().color(&sph.color),
        )))
        .map_err(e)?;
    Ok(())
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
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(e)
}
