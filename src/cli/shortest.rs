//! Numbers as the shortest text that reads back as the same `f64`, laid
//! out as Rust's `{:?}` lays them out, at a fraction of its cost.
//!
//! The CSV files of a run hold tens of thousands of numbers (a launch's
//! `timeseries.csv` 33,000, a dispersion's `samples.csv` millions), and
//! `{:?}` spent about 1,000 instructions on each: almost half the
//! instructions of a whole built-in `simulate`. [`ryu`] finds the same
//! digits (the shortest that read back as the number, the closest to it
//! where several are as short) several times faster, and lays them out as
//! `{:?}` does (`1.0`, `0.00012`, `1234567.5`, `1e-7`, `-2.5e16`) but in
//! two cases, which [`Buffer::format`] mends:
//!
//! - between `1e-5` and `1e-4` ryu writes `0.0000123`, `{:?}` `1.23e-5`
//!   (it is positional from `1e-4` to `1e16` only);
//! - a number exactly halfway between the two nearest of 16 or 17 digits
//!   (`1658206780088562.25`): ryu takes the one with the even last digit,
//!   `{:?}` the one further from zero.
//!
//! The tests hold it to `format!("{v:?}")` byte for byte on random bit
//! patterns, every power of ten and its neighbours, and such ties.

/// `2^25`: ties have at most 25 binary digits after the point.
const TWO_25: f64 = 33_554_432.0;

/// Room for the text of one number, reused from number to number.
#[derive(Default)]
pub struct Buffer {
    ryu: ryu::Buffer,
    out: [u8; 32],
}

impl Buffer {
    /// A buffer.
    pub fn new() -> Buffer {
        Buffer::default()
    }

    /// `v` as `format!("{v:?}")` writes it (ASCII).
    pub fn format(&mut self, v: f64) -> &[u8] {
        if v == 0.0 {
            return if v.is_sign_negative() {
                b"-0.0"
            } else {
                b"0.0"
            };
        }
        if !v.is_finite() {
            return match (v.is_nan(), v > 0.0) {
                (true, _) => b"NaN",
                (false, true) => b"inf",
                (false, false) => b"-inf",
            };
        }
        // Ryu's text, copied out of its buffer (a few bytes) so that the
        // ends below may write this one.
        let mut src = [0u8; 32];
        let slen = {
            let t = self.ryu.format_finite(v).as_bytes();
            src[..t.len()].copy_from_slice(t);
            t.len()
        };
        let text = &src[..slen];
        let abs = v.abs();
        let positional = (1e-4..1e16).contains(&abs);
        // A tie is `K / 2^s` with `s <= 25` (see `upward_tie`), so a
        // number that is no multiple of `2^-25` is none: most numbers of
        // a run, which then take ryu's text as it is.
        let maybe_tie = (abs * TWO_25).fract() == 0.0 || !(abs * TWO_25).is_finite();
        if !maybe_tie && positional != text.contains(&b'e') {
            self.out = src;
            return &self.out[..slen];
        }
        // The significant digits `d` (at most 17, as ryu writes them) and
        // the exponent `e` of `|v| = 0.d * 10^e`.
        let mut d = [0u8; 24];
        let mut len = 0usize;
        let mut leading = 0i32;
        let mut int_digits = None;
        let mut exp = 0i32;
        let mut rest = text.strip_prefix(b"-").unwrap_or(text);
        while let Some((&b, tail)) = rest.split_first() {
            match b {
                b'.' => int_digits = Some(len as i32 + leading),
                b'e' => {
                    let (neg, digits) = match tail.strip_prefix(b"-") {
                        Some(t) => (true, t),
                        None => (false, tail),
                    };
                    exp = digits.iter().fold(0, |a, &c| a * 10 + i32::from(c - b'0'));
                    if neg {
                        exp = -exp;
                    }
                    break;
                }
                b'0' if len == 0 => leading += 1,
                _ if len < d.len() => {
                    d[len] = b;
                    len += 1;
                }
                _ => {}
            }
            rest = tail;
        }
        let e = exp + int_digits.unwrap_or(len as i32 + leading) - leading;
        while len > 1 && d[len - 1] == b'0' {
            len -= 1;
        }
        let tie = len >= 16 && upward_tie(abs, &d[..len], e);
        let ryu_positional = !text.contains(&b'e');
        if !tie && positional == ryu_positional {
            self.out = src;
            return &self.out[..slen];
        }
        if tie {
            // Ryu's last digit is even in a tie (it rounds to even), so
            // adding one carries nowhere.
            if d[len - 1] == b'9' {
                return self.standard(v);
            }
            d[len - 1] += 1;
        }
        let n = layout(&mut self.out, v < 0.0, &d[..len], e, positional);
        &self.out[..n]
    }
}

impl Buffer {
    /// `v` as the standard formatter writes it, into the buffer.
    fn standard(&mut self, v: f64) -> &[u8] {
        use std::io::Write as _;
        let mut w = &mut self.out[..];
        let _ = write!(w, "{v:?}");
        let n = 32 - w.len();
        &self.out[..n]
    }
}

