//! Charts for parameter-study reports: line charts (an index against speed, fill level, …, with
//! error bars) and grouped bar charts, written by hand as SVG like the pictures of
//! [`crate::maps`], and rendered to PNG with `resvg` so that a report can embed them where SVG
//! is not shown.
//!
//! Every chart is 900 × 560 SVG user units (it renders 900 px wide), with a bold title, framed
//! axes whose ticks fall on 1-, 2- or 5-times-a-power-of-ten values, the axis labels as given
//! (put the unit in them: `"speed [rpm]"`), a legend on the right naming each series, and the
//! Okabe–Ito colours (distinct for colour-blind readers) together with distinct marker shapes,
//! so that series stay apart in grey-scale prints too. Numbers are written with fixed decimals,
//! so the same chart always gives the same bytes.
//!
//! How text reaches the PNG: the SVG asks for `Helvetica, Arial, sans-serif`; [`svg_to_png`]
//! loads the system fonts once and maps those names and the generic `sans-serif` to the first
//! installed family of a short list (DejaVu Sans first). Without any font the PNG would have no
//! text at all, so [`svg_to_png`] refuses and says which package to install.

use crate::atomic::{self, AtomicWriteError};
use crate::maps::{axis_range, nice_ticks, svg_open, text, tick_label, DASHES, PALETTE};
use crate::vtk::VtkError;
use resvg::{tiny_skia, usvg};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// Width of every chart in SVG user units (px at 100 %) [px].
pub const CHART_WIDTH: f64 = 900.0;

/// Height of every chart in SVG user units [px].
pub const CHART_HEIGHT: f64 = 560.0;

/// Width of the PNG that [`write_chart`] and [`slice_png_from_svg`] render [px].
pub const PNG_WIDTH: u32 = 900;

/// Largest PNG [`svg_to_png`] renders, in pixels (width × height) [-].
pub const MAX_PNG_PIXELS: u64 = 1 << 26;

/// Font families tried in turn for the text of rendered PNGs; if none is installed, the
/// alphabetically first installed family is used.
pub const PREFERRED_FONTS: [&str; 5] = ["DejaVu Sans", "Liberation Sans", "Arial", "Helvetica", "Noto Sans"];

/// One data point of a [`Series`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Position along the x axis [unit of the x label].
    pub x: f64,
    /// Value [unit of the y label]. A non-finite `x` or `y` leaves the point out and breaks the
    /// line.
    pub y: f64,
    /// Half-width of the error bar, drawn from `y - err` to `y + err` with caps (`None`, a
    /// non-finite or a non-positive value: no bar) [unit of the y label].
    pub err: Option<f64>,
}

/// A named sequence of points, drawn in its own colour and marker shape.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Points in drawing order (the line joins them in this order).
    pub points: Vec<Point>,
}

/// A line chart: one line per series with a marker at every point, for studies with a few
/// points per series (index against speed, against fill level, …).
///
/// ```
/// use granmix_io::charts::{LineChart, Point, Series};
///
/// let chart = LineChart {
///     title: "Mixing after 60 s".into(),
///     x_label: "speed [rpm]".into(),
///     y_label: "Lacey index [-]".into(),
///     series: vec![Series {
///         name: "fines".into(),
///         points: vec![
///             Point { x: 100.0, y: 0.62, err: Some(0.04) },
///             Point { x: 250.0, y: 0.81, err: Some(0.03) },
///             Point { x: 400.0, y: 0.88, err: None },
///         ],
///     }],
///     y_range: Some((0.0, 1.0)),
///     x_categories: None,
///     markers_only: false,
/// };
/// let svg = chart.svg();
/// assert!(svg.contains("Mixing after 60 s") && svg.contains("fines"));
/// assert_eq!(svg, chart.svg());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// x axis label, with its unit (`"speed [rpm]"`).
    pub x_label: String,
    /// y axis label, with its unit (`"Lacey index [-]"`).
    pub y_label: String,
    /// The data; an empty list still gives the axes.
    pub series: Vec<Series>,
    /// Fixed y axis `(min, max)` [unit of the y label]; `None`, or a range that is not finite
    /// with min < max: the axis spans the data and error bars with 5 % to spare at each end
    /// and round ticks inside (a single value is first widened by 10 % of it, or ±1 around
    /// zero). The x axis is chosen the same way.
    pub y_range: Option<(f64, f64)>,
    /// Text labels at given x positions `(x, label)` instead of numeric ticks, for discrete
    /// settings such as `"100 rpm"`, …, `"400/100/400"`; the axis then spans the labels and the
    /// data with half a label spacing to spare.
    pub x_categories: Option<Vec<(f64, String)>>,
    /// Markers (and error bars) without connecting lines.
    pub markers_only: bool,
}

/// A grouped bar chart: one slot per category, one bar per group in each slot.
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Title above the plot.
    pub title: String,
    /// y axis label, with its unit.
    pub y_label: String,
    /// Category labels along the x axis, left to right.
    pub categories: Vec<String>,
    /// The groups, each one colour, in legend order.
    pub groups: Vec<BarGroup>,
    /// Fixed y axis `(min, max)` [unit of the y label]; `None` (or an invalid range): the axis
    /// holds zero, the bars and their error bars, widened to round ticks.
    pub y_range: Option<(f64, f64)>,
}

/// One group of bars (one colour) of a [`BarChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct BarGroup {
    /// Legend entry.
    pub name: String,
    /// Per category, in the order of [`BarChart::categories`]: `(mean, ± error)` [unit of the
    /// y label]; `None` or a non-finite mean: no bar, marked "n/a"; a non-finite or
    /// non-positive error: no error bar. Values past the last category are ignored, missing
    /// ones count as `None`.
    pub values: Vec<Option<(f64, f64)>>,
}

/// A chart that could not be rendered or written.
#[derive(Debug)]
pub struct ChartError {
    /// The file concerned, where there is one.
    pub path: Option<PathBuf>,
    /// What went wrong and, where it helps, how to fix it.
    pub reason: String,
}

impl ChartError {
    fn new(reason: impl Into<String>) -> Self {
        Self { path: None, reason: reason.into() }
    }

