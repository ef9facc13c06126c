//! The time-against-error plot of `ashlight bench` (S19): one PNG per scene, x = median GPU ms,
//! y = FLIP mean, one point per sweep point, the Pareto front as a line through its points.
//!
//! Drawn with `plotters` into an in-memory RGB buffer and saved with `image`. `plotters` is built
//! without font support (its font backends need system libraries, and without one any text
//! it draws panics), so no `plotters` text is ever drawn: the labels are drawn here with a small
//! built-in 5×7 pixel font (upper case, digits, a little punctuation).

use std::path::Path;

use anyhow::{Context, anyhow};
use plotters::prelude::*;

use super::pareto::front_order;

/// One point on the plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotPoint {
    pub time_ms: f64,
    pub error: f64,
    pub pareto: bool,
    /// Drawn beside Pareto points.
    pub label: String,
}

const WIDTH: u32 = 960;
const HEIGHT: u32 = 640;
const MARGIN_LEFT: u32 = 90;
const MARGIN_RIGHT: u32 = 40;
const MARGIN_TOP: u32 = 60;
const MARGIN_BOTTOM: u32 = 70;

const FRONT: RGBColor = RGBColor(200, 30, 40);
const OTHER: RGBColor = RGBColor(110, 120, 140);
const GRID: RGBColor = RGBColor(225, 225, 230);
const INK: RGBColor = RGBColor(20, 20, 25);

