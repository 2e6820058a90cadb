//! The pictures feedlab writes, drawn with plotters: a [`Figure`] is a grid of
//! [`Chart`]s described as data (lines, bands, shaded spans, markers), rendered with
//! axes, ticks, units and legends in DejaVu Sans (shipped in `assets/fonts`, so no
//! system font is looked up), and saved as PNG and SVG side by side, atomically.

use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::Path;

/// An RGB colour.
pub type Rgb = [u8; 3];

const FONT: &str = "sans-serif";
const INK: RGBColor = RGBColor(30, 30, 30);

/// A polyline, in the legend when it has a label.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend text.
    pub label: Option<String>,
    /// Colour.
    pub colour: Rgb,
    /// Width, px.
    pub width: u32,
    /// Dashed.
    pub dashed: bool,
    /// (x, y) in data coordinates.
    pub points: Vec<(f64, f64)>,
}

impl Line {
    /// A solid line without a legend entry.
    pub fn new(colour: Rgb, width: u32, points: Vec<(f64, f64)>) -> Line {
        Line { label: None, colour, width, dashed: false, points }
    }

    /// With a legend entry.
    pub fn labelled(mut self, label: impl Into<String>) -> Line {
        self.label = Some(label.into());
        self
    }

    /// Dashed.
    pub fn dashed(mut self) -> Line {
        self.dashed = true;
        self
    }
}

/// How a marker looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A filled dot of this radius, px.
    Dot(u32),
    /// A vertical bar of this half-height, px.
    Bar(u32),
}

/// Markers of one colour, in the legend when labelled.
#[derive(Debug, Clone)]
pub struct Markers {
    /// Legend text.
    pub label: Option<String>,
    /// Colour.
    pub colour: Rgb,
    /// Shape.
    pub shape: Shape,
    /// (x, y) in data coordinates.
    pub points: Vec<(f64, f64)>,
}

/// The area between `lo` and `hi` over x, filled.
#[derive(Debug, Clone)]
pub struct Band {
    /// Colour (drawn at 35% opacity).
    pub colour: Rgb,
    /// (x, lo, hi).
    pub points: Vec<(f64, f64, f64)>,
}

/// Tick labels of an axis whose integer positions are categories.
#[derive(Debug, Clone, Default)]
pub struct Categories(pub Vec<String>);

/// One chart: axes with their ranges and descriptions, and what is drawn on them.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Caption above the chart.
    pub caption: String,
    /// x axis description, with its unit.
    pub x_label: String,
    /// y axis description, with its unit.
    pub y_label: String,
    /// x range.
    pub x_range: Range<f64>,
    /// y range.
    pub y_range: Range<f64>,
    /// Category names at x = 0, 1, ... instead of numbers.
    pub x_categories: Option<Categories>,
    /// Category names at y = 0, 1, ... instead of numbers.
    pub y_categories: Option<Categories>,
    /// Shaded x intervals (x0, x1) over the whole height, e.g. labelled anomalies.
    pub spans: Vec<(f64, f64, Rgb)>,
    /// Filled bands.
    pub bands: Vec<Band>,
    /// Lines.
    pub lines: Vec<Line>,
    /// Markers.
    pub markers: Vec<Markers>,
    /// Where the legend goes (none when nothing is labelled).
    pub legend: SeriesLabelPosition,
}

impl Chart {
    /// An empty chart on the given ranges.
    pub fn new(caption: impl Into<String>, (x_label, y_label): (&str, &str), x_range: Range<f64>, y_range: Range<f64>) -> Chart {
        Chart {
            caption: caption.into(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            x_range: widen(x_range),
            y_range: widen(y_range),
            x_categories: None,
            y_categories: None,
            spans: Vec::new(),
            bands: Vec::new(),
            lines: Vec::new(),
            markers: Vec::new(),
            legend: SeriesLabelPosition::LowerRight,
        }
    }

    /// A chart on the unit square (ROC and precision-recall curves).
    pub fn unit(caption: impl Into<String>, labels: (&str, &str)) -> Chart {
        Chart::new(caption, labels, 0.0..1.0, 0.0..1.0)
    }
}

/// A range with room: an empty or non-finite range becomes one around its value.
fn widen(r: Range<f64>) -> Range<f64> {
    let (lo, hi) = if r.start.is_finite() && r.end.is_finite() { (r.start.min(r.end), r.start.max(r.end)) } else { (0.0, 1.0) };
    if hi - lo > 1e-12 { lo..hi } else { lo - 0.5..hi + 0.5 }
}

/// The (min, max) of `values` (finite ones), with `pad` of the span added both sides.
pub fn extent(values: impl IntoIterator<Item = f64>, pad: f64) -> Range<f64> {
    let (lo, hi) = values.into_iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return 0.0..1.0;
    }
    let span = (hi - lo).max(1e-9);
    lo - pad * span..hi + pad * span
}

