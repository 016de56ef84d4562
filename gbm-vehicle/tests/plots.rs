//! The paper's figures: the physical loads of Fig. 6 are the model's own
//! loads, the fitted network's loads stay near them, and the drawn figures
//! hold every curve, label and mark.

use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::experiment::{SPAN, options, run};
use gbm_vehicle::grey_box::{fitted_theta, simulation};
use gbm_vehicle::plots::{ManeuverFigure, NormalLoadFigure};
use modia_runtime::Solution;
use modia_runtime::plot::{save, svg};

fn reference() -> Solution {
    run(&Maneuver::P1, 1e-8, 1e-10, 0.05).unwrap()
}

fn grey_box() -> Solution {
    simulation(ComponentVehicle, &Maneuver::P1, &fitted_theta())
        .unwrap()
        .simulate(SPAN.0, SPAN.1, &options(&Maneuver::P1, 1e-6, 1e-9, 0.05))
        .unwrap()
}

/// The polylines of an SVG document with more than `min` points: the
/// data curves (legend samples and axes have two).
fn curves(svg: &str, min: usize) -> Vec<(String, usize)> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|element| {
            let stroke = element.split("stroke=\"").nth(1)?.split('"').next()?;
            let points = element.split("points=\"").nth(1)?.split('"').next()?;
            let n = points.split_whitespace().count();
            (n > min).then(|| (stroke.to_string(), n))
        })
        .collect()
}

#[test]
fn the_physical_loads_of_the_reference_are_its_own_loads() {
    let sol = reference();
    let physical = NormalLoadFigure {
        title: String::new(),
        grey_box: &sol,
    }
    .physical_loads()
    .unwrap();
    assert_eq!(physical.len(), sol.len());
    for (k, [rear, front]) in physical.iter().enumerate() {
        for (computed, name) in [(rear, "f_Rz"), (front, "f_Fz")] {
            let model = sol[name][k];
            assert!(
                (computed - model).abs() <= 1e-12 * model.abs(),
                "{name} at t = {}: {computed} vs the model's {model}",
                sol.t()[k]
            );
        }
    }
}

#[test]
fn the_fitted_network_computes_loads_near_the_physical_ones() {
    let sol = grey_box();
    let physical = NormalLoadFigure {
        title: String::new(),
        grey_box: &sol,
    }
    .physical_loads()
    .unwrap();
    let weight = 1450.0 * 9.81;
    let (mut worst, mut squares): (f64, f64) = (0.0, 0.0);
    for (k, [rear, front]) in physical.iter().enumerate() {
        assert!((rear + front - weight).abs() < 1e-9 * weight);
        for error in [sol["f_Rz"][k] - rear, sol["f_Fz"][k] - front] {
            worst = worst.max(error.abs());
            squares += error * error;
        }
    }
    let rmse = (squares / (2 * physical.len()) as f64).sqrt();
    // The weights' file states the fit along the reference trajectories:
    // RMSE 73 N, largest error 333 N.
    assert!(
        worst < 340.0 && rmse < 80.0,
        "the fitted network is {worst} N (RMSE {rmse} N) off the physical loads"
    );
    // The network does not know the loads sum to the weight (paper §4.4).
    assert!(
        (0..sol.len()).any(|k| (sol["f_Rz"][k] + sol["f_Fz"][k] - weight).abs() > 1.0),
        "the network's loads sum to the weight everywhere"
    );
}

#[test]
fn the_maneuver_figure_draws_both_tracks_both_yaw_angles_and_the_marks() {
    let (reference, grey_box) = (reference(), grey_box());
    let figure = ManeuverFigure {
        title: "p1 tracks".into(),
        reference: &reference,
        grey_box: &grey_box,
        mark: 10.0,
    };
    let doc = svg(&figure).unwrap();
    for text in [
        "p1 tracks",
        "reference",
        "grey box",
        "x [m]",
        "y [m]",
        "t [s]",
        "psi [rad]",
    ] {
        assert!(doc.contains(text), "the figure lacks the text `{text}`");
    }
    let curves = curves(&doc, 100);
    assert_eq!(curves.len(), 4, "{curves:?}");
    assert!(curves.iter().all(|(_, n)| *n == reference.len()));
    let strokes: Vec<&str> = curves.iter().map(|(s, _)| s.as_str()).collect();
    assert_eq!(strokes[0], strokes[2]);
    assert_eq!(strokes[1], strokes[3]);
    assert_ne!(strokes[0], strokes[1]);

    let dir = std::env::temp_dir().join(format!("gbm-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    save(&figure, &dir.join("track.png")).unwrap();
    save(&figure, &dir.join("track.svg")).unwrap();
    let png = std::fs::read(dir.join("track.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(std::fs::read_to_string(dir.join("track.svg")).unwrap(), doc);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_normal_load_figure_draws_physical_and_network_loads() {
    let sol = grey_box();
    let doc = svg(&NormalLoadFigure {
        title: "loads".into(),
        grey_box: &sol,
    })
    .unwrap();
    for text in [
        "f_Rz physical",
        "f_Rz network",
        "f_Fz physical",
        "f_Fz network",
        "f_Rz [N]",
    ] {
        assert!(doc.contains(text), "the figure lacks the text `{text}`");
    }
    assert_eq!(curves(&doc, 100).len(), 4);
}
