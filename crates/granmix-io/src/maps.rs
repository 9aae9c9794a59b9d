//! Pictures for process engineers, made without external tools: slices of a cell map (the grid
//! layout of [`crate::vti`]) as SVG with axes in mm, a colour bar and a title, or as PNG rasters;
//! and line charts (mixing index over time, …) as SVG. The colour map is viridis (perceptually
//! uniform, readable in grey scale and by colour-blind readers); empty cells (NaN) are light grey.

use crate::atomic;
use crate::charts::ChartError;
use crate::vti::check_grid;
use crate::vtk::xml_escape;
use std::fmt::Write as _;
use std::path::Path;

/// The normal of a slice plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SliceAxis {
    /// Plane x = const, drawn with y to the right and z up.
    X,
    /// Plane y = const, drawn with x to the right and z up.
    Y,
    /// Plane z = const, drawn with x to the right and y up.
    Z,
}

impl SliceAxis {
    /// (normal, horizontal, vertical) axis indices.
    fn axes(self) -> (usize, usize, usize) {
        match self {
            SliceAxis::X => (0, 1, 2),
            SliceAxis::Y => (1, 0, 2),
            SliceAxis::Z => (2, 0, 1),
        }
    }
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// A scalar cell field on a regular grid, laid out as in [`crate::vti::write_cell_map_vti`]:
/// cell `(ix, iy, iz)` is `values[ix + dims[0] * (iy + dims[1] * iz)]`; NaN is an empty cell.
#[derive(Debug, Clone, Copy)]
pub struct ScalarField<'a> {
    /// Lower corner of the grid [m].
    pub origin: [f64; 3],
    /// Cell size [m].
    pub spacing: [f64; 3],
    /// Number of cells along x, y, z [-].
    pub dims: [usize; 3],
    /// One value per cell, x fastest (NaN: empty cell) [unit of the quantity].
    pub values: &'a [f64],
}

/// Colour of empty (NaN) cells: light grey, which viridis never produces.
pub const EMPTY_COLOUR: [u8; 3] = [211, 211, 211];

/// Width of the white gap between the cells and the colour bar strip in PNG slices [px].
pub const PNG_BAR_GAP: u32 = 4;

/// Width of the colour bar strip on the right of PNG slices [px].
pub const PNG_BAR_WIDTH: u32 = 16;

/// Number of rectangles the colour bar of an SVG slice is drawn with [-].
pub const SVG_BAR_STEPS: usize = 64;

/// Viridis sampled at 17 evenly spaced points (sRGB), interpolated linearly in between.
const VIRIDIS: [[u8; 3]; 17] = [
    [68, 1, 84],
    [72, 24, 106],
    [71, 45, 123],
    [66, 64, 134],
    [59, 82, 139],
    [51, 99, 141],
    [44, 114, 142],
    [38, 130, 142],
    [33, 145, 140],
    [31, 160, 136],
    [40, 174, 128],
    [63, 188, 115],
    [94, 201, 98],
    [132, 212, 75],
    [173, 220, 48],
    [216, 226, 25],
    [253, 231, 37],
];

/// The viridis colour of `t` in [0, 1] (clamped; NaN gives [`EMPTY_COLOUR`]).
pub fn colormap(t: f64) -> [u8; 3] {
    if t.is_nan() {
        return EMPTY_COLOUR;
    }
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    [0, 1, 2].map(|c| (a[c] as f64 + f * (b[c] as f64 - a[c] as f64)).round() as u8)
}

