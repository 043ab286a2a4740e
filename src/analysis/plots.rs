//! Publication charts of the observables: line/point charts and coloured scatter maps of a
//! sheet, each written as a vector SVG (for papers) and a 900×600 PNG (for a quick look).
//!
//! Drawing is done with `plotters` (why this crate: it is the maintained pure-Rust plotting
//! library with both an SVG and a bitmap backend, so both files come from one drawing code
//! path). It is built without its default `ttf` feature, which needs fontconfig and FreeType;
//! its `ab_glyph` feature lays out and rasterises text with a pure-Rust font engine instead,
//! fed with DejaVu Sans that the `dejavu` crate bundles into the binary (why this crate: it
//! embeds the final DejaVu 2.37 release with no dependencies, so text never depends on the
//! fonts installed on the machine). SVG text asks for "DejaVu Sans, sans-serif", the font
//! its layout was measured with.
//!
//! Bad data never panics: non-finite values are skipped, as are non-positive values on
//! logarithmic axes (and magnitudes outside 1e-300..1e300 there); a chart with nothing left
//! to draw says "no data".

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, FontTransform};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Pixel size of the PNG, and the SVG's nominal size.
pub const SIZE: (u32, u32) = (900, 600);

/// The font family that text is laid out with (registered from the bundled DejaVu Sans).
const FAMILY: &str = "DejaVu Sans, sans-serif";
const TITLE_SIZE: f64 = 28.0;
const DESC_SIZE: f64 = 22.0;
const TICK_SIZE: f64 = 17.0;
const LEGEND_SIZE: f64 = 17.0;
/// Number of labelled ticks asked of plotters per axis.
const N_TICKS: usize = 8;

/// Values beyond these magnitudes are treated as unplottable on logarithmic axes.
const LOG_MIN: f64 = 1e-300;
const LOG_MAX: f64 = 1e300;

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// A polyline through the points in the given order.
    #[default]
    Line,
    /// A marker at each point.
    Points,
    /// A polyline with a marker at each point.
    LinePoints,
    /// A dashed polyline (reference curves: a slope quoted by a paper, a theory).
    Dashed,
}

/// One labelled data set of a [`Chart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; an empty label gives no legend entry.
    pub label: String,
    /// `(x, y)` pairs, drawn in this order (lines are not sorted by x).
    pub points: Vec<(f64, f64)>,
    /// Line, markers or both.
    pub style: Style,
    /// Half-widths of vertical error bars, one per point (y ± e), or empty for none.
    pub errors: Vec<f64>,
    /// Palette colour index; None: the series' own index (fits and references drawn in
    /// the colour of the data they belong to set it).
    pub color: Option<usize>,
}

impl Series {
    /// A series from a label, its points and a style.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self { label: label.into(), points, style, errors: Vec::new(), color: None }
    }

    /// The same series drawn in the palette colour of series `k`.
    pub fn colored(mut self, k: usize) -> Self {
        self.color = Some(k);
        self
    }

    /// The same series with vertical error bars y ± `errors[i]` (non-finite or negative
    /// half-widths draw no bar; on a log axis a bar reaching y ≤ 0 is cut at the axis).
    pub fn with_errors(mut self, errors: Vec<f64>) -> Self {
        self.errors = errors;
        self
    }
}

/// A 2-D chart: title, axis labels, optional logarithmic axes and any number of series.
///
/// Series get the colours of the Tableau-10 palette in turn and, for markers, the shapes
/// circle, triangle, square, diamond, so that they stay distinguishable in grey-scale print.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Chart {
    /// Caption above the plot.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label left of the y axis.
    pub y_label: String,
    /// Logarithmic x axis (base 10); points with x ≤ 0 are skipped.
    pub log_x: bool,
    /// Logarithmic y axis (base 10); points with y ≤ 0 are skipped.
    pub log_y: bool,
    /// The data sets, drawn in order.
    pub series: Vec<Series>,
}

