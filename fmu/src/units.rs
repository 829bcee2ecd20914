//! Units of the spec (free text such as `"N s/m"`, `"kg m^2"`) as FMI unit
//! definitions: the name as written, and its SI base-unit exponents when
//! every factor is a known symbol.
//!
//! The text is read as products of `symbol` or `symbol^exponent` separated
//! by spaces or `*`; everything after a `/` is in the denominator, each `/`
//! starting a new denominator (`"m/s^2"`, `"N s/m"`, `"m/s/s"`,
//! `"J/kg K"` as J/(kg K)). A unit with an unknown symbol is still defined,
//! by name only (FMI allows a unit without base units).

/// SI base-unit exponents and factor of a unit: `value_SI = factor * value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseUnit {
    /// Exponents of kg, m, s, A, K, mol, cd, rad (the order of FMI's
    /// `BaseUnit` attributes).
    pub exponents: [i32; 8],
    /// Factor to SI.
    pub factor: f64,
}

/// The attribute names of the exponents, in order.
pub const EXPONENT_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

const KG: usize = 0;
const M: usize = 1;
const S: usize = 2;
const A: usize = 3;
const K: usize = 4;
const MOL: usize = 5;
const CD: usize = 6;
const RAD: usize = 7;

/// A known symbol: exponents and factor.
fn symbol(s: &str) -> Option<([i32; 8], f64)> {
    let base = |pairs: &[(usize, i32)]| {
        let mut e = [0; 8];
        for &(i, p) in pairs {
            e[i] = p;
        }
        e
    };
    let newton = [(KG, 1), (M, 1), (S, -2)];
    let joule = [(KG, 1), (M, 2), (S, -2)];
    let watt = [(KG, 1), (M, 2), (S, -3)];
    let pascal = [(KG, 1), (M, -1), (S, -2)];
    Some(match s {
        "1" => (base(&[]), 1.0),
        "kg" => (base(&[(KG, 1)]), 1.0),
        "g" => (base(&[(KG, 1)]), 1e-3),
        "t" => (base(&[(KG, 1)]), 1e3),
        "m" => (base(&[(M, 1)]), 1.0),
        "mm" => (base(&[(M, 1)]), 1e-3),
        "cm" => (base(&[(M, 1)]), 1e-2),
        "km" => (base(&[(M, 1)]), 1e3),
        "s" => (base(&[(S, 1)]), 1.0),
        "ms" => (base(&[(S, 1)]), 1e-3),
        "min" => (base(&[(S, 1)]), 60.0),
        "h" => (base(&[(S, 1)]), 3600.0),
        "Hz" => (base(&[(S, -1)]), 1.0),
        "A" => (base(&[(A, 1)]), 1.0),
        "K" => (base(&[(K, 1)]), 1.0),
        "mol" => (base(&[(MOL, 1)]), 1.0),
        "cd" => (base(&[(CD, 1)]), 1.0),
        "rad" => (base(&[(RAD, 1)]), 1.0),
        "deg" => (base(&[(RAD, 1)]), std::f64::consts::PI / 180.0),
        "N" => (base(&newton), 1.0),
        "kN" => (base(&newton), 1e3),
        "J" => (base(&joule), 1.0),
        "kJ" => (base(&joule), 1e3),
        "W" => (base(&watt), 1.0),
        "kW" => (base(&watt), 1e3),
        "Pa" => (base(&pascal), 1.0),
        "kPa" => (base(&pascal), 1e3),
        "MPa" => (base(&pascal), 1e6),
        "bar" => (base(&pascal), 1e5),
        _ => return None,
    })
}

/// One factor `symbol` or `symbol^exponent`.
fn factor(tok: &str) -> Option<([i32; 8], f64)> {
    let (sym, exp) = match tok.split_once('^') {
        Some((s, e)) => (s, e.parse::<i32>().ok()?),
        None => (tok, 1),
    };
    let (e, f) = symbol(sym)?;
    Some((e.map(|x| x * exp), f.powi(exp)))
}

/// The base units of `unit`, or `None` if a symbol is unknown or the text
/// is empty.
pub fn parse(unit: &str) -> Option<BaseUnit> {
    let mut exponents = [0; 8];
    let mut factor_si = 1.0;
    let mut any = false;
    for (part_index, part) in unit.split('/').enumerate() {
        let sign = if part_index == 0 { 1 } else { -1 };
        let mut in_part = false;
        for tok in part.split(|c: char| c.is_whitespace() || c == '*') {
            if tok.is_empty() {
                continue;
            }
            let (e, f) = factor(tok)?;
            for i in 0..8 {
                exponents[i] += sign * e[i];
            }
            factor_si *= f.powi(sign);
            in_part = true;
        }
        // "m/" or "/s" or "m//s": not a unit we can read.
        if !in_part {
            return None;
        }
        any = true;
    }
    any.then_some(BaseUnit {
        exponents,
        factor: factor_si,
    })
}

/// The unit of the `order`-th time derivative of a quantity in `unit`
/// (`"m"` -> `"m/s"`, `"m/s^2"`; `""` -> `"1/s"`, `"1/s^2"`).
pub fn derivative_unit(unit: &str, order: u32) -> String {
    let per = if order == 1 {
        "s".to_string()
    } else {
        format!("s^{order}")
    };
    if unit.is_empty() {
        format!("1/{per}")
    } else {
        format!("{unit}/{per}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exps(unit: &str) -> [i32; 8] {
        parse(unit).unwrap().exponents
    }

    #[test]
    fn the_units_of_the_specs() {
        assert_eq!(exps("N s/m"), [1, 0, -1, 0, 0, 0, 0, 0]);
        assert_eq!(exps("kg m^2"), [1, 2, 0, 0, 0, 0, 0, 0]);
        assert_eq!(exps("m/s^2"), [0, 1, -2, 0, 0, 0, 0, 0]);
        assert_eq!(exps("N m s/rad"), [1, 2, -1, 0, 0, 0, 0, -1]);
        assert_eq!(exps("kg/m^3"), [1, -3, 0, 0, 0, 0, 0, 0]);
        assert_eq!(exps("N/m^2"), [1, -1, -2, 0, 0, 0, 0, 0]);
        assert_eq!(exps("rad/s/s"), exps("rad/s^2"));
        assert_eq!(exps("1/s"), [0, 0, -1, 0, 0, 0, 0, 0]);
        assert_eq!(exps("J/kg K"), [0, 2, -2, 0, -1, 0, 0, 0]);
        let deg = parse("deg").unwrap();
        assert!((deg.factor - 0.017453292519943295).abs() < 1e-18);
        assert!((parse("kN/mm").unwrap().factor - 1e6).abs() < 1e-6);
    }

    #[test]
    fn unknown_or_malformed_units_have_no_base_units() {
        for u in ["", "furlong", "m/", "/s", "m^x", "m//s", "%"] {
            assert_eq!(parse(u), None, "{u:?}");
        }
    }

    #[test]
    fn derivative_units() {
        assert_eq!(derivative_unit("m", 1), "m/s");
        assert_eq!(derivative_unit("rad", 2), "rad/s^2");
        assert_eq!(derivative_unit("", 1), "1/s");
        assert_eq!(exps(&derivative_unit("m/s", 1)), exps("m/s^2"));
    }
}