    pub(crate) fn at(path: &Path, reason: impl Into<String>) -> Self {
        Self { path: Some(path.to_path_buf()), reason: reason.into() }
    }
}

impl From<VtkError> for ChartError {
    fn from(e: VtkError) -> Self {
        Self { path: Some(e.path), reason: e.reason }
    }
}

impl From<AtomicWriteError> for ChartError {
    fn from(e: AtomicWriteError) -> Self {
        Self { path: Some(e.path), reason: format!("cannot write ({})", e.source) }
    }
}

impl std::fmt::Display for ChartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}: {}", p.display(), self.reason),
            None => f.write_str(&self.reason),
        }
    }
}

impl std::error::Error for ChartError {}

// Layout of the 900 x 560 frame [px]: the plot's left edge and top, the space under it (tick
// labels and x label), and the margin on the right.
const LEFT: f64 = 88.0;
const TOP: f64 = 56.0;
const BOTTOM: f64 = 76.0;
const RIGHT: f64 = 14.0;
/// Narrowest plot the legend may leave [px].
const MIN_PLOT_WIDTH: f64 = 420.0;
/// Rough advance of a 13 px DejaVu Sans character, to size the legend [px].
const CHAR_WIDTH: f64 = 7.6;
/// Vertical distance between legend entries [px].
const LEGEND_ROW: f64 = 22.0;
/// Marker radius [px].
const MARKER: f64 = 4.5;
/// Half-width of an error bar cap [px].
const CAP: f64 = 4.0;
/// Coordinates are clamped to this many px around the frame, so that a fixed axis range far
/// from the data still gives short, finite numbers.
const FAR: f64 = 10_000.0;

/// The plot frame and the legend column, sized for the longest legend name.
struct Frame {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
    legend_x: f64,
    /// Legend names, shortened with "…" where they would leave the picture.
    names: Vec<String>,
}

impl Frame {
    fn new(names: &[&str], swatch: f64) -> Self {
        let height = CHART_HEIGHT - TOP - BOTTOM;
        if names.is_empty() {
            let width = CHART_WIDTH - LEFT - RIGHT - 16.0;
            return Self { left: LEFT, top: TOP, width, height, legend_x: LEFT + width, names: Vec::new() };
        }
        let max_legend = CHART_WIDTH - LEFT - MIN_PLOT_WIDTH - 20.0 - RIGHT;
        let max_chars = ((max_legend - swatch - 8.0) / CHAR_WIDTH).floor() as usize;
        let names: Vec<String> = names
            .iter()
            .map(|n| {
                if n.chars().count() <= max_chars {
                    n.to_string()
                } else {
                    n.chars().take(max_chars.saturating_sub(1)).chain(['…']).collect()
                }
            })
            .collect();
        let longest = names.iter().map(|n| n.chars().count()).max().unwrap_or(0) as f64;
        let legend_w = (swatch + 8.0 + CHAR_WIDTH * longest).clamp(100.0, max_legend);
        let width = CHART_WIDTH - LEFT - 20.0 - legend_w - RIGHT;
        Self { left: LEFT, top: TOP, width, height, legend_x: LEFT + width + 20.0, names }
    }

    fn bottom(&self) -> f64 {
        self.top + self.height
    }
}

/// A linear axis: its range and the ticks with their labels.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<(f64, String)>,
}

/// Share of the data span left free at each end of a line chart's automatic axes [-].
const MARGIN: f64 = 0.05;

impl Axis {
    /// The axis from `lo` to `hi` exactly, with round ticks inside.
    fn fixed(lo: f64, hi: f64) -> Self {
        let (ticks, step) = nice_ticks(lo, hi, 6);
        Self { lo, hi, ticks: ticks.into_iter().map(|t| (t, tick_label(t, step))).collect() }
    }

    /// `fixed` if it is a valid range, else `auto`.
    fn fixed_or(fixed: Option<(f64, f64)>, auto: impl FnOnce() -> Self) -> Self {
        match fixed.filter(|&(lo, hi)| valid_range(lo, hi)) {
            Some((lo, hi)) => Self::fixed(lo, hi),
            None => auto(),
        }
    }

    /// An axis that ends on round ticks and holds the data `lo..hi` (`None`: no finite data,
    /// 0..1), for bars, which must start at a tick (zero).
    fn rounded(data: Span) -> Self {
        let (lo, hi) = data.filter(|&(lo, hi)| (hi - lo).is_finite()).unwrap_or((0.0, 1.0));
        let ((lo, hi), ticks, step) = axis_range(lo, hi);
        Self { lo, hi, ticks: ticks.into_iter().map(|t| (t, tick_label(t, step))).collect() }
    }

    /// An axis spanning the data `lo..hi` (`None`: no finite data, 0..1) with a [`MARGIN`] at
    /// each end, so that markers and error bars at the extremes stay off the frame; a single
    /// value is first widened by 10 % of it (±1 around zero).
    fn padded(data: Span) -> Self {
        let (lo, hi) = data.filter(|&(lo, hi)| (hi - lo).is_finite()).unwrap_or((0.0, 1.0));
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            (lo - pad, hi + pad)
        };
        let m = MARGIN * (hi - lo);
        if valid_range(lo - m, hi + m) {
            Self::fixed(lo - m, hi + m)
        } else {
            Self::fixed(lo, hi)
        }
    }

    /// Position of `v` between `a` (at `lo`) and `b` (at `hi`) [px], clamped near the frame.
    fn map(&self, v: f64, a: f64, b: f64) -> f64 {
        let p = a + (v - self.lo) / (self.hi - self.lo) * (b - a);
        p.clamp(a.min(b) - FAR, a.max(b) + FAR)
    }
}

/// The extent `(min, max)` of some values; `None` where none is finite.
type Span = Option<(f64, f64)>;

fn valid_range(lo: f64, hi: f64) -> bool {
    lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite()
}

/// Grows `range` to hold `v` (non-finite values are ignored).
fn extend(range: &mut Span, v: f64) {
    if v.is_finite() {
        *range = Some(match *range {
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
            None => (v, v),
        });
    }
}

