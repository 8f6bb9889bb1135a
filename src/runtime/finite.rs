//! Serialising numbers: a non-finite number is an error, never a silent `null` (serde_json
//! writes NaN and infinities as `null`), so a trace or a summary cannot hold one unnoticed.

use serde::Serializer;
use serde::ser::{Error, SerializeSeq};

fn refuse<E: Error>(x: f64) -> E {
    E::custom(format!("a non-finite number ({x}) where a number belongs"))
}

/// A finite `f64`.
pub fn num<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_finite() { s.serialize_f64(*x) } else { Err(refuse(*x)) }
}

/// A finite `f64`, when there is one (`skip_serializing_if = "Option::is_none"` goes with it).
pub fn opt<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match x {
        Some(x) => num(x, s),
        None => s.serialize_none(),
    }
}

/// A list of finite `f64`s.
pub fn list<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
    if let Some(x) = xs.iter().find(|x| !x.is_finite()) {
        return Err(refuse(*x));
    }
    let mut seq = s.serialize_seq(Some(xs.len()))?;
    for x in xs {
        seq.serialize_element(x)?;
    }
    seq.end()
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize)]
    struct Row {
        #[serde(serialize_with = "super::num")]
        v: f64,
        #[serde(serialize_with = "super::list")]
        q: Vec<f64>,
    }

    #[test]
    fn a_non_finite_number_fails_to_serialise() {
        assert_eq!(serde_json::to_string(&Row { v: 1.5, q: vec![0.0] }).unwrap(), r#"{"v":1.5,"q":[0.0]}"#);
        assert!(serde_json::to_string(&Row { v: f64::INFINITY, q: vec![] }).is_err());
        assert!(serde_json::to_string(&Row { v: 0.0, q: vec![f64::NAN] }).is_err());
    }
}
