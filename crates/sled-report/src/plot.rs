//! Small, generic line charts rendered to PNG or SVG with no system
//! libraries.
//!
//! A [`LineChart`] has a title, axis labels (write the unit into the label:
//! `"time (ms)"`), and any number of [`Series`], each solid or dashed, with a
//! legend. It renders to an SVG string ([`LineChart::render_svg`]), to PNG
//! bytes ([`LineChart::render_png`]), or to a file whose extension picks the
//! format ([`LineChart::save`]).
//!
//! ```no_run
//! use sled_report::plot::{LineChart, Series};
//! let measured = vec![(0.0, 0.0), (50.0, 3900.0), (100.0, 4100.0)];
//! let simulated = vec![(0.0, 0.0), (50.0, 4000.0), (100.0, 4027.0)];
//! LineChart::new("Belt load", "time (ms)", "load (lb)")
//!     .with_series(Series::dashed("measured", measured))
//!     .with_series(Series::solid("simulated", simulated))
//!     .save(std::path::Path::new("belt.svg"))?;
//! # Ok::<(), sled_report::plot::PlotError>(())
//! ```
//!
//! Text is drawn with DejaVu Sans, embedded in this crate
//! (`assets/DejaVuSans.ttf`, licence beside it) and registered with plotters
//! before the first drawing: plotters is built without its system-font
//! feature, and without a registered font drawing text on a bitmap panics.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use thiserror::Error;

/// The embedded font (DejaVu Sans 2.37, Bitstream Vera licence).
static FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name the charts ask plotters for.
const FONT_FAMILY: &str = "sans-serif";

/// Why a chart could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The chart has no series with at least one point.
    #[error("chart \"{0}\" has no data to plot")]
    NoData(String),
    /// A point is NaN or infinite.
    #[error("series \"{series}\" has a non-finite point at index {index}")]
    NonFinite {
        /// The series' legend name.
        series: String,
        /// Index of the first bad point.
        index: usize,
    },
    /// A given axis range is empty or not finite.
    #[error("{axis} range {lo}..{hi} is empty or not finite")]
    BadRange {
        /// "x" or "y".
        axis: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The image size is too small to draw into.
    #[error("image size {width}x{height} px is too small (at least 200x150)")]
    BadSize {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
    },
    /// The file extension is neither `.svg` nor `.png`.
    #[error("{}: unknown image format (use a .svg or .png file name)", .0.display())]
    UnknownFormat(PathBuf),
    /// The embedded font was refused (cannot happen with the shipped file).
    #[error("the embedded font could not be registered")]
    Font,
    /// plotters failed while drawing.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
    /// Writing the file failed.
    /// (The cause is in the text, so it is not also a `source`.)
    #[error("cannot write {}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
}

/// How a series is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStyle {
    /// A continuous line (simulated, computed).
    Solid,
    /// A dashed line (measured, reference, limits).
    Dashed,
    /// Shaded spans of the x axis over the whole plot height, e.g. where a
    /// measured curve was filled by interpolation: each point is a span
    /// `(from_x, to_x)`, not an (x, y) point, and takes no part in the y range.
    Band,
    /// A shaded area between two curves (a prediction corridor): the points
    /// are the closed outline, the upper curve forward then the lower one
    /// back ([`Series::area`]).
    Area,
    /// Horizontal bars from x = 0 (a tornado chart): each point `(x, y)` is
    /// a bar to `x` centred on `y`, 0.6 high.
    Bars,
}

/// An RGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// Colours given, in order, to series without one (Tableau 10).
pub const PALETTE: [Rgb; 10] = [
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
];

/// One line of a chart, with its legend name.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Solid or dashed.
    pub style: LineStyle,
    /// Colour; `None` takes the next one of [`PALETTE`].
    pub color: Option<Rgb>,
}

impl Series {
    /// A solid series.
    pub fn solid(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            style: LineStyle::Solid,
            color: None,
        }
    }

    /// A dashed series.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            style: LineStyle::Dashed,
            color: None,
        }
    }

    /// Shaded x spans `(from_x, to_x)` (see [`LineStyle::Band`]).
    pub fn bands(name: impl Into<String>, spans: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points: spans,
            style: LineStyle::Band,
            color: None,
        }
    }

    /// The area between `lower` and `upper` (same x values, in order),
    /// drawn translucent: a band behind the lines drawn after it.
    pub fn area(name: impl Into<String>, lower: &[(f64, f64)], upper: &[(f64, f64)]) -> Self {
        let mut points = upper.to_vec();
        points.extend(lower.iter().rev().copied());
        Series {
            name: name.into(),
            points,
            style: LineStyle::Area,
            color: None,
        }
    }

    /// Horizontal bars `(length, y)` from x = 0 (see [`LineStyle::Bars`]).
    pub fn bars(name: impl Into<String>, bars: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points: bars,
            style: LineStyle::Bars,
            color: None,
        }
    }

    /// The same series in `color`.
    pub fn color(mut self, color: Rgb) -> Self {
        self.color = Some(color);
        self
    }
}

