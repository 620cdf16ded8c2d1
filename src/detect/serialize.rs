//! A bounds-checked reader for dlib's binary serialisation (`dlib/serialize.h`): compact
//! integers, floats as (mantissa, exponent) pairs, strings, vector lengths and matrices.
//!
//! Every read checks what is left of the input, so a damaged or truncated file is an error naming
//! the byte offset, never a panic or an allocation larger than the file.

use std::fmt;

/// What went wrong while reading a dlib model file, and where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormatError {
    /// Byte offset of the value that could not be read.
    pub offset: usize,
    /// What was expected there.
    pub problem: String,
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at byte {}: {}", self.offset, self.problem)
    }
}

impl std::error::Error for FormatError {}

/// Reads dlib-serialised values from a byte slice, front to back.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    /// Byte offset of the next value.
    pub(crate) fn position(&self) -> usize {
        self.pos
    }

    /// Bytes not yet read.
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    #[cold]
    pub(crate) fn error(&self, offset: usize, problem: impl Into<String>) -> FormatError {
        FormatError { offset, problem: problem.into() }
    }

    #[inline(always)]
    fn byte(&mut self) -> Result<u8, FormatError> {
        let b = *self.bytes.get(self.pos).ok_or_else(|| self.error(self.pos, "unexpected end of file"))?;
        self.pos += 1;
        Ok(b)
    }

    /// dlib's compact integer: a control byte (bit 7 = negative, low 4 bits = byte count 1–8),
    /// then that many bytes, least significant first. Returns (negative, magnitude).
    #[inline(always)]
    fn compact(&mut self, signed: bool) -> Result<(bool, u64), FormatError> {
        let start = self.pos;
        let control = self.byte()?;
        // Unsigned values keep the sign bit in the size, as dlib's `size &= 0x8F` does, so a
        // negative unsigned value is an oversize error there and here.
        let size = if signed { control & 0x0F } else { control & 0x8F };
        if size == 0 || size > 8 || control & 0x70 != 0 {
            return Err(self.not_an_integer(start, control));
        }
        let size = usize::from(size);
        let rest = &self.bytes[self.pos..];
        // Away from the end of the input, one 8-byte little-endian load and a mask (model
        // files hold tens of millions of these integers).
        let magnitude = if let Some(window) = rest.first_chunk::<8>() {
            u64::from_le_bytes(*window) & (u64::MAX >> (64 - 8 * size))
        } else if rest.len() >= size {
            rest[..size].iter().rev().fold(0, |m, &b| m << 8 | u64::from(b))
        } else {
            return Err(self.error(start, "unexpected end of file inside an integer"));
        };
        self.pos += size;
        Ok((control & 0x80 != 0, magnitude))
    }

    #[cold]
    fn not_an_integer(&self, start: usize, control: u8) -> FormatError {
        self.error(start, format!("not a dlib integer (control byte {control:#04x})"))
    }

    /// An unsigned integer (`unsigned long`, `uint64`).
    #[inline]
    pub(crate) fn u64(&mut self) -> Result<u64, FormatError> {
        Ok(self.compact(false)?.1)
    }

    /// A signed integer (`long`, `int`, `int64`, `int16`).
    #[inline(always)]
    pub(crate) fn i64(&mut self) -> Result<i64, FormatError> {
        let start = self.pos;
        let (negative, magnitude) = self.compact(true)?;
        let value = i64::try_from(magnitude).map_err(|_| self.error(start, "integer out of range"))?;
        Ok(if negative { -value } else { value })
    }

    /// A signed integer that must fit `i32`.
    pub(crate) fn i32(&mut self) -> Result<i32, FormatError> {
        let start = self.pos;
        let value = self.i64()?;
        i32::try_from(value).map_err(|_| self.error(start, format!("integer {value} out of range")))
    }

    /// A length or count that must be at most `max` (callers pass what the rest of the file can
    /// hold, so a corrupt length cannot cause a huge allocation).
    pub(crate) fn len(&mut self, max: usize, what: &str) -> Result<usize, FormatError> {
        let start = self.pos;
        let value = self.u64()?;
        usize::try_from(value)
            .ok()
            .filter(|&n| n <= max)
            .ok_or_else(|| self.error(start, format!("{what} {value} is larger than the file allows")))
    }

    /// A floating-point value as dlib writes it: mantissa (int64) then exponent (int16), with
    /// exponents 32000–32002 meaning +inf, -inf and NaN.
    pub(crate) fn f64(&mut self) -> Result<f64, FormatError> {
        let start = self.pos;
        if self.bytes.get(self.pos).is_some_and(|b| b & 0x70 != 0) {
            return Err(self.error(start, "floating-point value in dlib's old ASCII format"));
        }
        let mantissa = self.i64()?;
        let exponent = self.i64()?;
        Ok(match exponent {
            32000 => f64::INFINITY,
            32001 => f64::NEG_INFINITY,
            32002 => f64::NAN,
            e if (-32768..32000).contains(&e) => ldexp(mantissa as f64, e as i32),
            _ => return Err(self.error(start, format!("floating-point exponent {exponent} out of range"))),
        })
    }

    /// A `float`: dlib casts the mantissa to float, then scales by the exponent.
    #[inline(always)]
    pub(crate) fn f32(&mut self) -> Result<f32, FormatError> {
        let start = self.pos;
        if self.bytes.get(self.pos).is_some_and(|b| b & 0x70 != 0) {
            return Err(self.error(start, "floating-point value in dlib's old ASCII format"));
        }
        let mantissa = self.i64()?;
        let exponent = self.i64()?;
        Ok(match exponent {
            32000 => f32::INFINITY,
            32001 => f32::NEG_INFINITY,
            32002 => f32::NAN,
            e if (-32768..32000).contains(&e) => ldexp(f64::from(mantissa as f32), e as i32) as f32,
            _ => return Err(self.error(start, format!("floating-point exponent {exponent} out of range"))),
        })
    }

    /// A finite `float`; `what` names the value in the error.
    #[inline(always)]
    pub(crate) fn finite_f32(&mut self, what: &str) -> Result<f32, FormatError> {
        let start = self.pos;
        let value = self.f32()?;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.error(start, format!("{what} is {value}")))
        }
    }
}

