//! The spec's right-hand-side test vectors (spec §11), for the hand-written
//! `f64` reference and for the generic `HandWrittenVehicle` in `f64`.

mod common;

use common::{assert_close, rhs_vectors};
use gbm_vehicle::hand_written::{N_PARAMETERS, N_VARIABLES, par, vehicle_signals};
use gbm_vehicle::{HandWrittenVehicle, VehicleParams, reference_rhs, reference_rhs_detail};
use modia_runtime::Model;

#[test]
fn the_vector_file_has_the_expected_cases() {
    let names: Vec<String> = rhs_vectors().into_iter().map(|v| v.name).collect();
    assert_eq!(
        names,
        [
            "initial_state_straight",
            "initial_state_steer_pi8",
            "generic_1",
            "generic_2",
            "braking_locked_rear_in_pole",
            "zero_slip_exact"
        ]
    );
}

#[test]
fn reference_rhs_matches_every_vector() {
    let p = VehicleParams::default();
    for case in rhs_vectors() {
        let d = reference_rhs_detail(&p, &case.u, case.delta, case.t_f, case.t_r);
        assert_close("du", &case.name, &d.du, &case.du);
        assert_close("s", &case.name, &d.s, &case.s);
        assert_close("mu", &case.name, &d.mu, &case.mu);
        assert_close("v", &case.name, &d.v, &case.v);
        assert_close("f_Xz", &case.name, &d.f_xz, &case.f_xz);
        assert_eq!(
            reference_rhs(&p, &case.u, case.delta, case.t_f, case.t_r),
            d.du,
            "{}",
            case.name
        );
        let [f_rz, f_fz] = d.f_xz;
        assert!(
            (f_rz + f_fz - p.m * p.g).abs() <= 1e-12 * p.m * p.g,
            "{}",
            case.name
        );
    }
}

#[test]
fn generic_signals_match_every_vector_in_f64() {
    let vehicle = HandWrittenVehicle::default();
    let p = vehicle.parameter_vector();
    for case in rhs_vectors() {
        let sig = vehicle_signals(&p, &case.u, case.delta, case.t_f, case.t_r, &());
        assert_close("du", &case.name, &sig.du, &case.du);
        assert_close("s", &case.name, &sig.s, &case.s);
        assert_close("mu", &case.name, &sig.mu, &case.mu);
        assert_close("v", &case.name, &sig.v, &case.v);
        assert_close("f_Xz", &case.name, &sig.f_xz, &case.f_xz);
    }
}

/// Parameters under which `derivatives` at time `t` sees the vector's inputs:
/// a pulse of peak `delta` that is at its peak at `t = 1.5` (or `t = 0`, before
/// the DLC, for zero steering), and the vector's torques.
fn parameters_and_time_for(
    vehicle: &HandWrittenVehicle,
    delta: f64,
    t_f: f64,
    t_r: f64,
) -> ([f64; N_PARAMETERS], f64) {
    let mut given = [None; N_PARAMETERS];
    given[par::DELTA_MAX] = Some(delta);
    given[par::T_TURN] = Some(1.0);
    given[par::T_F] = Some(t_f);
    given[par::T_R] = Some(t_r);
    let mut p = [0.0; N_PARAMETERS];
    vehicle.resolve_parameters(&given, &mut p);
    (p, if delta == 0.0 { 0.0 } else { 1.5 })
}

#[test]
fn model_derivatives_match_every_vector_in_f64() {
    let vehicle = HandWrittenVehicle::default();
    for case in rhs_vectors() {
        let (p, t) = parameters_and_time_for(&vehicle, case.delta, case.t_f, case.t_r);
        let mut dx = [f64::NAN; 8];
        vehicle.derivatives(t, &case.u, &p, &(), &mut dx).unwrap();
        assert_close("du", &case.name, &dx, &case.du);

        let mut out = [f64::NAN; N_VARIABLES];
        vehicle.observe(t, &case.u, &p, &(), &mut out).unwrap();
        let get = |name: &str| {
            out[HandWrittenVehicle::VARIABLES
                .iter()
                .position(|v| *v == name)
                .unwrap()]
        };
        assert_close("observed states", &case.name, &out[..8], &case.u);
        assert_close(
            "observed der",
            &case.name,
            &out[N_VARIABLES - 8..],
            &case.du,
        );
        assert_close("observed delta", &case.name, &[get("delta")], &[case.delta]);
        let s = ["s_Fx", "s_Fy", "s_Rx", "s_Ry"].map(get);
        assert_close("observed s", &case.name, &s, &case.s);
        let mu = ["mu_Fx", "mu_Fy", "mu_Rx", "mu_Ry"].map(get);
        assert_close("observed mu", &case.name, &mu, &case.mu);
        assert_close(
            "observed f_Xz",
            &case.name,
            &[get("f_Rz"), get("f_Fz")],
            &case.f_xz,
        );
    }
}