/// The colour of `value` on the scale `range = (min, max)` [unit of the quantity]: values below
/// or above the range get the end colours, NaN gets [`EMPTY_COLOUR`].
pub fn map_colour(value: f64, range: (f64, f64)) -> [u8; 3] {
    if value.is_nan() {
        return EMPTY_COLOUR;
    }
    let t = (value - range.0) / (range.1 - range.0);
    colormap(if t.is_nan() { 0.5 } else { t })
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// One slice of a field: `values[i + nh * j]`, `j = 0` at the bottom.
struct Slice {
    nh: usize,
    nv: usize,
    values: Vec<f64>,
    /// Lower corner and cell size of the plane [mm], (horizontal, vertical).
    start: (f64, f64),
    step: (f64, f64),
    names: (&'static str, &'static str),
    /// Normal axis name, slice cell, cell count and centre coordinate [mm].
    normal: (&'static str, usize, usize, f64),
}

fn slice(field: &ScalarField, axis: SliceAxis, index: usize, range: (f64, f64)) -> Result<Slice, String> {
    let cells = check_grid(field.origin, field.spacing, field.dims)?;
    if field.values.len() != cells {
        return Err(format!(
            "the field has {} values, but dims {:?} have {cells} cells",
            field.values.len(),
            field.dims
        ));
    }
    if !(range.0.is_finite() && range.1.is_finite() && range.0 < range.1 && (range.1 - range.0).is_finite()) {
        return Err(format!("colour range {range:?} must be finite with min < max"));
    }
    let (n, h, v) = axis.axes();
    let d = field.dims;
    if index >= d[n] {
        return Err(format!("slice index {index} is outside the {} cells along {}", d[n], AXIS_NAMES[n]));
    }
    let (nh, nv) = (d[h], d[v]);
    let mut values = Vec::with_capacity(nh * nv);
    let mut c = [0usize; 3];
    c[n] = index;
    for j in 0..nv {
        for i in 0..nh {
            c[h] = i;
            c[v] = j;
            values.push(field.values[c[0] + d[0] * (c[1] + d[1] * c[2])]);
        }
    }
    let mm = |a: usize| (field.origin[a] * 1e3, field.spacing[a] * 1e3);
    Ok(Slice {
        nh,
        nv,
        values,
        start: (mm(h).0, mm(v).0),
        step: (mm(h).1, mm(v).1),
        names: (AXIS_NAMES[h], AXIS_NAMES[v]),
        normal: (AXIS_NAMES[n], index, d[n], mm(n).0 + (index as f64 + 0.5) * mm(n).1),
    })
}

/// Round tick positions (1, 2 or 5 times a power of ten) inside [lo, hi], about `target` of them,
/// and their spacing.
pub(crate) fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let step = nice_step(lo, hi, target);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks =
        (first..=last.min(first.saturating_add(200))).map(|k| if k == 0 { 0.0 } else { k as f64 * step }).collect();
    (ticks, step)
}

fn nice_step(lo: f64, hi: f64, target: usize) -> f64 {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    let step = m * mag;
    if step > 0.0 && step.is_finite() {
        step
    } else {
        1.0
    }
}

/// A tick label: as many decimals as the tick spacing needs, exponent notation for extremes.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    if v != 0.0 && (v.abs() >= 1e6 || step < 1e-4) {
        let s = format!("{v:.2e}");
        return s;
    }
    let decimals = (-step.log10() - 1e-9).ceil().clamp(0.0, 12.0) as usize;
    format!("{v:.decimals$}")
}

pub(crate) fn text(s: &mut String, x: f64, y: f64, size: u32, anchor: &str, extra: &str, content: &str) {
    let _ = writeln!(
        s,
        "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"{size}\" text-anchor=\"{anchor}\"{extra}>{}</text>",
        xml_escape(content)
    );
}

pub(crate) fn svg_open(s: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        s,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" \
         width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\" font-family=\"Helvetica, Arial, sans-serif\" \
         style=\"background:#ffffff\">"
    );
}

