//! Writing the IMUCalibDumper layout: every value preceded by a tab, one sample a line, `\n`.
//!
//! - Timestamps: fixed notation, exactly 6 decimals (`\t511.718000`), i.e. rounded to the nearest
//!   microsecond (ties to even). Microsecond resolution holds at any duration, unlike C++'s
//!   default 6 significant digits. [`written_timestamp`] returns the value a reader gets back, so
//!   a caller can calibrate on exactly what the files hold.
//! - Values: scientific notation that reads back bit for bit, spelled like Rust's `{:e}`
//!   (`3.3108e4`, `-1.5e-3`, `0e0`). Integers (the usual raw counts) and any value whose shortest
//!   round-trip form has at most 15 significant digits (what a device prints) are written in that
//!   shortest form, identical to `{:e}`; other values get 17 correctly rounded significant digits
//!   (`{:e}` might need only 16). IMU-TK's reader (C++ `>>`) and numpy accept all of it.
//!
//! Values and timestamps are formatted by hand (exact integer arithmetic, checked against `std`
//! by property tests), because `std`'s float formatting costs about 100 ns a value; values
//! outside `[1e-16, 1e16)` fall back to `std`. Lines are formatted in parallel into reused block
//! buffers, then written in order.

use std::io::{self, Write};
use std::path::Path;

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::io::FormatError;
use crate::sample::Recording;

/// Append one sample in the IMUCalibDumper layout (`\t<t>\t<x>\t<y>\t<z>\n`).
///
/// Values are written as they are; [`write_triad`] checks them for NaN and infinity first.
pub fn format_line(buf: &mut Vec<u8>, t_s: f64, xyz: &Vector3<f64>) {
    buf.push(b'\t');
    push_timestamp(buf, t_s);
    for v in xyz.iter() {
        buf.push(b'\t');
        push_value(buf, *v);
    }
    buf.push(b'\n');
}

/// The timestamp a reader gets back from the file for `t_s` (rounded to the microsecond).
pub fn written_timestamp(t_s: f64) -> f64 {
    let mut buf = Vec::with_capacity(32);
    push_timestamp(&mut buf, t_s);
    // Our own output always parses; the fallback only keeps this free of a panic path.
    fast_float2::parse::<f64, _>(&buf).unwrap_or(t_s)
}

/// Below this `t * 1e6 < 2^52`, where adding and subtracting 2^52 rounds to an integer (ties to
/// even) exactly; 4e9 s is 126 years.
const FAST_TIMESTAMP_LIMIT_S: f64 = 4.0e9;
const TWO_POW_52: f64 = 4_503_599_627_370_496.0;

/// `{:.6}`: microseconds by integer arithmetic, falling back to `std` for huge or odd values.
pub(super) fn push_timestamp(buf: &mut Vec<u8>, t: f64) {
    if !t.is_finite() || t.abs() >= FAST_TIMESTAMP_LIMIT_S {
        // Writing to a Vec cannot fail.
        let _ = write!(buf, "{t:.6}");
        return;
    }
    // `round_ties_even` would be a libm call on baseline x86-64; this is two additions.
    let us = ((t.abs() * 1e6 + TWO_POW_52) - TWO_POW_52) as u64;
    if t < 0.0 {
        buf.push(b'-');
    }
    let secs = us / 1_000_000;
    if secs == 0 {
        buf.push(b'0');
    } else if secs < 100_000_000 {
        let w = digits8(secs as u32);
        let leading_zeros = w.trailing_zeros() as usize / 8; // first digits are the low bytes
        push_word(
            buf,
            (w | ASCII_ZEROS) >> (8 * leading_zeros),
            8 - leading_zeros,
        );
    } else {
        let _ = write!(buf, "{secs}");
    }
    // 8 digits of the microseconds: drop the two leading zeros, put the point in front.
    let frac = (digits8((us % 1_000_000) as u32) | ASCII_ZEROS) >> 16;
    push_word(buf, (frac << 8) | u64::from(b'.'), 7);
}

/// Integers up to 2^53 are exact in f64 and get the hand-made path.
const EXACT_INT_LIMIT: f64 = 9_007_199_254_740_992.0;

