//! The study's building blocks: the invariant-preserving grey box keeps
//! the loads' sum at m·g, the tagged models are the physics bit for bit,
//! the extra maneuvers, and the deviations and the winner of the report.

use gbm_vehicle::experiment::run;
use gbm_vehicle::experiment::{SPAN, configure, options};
use gbm_vehicle::model::VehicleInvariant;
use gbm_vehicle::study::{
    StudySetup, VARIANTS, Variant, compare, maneuver, markdown, train_variant, validate_variant,
    winner,
};
use gbm_vehicle::{Maneuver, VehiclePhysics, VehicleReference};
use modia_runtime::Solution;
use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::train::{Interrupt, Progress};
use modia_runtime::{Simulation, Slot};
use std::f64::consts::PI;

fn simulate<M>(
    sim: &mut Simulation<M, impl modia_runtime::Slots + Clone + Send + Sync + 'static>,
    m: &Maneuver,
) -> modia_runtime::Solution
where
    M: modia_runtime::Model + Clone + Send + Sync + 'static,
{
    configure(sim, m).unwrap();
    sim.simulate(SPAN.0, SPAN.1, &options(m, 1e-6, 1e-9, 0.05))
        .unwrap()
}

#[test]
fn the_invariant_grey_box_keeps_the_loads_at_the_weight() {
    // A network far from the physics: the loads still add up to m·g.
    let net = Mlp::new(
        &[9, 10, 10, 1],
        &[Activation::Relu, Activation::Relu, Activation::Identity],
    )
    .unwrap()
    .with_seed(5);
    let mut weights = net.initial_weights();
    // A bias of the output near the static rear load, so the car drives.
    *weights.last_mut().unwrap() = 8000.0;
    let mut sim = Simulation::with_slots(VehicleInvariant, (net,)).unwrap();
    sim.set_weights(&weights).unwrap();
    let s = VehicleInvariant.structure_slots();
    assert_eq!(s, (vec!["f_Rz"], 9));
    for (_, m) in Maneuver::ALL {
        let sol = simulate(&mut sim, &m);
        let mg = 1450.0 * 9.81;
        for k in 0..sol.len() {
            let sum = sol["f_Rz"][k] + sol["f_Fz"][k];
            assert!((sum - mg).abs() <= 1e-9 * mg, "t = {}: {sum}", sol.t()[k]);
        }
    }
}

