//! Numbers as CSV text, fast. The per-tick CSVs write about sixty floats
//! a tick; with `format!("{}")` that formatting was the largest part of
//! the world's own work per tick. [`push_f64`] writes exactly what `{}`
//! writes for an `f64` (the shortest digits that read back as the same
//! number, never an exponent) from ryu's digits, at about a third of the
//! cost.

/// Appends `x` to `out` as `format!("{x}")` would.
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        use std::io::Write;
        let _ = write!(out, "{x}");
        return;
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(x).as_bytes();
    let (negative, text) = match text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, text),
    };
    // ryu writes `d.ddd`, `ddd.d` or `d.ddde±x`: its digits, and where the
    // decimal point falls among them once the exponent is applied.
    let (mantissa, exponent) = match text.iter().position(|&c| c == b'e') {
        Some(i) => (&text[..i], parse_exponent(&text[i + 1..])),
        None => (text, 0),
    };
    let mut digits = [0u8; 32];
    let mut n = 0;
    let mut point = None;
    for &c in mantissa {
        if c == b'.' {
            point = Some(n);
        } else if n < digits.len() {
            digits[n] = c;
            n += 1;
        }
    }
    let mut point = point.unwrap_or(n) as i32 + exponent;
    let mut start = 0;
    while start < n && digits[start] == b'0' {
        start += 1;
        point -= 1;
    }
    let mut end = n;
    while end > start && digits[end - 1] == b'0' {
        end -= 1;
    }
    let d = &digits[start..end];
    let len = d.len() as i32;
    if !d.is_empty() && may_be_a_tie(x, point - len) {
        use std::io::Write;
        let _ = write!(out, "{x}");
        return;
    }
    if negative {
        out.push(b'-');
    }
    if d.is_empty() {
        out.push(b'0');
        return;
    }
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-point) as usize, b'0');
        out.extend_from_slice(d);
    } else if point >= len {
        out.extend_from_slice(d);
        out.resize(out.len() + (point - len) as usize, b'0');
    } else {
        let (whole, frac) = d.split_at(point as usize);
        out.extend_from_slice(whole);
        out.push(b'.');
        out.extend_from_slice(frac);
    }
}

/// Whether `x` could lie exactly halfway between two decimals whose last
/// digit has the weight 10^`k`. Both would read back as `x`, and ryu then
/// takes the even digit where `Display` rounds the half up (…394.25 is
/// "…394.2" to ryu, "…394.3" to `Display`). Exactly halfway means the
/// exact decimal value of `x` ends in a 5 at 10^(k-1); an odd mantissa m
/// times 2^q (q < 0) ends in a 5 exactly at 10^q, so: q = k - 1.
fn may_be_a_tie(x: f64, k: i32) -> bool {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, q) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    m != 0 && q + m.trailing_zeros() as i32 == k - 1
}

fn parse_exponent(s: &[u8]) -> i32 {
    let (sign, digits) = match s.split_first() {
        Some((b'-', rest)) => (-1, rest),
        Some((b'+', rest)) => (1, rest),
        _ => (1, s),
    };
    sign * digits
        .iter()
        .fold(0i32, |e, &c| e * 10 + i32::from(c - b'0'))
}

/// `x` as a message to a user shows it: as `{}` writes it (with `{:.N}`
/// for a precision N), but in scientific notation (`1.000e302`) when its
/// digits would fill lines: beyond 10^9 or, not zero, under 10^-6 (a
/// typo's 1e300 is otherwise 301 digits long).
pub fn readable(x: f64) -> Readable {
    Readable(x)
}

/// [`readable`]'s value: formats as it says.
#[derive(Debug, Clone, Copy)]
pub struct Readable(pub f64);