fn finite_err(err: Option<f64>) -> Option<f64> {
    err.filter(|e| e.is_finite() && *e > 0.0)
}

/// Colour and dash pattern of series `k`: the palette first, then the palette dashed.
fn style(k: usize) -> (&'static str, &'static str) {
    (PALETTE[k % PALETTE.len()], DASHES[(k / PALETTE.len()) % DASHES.len()])
}

/// Number of marker shapes; series `k` gets shape `(k + k / PALETTE.len()) % MARKERS`, so the
/// colour and shape pair repeats only after `PALETTE.len() * MARKERS` series.
const MARKERS: usize = 7;

fn marker_of(k: usize) -> usize {
    (k + k / PALETTE.len()) % MARKERS
}

/// Appends marker `shape` centred at (x, y) in `colour`.
fn marker(s: &mut String, shape: usize, x: f64, y: f64, colour: &str) {
    let r = MARKER;
    let filled = format!(" fill=\"{colour}\" stroke=\"{colour}\"");
    let open = format!(" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2.2\"");
    let _ = match shape {
        0 => writeln!(s, "<circle class=\"marker\" cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"{r:.2}\"{filled}/>"),
        1 => {
            let a = r * 0.9;
            writeln!(
                s,
                "<path class=\"marker\" d=\"M{:.2} {:.2}h{:.2}v{:.2}h{:.2}Z\"{filled}/>",
                x - a,
                y - a,
                2.0 * a,
                2.0 * a,
                -2.0 * a
            )
        }
        2 | 4 => {
            // Triangle up (2) or down (4), centred on its centroid.
            let d = if shape == 2 { 1.0 } else { -1.0 };
            let (h, w) = (1.25 * r, 1.1 * r);
            writeln!(
                s,
                "<path class=\"marker\" d=\"M{x:.2} {:.2}L{:.2} {:.2}L{:.2} {:.2}Z\"{filled}/>",
                y - d * h,
                x + w,
                y + d * h * 0.6,
                x - w,
                y + d * h * 0.6
            )
        }
        3 => {
            let a = 1.3 * r;
            writeln!(
                s,
                "<path class=\"marker\" d=\"M{x:.2} {:.2}L{:.2} {y:.2}L{x:.2} {:.2}L{:.2} {y:.2}Z\"{filled}/>",
                y - a,
                x + a,
                y + a,
                x - a
            )
        }
        5 => {
            let a = 1.2 * r;
            writeln!(
                s,
                "<path class=\"marker\" d=\"M{:.2} {y:.2}h{:.2}M{x:.2} {:.2}v{:.2}\"{open}/>",
                x - a,
                2.0 * a,
                y - a,
                2.0 * a
            )
        }
        _ => {
            let a = r;
            writeln!(
                s,
                "<path class=\"marker\" d=\"M{:.2} {:.2}l{:.2} {:.2}M{:.2} {:.2}l{:.2} {:.2}\"{open}/>",
                x - a,
                y - a,
                2.0 * a,
                2.0 * a,
                x - a,
                y + a,
                2.0 * a,
                -2.0 * a
            )
        }
    };
}

/// Appends an error bar from `y0` to `y1` at `x` with caps [px].
fn error_bar(s: &mut String, x: f64, y0: f64, y1: f64, colour: &str) {
    let _ = writeln!(
        s,
        "<path class=\"errbar\" d=\"M{x:.2} {y0:.2}V{y1:.2}M{:.2} {y0:.2}h{:.2}M{:.2} {y1:.2}h{:.2}\" \
         stroke=\"{colour}\" stroke-width=\"1.4\" fill=\"none\"/>",
        x - CAP,
        2.0 * CAP,
        x - CAP,
        2.0 * CAP
    );
}

/// Title, frame, y ticks with grid lines, y label, and the clip path `plot` (the frame plus a
/// marker's width, so that points on the frame are drawn whole).
fn draw_frame(s: &mut String, f: &Frame, title: &str, y: &Axis, y_label: &str) {
    svg_open(s, CHART_WIDTH, CHART_HEIGHT);
    let _ = writeln!(s, "<rect width=\"{CHART_WIDTH:.0}\" height=\"{CHART_HEIGHT:.0}\" fill=\"#ffffff\"/>");
    text(s, CHART_WIDTH / 2.0, 32.0, 18, "middle", " font-weight=\"bold\"", title);
    let (mut grid, mut marks) = (String::new(), String::new());
    for (t, label) in &y.ticks {
        let py = y.map(*t, f.bottom(), f.top);
        let _ = write!(grid, "M{:.2} {py:.2}h{:.2}", f.left, f.width);
        let _ = write!(marks, "M{:.2} {py:.2}h6", f.left);
        text(s, f.left - 8.0, py + 4.5, 13, "end", "", label);
    }
    let _ = writeln!(s, "<path d=\"{grid}\" stroke=\"#e6e6e6\" fill=\"none\"/>");
    let _ = writeln!(s, "<path d=\"{marks}\" stroke=\"#000000\" fill=\"none\"/>");
    let (lx, ly) = (f.left - 64.0, f.top + f.height / 2.0);
    text(s, lx, ly, 14, "middle", &format!(" transform=\"rotate(-90 {lx:.2} {ly:.2})\""), y_label);
    let m = MARKER + 3.0;
    let _ = writeln!(
        s,
        "<defs><clipPath id=\"plot\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\"/></clipPath></defs>",
        f.left - m,
        f.top - m,
        f.width + 2.0 * m,
        f.height + 2.0 * m
    );
}

fn close_frame(s: &mut String, f: &Frame) {
    let _ = writeln!(
        s,
        "<path d=\"M{:.2} {:.2}h{:.2}v{:.2}h{:.2}Z\" fill=\"none\" stroke=\"#000000\"/>",
        f.left, f.top, f.width, f.height, -f.width
    );
    s.push_str("</svg>\n");
}