impl Chart {
    /// A chart with linear axes and no series yet.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Self::default() }
    }
}

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Drawing or writing the file failed (e.g. the directory does not exist).
    #[error("{}: cannot write the chart: {message}", path.display())]
    Draw {
        /// The file being written.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The arguments do not fit together (e.g. `points` and `values` of different lengths).
    #[error("{}: {message}", path.display())]
    InvalidInput {
        /// The first file that would have been written.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
}

/// Writes `chart` to `stem.svg` and `stem.png` (900×600) and returns the two paths.
///
/// The chart has a title, axis labels, ticks with tidy numbers (`1.5×10⁻⁴` for very large or
/// small ones, powers of ten on logarithmic axes spanning several decades), a light grid,
/// a frame and a legend of the labelled series. The legend goes into the corner of the plot
/// that holds no data, or to the right of the plot when every corner has some. Non-finite
/// points, and non-positive ones on logarithmic axes, are skipped (a skipped point breaks a
/// line); a chart with no drawable point says "no data". Errors come only from the file
/// system or the drawing library, never from the data.
pub fn write_chart(chart: &Chart, stem: &Path) -> Result<Vec<PathBuf>, PlotError> {
    render_both(stem, &ChartDrawing { chart, prepared: prepare(chart) })
}

/// Writes a scatter map of a sheet to `stem.svg` and `stem.png` and returns the two paths:
/// each of `points` (e.g. `(x, y)` for a top view or `(x, z)` for a side view) is a small
/// filled disc coloured by the matching entry of `values` on the viridis colour map, with a
/// colour bar labelled `colorbar_label`. Both axes have the same scale (equal aspect ratio).
///
/// Discs are drawn in the given order, later ones on top (sort by depth for a side view);
/// their size adapts to the density of the points. Points with a non-finite coordinate or
/// value are skipped; with none left the map says "no data". `points` and `values` must have
/// the same length ([`PlotError::InvalidInput`] otherwise).
pub fn write_scatter_map(
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[(f64, f64)],
    values: &[f64],
    colorbar_label: &str,
    stem: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    if points.len() != values.len() {
        return Err(PlotError::InvalidInput {
            path: with_ext(stem, "svg"),
            message: format!("scatter map: {} points but {} values", points.len(), values.len()),
        });
    }
    let valid = points
        .iter()
        .zip(values)
        .filter(|((x, y), v)| x.is_finite() && y.is_finite() && v.is_finite())
        .map(|(&p, &v)| (p, v))
        .collect();
    render_both(stem, &ScatterMap { title, x_label, y_label, colorbar_label, valid })
}

/// The viridis colour map (matplotlib's default: perceptually uniform, readable in grey scale
/// and by most colour-blind readers) at `t` ∈ [0, 1], as `[red, green, blue]`. Values outside
/// are clamped, NaN gives the low end. Interpolates 65 samples of matplotlib's 256-entry table
/// (CC0), within 1/255 of it in every channel.
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    std::array::from_fn(|k| (f64::from(a[k]) * (1.0 - f) + f64::from(b[k]) * f).round() as u8)
}

/// matplotlib's viridis at entries `round(i × 255 / 64)`, i = 0…64.
const VIRIDIS: [[u8; 3]; 65] = [
    [68, 1, 84],
    [70, 7, 90],
    [71, 13, 96],
    [71, 19, 101],
    [72, 24, 106],
    [72, 29, 111],
    [72, 35, 116],
    [72, 40, 120],
    [71, 45, 123],
    [70, 50, 126],
    [69, 55, 129],
    [68, 59, 132],
    [66, 64, 134],
    [64, 69, 136],
    [62, 73, 137],
    [61, 78, 138],
    [59, 82, 139],
    [57, 86, 140],
    [55, 91, 141],
    [53, 95, 141],
    [51, 99, 141],
    [49, 103, 142],
    [47, 107, 142],
    [46, 111, 142],
    [44, 114, 142],
    [42, 118, 142],
    [41, 122, 142],
    [39, 126, 142],
    [38, 130, 142],
    [37, 133, 142],
    [35, 137, 142],
    [34, 141, 141],
    [33, 145, 140],
    [32, 147, 140],
    [31, 151, 139],
    [30, 155, 138],
    [31, 159, 136],
    [31, 162, 135],
    [33, 166, 133],
    [36, 170, 131],
    [39, 173, 129],
    [44, 177, 126],
    [49, 181, 123],
    [55, 184, 120],
    [61, 188, 116],
    [68, 191, 112],
    [76, 194, 108],
    [84, 197, 104],
    [92, 200, 99],
    [101, 203, 94],
    [110, 206, 88],
    [119, 209, 83],
    [129, 211, 77],
    [139, 214, 70],
    [149, 216, 64],
    [160, 218, 57],
    [170, 220, 50],
    [181, 222, 43],
    [192, 223, 37],
    [202, 225, 31],
    [213, 226, 26],
    [223, 227, 24],
    [234, 229, 26],
    [244, 230, 30],
    [253, 231, 37],
];

fn viridis_color(t: f64) -> RGBColor {
    let [r, g, b] = viridis(t);
    RGBColor(r, g, b)
}

/// A tick label: plain decimals for ordinary magnitudes, `m×10ⁿ` otherwise, with a true
/// minus sign (U+2212). Non-finite values give an empty string.
pub fn format_tick(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let a = v.abs();
    if a < 1e-300 {
        return "0".to_string();
    }
    let sign = if v < 0.0 { "\u{2212}" } else { "" };
    if (1e-3..1e5).contains(&a) {
        // Six significant digits hide the rounding noise of computed tick positions.
        let decimals = (5 - a.log10().floor() as i32).clamp(0, 8) as usize;
        let s = format!("{a:.decimals$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
        format!("{sign}{s}")
    } else {
        let (m, e) = mantissa_exponent(a);
        if m == "1" {
            format!("{sign}10{}", superscript(e))
        } else {
            format!("{sign}{m}×10{}", superscript(e))
        }
    }
}

/// Tick label on a logarithmic axis that spans several decades: powers of ten as `10ⁿ`.
fn format_log_tick(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return String::new();
    }
    match mantissa_exponent(v) {
        (m, e) if m == "1" => format!("10{}", superscript(e)),
        _ => format_tick(v),
    }
}

/// `a` (positive) as a trimmed decimal mantissa with up to 4 decimals and an exponent.
fn mantissa_exponent(a: f64) -> (String, i32) {
    let e = format!("{a:.4e}");
    let (m, exp) = e.split_once('e').unwrap_or((&e, "0"));
    let m = m.trim_end_matches('0').trim_end_matches('.').to_string();
    (m, exp.parse().unwrap_or(0))
}

