//! Figures with plotters, as PNG and SVG: time series in stacked panels (the paper's Fig. 4, 5,
//! 7, 11, 12), the 3-D trajectory with the influence sphere (Fig. 6), and the field-of-view
//! domain (Fig. 8).
//!
//! Text is drawn with DejaVu Sans (Debian's `fonts-dejavu-core`, which `cargo xtask setup`
//! installs); `OFSIM_FONT` names another TrueType file.

use crate::layout;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
/// visible under it), or dotted and thin (a reference level).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// A solid line.
    #[default]
    Solid,
    /// A dashed line.
    Dashed,
    /// A thin dotted line.
    Dotted,
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend (none when empty: a line the figure's title explains).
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

    /// The same line, thin and dotted.
    pub fn dotted(self) -> Self {
        Self {
            dash: Dash::Dotted,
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

/// A 2-D chart of the time-series panels.
type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The 3-D chart of Fig. 6.
type Chart3d<'a, DB> = ChartContext<
    'a,
    DB,
    plotters::coord::cartesian::Cartesian3d<RangedCoordf64, RangedCoordf64, RangedCoordf64>,
>;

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

/// Pixels of the chart's margin, label areas and fonts (`draw_panel`), and of the legend's
/// rows and its labels' characters (DejaVu Sans at 14 px; generous, so that a legend fits the
/// box it is given).
const MARGIN_PX: f64 = 8.0;
const Y_LABEL_AREA_PX: f64 = 64.0;
const X_LABEL_AREA_PX: f64 = 36.0;
const LEGEND_ROW_PX: f64 = 19.0;
const LEGEND_CHAR_PX: f64 = 7.3;
const LEGEND_PAD_PX: f64 = 40.0;
const LEGEND_MARGIN_PX: f64 = 12.0;
const MARKER_CHAR_PX: f64 = 6.6;
const MARKER_ROW_PX: f64 = 15.0;

/// How a panel is laid out: where its legend goes, and where each marker's label sits (data
/// coordinates).
struct Layout {
    /// The legend's corner inside the plot, or none: beside it, in a column this wide (px).
    corner: Result<layout::Corner, u32>,
    label_at: Vec<(f64, f64)>,
}

/// The layout of `panel` over `x` and `y` (the data's ranges) in an area of `area_px`: the
/// markers' labels in rows under the top where they would overlap; the legend in the first
/// corner where it covers no line, band edge, marker or label, else (or when `beside` says
/// so) in a column beside the plot (which narrows it), at least `beside` px wide.
fn layout_of(
    panel: &Panel,
    x: (f64, f64),
    y: (f64, f64),
    area_px: (u32, u32),
    beside: Option<u32>,
) -> Layout {
    let (size_px, entries) = legend_size_px(panel);
    let plot_px = |legend_w: f64| {
        (
            (f64::from(area_px.0) - 2.0 * MARGIN_PX - Y_LABEL_AREA_PX - legend_w).max(1.0),
            (f64::from(area_px.1) - 2.0 * MARGIN_PX - X_LABEL_AREA_PX).max(1.0),
        )
    };
    let inside = plot_px(0.0);
    let per_px = ((x.1 - x.0) / inside.0, (y.1 - y.0) / inside.1);
    let (label_at, mut lines) = markers_placed(panel, y, per_px);
    for s in &panel.series {
        lines.push(s.xs.iter().copied().zip(s.ys.iter().copied()).collect());
    }
    for b in &panel.bands {
        for edge in [&b.lo, &b.hi] {
            lines.push(b.xs.iter().copied().zip(edge.iter().copied()).collect());
        }
    }
    let plot = layout::Rect {
        x0: x.0,
        x1: x.1,
        y0: y.0,
        y1: y.1,
    };
    let size = (size_px.0 * per_px.0, size_px.1 * per_px.1);
    let margin = (LEGEND_MARGIN_PX * per_px.0, LEGEND_MARGIN_PX * per_px.1);
    let corner = match beside {
        Some(_) => None,
        None => layout::free_corner(&lines, &plot, size, margin),
    };
    match corner {
        Some(c) => Layout {
            corner: Ok(c),
            label_at,
        },
        None if entries == 0 && beside.is_none() => Layout {
            corner: Ok(layout::Corner::UpperRight),
            label_at,
        },
        None => {
            let beside = (size_px.0 + LEGEND_MARGIN_PX).max(f64::from(beside.unwrap_or(0)));
            let narrower = plot_px(beside);
            let per_px = ((x.1 - x.0) / narrower.0, per_px.1);
            Layout {
                corner: Err(beside as u32),
                label_at: markers_placed(panel, y, per_px).0,
            }
        }
    }
}

/// The legend's size (px) and its entries.
fn legend_size_px(panel: &Panel) -> ((f64, f64), usize) {
    let named = panel.series.iter().filter(|s| !s.name.is_empty());
    let entries = named.clone().count() + panel.bands.len();
    let chars = named
        .map(|s| s.name.chars().count())
        .chain(panel.bands.iter().map(|b| b.name.chars().count()))
        .max()
        .unwrap_or(0);
    let size = (
        LEGEND_PAD_PX + chars as f64 * LEGEND_CHAR_PX,
        10.0 + entries as f64 * LEGEND_ROW_PX,
    );
    (size, entries)
}

/// Each marker's label's place (in rows under the top where labels would overlap), and the
/// lines a legend must not cover: the markers and their labels' boxes.
fn markers_placed(
    panel: &Panel,
    y: (f64, f64),
    per_px: (f64, f64),
) -> (Vec<(f64, f64)>, Vec<Vec<layout::Point>>) {
    let widths: Vec<(f64, f64)> = panel
        .markers
        .iter()
        .map(|m| {
            (
                m.x,
                (m.label.chars().count() as f64 * MARKER_CHAR_PX + 4.0) * per_px.0,
            )
        })
        .collect();
    let rows = layout::label_rows(&widths);
    let top = y.1 - (y.1 - y.0) * 0.02;
    let at: Vec<(f64, f64)> = widths
        .iter()
        .zip(&rows)
        .map(|((mx, _), r)| (*mx, top - *r as f64 * MARKER_ROW_PX * per_px.1))
        .collect();
    let mut lines = Vec::new();
    for ((lx, ly), (_, w)) in at.iter().zip(&widths) {
        lines.push(vec![(*lx, y.0), (*lx, y.1)]);
        let below = ly - MARKER_ROW_PX * per_px.1;
        lines.push(vec![
            (*lx, *ly),
            (lx + w, below),
            (*lx, below),
            (lx + w, *ly),
        ]);
    }
    (at, lines)
}

/// plotters' name of a corner.
fn position(c: layout::Corner) -> SeriesLabelPosition {
    match c {
        layout::Corner::UpperRight => SeriesLabelPosition::UpperRight,
        layout::Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        layout::Corner::LowerRight => SeriesLabelPosition::LowerRight,
        layout::Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
    }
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
    let panels: Vec<Panel> = panels.iter().map(told_apart).collect();
    let panels = panels.as_slice();
    let layouts = |beside: Option<u32>| -> Vec<Layout> {
        areas
            .iter()
            .zip(panels)
            .map(|(a, p)| {
                let (x, y) = panel_bounds(p);
                layout_of(p, x, y, a.dim_in_pixel(), beside)
            })
            .collect()
    };
    // One panel's legend beside its plot puts every panel's beside, so that the time axes
    // line up.
    let mut lay = layouts(None);
    if let Some(w) = lay.iter().filter_map(|l| l.corner.err()).max() {
        lay = layouts(Some(w));
    }
    for ((area, panel), l) in areas.iter().zip(panels).zip(&lay) {
        draw_panel(area, panel, l)?;
    }
    root.present().map_err(e)
}

/// `panel` with each solid line that coincides with an earlier one (the same abscissae, within
/// 1 % of the panel's range at every point, about a line's width on the report's panels: x and
/// y of a symmetric start) dashed, so that both show.
fn told_apart(panel: &Panel) -> Panel {
    let (_, (y0, y1)) = panel_bounds(panel);
    let tol = 0.01 * (y1 - y0);
    let same = |a: &Series, b: &Series| {
        a.xs == b.xs
            && a.ys
                .iter()
                .zip(&b.ys)
                .all(|(p, q)| (p - q).abs() <= tol || (!p.is_finite() && !q.is_finite()))
    };
    let mut out = panel.clone();
    for (i, s) in out.series.iter_mut().enumerate() {
        let earlier = panel.series.get(..i).unwrap_or_default();
        if s.dash == Dash::Solid && earlier.iter().any(|e| same(&panel.series[i], e)) {
            s.dash = Dash::Dashed;
        }
    }
    out
}

/// The ranges of a panel's data, x and y.
fn panel_bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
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
    (bounds(xs), bounds(ys))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    lay: &Layout,
) -> DrawResult {
    let ((x0, x1), (y0, y1)) = panel_bounds(panel);
    let w_px = area.dim_in_pixel().0;
    let beside = lay.corner.err().unwrap_or(0);
    let (plot_area, legend_area) = area.split_horizontally(w_px.saturating_sub(beside));
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(MARGIN_PX as u32)
        .x_label_area_size(X_LABEL_AREA_PX as u32)
        .y_label_area_size(Y_LABEL_AREA_PX as u32)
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
        draw_band(&mut chart, b)?;
    }
    for (m, at) in panel.markers.iter().zip(&lay.label_at) {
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
                *at,
                ("sans-serif", 12).into_font().color(&color),
            )))
            .map_err(e)?;
    }
    for s in &panel.series {
        draw_series(&mut chart, s)?;
    }
    match lay.corner {
        Ok(corner) => legend(&mut chart, position(corner)),
        Err(_) => legend_beside(&legend_area, panel),
    }
}