/// Scientific notation that reads back bit for bit (see the module doc for which digits).
pub(super) fn push_value(buf: &mut Vec<u8>, v: f64) {
    let a = v.abs();
    // `a.fract() == 0.0` would be a libm call; the truncating cast is one instruction.
    if a < EXACT_INT_LIMIT && (a as u64) as f64 == a {
        push_int_as_exp(buf, v.is_sign_negative(), a as u64);
    } else if !push_float_exact(buf, v) {
        let _ = write!(buf, "{v:e}");
    }
}

/// `5^p` for `p <= 32`; `5^32 * 2^53 < 2^128`, so `m * 5^p` never overflows below.
const POW5: [u128; 33] = {
    let mut t = [1u128; 33];
    let mut i = 1;
    while i < 33 {
        t[i] = t[i - 1] * 5;
        i += 1;
    }
    t
};

/// `10^q` for `q <= 22`: exactly representable, so one multiplication or division by it is
/// correctly rounded.
const POW10_F64: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `round_half_even(m * 2^e * 10^p)` computed exactly (`0 <= p <= 32`); `None` on overflow.
fn scaled_round(m: u64, e: i32, p: i32) -> Option<u64> {
    let n = u128::from(m) * POW5.get(usize::try_from(p).ok()?)?;
    let shift = p + e;
    let x = if shift >= 0 {
        let s = u32::try_from(shift).ok()?;
        if s >= 128 || n.leading_zeros() < s {
            return None;
        }
        n << s
    } else {
        let s = shift.unsigned_abs();
        if s >= 128 {
            0
        } else {
            let q = n >> s;
            let r = n & ((1u128 << s) - 1);
            let half = 1u128 << (s - 1);
            q + u128::from(r > half || (r == half && q & 1 == 1))
        }
    };
    u64::try_from(x).ok()
}

/// Exact scientific form of a non-integer `v` with `1e-16 <= |v| < 1e16`: the shortest
/// round-trip digits when at most 15 are needed (as `{:e}` spells them), else 17 correctly
/// rounded digits.
/// Returns false, writing nothing, for values it does not handle.
///
/// Why this and not `{:e}`: `std`'s shortest-digit search costs ~100 ns a value, which made
/// float-valued 1 kHz recordings too slow to write; this costs a few u128 operations.
fn push_float_exact(buf: &mut Vec<u8>, v: f64) -> bool {
    let a = v.abs();
    if !(1e-16..1e16).contains(&a) {
        return false;
    }
    let bits = a.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let m = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
    let e = biased - 1075; // a = m * 2^e
                           // floor(log10 a), possibly one too small (corrected below by the digit count), from the
                           // binary exponent: floor(x log10 2) = (x * 78913) >> 18 for |x| < 1650 (arithmetic shift).
                           // At least -16 since a >= 1e-16, which keeps 10^(16 - k) within the table.
    let mut k = (((biased - 1023) * 78_913) >> 18).max(-16);
    let mut d17 = None;
    for _ in 0..3 {
        let Some(d) = scaled_round(m, e, 16 - k) else {
            return false;
        };
        if d >= TEN_POW[17] {
            k += 1;
        } else if d < TEN_POW[16] {
            k -= 1;
        } else {
            d17 = Some(d);
            break;
        }
    }
    let Some(d17) = d17 else {
        return false;
    };

    if v.is_sign_negative() {
        buf.push(b'-');
    }
    // Any decimal of at most 15 digits that reads back as `a` is within half an ulp of it, so it
    // is the 15-digit rounding of `a` (possibly with trailing zeros): one candidate to test.
    // The test is exact: d15 < 2^53 and 10^|q| (|q| <= 22) are exact, and one IEEE operation
    // rounds correctly, as a correct parser does.
    // Below 1e-8, 10^q is not exact in f64; those rare values are checked by parsing instead.
    // Such a decimal is also within 11.1 units of the 17th digit (half an ulp is below 2^-53 a,
    // and a < 10^(k+1)), so d17 is at most 11 away from a multiple of 100: otherwise skip the
    // test. That spares most full-precision values the second rounding and a division.
    let q = k - 14;
    let near_short = !(12..=88).contains(&(d17 % 100));
    if k <= 14 && near_short {
        if let Some(d15) = scaled_round(m, e, 14 - k) {
            if let Some(&p10) = POW10_F64.get(q.unsigned_abs() as usize) {
                let back = if q >= 0 {
                    d15 as f64 * p10
                } else {
                    d15 as f64 / p10
                };
                if back == a {
                    push_sci15(buf, d15, k);
                    return true;
                }
            } else {
                let start = buf.len();
                push_sci15(buf, d15, k);
                if fast_float2::parse::<f64, _>(&buf[start..]).is_ok_and(|b| b == a) {
                    return true;
                }
                buf.truncate(start);
            }
        }
    }
    push_sig17(buf, d17, k);
    true
}

