//! Physical units and dimensional checking: Modelica's unit strings
//! (`"N.s/m"`, `"kg.m2"`, `"J/(kg.K)"`) read into exponents of the seven
//! SI base units and a scale ([`parse`]), and the pass that checks every
//! equation of a flat model for dimensional consistency ([`check`]).
//!
//! Units are attributes: they never change a number of the model.

mod check;
mod parse;

pub use check::check;
pub use parse::parse_unit;

use std::fmt;

/// The SI base units, in the order of [`Dimension::exponents`].
pub const BASE_UNITS: [&str; 7] = ["m", "kg", "s", "A", "K", "mol", "cd"];

/// The order in which base units are written in readable forms
/// (`kg.m2/(s3.A)`, as Modelica's tools write them): indices into
/// [`BASE_UNITS`].
const WRITTEN_ORDER: [usize; 7] = [1, 0, 2, 3, 4, 5, 6];

/// A unit in SI base units: `scale · m^e0 · kg^e1 · s^e2 · A^e3 · K^e4 ·
/// mol^e5 · cd^e6`. `km` is scale 1000 and `m`; `g` is scale 0.001 and `kg`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dimension {
    /// The exponents of the base units, in the order of [`BASE_UNITS`].
    pub exponents: [i32; 7],
    /// The factor to the coherent SI unit (1 for `N`, 1000 for `kN`).
    pub scale: f64,
}

impl Dimension {
    /// The dimensionless unit `"1"`.
    pub const ONE: Dimension = Dimension {
        exponents: [0; 7],
        scale: 1.0,
    };

    /// Seconds, the unit of `time` (`der(x)` is `x` divided by it).
    pub const SECOND: Dimension = Dimension {
        exponents: [0, 0, 1, 0, 0, 0, 0],
        scale: 1.0,
    };

    /// The product of two units.
    pub fn mul(self, other: Dimension) -> Dimension {
        Dimension {
            exponents: std::array::from_fn(|k| self.exponents[k] + other.exponents[k]),
            scale: self.scale * other.scale,
        }
    }

    /// The unit raised to the integer power `n`.
    pub fn powi(self, n: i32) -> Dimension {
        Dimension {
            exponents: self.exponents.map(|e| e * n),
            scale: self.scale.powi(n),
        }
    }

    /// The quotient of two units.
    pub fn div(self, other: Dimension) -> Dimension {
        self.mul(other.powi(-1))
    }

    /// The square root, if every exponent is even.
    pub fn sqrt(self) -> Option<Dimension> {
        self.exponents
            .iter()
            .all(|e| e % 2 == 0)
            .then(|| Dimension {
                exponents: self.exponents.map(|e| e / 2),
                scale: self.scale.sqrt(),
            })
    }

    /// Whether the base-unit exponents agree (the scales may differ).
    pub fn same_dimension(&self, other: &Dimension) -> bool {
        self.exponents == other.exponents
    }

    /// Whether both are the same unit: the same dimension and scale (to
    /// rounding: `mm.km` is `m2`).
    pub fn same_unit(&self, other: &Dimension) -> bool {
        self.same_dimension(other)
            && (self.scale - other.scale).abs() <= 1e-12 * self.scale.abs().max(other.scale.abs())
    }
}

impl fmt::Display for Dimension {
    /// The unit in base units, as a Modelica unit string where the scale
    /// is 1: `kg.m2/(s3.A)`, `1/s`, `1`; otherwise preceded by the scale,
    /// `1000 m`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let factor = |k: usize, e: i32| match e {
            1 => BASE_UNITS[k].to_owned(),
            _ => format!("{}{e}", BASE_UNITS[k]),
        };
        let numerator: Vec<String> = (WRITTEN_ORDER.iter())
            .filter(|&&k| self.exponents[k] > 0)
            .map(|&k| factor(k, self.exponents[k]))
            .collect();
        let denominator: Vec<String> = (WRITTEN_ORDER.iter())
            .filter(|&&k| self.exponents[k] < 0)
            .map(|&k| factor(k, -self.exponents[k]))
            .collect();
        if self.scale != 1.0 {
            write!(f, "{} ", crate::flatten::format_number(self.scale))?;
        }
        match (numerator.is_empty(), denominator.len()) {
            (true, _) => f.write_str("1")?,
            (false, _) => f.write_str(&numerator.join("."))?,
        }
        match denominator.len() {
            0 => Ok(()),
            1 => write!(f, "/{}", denominator[0]),
            _ => write!(f, "/({})", denominator.join(".")),
        }
    }
}

/// A unit as declared (`unit = "N.m"`): the string as written and what it
/// means.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The unit string as written.
    pub text: String,
    /// Its meaning in base units.
    pub dimension: Dimension,
}

impl Unit {
    /// The declared unit `text`, or what is wrong with it.
    pub fn new(text: &str) -> Result<Unit, String> {
        Ok(Unit {
            text: text.to_owned(),
            dimension: parse_unit(text)?,
        })
    }
}

/// The unit string of a derivative with respect to time of a quantity in
/// `unit`: `V/s`, `(m/s)/s`, `1/s`.
pub fn per_second(unit: &str) -> String {
    if unit.contains('/') {
        format!("({unit})/s")
    } else {
        format!("{unit}/s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_per_second_are_unit_strings() {
        for (unit, per) in [
            ("V", "V/s"),
            ("m/s", "(m/s)/s"),
            ("1", "1/s"),
            ("N.m", "N.m/s"),
        ] {
            assert_eq!(per_second(unit), per);
            let derivative = parse_unit(per).unwrap();
            assert!(derivative.same_unit(&parse_unit(unit).unwrap().div(Dimension::SECOND)));
        }
    }

    #[test]
    fn base_unit_forms_are_written_as_modelica_writes_units() {
        let volt = Dimension {
            exponents: [2, 1, -3, -1, 0, 0, 0],
            scale: 1.0,
        };
        assert_eq!(volt.to_string(), "kg.m2/(s3.A)");
        assert_eq!(Dimension::SECOND.powi(-1).to_string(), "1/s");
        assert_eq!(Dimension::ONE.to_string(), "1");
        let km = Dimension {
            exponents: [1, 0, 0, 0, 0, 0, 0],
            scale: 1000.0,
        };
        assert_eq!(km.to_string(), "1000 m");
    }

    #[test]
    fn arithmetic_of_dimensions() {
        let m = Dimension {
            exponents: [1, 0, 0, 0, 0, 0, 0],
            scale: 1.0,
        };
        let v = m.div(Dimension::SECOND);
        assert_eq!(v.to_string(), "m/s");
        assert_eq!(v.powi(2).sqrt(), Some(v));
        assert_eq!(v.sqrt(), None);
        assert!(v.mul(Dimension::SECOND).same_unit(&m));
        let mm = Dimension { scale: 1e-3, ..m };
        assert!(mm.same_dimension(&m) && !mm.same_unit(&m));
    }
}
