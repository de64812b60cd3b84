//! JSON for the `f64` fields of a checkpoint that may hold `inf` or `NaN`.
//!
//! JSON has no non-finite numbers: `serde_json` writes them as `null` and cannot read `null`
//! back as an `f64`, so a checkpoint holding one (a start point that failed to evaluate, the
//! NaN terms of a failed candidate) would not resume. With `#[serde(with =
//! "crate::nonfinite::scalar")]` (or `::vec` for a `Vec<f64>`) a finite value is written as a
//! number, exactly as before, and `inf`, `-inf` and `NaN` as those strings; reading takes a
//! number, one of the three strings, or `null` (read as `NaN`).

use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Repr {
    Number(f64),
    Text(String),
}

fn to_repr(v: f64) -> Repr {
    if v.is_finite() {
        Repr::Number(v)
    } else if v.is_nan() {
        Repr::Text("NaN".into())
    } else if v > 0.0 {
        Repr::Text("inf".into())
    } else {
        Repr::Text("-inf".into())
    }
}

fn from_repr<E: serde::de::Error>(r: Option<Repr>) -> Result<f64, E> {
    match r {
        None => Ok(f64::NAN),
        Some(Repr::Number(v)) => Ok(v),
        Some(Repr::Text(t)) => match t.as_str() {
            "NaN" => Ok(f64::NAN),
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            other => Err(E::custom(format!(
                "expected a number, \"inf\", \"-inf\" or \"NaN\", got \"{other}\""
            ))),
        },
    }
}

/// One `f64`.
pub mod scalar {
    use super::*;

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        to_repr(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        from_repr(Option::<Repr>::deserialize(d)?)
    }
}

/// A `Vec<f64>`.
pub mod vec {
    use super::*;

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|&x| to_repr(x)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Option<Repr>>::deserialize(d)?
            .into_iter()
            .map(from_repr::<D::Error>)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct S {
        #[serde(with = "super::scalar")]
        a: f64,
        #[serde(with = "super::vec")]
        v: Vec<f64>,
    }

    fn same(x: f64, y: f64) -> bool {
        x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan())
    }

    #[test]
    fn every_value_round_trips_and_finite_ones_stay_numbers() {
        let values = [
            0.0,
            -0.0,
            1.0 / 3.0,
            -2.5e-308,
            f64::MAX,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for &a in &values {
            let s = S {
                a,
                v: values.to_vec(),
            };
            let text = serde_json::to_string(&s).unwrap();
            let back: S = serde_json::from_str(&text).unwrap();
            assert!(same(back.a, a), "{a} -> {text}");
            assert_eq!(back.v.len(), values.len());
            for (x, y) in back.v.iter().zip(&values) {
                assert!(same(*x, *y), "{y} -> {text}");
            }
        }
        let text = serde_json::to_string(&S {
            a: 0.1,
            v: vec![2.0, f64::INFINITY],
        })
        .unwrap();
        assert_eq!(text, r#"{"a":0.1,"v":[2.0,"inf"]}"#);
    }

    #[test]
    fn null_reads_as_nan_and_other_text_is_refused() {
        let s: S = serde_json::from_str(r#"{"a":null,"v":[null,1.5]}"#).unwrap();
        assert!(s.a.is_nan() && s.v[0].is_nan() && s.v[1] == 1.5);
        let e = serde_json::from_str::<S>(r#"{"a":"infinity","v":[]}"#).unwrap_err();
        assert!(e.to_string().contains("expected a number"), "{e}");
    }
}