#[test]
fn model_metadata_is_consistent() {
    let vehicle = HandWrittenVehicle::default();
    assert_eq!(
        HandWrittenVehicle::STATES,
        [
            "xdot", "ydot", "psi", "psidot", "x", "y", "omega_F", "omega_R"
        ]
    );
    assert_eq!(HandWrittenVehicle::PARAMETERS.len(), N_PARAMETERS);
    assert_eq!(HandWrittenVehicle::VARIABLES.len(), N_VARIABLES);
    assert_eq!(HandWrittenVehicle::PARAMETERS[par::DELTA_MAX], "delta_max");
    assert_eq!(HandWrittenVehicle::PARAMETERS[par::T_R], "T_R");
    assert_eq!(vehicle.structure().states, HandWrittenVehicle::STATES);
    assert!(HandWrittenVehicle::SOURCE.contains("impl Model for HandWrittenVehicle"));

    let mut p = [0.0; N_PARAMETERS];
    vehicle.resolve_parameters(&[], &mut p);
    assert_eq!(p, vehicle.parameter_vector());
    assert_eq!(
        (p[par::M], p[par::T_F], p[par::O_ONCOMING]),
        (1450.0, 1000.0, 2.0)
    );
    let mut x0 = [f64::NAN; 8];
    vehicle.initial_state(&p, &mut x0);
    assert_eq!(x0, [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 100.0, 100.0]);
    assert_eq!(
        vehicle.time_events(&p),
        [1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 8.0, 9.0]
    );

    let mut dx = [0.0; 8];
    assert!(
        vehicle
            .derivatives(0.0, &x0, &p[..10], &(), &mut dx)
            .is_err()
    );
}

/// A slot set that answers slot 0 with fixed loads, as an ANN would.
struct FixedLoads([f64; 2]);

impl modia_runtime::Slot for FixedLoads {
    fn n_inputs(&self) -> usize {
        9
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn n_weights(&self) -> usize {
        1
    }
    fn needs_physics(&self) -> bool {
        false
    }
    fn eval<T: modia_runtime::Scalar, W: modia_runtime::Weights<T>>(
        &self,
        inputs: &[T],
        weights: W,
        outputs: &mut [T],
    ) {
        assert_eq!((inputs.len(), weights.count(), outputs.len()), (9, 1, 2));
        outputs[0] = T::constant(self.0[0]) * weights.at(0);
        outputs[1] = T::constant(self.0[1]) * weights.at(0);
    }
}

#[test]
fn slot_zero_replaces_the_normal_loads() {
    let vehicle = HandWrittenVehicle::default();
    let case = rhs_vectors()
        .into_iter()
        .find(|c| c.name == "generic_1")
        .unwrap();
    let mut p = vec![0.0; N_PARAMETERS + 1];
    vehicle.resolve_parameters(&[], &mut p);
    p[N_PARAMETERS] = 1.0;
    // Replacing the loads by the physical values changes nothing ...
    let sig = vehicle_signals(
        &p,
        &case.u,
        case.delta,
        case.t_f,
        case.t_r,
        &(FixedLoads(case.f_xz),),
    );
    assert_close("du", "slot with physical loads", &sig.du, &case.du);
    // ... other loads change the forces.
    let sig = vehicle_signals(
        &p,
        &case.u,
        case.delta,
        case.t_f,
        case.t_r,
        &(FixedLoads([7000.0, 7000.0]),),
    );
    assert_eq!(sig.f_xz, [7000.0, 7000.0]);
    assert!((sig.du[6] - case.du[6]).abs() > 1.0);
}