/// Vertical grid lines, tick marks and tick labels along the x axis at `ticks` (position [px],
/// label), and the x label.
fn draw_x_axis(s: &mut String, f: &Frame, ticks: &[(f64, String)], grid_lines: bool, x_label: &str) {
    let (mut grid, mut marks) = (String::new(), String::new());
    for (px, label) in ticks {
        let _ = write!(grid, "M{px:.2} {:.2}v{:.2}", f.top, f.height);
        let _ = write!(marks, "M{px:.2} {:.2}v-6", f.bottom());
        text(s, *px, f.bottom() + 20.0, 13, "middle", "", label);
    }
    if grid_lines && !grid.is_empty() {
        let _ = writeln!(s, "<path d=\"{grid}\" stroke=\"#e6e6e6\" fill=\"none\"/>");
    }
    if !marks.is_empty() {
        let _ = writeln!(s, "<path d=\"{marks}\" stroke=\"#000000\" fill=\"none\"/>");
    }
    if !x_label.is_empty() {
        text(s, f.left + f.width / 2.0, f.bottom() + 50.0, 14, "middle", "", x_label);
    }
}

impl LineChart {
    /// The data extent `(x, y)`, error bars included; `None` where no point is finite.
    fn extent(&self) -> (Span, Span) {
        let (mut xs, mut ys) = (None, None);
        for p in self.series.iter().flat_map(|s| &s.points).filter(|p| p.x.is_finite() && p.y.is_finite()) {
            extend(&mut xs, p.x);
            extend(&mut ys, p.y);
            if let Some(e) = finite_err(p.err) {
                extend(&mut ys, p.y - e);
                extend(&mut ys, p.y + e);
            }
        }
        (xs, ys)
    }

    /// The x axis: numeric ticks, or the categories with half a spacing to spare on each side.
    fn x_axis(&self, data: Span) -> Axis {
        let Some(categories) = &self.x_categories else {
            return Axis::padded(data);
        };
        let mut at: Vec<f64> = categories.iter().map(|(x, _)| *x).filter(|x| x.is_finite()).collect();
        at.sort_by(f64::total_cmp);
        let mut range = data;
        for &x in &at {
            extend(&mut range, x);
        }
        let Some((lo, hi)) = range.filter(|&(lo, hi)| (hi - lo).is_finite()) else {
            return Axis::padded(None);
        };
        let gap = at.windows(2).map(|w| w[1] - w[0]).filter(|g| *g > 0.0).fold(f64::INFINITY, f64::min);
        let pad = if gap.is_finite() {
            0.5 * gap
        } else if hi > lo {
            0.1 * (hi - lo)
        } else if lo != 0.0 {
            0.5 * lo.abs()
        } else {
            0.5
        };
        let ticks = categories.iter().filter(|(x, _)| x.is_finite()).map(|(x, l)| (*x, l.clone())).collect();
        Axis { lo: lo - pad, hi: hi + pad, ticks }
    }

    /// The chart as an SVG document, 900 × 560 user units (see the [module docs](self)).
    pub fn svg(&self) -> String {
        let (xs, ys) = self.extent();
        let x = self.x_axis(xs);
        let y = Axis::fixed_or(self.y_range, || Axis::padded(ys));
        let names: Vec<&str> = self.series.iter().map(|s| s.name.as_str()).collect();
        let f = Frame::new(&names, 34.0);
        let px = |v: f64| x.map(v, f.left, f.left + f.width);
        let py = |v: f64| y.map(v, f.bottom(), f.top);
        let points: usize = self.series.iter().map(|s| s.points.len()).sum();
        let mut s = String::with_capacity(8192 + 200 * points);
        draw_frame(&mut s, &f, &self.title, &y, &self.y_label);
        let x_ticks: Vec<(f64, String)> =
            x.ticks.iter().filter(|(t, _)| (x.lo..=x.hi).contains(t)).map(|(t, l)| (px(*t), l.clone())).collect();
        draw_x_axis(&mut s, &f, &x_ticks, true, &self.x_label);

        s.push_str("<g clip-path=\"url(#plot)\">\n");
        for (k, series) in self.series.iter().enumerate() {
            let (colour, dash) = style(k);
            let _ = writeln!(s, "<g class=\"series\">");
            let finite = |p: &Point| p.x.is_finite() && p.y.is_finite();
            if !self.markers_only {
                for run in series.points.split(|p| !finite(p)).filter(|r| r.len() > 1) {
                    let _ = write!(
                        s,
                        "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" stroke-linejoin=\"round\"{dash} points=\""
                    );
                    for (i, p) in run.iter().enumerate() {
                        let sep = if i == 0 { "" } else { " " };
                        let _ = write!(s, "{sep}{:.2},{:.2}", px(p.x), py(p.y));
                    }
                    s.push_str("\"/>\n");
                }
            }
            for p in series.points.iter().filter(|p| finite(p)) {
                if let Some(e) = finite_err(p.err) {
                    error_bar(&mut s, px(p.x), py(p.y - e), py(p.y + e), colour);
                }
            }
            for p in series.points.iter().filter(|p| finite(p)) {
                marker(&mut s, marker_of(k), px(p.x), py(p.y), colour);
            }
            s.push_str("</g>\n");
        }
        s.push_str("</g>\n");

        for (k, name) in f.names.iter().enumerate() {
            let (colour, dash) = style(k);
            let ly = f.top + 12.0 + LEGEND_ROW * k as f64;
            if !self.markers_only {
                let _ = writeln!(
                    s,
                    "<line x1=\"{:.2}\" y1=\"{ly:.2}\" x2=\"{:.2}\" y2=\"{ly:.2}\" stroke=\"{colour}\" stroke-width=\"2\"{dash}/>",
                    f.legend_x,
                    f.legend_x + 28.0
                );
            }
            marker(&mut s, marker_of(k), f.legend_x + 14.0, ly, colour);
            text(&mut s, f.legend_x + 36.0, ly + 4.5, 13, "start", "", name);
        }
        close_frame(&mut s, &f);
        s
    }
}

impl BarChart {
    /// The bar of group `g` in category `c`, if it has a finite mean.
    fn bar(&self, g: usize, c: usize) -> Option<(f64, Option<f64>)> {
        let (mean, err) = self.groups[g].values.get(c).copied().flatten()?;
        mean.is_finite().then_some((mean, finite_err(Some(err))))
    }