/// Writes slice `index` (a cell index along `axis`) of `field` as an SVG picture: one rectangle
/// per cell, coloured by viridis over `range = (min, max)` [unit of the quantity] (values
/// outside get the end colours, empty cells light grey), with true proportions, the in-plane
/// axes in mm (z up in vertical slices), a colour bar with round tick values, and `title`.
pub fn write_slice_svg(
    path: &Path,
    field: &ScalarField,
    axis: SliceAxis,
    index: usize,
    range: (f64, f64),
    title: &str,
) -> Result<(), ChartError> {
    let sl = slice(field, axis, index, range).map_err(|e| ChartError::at(path, e))?;
    let (width_mm, height_mm) = (sl.nh as f64 * sl.step.0, sl.nv as f64 * sl.step.1);
    let scale = (560.0 / width_mm).min(460.0 / height_mm); // [px/mm]
    let (pw, ph) = (width_mm * scale, height_mm * scale);
    let (left, top, bottom) = (80.0, 64.0, 60.0);
    let bar_h = ph.max(160.0);
    let bar_x = left + pw + 28.0;
    let (total_w, total_h) = (bar_x + 20.0 + 90.0, top + bar_h + bottom);
    let mut s = String::with_capacity(sl.values.len() * 90 + 8192);
    svg_open(&mut s, total_w, total_h);
    text(&mut s, total_w / 2.0, 26.0, 17, "middle", " font-weight=\"bold\"", title);
    let (n_name, n_index, n_count, n_mm) = sl.normal;
    text(
        &mut s,
        total_w / 2.0,
        46.0,
        12,
        "middle",
        " fill=\"#444444\"",
        &format!("slice {n_name} = {n_mm:.2} mm (cell {} of {n_count})", n_index + 1),
    );

    // Cells, bottom row first; edges computed from the cell index so that neighbours meet exactly.
    let x_at = |i: usize| left + i as f64 * sl.step.0 * scale;
    let y_at = |j: usize| top + ph - j as f64 * sl.step.1 * scale;
    s.push_str("<g shape-rendering=\"crispEdges\" stroke=\"none\">\n");
    for j in 0..sl.nv {
        for i in 0..sl.nh {
            let (x0, x1, y1, y0) = (x_at(i), x_at(i + 1), y_at(j), y_at(j + 1));
            let _ = writeln!(
                s,
                "<rect x=\"{x0:.3}\" y=\"{y0:.3}\" width=\"{:.3}\" height=\"{:.3}\" fill=\"{}\"/>",
                x1 - x0,
                y1 - y0,
                hex(map_colour(sl.values[i + sl.nh * j], range))
            );
        }
    }
    s.push_str("</g>\n");
    let _ = writeln!(
        s,
        "<path d=\"M{left:.3} {top:.3}H{:.3}V{:.3}H{left:.3}Z\" fill=\"none\" stroke=\"#000000\"/>",
        left + pw,
        top + ph
    );

    // Axes in mm.
    let (h_lo, v_lo) = sl.start;
    let (h_hi, v_hi) = (h_lo + width_mm, v_lo + height_mm);
    let mut ticks = String::new();
    let (hticks, hstep) = nice_ticks(h_lo, h_hi, ((pw / 80.0) as usize).clamp(2, 8));
    for t in hticks {
        let x = left + (t - h_lo) * scale;
        let _ = write!(ticks, "M{x:.3} {:.3}v5", top + ph);
        text(&mut s, x, top + ph + 18.0, 12, "middle", "", &tick_label(t, hstep));
    }
    let (vticks, vstep) = nice_ticks(v_lo, v_hi, ((ph / 60.0) as usize).clamp(2, 8));
    for t in vticks {
        let y = top + ph - (t - v_lo) * scale;
        let _ = write!(ticks, "M{left:.3} {y:.3}h-5");
        text(&mut s, left - 8.0, y + 4.0, 12, "end", "", &tick_label(t, vstep));
    }
    let _ = writeln!(s, "<path d=\"{ticks}\" stroke=\"#000000\" fill=\"none\"/>");
    text(&mut s, left + pw / 2.0, top + ph + 40.0, 13, "middle", "", &format!("{} [mm]", sl.names.0));
    let (lx, ly) = (left - 56.0, top + ph / 2.0);
    text(
        &mut s,
        lx,
        ly,
        13,
        "middle",
        &format!(" transform=\"rotate(-90 {lx:.2} {ly:.2})\""),
        &format!("{} [mm]", sl.names.1),
    );

    // Colour bar, bottom (min) to top (max).
    s.push_str("<g shape-rendering=\"crispEdges\" stroke=\"none\">\n");
    let piece = bar_h / SVG_BAR_STEPS as f64;
    for k in 0..SVG_BAR_STEPS {
        let t = (k as f64 + 0.5) / SVG_BAR_STEPS as f64;
        let y = top + bar_h - (k + 1) as f64 * piece;
        let _ = writeln!(
            s,
            "<rect x=\"{bar_x:.3}\" y=\"{y:.3}\" width=\"20\" height=\"{:.3}\" fill=\"{}\"/>",
            piece + 0.01,
            hex(colormap(t))
        );
    }
    s.push_str("</g>\n");
    let _ = writeln!(s, "<path d=\"M{bar_x:.3} {top:.3}h20v{bar_h:.3}h-20Z\" fill=\"none\" stroke=\"#000000\"/>");
    let (cticks, cstep) = nice_ticks(range.0, range.1, 5);
    let mut marks = String::new();
    for t in cticks {
        let y = top + bar_h - (t - range.0) / (range.1 - range.0) * bar_h;
        let _ = write!(marks, "M{:.3} {y:.3}h5", bar_x + 20.0);
        text(&mut s, bar_x + 28.0, y + 4.0, 12, "start", "", &tick_label(t, cstep));
    }
    let _ = writeln!(s, "<path d=\"{marks}\" stroke=\"#000000\" fill=\"none\"/>");
    // Key for empty cells, below the bar.
    let ey = top + bar_h + 14.0;
    let _ =
        writeln!(s, "<path d=\"M{bar_x:.3} {ey:.3}h20v12h-20Z\" fill=\"{}\" stroke=\"#000000\"/>", hex(EMPTY_COLOUR));
    text(&mut s, bar_x + 28.0, ey + 10.0, 12, "start", "", "empty");
    s.push_str("</svg>\n");
    Ok(atomic::write(path, s)?)
}