/// The legend of `panel` in its own column `area`, its entries in the order plotters draws
/// them (bands, then lines).
fn legend_beside<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel) -> DrawResult {
    let (size, entries) = legend_size_px(panel);
    if entries == 0 {
        return Ok(());
    }
    let (x0, y0) = (4, MARGIN_PX as i32);
    let box_w = size.0 as i32;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + box_w, y0 + size.1 as i32)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    let row = |k: usize| y0 + 5 + (k as f64 * LEGEND_ROW_PX) as i32 + LEGEND_ROW_PX as i32 / 2;
    let font = ("sans-serif", 14).into_font();
    let text = |name: &str, y: i32| Text::new(name.to_owned(), (x0 + 30, y - 8), font.clone());
    for (k, b) in panel.bands.iter().enumerate() {
        let y = row(k);
        let fill = b.color.mix(0.25).filled();
        area.draw(&Rectangle::new([(x0 + 6, y - 5), (x0 + 24, y + 5)], fill))
            .map_err(e)?;
        area.draw(&text(&b.name, y)).map_err(e)?;
    }
    let named = panel.series.iter().filter(|s| !s.name.is_empty());
    for (k, s) in named.enumerate() {
        let y = row(panel.bands.len() + k);
        area.draw(&glyph::<DB>(s.dash, s.color, (x0 + 6, y)).into_dyn())
            .map_err(e)?;
        area.draw(&text(&s.name, y)).map_err(e)?;
    }
    Ok(())
}