    /// The chart as an SVG document, 900 × 560 user units (see the [module docs](self)).
    pub fn svg(&self) -> String {
        let (nc, ng) = (self.categories.len(), self.groups.len());
        let mut range = None;
        for g in 0..ng {
            for (mean, err) in (0..nc).filter_map(|c| self.bar(g, c)) {
                extend(&mut range, mean);
                if let Some(e) = err {
                    extend(&mut range, mean - e);
                    extend(&mut range, mean + e);
                }
            }
        }
        // Bars grow from zero, so the automatic axis holds it; all-zero data get 0..1.
        let range = match range {
            Some((lo, hi)) if lo == 0.0 && hi == 0.0 => Some((0.0, 1.0)),
            Some((lo, hi)) => Some((lo.min(0.0), hi.max(0.0))),
            None => None,
        };
        let y = Axis::fixed_or(self.y_range, || Axis::rounded(range));
        let names: Vec<&str> = self.groups.iter().map(|g| g.name.as_str()).collect();
        let f = Frame::new(&names, 22.0);
        let py = |v: f64| y.map(v, f.bottom(), f.top);
        let base = py(0.0_f64.clamp(y.lo, y.hi));
        let slot = f.width / nc.max(1) as f64;
        let bar_w = 0.8 * slot / ng.max(1) as f64;
        let bar_x = |c: usize, g: usize| f.left + slot * c as f64 + 0.1 * slot + bar_w * g as f64;

        let mut s = String::with_capacity(8192 + 400 * nc * ng);
        draw_frame(&mut s, &f, &self.title, &y, &self.y_label);
        let x_ticks: Vec<(f64, String)> =
            self.categories.iter().enumerate().map(|(c, l)| (f.left + slot * (c as f64 + 0.5), l.clone())).collect();
        draw_x_axis(&mut s, &f, &x_ticks, false, "");

        s.push_str("<g clip-path=\"url(#plot)\">\n");
        for g in 0..ng {
            let (colour, _) = style(g);
            for c in 0..nc {
                let x0 = bar_x(c, g);
                let Some((mean, err)) = self.bar(g, c) else {
                    text(&mut s, x0 + bar_w / 2.0, base - 5.0, 10, "middle", " fill=\"#777777\"", "n/a");
                    continue;
                };
                let top = py(mean);
                let _ = writeln!(
                    s,
                    "<rect class=\"bar\" x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{colour}\"/>",
                    x0 + 1.0,
                    top.min(base),
                    (bar_w - 2.0).max(1.0),
                    (top - base).abs()
                );
                if let Some(e) = err {
                    error_bar(&mut s, x0 + bar_w / 2.0, py(mean - e), py(mean + e), "#000000");
                }
            }
        }
        s.push_str("</g>\n");
        if y.lo < 0.0 && y.hi > 0.0 {
            let _ = writeln!(s, "<path d=\"M{:.2} {base:.2}h{:.2}\" stroke=\"#000000\"/>", f.left, f.width);
        }

        for (g, name) in f.names.iter().enumerate() {
            let (colour, _) = style(g);
            let ly = f.top + 12.0 + LEGEND_ROW * g as f64;
            let _ = writeln!(
                s,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"14\" height=\"14\" fill=\"{colour}\"/>",
                f.legend_x,
                ly - 7.0
            );
            text(&mut s, f.legend_x + 22.0, ly + 4.5, 13, "start", "", name);
        }
        close_frame(&mut s, &f);
        s
    }
}

/// The system fonts and the family that stands in for `sans-serif`, loaded once per process;
/// `None` when no font is installed.
fn fonts() -> Option<&'static (Arc<usvg::fontdb::Database>, String)> {
    static FONTS: OnceLock<Option<(Arc<usvg::fontdb::Database>, String)>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = usvg::fontdb::Database::new();
            db.load_system_fonts();
            with_sans_serif(db)
        })
        .as_ref()
}

/// `db` with its `sans-serif` family set to the first of [`PREFERRED_FONTS`] it holds (else its
/// alphabetically first family), and that family; `None` for a database without fonts.
fn with_sans_serif(mut db: usvg::fontdb::Database) -> Option<(Arc<usvg::fontdb::Database>, String)> {
    let mut families: Vec<&str> =
        db.faces().flat_map(|face| face.families.iter().map(|(name, _)| name.as_str())).collect();
    families.sort_unstable();
    families.dedup();
    let family = PREFERRED_FONTS
        .iter()
        .copied()
        .find(|f| families.binary_search(f).is_ok())
        .or_else(|| families.first().copied())?
        .to_string();
    // The charts ask for Helvetica or Arial, which most Linux systems lack; resvg then falls
    // back to the generic family, so that is the one that must name an installed font.
    db.set_sans_serif_family(family.clone());
    Some((Arc::new(db), family))
}

fn no_fonts() -> ChartError {
    ChartError::new(
        "no fonts found on this system, so the text of the picture (title, ticks, labels, legend) would be \
         missing from the PNG; install one, e.g. `apt-get install fonts-dejavu-core`",
    )
}