/// A picture: a title over a grid of charts, filled row by row.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Size, px.
    pub size: (u32, u32),
    /// Title.
    pub title: String,
    /// Rows and columns of the grid.
    pub grid: (usize, usize),
    /// The charts, row by row (fewer than the cells leaves the last ones empty).
    pub charts: Vec<Chart>,
    /// A line of explanation under the charts.
    pub footnote: Option<String>,
    /// A label per grid row, in a strip left of the charts.
    pub row_labels: Option<Vec<String>>,
}

impl Figure {
    /// Saves the figure as a PNG at `path` and an SVG beside it (same name, `.svg`).
    pub fn save(&self, path: &Path) -> Result<()> {
        register_font();
        let (w, h) = self.size;
        let mut pixels = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, self.size).into_drawing_area();
            self.render(&root).map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
            root.present().map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
        }
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            self.render(&root).map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.with_extension("svg").display()))?;
            root.present().map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.with_extension("svg").display()))?;
        }
        feedlab_dataset::atomic::write_file(
            path,
            &encode_png(&pixels, self.size).with_context(|| format!("encoding {}", path.display()))?,
        )?;
        feedlab_dataset::atomic::write_file(&path.with_extension("svg"), svg.as_bytes())?;
        Ok(())
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let body = root.titled(&self.title, (FONT, 22).into_font().color(&INK))?;
        let body = match &self.footnote {
            Some(note) => {
                let (_, h) = body.dim_in_pixel();
                let (charts, foot) = body.split_vertically(h.saturating_sub(24));
                foot.draw_text(note, &(FONT, 14).into_font().color(&INK), (12, 4))?;
                charts
            }
            None => body,
        };
        let body = match &self.row_labels {
            Some(labels) => {
                let width = 24 + 8 * labels.iter().map(String::len).max().unwrap_or(0) as u32;
                let (strip, charts) = body.split_horizontally(width);
                for (area, label) in strip.split_evenly((self.grid.0, 1)).iter().zip(labels) {
                    let (_, h) = area.dim_in_pixel();
                    area.draw_text(label, &(FONT, 15).into_font().color(&INK), (8, h as i32 / 2 - 8))?;
                }
                charts
            }
            None => body,
        };
        for (area, chart) in body.split_evenly(self.grid).iter().zip(&self.charts) {
            draw_chart(area, chart)?;
        }
        Ok(())
    }
}

fn colour(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn category_label(categories: &Categories, v: f64) -> String {
    let k = v.round();
    if (v - k).abs() > 1e-6 || k < 0.0 {
        return String::new();
    }
    categories.0.get(k as usize).cloned().unwrap_or_default()
}

fn number_label(v: f64) -> String {
    let a = v.abs();
    // Rounding residue of a zero tick.
    if a < 1e-12 {
        return "0".into();
    }
    if a != 0.0 && !(1e-3..1e5).contains(&a) { format!("{v:.1e}") } else { format!("{}", (v * 1e4).round() / 1e4) }
}

fn draw_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, chart: &Chart) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let y_label_width = chart.y_categories.as_ref().map_or(64, |c| 16 + 7 * c.0.iter().map(String::len).max().unwrap_or(4) as u32);
    let mut c = ChartBuilder::on(area)
        .caption(&chart.caption, (FONT, 16).into_font().color(&INK))
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(y_label_width)
        .build_cartesian_2d(chart.x_range.clone(), chart.y_range.clone())?;
    let x_format = |v: &f64| chart.x_categories.as_ref().map_or_else(|| number_label(*v), |c| category_label(c, *v));
    let y_format = |v: &f64| chart.y_categories.as_ref().map_or_else(|| number_label(*v), |c| category_label(c, *v));
    let ticks = |categories: &Option<Categories>, range: &Range<f64>| {
        categories.as_ref().map_or(8, |_| (range.end - range.start).round() as usize + 1)
    };
    c.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .x_labels(ticks(&chart.x_categories, &chart.x_range))
        .y_labels(ticks(&chart.y_categories, &chart.y_range))
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .label_style((FONT, 13).into_font().color(&INK))
        .axis_desc_style((FONT, 14).into_font().color(&INK))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let (y0, y1) = (chart.y_range.start, chart.y_range.end);
    c.draw_series(chart.spans.iter().map(|&(a, b, col)| Rectangle::new([(a, y0), (b, y1)], colour(col).mix(0.18).filled())))?;
    for band in &chart.bands {
        let mut outline: Vec<(f64, f64)> = band.points.iter().map(|&(x, lo, _)| (x, lo)).collect();
        outline.extend(band.points.iter().rev().map(|&(x, _, hi)| (x, hi)));
        c.draw_series(std::iter::once(Polygon::new(outline, colour(band.colour).mix(0.35).filled())))?;
    }
    let mut labelled = false;
    for line in &chart.lines {
        let style = colour(line.colour).stroke_width(line.width);
        let clipped = line.points.iter().map(|&(x, y)| (x, y.clamp(y0, y1)));
        let drawn = if line.dashed {
            c.draw_series(DashedLineSeries::new(clipped, 8, 5, style))?
        } else {
            c.draw_series(LineSeries::new(clipped, style))?
        };
        if let Some(label) = &line.label {
            labelled = true;
            let legend = colour(line.colour).stroke_width(3);
            drawn.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], legend));
        }
    }
    for m in &chart.markers {
        let col = colour(m.colour);
        let drawn = match m.shape {
            Shape::Dot(r) => c.draw_series(m.points.iter().map(|&p| Circle::new(p, r, col.mix(0.9).filled())))?,
            Shape::Bar(h) => c.draw_series(
                m.points.iter().map(|&p| EmptyElement::at(p) + Rectangle::new([(-1, -(h as i32)), (1, h as i32)], col.filled())),
            )?,
        };
        if let Some(label) = &m.label {
            labelled = true;
            let shape = m.shape;
            drawn.label(label).legend(move |(x, y)| match shape {
                Shape::Dot(_) => EmptyElement::at((x + 10, y)) + Rectangle::new([(-4, -4), (4, 4)], col.filled()),
                Shape::Bar(_) => EmptyElement::at((x + 10, y)) + Rectangle::new([(-1, -7), (1, 7)], col.filled()),
            });
        }
    }
    if labelled {
        c.configure_series_labels()
            .position(chart.legend.clone())
            .label_font((FONT, 13).into_font().color(&INK))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(190, 190, 190))
            .draw()?;
    }
    Ok(())
}