fn superscript(e: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    e.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            c => c.to_digit(10).map_or(c, |d| DIGITS[d as usize]),
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Shared machinery
// ---------------------------------------------------------------------------------------------

/// `stem` with `.ext` appended (a dot in the stem is kept: `run.v2` → `run.v2.svg`).
fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Registers the bundled font once; plotters looks fonts up by family name. It is also
/// registered as "sans-serif", plotters' default family, so no text can miss a font.
fn ensure_fonts() -> Result<(), String> {
    static FONTS: OnceLock<Result<(), String>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            for family in [FAMILY, "sans-serif"] {
                for (style, bytes) in
                    [(FontStyle::Normal, dejavu::sans::regular()), (FontStyle::Bold, dejavu::sans::bold())]
                {
                    plotters::style::register_font(family, style, bytes)
                        .map_err(|_| "the bundled DejaVu Sans font could not be loaded".to_string())?;
                }
            }
            Ok(())
        })
        .clone()
}

/// Something drawn the same way on the SVG and on the bitmap backend.
trait Drawing {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Renders `drawing` into `stem.svg` and `stem.png` and returns both paths.
///
/// A panic inside the drawing library is turned into an error, so that an unforeseen corner
/// case of a third-party crate cannot end a long simulation run at its final plot.
fn render_both(stem: &Path, drawing: &impl Drawing) -> Result<Vec<PathBuf>, PlotError> {
    let svg = with_ext(stem, "svg");
    let png = with_ext(stem, "png");
    let fail = |path: &Path, message: String| PlotError::Draw { path: path.to_path_buf(), message };
    ensure_fonts().map_err(|m| fail(&svg, m))?;
    let guarded = |path: &Path, f: &dyn Fn() -> Result<(), String>| {
        catch_unwind(AssertUnwindSafe(f))
            .unwrap_or_else(|_| Err("the plotting library panicked".to_string()))
            .map_err(|m| fail(path, m))
    };
    guarded(&svg, &|| {
        let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
        drawing.draw(&root)?;
        root.present().map_err(|e| e.to_string())
    })?;
    guarded(&png, &|| {
        let root = BitMapBackend::new(&png, SIZE).into_drawing_area();
        drawing.draw(&root)?;
        root.present().map_err(|e| e.to_string())
    })?;
    Ok(vec![svg, png])
}

fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}

/// Fills the area white and draws `title` at its top; returns the area below the title.
fn titled<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str) -> Result<DrawingArea<DB, Shift>, String> {
    root.fill(&WHITE).map_err(draw_err)?;
    if title.is_empty() {
        return Ok(root.margin(12, 0, 0, 0));
    }
    root.margin(10, 0, 0, 0).titled(title, font(TITLE_SIZE)).map_err(draw_err)
}

/// Pixel width of the widest of `labels`.
fn max_text_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: impl Iterator<Item = String>,
    size: f64,
) -> u32 {
    let style = font(size);
    labels.filter_map(|l| area.estimate_text_size(&l, &style).ok()).map(|(w, _)| w).max().unwrap_or(0)
}

/// Draws a frame around a chart's plotting area.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: (std::ops::Range<i32>, std::ops::Range<i32>),
) -> Result<(), String> {
    let (xs, ys) = plot;
    root.draw(&Rectangle::new([(xs.start, ys.start), (xs.end - 1, ys.end - 1)], BLACK.stroke_width(1)))
        .map_err(draw_err)
}

/// Grey "no data" in the middle of `plot` (pixel ranges of the root area).
fn no_data<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: (std::ops::Range<i32>, std::ops::Range<i32>),
) -> Result<(), String> {
    let (xs, ys) = plot;
    let style = font(DESC_SIZE + 4.0).color(&RGBColor(110, 110, 110)).pos(Pos::new(HPos::Center, VPos::Center));
    let centre = ((xs.start + xs.end) / 2, (ys.start + ys.end) / 2);
    root.draw(&Text::new("no data", centre, style)).map_err(draw_err)
}

/// Axis range with a margin around the data: 5 % on linear axes, 5 % of the decades on
/// logarithmic ones (widened to whole decades when no power of ten would be inside).
/// Degenerate ranges (one value, or a span lost in rounding) are widened.
fn axis_range(data: Option<(f64, f64)>, log: bool) -> (f64, f64) {
    match (data, log) {
        (None, false) => (0.0, 1.0),
        (None, true) => (1.0, 10.0),
        (Some((lo, hi)), false) => {
            let scale = lo.abs().max(hi.abs());
            // Halves first, so that the span of ±f64::MAX does not overflow.
            let half = hi / 2.0 - lo / 2.0;
            if half <= 1e-10 * scale || half < 1e-290 {
                let c = lo / 2.0 + hi / 2.0;
                let w = if c.abs() > 1e-290 { c.abs() * 0.1 } else { 1.0 };
                (c - w, c + w)
            } else {
                let pad = half * 0.1;
                let lim = f64::MAX / 4.0;
                ((lo - pad).max(-lim), (hi + pad).min(lim))
            }
        }
        (Some((lo, hi)), true) => {
            let (mut a, mut b) = (lo.log10(), hi.log10());
            if b - a < 1e-9 {
                a -= 0.5;
                b += 0.5;
            } else {
                let pad = 0.05 * (b - a);
                a -= pad;
                b += pad;
            }
            if a.ceil() > b.floor() {
                a = a.floor();
                b = b.ceil();
            }
            (10f64.powf(a.max(-300.0)), 10f64.powf(b.min(300.0)))
        }
    }
}

fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |r, v| Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v)))))
}

// ---------------------------------------------------------------------------------------------
// Line and point charts
// ---------------------------------------------------------------------------------------------

/// Tableau-10: distinct hues that also survive most colour-vision deficiencies reasonably.
const PALETTE: [RGBColor; 10] = [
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
];

/// A series reduced to what can be drawn.
struct PreparedSeries {
    /// Maximal runs of consecutive drawable points.
    runs: Vec<Vec<(f64, f64)>>,
    color: RGBColor,
    line: bool,
    dashed: bool,
    /// Marker outline in pixels around the point, if markers are drawn.
    marker: Option<Vec<(i32, i32)>>,
    /// Error bars: (x, low, y, high).
    bars: Vec<(f64, f64, f64, f64)>,
}

struct ChartDrawing<'a> {
    chart: &'a Chart,
    prepared: Prepared,
}

struct Prepared {
    series: Vec<PreparedSeries>,
    x: Option<(f64, f64)>,
    y: Option<(f64, f64)>,
}

fn drawable(v: f64, log: bool) -> bool {
    if log {
        (LOG_MIN..=LOG_MAX).contains(&v)
    } else {
        v.is_finite()
    }
}

fn prepare(chart: &Chart) -> Prepared {
    let mut x = None;
    let mut y = None;
    let grow = |r: &mut Option<(f64, f64)>, v: f64| {
        *r = Some(r.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
    };
    let series = chart
        .series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            let mut bars = Vec::new();
            for (k, &(px, py)) in s.points.iter().enumerate() {
                if drawable(px, chart.log_x) && drawable(py, chart.log_y) {
                    grow(&mut x, px);
                    grow(&mut y, py);
                    if let Some(&e) = s.errors.get(k).filter(|e| e.is_finite() && **e > 0.0) {
                        // A bar that reaches y ≤ 0 on a log axis is cut at the axis (NaN
                        // low end), and does not stretch the axis.
                        let lo = if chart.log_y && py - e <= 0.0 { f64::NAN } else { py - e };
                        if drawable(py + e, chart.log_y) {
                            if lo.is_finite() {
                                grow(&mut y, lo);
                            }
                            grow(&mut y, py + e);
                            bars.push((px, lo, py, py + e));
                        }
                    }
                    if let Some(run) = runs.last_mut() {
                        run.push((px, py));
                    }
                } else if runs.last().is_some_and(|r| !r.is_empty()) {
                    runs.push(Vec::new());
                }
            }
            runs.retain(|r| !r.is_empty());
            PreparedSeries {
                runs,
                color: PALETTE[s.color.unwrap_or(i) % PALETTE.len()],
                line: s.style != Style::Points,
                dashed: s.style == Style::Dashed,
                marker: matches!(s.style, Style::Points | Style::LinePoints).then(|| marker_shape(i % 4)),
                bars,
            }
        })
        .collect();
    Prepared { series, x, y }
}

/// Marker outline in pixels around the data point: circle, triangle, square or diamond.
fn marker_shape(shape: usize) -> Vec<(i32, i32)> {
    match shape {
        0 => (0..16)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 16.0;
                ((4.5 * a.cos()).round() as i32, (4.5 * a.sin()).round() as i32)
            })
            .collect(),
        1 => vec![(0, -6), (5, 3), (-5, 3)],
        2 => vec![(-4, -4), (4, -4), (4, 4), (-4, 4)],
        _ => vec![(0, -6), (5, 0), (0, 6), (-5, 0)],
    }
}

impl Drawing for ChartDrawing<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (chart, p) = (self.chart, &self.prepared);
        let x = Axis::new(axis_range(p.x, chart.log_x), chart.log_x);
        let y = Axis::new(axis_range(p.y, chart.log_y), chart.log_y);
        self.draw_in(root, x, y)
    }
}

/// Where the legend box goes.
enum LegendPlace {
    Inside(SeriesLabelPosition),
    Right,
}

/// Legend layout in pixels.
const LEGEND_PAD: i32 = 8;
const LEGEND_SAMPLE: i32 = 30;