/// Write the plot of `points` to `path` (PNG). Points with a non-finite coordinate are left out.
pub fn plot_time_vs_error(path: &Path, title: &str, points: &[PlotPoint]) -> anyhow::Result<()> {
    let buffer = draw(title, points).map_err(|e| anyhow!("drawing {}: {e}", path.display()))?;
    image::save_buffer_with_format(path, &buffer, WIDTH, HEIGHT, image::ColorType::Rgb8, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

fn draw(title: &str, points: &[PlotPoint]) -> DrawResult<Vec<u8>> {
    let finite: Vec<&PlotPoint> = points.iter().filter(|p| p.time_ms.is_finite() && p.error.is_finite()).collect();
    // Time from 0, so ratios can be read off the axis; error over the measured range.
    let max_time = finite.iter().map(|p| p.time_ms).fold(0.0f64, f64::max);
    let x_range = 0.0..if max_time > 0.0 { max_time * 1.08 } else { 1.0 };
    let (lo, hi) =
        finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.error), hi.max(p.error)));
    let y_range = if lo.is_finite() && hi > lo {
        let pad = (hi - lo) * 0.1;
        (lo - pad).max(0.0)..hi + pad
    } else if lo.is_finite() {
        (lo * 0.9).max(0.0)..(lo * 1.1).max(lo + 1e-3)
    } else {
        0.0..1.0
    };

    let mut buffer = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .margin_left(MARGIN_LEFT)
            .margin_right(MARGIN_RIGHT)
            .margin_top(MARGIN_TOP)
            .margin_bottom(MARGIN_BOTTOM)
            .build_cartesian_2d(x_range.clone(), y_range.clone())?;

        let x_ticks = ticks(x_range.start, x_range.end);
        let y_ticks = ticks(y_range.start, y_range.end);
        chart
            .draw_series(x_ticks.iter().map(|&x| PathElement::new(vec![(x, y_range.start), (x, y_range.end)], GRID)))?;
        chart
            .draw_series(y_ticks.iter().map(|&y| PathElement::new(vec![(x_range.start, y), (x_range.end, y)], GRID)))?;
        let (x0, y0) = chart.backend_coord(&(x_range.start, y_range.start));
        let (x1, y1) = chart.backend_coord(&(x_range.end, y_range.end));
        root.draw(&Rectangle::new([(x0, y1), (x1, y0)], INK.stroke_width(1)))?;

        // Tick labels.
        let x_decimals = decimals(&x_ticks);
        for &x in &x_ticks {
            let (px, py) = chart.backend_coord(&(x, y_range.start));
            let text = format!("{x:.x_decimals$}");
            root.draw(&PathElement::new(vec![(px, py), (px, py + 5)], INK))?;
            text_at(&root, px - text_width(&text, 2) / 2, py + 10, &text, 2, INK)?;
        }
        let y_decimals = decimals(&y_ticks);
        for &y in &y_ticks {
            let (px, py) = chart.backend_coord(&(x_range.start, y));
            let text = format!("{y:.y_decimals$}");
            root.draw(&PathElement::new(vec![(px - 5, py), (px, py)], INK))?;
            text_at(&root, px - 10 - text_width(&text, 2), py - 7, &text, 2, INK)?;
        }
        let x_title = "GPU TIME, MS (MEDIAN, SHADOW + MAIN PASSES)";
        text_at(&root, (x0 + x1) / 2 - text_width(x_title, 2) / 2, y0 + 40, x_title, 2, INK)?;
        text_at(&root, x0, y1 - 22, "FLIP MEAN (LOWER IS BETTER)", 2, INK)?;
        text_at(&root, x0, 12, title, 3, INK)?;

        // Every point, then the front's line and its points on top.
        chart.draw_series(PointSeries::<_, _, Circle<_, _>, _>::new(
            finite.iter().filter(|p| !p.pareto).map(|p| (p.time_ms, p.error)),
            4,
            OTHER.filled(),
        ))?;
        let coords: Vec<(f64, f64)> = finite.iter().map(|p| (p.time_ms, p.error)).collect();
        let on_front: Vec<bool> = finite.iter().map(|p| p.pareto).collect();
        let order = front_order(&coords, &on_front);
        chart.draw_series(LineSeries::new(order.iter().map(|&i| coords[i]), FRONT.stroke_width(2)))?;
        chart.draw_series(PointSeries::<_, _, Circle<_, _>, _>::new(
            order.iter().map(|&i| coords[i]),
            5,
            FRONT.filled(),
        ))?;
        for &i in &order {
            let (px, py) = chart.backend_coord(&coords[i]);
            text_at(&root, px + 8, py - 12, &finite[i].label, 1, FRONT)?;
        }

        // Legend, top right inside the plot.
        let legend_x = x1 - 190;
        let legend_y = y1 + 12;
        root.draw(&Circle::new((legend_x, legend_y + 6), 5, FRONT.filled()))?;
        text_at(&root, legend_x + 12, legend_y, "PARETO FRONT", 2, INK)?;
        root.draw(&Circle::new((legend_x, legend_y + 28), 4, OTHER.filled()))?;
        text_at(&root, legend_x + 12, legend_y + 22, "OTHER POINTS", 2, INK)?;
        if finite.is_empty() {
            text_at(&root, (x0 + x1) / 2 - 120, (y0 + y1) / 2, "NO MEASURED POINTS", 2, FRONT)?;
        }
        root.present()?;
    }
    Ok(buffer)
}

/// Round tick positions (steps of 1, 2 or 5 × 10^k) covering `lo..=hi`: the largest such step
/// that still gives at least four ticks.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let magnitude = 10f64.powf((span / 4.0).log10().floor());
    let step = [5.0, 2.0, 1.0, 0.5, 0.2, 0.1]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| (hi / s).floor() - (lo / s).ceil() >= 3.0)
        .unwrap_or(0.1 * magnitude);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// Decimals needed to tell the ticks apart (a step of 0.005 needs 3).
fn decimals(ticks: &[f64]) -> usize {
    let step = match ticks {
        [a, b, ..] => b - a,
        _ => return 3,
    };
    (-step.log10() - 1e-6).ceil().clamp(0.0, 9.0) as usize
}

/// Width in pixels of `text` at `scale` (6 pixels per character per scale, less the last gap).
fn text_width(text: &str, scale: i32) -> i32 {
    let n = text.chars().count() as i32;
    if n == 0 { 0 } else { (n * 6 - 1) * scale }
}

