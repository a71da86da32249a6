//! 4x4 matrices as text: 16 numbers, row-major, whitespace-separated (the `pose.txt` and
//! `gt.txt` format).

use std::path::Path;

use nalgebra::Matrix4;

use crate::error::{Error, Result};
use crate::geometry::se3::{rigid_from_matrix, Rigid, RigidExt};

/// Parses 16 whitespace-separated numbers into a row-major 4x4 matrix.
pub fn parse_matrix4(text: &str) -> std::result::Result<Matrix4<f64>, String> {
    let vals: Vec<f64> = text
        .split_whitespace()
        .map(|t| t.parse::<f64>().map_err(|_| format!("'{t}' is not a number")))
        .collect::<std::result::Result<_, _>>()?;
    if vals.len() != 16 {
        return Err(format!("expected 16 numbers for a 4x4 matrix, found {}", vals.len()));
    }
    Ok(Matrix4::from_row_slice(&vals))
}

/// Reads a 4x4 rigid transform from a text file; `tol` bounds the deviation from a rotation.
pub fn read_rigid(path: &Path, tol: f64) -> Result<Rigid> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let m = parse_matrix4(&text).map_err(|d| Error::pose(path, d))?;
    rigid_from_matrix(&m, tol).map_err(|d| Error::pose(path, d))
}

/// Formats a transform as 4 lines of 4 numbers (full precision, round-trips exactly).
pub fn format_rigid(t: &Rigid) -> String {
    let mut s = String::new();
    for row in t.to_rows() {
        let line: Vec<String> = row.iter().map(|v| format!("{v:.17e}")).collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    s
}

/// Human-friendly form of [`format_rigid`] (fixed 9 decimals), as `register` prints it.
pub fn format_rigid_short(t: &Rigid) -> String {
    let mut s = String::new();
    for row in t.to_rows() {
        let line: Vec<String> = row.iter().map(|v| format!("{:.9}", if *v == 0.0 { 0.0 } else { *v })).collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_rejects() {
        assert!(parse_matrix4("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0").unwrap_err().contains("15"));
        assert!(parse_matrix4("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 x").unwrap_err().contains("'x'"));
        let m = parse_matrix4("1 0 0 5\n0 1 0 6\n0 0 1 7\n0 0 0 1\n").unwrap();
        assert_eq!(m[(0, 3)], 5.0);
        assert_eq!(m[(2, 3)], 7.0);
    }
}
