//! Modelica's unit strings (Modelica Language Specification, section 19.1)
//! read into [`Dimension`]s:
//!
//! ```text
//! unit        = numerator [ "/" denominator ]
//! numerator   = "1" | factor { "." factor } | "(" unit ")"
//! denominator = factor | "(" unit ")"
//! factor      = [ prefix ] symbol [ [ "+" | "-" ] digits ]
//! ```
//!
//! `"N.s/m"`, `"m/s2"`, `"1/s"`, `"kg.m2"`, `"J/(kg.K)"`, `"s-1"`. The
//! symbols are the SI base units (with `g` for the gram, so `kg` is `k` and
//! `g`), the derived units with special names, `rad`, `sr` and `deg`; the
//! prefixes are SI's, from `Y` (10^24) to `a` (10^-18). A symbol is
//! first read as a whole (`Pa` is the pascal, `cd` the candela, `T` the
//! tesla), then as a prefix and a symbol (`mm`, `kN`, `uF`). `degC` is
//! rejected: a Celsius temperature differs from one in kelvin by an offset,
//! which exponents and a scale cannot express.

use super::Dimension;

/// The unit symbols: name, exponents of m, kg, s, A, K, mol, cd, and scale.
const SYMBOLS: [(&str, [i32; 7], f64); 23] = [
    ("m", [1, 0, 0, 0, 0, 0, 0], 1.0),
    ("g", [0, 1, 0, 0, 0, 0, 0], 1e-3),
    ("s", [0, 0, 1, 0, 0, 0, 0], 1.0),
    ("A", [0, 0, 0, 1, 0, 0, 0], 1.0),
    ("K", [0, 0, 0, 0, 1, 0, 0], 1.0),
    ("mol", [0, 0, 0, 0, 0, 1, 0], 1.0),
    ("cd", [0, 0, 0, 0, 0, 0, 1], 1.0),
    ("rad", [0; 7], 1.0),
    ("sr", [0; 7], 1.0),
    ("deg", [0; 7], std::f64::consts::PI / 180.0),
    ("Hz", [0, 0, -1, 0, 0, 0, 0], 1.0),
    ("N", [1, 1, -2, 0, 0, 0, 0], 1.0),
    ("Pa", [-1, 1, -2, 0, 0, 0, 0], 1.0),
    ("J", [2, 1, -2, 0, 0, 0, 0], 1.0),
    ("W", [2, 1, -3, 0, 0, 0, 0], 1.0),
    ("C", [0, 0, 1, 1, 0, 0, 0], 1.0),
    ("V", [2, 1, -3, -1, 0, 0, 0], 1.0),
    ("F", [-2, -1, 4, 2, 0, 0, 0], 1.0),
    ("Ohm", [2, 1, -3, -2, 0, 0, 0], 1.0),
    ("S", [-2, -1, 3, 2, 0, 0, 0], 1.0),
    ("Wb", [2, 1, -2, -1, 0, 0, 0], 1.0),
    ("T", [0, 1, -2, -1, 0, 0, 0], 1.0),
    ("H", [2, 1, -2, -2, 0, 0, 0], 1.0),
];

/// The SI prefixes and their factors (`da` before `d`, as it is longer).
const PREFIXES: [(&str, f64); 20] = [
    ("Y", 1e24),
    ("Z", 1e21),
    ("E", 1e18),
    ("P", 1e15),
    ("T", 1e12),
    ("G", 1e9),
    ("M", 1e6),
    ("k", 1e3),
    ("h", 1e2),
    ("da", 1e1),
    ("d", 1e-1),
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("n", 1e-9),
    ("p", 1e-12),
    ("f", 1e-15),
    ("a", 1e-18),
    ("z", 1e-21),
    ("y", 1e-24),
];

/// The meaning of the unit string `text`, or what is wrong with it (a
/// sentence naming the string and the place).
pub fn parse_unit(text: &str) -> Result<Dimension, String> {
    if text.trim().is_empty() {
        return Err(format!(
            "the unit string \"{text}\" is empty: write \"1\" for a dimensionless quantity"
        ));
    }
    let mut reader = Reader {
        chars: text.chars().collect(),
        at: 0,
        after_denominator: false,
    };
    let unit = reader
        .unit()
        .map_err(|e| format!("in the unit \"{text}\": {e}"))?;
    match reader.peek() {
        None => Ok(unit),
        Some(c) => Err(format!(
            "in the unit \"{text}\": unexpected `{c}` at character {}{}",
            reader.at + 1,
            if reader.after_denominator {
                "; after `/` comes one factor or a parenthesized unit: `J/(kg.K)`"
            } else {
                ""
            }
        )),
    }
}

