//! SVG plots of result series: [`LinePlot`] (response curves, time histories, bifurcation
//! scatter), [`BarChart`] (harmonic amplitudes per variant) and [`Panels`] (stacked line plots).
//!
//! Everything is drawn with plotters' SVG backend into a string, then written with `std::fs`,
//! so I/O errors are reported with the file path and a failed plot leaves no half-written file.
//! Without plotters' `ttf` feature its "naive" font module only estimates text extents
//! (0.7 em per character, used here to size the tick-label margin); the SVG backend writes the
//! strings as `<text>` elements, so all text is present in the file and drawn by the viewer.
//!
//! Numerical choices:
//! * Coordinates are mapped in "plot space": the value itself on a linear axis, `log10(value)` on
//!   a log axis. Points with a non-finite coordinate (or a non-positive one on a log axis) are
//!   gaps: lines are not drawn across them; this is how non-converged speed points are shown.
//! * Automatic ranges add 5 % of the data span on each side. A span below 1e-12 of the
//!   magnitude (constant data, within ~1e4 ulp) is widened to ±5 % of the value (±1 around zero,
//!   ±0.5 decade on a log axis) so that no axis has zero width.
//! * Ticks are computed here (1-2-5 steps on linear axes, decades with 2..9 minor lines on log
//!   axes) and given to plotters as fixed key points, so labels never repeat because of too few
//!   printed digits and every axis type uses one code path.
//! * Every line segment is clipped to the plot rectangle (Liang-Barsky) and markers outside it
//!   are dropped before they reach plotters, whose integer pixel mapping would overflow for
//!   points far outside a fixed axis range. Markers falling on an already drawn pixel of the same
//!   series are skipped, which keeps bifurcation diagrams with 1e5 points to a few thousand SVG
//!   elements without changing the picture.
//! * Dashed lines are one SVG polyline with a `stroke-dasharray`, so the viewer lays the dashes
//!   out along the exact line: plotters' own dashed element cuts the dashes in integer pixels,
//!   which made straight dashed lines wobble. plotters has no dash style, so a dashed stroke is
//!   drawn with a marker opacity (see `DASH_PATTERNS`) that `render` rewrites in the SVG text.
//! * Titles, legends and labels are laid out with a conservative width estimate of
//!   [`CHAR_WIDTH_EM`] em per character (DejaVu Sans averages ~0.55 em, its digits 0.64 em):
//!   a title wider than the canvas is wrapped onto more lines, and the legend sits in its own
//!   column right of the plot area, where it cannot hide data.

use std::collections::HashSet;
use std::path::Path;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{format_significant, write_text_file, OutputError};

/// Smallest accepted canvas (per panel for [`Panels`]), px: below this the label areas leave no
/// room for the plot itself.
const MIN_WIDTH_PX: u32 = 200;
/// See [`MIN_WIDTH_PX`].
const MIN_HEIGHT_PX: u32 = 150;
/// Largest accepted canvas side, px; keeps all pixel arithmetic far from `i32` overflow.
const MAX_SIDE_PX: u32 = 100_000;
/// Fraction of the data span added on each side of an automatic axis range.
const AXIS_MARGIN: f64 = 0.05;
/// Relative span below which data are treated as constant (see module comment).
const CONSTANT_SPAN: f64 = 1e-12;

/// Width of the legend glyph (line sample, bar swatch), px.
const LEGEND_GLYPH_PX: i32 = 24;

/// Width of one character, in em of its font size, used to lay out titles, legends and label
/// areas (conservative for sans-serif text: see the module comment).
pub const CHAR_WIDTH_EM: f64 = 0.6;

/// Space kept free on each side of a title, px.
const TITLE_SIDE_PX: f64 = 15.0;

/// Dash patterns, keyed by the marker opacity their strokes are drawn with: [`render`]
/// replaces `opacity="<key>"` with `opacity="1" stroke-dasharray="<pattern>"`. The keys are
/// opacities no other element uses.
const DASH_PATTERNS: [(f64, &str); 2] = [(0.9991, "9,5"), (0.9992, "5,4")];
/// Marker opacity of a dashed series line (pattern 9 px dash, 5 px gap).
const DASH_SERIES: f64 = DASH_PATTERNS[0].0;
/// Marker opacity of a reference line (5 px dash, 4 px gap).
const DASH_REF: f64 = DASH_PATTERNS[1].0;

const FONT: &str = "sans-serif";
const TITLE_PT: u32 = 20;
const AXIS_DESC_PT: u32 = 16;
const TICK_PT: u32 = 14;

/// The units the plots are drawn in, as factors from the SI units of the results and of the
/// CSV files (which stay SI, units in the column names): displacements, transmission errors
/// and STE in micrometres, times of one record in milliseconds, axial positions in
/// millimetres, mesh stiffness in N/(mm um) (the unit of ISO 6336's c' and c_gamma), and
/// forces in newtons, or kilonewtons where they reach 10 kN.
pub mod units {
    /// Micrometres per metre.
    pub const UM_PER_M: f64 = 1e6;
    /// Millimetres per metre.
    pub const MM_PER_M: f64 = 1e3;
    /// Milliseconds per second.
    pub const MS_PER_S: f64 = 1e3;
    /// N/(mm um) per N/m: 1 N/(mm um) = 1e9 N/m.
    pub const N_PER_MM_UM_PER_N_PER_M: f64 = 1e-9;

    /// Force unit for values up to `max_abs_n` (N): `(factor from N, unit name)`, kN from
    /// 10 kN on (so that tick labels stay short), N below.
    pub fn force(max_abs_n: f64) -> (f64, &'static str) {
        if max_abs_n.is_finite() && max_abs_n >= 1e4 {
            (1e-3, "kN")
        } else {
            (1.0, "N")
        }
    }

    /// Largest finite |value| of a set (0 if none), to choose a unit with [`force`].
    pub fn max_abs<'a>(values: impl IntoIterator<Item = &'a f64>) -> f64 {
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(0.0, |a, v| a.max(v.abs()))
    }
}

/// An sRGB colour, 8 bits per channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// Colours used for series and bar groups that set none, by index: the "tableau 10" palette
/// (its colours stay distinguishable for the common kinds of colour blindness), then ten
/// darker or more saturated colours of other hues, so that a Campbell diagram of 16 modes or a
/// study of 20 variants has one distinct colour per line (and the legend tells them apart).
const PALETTE: [Rgb; 20] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
    Rgb(0, 0, 128),
    Rgb(128, 128, 0),
    Rgb(0, 110, 110),
    Rgb(128, 0, 0),
    Rgb(255, 0, 255),
    Rgb(0, 0, 0),
    Rgb(0, 200, 120),
    Rgb(200, 150, 0),
    Rgb(90, 40, 160),
    Rgb(250, 120, 110),
];

/// The i-th colour of the automatic palette (wraps around), for callers that need the
/// same colour for one variant across several plots.
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear axis.
    #[default]
    Linear,
    /// Base-10 logarithmic axis; non-positive values become gaps.
    Log10,
}