impl std::fmt::Display for Readable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        let a = x.abs();
        if x.is_finite() && (a >= 1e9 || (a < 1e-6 && a > 0.0)) {
            write!(f, "{x:.3e}")
        } else {
            match f.precision() {
                Some(p) => write!(f, "{x:.p$}"),
                None => write!(f, "{x}"),
            }
        }
    }
}

/// Appends `x` in decimal.
pub fn push_u64(out: &mut Vec<u8>, mut x: u64) {
    let mut buf = [0u8; 20];
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[i..]);
}

/// Appends `x` as [`push_f64`] does, or nothing for `None` (an empty
/// CSV field).
pub fn push_opt(out: &mut Vec<u8>, x: Option<f64>) {
    if let Some(v) = x {
        push_f64(out, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn readable_numbers_stay_short_and_keep_ordinary_ones() {
        assert_eq!(readable(1e300).to_string(), "1.000e300");
        assert_eq!(readable(-1e300).to_string(), "-1.000e300");
        assert_eq!(readable(1e-300).to_string(), "1.000e-300");
        assert_eq!(format!("{:.1}", readable(1e308)), "1.000e308");
        assert_eq!(readable(-1.0).to_string(), "-1");
        assert_eq!(readable(0.0).to_string(), "0");
        assert_eq!(readable(0.25).to_string(), "0.25");
        assert_eq!(readable(f64::NAN).to_string(), "NaN");
        assert_eq!(readable(f64::INFINITY).to_string(), "inf");
        assert_eq!(format!("{:.1}", readable(123.456)), "123.5");
    }

    fn same(x: f64) {
        let mut out = Vec::new();
        push_f64(&mut out, x);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            format!("{x}"),
            "bits {:#x}",
            x.to_bits()
        );
    }

    #[test]
    fn special_values_read_as_display_writes_them() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.5,
            10.0,
            100.0,
            123.456,
            1e-7,
            1.5e-7,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e23,
            1e300,
            -1e-300,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            5e-324,
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.30000000000000004,
            9007199254740993.0,
        ] {
            same(x);
        }
        for e in -320..=308 {
            same(10f64.powi(e));
            same(-3.0 * 10f64.powi(e));
        }
    }

    #[test]
    fn random_numbers_read_as_display_writes_them() {
        let mut rng = Rng::new(7, 0);
        for _ in 0..200_000 {
            // Any bit pattern (NaN and infinities included) ...
            same(f64::from_bits(rng.next_u64()));
            // ... and numbers of the sizes the CSVs hold.
            same((rng.uniform() - 0.5) * 2e4);
            same(rng.uniform() * 1e-3);
            same((rng.uniform() * 6000.0).round() * 0.01);
        }
    }

    #[test]
    fn halfway_numbers_read_as_display_writes_them() {
        // ryu and Display part on these (…394.25: "…394.2" against
        // "…394.3"); the fast path must notice and step aside.
        same(f64::from_bits(0xc31bec9dad2a8649));
        let mut rng = Rng::new(11, 0);
        for _ in 0..100_000 {
            // Few fractional bits at every size: the exact decimal ends
            // early, often in the 5 that makes a tie.
            let bits = 1 + (rng.next_u64() % 8) as i32;
            let whole = (rng.next_u64() >> (rng.next_u64() % 64)) as f64;
            same(whole + (rng.next_u64() % (1 << bits)) as f64 / f64::from(1 << bits));
            let m = (rng.next_u64() >> 11) | 1;
            let q = (rng.next_u64() % 200) as i32 - 150;
            same(m as f64 * 2f64.powi(q));
        }
    }

    #[test]
    fn integers_and_empty_fields() {
        for x in [0u64, 7, 10, 99, 12345, u64::MAX] {
            let mut out = Vec::new();
            push_u64(&mut out, x);
            assert_eq!(String::from_utf8(out).unwrap(), x.to_string());
        }
        let mut out = Vec::new();
        push_opt(&mut out, None);
        push_opt(&mut out, Some(2.5));
        assert_eq!(out, b"2.5");
    }
}