/// The slot's outputs and number of inputs.
trait SlotReport {
    fn structure_slots(&self) -> (Vec<&'static str>, usize);
}

impl<M: modia_runtime::Model> SlotReport for M {
    fn structure_slots(&self) -> (Vec<&'static str>, usize) {
        let slot = &self.structure().slots[0];
        (slot.outputs.to_vec(), slot.inputs.len())
    }
}

#[test]
fn the_tagged_models_are_the_physics_bit_for_bit() {
    let m = Maneuver::P2;
    let physics = simulate(&mut Simulation::new(VehiclePhysics), &m);
    for sol in [
        simulate(&mut Simulation::new(VehicleReference), &m),
        simulate(&mut Simulation::new(VehicleInvariant), &m),
    ] {
        for name in ["x", "y", "psi", "f_Rz", "f_Fz"] {
            assert_eq!(sol[name], physics[name], "{name}");
        }
    }
    assert_eq!(
        VehicleReference.structure_slots(),
        (vec!["f_Rz", "f_Fz"], 9)
    );
}

#[test]
fn the_extra_maneuvers_are_as_the_issue_gives_them() {
    let p5 = maneuver("p5").unwrap();
    let p6 = maneuver("p6").unwrap();
    assert_eq!(
        [
            p5.delta_max,
            p5.turn_time,
            p5.switch_time,
            p5.oncoming_time,
            p5.torque_front
        ],
        [PI / 24.0, 1.0, 1.0, 2.0, 1000.0]
    );
    assert_eq!(
        [
            p6.delta_max,
            p6.turn_time,
            p6.switch_time,
            p6.oncoming_time,
            p6.torque_front
        ],
        [PI / 8.0, 3.0, 1.0, 4.0, 1000.0]
    );
    // No variant trains on a validation maneuver p2..p4.
    for v in &VARIANTS {
        assert!(
            v.training.iter().all(|n| !["p2", "p3", "p4"].contains(n)),
            "{}",
            v.name
        );
    }
}

#[test]
fn deviations_and_the_winner_follow_from_the_solutions() {
    let m = Maneuver::P1;
    let reference = simulate(&mut Simulation::new(VehicleReference), &m);
    let same = compare("p1", true, &reference, &reference, 1450.0 * 9.81);
    assert_eq!(same.d_max_10, 0.0);
    assert!(same.load_sum < 1e-8);
    // The same car, heavier: a deviation that grows with time.
    let mut heavy = Simulation::new(VehicleReference);
    heavy.set("m", 1600.0).unwrap();
    let other = simulate(&mut heavy, &m);
    let r = compare("p3", false, &other, &reference, 1600.0 * 9.81);
    let by_hand = (0..other.len())
        .filter(|&k| other.t()[k] <= 10.0 + 1e-9)
        .map(|k| {
            (other["x"][k] - reference["x"][k])
                .abs()
                .max((other["y"][k] - reference["y"][k]).abs())
        })
        .fold(0.0, f64::max);
    assert_eq!(r.d_max_10, by_hand);
    assert!(r.to_10[0].rms <= r.to_10[0].max && r.to_10[0].rms > 0.0);
    assert!(r.load_sum < 1e-8 * 1600.0 * 9.81);
}

#[test]
fn the_report_names_the_variant_best_on_p3_and_p4() {
    let m = Maneuver::P1;
    let reference = simulate(&mut Simulation::new(VehicleReference), &m);
    let mut heavy = Simulation::new(VehicleReference);
    heavy.set("m", 1600.0).unwrap();
    let other = simulate(&mut heavy, &m);
    let result = |name: &str, off: bool| gbm_vehicle::study::VariantResult {
        name: name.into(),
        title: format!("variant {name}"),
        record: serde_json::from_value(serde_json::json!({
            "model": "VehicleReference", "settings": {}, "optimizer": "Adam", "dataset": 0,
            "experiments": ["p1"], "stages": [], "iterations": 7, "finished": true,
            "seconds": 1.0, "trained": []
        }))
        .unwrap(),
        seconds: 1.0,
        maneuvers: ["p1", "p2", "p3", "p4"]
            .iter()
            .map(|p| {
                compare(
                    p,
                    *p == "p1",
                    if off { &other } else { &reference },
                    &reference,
                    1450.0 * 9.81,
                )
            })
            .collect(),
    };
    let results = [result("a", true), result("b", false)];
    assert_eq!(winner(&results).unwrap().name, "b");
    let md = markdown(&results, &Default::default());
    assert!(
        md.contains("Winner (smallest worst d_max 0–10 s on p3 and p4): (b) variant b."),
        "{md}"
    );
    assert!(md.contains("| (a) variant a | 7 | yes |"), "{md}");
}

/// The end of the first horizon of the growing schedule: 3 checkpoints.
const FIRST: f64 = 10.0 / 32.0 * 3.0;

/// Every variant's training data cut at [`FIRST`], trained for at most
/// `steps` steps towards `d_t`; the d_max of its grey box on p1 over
/// `[0, FIRST]`, simulated in one piece, untrained and trained, and the
/// trained weights.
fn first_horizon(
    variant: &Variant,
    d_t: f64,
    steps: usize,
    reference: &[Solution],
) -> (f64, f64, Vec<(String, f64)>) {
    let setup = |threshold, steps| StudySetup {
        horizon: Some(FIRST),
        threshold,
        max_stage_iterations: steps,
        shooting_iterations: steps,
        progress: Progress::Quiet,
        ..StudySetup::default()
    };
    let interrupt = Interrupt::watch().unwrap();
    let d_max = |parameters| {
        let (_, solutions) = validate_variant(variant, parameters, reference).unwrap();
        let (grey, truth) = (&solutions[0], &reference[0]);
        (0..grey.len())
            .filter(|&k| grey.t()[k] <= FIRST + 1e-9)
            .map(|k| {
                let dx = (grey["x"][k] - truth["x"][k]).abs();
                dx.max((grey["y"][k] - truth["y"][k]).abs())
            })
            .fold(0.0, f64::max)
    };
    // No step for the growing horizon (the untrained network is within
    // any threshold); multiple shooting always takes one.
    let untrained = train_variant(variant, &setup(1e9, 1), None, &interrupt).unwrap();
    let trained = train_variant(variant, &setup(d_t, steps), None, &interrupt).unwrap();
    (
        d_max(&untrained.parameters),
        d_max(&trained.parameters),
        trained.record.trained,
    )
}

#[test]
fn a_short_training_of_every_variant_lowers_d_max_on_its_first_horizon() {
    let reference: Vec<Solution> = Maneuver::ALL
        .iter()
        .map(|(_, m)| run(m, 1e-8, 1e-10, 0.05).unwrap())
        .collect();
    // The variants with an output map start close to the physics (about
    // 1 mm), the others about 0.9 m off. Each trains towards d_t (measured
    // along the training's rtol 1e-3 solves) and must end below `limit`
    // in the validation's solve at rtol 1e-6.
    let cases = [
        ("a", 0.05, 100, 0.05),
        ("b", 2e-4, 300, 3e-4),
        ("c", 2e-4, 300, 3e-4),
        ("d", 0.05, 100, 0.05),
        ("e", 0.3, 300, 0.02),
        ("f", 2e-4, 300, 3e-4),
    ];
    for (name, d_t, steps, limit) in cases {
        let variant = VARIANTS.iter().find(|v| v.name == name).unwrap();
        let (before, after, weights) = first_horizon(variant, d_t, steps, &reference);
        println!("({name}): d_max {before:.3e} m untrained, {after:.3e} m trained");
        assert!(
            after < limit && after < before,
            "({name}): {before} -> {after} m"
        );
        // The same seed gives the same training, bit for bit.
        let (_, _, again) = first_horizon(variant, d_t, steps, &reference);
        assert_eq!(again, weights, "({name})");
    }
}

#[test]
fn the_seed_summary_gives_median_and_range_per_variant_and_maneuver() {
    use gbm_vehicle::study::{Spread, seed_summary, seeds_markdown};
    assert_eq!(
        Spread::of(&[3.0, 1.0, 2.0]),
        Spread {
            median: 2.0,
            min: 1.0,
            max: 3.0
        }
    );
    assert_eq!(Spread::of(&[4.0, 1.0, 2.0, 3.0]).median, 2.5);
    let m = Maneuver::P1;
    let reference = simulate(&mut Simulation::new(VehicleReference), &m);
    let result = |d: f64| {
        let mut r = compare("p1", true, &reference, &reference, 1450.0 * 9.81);
        r.d_max_10 = d;
        let mut other = r.clone();
        other.maneuver = "p4".into();
        other.d_max_10 = 10.0 * d;
        other.load_sum = d;
        gbm_vehicle::study::VariantResult {
            name: "a".into(),
            title: "variant a".into(),
            record: serde_json::from_value(serde_json::json!({
                "model": "ComponentVehicle", "settings": {}, "optimizer": "Adam", "dataset": 0,
                "experiments": ["p1"], "stages": [], "iterations": 7, "finished": true,
                "seconds": 1.0, "trained": []
            }))
            .unwrap(),
            seconds: 1.0,
            maneuvers: vec![r, other],
        }
    };
    let runs = [
        (0, vec![result(1.0)]),
        (1, vec![result(5.0)]),
        (2, vec![result(2.0)]),
    ];
    let summary = seed_summary(&runs);
    assert_eq!(summary.len(), 1);
    assert_eq!(summary[0].seeds, [0, 1, 2]);
    assert_eq!(
        summary[0].d_max_10[0],
        (
            "p1".to_owned(),
            Spread {
                median: 2.0,
                min: 1.0,
                max: 5.0
            }
        )
    );
    assert_eq!(
        summary[0].d_max_10[1].1,
        Spread {
            median: 20.0,
            min: 10.0,
            max: 50.0
        }
    );
    assert_eq!(summary[0].load_sum.max, 5.0);
    let md = seeds_markdown(&summary);
    assert!(md.contains("over seeds 0, 1, 2"), "{md}");
    assert!(
        md.contains("| (a) variant a | 2.00 (1.00–5.00) | 20.00 (10.00–50.00) |"),
        "{md}"
    );
}