/// A recursive-descent reader over the characters of a unit string.
struct Reader {
    chars: Vec<char>,
    at: usize,
    /// Whether the last thing read was a denominator, for the hint about
    /// `/` binding one factor.
    after_denominator: bool,
}

impl Reader {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    fn eat(&mut self, c: char) -> bool {
        let found = self.peek() == Some(c);
        self.at += usize::from(found);
        found
    }

    /// `numerator [ "/" denominator ]`.
    fn unit(&mut self) -> Result<Dimension, String> {
        self.after_denominator = false;
        let numerator = if self.eat('(') {
            self.parenthesized()?
        } else if self.peek() == Some('1') {
            self.at += 1;
            Dimension::ONE
        } else {
            let mut product = self.factor()?;
            while self.eat('.') {
                product = product.mul(self.factor()?);
            }
            product
        };
        if !self.eat('/') {
            return Ok(numerator);
        }
        let denominator = if self.eat('(') {
            self.parenthesized()?
        } else {
            self.factor()?
        };
        self.after_denominator = true;
        Ok(numerator.div(denominator))
    }

    /// The rest of `( unit )` after its `(`.
    fn parenthesized(&mut self) -> Result<Dimension, String> {
        let inner = self.unit()?;
        if !self.eat(')') {
            return Err(format!(
                "expected `)` at character {}, to close the parenthesis",
                self.at + 1
            ));
        }
        self.after_denominator = false;
        Ok(inner)
    }

    /// `[ prefix ] symbol [ exponent ]`.
    fn factor(&mut self) -> Result<Dimension, String> {
        let start = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_alphabetic()) {
            self.at += 1;
        }
        if self.at == start {
            return Err(match self.peek() {
                None => "expected a unit symbol at the end".to_owned(),
                Some(c) => format!(
                    "expected a unit symbol at character {}, found `{c}`",
                    start + 1
                ),
            });
        }
        let operand: String = self.chars[start..self.at].iter().collect();
        let unit = symbol(&operand)?;
        let exponent_start = self.at;
        if matches!(self.peek(), Some('+' | '-')) {
            self.at += 1;
        }
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.at += 1;
        }
        let written: String = self.chars[exponent_start..self.at].iter().collect();
        if written.is_empty() {
            return Ok(unit);
        }
        match written.parse::<i32>() {
            Ok(n) if n != 0 => Ok(unit.powi(n)),
            _ => Err(format!(
                "`{written}` after `{operand}` is not an exponent: write a non-zero integer, as in `m2` or `s-1`"
            )),
        }
    }
}

