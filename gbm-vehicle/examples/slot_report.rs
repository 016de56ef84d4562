//! Prints the slot report of the vehicle's normal-load slot `fxz`.
use modia_runtime::Model;
fn main() {
    print!(
        "{}",
        gbm_vehicle::VehicleReference
            .structure()
            .slot("fxz")
            .expect("the vehicle has the fxz slot")
    );
}
