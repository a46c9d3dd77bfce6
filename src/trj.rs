//! The `.trj` trajectory format of the 2006 program (SPEC section 6): writing it byte for byte
//! as MATLAB's `fprintf` did, and a strict reader whose errors name the line and what was expected.

use crate::kinematics::{Joints, RobotModel, JOINTS};
use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

/// A trajectory: time step and one joint vector per row.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Time between rows in seconds.
    pub dt: f64,
    /// Joint angles in radians, one row per setpoint.
    pub rows: Vec<Joints>,
}

/// Why a trajectory file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum TrjError {
    /// The file could not be read (the OS error is the source, shown after it).
    #[error("cannot read {origin}")]
    Io {
        /// The file.
        origin: String,
        /// The OS error.
        source: io::Error,
    },
    /// The file could not be written (the OS error is the source, shown after it).
    #[error("cannot write {origin}")]
    Write {
        /// The file.
        origin: String,
        /// The OS error.
        source: io::Error,
    },
    /// The text breaks the format; the message names the line and what was expected.
    #[error("{origin}: line {line}: {message}")]
    Format {
        /// The file.
        origin: String,
        /// 1-based line number.
        line: usize,
        /// What was found and what the format wants.
        message: String,
    },
}

/// The header line: count as `%10.0f ` then the step as `%10.5f \n`.
pub fn format_header(rows: usize, dt: f64) -> String {
    format!("{:10.0} {:10.5} \n", rows as f64, dt)
}

/// Appends one row as six `%5.9f` numbers, each followed by a space, then `\n`.
pub fn push_row(out: &mut String, q: &Joints) {
    for v in q.iter() {
        let _ = write!(out, "{v:.9} ");
    }
    out.push('\n');
}

/// Writes a whole trajectory in the seed format.
pub fn write_to(mut w: impl Write, dt: f64, rows: &[Joints]) -> io::Result<()> {
    let mut text = format_header(rows.len(), dt);
    for q in rows {
        push_row(&mut text, q);
    }
    w.write_all(text.as_bytes())
}

/// Writes a trajectory file atomically: to `path.partial`, then renamed, so that a file that
/// looks complete always is. On failure the partial file is removed.
pub fn write_file(path: &Path, dt: f64, rows: &[Joints]) -> Result<(), TrjError> {
    let io_err = |source| TrjError::Write {
        origin: path.display().to_string(),
        source,
    };
    if path.is_dir() {
        return Err(io_err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "it is a directory; give a file name such as full_path.trj",
        )));
    }
    let partial = partial_path(path);
    let file = std::fs::File::create(&partial).map_err(io_err)?;
    let written = (|| {
        let mut w = io::BufWriter::new(file);
        write_to(&mut w, dt, rows)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&partial, path)
    })();
    written.map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        io_err(e)
    })
}

/// The temporary name a file is written under before it is complete.
pub fn partial_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    name.into()
}

/// Rounds angles the way the file stores them (nine decimals), for checks "as written".
pub fn as_written(q: &Joints) -> Joints {
    Joints::from_fn(|i, _| format!("{:.9}", q[i]).parse().unwrap_or(f64::NAN))
}

/// Parses trajectory text strictly; with a model, angles outside its limits are errors too.
pub fn parse(text: &str, origin: &str, model: Option<&RobotModel>) -> Result<Trajectory, TrjError> {
    let fail = |line: usize, message: String| TrjError::Format {
        origin: origin.to_string(),
        line,
        message,
    };
    if text.is_empty() {
        return Err(fail(
            1,
            "the file is empty; expected a header like `      1600    0.04000 `".into(),
        ));
    }
    if !text.ends_with('\n') {
        let last = text.lines().count();
        return Err(fail(
            last,
            "the last line does not end with a newline".into(),
        ));
    }
    if let Some(at) = text.find('\r') {
        return Err(fail(
            text[..at].matches('\n').count() + 1,
            "has a carriage return (a Windows CRLF line end?); lines end with `\\n` only".into(),
        ));
    }
    let mut lines = text[..text.len() - 1].split('\n');
    let header = lines.next().unwrap_or_default();
    let (count, dt) = parse_header(header).map_err(|m| fail(1, m))?;
    // A row takes at least 72 bytes, so a header cannot make us reserve more than the text holds.
    let mut rows = Vec::with_capacity(count.min(text.len() / 72 + 1));
    for (i, line) in lines.enumerate() {
        let number = i + 2;
        let q = parse_row(line).map_err(|m| fail(number, m))?;
        if let Some(model) = model {
            if let Some(v) = model.limit_violation(&q) {
                return Err(fail(number, format!("{v} of {}", model.name)));
            }
        }
        rows.push(q);
    }
    if rows.len() != count {
        return Err(fail(
            rows.len() + 1,
            format!(
                "the header says {count} points but the file has {} rows",
                rows.len()
            ),
        ));
    }
    Ok(Trajectory { dt, rows })
}

