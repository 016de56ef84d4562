//! The paper's figures, drawn from simulation results: for each maneuver the
//! x–y track and ψ(t) of the reference and the grey-box model with the
//! positions at the end of the training horizon marked (Figs. 2–5), and the
//! normal loads the network computes against the physical loads along the
//! grey-box trajectory (Fig. 6).
//!
//! A figure is a [`Figure`]: it draws itself on any plotters backend, so
//! [`svg`] renders it to a string, [`png()`] to PNG bytes, and [`save`]
//! writes either to a file. PNG text is rendered with the bundled DejaVu
//! Sans (no system fonts).

use crate::VehicleReference;
use crate::functions::normal_loads;
use modia_runtime::files::write_atomic;
use modia_runtime::{Model, Solution};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Once;

/// Drawing failed (file, backend, or a signal missing from a solution).
pub type PlotError = Box<dyn std::error::Error + Send + Sync>;

/// Pixel size of every figure: two stacked panels, as in the paper.
pub const SIZE: (u32, u32) = (900, 900);

/// Something drawable on a plotters drawing area.
pub trait Figure {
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
    let (width, height) = SIZE;
    let mut pixels = vec![0; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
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
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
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

/// Colour of the reference model's curves.
const REFERENCE: RGBColor = RGBColor(31, 119, 180);
/// Colour of the grey-box model's curves.
const GREY_BOX: RGBColor = RGBColor(214, 39, 40);

/// Figs. 2–5: the x–y tracks of the reference and the grey-box model on one
/// maneuver (top, axes not to scale, crosses at `mark` seconds) and ψ(t)
/// of both (bottom).
pub struct ManeuverFigure<'a> {
    /// Title above the top panel, e.g. `"p1 (training maneuver)"`.
    pub title: String,
    /// The reference model's solution (needs `x`, `y`, `psi`).
    pub reference: &'a Solution,
    /// The grey-box model's solution on the same maneuver.
    pub grey_box: &'a Solution,
    /// Time whose positions are marked with crosses: the end of training.
    pub mark: f64,
}

impl Figure for ManeuverFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(SIZE.1 / 2);
        let models = [
            ("reference", self.reference, REFERENCE),
            ("grey box", self.grey_box, GREY_BOX),
        ];
        let tracks = models
            .iter()
            .map(|(name, sol, colour)| {
                Ok(Series {
                    name: (*name).into(),
                    points: signal(sol, "x")?
                        .iter()
                        .copied()
                        .zip(signal(sol, "y")?.iter().copied())
                        .collect(),
                    marks: vec![(sol.at("x", self.mark)?, sol.at("y", self.mark)?)],
                    colour: *colour,
                })
            })
            .collect::<Result<Vec<_>, PlotError>>()?;
        panel(&top, &self.title, "x [m]", "y [m]", &tracks)?;
        let yaw = models
            .iter()
            .map(|(name, sol, colour)| {
                Ok(Series::over_time(name, sol, signal(sol, "psi")?, *colour))
            })
            .collect::<Result<Vec<_>, PlotError>>()?;
        panel(&bottom, "", "t [s]", "psi [rad]", &yaw)
    }
}

/// Fig. 6: the rear and front normal loads the grey-box model used (the
/// network's outputs) against the physical loads `f_Xz` of the same slot
/// inputs, along the grey-box trajectory.
pub struct NormalLoadFigure<'a> {
    /// Title above the top panel.
    pub title: String,
    /// The grey-box model's solution (needs the slot's inputs and outputs).
    pub grey_box: &'a Solution,
}

impl NormalLoadFigure<'_> {
    /// The physical loads `[f_Rz, f_Fz]` at every save point of the
    /// grey-box solution, from the slot inputs it computed there.
    pub fn physical_loads(&self) -> Result<Vec<[f64; 2]>, PlotError> {
        let sol = self.grey_box;
        let parameter = |name: &str| {
            VehicleReference::PARAMETERS
                .iter()
                .position(|p| *p == name)
                .map(|k| sol.parameters()[k])
                .ok_or_else(|| format!("no parameter `{name}` in the vehicle model"))
        };
        let [h, l_f, m, g, l_r] = ["h", "l_F", "m", "g", "l_R"].map(parameter);
        let (h, l_f, m, g, l_r) = (h?, l_f?, m?, g?, l_r?);
        let [mu_fx, delta, mu_fy, mu_rx] =
            ["mu_Fx", "delta", "mu_Fy", "mu_Rx"].map(|s| signal(sol, s));
        let (mu_fx, delta, mu_fy, mu_rx) = (mu_fx?, delta?, mu_fy?, mu_rx?);
        Ok((0..sol.len())
            .map(|k| normal_loads(&[h, mu_fx[k], delta[k], mu_fy[k], l_f, m, g, mu_rx[k], l_r]))
            .collect())
    }
}

impl Figure for NormalLoadFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let physical = self.physical_loads()?;
        let sol = self.grey_box;
        let (top, bottom) = root.split_vertically(SIZE.1 / 2);
        for (k, (area, load)) in [(&top, "f_Rz"), (&bottom, "f_Fz")].into_iter().enumerate() {
            let series = [
                Series::over_time(
                    &format!("{load} physical"),
                    sol,
                    &physical.iter().map(|f| f[k]).collect::<Vec<_>>(),
                    REFERENCE,
                ),
                Series::over_time(
                    &format!("{load} network"),
                    sol,
                    signal(sol, load)?,
                    GREY_BOX,
                ),
            ];
            let title = if k == 0 { self.title.as_str() } else { "" };
            panel(area, title, "t [s]", &format!("{load} [N]"), &series)?;
        }
        Ok(())
    }
}

/// One curve of a panel, with optional crosses.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    marks: Vec<(f64, f64)>,
    colour: RGBColor,
}

impl Series {
    /// `values` against the save times of `sol`.
    fn over_time(name: &str, sol: &Solution, values: &[f64], colour: RGBColor) -> Self {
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

/// A signal of `sol` by name, or an error naming it.
fn signal<'s>(sol: &'s Solution, name: &str) -> Result<&'s [f64], PlotError> {
    sol.get(name)
        .ok_or_else(|| format!("the solution has no signal `{name}`").into())
}

/// Draws `series` in one panel with axes fitted to their points (5 % margin).
fn panel<DB: DrawingBackend>(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_pad_the_range_and_widen_flat_axes() {
        let ((x0, x1), (y0, y1)) = bounds([(0.0, 2.0), (10.0, 2.0)].iter());
        assert_eq!((x0, x1), (-0.5, 10.5));
        assert_eq!((y0, y1), (1.0, 3.0));
    }
}
