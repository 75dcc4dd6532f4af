//! A small parser for unit strings, mapping them to the FMI 2.0 `<BaseUnit>` exponents
//! (kg, m, s, A, K, mol, cd, rad) plus `factor` and `offset`
//! (BaseUnit_value = factor * Unit_value + offset).
//!
//! Grammar (Modelica-style unit strings, as used in FMI):
//! ```text
//! unit        := "1" [ "/" denominator ] | product [ "/" denominator ]
//! product     := factor { "." factor }
//! denominator := factor | "(" product ")"
//! factor      := [prefix] symbol [ ["+"|"-"] digits ]     e.g. m, s2, s-1, mA, kN
//! ```
//! Following the FMI 2.0 spec's own table, angles keep a `rad` exponent: `deg` is rad with
//! factor pi/180, `rpm` is rad/s with factor 2*pi/60 and `Hz` is rad/s with factor 2*pi.
//! Unknown symbols are an error (reported when the model description is generated).

use std::f64::consts::PI;

/// Exponents in the order kg, m, s, A, K, mol, cd, rad.
pub type Exponents = [i32; 8];
pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

#[derive(Clone, Debug, PartialEq)]
pub struct BaseUnit {
    pub exponents: Exponents,
    pub factor: f64,
    pub offset: f64,
}

impl BaseUnit {
    fn new(exponents: Exponents, factor: f64) -> Self {
        BaseUnit {
            exponents,
            factor,
            offset: 0.0,
        }
    }
    fn pow(&self, e: i32) -> Self {
        let mut ex = self.exponents;
        for x in ex.iter_mut() {
            *x *= e;
        }
        BaseUnit {
            exponents: ex,
            factor: self.factor.powi(e),
            offset: 0.0,
        }
    }
    fn mul(&self, o: &BaseUnit) -> Self {
        let mut ex = self.exponents;
        for (x, y) in ex.iter_mut().zip(o.exponents.iter()) {
            *x += *y;
        }
        BaseUnit {
            exponents: ex,
            factor: self.factor * o.factor,
            offset: 0.0,
        }
    }
}

//                           kg  m   s   A  K mol cd rad
const DIMLESS: Exponents = [0, 0, 0, 0, 0, 0, 0, 0];