/// How the points of a series are joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineKind {
    /// Continuous line.
    #[default]
    Solid,
    /// Dashed line.
    Dashed,
    /// No line (markers only).
    None,
}

/// Marker drawn at each point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// No marker (isolated points between gaps of a line still get a dot, so they stay visible).
    #[default]
    None,
    /// Filled circle, radius 3 px.
    Circle,
    /// Filled dot, radius 2 px: for scatter plots with very many points (bifurcation diagrams).
    Dot,
}

/// Appearance of one series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SeriesStyle {
    /// Colour; `None` takes the palette colour of the series index.
    pub color: Option<Rgb>,
    /// Line between consecutive finite points.
    pub line: LineKind,
    /// Marker at each finite point.
    pub marker: Marker,
}

/// One curve of a [`LinePlot`]: points `(x, y)` in the units of the axis labels.
///
/// A point with a non-finite coordinate is a gap: the line is broken there.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name has no legend entry.
    pub name: String,
    /// Points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Appearance.
    pub style: SeriesStyle,
}

impl Series {
    /// Solid line, palette colour, no markers.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            style: SeriesStyle::default(),
        }
    }

    /// Dashed line, palette colour, no markers.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        let mut s = Self::line(name, points);
        s.style.line = LineKind::Dashed;
        s
    }

    /// Unconnected small dots (scatter / bifurcation diagram).
    pub fn scatter(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        let mut s = Self::line(name, points);
        s.style.line = LineKind::None;
        s.style.marker = Marker::Dot;
        s
    }

    /// Add circle markers at every point.
    pub fn with_markers(mut self) -> Self {
        self.style.marker = Marker::Circle;
        self
    }

    /// Use a fixed colour instead of the palette.
    pub fn with_color(mut self, color: Rgb) -> Self {
        self.style.color = Some(color);
        self
    }

    /// The same curve in other units: x multiplied by `x_factor`, y by `y_factor` (e.g.
    /// [`units::UM_PER_M`] to draw metres as micrometres). Gaps stay gaps.
    pub fn scaled(mut self, x_factor: f64, y_factor: f64) -> Self {
        for p in &mut self.points {
            *p = (p.0 * x_factor, p.1 * y_factor);
        }
        self
    }

    /// The same curve drawn through at most about `2 buckets` points: above that count the
    /// points are split, in order, into `buckets` runs, and each run keeps its lowest and
    /// highest point (in their order) and a gap if it held one. A line through 10^5 speeds
    /// is then the envelope a screen shows anyway, peaks included, without a 5 MB SVG.
    /// Shorter curves are returned unchanged.
    pub fn thinned(mut self, buckets: usize) -> Self {
        let n = self.points.len();
        let buckets = buckets.max(1);
        if n <= 2 * buckets {
            return self;
        }
        let mut kept = Vec::with_capacity(3 * buckets);
        for b in 0..buckets {
            let run = &self.points[b * n / buckets..(b + 1) * n / buckets];
            let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
            let low = run
                .iter()
                .enumerate()
                .filter(|(_, p)| finite(p))
                .min_by(|a, c| a.1 .1.total_cmp(&c.1 .1));
            let high = run
                .iter()
                .enumerate()
                .filter(|(_, p)| finite(p))
                .max_by(|a, c| a.1 .1.total_cmp(&c.1 .1));
            let gap = run.iter().position(|p| !finite(&p));
            let mut picks: Vec<usize> = [low.map(|l| l.0), high.map(|h| h.0), gap]
                .into_iter()
                .flatten()
                .collect();
            picks.sort_unstable();
            picks.dedup();
            kept.extend(picks.into_iter().map(|i| run[i]));
        }
        self.points = kept;
        self
    }
}

/// [`Series::thinned`] made point by point, in any order, for a curve of `count` points
/// known beforehand: the same points, without holding the curve (a streamed sweep's plots,
/// whose run-down is made in descending speed). Each point comes with its place `index` in
/// the curve (0..count).
#[derive(Debug, Clone)]
pub struct ThinnedCurve {
    count: usize,
    buckets: usize,
    /// Every point, by index (short curves, kept whole as `thinned` keeps them).
    all: Vec<(f64, f64)>,
    /// Per run: its lowest and highest finite point and its first gap, with their indices.
    runs: Vec<RunPicks>,
}

#[derive(Debug, Clone, Copy, Default)]
struct RunPicks {
    low: Option<(usize, (f64, f64))>,
    high: Option<(usize, (f64, f64))>,
    gap: Option<(usize, (f64, f64))>,
}

impl ThinnedCurve {
    /// A curve of `count` points, thinned to `buckets` runs as [`Series::thinned`] does.
    pub fn new(count: usize, buckets: usize) -> Self {
        let buckets = buckets.max(1);
        let whole = count <= 2 * buckets;
        ThinnedCurve {
            count,
            buckets,
            all: if whole {
                vec![(f64::NAN, f64::NAN); count]
            } else {
                Vec::new()
            },
            runs: if whole {
                Vec::new()
            } else {
                vec![RunPicks::default(); buckets]
            },
        }
    }

    /// Point number `index` of the curve (a non-finite coordinate is a gap).
    pub fn push(&mut self, index: usize, p: (f64, f64)) {
        assert!(
            index < self.count,
            "point {index} of a {}-point curve",
            self.count
        );
        if self.runs.is_empty() {
            self.all[index] = p;
            return;
        }
        // Run b holds the indices b n / B .. (b + 1) n / B (as in `thinned`).
        let (n, nb) = (self.count, self.buckets);
        let mut b = index * nb / n;
        while b + 1 < nb && (b + 1) * n / nb <= index {
            b += 1;
        }
        while b * n / nb > index {
            b -= 1;
        }
        let run = &mut self.runs[b];
        if !(p.0.is_finite() && p.1.is_finite()) {
            if run.gap.map_or(true, |g| index < g.0) {
                run.gap = Some((index, p));
            }
            return;
        }
        // Ties as Iterator::min_by / max_by give them: the first lowest, the last highest.
        use std::cmp::Ordering::{Equal, Greater, Less};
        let lower = run.low.map_or(true, |(i, q)| match p.1.total_cmp(&q.1) {
            Less => true,
            Equal => index < i,
            Greater => false,
        });
        if lower {
            run.low = Some((index, p));
        }
        let higher = run.high.map_or(true, |(i, q)| match p.1.total_cmp(&q.1) {
            Greater => true,
            Equal => index > i,
            Less => false,
        });
        if higher {
            run.high = Some((index, p));
        }
    }

    /// The thinned points, in curve order.
    pub fn finish(self) -> Vec<(f64, f64)> {
        if self.runs.is_empty() {
            return self.all;
        }
        let mut kept = Vec::with_capacity(3 * self.buckets);
        for run in self.runs {
            let mut picks: Vec<(usize, (f64, f64))> =
                [run.low, run.high, run.gap].into_iter().flatten().collect();
            picks.sort_unstable_by_key(|p| p.0);
            picks.dedup_by_key(|p| p.0);
            kept.extend(picks.into_iter().map(|p| p.1));
        }
        kept
    }
}