/// A band, translucent under the lines.
fn draw_band<'a, DB: DrawingBackend + 'a>(chart: &mut Chart2d<'a, DB>, b: &Band) -> DrawResult {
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
    Ok(())
}

fn draw_series<'a, DB: DrawingBackend + 'a>(chart: &mut Chart2d<'a, DB>, s: &Series) -> DrawResult {
    let pts = s.xs.iter().zip(&s.ys).filter(|(_, y)| y.is_finite());
    let pts = pts.map(|(x, y)| (*x, *y)).collect();
    draw_line(chart, pts, s.dash, s.color, &s.name)
}

/// `pts` drawn `dash` in `color` on a 2-D or 3-D chart, with a legend entry `name` (none when
/// empty).
fn draw_line<'a, DB: DrawingBackend + 'a, CT, C: Clone + 'static>(
    chart: &mut ChartContext<'a, DB, CT>,
    pts: Vec<C>,
    dash: Dash,
    color: RGBColor,
    name: &str,
) -> DrawResult
where
    CT: CoordTranslate<From = C>,
{
    let anno = match dash {
        Dash::Solid => chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(e)?,
        Dash::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(2)))
            .map_err(e)?,
        Dash::Dotted => chart
            .draw_series(DashedLineSeries::new(pts, 2, 4, color.stroke_width(1)))
            .map_err(e)?,
    };
    if !name.is_empty() {
        anno.label(name).legend(move |at| glyph(dash, color, at));
    }
    Ok(())
}