/// A line chart: title, axis labels with units, series, optional ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// The lines, drawn in order.
    pub series: Vec<Series>,
    /// x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// y range; `None` fits the data (with 5 % headroom).
    pub y_range: Option<(f64, f64)>,
    /// Image width, px.
    pub width_px: u32,
    /// Image height, px.
    pub height_px: u32,
    /// Names for whole-number y ticks (a tornado chart's inputs): tick `k`
    /// is labelled `y_names[k]` when it exists, else by its number.
    pub y_names: Vec<String>,
}

/// (x range, y range) of a chart.
type Ranges = ((f64, f64), (f64, f64));

/// Output format, chosen by [`ImageFormat::from_path`] in [`LineChart::save`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Portable Network Graphics (RGB, 8 bit).
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl ImageFormat {
    /// The format named by `path`'s extension (`.png` or `.svg`, any case).
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(PlotError::UnknownFormat(path.to_path_buf())),
        }
    }
}

impl LineChart {
    /// An empty 1000×600 px chart.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LineChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            x_range: None,
            y_range: None,
            width_px: 1000,
            height_px: 600,
            y_names: Vec::new(),
        }
    }

    /// Labels whole-number y ticks with these names (see [`LineChart::y_names`]).
    pub fn with_y_names(mut self, names: Vec<String>) -> Self {
        self.y_names = names;
        self
    }

    /// Adds a series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Fixes the x range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Sets the image size in pixels.
    pub fn with_size(mut self, width_px: u32, height_px: u32) -> Self {
        self.width_px = width_px;
        self.height_px = height_px;
        self
    }

    /// Renders the chart as an SVG document.
    pub fn render_svg(&self) -> Result<String, PlotError> {
        let ranges = self.ranges()?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (self.width_px, self.height_px))
                .into_drawing_area();
            self.draw(&root, ranges)?;
        }
        Ok(svg)
    }

    /// Renders the chart as PNG file bytes.
    pub fn render_png(&self) -> Result<Vec<u8>, PlotError> {
        let ranges = self.ranges()?;
        let (w, h) = (self.width_px, self.height_px);
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root, ranges)?;
        }
        let image = image::RgbImage::from_raw(w, h, rgb)
            .ok_or_else(|| PlotError::Encode("buffer size does not match the image size".into()))?;
        let mut png = std::io::Cursor::new(Vec::new());
        image
            .write_to(&mut png, image::ImageOutputFormat::Png)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
        Ok(png.into_inner())
    }

    /// Renders the chart and writes it to `path`; the extension (`.svg` or
    /// `.png`) picks the format.
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        let bytes = match ImageFormat::from_path(path)? {
            ImageFormat::Svg => self.render_svg()?.into_bytes(),
            ImageFormat::Png => self.render_png()?,
        };
        std::fs::write(path, bytes).map_err(|cause| PlotError::Io {
            path: path.to_path_buf(),
            cause,
        })
    }

    /// Checks the data and works out both axis ranges.
    fn ranges(&self) -> Result<Ranges, PlotError> {
        if self.width_px < 200 || self.height_px < 150 {
            return Err(PlotError::BadSize {
                width: self.width_px,
                height: self.height_px,
            });
        }
        for s in &self.series {
            if let Some(index) = s
                .points
                .iter()
                .position(|(x, y)| !x.is_finite() || !y.is_finite())
            {
                return Err(PlotError::NonFinite {
                    series: s.name.clone(),
                    index,
                });
            }
        }
        let lines = || self.series.iter().filter(|s| s.style != LineStyle::Band);
        // A bar spans from x = 0 and 0.3 either side of its y.
        let points = || {
            lines().flat_map(|s| {
                let bars = s.style == LineStyle::Bars;
                s.points.iter().flat_map(move |&(x, y)| {
                    if bars {
                        vec![(0.0, y - 0.5), (x, y + 0.5)]
                    } else {
                        vec![(x, y)]
                    }
                })
            })
        };
        if points().next().is_none() {
            return Err(PlotError::NoData(self.title.clone()));
        }
        let span = |values: &mut dyn Iterator<Item = f64>| {
            values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
        };
        let x = match self.x_range {
            Some(r) => checked_range("x", r)?,
            None => widen(span(&mut points().map(|p| p.0)), 0.0),
        };
        let y = match self.y_range {
            Some(r) => checked_range("y", r)?,
            None => widen(span(&mut points().map(|p| p.1)), 0.05),
        };
        Ok((x, y))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        ((x0, x1), (y0, y1)): Ranges,
    ) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        ensure_font()?;
        root.fill(&WHITE).map_err(draw_error)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT_FAMILY, 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(self.y_label_area_px())
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_error)?;
        let mut mesh = chart.configure_mesh();
        if !self.y_names.is_empty() {
            // One tick per name (plotters picks whole steps for this count).
            mesh.y_labels(self.y_names.len() + 1);
        }
        mesh.x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FONT_FAMILY, 14))
            .axis_desc_style((FONT_FAMILY, 16))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| self.y_tick(*v))
            .draw()
            .map_err(draw_error)?;
        let mut next_color = PALETTE.iter().cycle();
        for s in &self.series {
            let Rgb(r, g, b) = s
                .color
                .or_else(|| next_color.next().copied())
                .unwrap_or(PALETTE[0]);
            let style = RGBColor(r, g, b).stroke_width(2);
            let legend_style = style;
            let points = s.points.iter().copied();
            if s.style == LineStyle::Band {
                let fill = RGBColor(r, g, b).mix(0.25).filled();
                chart
                    .draw_series(
                        points
                            .map(|(a, b)| Rectangle::new([(a.max(x0), y0), (b.min(x1), y1)], fill)),
                    )
                    .map_err(draw_error)?
                    .label(&s.name)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 21, y + 5)], fill));
                continue;
            }
            if s.style == LineStyle::Area {
                let fill = RGBColor(r, g, b).mix(0.2).filled();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        points.collect::<Vec<_>>(),
                        fill,
                    )))
                    .map_err(draw_error)?
                    .label(&s.name)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 21, y + 5)], fill));
                continue;
            }
            if s.style == LineStyle::Bars {
                let fill = RGBColor(r, g, b).filled();
                chart
                    .draw_series(
                        points.map(|(v, y)| Rectangle::new([(0.0, y - 0.3), (v, y + 0.3)], fill)),
                    )
                    .map_err(draw_error)?
                    .label(&s.name)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 21, y + 5)], fill));
                continue;
            }
            let annotation = match s.style {
                LineStyle::Solid => chart
                    .draw_series(LineSeries::new(points, style))
                    .map_err(draw_error)?,
                LineStyle::Dashed | LineStyle::Band | LineStyle::Area | LineStyle::Bars => chart
                    .draw_series(DashedLineSeries::new(points, 8, 5, style))
                    .map_err(draw_error)?,
            };
            let dashed = s.style == LineStyle::Dashed;
            annotation.label(&s.name).legend(move |(x, y)| {
                // The legend sample is two strokes, with a gap when dashed.
                let (first, second) = if dashed {
                    ((0, 8), (13, 21))
                } else {
                    ((0, 11), (10, 21))
                };
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(first.0, 0), (first.1, 0)], legend_style)
                    + PathElement::new(vec![(second.0, 0), (second.1, 0)], legend_style)
            });
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            // A tornado's longest bar is at the top; its shortest at the bottom.
            .position(if self.series.iter().any(|s| s.style == LineStyle::Bars) {
                SeriesLabelPosition::LowerRight
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(draw_error)?;
        root.present().map_err(draw_error)?;
        Ok(())
    }
}