/// A vertical reference line at `x` (axis units) with a text label, e.g. a resonance speed.
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    /// Position on the x axis, in x-axis units.
    pub x: f64,
    /// Label written at the top of the line.
    pub label: String,
}

/// An x-y line / scatter plot, built with chained setters and written with
/// [`LinePlot::write_svg`].
///
/// ```no_run
/// use gearsim::output::{LinePlot, Series};
/// let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64 * 50.0, 1.0 + (i as f64 * 0.1).sin())).collect();
/// LinePlot::new("Dynamic factor", "speed (rpm)", "DSLR (-)")
///     .series(Series::line("b = 0.1 mm", pts))
///     .ref_line(2500.0, "f_n")
///     .write_svg("out/dslr.svg", 900, 600)?;
/// # Ok::<(), gearsim::output::OutputError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    x_scale: Scale,
    y_scale: Scale,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    ref_lines: Vec<RefLine>,
    shaded: Vec<(f64, f64)>,
}

impl LinePlot {
    /// A plot with a title and axis labels (labels carry units, e.g. `"speed (rpm)"`).
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// Add a series (drawn in the order added; palette colour by position).
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Set the x-axis scale (default linear).
    pub fn x_scale(mut self, scale: Scale) -> Self {
        self.x_scale = scale;
        self
    }

    /// Set the y-axis scale (default linear).
    pub fn y_scale(mut self, scale: Scale) -> Self {
        self.y_scale = scale;
        self
    }

    /// Fix the x range `[min, max]` (axis units) instead of fitting the data; points outside
    /// are clipped. Checked when writing: finite, `min < max`, positive on a log axis.
    pub fn x_range(mut self, min: f64, max: f64) -> Self {
        self.x_range = Some((min, max));
        self
    }

    /// Fix the y range; see [`LinePlot::x_range`].
    pub fn y_range(mut self, min: f64, max: f64) -> Self {
        self.y_range = Some((min, max));
        self
    }

    /// Add a labelled vertical reference line at `x` (x-axis units). Lines outside the x range
    /// are not drawn and do not widen it; a non-finite `x` is an error when writing.
    pub fn ref_line(mut self, x: f64, label: impl Into<String>) -> Self {
        self.ref_lines.push(RefLine {
            x,
            label: label.into(),
        });
        self
    }

    /// Shade the x interval between `start` and `end` (x-axis units, either order) over the
    /// full height, e.g. a single-tooth-contact zone. Clipped to the x range.
    pub fn shade_x(mut self, start: f64, end: f64) -> Self {
        self.shaded.push((start, end));
        self
    }

    /// Draw the plot into an SVG file of `width_px` x `height_px` pixels (parent directories
    /// are created). Errors if nothing is drawable or the configuration is invalid.
    pub fn write_svg(
        &self,
        path: impl AsRef<Path>,
        width_px: u32,
        height_px: u32,
    ) -> Result<(), OutputError> {
        let path = path.as_ref();
        let svg = self.svg_named(path, width_px, height_px)?;
        write_text_file(path, &svg)
    }

    /// Draw the plot into an SVG string of `width_px` x `height_px` pixels, for embedding (e.g.
    /// in the HTML report); errors as [`LinePlot::write_svg`], naming the plot's title.
    pub fn to_svg_string(&self, width_px: u32, height_px: u32) -> Result<String, OutputError> {
        let label = format!("plot \"{}\"", self.title);
        self.svg_named(Path::new(&label), width_px, height_px)
    }

    /// The SVG text; `path` names the plot in errors.
    fn svg_named(&self, path: &Path, width_px: u32, height_px: u32) -> Result<String, OutputError> {
        check_canvas(path, width_px, height_px, 1)?;
        let prepared = self.prepare(path)?;
        render(path, (width_px, height_px), |root| {
            prepared.draw(root, TITLE_PT, None, path)
        })
    }

    /// Validate and compute the axes; no drawing.
    fn prepare(&self, path: &Path) -> Result<PreparedLinePlot<'_>, OutputError> {
        if self.series.is_empty() {
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!("plot \"{}\" has no series", self.title),
            });
        }
        let mut xs = Extent::default();
        let mut ys = Extent::default();
        for s in &self.series {
            for &(x, y) in &s.points {
                if let (Some(px), Some(py)) = (to_plot(self.x_scale, x), to_plot(self.y_scale, y)) {
                    xs.add(px);
                    ys.add(py);
                }
            }
        }
        if xs.is_empty() {
            let log_note = if self.x_scale == Scale::Log10 || self.y_scale == Scale::Log10 {
                " (on a log axis only positive values can be drawn)"
            } else {
                ""
            };
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!(
                    "plot \"{}\": no point of its {} series has finite coordinates{log_note}",
                    self.title,
                    self.series.len()
                ),
            });
        }
        let x = Axis::build(path, "x", self.x_scale, &xs, self.x_range)?;
        let y = Axis::build(path, "y", self.y_scale, &ys, self.y_range)?;
        for r in &self.ref_lines {
            if !r.x.is_finite() {
                return Err(OutputError::InvalidPlot {
                    path: path.to_path_buf(),
                    reason: format!("reference line \"{}\" is at x = {}", r.label, r.x),
                });
            }
        }
        for &(a, b) in &self.shaded {
            if !(a.is_finite() && b.is_finite()) {
                return Err(OutputError::InvalidPlot {
                    path: path.to_path_buf(),
                    reason: format!("shaded interval [{a}, {b}] is not finite"),
                });
            }
        }
        Ok(PreparedLinePlot { plot: self, x, y })
    }
}

/// A grouped bar chart: categories along x (e.g. harmonic number 1..n), one bar per group
/// (e.g. per design variant) in each category.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BarChart {
    title: String,
    x_label: String,
    y_label: String,
    categories: Vec<String>,
    groups: Vec<BarGroup>,
}

/// One group of a [`BarChart`]: one value per category (a non-finite value draws no bar).
#[derive(Debug, Clone, PartialEq)]
pub struct BarGroup {
    /// Legend entry; an empty name has no legend entry.
    pub name: String,
    /// One value per category, in y-axis units.
    pub values: Vec<f64>,
    /// Colour; `None` takes the palette colour of the group index.
    pub color: Option<Rgb>,
}

