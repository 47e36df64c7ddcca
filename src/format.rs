//! Numbers and names for people: the one formatting rule of the report and the terminal.
//!
//! - A value alone has [`DIGITS`] (4) significant digits, trailing zeros dropped, in plain
//!   decimals for 1e-3 <= |v| < 1e6 (the integer part is never rounded: 5273, 15072) and
//!   scientific notation with a short mantissa outside (1.24e-5); a value that rounds to zero
//!   is "0", never "-0" or "-0.0"; a missing or non-finite value is "n/a" ([`readable`]).
//! - A value with an error bound is written "value +/- bound": the bound with 2 significant
//!   digits, the value to the same decimal place, so the digits shown are the digits known
//!   ([`with_bound`]: "2.2350 +/- 0.0011 N").
//! - A length, time or other SI quantity far from 1 gets an SI prefix instead of an exponent
//!   ([`si`]: "100.3 nm", not "1.003e-7 m").
//! - Data files (CSV, JSON) keep full precision (`data::num`); gaps converted from m to um are
//!   cleaned of binary round-off first ([`clean`]: 12.4, not 12.400000000000004).
//! - Enumerated settings are printed with the spelling of the geometry file or the flag
//!   (`quadratic`, `literal-rest-gap`), which is their serde name ([`spelling`]), never the
//!   Rust variant name.

/// Significant digits of a value shown without a bound.
pub const DIGITS: usize = 4;

fn trim_zeros(t: &str) -> String {
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t.to_string()
    }
}

/// "-0" to "0", "-0.00" to "0.00": a value that rounds to zero has no sign.
fn unsign_zero(t: String) -> String {
    let digits_zero = t
        .trim_start_matches('-')
        .split('e')
        .next()
        .is_some_and(|m| m.chars().all(|c| c == '0' || c == '.'));
    match t.strip_prefix('-') {
        Some(rest) if digits_zero => rest.to_string(),
        _ => t,
    }
}

/// `v` with `digits` significant digits by the module's rule ("n/a" when not finite).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let after = (digits as i32 - 1 - a.log10().floor() as i32).clamp(0, 12) as usize;
        unsign_zero(trim_zeros(&format!("{v:.after$}")))
    } else {
        let t = format!("{v:.prec$e}", prec = digits - 1);
        match t.split_once('e') {
            Some((m, e)) => unsign_zero(format!("{}e{e}", trim_zeros(m))),
            None => t,
        }
    }
}

/// A value for people: [`sig`] with [`DIGITS`] significant digits (13.02, 0.03, 1500, 1.24e-5,
/// "n/a" when not finite).
pub fn readable(v: f64) -> String {
    sig(v, DIGITS)
}

/// [`readable`] of an optional value ("n/a" for `None`).
pub fn readable_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".into(), readable)
}

/// `v` with a fixed number of decimals (percentages, dB, degrees), never "-0.0".
pub fn fixed(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    unsign_zero(format!("{v:.decimals$}"))
}

/// The decimal exponent of the last digit shown for a bound: 2 significant digits of `bound`.
fn last_digit_exponent(bound: f64) -> i32 {
    bound.abs().log10().floor() as i32 - 1
}

/// "value +/- bound unit": the bound to 2 significant digits, the value to the same decimal
/// place (2.23498 with 0.00113 N gives "2.2350 +/- 0.0011 N"); values far from 1 share one
/// power of ten ("(1.8407 +/- 0.0021)e-2 H"). Without a bound (`None`, zero or not finite) the
/// value alone by [`readable`]. `unit` may be empty.
pub fn with_bound(v: f64, bound: Option<f64>, unit: &str) -> String {
    let sp = if unit.is_empty() { "" } else { " " };
    let Some(b) = bound.filter(|b| b.is_finite() && *b > 0.0) else {
        return format!("{}{sp}{unit}", readable(v));
    };
    if !v.is_finite() {
        return format!("n/a{sp}{unit}");
    }
    let scale = v.abs().max(b);
    let e10 = if (1e-3..1e6).contains(&scale) {
        0
    } else {
        scale.log10().floor() as i32
    };
    let p = 10f64.powi(e10);
    let (vs, bs) = (v / p, b / p);
    let last = last_digit_exponent(bs);
    let (value, bound) = if last > 0 {
        // digits left of the point are not known either: round both to 10^last
        let q = 10f64.powi(last);
        (
            unsign_zero(format!("{:.0}", (vs / q).round() * q)),
            format!("{:.0}", (bs / q).round() * q),
        )
    } else {
        let after = (-last) as usize;
        (
            unsign_zero(format!("{vs:.after$}")),
            format!("{bs:.after$}"),
        )
    };
    if e10 == 0 {
        format!("{value} +/- {bound}{sp}{unit}")
    } else {
        format!("({value} +/- {bound})e{e10}{sp}{unit}")
    }
}

