//! Shared argument parsing: vectors as "X,Y,Z", finite numbers only, and one-line usage errors.

use std::process::ExitCode;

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

/// Help and version go to stdout with status 0; every other clap error becomes one line and status 2.
pub fn exit_for_clap_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                return ExitCode::from(2);
            }
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("{} (see --help)", one_line(&e.render().to_string()));
            ExitCode::from(2)
        }
    }
}

/// clap's message up to its first blank line, folded onto one line.
fn one_line(rendered: &str) -> String {
    rendered.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect::<Vec<_>>().join(" ")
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

    #[test]
    fn folding() {
        let text = "error: the following required arguments were not provided:\n  --T <SECONDS>\n\nUsage: x\n";
        assert_eq!(one_line(text), "error: the following required arguments were not provided: --T <SECONDS>");
    }
}