/// Write a 15-digit rounding `d * 10^(k - 14)`; rounding up may have made it 10^15.
fn push_sci15(buf: &mut Vec<u8>, d: u64, k: i32) {
    let d = d * 100;
    if d >= TEN_POW[17] {
        push_sig17(buf, d / 10, k + 1);
    } else {
        push_sig17(buf, d, k);
    }
}

/// `{:e}` of an integer: `33108` -> `3.3108e4`, `0` -> `0e0`, `100` -> `1e2`.
fn push_int_as_exp(buf: &mut Vec<u8>, negative: bool, m: u64) {
    if negative {
        buf.push(b'-');
    }
    if m == 0 {
        buf.extend_from_slice(b"0e0");
    } else if m < TEN_POW[8] {
        // Raw counts: one word of digits. Shift out the leading zero digits (low bytes); the
        // trailing zero digits are then high zero bytes, like the unused ones.
        let w = digits8(m as u32);
        let leading = w.trailing_zeros() as usize / 8;
        let w = w >> (8 * leading);
        let sig = 8 - w.leading_zeros() as usize / 8;
        let start = buf.len();
        buf.extend_from_slice(&[(w as u8) | b'0', b'.']);
        push_word(buf, (w >> 8) | ASCII_ZEROS, sig - 1);
        if sig == 1 {
            buf.truncate(start + 1); // `1e2`, not `1.e2`
        }
        let exponent = (7 - leading) as u64; // digits - 1
        push_word(buf, u64::from(b'e') | ((exponent | 0x30) << 8), 2);
    } else {
        // m < 2^53 < 10^16, so k <= 15 and the scaled value has 17 digits.
        let k = m.ilog10();
        push_sig17(buf, m * TEN_POW[(16 - k) as usize], k as i32);
    }
}

/// `10^i` for `i <= 17`.
const TEN_POW: [u64; 18] = {
    let mut t = [1u64; 18];
    let mut i = 1;
    while i < 18 {
        t[i] = t[i - 1] * 10;
        i += 1;
    }
    t
};

const ASCII_ZEROS: u64 = 0x3030_3030_3030_3030;

/// The 8 decimal digits of `n < 10^8` as byte values 0..=9, first digit in the lowest byte
/// (so `to_le_bytes` gives them in reading order).
///
/// Computed in one register, lanes of 32, then 16, then 8 bits: a digit loop is a chain of 17
/// dependent divisions, and digits stored piecewise and reloaded as one block stall the CPU's
/// store forwarding; both showed up as most of the write time.
#[inline]
fn digits8(n: u32) -> u64 {
    let n = u64::from(n);
    let x = (n / 10_000) | ((n % 10_000) << 32); // [abcd][efgh]
                                                 // x / 100 per 32-bit lane: exact for lanes below 43699.
    let hundreds = ((x * 5243) >> 19) & 0x0000_007F_0000_007F; // [ab][ef]
    let y = hundreds | ((x - hundreds * 100) << 16); // [ab][cd][ef][gh]
                                                     // y / 10 per 16-bit lane: exact for lanes below 179.
    let tens = ((y * 103) >> 10) & 0x000F_000F_000F_000F; // [a][c][e][g]
    tens | ((y - tens * 10) << 8) // [a][b][c][d][e][f][g][h]
}

/// Append the low `n` bytes of `w`. A fixed 8-byte copy plus a truncation is cheaper than a
/// variable-length copy (which calls `memmove`).
#[inline]
fn push_word(buf: &mut Vec<u8>, w: u64, n: usize) {
    let len = buf.len();
    buf.extend_from_slice(&w.to_le_bytes());
    buf.truncate(len + n);
}