impl BarChart {
    /// A bar chart with title, axis labels (with units) and category labels.
    pub fn new<I, S>(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        categories: I,
    ) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            categories: categories.into_iter().map(Into::into).collect(),
            groups: Vec::new(),
        }
    }

    /// Add a group with one value per category (checked when writing).
    pub fn group(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.groups.push(BarGroup {
            name: name.into(),
            values,
            color: None,
        });
        self
    }

    /// Add a group with a fixed colour instead of the palette.
    pub fn colored_group(mut self, name: impl Into<String>, values: Vec<f64>, color: Rgb) -> Self {
        self.groups.push(BarGroup {
            name: name.into(),
            values,
            color: Some(color),
        });
        self
    }

    /// Draw the chart into an SVG file (parent directories are created).
    pub fn write_svg(
        &self,
        path: impl AsRef<Path>,
        width_px: u32,
        height_px: u32,
    ) -> Result<(), OutputError> {
        let path = path.as_ref();
        check_canvas(path, width_px, height_px, 1)?;
        let invalid = |reason: String| OutputError::InvalidPlot {
            path: path.to_path_buf(),
            reason,
        };
        if self.categories.is_empty() {
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!("bar chart \"{}\" has no categories", self.title),
            });
        }
        if self.groups.is_empty() {
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!("bar chart \"{}\" has no groups", self.title),
            });
        }
        let mut ys = Extent::default();
        for g in &self.groups {
            if g.values.len() != self.categories.len() {
                return Err(invalid(format!(
                    "group \"{}\" has {} values for {} categories",
                    g.name,
                    g.values.len(),
                    self.categories.len()
                )));
            }
            g.values
                .iter()
                .filter(|v| v.is_finite())
                .for_each(|&v| ys.add(v));
        }
        if ys.is_empty() {
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!("bar chart \"{}\": no finite value", self.title),
            });
        }
        // Bars grow from zero, so the range always includes it and has no margin on that side.
        let (dmin, dmax) = (ys.min, ys.max);
        ys.add(0.0);
        let auto = Axis::build(path, "y", Scale::Linear, &ys, None)?;
        let lo = if dmin >= 0.0 { 0.0 } else { auto.lo };
        let hi = if dmax <= 0.0 { 0.0 } else { auto.hi };
        let y = if lo < hi { Axis::linear(lo, hi) } else { auto };
        let n = self.categories.len();
        // At most ~20 category labels, so they do not overlap.
        let every = n.div_ceil(20);
        let x_ticks: Vec<f64> = (0..n).step_by(every).map(|i| i as f64 + 0.5).collect();

        let entries: Vec<LegendEntry> = self
            .groups
            .iter()
            .enumerate()
            .filter(|(_, g)| !g.name.is_empty())
            .map(|(j, g)| LegendEntry {
                name: g.name.clone(),
                color: rgb(g.color.unwrap_or(palette(j))),
                glyph: Glyph::Bar,
            })
            .collect();
        let svg = render(path, (width_px, height_px), |root| {
            let de = |e: DrawingAreaErrorKind<std::io::Error>| drawing_error(path, e);
            let below_title = draw_title(root, &self.title, TITLE_PT, path)?;
            let (plot_area, legend_area) = split_for_legend(&below_title, &entries, None);
            let mut chart = ChartBuilder::on(&plot_area)
                .margin(10)
                .margin_right(20)
                .x_label_area_size(50)
                .y_label_area_size(y.label_area_px())
                .build_cartesian_2d(
                    AxisSpec {
                        lo: 0.0,
                        hi: n as f64,
                        ticks: x_ticks,
                        minor: Vec::new(),
                    },
                    y.spec(),
                )
                .map_err(de)?;
            let x_fmt = |v: &f64| {
                let i = (v.max(0.0).floor() as usize).min(n - 1);
                self.categories[i].clone()
            };
            let y_fmt = |v: &f64| y.label(*v);
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .label_style((FONT, TICK_PT))
                .axis_desc_style((FONT, AXIS_DESC_PT))
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(215, 215, 215))
                .draw()
                .map_err(de)?;
            let n_groups = self.groups.len() as f64;
            // Bars fill 80 % of each category slot; the rest separates categories.
            let slot = 0.8 / n_groups;
            for (j, g) in self.groups.iter().enumerate() {
                let color = rgb(g.color.unwrap_or(palette(j)));
                let bars = g.values.iter().enumerate().filter(|(_, v)| v.is_finite());
                chart
                    .draw_series(bars.map(|(i, &v)| {
                        let x0 = i as f64 + 0.1 + slot * j as f64;
                        Rectangle::new([(x0, 0.0), (x0 + slot, v)], color.filled())
                    }))
                    .map_err(de)?;
            }
            if let Some(a) = legend_area {
                draw_legend(&a, &entries, path)?;
            }
            Ok(())
        })?;
        write_text_file(path, &svg)
    }
}

/// Two or more [`LinePlot`]s stacked vertically in one SVG, each with its own axes (e.g. the
/// time histories of p, F and DTE at one speed).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panels {
    title: String,
    plots: Vec<LinePlot>,
}