/// `v` in `unit` with an SI prefix (p, n, u, m, none, k, M, G) chosen so that the number is in
/// [1, 1000), then [`readable`]: `si(1.0028e-7, "m")` is "100.3 nm", `si(0.03, "N")` "30 mN",
/// `si(6.476e-4, "s")` "647.6 us". Zero is "0 unit"; not finite "n/a".
pub fn si(v: f64, unit: &str) -> String {
    if !v.is_finite() {
        return "n/a".into();
    }
    if v == 0.0 {
        return format!("0 {unit}");
    }
    const PREFIX: [(i32, &str); 8] = [
        (-12, "p"),
        (-9, "n"),
        (-6, "u"),
        (-3, "m"),
        (0, ""),
        (3, "k"),
        (6, "M"),
        (9, "G"),
    ];
    let e = v.abs().log10().floor() as i32;
    let e3 = (e.div_euclid(3) * 3).clamp(-12, 9);
    let prefix = PREFIX.iter().find(|(x, _)| *x == e3).map_or("", |(_, p)| p);
    let scaled = v / 10f64.powi(e3);
    // 999.96 rounds to "1000": move to the next prefix
    let text = readable(scaled);
    if text.trim_start_matches('-').starts_with("1000") && e3 < 9 {
        let up = PREFIX
            .iter()
            .find(|(x, _)| *x == e3 + 3)
            .map_or("", |(_, p)| p);
        return format!("{} {up}{unit}", readable(scaled / 1e3));
    }
    format!("{text} {prefix}{unit}")
}

/// `v` rounded to 12 significant digits: removes the binary round-off of a unit conversion
/// (62.4e-6 - 50e-6 in um is 12.400000000000004; cleaned 12.4) and keeps every digit a person
/// typed.
pub fn clean(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// The shortest round-trip text of `v` (the data-file rule: full precision, plain decimals for 1e-3 <= |v| < 1e15); empty for non-finite values.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A length in m as um for names and tables, cleaned ([`clean`]) and in shortest form:
/// 1.2400000000000004e-5 m is "12.4".
pub fn um(v_m: f64) -> String {
    num(clean(v_m * 1e6))
}

/// The serde spelling of a unit-like enum value (the geometry file's or the flag's word:
/// `quadratic`, `literal-rest-gap`, `bdf2`), or its JSON text for any other value.
pub fn spelling<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        Ok(other) => other.to_string(),
        Err(_) => "n/a".into(),
    }
}

/// How a column of a [`text_table`] is aligned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// Text: left-aligned.
    Left,
    /// Numbers: right-aligned.
    Right,
}