/// `std::ldexp` for finite results: `x · 2^e`, scaling in steps so no intermediate overflows.
fn ldexp(mut x: f64, mut e: i32) -> f64 {
    while e > 1000 {
        x *= exact_power_of_two(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= exact_power_of_two(-1000);
        e += 1000;
    }
    x * exact_power_of_two(e)
}

/// `2^e` for `-1022 ≤ e ≤ 1023`, built from its bits: `powi` gives the same value but
/// through a library call that dominated model loading.
fn exact_power_of_two(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_integers_round_trip_dlib_encoding() {
        // 300 = 0x012C: control 2, bytes 2C 01; -5: control 0x81, byte 05.
        let mut r = Reader::new(&[0x02, 0x2C, 0x01, 0x81, 0x05]);
        assert_eq!(r.u64().unwrap(), 300);
        assert_eq!(r.i64().unwrap(), -5);
        assert_eq!(r.remaining(), 0);
        assert!(r.u64().is_err());
    }

    #[test]
    fn integers_read_the_same_near_the_end_of_the_input() {
        // 0x0102030405 in 5 bytes, then padding that must not leak into the value.
        let encoded = [0x05, 0x05, 0x04, 0x03, 0x02, 0x01];
        let mut padded = encoded.to_vec();
        padded.extend_from_slice(&[0xFF; 8]);
        for bytes in [&encoded[..], &padded[..]] {
            let mut r = Reader::new(bytes);
            assert_eq!(r.u64().unwrap(), 0x01_0203_0405);
            assert_eq!(r.position(), 6);
        }
        let mut r = Reader::new(&[0x88, 1, 2, 3, 4, 5, 6, 7, 0x7F, 0xAA]);
        assert_eq!(r.i64().unwrap(), -0x7F07_0605_0403_0201);
        assert!(Reader::new(&[0x03, 1, 2]).i64().is_err());
    }

    #[test]
    fn floats_are_mantissa_times_two_to_the_exponent() {
        // 0.75 = 3 · 2^-2: mantissa 3 (01 03), exponent -2 (81 02).
        let mut r = Reader::new(&[0x01, 0x03, 0x81, 0x02]);
        assert_eq!(r.f32().unwrap(), 0.75);
        // NaN exponent 32002 = 0x7D02.
        let mut r = Reader::new(&[0x01, 0x00, 0x02, 0x02, 0x7D]);
        assert!(r.f32().unwrap().is_nan());
        let mut r = Reader::new(&[0x01, 0x00, 0x02, 0x02, 0x7D]);
        assert!(r.finite_f32("x").is_err());
    }

    #[test]
    fn damaged_input_is_an_error_not_a_panic() {
        assert!(Reader::new(&[0x09, 0, 0, 0, 0, 0, 0, 0, 0, 0]).u64().is_err());
        assert!(Reader::new(&[0x04, 0x01]).u64().is_err());
        assert!(Reader::new(&[0x81, 0x01]).u64().is_err());
        // A length longer than the file allows.
        assert!(Reader::new(&[0x01, 0x20, b'a']).len(2, "length").is_err());
    }
}