/// Renders `svg` to PNG bytes `width_px` pixels wide (height in proportion to the SVG's size)
/// on a white background, with the system fonts (see the [module docs](self)).
///
/// Fails if no font is installed (the text would be missing; `apt-get install
/// fonts-dejavu-core` fixes it), if the SVG cannot be parsed, or if the picture would be
/// empty or larger than [`MAX_PNG_PIXELS`].
pub fn svg_to_png(svg: &str, width_px: u32) -> Result<Vec<u8>, ChartError> {
    let (db, family) = fonts().ok_or_else(no_fonts)?;
    let options = usvg::Options { fontdb: Arc::clone(db), font_family: family.clone(), ..usvg::Options::default() };
    let tree =
        usvg::Tree::from_str(svg, &options).map_err(|e| ChartError::new(format!("the SVG could not be read ({e})")))?;
    let size = tree.size();
    let (w, h) = (size.width() as f64, size.height() as f64);
    let height_px = (h * width_px as f64 / w).round();
    if width_px == 0 || height_px.is_nan() || height_px < 1.0 || width_px as f64 * height_px > MAX_PNG_PIXELS as f64 {
        return Err(ChartError::new(format!(
            "a {width_px} px wide rendering of a {w} x {h} SVG is empty or larger than {MAX_PNG_PIXELS} pixels"
        )));
    }
    let mut pixmap = tiny_skia::Pixmap::new(width_px, height_px as u32)
        .ok_or_else(|| ChartError::new(format!("cannot allocate a {width_px} x {height_px} pixel picture")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let scale = (width_px as f64 / w) as f32;
    resvg::render(&tree, tiny_skia::Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| ChartError::new(format!("PNG encoding failed ({e})")))
}

/// `stem` with `ext` appended (`runs/mix.v2` + `svg` = `runs/mix.v2.svg`, whatever dots the
/// stem holds).
fn with_suffix(stem: &Path, ext: &str) -> PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push(".");
    name.push(ext);
    PathBuf::from(name)
}

/// Writes `svg` as `stem.svg` and its [`PNG_WIDTH`] px wide rendering as `stem.png`, each
/// atomically, and returns both paths `(svg, png)`. The PNG is rendered first, so a chart that
/// cannot be rendered leaves no file behind.
pub fn write_chart(stem: &Path, svg: &str) -> Result<(PathBuf, PathBuf), ChartError> {
    let (svg_path, png_path) = (with_suffix(stem, "svg"), with_suffix(stem, "png"));
    let png = svg_to_png(svg, PNG_WIDTH).map_err(|e| ChartError::at(&png_path, e.reason))?;
    atomic::write(&svg_path, svg)?;
    atomic::write(&png_path, png)?;
    Ok((svg_path, png_path))
}

/// Renders an SVG picture written by [`crate::maps::write_slice_svg`] (or any SVG) to
/// `png_path`, [`PNG_WIDTH`] px wide, written atomically: a slice with its axes, colour bar and
/// title, where [`crate::maps::write_slice_png`] gives the bare cells.
pub fn slice_png_from_svg(svg_path: &Path, png_path: &Path) -> Result<(), ChartError> {
    let svg = std::fs::read_to_string(svg_path).map_err(|e| ChartError::at(svg_path, format!("cannot read ({e})")))?;
    let png = svg_to_png(&svg, PNG_WIDTH).map_err(|e| ChartError::at(svg_path, e.reason))?;
    atomic::write(png_path, png)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granmix-io-charts-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn p(x: f64, y: f64, err: Option<f64>) -> Point {
        Point { x, y, err }
    }

    /// Two series over three speeds; five of the six points carry error bars.
    fn study() -> LineChart {
        LineChart {
            title: "Lacey index after 60 s & <fill 40 %>".into(),
            x_label: "speed [rpm]".into(),
            y_label: "Lacey index [-]".into(),
            series: vec![
                Series {
                    name: "fines 50 µm".into(),
                    points: vec![p(100.0, 0.55, Some(0.05)), p(250.0, 0.78, Some(0.04)), p(400.0, 0.86, Some(0.03))],
                },
                Series {
                    name: "coarse 200 µm".into(),
                    points: vec![p(100.0, 0.41, Some(0.06)), p(250.0, 0.63, None), p(400.0, 0.74, Some(0.05))],
                },
            ],
            y_range: Some((0.0, 1.0)),
            x_categories: None,
            markers_only: false,
        }
    }

    fn bars() -> BarChart {
        BarChart {
            title: "Mixing time".into(),
            y_label: "t_mix [s]".into(),
            categories: vec!["100 rpm".into(), "250 rpm".into(), "400 rpm".into(), "400/100/400".into()],
            groups: vec![
                BarGroup {
                    name: "40 % fill".into(),
                    values: vec![Some((42.0, 3.0)), Some((25.0, 2.0)), Some((18.0, 1.5)), Some((21.0, 2.5))],
                },
                BarGroup { name: "60 % fill".into(), values: vec![Some((55.0, 4.0)), None, Some((24.0, 0.0))] },
            ],
            y_range: None,
        }
    }

    fn decode(png_bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes)).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn line_chart_has_title_legend_ticks_and_one_path_per_error_bar() {
        let svg = study().svg();
        crate::xml::parse(svg.as_bytes()).unwrap();
        assert!(svg.contains("viewBox=\"0 0 900 560\""));
        for want in [
            "Lacey index after 60 s &amp; &lt;fill 40 %&gt;",
            "speed [rpm]",
            "Lacey index [-]",
            ">fines 50 µm</text>",
            ">coarse 200 µm</text>",
            ">0.0</text>",
            ">0.2</text>",
            ">1.0</text>",
            ">100</text>",
            ">250</text>",
            ">400</text>",
        ] {
            assert!(svg.contains(want), "{want}");
        }
        assert_eq!(svg.matches("class=\"errbar\"").count(), 5);
        assert_eq!(svg.matches("<polyline").count(), 2);
        // Six data markers and two in the legend, in two colours and two shapes.
        assert_eq!(svg.matches("class=\"marker\"").count(), 8);
        assert_eq!(svg.matches("<circle class=\"marker\"").count(), 4);
        assert!(svg.contains(PALETTE[0]) && svg.contains(PALETTE[1]));
        // The error bar of (100, 0.55 ± 0.05) spans 0.5..0.6 of the 0..1 axis, with 8 px caps.
        let (bottom, height) = (CHART_HEIGHT - BOTTOM, CHART_HEIGHT - TOP - BOTTOM);
        let (y0, y1) = (bottom - 0.5 * height, bottom - 0.6 * height);
        assert!(svg.contains(&format!("V{y1:.2}M")) && svg.contains(&format!(" {y0:.2}h8.00M")), "{svg}");

        let markers = LineChart { markers_only: true, ..study() };
        let svg = markers.svg();
        assert_eq!(svg.matches("<polyline").count(), 0);
        assert_eq!(svg.matches("class=\"errbar\"").count(), 5);
        assert_eq!(svg.matches("<line ").count(), 0);
    }

    #[test]
    fn line_chart_svg_is_byte_stable() {
        let chart = study();
        let (a, b) = (chart.svg(), chart.svg());
        assert_eq!(a, b);
        assert_eq!(a, study().svg());
        assert_eq!(bars().svg(), bars().svg());
    }

    #[test]
    fn nan_points_are_skipped_and_break_the_line() {
        let chart = LineChart {
            series: vec![Series {
                name: "gappy".into(),
                points: vec![
                    p(0.0, 0.1, None),
                    p(1.0, 0.2, Some(0.05)),
                    p(2.0, f64::NAN, Some(0.05)),
                    p(f64::NAN, 0.4, None),
                    p(4.0, 0.5, Some(f64::NAN)),
                    p(5.0, 0.6, None),
                    p(6.0, f64::INFINITY, None),
                    p(7.0, 0.8, None),
                ],
            }],
            y_range: None,
            ..study()
        };
        let svg = chart.svg();
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        // Runs (0, 1), (4, 5) and the lone point 7: two lines, five data markers, one error bar.
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("class=\"marker\"").count(), 5 + 1);
        assert_eq!(svg.matches("class=\"errbar\"").count(), 1);
        // The axis follows the finite data: x 0..7 and y 0.1..0.8.
        assert!(svg.contains(">7</text>") || svg.contains(">8</text>"));
        assert!(!svg.contains(">10</text>"));
    }

    #[test]
    fn bar_chart_leaves_missing_values_out() {
        let svg = bars().svg();
        crate::xml::parse(svg.as_bytes()).unwrap();
        // Four bars of the first group, two of the second (one None, one past its values).
        assert_eq!(svg.matches("class=\"bar\"").count(), 6);
        assert_eq!(svg.matches(">n/a</text>").count(), 2);
        // Error bars where the error is positive: 4 + 1 (55 ± 4); 24 ± 0 gets none.
        assert_eq!(svg.matches("class=\"errbar\"").count(), 5);
        for want in ["Mixing time", "t_mix [s]", ">100 rpm</text>", ">400/100/400</text>", "40 % fill", "60 % fill"] {
            assert!(svg.contains(want), "{want}");
        }
        // The axis starts at zero and holds 55 + 4.
        assert!(svg.contains(">0</text>") && svg.contains(">60</text>"), "{svg}");
        assert!(!svg.contains(">-10</text>"));
    }

    #[test]
    fn empty_charts_still_have_axes() {
        let line = LineChart { series: Vec::new(), y_range: None, ..study() };
        let svg = line.svg();
        crate::xml::parse(svg.as_bytes()).unwrap();
        assert!(svg.contains(">0.0</text>") && svg.contains(">1.0</text>") && svg.contains("speed [rpm]"));
        assert_eq!(svg.matches("class=\"marker\"").count(), 0);
        let empty_series = LineChart {
            series: vec![Series { name: "none yet".into(), points: vec![p(f64::NAN, 1.0, None)] }],
            ..line.clone()
        };
        assert!(empty_series.svg().contains(">none yet</text>"));
        let categories_only = LineChart { x_categories: Some(vec![(1.0, "a".into())]), ..line };
        assert!(categories_only.svg().contains(">a</text>"));
        let bars = BarChart { categories: Vec::new(), groups: Vec::new(), ..bars() };
        let svg = bars.svg();
        crate::xml::parse(svg.as_bytes()).unwrap();
        assert!(svg.contains(">0.0</text>") && svg.contains(">1.0</text>") && svg.contains("t_mix [s]"));
        let unrendered = BarChart {
            groups: vec![BarGroup { name: "g".into(), values: vec![None, Some((f64::NAN, 1.0))] }],
            categories: vec!["x".into(), "y".into()],
            ..bars
        };
        assert_eq!(unrendered.svg().matches(">n/a</text>").count(), 2);
    }

    #[test]
    fn equal_values_get_a_non_degenerate_range() {
        for v in [0.5, 0.0, -3.0, 1e-9, 2.5e7] {
            let chart = LineChart {
                series: vec![Series { name: "flat".into(), points: (0..4).map(|k| p(k as f64, v, None)).collect() }],
                y_range: None,
                ..study()
            };
            let (_, ys) = chart.extent();
            let y = Axis::fixed_or(chart.y_range, || Axis::padded(ys));
            assert!(y.lo < v && v < y.hi, "{v}: {y:?}");
            assert!(y.ticks.len() >= 3, "{v}: {y:?}");
            let labels: std::collections::BTreeSet<&str> = y.ticks.iter().map(|(_, l)| l.as_str()).collect();
            assert_eq!(labels.len(), y.ticks.len(), "{v}: tick labels repeat {y:?}");
            chart.svg();
        }
        let y = Axis::padded(Some((0.5, 0.5)));
        assert!(y.ticks.iter().any(|(_, l)| l == "0.50"), "{y:?}");
        // An invalid fixed range falls back to the data.
        let data = Some((2.0, 3.0));
        assert_eq!(Axis::fixed_or(Some((1.0, 1.0)), || Axis::padded(data)), Axis::padded(data));
        assert_eq!(Axis::fixed_or(Some((0.0, f64::NAN)), || Axis::padded(data)), Axis::padded(data));
        assert_eq!(Axis::fixed_or(Some((0.0, 4.0)), || Axis::padded(data)), Axis::fixed(0.0, 4.0));
        let bars = BarChart {
            groups: vec![BarGroup { name: "zero".into(), values: vec![Some((0.0, 0.0)); 2] }],
            categories: vec!["a".into(), "b".into()],
            ..bars()
        };
        let svg = bars.svg();
        assert!(svg.contains(">0.0</text>") && svg.contains(">1.0</text>"), "{svg}");
    }

    #[test]
    fn x_categories_replace_numeric_ticks() {
        let labels = ["100 rpm", "250 rpm", "400 rpm", "400/100/400"];
        let chart = LineChart {
            x_categories: Some(labels.iter().enumerate().map(|(k, l)| (k as f64, l.to_string())).collect()),
            series: vec![Series {
                name: "Lacey".into(),
                points: (0..4).map(|k| p(k as f64, 0.5 + 0.1 * k as f64, Some(0.02))).collect(),
            }],
            ..study()
        };
        let svg = chart.svg();
        for l in labels {
            assert!(svg.contains(&format!(">{l}</text>")), "{l}");
        }
        // No numeric x tick labels; half a spacing to spare on both sides.
        assert!(!svg.contains(">0</text>") && !svg.contains(">3</text>"));
        let x = chart.x_axis(chart.extent().0);
        assert_eq!((x.lo, x.hi), (-0.5, 3.5));
    }

    #[test]
    fn long_legend_names_are_shortened_inside_the_picture() {
        let name = "a".repeat(200);
        let chart = LineChart { series: vec![Series { name, points: vec![p(0.0, 1.0, None)] }], ..study() };
        let f = Frame::new(&[chart.series[0].name.as_str()], 34.0);
        assert!(f.width >= MIN_PLOT_WIDTH);
        let shown = f.names[0].chars().count() as f64;
        assert!(f.legend_x + 36.0 + shown * CHAR_WIDTH <= CHART_WIDTH, "{shown}");
        assert!(f.names[0].ends_with('…'));
        assert!(chart.svg().contains(&f.names[0]));
    }

    #[test]
    fn png_is_900_px_wide_with_text_in_the_title_band() {
        let png_bytes = svg_to_png(&study().svg(), PNG_WIDTH).unwrap();
        let (info, buf) = decode(&png_bytes);
        assert_eq!((info.width, info.height), (900, 560));
        assert_eq!(info.color_type, png::ColorType::Rgba);
        let px = |x: u32, y: u32| {
            let k = ((y * info.width + x) * 4) as usize;
            [buf[k], buf[k + 1], buf[k + 2], buf[k + 3]]
        };
        assert!((0..info.height).any(|y| px(450, y) != px(0, 0)), "a single colour");
        assert_eq!(px(2, 2), [255, 255, 255, 255], "white background");
        // The title (18 px bold, baseline at y = 32) is dark text between y = 14 and 36; the
        // band above it is empty.
        let dark_in = |ys: std::ops::Range<u32>| {
            ys.flat_map(|y| (150..750).map(move |x| (x, y)))
                .filter(|&(x, y)| px(x, y)[..3].iter().map(|&c| c as u32).sum::<u32>() < 200)
                .count()
        };
        assert!(dark_in(14..37) > 200, "title text missing: {} dark pixels", dark_in(14..37));
        assert_eq!(dark_in(0..8), 0);
        // Half the width gives half the height.
        let (small, _) = decode(&svg_to_png(&bars().svg(), 450).unwrap());
        assert_eq!((small.width, small.height), (450, 280));
    }

    #[test]
    fn bad_renderings_are_refused_with_a_reason() {
        let e = svg_to_png("<svg", PNG_WIDTH).unwrap_err();
        assert!(e.reason.contains("SVG could not be read"), "{e}");
        assert!(e.path.is_none());
        let e = svg_to_png(&study().svg(), 0).unwrap_err();
        assert!(e.reason.contains("empty or larger"), "{e}");
        let e = svg_to_png(&study().svg(), 100_000).unwrap_err();
        assert!(e.reason.contains("empty or larger"), "{e}");
        // Without fonts the text would silently vanish, so the caller is told what to install.
        assert!(with_sans_serif(usvg::fontdb::Database::new()).is_none());
        assert!(no_fonts().to_string().contains("apt-get install fonts-dejavu-core"));
        assert!(no_fonts().to_string().contains("text"));
        let mut db = usvg::fontdb::Database::new();
        db.load_system_fonts();
        let (_, family) = with_sans_serif(db).expect("the tests need a font: apt-get install fonts-dejavu-core");
        assert_eq!(fonts().unwrap().1, family);
    }

    #[test]
    fn write_chart_writes_svg_and_png() {
        let dir = temp_dir("write");
        let svg = study().svg();
        let (svg_path, png_path) = write_chart(&dir.join("lacey.v2"), &svg).unwrap();
        assert_eq!((svg_path.clone(), png_path.clone()), (dir.join("lacey.v2.svg"), dir.join("lacey.v2.png")));
        assert_eq!(std::fs::read_to_string(&svg_path).unwrap(), svg);
        assert_eq!(decode(&std::fs::read(&png_path).unwrap()).0.width, PNG_WIDTH);
        assert!(!dir.join("lacey.v2.png.tmp").exists());
        // Unrenderable: nothing written, the PNG named.
        let e = write_chart(&dir.join("bad"), "not svg").unwrap_err();
        assert_eq!(e.path.as_deref(), Some(dir.join("bad.png").as_path()));
        assert!(!dir.join("bad.svg").exists());
        // A missing folder: the error names the file.
        let e = write_chart(&dir.join("no/such/dir/x"), &svg).unwrap_err();
        assert!(e.to_string().contains("no/such/dir/x.svg") && e.reason.contains("cannot write"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn slice_png_from_svg_renders_the_slice_picture() {
        use crate::maps::{write_slice_svg, ScalarField, SliceAxis};
        let dir = temp_dir("slice");
        let values: Vec<f64> = (0..24).map(|k| k as f64 / 23.0).collect();
        let field = ScalarField { origin: [0.0; 3], spacing: [0.01; 3], dims: [4, 3, 2], values: &values };
        let (svg_path, png_path) = (dir.join("slice.svg"), dir.join("slice.png"));
        write_slice_svg(&svg_path, &field, SliceAxis::Y, 1, (0.0, 1.0), "Mixing index").unwrap();
        slice_png_from_svg(&svg_path, &png_path).unwrap();
        let (info, buf) = decode(&std::fs::read(&png_path).unwrap());
        assert_eq!(info.width, PNG_WIDTH);
        assert!(info.height > 100);
        // Viridis cells and dark text are both there.
        assert!(buf.chunks(4).any(|c| c[0] < 90 && c[1] < 40 && c[2] > 70));
        assert!(buf.chunks(4).any(|c| c[..3].iter().all(|&v| v < 40)));
        let e = slice_png_from_svg(&dir.join("missing.svg"), &png_path).unwrap_err();
        assert!(e.to_string().contains("missing.svg") && e.reason.contains("cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