/// A plain-text table for the terminal: every column as wide as its widest cell, text columns
/// left-aligned and numbers right-aligned, two spaces between columns, each line indented by
/// `indent` spaces and ending in `\n` (no trailing spaces). `align` has one entry per column.
pub fn text_table(indent: usize, align: &[Align], header: &[&str], rows: &[Vec<String>]) -> String {
    let n = align.len();
    let mut width = vec![0usize; n];
    let all = std::iter::once(header.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .filter(|h| h.iter().any(|c| !c.is_empty()))
        .chain(rows.iter().cloned())
        .collect::<Vec<_>>();
    for r in &all {
        for (k, c) in r.iter().enumerate().take(n) {
            width[k] = width[k].max(c.chars().count());
        }
    }
    let mut out = String::new();
    for r in &all {
        let mut line = " ".repeat(indent);
        for (k, c) in r.iter().enumerate().take(n) {
            let pad = width[k] - c.chars().count();
            if k > 0 {
                line.push_str("  ");
            }
            match align[k] {
                Align::Left => {
                    line.push_str(c);
                    line.push_str(&" ".repeat(pad));
                }
                Align::Right => {
                    line.push_str(&" ".repeat(pad));
                    line.push_str(c);
                }
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_significant_digits_without_trailing_zeros_or_negative_zero() {
        assert_eq!(readable(5273.2671), "5273");
        assert_eq!(readable(1507.1908), "1507");
        assert_eq!(readable(13.019), "13.02");
        assert_eq!(readable(0.03), "0.03");
        assert_eq!(readable(0.001), "0.001");
        assert_eq!(readable(60.0), "60");
        assert_eq!(readable(-2.5), "-2.5");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(-0.0), "0");
        assert_eq!(readable(1.24e-5), "1.24e-5");
        assert_eq!(readable(6.02e23), "6.02e23");
        assert_eq!(readable(999_999.0), "999999");
        assert_eq!(readable(f64::NAN), "n/a");
        assert_eq!(readable_opt(None), "n/a");
        assert_eq!(fixed(-0.0001, 1), "0.0");
        assert_eq!(fixed(-0.04, 1), "0.0");
        assert_eq!(fixed(-0.06, 1), "-0.1");
        assert_eq!(fixed(73.805, 1), "73.8");
        for v in [13.019, 0.0312, 4.567e-4, 2.5e7, 1.0, -7.77e-9] {
            let back: f64 = readable(v).parse().unwrap();
            assert!((back / v - 1.0).abs() < 5e-4, "{v}: {}", readable(v));
        }
    }

    #[test]
    fn a_bound_sets_the_digits_of_its_value() {
        assert_eq!(
            with_bound(2.23498, Some(0.00113), "N"),
            "2.2350 +/- 0.0011 N"
        );
        assert_eq!(with_bound(1507.19, Some(3.2), "Hz"), "1507.2 +/- 3.2 Hz");
        assert_eq!(with_bound(1507.19, Some(32.0), "Hz"), "1507 +/- 32 Hz");
        assert_eq!(with_bound(1507.19, Some(320.0), "Hz"), "1510 +/- 320 Hz");
        assert_eq!(
            with_bound(1.840786e-2, Some(2.1e-5), "H"),
            "0.018408 +/- 0.000021 H"
        );
        assert_eq!(
            with_bound(1.2e-7, Some(3e-10), "m"),
            "(1.2000 +/- 0.0030)e-7 m"
        );
        assert_eq!(with_bound(-0.00001, Some(0.02), ""), "0.000 +/- 0.020");
        // no bound: the value alone
        assert_eq!(with_bound(2.23498, None, "N"), "2.235 N");
        assert_eq!(with_bound(2.23498, Some(f64::NAN), "N"), "2.235 N");
        assert_eq!(with_bound(2.23498, Some(0.0), ""), "2.235");
    }

    #[test]
    fn si_prefixes_replace_exponents() {
        assert_eq!(si(1.0028e-7, "m"), "100.3 nm");
        assert_eq!(si(0.03, "N"), "30 mN");
        assert_eq!(si(6.476e-4, "s"), "647.6 us");
        assert_eq!(si(2.235, "N"), "2.235 N");
        assert_eq!(si(5000.0, "N/m"), "5 kN/m");
        assert_eq!(si(999.96e-9, "m"), "1 um");
        assert_eq!(si(-3.5e-3, "m"), "-3.5 mm");
        assert_eq!(si(0.0, "m"), "0 m");
    }

    #[test]
    fn gaps_lose_their_binary_round_off() {
        let g = 62.4e-6 - 50e-6;
        assert_ne!(format!("{}", g * 1e6), "12.4");
        assert_eq!(um(g), "12.4");
        assert_eq!(um(62.4e-6), "62.4");
        assert_eq!(clean(0.1 + 0.2), 0.3);
        assert_eq!(clean(1.0 / 3.0), 0.333333333333);
    }

    #[test]
    fn enum_values_print_as_their_serde_names() {
        assert_eq!(spelling(&crate::mesh::Order::Quadratic), "quadratic");
        assert_eq!(spelling(&1.5), "1.5");
    }

    #[test]
    fn text_tables_align_text_left_and_numbers_right() {
        let t = text_table(
            2,
            &[Align::Left, Align::Right],
            &["name", "value"],
            &[
                vec![
                    "operating time (eddy-current transient)".into(),
                    "0.6476".into(),
                ],
                vec!["stick margin".into(), "2.006".into()],
            ],
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[2].starts_with("  stick margin "));
        assert_eq!(lines[1].len(), lines[2].len());
        assert!(lines[2].ends_with(" 2.006"));
        assert!(lines.iter().all(|l| !l.ends_with(' ')));
    }
}