impl LineChart {
    /// Room for the y tick labels: wide enough for the longest name.
    fn y_label_area_px(&self) -> u32 {
        let longest = self.y_names.iter().map(|n| n.chars().count()).max();
        longest.map_or(72, |n| (n as u32 * 9 + 48).max(72))
    }

    /// A y tick's text: its name for a whole number with one, else the number.
    fn y_tick(&self, v: f64) -> String {
        let k = v.round();
        if !self.y_names.is_empty() {
            if (v - k).abs() > 1e-9 || k < 0.0 {
                return String::new();
            }
            return self.y_names.get(k as usize).cloned().unwrap_or_default();
        }
        tick_label(v)
    }
}

/// Registers the embedded font once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF).is_ok());
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

fn draw_error<E: fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

/// A tick value without trailing zeros: 4000, 2.5, 0.125.
fn tick_label(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

fn checked_range(axis: &'static str, (lo, hi): (f64, f64)) -> Result<(f64, f64), PlotError> {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok((lo, hi))
    } else {
        Err(PlotError::BadRange { axis, lo, hi })
    }
}

/// Pads a data span by `headroom` of its width (and a degenerate span by 1).
fn widen((lo, hi): (f64, f64), headroom: f64) -> (f64, f64) {
    if hi > lo {
        let pad = (hi - lo) * headroom;
        (lo - pad, hi + pad)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        (lo - pad, hi + pad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> LineChart {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 2.0).collect();
        LineChart::new("Belt load, pulse 3", "time (ms)", "load (lb)")
            .with_series(Series::dashed(
                "measured",
                t.iter().map(|&x| (x, 4000.0 * (x / 200.0).sin())).collect(),
            ))
            .with_series(Series::solid(
                "simulated",
                t.iter().map(|&x| (x, 4027.0 * (x / 190.0).sin())).collect(),
            ))
            .with_size(640, 400)
    }

    #[test]
    fn png_has_signature_and_size() {
        let png = chart().render_png().unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR is the first chunk: width and height, big-endian.
        assert_eq!(&png[12..16], b"IHDR");
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 640);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 400);
        // Not a blank image: text and lines make it compress poorly.
        assert!(png.len() > 5_000, "{} bytes", png.len());
    }

    #[test]
    fn svg_contains_series_and_labels() {
        let svg = chart().render_svg().unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        for text in [
            "Belt load, pulse 3",
            "time (ms)",
            "load (lb)",
            "measured",
            "simulated",
        ] {
            assert!(svg.contains(text), "missing {text}");
        }
        // The dashed series is drawn as many short segments, the solid one as one polyline.
        assert!(svg.matches("<polyline").count() >= 2);
    }

    #[test]
    fn an_area_is_one_polygon_between_its_curves_and_widens_the_y_range() {
        let lower: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64 * 20.0, -5000.0)).collect();
        let upper: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64 * 20.0, 5000.0)).collect();
        let area = Series::area("90 % band", &lower, &upper);
        assert_eq!(area.points.len(), 22);
        assert_eq!(area.points[10], (200.0, 5000.0));
        assert_eq!(area.points[11], (200.0, -5000.0));
        let chart = chart().with_series(area);
        let (_, (y0, y1)) = chart.ranges().unwrap();
        assert!(y0 < -5000.0 && y1 > 5000.0, "{y0} {y1}");
        let svg = chart.render_svg().unwrap();
        assert!(svg.contains("90 % band"));
        assert_eq!(svg.matches("<polygon").count(), 1, "one area");
    }

    #[test]
    fn bars_run_from_zero_and_name_their_ticks() {
        let chart = LineChart::new("Tornado", "rank correlation", "reading")
            .with_x_range(-1.0, 1.0)
            .with_y_range(-0.6, 2.6)
            .with_y_names(vec!["FOOTC".into(), "EL7".into(), "ELB".into()])
            .with_series(Series::bars("raises", vec![(0.4, 1.0)]))
            .with_series(Series::bars("lowers", vec![(-0.64, 2.0), (-0.1, 0.0)]));
        let svg = chart.render_svg().unwrap();
        for name in ["FOOTC", "EL7", "ELB", "raises", "lowers"] {
            assert!(svg.contains(name), "missing {name}");
        }
        assert_eq!(chart.y_tick(1.0), "EL7");
        assert_eq!(chart.y_tick(0.5), "");
        // Three bars and two legend samples, besides the background.
        assert!(svg.matches("<rect").count() >= 5);
    }

    #[test]
    fn bands_shade_x_spans_and_leave_the_y_range_alone() {
        let plain = chart();
        let shaded = chart().with_series(Series::bands(
            "interpolated (3 missing samples)",
            vec![(20.0, 26.0), (150.0, 152.0)],
        ));
        assert_eq!(plain.ranges().unwrap(), shaded.ranges().unwrap());
        let svg = shaded.render_svg().unwrap();
        assert!(svg.contains("interpolated (3 missing samples)"));
        let rects = |svg: &str| svg.matches("<rect").count();
        // Two spans and the legend's sample.
        assert_eq!(rects(&svg), rects(&plain.render_svg().unwrap()) + 3);
    }

    #[test]
    fn tick_labels_drop_trailing_zeros() {
        assert_eq!(tick_label(4000.0), "4000");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(-0.00001), "0");
        assert_eq!(tick_label(0.125), "0.125");
    }

    #[test]
    fn bad_charts_are_refused() {
        let empty = LineChart::new("t", "x", "y");
        assert!(matches!(empty.render_svg(), Err(PlotError::NoData(_))));
        let nan =
            LineChart::new("t", "x", "y").with_series(Series::solid("s", vec![(0.0, f64::NAN)]));
        assert!(matches!(
            nan.render_png(),
            Err(PlotError::NonFinite { index: 0, .. })
        ));
        let range = chart().with_y_range(5.0, 5.0);
        assert!(matches!(
            range.render_svg(),
            Err(PlotError::BadRange { axis: "y", .. })
        ));
        assert!(matches!(
            chart().with_size(10, 10).render_svg(),
            Err(PlotError::BadSize { .. })
        ));
        assert!(matches!(
            chart().save(Path::new("/tmp/x.jpeg")),
            Err(PlotError::UnknownFormat(_))
        ));
    }
}