/// Draw `text` with its top-left corner at (x, y), each font pixel a `scale`-sided square.
fn text_at<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    x: i32,
    y: i32,
    text: &str,
    scale: i32,
    colour: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (i, c) in text.chars().enumerate() {
        let rows = glyph(c);
        let cx = x + i as i32 * 6 * scale;
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits & (0b10000 >> col) != 0 {
                    let px = cx + col * scale;
                    let py = y + r as i32 * scale;
                    // Pixel by pixel: plotters' filled rectangles of one or two pixels come out
                    // short of their corners.
                    for dy in 0..scale {
                        for dx in 0..scale {
                            area.draw_pixel((px + dx, py + dy), &colour)?;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// The 5×7 glyph of `c`, one row per byte, the left pixel in bit 4. Lower case is drawn as upper
/// case; characters without a glyph as `?`.
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110],
        '1' => [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110],
        '2' => [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111],
        '3' => [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110],
        '4' => [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010],
        '5' => [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110],
        '6' => [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110],
        '7' => [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000],
        '8' => [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110],
        '9' => [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100],
        'A' => [0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001],
        'B' => [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110],
        'C' => [0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110],
        'D' => [0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100],
        'E' => [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111],
        'F' => [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000],
        'G' => [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111],
        'H' => [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001],
        'I' => [0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110],
        'J' => [0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100],
        'K' => [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001],
        'L' => [0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111],
        'M' => [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001],
        'N' => [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001],
        'O' => [0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110],
        'P' => [0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000],
        'Q' => [0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101],
        'R' => [0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001],
        'S' => [0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110],
        'T' => [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100],
        'U' => [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110],
        'V' => [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100],
        'W' => [0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010],
        'X' | '×' => [0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001],
        'Y' => [0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100],
        'Z' => [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111],
        '.' => [0, 0, 0, 0, 0, 0b01100, 0b01100],
        ',' => [0, 0, 0, 0, 0b01100, 0b00100, 0b01000],
        '-' | '–' => [0, 0, 0, 0b11111, 0, 0, 0],
        '+' => [0, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0],
        ':' => [0, 0b01100, 0b01100, 0, 0b01100, 0b01100, 0],
        '(' => [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010],
        ')' => [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000],
        '/' => [0, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0],
        '_' => [0, 0, 0, 0, 0, 0, 0b11111],
        '%' => [0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011],
        '=' => [0, 0, 0b11111, 0, 0b11111, 0, 0],
        '<' => [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010],
        '>' => [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000],
        ' ' => [0; 7],
        _ => [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0, 0b00100],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Ticks must be round, inside the range, and several; otherwise the axes are unreadable.
    #[test]
    fn round_ticks() {
        assert_eq!(ticks(0.0, 10.8), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(0.031, 0.047);
        assert!((4..=10).contains(&t.len()) && t.iter().all(|&v| (0.031..=0.047).contains(&v)), "{t:?}");
        assert_eq!(decimals(&t), 3);
        assert_eq!(decimals(&[0.0, 0.005]), 3);
        assert_eq!(decimals(&[0.0, 0.01]), 2);
        assert_eq!(decimals(&[0.0, 20.0]), 0);
        assert_eq!(ticks(1.0, 1.0), vec![1.0]);
    }

    // The plot must be a PNG of the stated size, with red Pareto pixels and grey other points;
    // if plotters' text path were reached it would panic here instead.
    #[test]
    fn writes_png_with_front() {
        let dir = std::env::temp_dir().join(format!("ashlight-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plot.png");
        let point = |t: f64, e: f64, pareto: bool| PlotPoint { time_ms: t, error: e, pareto, label: "512 pcf3".into() };
        let points =
            [point(1.0, 0.3, true), point(2.0, 0.1, true), point(2.5, 0.2, false), point(f64::NAN, 0.0, false)];
        plot_time_vs_error(&path, "test: a b (64x64)", &points).unwrap();
        let image = image::open(&path).unwrap().to_rgb8();
        assert_eq!(image.dimensions(), (WIDTH, HEIGHT));
        let count = |c: RGBColor| image.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
        assert!(count(FRONT) > 50, "no Pareto front drawn");
        assert!(count(OTHER) > 20, "no other points drawn");
        // An empty plot still draws (axes and a note) rather than failing.
        plot_time_vs_error(&path, "empty", &[]).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
