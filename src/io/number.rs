//! Decimal numbers at the front of a byte string, as the sample files write them (`0.001000`,
//! `-1.92e2`, `3.3108000e+04`): [`parse_partial`], the same answer as `fast_float2`'s, faster on
//! the short numbers that fill such files.
//!
//! A number of at most 19 digits whose value as an integer `m` is below 2^53 and whose decimal
//! exponent `e` (after moving the point) lies within +-22 is `m * 10^e` or `m / 10^-e`: both
//! operands are exact doubles, so the one correctly rounded operation gives the correctly
//! rounded result (Clinger's fast path). Anything else (more digits, larger exponents,
//! `inf`/`nan`, a malformed token) goes to `fast_float2`, so the answer is always its own, bit
//! for bit; the unit tests compare the two on generated numbers.

/// Exact powers of ten as doubles (10^22 is the largest).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Largest integer below which every integer is an exact double.
const EXACT_INT: u64 = 1 << 53;

/// The number at the front of `s` and the bytes it took, as
/// `fast_float2::parse_partial::<f64, _>` gives them.
#[inline]
pub fn parse_partial(s: &[u8]) -> Result<(f64, usize), fast_float2::Error> {
    match fast_path(s) {
        Some(r) => Ok(r),
        None => fast_float2::parse_partial::<f64, _>(s),
    }
}

/// Clinger's fast path, or `None` when it does not apply (or the token is unusual: the general
/// parser then decides, errors included). Only a token that ends at the end of `s` or at a
/// byte that cannot continue a number is taken.
#[inline]
fn fast_path(s: &[u8]) -> Option<(f64, usize)> {
    let mut i = 0;
    let negative = match s.first()? {
        b'-' => {
            i = 1;
            true
        }
        b'+' => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut m: u64 = 0;
    let mut digits = 0usize;
    let (after_int, int_digits) = take_digits(s, i, &mut m, &mut digits)?;
    i = after_int;
    let mut frac_digits = 0i32;
    if s.get(i) == Some(&b'.') {
        let (after_frac, n) = take_digits(s, i + 1, &mut m, &mut digits)?;
        if int_digits == 0 && n == 0 {
            return None;
        }
        i = after_frac;
        frac_digits = n as i32;
    } else if int_digits == 0 {
        return None;
    }
    let mut exp: i32 = 0;
    if matches!(s.get(i), Some(b'e' | b'E')) {
        i += 1;
        let exp_negative = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let exp_start = i;
        while let Some(&b) = s.get(i) {
            if !b.is_ascii_digit() {
                break;
            }
            if i - exp_start >= 4 {
                return None;
            }
            exp = exp * 10 + i32::from(b - b'0');
            i += 1;
        }
        if i == exp_start {
            return None;
        }
        if exp_negative {
            exp = -exp;
        }
    }
    // A byte that could continue a number in some other spelling: let the general parser say.
    if s.get(i)
        .is_some_and(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'+' | b'-'))
    {
        return None;
    }
    if m >= EXACT_INT {
        return None;
    }
    let e = exp - frac_digits;
    let v = m as f64;
    let v = match e {
        0 => v,
        1..=22 => v * POW10[e as usize],
        -22..=-1 => v / POW10[(-e) as usize],
        _ => return None,
    };
    Some((if negative { -v } else { v }, i))
}

/// Append the digits at `s[i..]` to `m` (`digits` counts them over the whole number): the index
/// after them and how many there were, or `None` beyond 19 in all (a 20th could overflow `m`).
#[inline]
fn take_digits(s: &[u8], mut i: usize, m: &mut u64, digits: &mut usize) -> Option<(usize, usize)> {
    let start = i;
    while let Some(&b) = s.get(i) {
        if !b.is_ascii_digit() {
            break;
        }
        if *digits == 19 {
            return None;
        }
        *m = *m * 10 + u64::from(b - b'0');
        *digits += 1;
        i += 1;
    }
    Some((i, i - start))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn general(s: &str) -> Result<(f64, usize), fast_float2::Error> {
        fast_float2::parse_partial::<f64, _>(s.as_bytes())
    }

    fn same(s: &str) {
        let ours = parse_partial(s.as_bytes());
        let theirs = general(s);
        match (ours, theirs) {
            (Ok((a, n)), Ok((b, m))) => {
                assert_eq!(a.to_bits(), b.to_bits(), "{s:?}: {a} vs {b}");
                assert_eq!(n, m, "{s:?}");
            }
            (Err(_), Err(_)) => {}
            (o, t) => panic!("{s:?}: {o:?} vs {t:?}"),
        }
    }

    #[test]
    fn the_files_spellings_take_the_fast_path_and_agree() {
        for s in [
            "0.000000",
            "0.001000\t",
            "-1.92e2 ",
            "8.366e3\n",
            "3e0",
            "3.3108000e+04",
            "2.9840000e-02   3.3",
            "-0",
            "-0.0",
            "+5",
            "1766000000.123456",
            "9007199254740991",
            "1.",
            ".5",
            "12345678901234e-22",
        ] {
            assert!(fast_path(s.as_bytes()).is_some(), "{s:?}");
            same(s);
        }
    }

    #[test]
    fn everything_else_goes_to_the_general_parser() {
        for s in [
            "9007199254740993",
            "12345678901234567890",
            "123456789012345678e-22",
            "0.00000000000000000001",
            "1e23",
            "1e-400",
            "1e",
            "1e+",
            ".",
            "-",
            "",
            "inf",
            "nan",
            "0x10",
            "1.5.2",
            "1_000",
            "1e5x",
            "--1",
            "1e10000",
        ] {
            assert!(fast_path(s.as_bytes()).is_none(), "{s:?}");
            same(s);
        }
    }

    proptest! {
        #[test]
        fn agrees_with_the_general_parser_bit_for_bit(
            sign in prop::sample::select(vec!["", "-", "+"]),
            int in "[0-9]{0,12}",
            frac in prop::option::of("[0-9]{0,12}"),
            exp in prop::option::of((prop::sample::select(vec!["e", "E"]), prop::sample::select(vec!["", "-", "+"]), 0u32..40)),
            tail in prop::sample::select(vec!["", " ", "\t", "\n", "\r\n", "x", "."]),
        ) {
            let mut s = format!("{sign}{int}");
            if let Some(f) = frac {
                s.push('.');
                s.push_str(&f);
            }
            if let Some((e, es, v)) = exp {
                s.push_str(&format!("{e}{es}{v}"));
            }
            s.push_str(tail);
            same(&s);
        }

        #[test]
        fn agrees_on_any_double_written_as_rust_writes_it(x in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
            same(&format!("{x}"));
            same(&format!("{x:e}"));
            same(&format!("{x:.6}"));
        }
    }
}