impl ChartDrawing<'_> {
    /// Labelled series with something drawn: `(series index, label)`.
    fn legend_entries(&self) -> Vec<(usize, &str)> {
        self.chart
            .series
            .iter()
            .zip(&self.prepared.series)
            .enumerate()
            .filter(|(_, (s, p))| !s.label.is_empty() && !p.runs.is_empty())
            .map(|(i, (s, _))| (i, s.label.as_str()))
            .collect()
    }

    fn draw_in<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, x: Axis, y: Axis) -> Result<(), String> {
        let chart = self.chart;
        let y_floor = y.lo;
        let body = titled(root, &chart.title)?;
        let x_fmt = x.formatter();
        let y_fmt = y.formatter();

        // Legend box size.
        let entries = self.legend_entries();
        let row = (LEGEND_SIZE * 1.35).round() as i32;
        let text_w = max_text_width(root, entries.iter().map(|(_, l)| l.to_string()), LEGEND_SIZE);
        let legend = (!entries.is_empty())
            .then(|| (3 * LEGEND_PAD + LEGEND_SAMPLE + text_w as i32, 2 * LEGEND_PAD + row * entries.len() as i32));

        // The y label area fits the widest tick label; a probe chart gives the plot size.
        let y_ticks = y.key_points(N_TICKS);
        let tick_w = max_text_width(root, y_ticks.iter().map(&y_fmt), TICK_SIZE);
        let y_area = tick_w + 24 + (DESC_SIZE * 1.6) as u32;
        let (pw, ph) = build(&body, x.clone(), y.clone(), y_area, 0)?.plotting_area().dim_in_pixel();
        let place = legend.map(|(w, h)| {
            let frac = (f64::from(w + 12) / f64::from(pw.max(1)), f64::from(h + 12) / f64::from(ph.max(1)));
            self.legend_place(frac)
        });
        let right_extra = match (place.as_ref(), legend) {
            (Some(LegendPlace::Right), Some((w, _))) => w as u32 + 14,
            _ => 0,
        };

        let mut ctx = build(&body, x, y, y_area, right_extra)?;
        ctx.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .axis_desc_style(font(DESC_SIZE))
            .label_style(font(TICK_SIZE))
            .x_label_formatter(&|v| x_fmt(v))
            .y_label_formatter(&|v| y_fmt(v))
            .x_labels(N_TICKS)
            .y_labels(N_TICKS)
            .bold_line_style(RGBColor(222, 222, 222).stroke_width(1))
            .light_line_style(RGBColor(244, 244, 244).stroke_width(1))
            .axis_style(BLACK.stroke_width(1))
            .set_all_tick_mark_size(6)
            .draw()
            .map_err(draw_err)?;

        for s in &self.prepared.series {
            let (line, fill) = (s.color.stroke_width(2), s.color.filled());
            if s.line {
                for run in &s.runs {
                    if s.dashed {
                        ctx.draw_series(DashedLineSeries::new(run.iter().copied(), 9, 6, line)).map_err(draw_err)?;
                    } else {
                        ctx.draw_series(LineSeries::new(run.iter().copied(), line)).map_err(draw_err)?;
                    }
                }
            }
            let floor = y_floor;
            ctx.draw_series(s.bars.iter().map(|&(bx, lo, y, hi)| {
                ErrorBar::new_vertical(bx, if lo.is_finite() { lo } else { floor }, y, hi, s.color.stroke_width(1), 8)
            }))
            .map_err(draw_err)?;
            if let Some(marker) = &s.marker {
                ctx.draw_series(
                    s.runs.iter().flatten().map(|&c| EmptyElement::at(c) + Polygon::new(marker.clone(), fill)),
                )
                .map_err(draw_err)?;
            }
        }

        let plot = ctx.plotting_area().get_pixel_range();
        frame(root, plot.clone())?;
        if self.prepared.x.is_none() {
            no_data(root, plot.clone())?;
        }
        if let (Some(place), Some(size)) = (place, legend) {
            let (xs, ys) = plot;
            let m = 10;
            let top_left = match place {
                LegendPlace::Right => (xs.end + 14, ys.start),
                LegendPlace::Inside(SeriesLabelPosition::UpperLeft) => (xs.start + m, ys.start + m),
                LegendPlace::Inside(SeriesLabelPosition::LowerLeft) => (xs.start + m, ys.end - m - size.1),
                LegendPlace::Inside(SeriesLabelPosition::LowerRight) => (xs.end - m - size.0, ys.end - m - size.1),
                LegendPlace::Inside(_) => (xs.end - m - size.0, ys.start + m),
            };
            self.draw_legend(root, &entries, top_left, size, row)?;
        }
        Ok(())
    }

    /// The first corner (upper right, upper left, lower right, lower left) whose legend-sized
    /// box (`frac` of the plot in each direction) holds no data (points and samples along
    /// lines); `Right` of the plot if every corner has some.
    fn legend_place(&self, frac: (f64, f64)) -> LegendPlace {
        let (chart, p) = (self.chart, &self.prepared);
        if frac.0 > 0.45 || frac.1 > 0.6 {
            return LegendPlace::Right;
        }
        let x = Axis::new(axis_range(p.x, chart.log_x), chart.log_x);
        let y = Axis::new(axis_range(p.y, chart.log_y), chart.log_y);
        let mut occupied = [false; 4]; // UR, UL, LR, LL
        let mut add = |u: f64, v: f64| {
            let (right, left) = (u > 1.0 - frac.0, u < frac.0);
            let (top, bottom) = (v > 1.0 - frac.1, v < frac.1);
            occupied[0] |= top && right;
            occupied[1] |= top && left;
            occupied[2] |= bottom && right;
            occupied[3] |= bottom && left;
        };
        for s in &p.series {
            for run in &s.runs {
                let mut prev: Option<(f64, f64)> = None;
                for &(px, py) in run {
                    let (u, v) = (x.fraction(px), y.fraction(py));
                    add(u, v);
                    if let (true, Some((pu, pv))) = (s.line, prev) {
                        // Sample the segment, so that lines crossing a corner count too.
                        let steps = ((u - pu).hypot(v - pv) * 100.0).ceil().min(400.0) as usize;
                        for k in 1..steps {
                            let t = k as f64 / steps as f64;
                            add(pu + t * (u - pu), pv + t * (v - pv));
                        }
                    }
                    prev = Some((u, v));
                }
            }
        }
        let corners = [
            SeriesLabelPosition::UpperRight,
            SeriesLabelPosition::UpperLeft,
            SeriesLabelPosition::LowerRight,
            SeriesLabelPosition::LowerLeft,
        ];
        match (0..4).find(|&i| !occupied[i]) {
            Some(i) => LegendPlace::Inside(corners[i].clone()),
            None => LegendPlace::Right,
        }
    }

    fn draw_legend<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        entries: &[(usize, &str)],
        (x, y): (i32, i32),
        (w, h): (i32, i32),
        row: i32,
    ) -> Result<(), String> {
        root.draw(&Rectangle::new([(x, y), (x + w, y + h)], WHITE.mix(0.9).filled())).map_err(draw_err)?;
        root.draw(&Rectangle::new([(x, y), (x + w, y + h)], RGBColor(160, 160, 160).stroke_width(1)))
            .map_err(draw_err)?;
        let text = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
        for (k, &(i, label)) in entries.iter().enumerate() {
            let s = &self.prepared.series[i];
            let cy = y + LEGEND_PAD + row * k as i32 + row / 2;
            let x0 = x + LEGEND_PAD;
            if s.line && s.dashed {
                for d in [0, 12, 24] {
                    root.draw(&PathElement::new(vec![(x0 + d, cy), (x0 + d + 7, cy)], s.color.stroke_width(2)))
                        .map_err(draw_err)?;
                }
            } else if s.line {
                root.draw(&PathElement::new(vec![(x0, cy), (x0 + LEGEND_SAMPLE, cy)], s.color.stroke_width(2)))
                    .map_err(draw_err)?;
            }
            if let Some(marker) = &s.marker {
                root.draw(
                    &(EmptyElement::at((x0 + LEGEND_SAMPLE / 2, cy)) + Polygon::new(marker.clone(), s.color.filled())),
                )
                .map_err(draw_err)?;
            }
            root.draw(&Text::new(label.to_string(), (x0 + LEGEND_SAMPLE + LEGEND_PAD, cy), text.clone()))
                .map_err(draw_err)?;
        }
        Ok(())
    }
}

