//! The generated reverse sweep (`derivatives_vjp`) of the vehicle, with its
//! normal loads by physics and by the paper's 9-10-10-2 ReLU network,
//! against dual numbers to 1e-12 (the check of the `tests` crate).

#[path = "../../tests/tests/common/vjp_check.rs"]
mod vjp_check;

use gbm_vehicle::VehicleReference;
use gbm_vehicle::grey_box::{fitted_theta, paper_network};

#[test]
fn the_reference_vehicle_matches_dual_numbers() {
    vjp_check::check(&VehicleReference, &(), 1);
}

#[test]
fn the_grey_box_vehicle_matches_dual_numbers_at_glorot_and_fitted_weights() {
    vjp_check::check(&VehicleReference, &(paper_network(3),), 2);
    let slots = (paper_network(0),);
    vjp_check::check_around(&VehicleReference, &slots, &fitted_theta(), 3);
}