/// Write `d * 10^(exp10 - 16)`, where `10^16 <= d < 10^17`, as `D.DDDe<exp10>` without trailing
/// zeros (and without the point when nothing follows it, as `{:e}` does: `1e0`).
fn push_sig17(buf: &mut Vec<u8>, d: u64, exp10: i32) {
    let lead = (d / TEN_POW[16]) as u8;
    let rest = d % TEN_POW[16];
    let hi = digits8((rest / TEN_POW[8]) as u32);
    let lo = digits8((rest % TEN_POW[8]) as u32);
    // Trailing zero digits are the high zero bytes of the last non-zero word.
    let frac_len = if lo != 0 {
        16 - lo.leading_zeros() as usize / 8
    } else if hi != 0 {
        8 - hi.leading_zeros() as usize / 8
    } else {
        0
    };
    let start = buf.len();
    buf.extend_from_slice(&[b'0' + lead, b'.']);
    buf.extend_from_slice(&(hi | ASCII_ZEROS).to_le_bytes());
    buf.extend_from_slice(&(lo | ASCII_ZEROS).to_le_bytes());
    buf.truncate(start + if frac_len == 0 { 1 } else { 2 + frac_len });

    let a = u64::from(exp10.unsigned_abs()); // at most 324
    let (digits, nd) = if a < 10 {
        (a | 0x30, 1)
    } else if a < 100 {
        (((a / 10) | 0x30) | (((a % 10) | 0x30) << 8), 2)
    } else {
        let (h, r) = (a / 100, a % 100);
        (
            (h | 0x30) | (((r / 10) | 0x30) << 8) | (((r % 10) | 0x30) << 16),
            3,
        )
    };
    let (sign, ns) = if exp10 < 0 {
        (u64::from(b'-') << 8, 2)
    } else {
        (0, 1)
    };
    push_word(buf, u64::from(b'e') | sign | (digits << (8 * ns)), ns + nd);
}

/// Lines formatted by one rayon task before the blocks are written in order.
const BLOCK_LINES: usize = 2048;
/// Blocks formatted per round, per thread. Several per thread let work-stealing even out a
/// thread that the OS delays; with one or two each round waited for the slowest and, on a busy
/// machine, took as long as formatting on one thread.
const BLOCKS_PER_THREAD: usize = 8;
/// Bound on the blocks of one round (~140 kB each), so memory does not grow with the core count.
const MAX_BLOCKS: usize = 32;

/// Write samples in the IMUCalibDumper layout.
///
/// Fails with [`io::ErrorKind::InvalidInput`] (before writing anything) when the columns differ in
/// length or a value is NaN or infinite, since such a file could not be read back. The writer is
/// not flushed: the caller owns it (and a `BufWriter` around it gains nothing, as blocks of
/// thousands of lines are written at once).
pub fn write_triad<W: Write>(mut w: W, t_s: &[f64], xyz: &[Vector3<f64>]) -> io::Result<()> {
    if t_s.len() != xyz.len() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} timestamps but {} samples", t_s.len(), xyz.len()),
        ));
    }
    let bad = t_s
        .iter()
        .zip(xyz)
        .position(|(t, v)| !t.is_finite() || !v.iter().all(|x| x.is_finite()));
    if let Some(i) = bad {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "sample {i} (t = {} s) has a NaN or infinite value: {} {} {}",
                t_s[i], xyz[i].x, xyz[i].y, xyz[i].z
            ),
        ));
    }

    let n = t_s.len();
    let tasks = (rayon::current_num_threads().max(1) * BLOCKS_PER_THREAD).min(MAX_BLOCKS);
    let mut blocks: Vec<Vec<u8>> = vec![Vec::new(); tasks.min(n.div_ceil(BLOCK_LINES)).max(1)];
    let group = BLOCK_LINES * blocks.len();
    let mut start = 0;
    while start < n {
        blocks.par_iter_mut().enumerate().for_each(|(k, buf)| {
            buf.clear();
            let lo = (start + k * BLOCK_LINES).min(n);
            let hi = (lo + BLOCK_LINES).min(n);
            for i in lo..hi {
                format_line(buf, t_s[i], &xyz[i]);
            }
        });
        for b in &blocks {
            w.write_all(b)?;
        }
        start += group;
    }
    Ok(())
}

