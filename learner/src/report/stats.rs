//! The statistics the report's tables and figures share.

/// Mean and (sample) standard deviation of the finite `values`; `None` when there are none.
pub fn mean_std(values: &[f64]) -> Option<(f64, f64)> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    let n = finite.len() as f64;
    let mean = finite.iter().sum::<f64>() / n;
    let var = if finite.len() > 1 {
        finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Some((mean, var.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_and_sample_std_skip_what_is_not_finite() {
        let (m, s) = mean_std(&[1.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((m, s), (2.0, 2f64.sqrt()));
        assert!(mean_std(&[]).is_none());
    }
}