/// Writes slice `index` (a cell index along `axis`) of `field` as an RGB PNG: each cell is
/// `pixels_per_cell` × `pixels_per_cell` pixels (non-cubic cells are drawn square), oriented as
/// in [`write_slice_svg`], coloured by viridis over `range = (min, max)` [unit of the quantity],
/// empty cells light grey; on the right a white gap of [`PNG_BAR_GAP`] pixels and a colour bar
/// strip [`PNG_BAR_WIDTH`] pixels wide, min at the bottom, max at the top. No text.
pub fn write_slice_png(
    path: &Path,
    field: &ScalarField,
    axis: SliceAxis,
    index: usize,
    range: (f64, f64),
    pixels_per_cell: u32,
) -> Result<(), ChartError> {
    let err = |e: String| ChartError::at(path, e);
    let sl = slice(field, axis, index, range).map_err(err)?;
    if pixels_per_cell == 0 {
        return Err(err("pixels_per_cell must be at least 1".into()));
    }
    let ppc = pixels_per_cell as u64;
    let plot_w = sl.nh as u64 * ppc;
    let w = plot_w + (PNG_BAR_GAP + PNG_BAR_WIDTH) as u64;
    let h = sl.nv as u64 * ppc;
    if w > u32::MAX as u64 || h > u32::MAX as u64 || w * h > 1 << 28 {
        return Err(err(format!("a {w} x {h} pixel picture is too large; use fewer pixels per cell")));
    }
    let (w32, h32) = (w as u32, h as u32);
    let (w, h, plot_w, ppc) = (w as usize, h as usize, plot_w as usize, ppc as usize);
    let mut rgb = vec![255u8; w * h * 3];
    for r in 0..h {
        let row = &mut rgb[r * w * 3..(r + 1) * w * 3];
        let j = sl.nv - 1 - r / ppc;
        for x in 0..plot_w {
            let c = map_colour(sl.values[x / ppc + sl.nh * j], range);
            row[x * 3..x * 3 + 3].copy_from_slice(&c);
        }
        let c = colormap(1.0 - (r as f64 + 0.5) / h as f64);
        for x in w - PNG_BAR_WIDTH as usize..w {
            row[x * 3..x * 3 + 3].copy_from_slice(&c);
        }
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w32, h32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let png_err = |e: png::EncodingError| ChartError::at(path, format!("PNG encoding failed ({e})"));
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)?;
    }
    Ok(atomic::write(path, bytes)?)
}

/// Line colours: the Okabe–Ito palette (distinct for colour-blind readers), yellow left out.
pub(crate) const PALETTE: [&str; 7] = ["#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000"];
/// Dash patterns, used in turn once the colours are all taken.
pub(crate) const DASHES: [&str; 3] = ["", " stroke-dasharray=\"7 4\"", " stroke-dasharray=\"2 3\""];