/// Reads and parses a trajectory file.
pub fn read_file(path: &Path, model: Option<&RobotModel>) -> Result<Trajectory, TrjError> {
    let origin = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| TrjError::Io {
        origin: origin.clone(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let line = e.as_bytes()[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        TrjError::Format {
            origin: origin.clone(),
            line,
            message: "is not UTF-8 text; a .trj file holds only ASCII numbers".into(),
        }
    })?;
    parse(&text, &origin, model)
}

fn parse_header(line: &str) -> Result<(usize, f64), String> {
    let expected = "expected the header `%10.0f %10.5f ` (points, then time step), e.g. `      1600    0.04000 `";
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 2 {
        return Err(format!("found `{}`; {expected}", clip(line)));
    }
    let count: usize = fields[0].parse().map_err(|_| {
        format!(
            "point count `{}` is not a whole number; {expected}",
            clip(fields[0])
        )
    })?;
    let dt: f64 = fields[1].parse().map_err(|_| {
        format!(
            "time step `{}` is not a number; {expected}",
            clip(fields[1])
        )
    })?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!(
            "time step {} must be a finite number of seconds above 0",
            fields[1]
        ));
    }
    let canonical = format_header(count, dt);
    if canonical[..canonical.len() - 1] != *line {
        return Err(format!(
            "found `{}`, but the writer would write `{}`; {expected}",
            clip(line),
            &canonical[..canonical.len() - 1]
        ));
    }
    Ok((count, dt))
}

fn parse_row(line: &str) -> Result<Joints, String> {
    let expected = "expected six angles with 9 decimals, each followed by one space";
    if line.is_empty() {
        return Err(format!("the line is empty; {expected}"));
    }
    let Some(body) = line.strip_suffix(' ') else {
        return Err(format!(
            "`{}` does not end with a space; {expected}",
            clip(line)
        ));
    };
    let fields: Vec<&str> = body.split(' ').collect();
    if fields.len() != JOINTS {
        return Err(format!(
            "found {} fields in `{}`; {expected}",
            fields.len(),
            clip(line)
        ));
    }
    let mut q = Joints::zeros();
    for (j, field) in fields.iter().enumerate() {
        let v: f64 = field.parse().map_err(|_| {
            format!(
                "joint {}: `{}` is not a number; {expected}",
                j + 1,
                clip(field)
            )
        })?;
        if !v.is_finite() {
            return Err(format!(
                "joint {}: `{}` is not a finite angle",
                j + 1,
                clip(field)
            ));
        }
        if format!("{v:.9}") != *field {
            return Err(format!(
                "joint {}: `{}` is not written as `%5.9f` (nine decimals, like `{v:.9}`)",
                j + 1,
                clip(field)
            ));
        }
        q[j] = v;
    }
    Ok(q)
}

/// Shortens a quoted piece of input so one bad line cannot flood the terminal.
fn clip(s: &str) -> String {
    const MAX: usize = 60;
    let printable: String = s
        .chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if printable.chars().count() <= MAX {
        printable
    } else {
        format!("{}...", printable.chars().take(MAX).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_rows_match_matlab_fprintf() {
        assert_eq!(format_header(1600, 0.04), "      1600    0.04000 \n");
        let mut s = String::new();
        push_row(
            &mut s,
            &Joints::new(1.8639, -0.70875, -3.381, 0.0, -0.0, 12.5),
        );
        assert_eq!(
            s,
            "1.863900000 -0.708750000 -3.381000000 0.000000000 -0.000000000 12.500000000 \n"
        );
    }

    #[test]
    fn round_trip() {
        let rows = vec![Joints::new(0.1, 0.2, -0.3, 1.0, -2.0, 3.0); 3];
        let mut buf = Vec::new();
        write_to(&mut buf, 0.004, &rows).unwrap();
        let t = parse(std::str::from_utf8(&buf).unwrap(), "mem", None).unwrap();
        assert_eq!(t.rows, rows);
        assert_eq!(t.dt, 0.004);
    }
}