/// Registers the shipped DejaVu Sans as the figures' font, once.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType file compiled in; a failure would only mean text
        // is missing from the pictures, which the picture tests catch.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../assets/fonts/DejaVuSans.ttf"));
    });
}

fn encode_png(pixels: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(pixels)?;
    writer.finish()?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> Figure {
        let mut chart = Chart::new("a chart", ("time (s)", "force (N)"), 0.0..10.0, -1.0..1.0);
        chart.lines.push(
            Line::new([214, 39, 40], 2, (0..100).map(|i| (f64::from(i) / 10.0, (f64::from(i) / 10.0).sin())).collect()).labelled("sine"),
        );
        chart.spans.push((2.0, 3.0, [214, 39, 40]));
        Figure {
            size: (640, 400),
            title: "TITLE of the figure".into(),
            grid: (1, 1),
            charts: vec![chart],
            footnote: Some("a note".into()),
            row_labels: None,
        }
    }

    #[test]
    fn a_figure_is_saved_as_png_and_svg_with_its_size_and_readable_text() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("f.png");
        figure().save(&path).expect("saved");
        let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).expect("png")));
        let mut reader = decoder.read_info().expect("png header");
        let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut pixels).expect("png data");
        assert_eq!((info.width, info.height), (640, 400));
        // The title is drawn with the shipped font: dark pixels in the top band, centred.
        let dark = |x0: usize, x1: usize, y0: usize, y1: usize| {
            (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y))).filter(|&(x, y)| pixels[(y * 640 + x) * 3] < 100).count()
        };
        assert!(dark(200, 440, 0, 30) > 100, "no title text drawn");
        assert_eq!(dark(0, 150, 0, 30), 0, "the title is not centred");
        // Axis tick values are drawn left of the chart (the y axis runs from -1 to 1).
        assert!(dark(0, 70, 60, 360) > 50, "no y tick labels");
        let svg = std::fs::read_to_string(path.with_extension("svg")).expect("svg");
        for text in ["TITLE of the figure", "time (s)", "force (N)", "sine", "a note", "0.5"] {
            assert!(svg.contains(text), "`{text}` not in the SVG");
        }
    }

    #[test]
    fn tick_labels_read_as_numbers_and_categories() {
        assert_eq!(number_label(-2.8e-17), "0");
        assert_eq!(number_label(0.25), "0.25");
        assert_eq!(number_label(120000.0), "1.2e5");
        let c = Categories(vec!["a".into(), "b".into()]);
        assert_eq!((category_label(&c, 1.0), category_label(&c, 0.5), category_label(&c, 2.0)), ("b".into(), String::new(), String::new()));
    }
}
