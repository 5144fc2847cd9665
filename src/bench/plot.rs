//! Log-log line charts as PNG, for the bench reports: a grid of panels, each with labelled
//! axes, one curve per series and a legend; and a frame's timeline (`--trace t.png`). Text uses
//! DejaVu Sans embedded in the binary, so no system fonts are needed.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::FontStyle;

const PANEL_WIDTH: u32 = 560;
const PANEL_HEIGHT: u32 = 420;
const FONT: &str = "sans-serif";
/// Curve colours (Tableau 10), distinct on white and in print.
const COLORS: [RGBColor; 10] = [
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

/// One curve: points with positive coordinates (others cannot be drawn on log axes and are left
/// out).
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// One chart of the grid.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// A horizontal line (value, label), e.g. an error target.
    pub guide: Option<(f64, String)>,
    /// Where the legend goes: a corner the curves leave free.
    pub legend: SeriesLabelPosition,
}

/// Draws `panels` in a grid of `columns` columns and writes it to `path` as PNG.
pub fn write_png(path: &Path, panels: &[Panel], columns: usize) -> Result<()> {
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let size = (PANEL_WIDTH * columns as u32, PANEL_HEIGHT * rows as u32);
    draw_png(path, size, |root| {
        for (area, panel) in root.split_evenly((rows, columns)).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        Ok(())
    })
}

/// One stretch of work on a timeline: which track (0: the GPU queue, 1: the CPU), what, and
/// when, in milliseconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    pub track: usize,
    pub name: String,
    pub start_ms: f64,
    pub duration_ms: f64,
}

/// Draws `spans` as a timeline, one row per track, each span a bar named where it is wide
/// enough, and writes it to `path` as PNG.
pub fn write_timeline_png(path: &Path, spans: &[Span]) -> Result<()> {
    const TRACKS: [&str; 2] = ["GPU queue", "CPU"];
    let end = spans
        .iter()
        .map(|s| s.start_ms + s.duration_ms)
        .fold(1e-3, f64::max);
    let start = spans.iter().map(|s| s.start_ms).fold(0.0, f64::min);
    draw_png(path, (1200, 260), |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(80)
            .build_cartesian_2d(start..end, 0.0..TRACKS.len() as f64)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc("ms")
            .y_labels(TRACKS.len() * 2 + 1)
            .y_label_formatter(&|y| {
                let row = y.floor() as usize;
                let centre = (y - row as f64 - 0.5).abs() < 0.01;
                match TRACKS.get(TRACKS.len().wrapping_sub(row + 1)) {
                    Some(name) if centre => (*name).to_owned(),
                    _ => String::new(),
                }
            })
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 14))
            .draw()?;
        let pixels_per_ms = 1100.0 / (end - start);
        for (i, span) in spans.iter().enumerate() {
            // Track 0 on top.
            let row = (TRACKS.len() - 1 - span.track.min(TRACKS.len() - 1)) as f64;
            let (x0, x1) = (span.start_ms, span.start_ms + span.duration_ms);
            let colour = bar_colour(i);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, row + 0.15), (x1, row + 0.85)],
                colour.mix(0.8).filled(),
            )))?;
            let width_px = span.duration_ms * pixels_per_ms;
            let label_fits = width_px > 7.0 * span.name.len() as f64;
            if label_fits {
                chart.draw_series(std::iter::once(Text::new(
                    span.name.clone(),
                    (x0, row + 0.6),
                    (FONT, 12).into_font().color(&BLACK),
                )))?;
            }
        }
        Ok(())
    })
}

/// The colour of the timeline's `i`-th bar: one of [`COLORS`] but its grey, which would read
/// as the background.
fn bar_colour(i: usize) -> RGBColor {
    let colours: Vec<&RGBColor> = COLORS.iter().filter(|c| c.0 != c.1 || c.1 != c.2).collect();
    *colours[i % colours.len()]
}