/// An axis range that holds `lo..hi`, widened to round tick values; its ticks and their spacing.
pub(crate) fn axis_range(lo: f64, hi: f64) -> ((f64, f64), Vec<f64>, f64) {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - pad, hi + pad)
    };
    let step = nice_step(lo, hi, 5);
    let (first, last) = ((lo / step + 1e-9).floor() as i64, (hi / step - 1e-9).ceil() as i64);
    // The axis ends on ticks.
    let ticks: Vec<f64> = (first..=last.min(first.saturating_add(200))).map(|k| k as f64 * step).collect();
    ((first as f64 * step, last as f64 * step), ticks, step)
}

/// Writes a line chart of `series` `(name, points (x, y))` as SVG, like a paper figure: framed
/// axes with ticks at round numbers, `x_label` and `y_label` (give units, e.g. "time [s]"), a
/// legend with the series names, and `title`. Each series gets its own colour (dashed lines once
/// the colours run out). The y axis spans the data, or exactly 0..1 when every value lies in
/// [0, 1] (fractions, mixing indices). Non-finite points are left out and break the line.
pub fn write_curves_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, &[(f64, f64)])],
) -> Result<(), ChartError> {
    let finite = || series.iter().flat_map(|(_, p)| p.iter()).filter(|(x, y)| x.is_finite() && y.is_finite());
    if finite().next().is_none() {
        return Err(ChartError::at(path, format!("no finite data points in the {} series to draw", series.len())));
    }
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in finite() {
        (x_lo, x_hi, y_lo, y_hi) = (x_lo.min(x), x_hi.max(x), y_lo.min(y), y_hi.max(y));
    }
    if !((x_hi - x_lo).is_finite() && (y_hi - y_lo).is_finite()) {
        return Err(ChartError::at(path, "the data span more than the largest f64; nothing sensible to draw"));
    }
    let (xr, xticks, xstep) = axis_range(x_lo, x_hi);
    let (yr, yticks, ystep) =
        if y_lo >= 0.0 && y_hi <= 1.0 { ((0.0, 1.0), nice_ticks(0.0, 1.0, 5).0, 0.2) } else { axis_range(y_lo, y_hi) };

    let (left, top, pw, ph) = (84.0, 48.0, 520.0, 340.0);
    let longest = series.iter().map(|(n, _)| n.chars().count()).max().unwrap_or(0) as f64;
    let legend_x = left + pw + 24.0;
    let total_w = legend_x + 40.0 + 7.5 * longest + 16.0;
    let total_h = top + ph + 64.0;
    let px = |x: f64| left + (x - xr.0) / (xr.1 - xr.0) * pw;
    let py = |y: f64| top + ph - (y - yr.0) / (yr.1 - yr.0) * ph;

    let mut s = String::with_capacity(8192 + series.iter().map(|(_, p)| p.len() * 20).sum::<usize>());
    svg_open(&mut s, total_w, total_h);
    text(&mut s, left + pw / 2.0, 28.0, 17, "middle", " font-weight=\"bold\"", title);
    // Light grid and ticks at round values.
    let (mut grid, mut marks) = (String::new(), String::new());
    for &t in &xticks {
        let x = px(t);
        let _ = write!(grid, "M{x:.2} {top:.2}v{ph:.2}");
        let _ = write!(marks, "M{x:.2} {:.2}v-6", top + ph);
        text(&mut s, x, top + ph + 18.0, 12, "middle", "", &tick_label(t, xstep));
    }
    for &t in &yticks {
        let y = py(t);
        let _ = write!(grid, "M{left:.2} {y:.2}h{pw:.2}");
        let _ = write!(marks, "M{left:.2} {y:.2}h6");
        text(&mut s, left - 8.0, y + 4.0, 12, "end", "", &tick_label(t, ystep));
    }
    let _ = writeln!(s, "<path d=\"{grid}\" stroke=\"#e6e6e6\" fill=\"none\"/>");
    let _ = writeln!(s, "<path d=\"{marks}\" stroke=\"#000000\" fill=\"none\"/>");
    text(&mut s, left + pw / 2.0, top + ph + 42.0, 13, "middle", "", x_label);
    let (lx, ly) = (left - 60.0, top + ph / 2.0);
    text(&mut s, lx, ly, 13, "middle", &format!(" transform=\"rotate(-90 {lx:.2} {ly:.2})\""), y_label);

    // Curves, clipped to the frame.
    let _ = writeln!(
        s,
        "<defs><clipPath id=\"plot\"><rect x=\"{left}\" y=\"{top}\" width=\"{pw}\" height=\"{ph}\"/></clipPath></defs>"
    );
    s.push_str("<g clip-path=\"url(#plot)\" fill=\"none\" stroke-width=\"1.8\" stroke-linejoin=\"round\">\n");
    for (k, (_, points)) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let dash = DASHES[(k / PALETTE.len()) % DASHES.len()];
        for run in points.split(|(x, y)| !(x.is_finite() && y.is_finite())).filter(|r| !r.is_empty()) {
            if run.len() == 1 {
                let _ = writeln!(
                    s,
                    "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2.5\" fill=\"{colour}\"/>",
                    px(run[0].0),
                    py(run[0].1)
                );
                continue;
            }
            let _ = write!(s, "<polyline stroke=\"{colour}\"{dash} points=\"");
            for &(x, y) in run {
                let _ = write!(s, "{:.2},{:.2} ", px(x), py(y));
            }
            s.push_str("\"/>\n");
        }
    }
    s.push_str("</g>\n");
    let _ = writeln!(s, "<path d=\"M{left} {top}h{pw}v{ph}h-{pw}Z\" fill=\"none\" stroke=\"#000000\"/>");

    // Legend.
    for (k, (name, _)) in series.iter().enumerate() {
        let y = top + 10.0 + 20.0 * k as f64;
        let colour = PALETTE[k % PALETTE.len()];
        let dash = DASHES[(k / PALETTE.len()) % DASHES.len()];
        let _ = writeln!(
            s,
            "<line x1=\"{legend_x:.2}\" y1=\"{y:.2}\" x2=\"{:.2}\" y2=\"{y:.2}\" stroke=\"{colour}\" stroke-width=\"1.8\"{dash}/>",
            legend_x + 30.0
        );
        text(&mut s, legend_x + 38.0, y + 4.0, 12, "start", "", name);
    }
    s.push_str("</svg>\n");
    Ok(atomic::write(path, s)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("granmix-io-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A 4 x 3 x 2 field with value = ix + 10 iy + 100 iz, and cell (1, 2, 0) empty.
    fn field_values() -> Vec<f64> {
        let mut v = Vec::new();
        for iz in 0..2 {
            for iy in 0..3 {
                for ix in 0..4 {
                    v.push(if (ix, iy, iz) == (1, 2, 0) { f64::NAN } else { (ix + 10 * iy + 100 * iz) as f64 });
                }
            }
        }
        v
    }

    fn field(values: &[f64]) -> ScalarField<'_> {
        ScalarField { origin: [-0.02, 0.0, 0.01], spacing: [0.01, 0.005, 0.02], dims: [4, 3, 2], values }
    }

    #[test]
    fn colormap_ends_and_nan() {
        assert_eq!(colormap(0.0), VIRIDIS[0]);
        assert_eq!(colormap(1.0), VIRIDIS[16]);
        assert_eq!(colormap(0.5), VIRIDIS[8]);
        assert_eq!(colormap(-3.0), VIRIDIS[0]);
        assert_eq!(colormap(f64::INFINITY), VIRIDIS[16]);
        assert_eq!(map_colour(f64::NAN, (0.0, 1.0)), EMPTY_COLOUR);
        assert_eq!(map_colour(15.0, (10.0, 20.0)), VIRIDIS[8]);
        // Brightness rises monotonically (viridis is sequential).
        let luma = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        assert!((1..=100).all(|k| luma(colormap(k as f64 / 100.0)) >= luma(colormap((k - 1) as f64 / 100.0))));
    }

    #[test]
    fn ticks_fall_on_round_numbers() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), (vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0], 0.2));
        let (t, step) = nice_ticks(-20.0, 20.0, 4);
        assert_eq!((t, step), (vec![-20.0, -10.0, 0.0, 10.0, 20.0], 10.0));
        assert_eq!(tick_label(0.6000000000000001, 0.2), "0.6");
        assert_eq!(tick_label(-1e-17, 0.5), "0.0");
        assert_eq!(tick_label(25.0, 5.0), "25");
        // Degenerate spans give few ticks, no panic.
        assert!(nice_ticks(1.0, 1.0 + 1e-320, 5).0.len() <= 2);
        assert!(nice_ticks(-1e308, 1e308, 5).0.len() <= 201);
        assert_eq!(axis_range(0.3, 9.7).0, (0.0, 10.0));
        let ((lo, hi), ticks, _) = axis_range(5.0, 5.0);
        assert!(lo < 5.0 && hi > 5.0 && ticks.len() >= 2, "{lo} {hi} {ticks:?}");
    }

    #[test]
    fn svg_slice_has_one_rect_per_cell_plus_the_colour_bar() {
        let dir = temp_dir("svg-slice");
        let values = field_values();
        let f = field(&values);
        for (axis, index, cells, labels) in [
            (SliceAxis::Y, 2, 4 * 2, ("x [mm]", "z [mm]")),
            (SliceAxis::X, 0, 3 * 2, ("y [mm]", "z [mm]")),
            (SliceAxis::Z, 0, 4 * 3, ("x [mm]", "y [mm]")),
        ] {
            let path = dir.join(format!("{axis:?}.svg"));
            write_slice_svg(&path, &f, axis, index, (0.0, 200.0), "Fines & coarse <test>").unwrap();
            let svg = std::fs::read_to_string(&path).unwrap();
            crate::xml::parse(svg.as_bytes()).unwrap();
            assert_eq!(svg.matches("<rect").count(), cells + SVG_BAR_STEPS, "{axis:?}");
            assert!(svg.contains("Fines &amp; coarse &lt;test&gt;"));
            assert!(svg.contains(labels.0) && svg.contains(labels.1), "{axis:?}");
        }
        // Slice z = 0 holds the empty cell (1, 2, 0): one grey rectangle; cell (3, 1, 0) = 13.
        let svg = std::fs::read_to_string(dir.join("Z.svg")).unwrap();
        assert_eq!(svg.matches(&format!("fill=\"{}\"/>", hex(EMPTY_COLOUR))).count(), 1);
        assert!(svg.contains(&format!("fill=\"{}\"", hex(map_colour(13.0, (0.0, 200.0))))));
        // x from -20 to 20 mm: ticks at round millimetres.
        for label in [">-20</text>", ">0</text>", ">20</text>", ">200</text>"] {
            assert!(svg.contains(label), "{label}");
        }
        // Slice y index 2 (centre 12.5 mm) keeps z up: first rect row is the top (iz = 1).
        let svg = std::fs::read_to_string(dir.join("Y.svg")).unwrap();
        assert!(svg.contains("slice y = 12.50 mm (cell 3 of 3)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_slice_has_the_expected_size_and_colours() {
        let dir = temp_dir("png-slice");
        let values = field_values();
        let f = field(&values);
        let path = dir.join("z0.png");
        let ppc = 5;
        let range = (0.0, 200.0);
        write_slice_png(&path, &f, SliceAxis::Z, 0, range, ppc).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(std::fs::read(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let (w, h) = (4 * ppc + PNG_BAR_GAP + PNG_BAR_WIDTH, 3 * ppc);
        assert_eq!((info.width, info.height, info.color_type), (w, h, png::ColorType::Rgb));
        let pixel = |x: u32, y: u32| {
            let k = ((y * w + x) * 3) as usize;
            [buf[k], buf[k + 1], buf[k + 2]]
        };
        // Cell (ix = 3, iy = 1): pixels x 15..20, rows from the top 5..10 (y up).
        assert_eq!(pixel(17, 7), map_colour(13.0, range));
        // Cell (ix = 0, iy = 0) is the bottom left.
        assert_eq!(pixel(0, h - 1), map_colour(0.0, range));
        // The empty cell (1, 2) is at the top, grey.
        assert_eq!(pixel(6, 1), EMPTY_COLOUR);
        // Gap white, bar max at the top, min at the bottom.
        assert_eq!(pixel(4 * ppc + 1, 0), [255, 255, 255]);
        assert_eq!(pixel(w - 1, 0), colormap(1.0 - 0.5 / h as f64));
        assert_eq!(pixel(w - 1, h - 1), colormap(0.5 / h as f64));
        assert!(!dir.join("z0.png.tmp").exists());

        // Vertical slice y = 0: x to the right, z up; cell (2, 0, 1) = 102 at the top.
        write_slice_png(&path, &f, SliceAxis::Y, 0, range, 1).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(std::fs::read(&path).unwrap())).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (4 + PNG_BAR_GAP + PNG_BAR_WIDTH, 2));
        assert_eq!(buf[6..9], map_colour(102.0, range));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_slices_are_refused() {
        let values = field_values();
        let path = std::env::temp_dir().join("granmix-io-never.svg");
        let f = field(&values);
        let e = write_slice_svg(&path, &f, SliceAxis::Z, 2, (0.0, 1.0), "t").unwrap_err();
        assert!(e.reason.contains("slice index 2 is outside the 2 cells along z"), "{e}");
        let e = write_slice_png(&path, &f, SliceAxis::X, 0, (1.0, 1.0), 4).unwrap_err();
        assert!(e.reason.contains("colour range"), "{e}");
        let e = write_slice_png(&path, &f, SliceAxis::X, 0, (0.0, 1.0), 0).unwrap_err();
        assert!(e.reason.contains("pixels_per_cell"), "{e}");
        let short = ScalarField { values: &values[1..], ..f };
        let e = write_slice_svg(&path, &short, SliceAxis::X, 0, (0.0, 1.0), "t").unwrap_err();
        assert!(e.reason.contains("23 values"), "{e}");
        let e = write_curves_svg(&path, "t", "x", "y", &[("a", &[(f64::NAN, 1.0)])]).unwrap_err();
        assert!(e.reason.contains("no finite data"), "{e}");
        let e = write_curves_svg(&path, "t", "x", "y", &[("a", &[(0.0, -1e308), (1.0, 1e308)])]).unwrap_err();
        assert!(e.reason.contains("span"), "{e}");
        assert!(!path.exists());
    }

    #[test]
    fn curves_have_axes_ticks_legend_and_one_line_per_series() {
        let dir = temp_dir("curves");
        let path = dir.join("mix.svg");
        let a: Vec<(f64, f64)> = (0..=20).map(|k| (k as f64 * 0.5, 1.0 - (-0.3 * k as f64).exp())).collect();
        let b: Vec<(f64, f64)> = (0..=20).map(|k| (k as f64 * 0.5, 0.5 * (1.0 - (-0.1 * k as f64).exp()))).collect();
        let gap = [(0.0, 0.2), (1.0, f64::NAN), (2.0, 0.3), (3.0, 0.35)];
        write_curves_svg(
            &path,
            "Mixing index",
            "time [s]",
            "Lacey index [-]",
            &[("400 rpm", &a), ("200 rpm", &b), ("gap", &gap)],
        )
        .unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        crate::xml::parse(svg.as_bytes()).unwrap();
        // Series a and b: one polyline each; the gap series: a lone point and a two-point line.
        assert_eq!(svg.matches("<polyline").count(), 3);
        assert_eq!(svg.matches("<circle").count(), 1);
        assert_eq!(svg.matches("<line ").count(), 3);
        for want in [
            "Mixing index",
            "time [s]",
            "Lacey index [-]",
            "400 rpm",
            "200 rpm",
            ">0.0</text>",
            ">1.0</text>",
            ">0</text>",
            ">10</text>",
        ] {
            assert!(svg.contains(want), "{want}");
        }
        assert!(svg.contains(PALETTE[0]) && svg.contains(PALETTE[1]) && svg.contains(PALETTE[2]));
        // Values outside [0, 1]: the axis follows the data, widened to round numbers.
        let c = [(0.0, -3.0), (1.0, 47.0)];
        write_curves_svg(&path, "t", "x", "y", &[("c", &c)]).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        for (label, present) in
            [(">-10</text>", true), (">0</text>", true), (">50</text>", true), (">60</text>", false)]
        {
            assert_eq!(svg.contains(label), present, "{label}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