impl Panels {
    /// Empty stack with an overall title (an empty title draws none).
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            plots: Vec::new(),
        }
    }

    /// Add a panel below the previous ones.
    pub fn panel(mut self, plot: LinePlot) -> Self {
        self.plots.push(plot);
        self
    }

    /// Draw all panels into one SVG of `width_px` x `height_px` (height shared equally).
    /// Every panel is validated before anything is drawn.
    pub fn write_svg(
        &self,
        path: impl AsRef<Path>,
        width_px: u32,
        height_px: u32,
    ) -> Result<(), OutputError> {
        let path = path.as_ref();
        let svg = self.svg_named(path, width_px, height_px)?;
        write_text_file(path, &svg)
    }

    /// Draw all panels into an SVG string, for embedding (e.g. in the HTML report); errors as
    /// [`Panels::write_svg`], naming the panels' title.
    pub fn to_svg_string(&self, width_px: u32, height_px: u32) -> Result<String, OutputError> {
        let label = format!("panels \"{}\"", self.title);
        self.svg_named(Path::new(&label), width_px, height_px)
    }

    /// The SVG text; `path` names the panels in errors.
    fn svg_named(&self, path: &Path, width_px: u32, height_px: u32) -> Result<String, OutputError> {
        if self.plots.is_empty() {
            return Err(OutputError::NoData {
                path: path.to_path_buf(),
                reason: format!("panels \"{}\" contain no plot", self.title),
            });
        }
        check_canvas(path, width_px, height_px, self.plots.len() as u32)?;
        let prepared = self
            .plots
            .iter()
            .map(|p| p.prepare(path))
            .collect::<Result<Vec<_>, _>>()?;
        // One y label width and one legend column for all panels: their plot areas align.
        let y_px = prepared
            .iter()
            .map(|p| p.y.label_area_px())
            .max()
            .unwrap_or(0);
        let legend_px = prepared
            .iter()
            .map(|p| legend_width_px(&p.legend_entries(), width_px))
            .max()
            .unwrap_or(0);
        render(path, (width_px, height_px), |root| {
            let area = draw_title(root, &self.title, TITLE_PT + 2, path)?;
            for (p, a) in prepared.iter().zip(area.split_evenly((prepared.len(), 1))) {
                p.draw(&a, AXIS_DESC_PT, Some((y_px, legend_px)), path)?;
            }
            Ok(())
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Internals
// ---------------------------------------------------------------------------------------------

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A linear plotters coordinate over plot space with this module's own tick positions (plotters'
/// `WithKeyPoints` wrapper loses the value formatter of `RangedCoordf64`, hence this type).
#[derive(Debug, Clone)]
struct AxisSpec {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
}

impl Ranged for AxisSpec {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = (value - self.lo) / (self.hi - self.lo);
        let px = f64::from(limit.0) + t * (f64::from(limit.1) - f64::from(limit.0));
        // Clamp: callers clip to the range already, this only guards the integer conversion.
        px.round().clamp(-1e7, 1e7) as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn drawing_error(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Drawing {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn check_canvas(path: &Path, width: u32, height: u32, panels: u32) -> Result<(), OutputError> {
    let per_panel = height / panels.max(1);
    if width < MIN_WIDTH_PX
        || per_panel < MIN_HEIGHT_PX
        || width > MAX_SIDE_PX
        || height > MAX_SIDE_PX
    {
        return Err(OutputError::InvalidPlot {
            path: path.to_path_buf(),
            reason: format!(
                "canvas {width} x {height} px for {panels} panel(s): each panel needs at least \
                 {MIN_WIDTH_PX} x {MIN_HEIGHT_PX} px and no side may exceed {MAX_SIDE_PX} px"
            ),
        });
    }
    Ok(())
}

/// Run `draw` on a white SVG canvas held in memory and return the SVG text.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<(), OutputError>,
) -> Result<String, OutputError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| drawing_error(path, e))?;
        draw(&root)?;
        root.present().map_err(|e| drawing_error(path, e))?;
    }
    for (key, pattern) in DASH_PATTERNS {
        svg = svg.replace(
            &format!("opacity=\"{key}\""),
            &format!("opacity=\"1\" stroke-dasharray=\"{pattern}\""),
        );
    }
    Ok(svg)
}

/// Estimated width of `text` at font size `pt` (plotters' size; the SVG text is pt / 1.24 px).
fn text_width_px(text: &str, pt: u32) -> f64 {
    text.chars().count() as f64 * CHAR_WIDTH_EM * f64::from(pt) / 1.24
}

/// Line height for font size `pt`, px.
fn line_height_px(pt: u32) -> i32 {
    (f64::from(pt) / 1.24 * 1.3).ceil() as i32
}

/// `text` broken at blanks into lines of at most `max_chars` characters (a longer word is cut).
fn wrap_text(text: &str, max_chars: usize) -> Vec<String> {
    let max_chars = max_chars.max(4);
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let mut word: Vec<char> = word.chars().collect();
        while word.len() > max_chars {
            if !cur.is_empty() {
                lines.push(std::mem::take(&mut cur));
            }
            lines.push(word.drain(..max_chars).collect());
        }
        let word: String = word.into_iter().collect();
        let len = cur.chars().count();
        if len > 0 && len + 1 + word.chars().count() > max_chars {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(&word);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Draw `title` centred at the top of `area`, wrapped onto as many lines as its width needs,
/// and return the area below it (the whole area for an empty title).
fn draw_title<'a>(
    area: &Area<'a>,
    title: &str,
    pt: u32,
    path: &Path,
) -> Result<Area<'a>, OutputError> {
    if title.trim().is_empty() {
        return Ok(area.clone());
    }
    let (w, _) = area.dim_in_pixel();
    let room = (f64::from(w) - 2.0 * TITLE_SIDE_PX).max(1.0);
    let max_chars = (room / text_width_px("x", pt)).floor() as usize;
    let lines = wrap_text(title, max_chars);
    let line_h = line_height_px(pt);
    let style = TextStyle::from((FONT, pt).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    let top = 6;
    for (i, l) in lines.iter().enumerate() {
        area.draw(&Text::new(
            l.clone(),
            (w as i32 / 2, top + i as i32 * line_h),
            style.clone(),
        ))
        .map_err(|e| drawing_error(path, e))?;
    }
    let used = top + lines.len() as i32 * line_h + 4;
    Ok(area.split_vertically(used).1)
}

/// Legend symbol of a series or bar group.
#[derive(Debug, Clone, Copy)]
enum Glyph {
    /// A line sample (dashed or not), with a marker of this radius in its middle (0: none).
    Line { dashed: bool, marker_px: u32 },
    /// A marker only.
    Marker(u32),
    /// A filled swatch.
    Bar,
}

/// One legend row.
#[derive(Debug, Clone)]
struct LegendEntry {
    name: String,
    color: RGBColor,
    glyph: Glyph,
}

/// Legend text size.
const LEGEND_PT: u32 = TICK_PT;
/// Space between the legend glyph and its text, and around the legend, px.
const LEGEND_PAD_PX: i32 = 8;

/// Widest legend column, as a fraction of the canvas width; longer names are wrapped.
const LEGEND_MAX_FRACTION: f64 = 0.3;

/// Width of the legend column for `entries` in an area `width` px wide (0 without entries).
fn legend_width_px(entries: &[LegendEntry], width: u32) -> u32 {
    if entries.is_empty() {
        return 0;
    }
    let widest = entries
        .iter()
        .map(|e| text_width_px(&e.name, LEGEND_PT))
        .fold(0.0, f64::max);
    let chrome = f64::from(LEGEND_GLYPH_PX + 3 * LEGEND_PAD_PX);
    let cap = (LEGEND_MAX_FRACTION * f64::from(width)).max(120.0);
    (widest + chrome).min(cap).ceil() as u32
}

/// The plot area and, when there are entries (or a column width `fixed_px` > 0 is given, to
/// align stacked panels), the legend column right of it.
fn split_for_legend<'a>(
    area: &Area<'a>,
    entries: &[LegendEntry],
    fixed_px: Option<u32>,
) -> (Area<'a>, Option<Area<'a>>) {
    let (w, _) = area.dim_in_pixel();
    let lw = fixed_px.unwrap_or_else(|| legend_width_px(entries, w));
    if lw == 0 {
        return (area.clone(), None);
    }
    let (plot, legend) = area.split_horizontally(w.saturating_sub(lw));
    (plot, Some(legend))
}

/// Draw the legend rows top-down in `area` (its own column, so it never covers data).
fn draw_legend(area: &Area<'_>, entries: &[LegendEntry], path: &Path) -> Result<(), OutputError> {
    let de = |e: DrawingAreaErrorKind<std::io::Error>| drawing_error(path, e);
    let (w, h) = area.dim_in_pixel();
    let text_x = LEGEND_GLYPH_PX + 2 * LEGEND_PAD_PX;
    let room = f64::from(w as i32 - text_x - LEGEND_PAD_PX).max(1.0);
    let max_chars = (room / text_width_px("x", LEGEND_PT)).floor() as usize;
    let wrapped: Vec<Vec<String>> = entries
        .iter()
        .map(|e| wrap_text(&e.name, max_chars))
        .collect();
    let lines: usize = wrapped.iter().map(Vec::len).sum();
    // Shrink the line spacing (down to 60 %) before running out of height.
    let top = 14;
    let line_h = line_height_px(LEGEND_PT).min(
        ((h as i32 - top - 10) / (lines.max(1) as i32)).max(line_height_px(LEGEND_PT) * 3 / 5),
    );
    let style =
        TextStyle::from((FONT, LEGEND_PT).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    // A light frame around the rows (the one element drawn in this grey).
    let rows_h = lines as i32 * line_h + entries.len() as i32 * (line_h / 4);
    area.draw(&Rectangle::new(
        [(2, top - 6), (w as i32 - 3, top + rows_h + 2)],
        RGBColor(160, 160, 160).stroke_width(1),
    ))
    .map_err(de)?;
    let mut y = top + line_h / 2;
    let x0 = LEGEND_PAD_PX;
    for (e, text) in entries.iter().zip(&wrapped) {
        let c = e.color;
        match e.glyph {
            Glyph::Line { dashed, marker_px } => {
                let stroke = if dashed {
                    c.mix(DASH_SERIES).stroke_width(2)
                } else {
                    c.stroke_width(2)
                };
                area.draw(&PathElement::new(
                    vec![(x0, y), (x0 + LEGEND_GLYPH_PX, y)],
                    stroke,
                ))
                .map_err(de)?;
                if marker_px > 0 {
                    area.draw(&Circle::new(
                        (x0 + LEGEND_GLYPH_PX / 2, y),
                        marker_px,
                        c.filled(),
                    ))
                    .map_err(de)?;
                }
            }
            Glyph::Marker(r) => {
                area.draw(&Circle::new(
                    (x0 + LEGEND_GLYPH_PX / 2, y),
                    r.max(3),
                    c.filled(),
                ))
                .map_err(de)?;
            }
            Glyph::Bar => {
                area.draw(&Rectangle::new(
                    [(x0 + 2, y - 5), (x0 + LEGEND_GLYPH_PX - 2, y + 5)],
                    c.filled(),
                ))
                .map_err(de)?;
            }
        }
        for l in text {
            area.draw(&Text::new(l.clone(), (text_x, y), style.clone()))
                .map_err(de)?;
            y += line_h;
        }
        y += line_h / 4;
    }
    Ok(())
}

/// A coordinate in plot space (see module comment), or `None` if it is a gap.
fn to_plot(scale: Scale, v: f64) -> Option<f64> {
    match scale {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log10 => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

/// Running min / max of finite plot-space values.
#[derive(Debug, Clone, Copy)]
struct Extent {
    min: f64,
    max: f64,
}

impl Default for Extent {
    fn default() -> Self {
        Self {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

impl Extent {
    fn add(&mut self, v: f64) {
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }
    fn is_empty(&self) -> bool {
        self.min > self.max
    }
}

/// One axis in plot space: range, major ticks (labelled) and minor grid lines.
#[derive(Debug, Clone)]
struct Axis {
    scale: Scale,
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    minor: Vec<f64>,
    /// Label format for a linear axis: `Some(decimals)` fixed, `None` scientific.
    fixed_decimals: Option<usize>,
    /// Mantissa digits for scientific labels on a linear axis.
    sci_digits: usize,
}

impl Axis {
    /// Range from a fixed `[min, max]` (data units) or from the data extent (plot space).
    fn build(
        path: &Path,
        name: &str,
        scale: Scale,
        data: &Extent,
        fixed: Option<(f64, f64)>,
    ) -> Result<Axis, OutputError> {
        let invalid = |reason: String| OutputError::InvalidPlot {
            path: path.to_path_buf(),
            reason,
        };
        let (lo, hi) = if let Some((a, b)) = fixed {
            match (to_plot(scale, a), to_plot(scale, b)) {
                (Some(pa), Some(pb)) if a < b && pa < pb => (pa, pb),
                _ => {
                    return Err(invalid(format!(
                        "fixed {name} range [{a}, {b}] must be finite with min < max{}",
                        if scale == Scale::Log10 {
                            " and min > 0 (log axis)"
                        } else {
                            ""
                        }
                    )))
                }
            }
        } else {
            let (a, b) = (data.min, data.max);
            let span = b - a;
            if !span.is_finite() {
                return Err(invalid(format!(
                    "{name} data range [{a:e}, {b:e}] is too wide to draw"
                )));
            }
            let magnitude = a.abs().max(b.abs());
            let (lo, hi) = if span <= CONSTANT_SPAN * magnitude || span == 0.0 {
                let c = 0.5 * (a + b);
                let half = match scale {
                    Scale::Log10 => 0.5,
                    Scale::Linear if c == 0.0 => 1.0,
                    Scale::Linear => AXIS_MARGIN * c.abs(),
                };
                (c - half, c + half)
            } else {
                (a - AXIS_MARGIN * span, b + AXIS_MARGIN * span)
            };
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(invalid(format!(
                    "{name} data range [{a:e}, {b:e}] cannot be widened for drawing"
                )));
            }
            (lo, hi)
        };
        Ok(match scale {
            Scale::Linear => Axis::linear(lo, hi),
            Scale::Log10 => Axis::log10(lo, hi),
        })
    }

    fn linear(lo: f64, hi: f64) -> Axis {
        let (ticks, step) = nice_ticks(lo, hi);
        let max_abs = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        let step_exp = step.log10().floor();
        let (fixed_decimals, sci_digits) = if max_abs < 1e6 && step >= 1e-3 {
            (Some((-step_exp).clamp(0.0, 15.0) as usize), 0)
        } else {
            let top_exp = if max_abs > 0.0 {
                max_abs.log10().floor()
            } else {
                step_exp
            };
            (None, (top_exp - step_exp).clamp(0.0, 15.0) as usize)
        };
        Axis {
            scale: Scale::Linear,
            lo,
            hi,
            ticks,
            minor: Vec::new(),
            fixed_decimals,
            sci_digits,
        }
    }

    /// Log axis over plot-space `[lo, hi]` = `[log10 min, log10 max]`.
    fn log10(lo: f64, hi: f64) -> Axis {
        let d0 = lo.ceil();
        let d1 = hi.floor();
        let (ticks, minor) = if d1 - d0 >= 1.0 {
            // Two or more decades inside: label decades (at most ~8), grid at 2..9 x 10^k
            // when there are few enough decades for the lines to be distinguishable.
            let n_dec = d1 - d0 + 1.0;
            let every = (n_dec / 8.0).ceil().max(1.0);
            let mut ticks = Vec::new();
            let mut d = d0;
            while d <= d1 && ticks.len() < 64 {
                ticks.push(d);
                d += every;
            }
            let mut minor = Vec::new();
            if hi - lo <= 12.0 {
                let mut d = lo.floor();
                while d <= hi {
                    for m in 2..=9 {
                        let t = d + (m as f64).log10();
                        if t >= lo && t <= hi {
                            minor.push(t);
                        }
                    }
                    d += 1.0;
                }
            }
            (ticks, minor)
        } else {
            // Less than two decades: linear ticks in data units, placed logarithmically.
            let (lin, _) = nice_ticks(10f64.powf(lo), 10f64.powf(hi));
            let ticks = lin
                .into_iter()
                .filter(|&v| v > 0.0)
                .map(f64::log10)
                .filter(|t| t.is_finite() && *t >= lo && *t <= hi)
                .collect();
            (ticks, Vec::new())
        };
        Axis {
            scale: Scale::Log10,
            lo,
            hi,
            ticks,
            minor,
            fixed_decimals: None,
            sci_digits: 0,
        }
    }

    fn spec(&self) -> AxisSpec {
        AxisSpec {
            lo: self.lo,
            hi: self.hi,
            ticks: self.ticks.clone(),
            minor: self.minor.clone(),
        }
    }

    /// Tick label for plot-space value `t`.
    fn label(&self, t: f64) -> String {
        match self.scale {
            Scale::Log10 => trim_zeros(&format_significant(10f64.powf(t), 3)),
            Scale::Linear => {
                if t == 0.0 {
                    "0".to_string()
                } else if let Some(d) = self.fixed_decimals {
                    format!("{t:.d$}")
                } else {
                    trim_zeros(&format!("{t:.*e}", self.sci_digits))
                }
            }
        }
    }

    /// Width of the y label area: the longest tick label at the naive font's 0.7 em per
    /// character, plus room for the rotated axis description.
    fn label_area_px(&self) -> u32 {
        let longest = self
            .ticks
            .iter()
            .map(|&t| self.label(t).chars().count())
            .max()
            .unwrap_or(1);
        let em = f64::from(TICK_PT) / 1.24 / 1.24;
        (longest as f64 * 0.7 * em).ceil() as u32 + 40
    }
}

/// Ticks at multiples of a 1-2-5 step inside `[lo, hi]` (about 6 of them) and the step.
fn nice_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let span = hi - lo;
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    let step = nice * mag;
    if !(step.is_finite() && step > 0.0) {
        return (vec![lo, hi], span.abs().max(f64::MIN_POSITIVE));
    }
    let k0 = (lo / step).ceil();
    let k1 = (hi / step).floor();
    let mut ticks = Vec::new();
    let mut k = k0;
    while k <= k1 && ticks.len() < 50 {
        let t = k * step;
        // Snap rounding residue (k * step for k = 0 crossing) to an exact zero.
        ticks.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        k += 1.0;
    }
    if ticks.is_empty() {
        ticks = vec![lo, hi];
    }
    (ticks, step)
}

/// "2.50" -> "2.5", "1.00e-5" -> "1e-5", "200" -> "200".
fn trim_zeros(s: &str) -> String {
    let (mantissa, exp) = match s.split_once('e') {
        Some((m, e)) => (m, Some(e)),
        None => (s, None),
    };
    let m = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').trim_end_matches('.')
    } else {
        mantissa
    };
    match exp {
        Some(e) => format!("{m}e{e}"),
        None => m.to_string(),
    }
}

/// Plot rectangle in plot space.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }
}

/// A point in plot space.
type Pt = (f64, f64);

/// The visible part of a clipped segment, and whether its start / end are the original points
/// (then continuity with the neighbouring segments is exact).
struct Clipped {
    start: Pt,
    end: Pt,
    start_exact: bool,
    end_exact: bool,
}

/// Liang-Barsky clip of segment p-q to `r`.
fn clip_segment(p: Pt, q: Pt, r: &Rect) -> Option<Clipped> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    if !(dx.is_finite() && dy.is_finite()) {
        return None;
    }
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (pk, qk) in [
        (-dx, p.0 - r.x0),
        (dx, r.x1 - p.0),
        (-dy, p.1 - r.y0),
        (dy, r.y1 - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let t = qk / pk;
            if pk < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let start = if t0 == 0.0 {
        p
    } else {
        (p.0 + t0 * dx, p.1 + t0 * dy)
    };
    let end = if t1 == 1.0 {
        q
    } else {
        (p.0 + t1 * dx, p.1 + t1 * dy)
    };
    Some(Clipped {
        start,
        end,
        start_exact: t0 == 0.0,
        end_exact: t1 == 1.0,
    })
}

/// Split a gappy polyline (plot space, `None` = gap) into visible clipped pieces, and collect
/// the isolated finite points (runs of length one) that a line alone would not show.
fn clip_polyline(points: &[Option<Pt>], r: &Rect) -> (Vec<Vec<Pt>>, Vec<Pt>) {
    let mut pieces = Vec::new();
    let mut isolated = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut cur_open = false;
    let mut prev: Option<(f64, f64)> = None;
    let mut run_len = 0usize;
    let flush = |cur: &mut Vec<(f64, f64)>, pieces: &mut Vec<Vec<(f64, f64)>>| {
        if cur.len() >= 2 {
            pieces.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for p in points {
        match p {
            None => {
                flush(&mut cur, &mut pieces);
                cur_open = false;
                if let (1, Some(q)) = (run_len, prev) {
                    isolated.push(q);
                }
                prev = None;
                run_len = 0;
            }
            Some(q) => {
                if let Some(a) = prev {
                    match clip_segment(a, *q, r) {
                        Some(c) => {
                            if !(c.start_exact && cur_open) {
                                flush(&mut cur, &mut pieces);
                                cur.push(c.start);
                            }
                            cur.push(c.end);
                            cur_open = c.end_exact;
                        }
                        None => {
                            flush(&mut cur, &mut pieces);
                            cur_open = false;
                        }
                    }
                }
                run_len += 1;
                prev = Some(*q);
            }
        }
    }
    flush(&mut cur, &mut pieces);
    if let (1, Some(q)) = (run_len, prev) {
        isolated.push(q);
    }
    isolated.retain(|&p| r.contains(p));
    (pieces, isolated)
}

/// A validated [`LinePlot`] with its axes.
struct PreparedLinePlot<'a> {
    plot: &'a LinePlot,
    x: Axis,
    y: Axis,
}

impl PreparedLinePlot<'_> {
    /// Legend rows of the named series, in series order.
    fn legend_entries(&self) -> Vec<LegendEntry> {
        self.plot
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.name.is_empty())
            .map(|(i, s)| LegendEntry {
                name: s.name.clone(),
                color: rgb(s.style.color.unwrap_or(palette(i))),
                glyph: match (s.style.line, s.style.marker) {
                    (LineKind::None, m) => Glyph::Marker(marker_radius(m)),
                    (l, m) => Glyph::Line {
                        dashed: l == LineKind::Dashed,
                        marker_px: if m == Marker::None { 0 } else { 3 },
                    },
                },
            })
            .collect()
    }

    /// Draw into `area`; `align` = (y label area, legend column) widths in px shared by
    /// stacked panels, so that their plot areas line up (`None`: this plot's own).
    fn draw(
        &self,
        area: &Area<'_>,
        title_pt: u32,
        align: Option<(u32, u32)>,
        path: &Path,
    ) -> Result<(), OutputError> {
        let de = |e: DrawingAreaErrorKind<std::io::Error>| drawing_error(path, e);
        let (plot, xa, ya) = (self.plot, &self.x, &self.y);
        let below_title = draw_title(area, &plot.title, title_pt, path)?;
        let entries = self.legend_entries();
        let (plot_area, legend_area) = split_for_legend(&below_title, &entries, align.map(|a| a.1));
        let mut chart = ChartBuilder::on(&plot_area)
            .margin(10)
            .margin_right(if legend_area.is_some() { 10 } else { 20 })
            .x_label_area_size(45)
            .y_label_area_size(align.map_or_else(|| ya.label_area_px(), |a| a.0))
            .build_cartesian_2d(xa.spec(), ya.spec())
            .map_err(de)?;
        let x_fmt = |v: &f64| xa.label(*v);
        let y_fmt = |v: &f64| ya.label(*v);
        chart
            .configure_mesh()
            .x_desc(&plot.x_label)
            .y_desc(&plot.y_label)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, TICK_PT))
            .axis_desc_style((FONT, AXIS_DESC_PT))
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(de)?;
        let rect = Rect {
            x0: xa.lo,
            x1: xa.hi,
            y0: ya.lo,
            y1: ya.hi,
        };

        // Shaded intervals first, so series are drawn over them.
        let shades: Vec<(f64, f64)> = plot
            .shaded
            .iter()
            .filter_map(|&(a, b)| {
                let (a, b) = (a.min(b), a.max(b));
                let pa = to_plot(xa.scale, a)
                    .unwrap_or(f64::NEG_INFINITY)
                    .max(rect.x0);
                let pb = to_plot(xa.scale, b)
                    .unwrap_or(f64::NEG_INFINITY)
                    .min(rect.x1);
                (pa < pb).then_some((pa, pb))
            })
            .collect();
        let shade_color = RGBColor(120, 150, 200).mix(0.18).filled();
        chart
            .draw_series(
                shades
                    .iter()
                    .map(|&(a, b)| Rectangle::new([(a, rect.y0), (b, rect.y1)], shade_color)),
            )
            .map_err(de)?;

        // Reference lines with their labels at the top, just right of the line.
        let ref_color = RGBColor(90, 90, 90);
        for r in &plot.ref_lines {
            let Some(px) = to_plot(xa.scale, r.x) else {
                continue;
            };
            if px < rect.x0 || px > rect.x1 {
                continue;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(px, rect.y0), (px, rect.y1)],
                    ref_color.mix(DASH_REF).stroke_width(1),
                )))
                .map_err(de)?;
            if !r.label.is_empty() {
                let style = TextStyle::from((FONT, TICK_PT - 1).into_font()).color(&ref_color);
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((px, rect.y1)) + Text::new(r.label.clone(), (4, 4), style),
                    ))
                    .map_err(de)?;
            }
        }

        for (i, s) in plot.series.iter().enumerate() {
            let color = rgb(s.style.color.unwrap_or(palette(i)));
            let line_style = if s.style.line == LineKind::Dashed {
                color.mix(DASH_SERIES).stroke_width(2)
            } else {
                color.stroke_width(2)
            };
            let pts: Vec<Option<(f64, f64)>> = s
                .points
                .iter()
                .map(|&(x, y)| Some((to_plot(xa.scale, x)?, to_plot(ya.scale, y)?)))
                .collect();
            let mut marker_pts: Vec<(f64, f64)> = Vec::new();
            if s.style.line != LineKind::None {
                let (pieces, isolated) = clip_polyline(&pts, &rect);
                marker_pts = isolated;
                chart
                    .draw_series(pieces.into_iter().map(|p| PathElement::new(p, line_style)))
                    .map_err(de)?;
            }
            if s.style.marker != Marker::None {
                marker_pts = pts
                    .iter()
                    .flatten()
                    .copied()
                    .filter(|&p| rect.contains(p))
                    .collect();
            }
            // One marker per pixel and series (see module comment).
            let mut seen = HashSet::new();
            marker_pts.retain(|p| seen.insert(chart.backend_coord(p)));
            let r = marker_radius(s.style.marker);
            chart
                .draw_series(
                    marker_pts
                        .into_iter()
                        .map(|p| Circle::new(p, r, color.filled())),
                )
                .map_err(de)?;
        }
        if let Some(a) = legend_area {
            draw_legend(&a, &entries, path)?;
        }
        Ok(())
    }
}

