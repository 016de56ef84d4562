//! Figures of solutions, as PNG or SVG (feature `plot`, with plotters).
//!
//! [`Solution::plot`] draws chosen variables over time into a file; for a
//! figure of one's own, implement [`Figure`] (it draws itself on any
//! plotters backend, with [`panel`] and [`Series`] as building blocks) and
//! write it with [`save`], or render it with [`png()`] or [`svg()`]. Text is
//! rendered with the bundled DejaVu Sans, so no system fonts are needed.
//!
//! ```
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     model Oscillator {
//!         var x(init = 1.0), v(init = 0.0);
//!         equations { der(x) = v; der(v) = -x; }
//!     }
//! }
//!
//! let sol = Simulation::new(Oscillator).simulate(0.0, 6.0, &Options::default())?;
//! let path = std::env::temp_dir().join(format!("oscillator-{}.svg", std::process::id()));
//! sol.plot(&path, &["x", "v"])?;
//! assert!(std::fs::read_to_string(&path)?.contains("<svg"));
//! # std::fs::remove_file(&path)?;
//! # Ok::<(), Box<dyn std::error::Error + Send + Sync>>(())
//! ```

use crate::Solution;
use crate::files::write_atomic;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Once;

/// Drawing failed (file, backend, or a signal missing from a solution).
pub type PlotError = Box<dyn std::error::Error + Send + Sync>;

/// Something drawable on a plotters drawing area.
pub trait Figure {
    /// Width and height in pixels.
    fn size(&self) -> (u32, u32) {
        (900, 600)
    }

    /// Draws the figure on `root`, which it fills.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static;
}

/// Writes `figure` to the file `path`, as SVG if the extension is `svg`,
/// else as PNG. The figure is drawn in memory first and then written
/// atomically ([`write_atomic`]): a failed write leaves no partial file,
/// and the error names `path`.
pub fn save(figure: &impl Figure, path: &Path) -> Result<(), PlotError> {
    let bytes = if path.extension().is_some_and(|e| e == "svg") {
        svg(figure)?.into_bytes()
    } else {
        png(figure)?
    };
    write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(())
}

/// Renders `figure` as a PNG image (8-bit RGB).
pub fn png(figure: &impl Figure) -> Result<Vec<u8>, PlotError> {
    register_font();
    let (width, height) = figure.size();
    let mut pixels = vec![0; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        figure.draw(&root)?;
        root.present()?;
    }
    let mut bytes = Vec::new();
    let mut encoder = ::png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(::png::ColorType::Rgb);
    encoder.set_depth(::png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&pixels)?;
    writer.finish()?;
    Ok(bytes)
}

/// Renders `figure` as an SVG document.
pub fn svg(figure: &impl Figure) -> Result<String, PlotError> {
    register_font();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, figure.size()).into_drawing_area();
        figure.draw(&root)?;
        root.present()?;
    }
    Ok(out)
}

/// Makes the bundled font the `sans-serif` family plotters measures and
/// rasterizes text with.
fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| unreachable!("the bundled font is a valid TTF"));
    });
}

/// One curve of a [`panel`], with optional crosses.
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// The curve's points, in order.
    pub points: Vec<(f64, f64)>,
    /// Points marked with a cross.
    pub marks: Vec<(f64, f64)>,
    /// Colour of the curve and its marks.
    pub colour: RGBColor,
}

impl Series {
    /// `values` against the save times of `sol`.
    pub fn over_time(name: &str, sol: &Solution, values: &[f64], colour: RGBColor) -> Self {
        Series {
            name: name.into(),
            points: sol
                .t()
                .iter()
                .copied()
                .zip(values.iter().copied())
                .collect(),
            marks: Vec::new(),
            colour,
        }
    }
}

/// The variable `name` of `sol` at its save points, or an error naming it
/// and the valid names.
pub fn signal<'s>(sol: &'s Solution, name: &str) -> Result<&'s [f64], PlotError> {
    sol.get(name).ok_or_else(|| {
        format!(
            "the solution has no variable `{name}`; its variables are {}",
            sol.names().join(", ")
        )
        .into()
    })
}