/// A legend's picture of a line drawn `dash` in `color`, at `at`: three segments (joined for
/// a solid line, two dashes, three dots).
fn glyph<'a, DB: DrawingBackend + 'a>(
    dash: Dash,
    color: RGBColor,
    at: (i32, i32),
) -> impl IntoDynElement<'a, DB, (i32, i32)> {
    let (segs, w): ([(i32, i32); 3], u32) = match dash {
        Dash::Solid => ([(0, 6), (6, 12), (12, 18)], 2),
        Dash::Dashed => ([(0, 7), (11, 18), (11, 18)], 2),
        Dash::Dotted => ([(0, 2), (6, 8), (12, 14)], 1),
    };
    let seg = |(a, b): (i32, i32)| PathElement::new(vec![(a, 0), (b, 0)], color.stroke_width(w));
    EmptyElement::at(at) + seg(segs[0]) + seg(segs[1]) + seg(segs[2])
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

/// The 3-D trajectory with its spheres (each whole inside the axes), start and target, axes
/// named (north, altitude, east); `zoom` (a centre and a half side, m) frames a cube around it.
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
    // Each sphere whole: its centre plus and minus its radius on every axis.
    let extents = scene.spheres.iter().flat_map(|s| {
        [-1.0, 1.0].map(|k| {
            let [x, y, z] = s.centre;
            up(&[x + k * s.radius, y + k * s.radius, z + k * s.radius])
        })
    });
    let pts: Vec<(f64, f64, f64)> = scene
        .paths
        .iter()
        .flat_map(|p| p.points.iter().map(up))
        .chain([up(&scene.start), up(&scene.target)])
        .chain(extents)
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
    // The front corner (north and east at their ends) carries the north axis's last tick:
    // east's tick there is left out (the two were printed over each other, "12.016.0").
    let east_tick = |v: &f64| {
        let near_corner = rz.1 - v <= CORNER_TICK_SHARE * (rz.1 - rz.0);
        if near_corner {
            String::new()
        } else {
            RangedCoordf64::format(v)
        }
    };
    chart
        .configure_axes()
        .label_style(("sans-serif", 13))
        .z_formatter(&east_tick)
        .draw()
        .map_err(e)?;
    draw_axis_titles_3d(&mut chart, (rx, ry, rz))?;
    let inside = move |p: &(f64, f64, f64)| {
        p.0 >= rx.0 && p.0 <= rx.1 && p.1 >= ry.0 && p.1 <= ry.1 && p.2 >= rz.0 && p.2 <= rz.1
    };
    let mut drawn_px = Vec::new();
    for path in &scene.paths {
        let pts: Vec<(f64, f64, f64)> = path.points.iter().map(up).filter(inside).collect();
        drawn_px.extend(pts.iter().map(|p| {
            let (x, y) = chart.as_coord_spec().translate(p);
            (f64::from(x), f64::from(y))
        }));
        draw_path_3d(&mut chart, path, pts)?;
    }
    for sph in &scene.spheres {
        draw_sphere(&mut chart, sph)?;
    }
    let mut labels: Vec<Label3d> = scene
        .spheres
        .iter()
        .map(|s| sphere_label(&chart, s, &drawn_px))
        .collect();
    for (label, p, color) in [
        ("start", scene.start, GREY),
        ("target", scene.target, BLACK),
    ] {
        let at = up(&p);
        if inside(&at) {
            chart
                .draw_series([EmptyElement::at(at) + Circle::new((0, 0), 5, color.filled())])
                .map_err(e)?;
            labels.push(Label3d {
                text: label.into(),
                at,
                offset: (8, -8),
                size: 15,
                color: BLACK,
            });
        }
    }
    draw_labels_3d(&mut chart, &labels)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(e)
}