/// Marker radius, px (an isolated point of a line without markers gets the dot).
fn marker_radius(m: Marker) -> u32 {
    match m {
        Marker::Circle => 3,
        Marker::Dot | Marker::None => 2,
    }
}

#[cfg(test)]
mod tests {
    /// The incremental thinning gives `Series::thinned`'s points, fed in either order, with
    /// ties and gaps, for curves shorter and longer than twice the runs.
    #[test]
    fn thinned_curve_matches_thinned() {
        let mut state = 12345u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize
        };
        for &(count, buckets) in &[(7, 4), (9, 4), (100, 7), (1001, 10), (2500, 1000), (3, 1)] {
            let pts: Vec<(f64, f64)> = (0..count)
                .map(|i| {
                    let r = next() % 10;
                    // Few distinct values (ties), some gaps.
                    let y = if r == 0 { f64::NAN } else { (r % 4) as f64 };
                    (i as f64, y)
                })
                .collect();
            let want = Series::line("", pts.clone()).thinned(buckets).points;
            for descending in [false, true] {
                let mut c = ThinnedCurve::new(count, buckets);
                let order: Vec<usize> = if descending {
                    (0..count).rev().collect()
                } else {
                    (0..count).collect()
                };
                for i in order {
                    c.push(i, pts[i]);
                }
                let got = c.finish();
                assert_eq!(got.len(), want.len(), "{count} {buckets} {descending}");
                for (g, w) in got.iter().zip(&want) {
                    assert!(g.0.to_bits() == w.0.to_bits() && g.1.to_bits() == w.1.to_bits());
                }
            }
        }
    }

    use super::*;

    #[test]
    fn nice_ticks_cover_range_with_round_steps() {
        let (t, step) = nice_ticks(-0.05, 1.05);
        assert_eq!(step, 0.2);
        assert_eq!(t.first().copied(), Some(0.0));
        assert!(t.iter().all(|&v| (-0.05..=1.05).contains(&v)));
    }

    #[test]
    fn log_axis_labels_decades() {
        let a = Axis::log10(-0.2, 4.2);
        let labels: Vec<String> = a.ticks.iter().map(|&t| a.label(t)).collect();
        assert_eq!(labels, ["1", "10", "100", "1000", "10000"]);
        let b = Axis::log10(-6.1, -3.9);
        let labels: Vec<String> = b.ticks.iter().map(|&t| b.label(t)).collect();
        assert_eq!(labels, ["1e-6", "1e-5", "1e-4"]);
    }

    #[test]
    fn clipping_keeps_continuity_and_gaps() {
        let r = Rect {
            x0: 0.0,
            x1: 10.0,
            y0: 0.0,
            y1: 10.0,
        };
        let pts = [
            Some((1.0, 1.0)),
            Some((2.0, 2.0)),
            Some((3.0, 3.0)),
            None,
            Some((5.0, 5.0)),
            None,
            Some((6.0, 5.0)),
            Some((20.0, 5.0)),
        ];
        let (pieces, isolated) = clip_polyline(&pts, &r);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(pieces[1], vec![(6.0, 5.0), (10.0, 5.0)]);
        assert_eq!(isolated, vec![(5.0, 5.0)]);
    }
}
