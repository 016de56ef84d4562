//! Shared helpers of the integration tests: the spec's right-hand-side test
//! vectors (`data/vehicle-rhs-vectors.json`), tolerance checks, and
//! running the experiment binary ([`binary`]).

#![allow(dead_code)]

pub mod binary;

use serde::Deserialize;

/// One entry of `vehicle-rhs-vectors.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct RhsVector {
    /// What the state exercises.
    pub name: String,
    /// The state, in the spec's order.
    pub u: [f64; 8],
    /// Steering angle.
    pub delta: f64,
    /// Front torque.
    #[serde(rename = "T_F")]
    pub t_f: f64,
    /// Rear torque.
    #[serde(rename = "T_R")]
    pub t_r: f64,
    /// Expected right-hand side.
    pub du: [f64; 8],
    /// Expected slips `[s_Fx, s_Fy, s_Rx, s_Ry]`.
    pub s: [f64; 4],
    /// Expected friction coefficients `[mu_Fx, mu_Fy, mu_Rx, mu_Ry]`.
    pub mu: [f64; 4],
    /// Expected slot-0 argument vector.
    pub v: [f64; 9],
    /// Expected normal loads `[f_Rz, f_Fz]`.
    #[serde(rename = "f_Xz")]
    pub f_xz: [f64; 2],
}

/// All test vectors, read from the crate's own copy of the data.
pub fn rhs_vectors() -> Vec<RhsVector> {
    serde_json::from_str(include_str!("../../data/vehicle-rhs-vectors.json"))
        .expect("valid test vectors")
}

/// Relative tolerance of the spec's test vectors.
pub const REL: f64 = 1e-9;
/// Absolute floor, for entries that are exactly zero in the vectors.
pub const ABS: f64 = 1e-12;

/// Asserts `actual ≈ expected` entry by entry, to `REL` relative with an `ABS` floor.
pub fn assert_close(what: &str, case: &str, actual: &[f64], expected: &[f64]) {
    assert_eq!(actual.len(), expected.len(), "{case}: {what} length");
    for (i, (&a, &e)) in actual.iter().zip(expected).enumerate() {
        assert!(a.is_finite(), "{case}: {what}[{i}] = {a} is not finite");
        assert!(
            (a - e).abs() <= REL * e.abs() + ABS,
            "{case}: {what}[{i}] = {a:e}, expected {e:e} (diff {:e})",
            a - e
        );
    }
}

/// `‖a − b‖₂ / ‖b‖₂`: how far a gradient is from a reference one.
pub fn relative_distance(a: &[f64], b: &[f64]) -> f64 {
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    norm(&mut a.iter().zip(b).map(|(x, y)| x - y)) / norm(&mut b.iter().copied())
}