/// The share of an axis's range from the front corner within which east's tick label is left
/// out (about a label's height on the figure's floor edges).
const CORNER_TICK_SHARE: f64 = 0.06;

/// Each axis's title beside the edge its ticks are drawn on, pushed out from the box's centre.
///
/// With the figure's projection (yaw 0.6, pitch 0.35) plotters draws north's ticks on the
/// front-left floor edge (east at its end), east's on the front-right one (north at its end)
/// and the altitude's on the left vertical edge (north at its start, east at its end).
fn draw_axis_titles_3d<DB: DrawingBackend>(
    chart: &mut Chart3d<'_, DB>,
    (rx, ry, rz): Ranges,
) -> DrawResult {
    let mid = |r: (f64, f64)| 0.5 * (r.0 + r.1);
    let centre = chart
        .as_coord_spec()
        .translate(&(mid(rx), mid(ry), mid(rz)));
    let font =
        TextStyle::from(("sans-serif", 15).into_font()).pos(Pos::new(HPos::Center, VPos::Center));
    for (title, at, push_px) in [
        ("north x (m)", (mid(rx), ry.0, rz.1), 55.0),
        ("east y (m)", (rx.1, ry.0, mid(rz)), 55.0),
        ("altitude -z (m)", (rx.0, ry.1, rz.1), 25.0),
    ] {
        let p = chart.as_coord_spec().translate(&at);
        let (dx, dy) = (f64::from(p.0 - centre.0), f64::from(p.1 - centre.1));
        let norm = dx.hypot(dy).max(1.0);
        let offset = (
            (push_px * dx / norm).round() as i32,
            (push_px * dy / norm).round() as i32,
        );
        chart
            .draw_series([EmptyElement::at(at) + Text::new(title, offset, font.clone())])
            .map_err(e)?;
    }
    Ok(())
}

/// One path of the 3-D figure (its points inside the axes), with its legend entry.
fn draw_path_3d<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart3d<'a, DB>,
    path: &Path3d,
    pts: Vec<(f64, f64, f64)>,
) -> DrawResult {
    draw_line(chart, pts, path.dash, path.color, &path.name)
}

fn draw_sphere<DB: DrawingBackend>(chart: &mut Chart3d<'_, DB>, sph: &Sphere3d) -> DrawResult {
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
    Ok(())
}

/// Pixels a sphere's name keeps from the paths' drawn points when it can (their strokes are
/// up to 3 px wide, and a glyph may start left of its text's origin).
const NAME_CLEARANCE_PX: f64 = 12.0;

/// A sphere's name at the top of the sphere: right of and below that point (over the sphere's
/// top), or, when a path runs there ([`NAME_CLEARANCE_PX`]), moved 16 px right, right of and
/// above the point, left of and above it, or left of and below it, whichever is first clear of
/// the paths' drawn points `paths_px` (the clearest if none is).
fn sphere_label<DB: DrawingBackend>(
    chart: &Chart3d<'_, DB>,
    s: &Sphere3d,
    paths_px: &[(f64, f64)],
) -> Label3d {
    const SIZE: u32 = 13;
    let at = up(&[s.centre[0], s.centre[1], s.centre[2] - s.radius]);
    let (x, y) = chart.as_coord_spec().translate(&at);
    let (w, h) = (label_width_px(&s.name, SIZE), f64::from(SIZE) + 2.0);
    let wi = w.ceil() as i32;
    let offsets = [
        (0, 0),
        (16, 0),
        (0, -(h as i32) - 4),
        (-wi - 6, -(h as i32) - 4),
        (-wi - 6, 0),
    ];
    let places: Vec<(f64, f64, f64, f64)> = offsets
        .iter()
        .map(|o| (f64::from(x + o.0), f64::from(y + o.1), w, h))
        .collect();
    let k = layout::clearest(&places, paths_px, NAME_CLEARANCE_PX);
    Label3d {
        text: s.name.clone(),
        at,
        offset: offsets.get(k).copied().unwrap_or((0, 0)),
        size: SIZE,
        color: s.color,
    }
}