/// Draws `series` in one panel with axes fitted to their points (5 % margin).
pub fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let (x, y) = bounds(series.iter().flat_map(|s| s.points.iter().chain(&s.marks)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .draw()?;
    for s in series {
        let colour = s.colour;
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(&s.name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(
            s.marks
                .iter()
                .map(|&p| Cross::new(p, 8, colour.stroke_width(3))),
        )?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()?;
    Ok(())
}

/// The ranges of x and y over `points`, widened by 5 % (or by 1 where flat).
fn bounds<'p>(points: impl Iterator<Item = &'p (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let widen = |(lo, hi): (f64, f64)| {
        let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
        (lo - pad, hi + pad)
    };
    let (x, y) = points.fold(
        (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        ),
        |((x0, x1), (y0, y1)), &(x, y)| ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
    );
    (widen(x), widen(y))
}

/// Chosen variables of a solution over time, in one panel.
pub struct TimeSeries<'s> {
    sol: &'s Solution,
    names: Vec<&'s str>,
}

impl<'s> TimeSeries<'s> {
    /// The variables `names` of `sol`; an unknown name is an error listing
    /// the valid ones.
    pub fn new(sol: &'s Solution, names: &[&'s str]) -> Result<Self, PlotError> {
        for name in names {
            signal(sol, name)?;
        }
        Ok(TimeSeries {
            sol,
            names: names.to_vec(),
        })
    }
}

/// Colours of successive curves (matplotlib's first ten).
pub const PALETTE: [RGBColor; 10] = [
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

impl Figure for TimeSeries<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let series = self
            .names
            .iter()
            .zip(PALETTE.iter().cycle())
            .map(|(name, colour)| {
                Ok(Series::over_time(
                    name,
                    self.sol,
                    signal(self.sol, name)?,
                    *colour,
                ))
            })
            .collect::<Result<Vec<_>, PlotError>>()?;
        panel(root, self.sol.model_name(), "time [s]", "", &series)
    }
}

impl Solution {
    /// Draws the variables `names` over time into the file `path` (SVG if
    /// it ends in `.svg`, else PNG), written atomically; an unknown name is
    /// an error listing the valid ones. See [`TimeSeries`].
    pub fn plot(&self, path: &Path, names: &[&str]) -> Result<(), PlotError> {
        save(&TimeSeries::new(self, names)?, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::Oscillator;
    use crate::{Options, Simulation};

    #[test]
    fn bounds_pad_the_range_and_widen_flat_axes() {
        let ((x0, x1), (y0, y1)) = bounds([(0.0, 2.0), (10.0, 2.0)].iter());
        assert_eq!((x0, x1), (-0.5, 10.5));
        assert_eq!((y0, y1), (1.0, 3.0));
    }

    /// One polyline per variable with a point per save point, in the
    /// palette's colours, under the model's name; PNG bytes are a PNG of
    /// the figure's size; an unknown name is refused by name.
    #[test]
    fn a_time_series_draws_each_variable_at_every_save_point() {
        let sol = Simulation::new(Oscillator)
            .simulate(0.0, 6.0, &Options::default().saveat_every(0.1))
            .unwrap();
        let figure = TimeSeries::new(&sol, &["x", "E"]).unwrap();
        let text = svg(&figure).unwrap();
        assert!(text.contains("Oscillator"));
        for colour in ["#1F77B4", "#FF7F0E"] {
            let curve = text
                .split("<polyline")
                .find(|e| e.contains(colour) && e.split_whitespace().count() > sol.len())
                .unwrap_or_else(|| panic!("no curve in {colour}"));
            let points = curve
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            assert_eq!(points.split_whitespace().count(), sol.len());
        }
        let bytes = png(&figure).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((width, height), figure.size());
        let err = TimeSeries::new(&sol, &["y"]).err().unwrap().to_string();
        assert!(
            err.starts_with("the solution has no variable `y`; its variables are x, v, E"),
            "{err}"
        );
    }
}
