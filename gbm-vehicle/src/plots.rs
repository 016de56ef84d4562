//! The paper's figures, drawn from simulation results: for each maneuver the
//! x–y track and ψ(t) of the reference and the grey-box model with the
//! positions at the end of the training horizon marked (Figs. 2–5), and the
//! normal loads the network computes against the physical loads along the
//! grey-box trajectory (Fig. 6).
//!
//! Each is a [`Figure`] of the runtime's `plot` module, which renders it
//! ([`modia_runtime::plot::svg`], [`modia_runtime::plot::png`]) and writes
//! it to a file ([`modia_runtime::plot::save`]).

use crate::components::ComponentVehicle;
use crate::functions::normal_loads;
use modia_runtime::plot::{Figure, PALETTE, PlotError, Series, panel, signal};
use modia_runtime::{Model, Solution};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixel size of every figure: two stacked panels, as in the paper.
pub const SIZE: (u32, u32) = (900, 900);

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
    fn size(&self) -> (u32, u32) {
        SIZE
    }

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
    /// The grey-box model's solution, of a
    /// [`ComponentVehicle`] or a model that replaces its load transfer.
    pub grey_box: &'a Solution,
}

impl NormalLoadFigure<'_> {
    /// The physical loads `[f_Rz, f_Fz]` at every save point of the
    /// grey-box solution, from the slot inputs it computed there.
    pub fn physical_loads(&self) -> Result<Vec<[f64; 2]>, PlotError> {
        let sol = self.grey_box;
        let parameter = |name: &str| {
            ComponentVehicle::PARAMETERS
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
    fn size(&self) -> (u32, u32) {
        SIZE
    }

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

/// Curves in one panel, with crosses on short ones: the study's steering
/// inputs δ(t), its training histories and its summary of d_max per
/// variant and maneuver.
pub struct Lines {
    /// Title above the panel.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The curves, coloured in turn from the palette.
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

impl Figure for Lines {
    fn size(&self) -> (u32, u32) {
        (SIZE.0, SIZE.1 / 2)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let series: Vec<Series> = (self.curves.iter().enumerate())
            .map(|(k, (name, points))| Series {
                name: name.clone(),
                points: points.clone(),
                // Crosses on short curves (one point per variant or stage).
                marks: if points.len() <= 40 {
                    points.clone()
                } else {
                    Vec::new()
                },
                colour: PALETTE[k % PALETTE.len()],
            })
            .collect();
        panel(root, &self.title, &self.x_label, &self.y_label, &series)
    }
}
