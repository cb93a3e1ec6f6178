//! # depthmine-plot
//!
//! The charts of depthmine's reports, drawn once by plotters into both formats: an SVG for
//! the web and a PNG for papers and terminals. Everything takes plain numbers; nothing here
//! knows about QANet or mining.

#![warn(missing_docs)]

use plotters::coord::Shift;
use plotters::prelude::*;

/// Why a chart could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing failed.
    #[error("plotting failed: {0}")]
    Draw(String),
    /// Encoding the PNG failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

fn draw_err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// One chart in both formats.
#[derive(Debug, Clone)]
pub struct Chart {
    /// The chart as SVG.
    pub svg: String,
    /// The chart as PNG bytes.
    pub png: Vec<u8>,
}

/// A named line, colour as RGB.
#[derive(Debug, Clone)]
pub struct Series {
    /// Its legend label.
    pub name: String,
    /// The points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Its colour.
    pub rgb: (u8, u8, u8),
    /// Drawn thicker (the method being shown, against its baselines).
    pub bold: bool,
}

/// Counts of `values` in `bins` equal bins over [lo, hi]: (from, to, count). Values outside
/// the range go to the end bins; non-finite values are skipped.
pub fn histogram(values: &[f64], bins: usize, lo: f64, hi: f64) -> Vec<(f64, f64, usize)> {
    let bins = bins.max(1);
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let mut counts = vec![0usize; bins];
    for &v in values.iter().filter(|v| v.is_finite()) {
        let k = (((v - lo) / span) * bins as f64).floor().clamp(0.0, (bins - 1) as f64) as usize;
        counts[k] += 1;
    }
    counts
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            (
                lo + span * k as f64 / bins as f64,
                lo + span * (k + 1) as f64 / bins as f64,
                c,
            )
        })
        .collect()
}

/// White background, title, axes with labels and a light grid: the frame both charts share.
macro_rules! chart_frame {
    ($root:expr, $title:expr, $x:expr, $y:expr, $x_label:expr, $y_label:expr) => {{
        $root.fill(&WHITE).map_err(draw_err)?;
        let mut chart = ChartBuilder::on($root)
            .caption($title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d($x, $y)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc($x_label)
            .y_desc($y_label)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(draw_err)?;
        chart
    }};
}

/// The legend box of a chart's labelled series.
macro_rules! chart_legend {
    ($chart:expr, $position:expr) => {
        $chart
            .configure_series_labels()
            .position($position)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?
    };
}

/// Lines over a shared x/y range (y padded by 2 %).
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<Chart, PlotError> {
    let xs = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .filter(|v| v.is_finite());
    let ys = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite());
    let range = |it: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo < hi {
            (lo, hi)
        } else {
            (0.0, 1.0)
        }
    };
    let (x0, x1) = range(&mut xs.into_iter());
    let (y0, y1) = range(&mut ys.into_iter());
    let pad = 0.02 * (y1 - y0);
    macro_rules! body {
        ($root:expr) => {{
            let mut chart = chart_frame!($root, title, x0..x1, (y0 - pad)..(y1 + pad), x_label, y_label);
            for s in series {
                let colour = RGBColor(s.rgb.0, s.rgb.1, s.rgb.2);
                let style = colour.stroke_width(if s.bold { 3 } else { 1 });
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied().filter(|p| p.1.is_finite()),
                        style,
                    ))
                    .map_err(draw_err)?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            }
            chart_legend!(chart, SeriesLabelPosition::UpperRight);
            Ok(())
        }};
    }
    render_with(|r| body!(r), |r| body!(r))
}

/// A histogram of `values` in `bins` bins over their range (and `marker`'s), with a vertical
/// red line at the marker (e.g. the mining threshold τ).
pub fn histogram_chart(
    title: &str,
    x_label: &str,
    values: &[f64],
    bins: usize,
    range: Option<(f64, f64)>,
    marker: Option<(f64, &str)>,
) -> Result<Chart, PlotError> {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (mut lo, mut hi) =
        range.unwrap_or_else(|| finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v))));
    if let Some((m, _)) = marker {
        (lo, hi) = (lo.min(m), hi.max(m));
    }
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        (lo, hi) = (lo.min(0.0) - 0.5, hi.max(0.0) + 0.5);
    }
    let counts = histogram(values, bins, lo, hi);
    let max = counts.iter().map(|c| c.2).max().unwrap_or(1).max(1);
    macro_rules! body {
        ($root:expr) => {{
            let mut chart = chart_frame!($root, title, lo..hi, 0.0..(max as f64 * 1.08), x_label, "count");
            chart
                .draw_series(
                    counts
                        .iter()
                        .map(|&(a, b, c)| Rectangle::new([(a, 0.0), (b, c as f64)], RGBColor(59, 120, 194).filled())),
                )
                .map_err(draw_err)?;
            if let Some((m, label)) = marker {
                let red = RGBColor(214, 39, 40);
                chart
                    .draw_series(LineSeries::new(
                        vec![(m, 0.0), (m, max as f64 * 1.08)],
                        red.stroke_width(2),
                    ))
                    .map_err(draw_err)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
                chart_legend!(chart, SeriesLabelPosition::UpperLeft);
            }
            Ok(())
        }};
    }
    render_with(|r| body!(r), |r| body!(r))
}

const SIZE: (u32, u32) = (800, 480);

/// Draws with `svg` into an SVG string and with `bitmap` into a PNG (the same drawing code,
/// instantiated per backend).
fn render_with(
    svg_draw: impl Fn(&DrawingArea<SVGBackend, Shift>) -> Result<(), PlotError>,
    bitmap_draw: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> Result<(), PlotError>,
) -> Result<Chart, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        svg_draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        bitmap_draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut png = Vec::new();
    image::RgbImage::from_raw(SIZE.0, SIZE.1, rgb)
        .ok_or_else(|| PlotError::Png("buffer size".into()))?
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| PlotError::Png(e.to_string()))?;
    Ok(Chart { svg, png })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_every_finite_value_once() {
        let v = [0.0, 0.1, 0.5, 0.99, 1.0, f64::NAN, -3.0];
        let h = histogram(&v, 4, 0.0, 1.0);
        assert_eq!(h.iter().map(|b| b.2).collect::<Vec<_>>(), vec![3, 0, 1, 2]);
        assert_eq!((h[0].0, h[3].1), (0.0, 1.0));
    }

    #[test]
    fn charts_come_in_both_formats() {
        let s = Series {
            name: "a".into(),
            points: (0..100).map(|i| (f64::from(i), f64::from(i).sqrt())).collect(),
            rgb: (200, 0, 0),
            bold: true,
        };
        let c = line_chart("t", "x", "y", &[s]).expect("drawn");
        assert!(c.svg.starts_with("<svg") && c.svg.contains("polyline"));
        let img = image::load_from_memory(&c.png).expect("a PNG").to_rgb8();
        assert_eq!(img.dimensions(), SIZE);
        assert!(img.pixels().any(|p| p.0 == [200, 0, 0]), "the line is drawn");
        let h = histogram_chart("h", "score", &[1.0, 2.0, 2.5, 3.0], 10, None, Some((2.2, "τ"))).expect("drawn");
        assert!(h.svg.contains("τ"));
        assert!(image::load_from_memory(&h.png).is_ok());
    }
}