/// Writes `0.d * 10^e` (with a minus sign if `negative`) into `out` as
/// `{:?}` does: positional with at least one digit after the point, or with
/// an exponent; returns the length.
fn layout(out: &mut [u8; 32], negative: bool, d: &[u8], e: i32, positional: bool) -> usize {
    let mut n = 0;
    let mut put = |bytes: &[u8]| {
        out[n..n + bytes.len()].copy_from_slice(bytes);
        n += bytes.len();
    };
    if negative {
        put(b"-");
    }
    if positional {
        if e <= 0 {
            put(b"0.");
            for _ in 0..-e {
                put(b"0");
            }
            put(d);
        } else if e as usize >= d.len() {
            put(d);
            for _ in d.len()..e as usize {
                put(b"0");
            }
            put(b".0");
        } else {
            put(&d[..e as usize]);
            put(b".");
            put(&d[e as usize..]);
        }
    } else {
        put(&d[..1]);
        if d.len() > 1 {
            put(b".");
            put(&d[1..]);
        }
        put(b"e");
        let x = e - 1;
        if x < 0 {
            put(b"-");
        }
        let mut digits = [0u8; 4];
        let mut k = digits.len();
        let mut m = x.unsigned_abs();
        loop {
            k -= 1;
            digits[k] = b'0' + (m % 10) as u8;
            m /= 10;
            if m == 0 {
                break;
            }
        }
        put(&digits[k..]);
    }
    n
}

/// Whether `abs = 0.d * 10^e` (`d` ryu's digits, `L` of them) lies
/// exactly halfway between `d` and the next number of `L` digits. Both are
/// then the shortest text that reads back as `abs`: ryu takes the even
/// one, `{:?}` the larger. Both neighbours read back as `abs` only if they
/// are less than an ulp apart, so `L >= 16`. A tie needs
/// `abs = N / 10^s` with `N = 10 d + 5` and `s = L + 1 - e > 0` (for
/// `s <= 0`, `N`'s odd part would need 17 or more digits, more than a
/// mantissa's 53 bits hold), so `5^s` divides `N` (`N < 10^18 < 5^26`) and
/// `abs = K / 2^s` exactly with `K = N / 5^s`.
fn upward_tie(abs: f64, d: &[u8], e: i32) -> bool {
    if d.len() > 17 {
        return false;
    }
    let n = d.iter().fold(0u64, |a, &b| a * 10 + u64::from(b - b'0')) * 10 + 5;
    let s = d.len() as i32 + 1 - e;
    if s <= 0 || s > 25 {
        return false;
    }
    let five = 5u64.pow(s as u32);
    if n % five != 0 {
        return false;
    }
    let k = n / five;
    // `k` is odd (so is `n`): exact as an f64 below 2^53.
    k < (1 << 53) && abs == k as f64 / (1u64 << s) as f64
}

/// Appends `v` to `out` as `format!("{v:?}")` would.
pub fn push(out: &mut String, v: f64) {
    let mut b = Buffer::new();
    out.extend(b.format(v).iter().map(|&c| char::from(c)));
}

/// `v` as `format!("{v:?}")` would write it.
pub fn text(v: f64) -> String {
    let mut s = String::with_capacity(24);
    push(&mut s, v);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(v: f64) {
        assert_eq!(text(v), format!("{v:?}"), "bits {:#018x}", v.to_bits());
    }

    #[test]
    fn special_values_and_thresholds() {
        for v in [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            5e-324,
            1.0,
            -1.0,
            0.1,
            0.5,
            123.456,
            1e15,
            1e16,
            9.999999999999998e15,
            1e-4,
            9.999999999999999e-5,
            1e-5,
            1.5e-7,
            1234567.5,
            100.0,
            1e21,
            1.7976931348623157e308,
            // Ties, exactly halfway between two numbers of 17 digits:
            // 1658206780088562.25 and 13745999999999.5625.
            f64::from_bits(0x4317_9085_685d_83c9),
            f64::from_bits(0x42a9_00fa_e4e7_ff20),
            // A tie that ryu and `{:?}` round alike (to the even 8).
            1e15 - 0.125,
        ] {
            check(v);
            check(-v);
        }
        for k in -324..=308 {
            let v: f64 = format!("1e{k}").parse().unwrap_or(1.0);
            if v == 0.0 {
                continue;
            }
            for u in [
                v,
                f64::from_bits(v.to_bits() + 1),
                f64::from_bits(v.to_bits() - 1),
            ] {
                check(u);
                check(-u);
                check(u * 3.0);
            }
        }
    }

    const ROUNDS: usize = 300_000;

    #[test]
    fn random_bit_patterns() {
        // A fixed-seed xorshift: every exponent and mantissa alike.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..ROUNDS {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            check(f64::from_bits(x));
        }
    }

    #[test]
    fn numbers_halfway_between_two_of_17_digits() {
        // m / 2^s with a 53-bit m: a decimal expansion ending in 5 after
        // s digits, 17 to 26 digits in all, so many of them are ties.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut ties = 0;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let m = (1u64 << 52) | (x >> 12);
            let s = 1 + (x % 12) as i32;
            let v = m as f64 / f64::from(1u32 << s);
            let mut b = Buffer::new();
            let ryu_text = b.ryu.format_finite(v).to_string();
            ties += usize::from(ryu_text != format!("{v:?}"));
            check(v);
            check(-v);
        }
        // The case the module mends does occur among them.
        assert!(ties > 1_000, "{ties}");
    }

    #[test]
    fn values_of_a_run() {
        // Numbers like those of a launch: short decimal values and their
        // sums, which are rarely short.
        let mut v = 0.0f64;
        for k in 0..100_000 {
            v += 1e-3 * (k % 7) as f64 - 2e-3;
            check(v);
            check(v * 1e-6);
            check(v * 1e12);
        }
    }
}