/// (symbol, exponents, factor, offset, accepts SI prefixes)
fn symbol(sym: &str) -> Option<(Exponents, f64, f64, bool)> {
    let e = |kg, m, s, a, k, mol, cd, rad| [kg, m, s, a, k, mol, cd, rad];
    Some(match sym {
        "kg" => (e(1, 0, 0, 0, 0, 0, 0, 0), 1.0, 0.0, false),
        "g" => (e(1, 0, 0, 0, 0, 0, 0, 0), 1e-3, 0.0, true),
        "m" => (e(0, 1, 0, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "s" => (e(0, 0, 1, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "A" => (e(0, 0, 0, 1, 0, 0, 0, 0), 1.0, 0.0, true),
        "K" => (e(0, 0, 0, 0, 1, 0, 0, 0), 1.0, 0.0, true),
        "mol" => (e(0, 0, 0, 0, 0, 1, 0, 0), 1.0, 0.0, true),
        "cd" => (e(0, 0, 0, 0, 0, 0, 1, 0), 1.0, 0.0, true),
        "rad" => (e(0, 0, 0, 0, 0, 0, 0, 1), 1.0, 0.0, true),
        "N" => (e(1, 1, -2, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "J" => (e(1, 2, -2, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "W" => (e(1, 2, -3, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "Pa" => (e(1, -1, -2, 0, 0, 0, 0, 0), 1.0, 0.0, true),
        "bar" => (e(1, -1, -2, 0, 0, 0, 0, 0), 1e5, 0.0, true),
        "V" => (e(1, 2, -3, -1, 0, 0, 0, 0), 1.0, 0.0, true),
        "Ohm" => (e(1, 2, -3, -2, 0, 0, 0, 0), 1.0, 0.0, true),
        "S" => (e(-1, -2, 3, 2, 0, 0, 0, 0), 1.0, 0.0, true),
        "H" => (e(1, 2, -2, -2, 0, 0, 0, 0), 1.0, 0.0, true),
        "F" => (e(-1, -2, 4, 2, 0, 0, 0, 0), 1.0, 0.0, true),
        "C" => (e(0, 0, 1, 1, 0, 0, 0, 0), 1.0, 0.0, true),
        "T" => (e(1, 0, -2, -1, 0, 0, 0, 0), 1.0, 0.0, true),
        "Wb" => (e(1, 2, -2, -1, 0, 0, 0, 0), 1.0, 0.0, true),
        "Hz" => (e(0, 0, -1, 0, 0, 0, 0, 1), 2.0 * PI, 0.0, true),
        "l" | "L" => (e(0, 3, 0, 0, 0, 0, 0, 0), 1e-3, 0.0, true),
        "deg" => (e(0, 0, 0, 0, 0, 0, 0, 1), PI / 180.0, 0.0, false),
        "rev" => (e(0, 0, 0, 0, 0, 0, 0, 1), 2.0 * PI, 0.0, false),
        "rpm" => (e(0, 0, -1, 0, 0, 0, 0, 1), 2.0 * PI / 60.0, 0.0, false),
        "min" => (e(0, 0, 1, 0, 0, 0, 0, 0), 60.0, 0.0, false),
        "h" => (e(0, 0, 1, 0, 0, 0, 0, 0), 3600.0, 0.0, false),
        "d" => (e(0, 0, 1, 0, 0, 0, 0, 0), 86400.0, 0.0, false),
        "Ah" => (e(0, 0, 1, 1, 0, 0, 0, 0), 3600.0, 0.0, true),
        "Wh" => (e(1, 2, -2, 0, 0, 0, 0, 0), 3600.0, 0.0, true),
        "degC" => (e(0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15, false),
        "%" => (DIMLESS, 0.01, 0.0, false),
        _ => return None,
    })
}

fn prefix(p: &str) -> Option<f64> {
    Some(match p {
        "T" => 1e12,
        "G" => 1e9,
        "M" => 1e6,
        "k" => 1e3,
        "h" => 1e2,
        "da" => 1e1,
        "d" => 1e-1,
        "c" => 1e-2,
        "m" => 1e-3,
        "u" | "\u{b5}" => 1e-6,
        "n" => 1e-9,
        "p" => 1e-12,
        _ => return None,
    })
}

fn resolve_symbol(sym: &str, unit: &str) -> Result<(BaseUnit, bool), String> {
    if let Some((ex, f, off, _)) = symbol(sym) {
        return Ok((
            BaseUnit {
                exponents: ex,
                factor: f,
                offset: off,
            },
            off != 0.0,
        ));
    }
    // Try prefix + symbol ("da" is the only two-letter prefix).
    for plen in [1usize, 2] {
        if sym.len() > plen && sym.is_char_boundary(plen) {
            let (p, rest) = sym.split_at(plen);
            if let (Some(pf), Some((ex, f, _, true))) = (prefix(p), symbol(rest)) {
                return Ok((BaseUnit::new(ex, pf * f), false));
            }
        }
    }
    // Also accept the micro sign (2 bytes in UTF-8).
    if let Some(rest) = sym.strip_prefix('\u{b5}') {
        if let Some((ex, f, _, true)) = symbol(rest) {
            return Ok((BaseUnit::new(ex, 1e-6 * f), false));
        }
    }
    Err(format!("unknown unit symbol \"{sym}\" in unit \"{unit}\""))
}

/// Parses one factor like "s2", "m-1", "mA", "%".
fn parse_factor(text: &str, unit: &str) -> Result<(BaseUnit, bool), String> {
    if text.is_empty() {
        return Err(format!("empty factor in unit \"{unit}\""));
    }
    let sym_end = text
        .find(|c: char| c.is_ascii_digit() || c == '-' || c == '+')
        .unwrap_or(text.len());
    let (sym, exp) = text.split_at(sym_end);
    if sym.is_empty() {
        return Err(format!(
            "factor \"{text}\" in unit \"{unit}\" has no symbol (only a plain \"1\" numerator is allowed)"
        ));
    }
    let e: i32 = if exp.is_empty() {
        1
    } else {
        exp.parse()
            .map_err(|_| format!("bad exponent \"{exp}\" in unit \"{unit}\""))?
    };
    if e == 0 {
        return Err(format!("zero exponent in unit \"{unit}\""));
    }
    let (b, has_offset) = resolve_symbol(sym, unit)?;
    if has_offset && e != 1 {
        return Err(format!(
            "unit \"{unit}\": \"{sym}\" has an offset and cannot take an exponent"
        ));
    }
    if has_offset {
        Ok((b, true))
    } else {
        Ok((b.pow(e), false))
    }
}

fn parse_product(text: &str, unit: &str) -> Result<(BaseUnit, usize, bool), String> {
    let mut acc = BaseUnit::new(DIMLESS, 1.0);
    let mut n = 0;
    let mut offset_unit = None;
    for part in text.split('.') {
        let (b, has_off) = parse_factor(part, unit)?;
        if has_off {
            offset_unit = Some(b.clone());
        }
        acc = acc.mul(&b);
        n += 1;
    }
    if let Some(o) = offset_unit {
        if n != 1 {
            return Err(format!(
                "unit \"{unit}\": a unit with an offset (like degC) must stand alone"
            ));
        }
        return Ok((o, 1, true));
    }
    Ok((acc, n, false))
}

/// Parses a unit string into base-unit exponents, factor and offset.
pub fn parse_unit(unit: &str) -> Result<BaseUnit, String> {
    let u = unit.trim();
    if u.is_empty() || u != unit {
        return Err(format!(
            "unit \"{unit}\" is empty or has surrounding whitespace"
        ));
    }
    if u.contains(char::is_whitespace) || u.contains('*') || u.contains('^') {
        return Err(format!(
            "unit \"{unit}\": use \".\" for products and trailing digits for exponents (e.g. \"N.m\", \"m/s2\")"
        ));
    }
    let (num, den) = match u.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (u, None),
    };
    let numerator = if num == "1" {
        BaseUnit::new(DIMLESS, 1.0)
    } else {
        let (b, _, off) = parse_product(num, unit)?;
        if off && den.is_some() {
            return Err(format!(
                "unit \"{unit}\": a unit with an offset cannot be divided"
            ));
        }
        b
    };
    let Some(den) = den else {
        return Ok(numerator);
    };
    let den_b = if let Some(inner) = den.strip_prefix('(') {
        let inner = inner
            .strip_suffix(')')
            .ok_or_else(|| format!("unit \"{unit}\": unbalanced parenthesis"))?;
        parse_product(inner, unit)?.0
    } else {
        if den.contains('/') || den.contains('.') {
            return Err(format!(
                "unit \"{unit}\": only one factor may follow \"/\"; write \"a/(b.c)\" for a product"
            ));
        }
        let (b, off) = parse_factor(den, unit)?;
        if off {
            return Err(format!(
                "unit \"{unit}\": a unit with an offset cannot be a divisor"
            ));
        }
        b
    };
    Ok(numerator.mul(&den_b.pow(-1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ex(u: &str) -> Exponents {
        parse_unit(u).unwrap().exponents
    }
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn derived_units() {
        //                         kg m  s  A  K mol cd rad
        assert_eq!(ex("m/s2"), [0, 1, -2, 0, 0, 0, 0, 0]);
        assert_eq!(ex("N.s2"), [1, 1, 0, 0, 0, 0, 0, 0]);
        assert_eq!(ex("N.m.s2"), [1, 2, 0, 0, 0, 0, 0, 0]);
        // Rotor coefficients per (rad/s)^2 and per rad/s: the rad exponent is kept.
        assert_eq!(ex("N.s2/rad2"), [1, 1, 0, 0, 0, 0, 0, -2]);
        assert_eq!(ex("N.m.s2/rad2"), [1, 2, 0, 0, 0, 0, 0, -2]);
        assert_eq!(ex("kg/rad"), [1, 0, 0, 0, 0, 0, 0, -1]);
        assert_eq!(ex("kg.m2"), [1, 2, 0, 0, 0, 0, 0, 0]);
        assert_eq!(ex("rad/s"), [0, 0, -1, 0, 0, 0, 0, 1]);
        assert_eq!(ex("V"), [1, 2, -3, -1, 0, 0, 0, 0]);
        assert_eq!(ex("A"), [0, 0, 0, 1, 0, 0, 0, 0]);
        assert_eq!(ex("W"), [1, 2, -3, 0, 0, 0, 0, 0]);
        assert_eq!(ex("Ohm"), [1, 2, -3, -2, 0, 0, 0, 0]);
        assert_eq!(ex("H"), [1, 2, -2, -2, 0, 0, 0, 0]);
        assert_eq!(ex("V.s/rad"), [1, 2, -2, -1, 0, 0, 0, -1]);
        assert_eq!(ex("N.m/A"), [1, 2, -2, -1, 0, 0, 0, 0]);
        assert_eq!(ex("1"), [0; 8]);
        assert_eq!(ex("1/s"), [0, 0, -1, 0, 0, 0, 0, 0]);
        assert_eq!(ex("J"), [1, 2, -2, 0, 0, 0, 0, 0]);
        assert_eq!(ex("kg/(m.s2)"), [1, -1, -2, 0, 0, 0, 0, 0]);
        assert_eq!(ex("s-1"), [0, 0, -1, 0, 0, 0, 0, 0]);
        // N.m.s/rad (rotational damping) keeps the rad exponent.
        assert_eq!(ex("N.m.s/rad"), [1, 2, -1, 0, 0, 0, 0, -1]);
    }

    #[test]
    fn factors_and_offsets() {
        assert!(close(parse_unit("deg").unwrap().factor, PI / 180.0));
        assert!(close(parse_unit("rpm").unwrap().factor, 2.0 * PI / 60.0));
        assert_eq!(ex("rpm"), [0, 0, -1, 0, 0, 0, 0, 1]);
        assert!(close(parse_unit("Ah").unwrap().factor, 3600.0));
        let mah = parse_unit("mA.h").unwrap();
        assert_eq!(mah.exponents, [0, 0, 1, 1, 0, 0, 0, 0]);
        assert!(close(mah.factor, 3.6));
        assert!(close(parse_unit("mAh").unwrap().factor, 3.6));
        assert!(close(parse_unit("km/h").unwrap().factor, 1.0 / 3.6));
        assert!(close(parse_unit("g").unwrap().factor, 1e-3));
        assert!(close(parse_unit("mm").unwrap().factor, 1e-3));
        assert!(close(parse_unit("ms").unwrap().factor, 1e-3));
        assert!(close(parse_unit("min").unwrap().factor, 60.0));
        assert!(close(parse_unit("kW").unwrap().factor, 1e3));
        let c = parse_unit("degC").unwrap();
        assert_eq!((c.factor, c.offset), (1.0, 273.15));
    }

    #[test]
    fn errors_are_clear() {
        let e = parse_unit("furlong/s").unwrap_err();
        assert!(e.contains("furlong"), "{e}");
        assert!(parse_unit("m/s/s").is_err());
        assert!(parse_unit("N m").is_err());
        assert!(parse_unit("").is_err());
        assert!(parse_unit("degC2").is_err());
        assert!(parse_unit("degC.m").is_err());
        assert!(parse_unit("m/(s").is_err());
        assert!(parse_unit("2").is_err());
    }
}