/// Write a recording as the two IMUCalibDumper files (plain writes; no temporary file, no fsync).
pub fn write_recording_files(
    acc_path: &Path,
    gyr_path: &Path,
    rec: &Recording,
) -> Result<(), FormatError> {
    let write_one = |path: &Path, xyz: &[Vector3<f64>]| -> Result<(), FormatError> {
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::create(path).map_err(io_err)?;
        write_triad(&mut f, &rec.t_s, xyz).map_err(io_err)?;
        f.flush().map_err(io_err)
    };
    let (a, g) = rayon::join(
        || write_one(acc_path, &rec.acc_raw),
        || write_one(gyr_path, &rec.gyr_raw),
    );
    a.and(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::dumper::parse_triad;
    use proptest::prelude::*;
    use std::path::PathBuf;

    fn p() -> PathBuf {
        PathBuf::from("test.txt")
    }

    #[test]
    fn line_format_is_the_dumper_layout() {
        let mut buf = Vec::new();
        format_line(&mut buf, 511.718, &Vector3::new(33108.0, -1.5e-3, 0.0));
        assert_eq!(
            std::str::from_utf8(&buf).unwrap(),
            "\t511.718000\t3.3108e4\t-1.5e-3\t0e0\n"
        );
        buf.clear();
        format_line(&mut buf, 0.02984, &Vector3::new(-0.0, 1e300, 4.0e15));
        assert_eq!(
            std::str::from_utf8(&buf).unwrap(),
            "\t0.029840\t-0e0\t1e300\t4e15\n"
        );
    }

    /// The layout as a whole: tabs, 6-decimal timestamps, value spellings, `\n` endings.
    #[test]
    fn writer_output_matches_golden() {
        let t = [0.02984, 0.039857, 1.5, 511.718, 3600.0000004, 7200.9999996];
        let xyz = [
            Vector3::new(33108.0, 33329.0, 36429.0),
            Vector3::new(-1.0, 0.0, -0.0),
            Vector3::new(0.0024, -1.5e-3, 9.81),
            Vector3::new(1.0 / 3.0, 0.1 + 0.2, 1e-300),
            Vector3::new(65535.0, 1e15, 123456.789),
            Vector3::new(-32768.0, 2.5e-9, 4.9e-324),
        ];
        let mut out = Vec::new();
        write_triad(&mut out, &t, &xyz).unwrap();
        let text = String::from_utf8(out).unwrap();
        crate::io::golden::assert_golden("triad.txt", &text);
        let back = parse_triad(text.as_bytes(), &p()).unwrap();
        assert_eq!(back.xyz, xyz.to_vec());
    }

    #[test]
    fn writer_rejects_what_could_not_be_read_back() {
        let mut out = Vec::new();
        let e = write_triad(
            &mut out,
            &[0.0, 1.0],
            &[Vector3::zeros(), Vector3::new(0.0, f64::NAN, 0.0)],
        );
        assert_eq!(e.unwrap_err().kind(), io::ErrorKind::InvalidInput);
        assert!(out.is_empty(), "nothing written before the check");
        assert!(write_triad(&mut out, &[0.0], &[]).is_err());
    }

    #[test]
    fn written_timestamp_is_what_the_reader_sees() {
        for t in [0.0, 0.02984, 511.718, 3600.0000004, 1e13, -2.5e-7] {
            let mut buf = Vec::new();
            format_line(&mut buf, t, &Vector3::zeros());
            let f = parse_triad(&buf, &p()).unwrap();
            assert_eq!(f.t_s[0], written_timestamp(t), "{t}");
        }
    }

    /// Values near the 2^53 edge and plain integers must match std's `{:e}` exactly.
    #[test]
    fn integer_fast_path_equals_std() {
        for v in [
            0.0,
            -0.0,
            1.0,
            10.0,
            100.0,
            33108.0,
            -65535.0,
            1e15,
            9007199254740991.0,
            9007199254740992.0,
            123456789.0,
        ] {
            let mut buf = Vec::new();
            push_value(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v:e}"), "{v}");
        }
    }

    fn value_text(v: f64) -> String {
        let mut buf = Vec::new();
        push_value(&mut buf, v);
        String::from_utf8(buf).unwrap()
    }

    /// Significant digits of a `{:e}` string.
    fn sig_digits(s: &str) -> usize {
        let mantissa = s.trim_start_matches('-').split('e').next().unwrap_or("");
        mantissa.bytes().filter(u8::is_ascii_digit).count()
    }

    #[test]
    fn float_values_match_std_when_short_and_are_exact_otherwise() {
        for v in [
            0.0024,
            -1.5e-3,
            0.1,
            0.3,
            9.81,
            33108.5,
            1e-16,
            1e16f64.next_down(),
            0.5,
            2.5e-8,
            1.0 / 3.0,
            std::f64::consts::PI,
            1e15 + 0.5,
            0.1 + 0.2,
            123456789.123456,
            -0.000123456789012345,
        ] {
            let ours = value_text(v);
            assert_eq!(
                ours.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{v}: {ours}"
            );
            let std = format!("{v:e}");
            if sig_digits(&std) <= 15 {
                assert_eq!(ours, std, "{v}");
            } else {
                assert!(sig_digits(&ours) <= 17, "{v}: {ours}");
            }
        }
        assert_eq!(value_text(1.0 / 3.0), "3.3333333333333331e-1");
        assert_eq!(value_text(0.1 + 0.2), "3.0000000000000004e-1");
    }

    proptest! {
        /// Every finite double reads back bit for bit; short ones are spelled as std spells them.
        /// Half the cases have exponents around the hand-made path's range [1e-16, 1e16).
        #[test]
        fn float_formatting_round_trips(
            bits in prop_oneof![
                any::<u64>(),
                (any::<u64>(), 960u64..1080).prop_map(|(b, ex)| (b & !(0x7ffu64 << 52)) | (ex << 52)),
            ]
        ) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let ours = value_text(v);
            let back: f64 = ours.parse().unwrap();
            prop_assert_eq!(back.to_bits(), v.to_bits(), "{} -> {}", v, ours);
            let std = format!("{v:e}");
            if sig_digits(&std) <= 15 || !(1e-16..1e16).contains(&v.abs()) {
                prop_assert_eq!(ours, std);
            } else {
                prop_assert!(sig_digits(&ours) <= 17, "{}", ours);
            }
        }

        /// Values a device prints (up to 15 significant digits) come out as they went in.
        #[test]
        fn short_decimals_keep_their_spelling(m in 1i64..1_000_000_000_000_000, exp in -20i32..20) {
            let text = format!("{m}e{exp}");
            let v: f64 = text.parse().unwrap();
            prop_assert_eq!(value_text(v), format!("{v:e}"));
            prop_assert_eq!(value_text(-v), format!("{:e}", -v));
        }

        /// Raw counts (below 10^8 take their own path).
        #[test]
        fn small_integers_equal_std(m in -200_000_000i64..200_000_000) {
            let v = m as f64;
            prop_assert_eq!(value_text(v), format!("{v:e}"));
        }

        #[test]
        fn integer_fast_path_equals_std_everywhere(m in -(1i64 << 53)..(1i64 << 53)) {
            let v = m as f64;
            let mut buf = Vec::new();
            push_value(&mut buf, v);
            prop_assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v:e}"));
        }

        #[test]
        fn timestamp_fast_path_agrees_with_std(t in -1e7f64..1e7) {
            let mut buf = Vec::new();
            push_timestamp(&mut buf, t);
            let ours = std::str::from_utf8(&buf).unwrap().to_owned();
            let back: f64 = ours.parse().unwrap();
            // Only near-ties may round differently from std (both within half a microsecond).
            prop_assert!((back - t).abs() <= 5e-7 * (1.0 + 1e-9) + t.abs() * 1e-15, "{t} -> {ours}");
            prop_assert_eq!(ours.split('.').nth(1).map(str::len), Some(6));
            let x = t.abs() * 1e6;
            if (x - x.floor() - 0.5).abs() > 1e-3 {
                prop_assert_eq!(ours, format!("{t:.6}"));
            }
        }

        /// write -> parse gives the values bit for bit and the timestamps to a microsecond.
        #[test]
        fn write_then_parse_round_trips(
            samples in prop::collection::vec(
                (0.0f64..1e6, prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
                 -1e6f64..1e6, (-70000i32..70000).prop_map(f64::from)),
                1..200,
            )
        ) {
            let t: Vec<f64> = samples.iter().map(|s| s.0).collect();
            let xyz: Vec<Vector3<f64>> = samples.iter().map(|s| Vector3::new(s.1, s.2, s.3)).collect();
            let mut out = Vec::new();
            write_triad(&mut out, &t, &xyz).unwrap();
            let back = parse_triad(&out, &p()).unwrap();
            prop_assert_eq!(back.len(), t.len());
            for i in 0..t.len() {
                prop_assert!((back.t_s[i] - t[i]).abs() <= 1e-6, "{} vs {}", back.t_s[i], t[i]);
                for (got, want) in back.xyz[i].iter().zip(xyz[i].iter()) {
                    prop_assert_eq!(got.to_bits(), want.to_bits());
                }
            }
        }
    }
}