/// The width of `text` in a sans-serif font of `size` px, about (for placing labels).
fn label_width_px(text: &str, size: u32) -> f64 {
    text.chars().count() as f64 * 0.55 * f64::from(size)
}

/// A label of the 3-D figure: its text, its anchor, its offset from it (px) and its font.
struct Label3d {
    text: String,
    at: (f64, f64, f64),
    offset: (i32, i32),
    size: u32,
    color: RGBColor,
}

/// The labels, each moved down a row at a time while it would overlap one drawn before it
/// (a sphere's name over the start, two spheres' names).
fn draw_labels_3d<DB: DrawingBackend>(
    chart: &mut Chart3d<'_, DB>,
    labels: &[Label3d],
) -> DrawResult {
    let boxes: Vec<(f64, f64, f64, f64)> = labels
        .iter()
        .map(|l| {
            let (x, y) = chart.as_coord_spec().translate(&l.at);
            let size = f64::from(l.size);
            let width = label_width_px(&l.text, l.size);
            (
                f64::from(x + l.offset.0),
                f64::from(y + l.offset.1),
                width,
                size + 2.0,
            )
        })
        .collect();
    let shifts = layout::pushed_down(&boxes, 4);
    for (l, dy) in labels.iter().zip(shifts) {
        let font = ("sans-serif", l.size).into_font().color(&l.color);
        let offset = (l.offset.0, l.offset.1 + dy as i32);
        chart
            .draw_series([EmptyElement::at(l.at) + Text::new(l.text.clone(), offset, font)])
            .map_err(e)?;
    }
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

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    fn line(name: &str, xs: Vec<f64>, ys: Vec<f64>) -> Series {
        Series::line(name, xs, ys, GREY)
    }

    /// A panel whose lines leave no corner free (references across the whole width at the
    /// top and the bottom, as a distance panel's) has its legend beside the plot; one whose
    /// data leaves the top free has it there, where it meets none of them; labels of close
    /// markers are stacked.
    #[test]
    fn a_legend_goes_where_it_covers_no_line_and_close_labels_are_stacked() {
        let xs: Vec<f64> = (0..=100).map(f64::from).collect();
        let curve = line(
            "curve",
            xs.clone(),
            xs.iter().map(|x| x / 20.0 + 2.0).collect(),
        );
        let mut full = Panel::new("y", "t", vec![curve.clone()]);
        for y in [0.5, 9.5] {
            full.series
                .push(line("reference", vec![0.0, 100.0], vec![y; 2]).dotted());
        }
        full.markers = [10.0, 12.0]
            .map(|x| Marker {
                x,
                label: "enters B_o 1".into(),
                color: GREY,
            })
            .to_vec();
        let (x, y) = panel_bounds(&full);
        let lay = layout_of(&full, x, y, (1000, 300), None);
        assert!(lay.corner.is_err(), "{:?}", lay.corner);
        assert!(lay.label_at[0].1 > lay.label_at[1].1);
        let low = Panel::new("y", "t", vec![line("low", xs.clone(), vec![0.0; 101])]);
        let tall = Panel::new(
            "y",
            "t",
            vec![line("tall", vec![0.0, 100.0], vec![0.0, 40.0])],
        );
        for p in [low, tall] {
            let (x, y) = panel_bounds(&p);
            let lay = layout_of(&p, x, y, (1000, 300), None);
            let corner = lay.corner.unwrap();
            let plot = layout::Rect {
                x0: x.0,
                x1: x.1,
                y0: y.0,
                y1: y.1,
            };
            let per_px = ((x.1 - x.0) / 912.0, (y.1 - y.0) / 240.0);
            let (size, _) = legend_size_px(&p);
            let r = corner.rect(&plot, (size.0 * per_px.0, size.1 * per_px.1), (0.0, 0.0));
            let pts: Vec<layout::Point> = p.series[0]
                .xs
                .iter()
                .copied()
                .zip(p.series[0].ys.iter().copied())
                .collect();
            assert!(!r.meets_line(&pts), "{corner:?}");
        }
    }

    /// Of two lines that lie on each other the later is dashed, so that both show; lines
    /// apart, and a line already dashed, are left as they are.
    #[test]
    fn coinciding_lines_are_told_apart_by_dashes() {
        let xs: Vec<f64> = (0..50).map(f64::from).collect();
        let ys: Vec<f64> = xs.iter().map(|x| x * 0.5).collect();
        let near: Vec<f64> = ys.iter().map(|y| y + 1e-3).collect();
        let far: Vec<f64> = ys.iter().map(|y| y + 5.0).collect();
        let p = Panel::new(
            "y",
            "t",
            vec![
                line("x", xs.clone(), ys),
                line("y", xs.clone(), near.clone()),
                line("z", xs.clone(), far),
                line("w", xs, near).dotted(),
            ],
        );
        let dashes: Vec<Dash> = told_apart(&p).series.iter().map(|s| s.dash).collect();
        assert_eq!(
            dashes,
            [Dash::Solid, Dash::Dashed, Dash::Solid, Dash::Dotted]
        );
    }

    /// The `<text>` elements of an SVG: each one's position (px) and content.
    fn svg_texts(svg: &str) -> Vec<((f64, f64), String)> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let attr = |name: &str| -> Option<f64> {
                    let rest = t.split_once(&format!(" {name}=\""))?.1;
                    rest.split_once('"')?.0.parse().ok()
                };
                let body = t.split_once('>')?.1.split_once("</text>")?.0;
                Some(((attr("x")?, attr("y")?), body.trim().to_string()))
            })
            .collect()
    }

    /// The texts of the SVG of the 3-D figure of a path through `points` (NED, m).
    fn figure_3d_texts(points: Vec<[f64; 3]>) -> Vec<((f64, f64), String)> {
        let dir = tempfile::tempdir().unwrap();
        let scene = Scene3d {
            start: points[0],
            target: points[points.len() - 1],
            paths: vec![Path3d {
                name: "path".into(),
                points,
                color: GREY,
                dash: Dash::Solid,
            }],
            spheres: vec![],
        };
        let stem = dir.path().join("fig");
        trajectory_3d(&stem, "t", &scene, None).unwrap();
        svg_texts(&std::fs::read_to_string(stem.with_extension("svg")).unwrap())
    }

    /// Each 3-D axis title lies nearer its own axis's tick labels than any other's (north,
    /// east and altitude ranges apart here, so that each tick label says which axis it is
    /// on).
    #[test]
    fn each_3d_axis_title_is_beside_its_own_ticks() {
        let texts = figure_3d_texts(vec![[30.0, 110.0, -8.0], [20.0, 100.0, 0.0]]);
        let mean = |range: std::ops::RangeInclusive<f64>| {
            let at: Vec<(f64, f64)> = texts
                .iter()
                .filter(|(_, t)| t.parse::<f64>().is_ok_and(|v| range.contains(&v)))
                .map(|(p, _)| *p)
                .collect();
            assert!(at.len() >= 3, "{range:?}: {texts:?}");
            let n = at.len() as f64;
            (
                at.iter().map(|p| p.0).sum::<f64>() / n,
                at.iter().map(|p| p.1).sum::<f64>() / n,
            )
        };
        let ticks = [mean(19.0..=31.0), mean(99.0..=111.0), mean(0.0..=9.0)];
        for (k, title) in ["north x (m)", "east y (m)", "altitude -z (m)"]
            .iter()
            .enumerate()
        {
            let at = texts.iter().find(|(_, t)| t == title).unwrap().0;
            let d: Vec<f64> = ticks
                .iter()
                .map(|c| (c.0 - at.0).hypot(c.1 - at.1))
                .collect();
            let nearest = (0..3).min_by(|&i, &j| d[i].total_cmp(&d[j])).unwrap();
            assert_eq!(nearest, k, "{title} at {at:?}, tick centres {ticks:?}");
        }
    }

    /// The points of the SVG's polylines of stroke `color` (`#rrggbb`), px.
    fn svg_polyline_points(svg: &str, color: &str) -> Vec<(f64, f64)> {
        svg.split("<polyline")
            .skip(1)
            .filter(|l| l.contains(&format!("stroke=\"{color}\"")))
            .filter_map(|l| l.split_once("points=\"")?.1.split_once('"').map(|p| p.0))
            .flat_map(|p| {
                p.split_whitespace().filter_map(|xy| {
                    let (x, y) = xy.split_once(',')?;
                    Some((x.parse().ok()?, y.parse().ok()?))
                })
            })
            .collect()
    }

    /// A sphere's name is not written over a path: here the path comes down onto the sphere's
    /// top, where the name would start (the collision scenarios' path without repulsion), and
    /// the name moves off it.
    #[test]
    fn a_sphere_name_stays_off_the_paths() {
        let dir = tempfile::tempdir().unwrap();
        let name = "obstacle 1 (1.5 m)";
        let scene = Scene3d {
            start: [5.0, 5.0, -20.0],
            target: [0.0, 0.0, 0.0],
            paths: vec![Path3d {
                name: "without".into(),
                points: (0..=40)
                    .map(|k| [5.0, 5.0, -20.0 + 11.5 * f64::from(k) / 40.0])
                    .collect(),
                color: RGBColor(1, 2, 3),
                dash: Dash::Solid,
            }],
            spheres: vec![Sphere3d {
                name: name.into(),
                centre: [5.0, 5.0, -10.0],
                radius: 1.5,
                color: RED,
            }],
        };
        let stem = dir.path().join("fig");
        trajectory_3d(&stem, "t", &scene, None).unwrap();
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        let path = svg_polyline_points(&svg, "#010203");
        assert!(path.len() > 10, "{} path points", path.len());
        let (x, y) = svg_texts(&svg)
            .into_iter()
            .find(|(_, t)| t == name)
            .unwrap()
            .0;
        // The name's box in the SVG (its font is 10.5 px there; 0.55 em a character).
        let (w, h) = (name.len() as f64 * 0.55 * 10.5, 12.0);
        let clearance = path
            .iter()
            .map(|&p| layout::box_distance_px(&(x, y, w, h), p))
            .fold(f64::INFINITY, f64::min);
        assert!(
            clearance >= 3.0,
            "the name at ({x}, {y}) is {clearance:.1} px from the path"
        );
    }

    /// No two tick labels of the 3-D figure are printed over each other where north's and
    /// east's meet at the front corner (`avoidance_two_obstacles`' ranges: "12.016.0").
    #[test]
    fn the_3d_front_corner_has_one_tick_label() {
        let texts = figure_3d_texts(vec![
            [12.0, 12.0, -20.0],
            [3.9, 15.3, -15.0],
            [0.0, 0.0, 0.0],
        ]);
        let ticks: Vec<&((f64, f64), String)> = texts
            .iter()
            .filter(|(_, t)| t.parse::<f64>().is_ok())
            .collect();
        for (i, a) in ticks.iter().enumerate() {
            for b in ticks.iter().skip(i + 1) {
                let (dx, dy) = (a.0 .0 - b.0 .0, a.0 .1 - b.0 .1);
                assert!(dx.abs() > 30.0 || dy.abs() > 12.0, "{a:?} over {b:?}");
            }
        }
    }
}