/// The chart builder shared by the probe and the final chart of [`ChartDrawing::draw_in`].
fn build<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x: Axis,
    y: Axis,
    y_area: u32,
    right_extra: u32,
) -> Result<ChartContext<'_, DB, Cartesian2d<Axis, Axis>>, String> {
    ChartBuilder::on(area)
        .margin(12)
        .margin_right(28 + right_extra)
        .x_label_area_size(64)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x, y)
        .map_err(draw_err)
}

/// A linear or base-10 logarithmic axis with its own tick placement.
///
/// plotters' own coordinates are not used because their tick search misbehaves at extreme
/// ranges (its logarithmic one never ends for 1e-300..1e300, its linear one gives a single
/// tick for spans below 2.2e-16); ticks here are `k × step` with a 1-2-5 step, or powers of
/// ten, for any finite range that [`axis_range`] produces.
#[derive(Debug, Clone)]
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    /// An axis over `lo < hi` (both positive when `log`).
    fn new((lo, hi): (f64, f64), log: bool) -> Self {
        Self { lo, hi, log }
    }

    /// Position of `v` along the axis, 0 at `lo` and 1 at `hi`.
    fn fraction(&self, v: f64) -> f64 {
        if self.log {
            let (a, b) = (self.lo.log10(), self.hi.log10());
            (v.log10() - a) / (b - a)
        } else {
            // Halves, so that spans near f64::MAX do not overflow.
            (v / 2.0 - self.lo / 2.0) / (self.hi / 2.0 - self.lo / 2.0)
        }
    }

    /// The tick label formatter: powers of ten on logarithmic axes of three decades or more,
    /// [`format_tick`] otherwise.
    fn formatter(&self) -> impl Fn(&f64) -> String {
        let wide_log = self.log && (self.hi / self.lo).log10() >= 3.0;
        move |v: &f64| {
            if wide_log {
                format_log_tick(*v)
            } else {
                format_tick(*v)
            }
        }
    }

    /// Multiples of `step` inside the axis range.
    fn multiples(&self, step: f64) -> Vec<f64> {
        if step.is_nan() || step <= 0.0 {
            return Vec::new();
        }
        let k0 = (self.lo / step).ceil();
        let k1 = (self.hi / step).floor();
        if !(k0.is_finite() && k1.is_finite()) || k1 - k0 > 1000.0 {
            return Vec::new();
        }
        (0..=(k1 - k0) as i64).map(|i| (k0 + i as f64) * step).collect()
    }

    /// Linear bold ticks for at most about `max` labels, or the minor ticks between them.
    fn linear_ticks(&self, max: usize, minor: bool) -> Vec<f64> {
        let raw = (self.hi / 2.0 - self.lo / 2.0) * 2.0 / max.max(1) as f64;
        let mag = 10f64.powf(raw.log10().floor());
        let (m, step) = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| (m, m * mag))
            .find(|&(_, s)| s >= raw * (1.0 - 1e-9))
            .unwrap_or((10.0, 10.0 * mag));
        if minor {
            self.multiples(step / if m == 2.0 { 4.0 } else { 5.0 })
        } else {
            self.multiples(step)
        }
    }

    /// `m × 10^d` as the nearest double to the decimal number (nicer labels than `powi`).
    fn decimal(m: u32, d: i32) -> f64 {
        format!("{m}e{d}").parse().unwrap_or_else(|_| f64::from(m) * 10f64.powi(d))
    }

    /// Logarithmic ticks: powers of ten (every 1st, 2nd, 5th, 10th, … so that about `max`
    /// fit), with 2 and 5 times them when the range spans at most two decades; minor ticks
    /// at 2…9 times each decade, or at the unlabelled decades.
    fn log_ticks(&self, max: usize, minor: bool) -> Vec<f64> {
        let (a, b) = (self.lo.log10(), self.hi.log10());
        let d0 = (a - 1e-9).ceil() as i32;
        let d1 = (b + 1e-9).floor() as i32;
        let decades = (d1 - d0 + 1).max(0) as usize;
        // Label every 1, 2, 5, 10, 20, 50, … decades, so that at most about `max` fit.
        let every = [1, 2, 5]
            .into_iter()
            .flat_map(|m| (0..3).map(move |e| m * 10i32.pow(e)))
            .filter(|&e| e as usize * max.max(1) >= decades)
            .min()
            .unwrap_or(1000);
        let inside = |v: &f64| *v >= self.lo * (1.0 - 1e-12) && *v <= self.hi * (1.0 + 1e-12);
        let mantissas: &[u32] = match (minor, every, decades) {
            (true, 1, _) => &[2, 3, 4, 5, 6, 7, 8, 9],
            (true, _, _) => &[],
            (false, _, 0..=2) => &[1, 2, 5],
            (false, _, _) => &[1],
        };
        if minor && every > 1 {
            // Unlabelled lines at the skipped decades, unless they would be too dense.
            if decades > 60 {
                return Vec::new();
            }
            return (d0..=d1).filter(|d| d.rem_euclid(every) != 0).map(|d| Self::decimal(1, d)).collect();
        }
        (d0 - 1..=d1)
            .filter(|d| d.rem_euclid(every) == 0)
            .flat_map(|d| mantissas.iter().map(move |&m| Self::decimal(m, d)))
            .filter(inside)
            .collect()
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value);
        let p = f64::from(limit.0) + t * (f64::from(limit.1) - f64::from(limit.0));
        // Far-off (or NaN) positions are pinned instead of overflowing the pixel type.
        if p.is_nan() {
            limit.0
        } else {
            p.clamp(-1e6, 1e6).round() as i32
        }
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        let minor = hint.weight().allow_light_points() && hint.max_num_points() > hint.bold_points();
        let max = hint.bold_points();
        if max == 0 {
            return Vec::new();
        }
        if self.log {
            self.log_ticks(max, minor)
        } else {
            self.linear_ticks(max, minor)
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

// ---------------------------------------------------------------------------------------------
// Scatter maps
// ---------------------------------------------------------------------------------------------

struct ScatterMap<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    colorbar_label: &'a str,
    valid: Vec<((f64, f64), f64)>,
}