/// A unit symbol, possibly with a prefix.
fn symbol(operand: &str) -> Result<Dimension, String> {
    let plain = |name: &str| {
        SYMBOLS
            .iter()
            .find(|(s, _, _)| *s == name)
            .map(|&(_, exponents, scale)| Dimension { exponents, scale })
    };
    if let Some(unit) = plain(operand) {
        return Ok(unit);
    }
    if operand == "degC" || operand == "degF" {
        return Err(format!(
            "`{operand}` differs from kelvin by an offset, which dimensional checking cannot express: declare temperatures in \"K\""
        ));
    }
    let prefixed = PREFIXES.iter().find_map(|&(prefix, factor)| {
        let unit = plain(operand.strip_prefix(prefix)?)?;
        Some(Dimension {
            scale: unit.scale * factor,
            ..unit
        })
    });
    prefixed.ok_or_else(|| {
        format!(
            "`{operand}` is not a unit: expected an SI base unit (m, kg, s, A, K, mol, cd), a derived unit (N, J, W, V, Ohm, F, H, C, S, Wb, T, Pa, Hz, rad, sr, deg), or one of them after an SI prefix (k, M, m, u, n, ...)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dims(text: &str) -> ([i32; 7], f64) {
        let d = parse_unit(text).unwrap_or_else(|e| panic!("{e}"));
        (d.exponents, d.scale)
    }

    #[test]
    fn base_and_derived_units() {
        assert_eq!(dims("m"), ([1, 0, 0, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("kg"), ([0, 1, 0, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("V"), ([2, 1, -3, -1, 0, 0, 0], 1.0));
        assert_eq!(dims("Ohm"), ([2, 1, -3, -2, 0, 0, 0], 1.0));
        assert_eq!(dims("mol"), ([0, 0, 0, 0, 0, 1, 0], 1.0));
        assert_eq!(dims("cd"), ([0, 0, 0, 0, 0, 0, 1], 1.0));
        assert_eq!(dims("rad"), ([0; 7], 1.0));
        assert_eq!(dims("1"), ([0; 7], 1.0));
        // Derived units agree with their definitions.
        let same = |a: &str, b: &str| {
            assert!(
                parse_unit(a).unwrap().same_unit(&parse_unit(b).unwrap()),
                "{a} vs {b}"
            )
        };
        same("N", "kg.m/s2");
        same("J", "N.m");
        same("W", "J/s");
        same("V", "W/A");
        same("Ohm", "V/A");
        same("F", "C/V");
        same("H", "Wb/A");
        same("S", "1/Ohm");
        same("T", "Wb/m2");
        same("Pa", "N/m2");
        same("Hz", "1/s");
        same("C", "A.s");
    }

    #[test]
    fn prefixes_scale_units() {
        assert_eq!(dims("km"), ([1, 0, 0, 0, 0, 0, 0], 1e3));
        assert_eq!(dims("mm"), ([1, 0, 0, 0, 0, 0, 0], 1e-3));
        assert_eq!(dims("g").1, 1e-3);
        assert_eq!(dims("mg").1, 1e-6);
        assert_eq!(dims("dam").1, 10.0);
        assert_eq!(dims("uF").0, dims("F").0);
        assert!((dims("uF").1 - 1e-6).abs() < 1e-18);
        assert_eq!(dims("kOhm").1, 1e3);
        assert_eq!(dims("MPa").1, 1e6);
        // A whole symbol wins over a prefix: `Pa` is not peta-`a`, `T` not tera.
        assert_eq!(dims("Pa").1, 1.0);
        assert_eq!(dims("T").0, dims("Wb/m2").0);
        assert_eq!(dims("ms"), ([0, 0, 1, 0, 0, 0, 0], 1e-3));
    }

    #[test]
    fn composite_units_exponents_and_parentheses() {
        assert_eq!(dims("N.s/m"), ([0, 1, -1, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("m/s2"), ([1, 0, -2, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("1/s"), ([0, 0, -1, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("s-1"), ([0, 0, -1, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("m+2"), ([2, 0, 0, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("kg.m2"), ([2, 1, 0, 0, 0, 0, 0], 1.0));
        assert_eq!(dims("J/(kg.K)"), ([2, 0, -2, 0, -1, 0, 0], 1.0));
        assert_eq!(dims("(N.m)/rad"), dims("J"));
        assert_eq!(dims("km2").1, 1e6);
        assert!(parse_unit("N.m.s/rad").is_ok());
    }

    #[test]
    fn bad_unit_strings_say_what_is_wrong() {
        let err = |text: &str| parse_unit(text).unwrap_err();
        assert_eq!(
            err(""),
            "the unit string \"\" is empty: write \"1\" for a dimensionless quantity"
        );
        assert!(
            err("Volt").starts_with(
                "in the unit \"Volt\": `Volt` is not a unit: expected an SI base unit"
            ),
            "{}",
            err("Volt")
        );
        assert_eq!(
            err("J/kg.K"),
            "in the unit \"J/kg.K\": unexpected `.` at character 5; after `/` comes one factor or a parenthesized unit: `J/(kg.K)`"
        );
        assert_eq!(
            err("J/(kg.K"),
            "in the unit \"J/(kg.K\": expected `)` at character 8, to close the parenthesis"
        );
        assert_eq!(
            err("m..s"),
            "in the unit \"m..s\": expected a unit symbol at character 3, found `.`"
        );
        assert_eq!(
            err("m0"),
            "in the unit \"m0\": `0` after `m` is not an exponent: write a non-zero integer, as in `m2` or `s-1`"
        );
        assert_eq!(
            err("m-"),
            "in the unit \"m-\": `-` after `m` is not an exponent: write a non-zero integer, as in `m2` or `s-1`"
        );
        assert_eq!(
            err("N."),
            "in the unit \"N.\": expected a unit symbol at the end"
        );
        assert_eq!(
            err("m s"),
            "in the unit \"m s\": unexpected ` ` at character 2"
        );
        assert!(err("degC").contains("offset"), "{}", err("degC"));
    }
}
