//! The generated reverse sweep (`derivatives_vjp`) of the vehicle, with its
//! normal loads by physics and by the paper's 9-10-10-2 ReLU network,
//! against dual numbers to 1e-12 (the check of the `tests` crate).

#[path = "../../tests/tests/common/vjp_check.rs"]
mod vjp_check;

use gbm_vehicle::VehicleReference;
use gbm_vehicle::grey_box::{fitted_theta, paper_network};
use modia_runtime::ann::Mlp;
use modia_runtime::{Scalar, Slot, Weights};

/// The paper's network starting from the fitted weights of
/// `data/gbm-theta-fitted.json`, so the check draws its points around them.
struct Fitted(Mlp);

impl Slot for Fitted {
    fn n_inputs(&self) -> usize {
        self.0.n_inputs()
    }
    fn n_outputs(&self) -> usize {
        self.0.n_outputs()
    }
    fn n_weights(&self) -> usize {
        self.0.n_weights()
    }
    fn needs_physics(&self) -> bool {
        self.0.needs_physics()
    }
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        self.0.eval(inputs, weights, outputs)
    }
    fn initial_weights(&self) -> Vec<f64> {
        fitted_theta()
    }
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        self.0
            .vjp(inputs, weights, outputs_bar, inputs_bar, weights_bar)
    }
}

#[test]
fn the_reference_vehicle_matches_dual_numbers() {
    vjp_check::check(&VehicleReference, &(), true, 1);
}

#[test]
fn the_grey_box_vehicle_matches_dual_numbers_at_glorot_and_fitted_weights() {
    vjp_check::check(&VehicleReference, &(paper_network(3),), true, 2);
    let fitted = Fitted(paper_network(0));
    assert_eq!(fitted.initial_weights().len(), fitted.n_weights());
    vjp_check::check(&VehicleReference, &(fitted,), true, 3);
}