/// Width of the colour bar column on the right of a scatter map.
const BAR_COLUMN: u32 = 170;

impl Drawing for ScatterMap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let body = titled(root, self.title)?;
        let (w, _) = body.dim_in_pixel();
        let (map_area, bar_area) = body.split_horizontally(w.saturating_sub(BAR_COLUMN));

        let xb = bounds(self.valid.iter().map(|((x, _), _)| *x));
        let yb = bounds(self.valid.iter().map(|((_, y), _)| *y));
        let vb = bounds(self.valid.iter().map(|(_, v)| *v));
        let (x0, x1) = axis_range(xb, false);
        let (y0, y1) = axis_range(yb, false);

        let build_map = |xr: (f64, f64), yr: (f64, f64)| {
            ChartBuilder::on(&map_area)
                .margin(12)
                .margin_top(6)
                .x_label_area_size(64)
                .y_label_area_size(96)
                .build_cartesian_2d(Axis::new(xr, false), Axis::new(yr, false))
                .map_err(draw_err)
        };
        // Equal scales: widen the range of the axis with fewer units per pixel.
        let (pw, ph) = build_map((0.0, 1.0), (0.0, 1.0))?.plotting_area().dim_in_pixel();
        let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
        let s = ((x1 - x0) / pw).max((y1 - y0) / ph);
        let (cx, cy) = (x0 / 2.0 + x1 / 2.0, y0 / 2.0 + y1 / 2.0);
        let mut ctx = build_map((cx - s * pw / 2.0, cx + s * pw / 2.0), (cy - s * ph / 2.0, cy + s * ph / 2.0))?;
        ctx.configure_mesh()
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .axis_desc_style(font(DESC_SIZE))
            .label_style(font(TICK_SIZE))
            .x_label_formatter(&|v| format_tick(*v))
            .y_label_formatter(&|v| format_tick(*v))
            .x_labels(N_TICKS)
            .y_labels(N_TICKS)
            .disable_mesh()
            .axis_style(BLACK.stroke_width(1))
            .set_all_tick_mark_size(6)
            .draw()
            .map_err(draw_err)?;

        // Colour scale: the data range, widened if all values are equal.
        let (c0, c1) = match vb {
            Some((lo, hi)) if lo < hi && (hi - lo).is_finite() => (lo, hi),
            other => axis_range(other, false),
        };
        if self.valid.is_empty() {
            no_data(root, ctx.plotting_area().get_pixel_range())?;
        } else {
            // Disc radius from the mean spacing of the points over their bounding box.
            let extent = |b: Option<(f64, f64)>| b.map_or(0.0, |(lo, hi)| hi - lo) / s;
            let covered = extent(xb).max(1.0) * extent(yb).max(1.0);
            let spacing = (covered / self.valid.len() as f64).sqrt();
            let r = (0.75 * spacing).clamp(1.5, 7.0).round() as u32;
            ctx.draw_series(
                self.valid.iter().map(|&(p, v)| Circle::new(p, r, viridis_color((v - c0) / (c1 - c0)).filled())),
            )
            .map_err(draw_err)?;
        }
        let plot = ctx.plotting_area().get_pixel_range();
        frame(root, plot.clone())?;

        // Colour bar, as tall as the plot, with ticks on its right and the label beyond.
        const BAR_WIDTH: u32 = 26;
        let c_axis = Axis::new((c0, c1), false);
        let tick_w = max_text_width(root, c_axis.key_points(7).iter().map(|v| format_tick(*v)), TICK_SIZE);
        let label_area = tick_w + 16;
        let (bar_xs, bar_ys) = bar_area.get_pixel_range();
        let mut bar = ChartBuilder::on(&bar_area)
            .margin_left(10)
            .margin_right(BAR_COLUMN.saturating_sub(10 + BAR_WIDTH + label_area))
            .margin_top((plot.1.start - bar_ys.start).max(0) as u32)
            .margin_bottom((bar_ys.end - plot.1.end).max(0) as u32)
            .right_y_label_area_size(label_area)
            .build_cartesian_2d(Axis::new((0.0, 1.0), false), c_axis)
            .map_err(draw_err)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .label_style(font(TICK_SIZE))
            .y_label_formatter(&|v| format_tick(*v))
            .y_labels(7)
            .axis_style(BLACK.stroke_width(1))
            .set_all_tick_mark_size(5)
            .draw()
            .map_err(draw_err)?;
        const BANDS: usize = 256;
        let dv = (c1 - c0) / BANDS as f64;
        bar.draw_series((0..BANDS).map(|i| {
            let lo = c0 + dv * i as f64;
            let color = viridis_color((i as f64 + 0.5) / BANDS as f64);
            Rectangle::new([(0.0, lo), (1.0, lo + dv)], color.filled())
        }))
        .map_err(draw_err)?;
        frame(root, bar.plotting_area().get_pixel_range())?;
        // The label reads bottom to top, like a y axis label.
        let label = font(DESC_SIZE).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Center, VPos::Center));
        let label_x = bar_xs.start + (10 + BAR_WIDTH + label_area) as i32 + (DESC_SIZE * 0.7) as i32;
        let centre = (label_x.min(bar_xs.end - (DESC_SIZE * 0.6) as i32), (plot.1.start + plot.1.end) / 2);
        root.draw(&Text::new(self.colorbar_label.to_string(), centre, label)).map_err(draw_err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_tidy() {
        assert_eq!(format_tick(0.30000000000000004), "0.3");
        assert_eq!(format_tick(-2.0), "\u{2212}2");
        assert_eq!(format_tick(0.0), "0");
        assert_eq!(format_tick(1e-4), "10⁻⁴");
        assert_eq!(format_tick(2.5e6), "2.5×10⁶");
        assert_eq!(format_tick(12345.0), "12345");
        assert_eq!(format_log_tick(0.001), "10⁻³");
        assert_eq!(format_log_tick(1.0), "10⁰");
        assert_eq!(format_tick(f64::NAN), "");
    }

    #[test]
    fn viridis_matches_matplotlib() {
        // matplotlib's viridis at 0, 0.25, 0.5, 0.75, 1.
        let reference = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
        assert_eq!(viridis(f64::NAN), viridis(-1.0));
        for (k, &(r, g, b)) in reference.iter().enumerate() {
            let c = viridis(k as f64 / 4.0);
            for (got, want) in [(c[0], r), (c[1], g), (c[2], b)] {
                assert!((i32::from(got) - want).abs() <= 2, "{k}: {c:?} vs {:?}", (r, g, b));
            }
        }
    }

    #[test]
    fn ranges_are_never_degenerate() {
        for data in [Some((1.0, 1.0)), Some((0.0, 0.0)), Some((-f64::MAX, f64::MAX)), Some((5e-324, 5e-324)), None] {
            let (a, b) = axis_range(data, false);
            assert!(a.is_finite() && b.is_finite() && a < b && (b - a).is_finite(), "{data:?}");
        }
        for data in [Some((1.0, 1.0)), Some((1e-300, 1e300)), Some((2.0, 5.0)), None] {
            let (a, b) = axis_range(data, true);
            assert!(a > 0.0 && b.is_finite() && a < b, "{data:?}");
        }
    }
}
