//! Shared argument parsing: vectors as "X,Y,Z", finite numbers only.

/// Parses "X,Y,Z" into three finite numbers.
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected three comma-separated numbers X,Y,Z, got {} value(s)", parts.len()));
    }
    let mut out = [0.0; 3];
    for (slot, part) in out.iter_mut().zip(&parts) {
        *slot = parse_finite(part)?;
    }
    Ok(out)
}

/// Parses one finite number (rejecting "nan" and "inf", which `f64::from_str` accepts).
pub fn parse_finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number"))?;
    if !v.is_finite() {
        return Err(format!("'{s}' is not a finite number"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vectors() {
        assert_eq!(parse_vec3("1, 2.5,-3e1"), Ok([1.0, 2.5, -30.0]));
        assert!(parse_vec3("1,2").unwrap_err().contains("three"));
        assert!(parse_vec3("1,x,3").unwrap_err().contains("'x'"));
        assert!(parse_vec3("1,nan,3").unwrap_err().contains("finite"));
        assert!(parse_vec3("1,2,3,4").is_err());
    }
}