/// Draws with `draw` on a white `size` canvas and writes it to `path` as PNG.
fn draw_png(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&Area) -> DrawResult<'static>,
) -> Result<()> {
    plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| anyhow!("the embedded DejaVu Sans font does not load"))?;
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    let drawing_error =
        |e: &dyn std::fmt::Display| anyhow!("{}: drawing the plot: {e}", path.display());
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| drawing_error(&e))?;
        draw(&root).map_err(|e| drawing_error(&e))?;
        root.present().map_err(|e| drawing_error(&e))?;
    }
    crate::output::write_atomically(path, |tmp| {
        image::save_buffer_with_format(
            tmp,
            &pixels,
            width,
            height,
            image::ExtendedColorType::Rgb8,
            image::ImageFormat::Png,
        )
        .map_err(|e| anyhow!("{}: cannot write PNG: {e}", path.display()))
    })
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type DrawResult<'a> =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

fn draw_panel<'a>(area: &Area<'a>, panel: &Panel) -> DrawResult<'a> {
    let series: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .copied()
                .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
                .collect()
        })
        .collect();
    let all = || series.iter().flatten();
    let guide_y = panel.guide.as_ref().map(|(y, _)| *y);
    let (x_min, x_max) = log_range(all().map(|p| p.0));
    let (y_min, y_max) = log_range(all().map(|p| p.1).chain(guide_y));

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d((x_min..x_max).log_scale(), (y_min..y_max).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_labels(8)
        .y_labels(8)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(245, 245, 245))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 14))
        .x_label_formatter(&|v| short_number(*v))
        .y_label_formatter(&|v| short_number(*v))
        .draw()?;
    if let Some((y, label)) = &panel.guide {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(LineSeries::new(
                [(x_min, *y), (x_max, *y)],
                grey.stroke_width(2),
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], grey.stroke_width(2)));
    }
    for (index, (points, meta)) in series.iter().zip(&panel.series).enumerate() {
        let color = COLORS[index % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(2),
            ))?
            .label(&meta.label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.7))
        .border_style(BLACK)
        .position(panel.legend.clone())
        .draw()
}

/// The smallest and largest of `values`, widened a little (and to a factor of 4 when they
/// agree) so that the end points do not sit on the frame; (1, 10) when there are none.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (min, max) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(min.is_finite() && max > 0.0) {
        return (1.0, 10.0);
    }
    let pad = if max / min < 1.5 { 2.0 } else { 1.15 };
    (min / pad, max * pad)
}

/// Tick labels that stay short on log axes: 0.001, 0.5, 20, 5000, 2e+04.
fn short_number(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e4).contains(&v.abs()) {
        format!("{v:.0e}")
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(short_number(0.001), "0.001");
        assert_eq!(short_number(20.0), "20");
        assert_eq!(short_number(0.25), "0.25");
        assert_eq!(short_number(20000.0), "2e4");
    }

    #[test]
    fn ranges_pad_and_survive_no_data() {
        assert_eq!(log_range(std::iter::empty()), (1.0, 10.0));
        let (lo, hi) = log_range([2.0, 2.0].into_iter());
        assert!(lo < 2.0 && hi > 2.0);
    }

    #[test]
    fn writes_a_png_with_text() {
        let path = std::env::temp_dir().join(format!("probelight-plot-{}.png", std::process::id()));
        let panel = Panel {
            title: "test".into(),
            x_label: "frame time (ms)".into(),
            y_label: "relMSE".into(),
            series: vec![Series {
                label: "a".into(),
                points: vec![(1.0, 0.1), (10.0, 0.01), (-1.0, 5.0)],
            }],
            guide: Some((0.01, "target".into())),
            legend: SeriesLabelPosition::UpperRight,
        };
        write_png(&path, &[panel], 1).unwrap();
        let image = image::open(&path).unwrap();
        assert_eq!((image.width(), image.height()), (PANEL_WIDTH, PANEL_HEIGHT));
        std::fs::remove_file(&path).unwrap();
    }
}
