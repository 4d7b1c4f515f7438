//! Validation helpers that name the field and its line.

use toml::Spanned;

use super::ScenarioError;

/// Line numbers of a source text.
pub(super) struct Source<'a> {
    pub(super) text: &'a str,
}

impl Source<'_> {
    pub(super) fn line(&self, offset: usize) -> usize {
        self.text.get(..offset).map_or(0, |s| s.matches('\n').count()) + 1
    }

    pub(super) fn err<T>(
        &self,
        span: std::ops::Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Result<T, ScenarioError> {
        Err(ScenarioError { line: Some(self.line(span.start)), field: Some(field.into()), message: message.into() })
    }

    pub(super) fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if x.is_finite() { Ok(x) } else { self.err(v.span(), field, format!("must be finite (got {x})")) }
    }

    pub(super) fn non_negative(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = self.finite(v, field)?;
        if x >= 0.0 { Ok(x) } else { self.err(v.span(), field, format!("must not be negative (got {x})")) }
    }

    pub(super) fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = self.finite(v, field)?;
        if x > 0.0 { Ok(x) } else { self.err(v.span(), field, format!("must be greater than zero (got {x})")) }
    }

    pub(super) fn count(&self, v: &Spanned<i64>, field: &str, min: i64, max: i64) -> Result<usize, ScenarioError> {
        let x = *v.get_ref();
        if (min..=max).contains(&x) {
            usize::try_from(x).or_else(|_| self.err(v.span(), field, "out of range"))
        } else {
            self.err(v.span(), field, format!("must be between {min} and {max} (got {x})"))
        }
    }

    pub(super) fn vector(&self, v: &Spanned<Vec<f64>>, field: &str, dims: usize) -> Result<Vec<f64>, ScenarioError> {
        let x = v.get_ref();
        if x.len() != dims {
            return self.err(v.span(), field, format!("must have {dims} numbers, one per dimension (got {})", x.len()));
        }
        if let Some(bad) = x.iter().find(|c| !c.is_finite()) {
            return self.err(v.span(), field, format!("must be finite (got {bad})"));
        }
        Ok(x.clone())
    }

    pub(super) fn choice<T: Copy>(
        &self,
        v: &Spanned<String>,
        field: &str,
        options: &[(&str, T)],
    ) -> Result<T, ScenarioError> {
        options.iter().find(|(n, _)| n == v.get_ref()).map(|(_, t)| *t).map_or_else(
            || {
                let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
                self.err(
                    v.span(),
                    field,
                    format!("unknown value \"{}\"; expected one of {}", v.get_ref(), names.join(", ")),
                )
            },
            Ok,
        )
    }
}
