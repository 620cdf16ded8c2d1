//! Numbers read from files and flags, checked once: parsed as f64, finite, and still finite
//! after narrowing to f32 (a JSON `1e39` is a finite f64 but an infinite f32).

use serde::{Deserialize, Deserializer};

/// `value` as an f32 when it is finite both before and after narrowing.
#[must_use]
pub fn f32_from_f64(value: f64) -> Option<f32> {
    let narrowed = value as f32;
    (value.is_finite() && narrowed.is_finite()).then_some(narrowed)
}

/// Parses `text` (surrounding white space ignored) as a finite f32.
#[must_use]
pub fn parse_f32(text: &str) -> Option<f32> {
    text.trim().parse::<f64>().ok().and_then(f32_from_f64)
}

/// A JSON number as a finite f32; `None` for anything else.
#[must_use]
pub fn json_f32(value: &serde_json::Value) -> Option<f32> {
    value.as_f64().and_then(f32_from_f64)
}

/// Parses `text` as a finite f32 within `[min, max]`.
///
/// # Errors
/// Not a number, not finite as an f32, or outside the range; the message says which.
pub fn parse_f32_in(text: &str, min: f32, max: f32) -> Result<f32, String> {
    let value = parse_f32(text).ok_or_else(|| format!("`{}` is not a finite number", text.trim()))?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("{value} is outside [{min}, {max}]"))
    }
}

/// A serde `deserialize_with` for an f32 field that must be finite (after narrowing).
///
/// # Errors
/// The value is not a number or does not fit a finite f32.
pub fn finite_f32<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f32, D::Error> {
    let value = f64::deserialize(deserializer)?;
    f32_from_f64(value)
        .ok_or_else(|| serde::de::Error::custom(format!("{value} is not a finite 32-bit number")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrowing_to_infinity_is_refused() {
        assert_eq!(f32_from_f64(1.5), Some(1.5));
        assert_eq!(f32_from_f64(1e39), None);
        assert_eq!(f32_from_f64(-1e39), None);
        assert_eq!(f32_from_f64(f64::MAX), None);
        assert_eq!(f32_from_f64(f64::NAN), None);
        assert_eq!(parse_f32(" 3e38 "), Some(3e38));
        assert_eq!(parse_f32("1e39"), None);
        assert_eq!(parse_f32("inf"), None);
        assert_eq!(json_f32(&serde_json::json!(1e39)), None);
        assert_eq!(json_f32(&serde_json::json!("1")), None);
        assert!(parse_f32_in("2", 0.0, 1.0).unwrap_err().contains("outside"));
        assert!(parse_f32_in("NaN", 0.0, 1.0).unwrap_err().contains("not a finite"));
        #[derive(serde::Deserialize)]
        struct S {
            #[serde(deserialize_with = "finite_f32")]
            x: f32,
        }
        assert!(serde_json::from_str::<S>(r#"{"x": 1e39}"#).is_err());
        assert_eq!(serde_json::from_str::<S>(r#"{"x": 2}"#).unwrap().x, 2.0);
    }
}
