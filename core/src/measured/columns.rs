//! Continuous measured traces as CSV: a header naming every column with its unit as a suffix
//! (`lv_pressure_kPa`, `time_sync_s`, `lv_volume_mm3`, `ecg_la_counts`), then one row per
//! sample. Each column a job names is read and converted to lvcal's units (DESIGN §3) at this
//! edge; columns it does not name are ignored, so the files are read as they are.

use crate::error::Invalid;
use crate::measured::recording::{line_of, volume_refusal, RecordingError, KPA_PER_MMHG};

/// What a column measures; its unit is the suffix of its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    /// `_s` or `_ms`, converted to s.
    Time,
    /// `_kPa` or `_mmHg`, converted to kPa.
    Pressure,
    /// `_mm3` or `_ml`, converted to mm³.
    Volume,
    /// Any name: a signal without a physical unit (ECG counts, mV), kept as it is.
    Signal,
}

/// The suffixes of each dimension with their factor to lvcal's unit.
const UNITS: [(&str, Dimension, f64); 6] = [
    ("_s", Dimension::Time, 1.0),
    ("_ms", Dimension::Time, 1e-3),
    ("_kpa", Dimension::Pressure, 1.0),
    ("_mmhg", Dimension::Pressure, KPA_PER_MMHG),
    ("_mm3", Dimension::Volume, 1.0),
    ("_ml", Dimension::Volume, 1e3),
];

/// The most rows a trace file may have (a day at 1 kHz is 8.6·10⁷; this bounds the memory a
/// hostile file can ask for at ≈ 80 MB per column).
pub const MAX_ROWS: usize = 10_000_000;

/// The factor that converts column `name` to lvcal's unit of `dimension`, from its suffix.
pub fn factor(name: &str, dimension: Dimension) -> Result<f64, Invalid> {
    if dimension == Dimension::Signal {
        return Ok(1.0);
    }
    let lower = name.to_ascii_lowercase();
    let fitting: Vec<&str> = UNITS.iter().filter(|u| u.1 == dimension).map(|u| u.0).collect();
    UNITS.iter().find(|(suffix, d, _)| *d == dimension && lower.ends_with(suffix)).map(|u| u.2).ok_or_else(|| {
        let why = format!("its name gives no unit of {dimension:?} (end it in one of {fitting:?})");
        Invalid::new(name, why.to_lowercase())
    })
}

/// The columns `wanted` (name, dimension) of CSV `text`, each in lvcal's unit, in the order
/// asked. Every cell must be a finite number; the first column asked must increase strictly
/// when it is a time.
pub fn read(text: &str, wanted: &[(&str, Dimension)]) -> Result<Vec<Vec<f64>>, RecordingError> {
    read_with_lines(text, wanted).map(|(columns, _)| columns)
}

/// [`read`], with each row's line in the file (comment lines counted).
pub fn read_with_lines(
    text: &str,
    wanted: &[(&str, Dimension)],
) -> Result<(Vec<Vec<f64>>, Vec<usize>), RecordingError> {
    let err = |line: usize, column: Option<&str>, reason: String| RecordingError {
        line,
        column: column.map(str::to_string),
        reason,
    };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| err(1, None, e.to_string()))?.clone();
    let mut slots = Vec::with_capacity(wanted.len());
    for (k, &(name, dimension)) in wanted.iter().enumerate() {
        if wanted[..k].iter().any(|(n, _)| *n == name) {
            return Err(err(1, Some(name), "named for two signals; each signal needs a column of its own".into()));
        }
        let index = header.iter().position(|h| h == name).ok_or_else(|| {
            let have: Vec<&str> = header.iter().collect();
            err(1, Some(name), format!("not in the header; it has {have:?}"))
        })?;
        if header.iter().filter(|h| *h == name).count() > 1 {
            return Err(err(1, Some(name), "in the header twice: which one is meant?".into()));
        }
        slots.push((index, name, factor(name, dimension).map_err(|e| err(1, Some(name), e.reason))?, dimension));
    }
    let mut columns = vec![Vec::new(); wanted.len()];
    let mut lines = Vec::new();
    for row in reader.records() {
        let row = row.map_err(|e| err(e.position().map_or(0, |p| p.line() as usize), None, e.to_string()))?;
        let line = row.position().map_or(0, |p| line_of(text, p));
        if columns[0].len() == MAX_ROWS {
            return Err(err(line, None, format!("more than {MAX_ROWS} rows")));
        }
        for (column, &(index, name, factor, dimension)) in columns.iter_mut().zip(&slots) {
            let cell = row.get(index).unwrap_or("");
            let v = cell.parse::<f64>().map_err(|_| err(line, Some(name), format!("`{cell}` is not a number")))?;
            let v = v * factor;
            if !v.is_finite() {
                return Err(err(line, Some(name), format!("`{cell}` is not finite (in lvcal's units)")));
            }
            if let Some(why) = (dimension == Dimension::Volume).then(|| volume_refusal(v)).flatten() {
                return Err(err(line, Some(name), format!("`{cell}`: {why}")));
            }
            column.push(v);
        }
        lines.push(line);
    }
    if columns[0].len() < 2 {
        return Err(err(1, None, format!("{} data rows; at least 2 are needed", columns[0].len())));
    }
    if wanted[0].1 == Dimension::Time {
        if let Some(k) = columns[0].windows(2).position(|w| w[1] <= w[0]) {
            return Err(err(lines[k + 1], Some(wanted[0].0), "times must increase strictly".into()));
        }
    }
    Ok((columns, lines))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "time_ms,lv_pressure_mmHg,ecg_counts,lv_volume_ml\n0,7.5,3,80\n1,75,90,79.5\n";

    #[test]
    fn reads_the_named_columns_in_lvcal_units() {
        let c = read(
            TEXT,
            &[("time_ms", Dimension::Time), ("lv_volume_ml", Dimension::Volume), ("ecg_counts", Dimension::Signal)],
        )
        .unwrap();
        assert_eq!(c[0], [0.0, 1e-3]);
        assert_eq!(c[1], [80_000.0, 79_500.0]);
        assert_eq!(c[2], [3.0, 90.0]);
        let p = read(TEXT, &[("time_ms", Dimension::Time), ("lv_pressure_mmHg", Dimension::Pressure)]).unwrap();
        assert!((p[1][1] - 9.999_179).abs() < 1e-5);
    }

    #[test]
    fn errors_name_the_column_and_line() {
        let e = read(TEXT, &[("time_ms", Dimension::Time), ("ecg_counts", Dimension::Pressure)]).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (1, Some("ecg_counts")), "{e}");
        assert!(e.reason.contains("_kpa"), "{e}");
        let e = read(TEXT, &[("t_s", Dimension::Time)]).unwrap_err();
        assert!(e.reason.contains("not in the header"), "{e}");
        let e = read(&TEXT.replace("1,75", "0,75"), &[("time_ms", Dimension::Time)]).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("time_ms")), "{e}");
        let e =
            read(&TEXT.replace("79.5", "inf"), &[("time_ms", Dimension::Time), ("lv_volume_ml", Dimension::Volume)])
                .unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("lv_volume_ml")), "{e}");
    }

    /// Line numbers are the file's own, comment lines counted.
    #[test]
    fn line_numbers_count_comment_lines() {
        let text = "# exported by the scanner\ntime_ms,lv_volume_ml\n# frame 1\n0,80\n1,x\n";
        let e = read(text, &[("time_ms", Dimension::Time), ("lv_volume_ml", Dimension::Volume)]).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (5, Some("lv_volume_ml")), "{e}");
        let e = read(&text.replace("1,x", "# a note\n0,79"), &[("time_ms", Dimension::Time)]).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (6, Some("time_ms")), "{e}");
    }

    /// What the model cannot take is refused where it is: a volume ≤ 0 or beyond any heart, a column named for
    /// two signals, a header naming a column twice.
    #[test]
    fn columns_the_model_cannot_take_are_refused() {
        let volume = [("time_ms", Dimension::Time), ("lv_volume_ml", Dimension::Volume)];
        for (bad, why) in [("0", "positive"), ("-79.5", "positive"), ("1e300", "cubic metre")] {
            let e = read(&TEXT.replace("79.5", bad), &volume).unwrap_err();
            assert_eq!((e.line, e.column.as_deref()), (3, Some("lv_volume_ml")), "{e}");
            assert!(e.reason.contains(why) && e.reason.len() < 200, "{e}");
        }
        let p = "lv_pressure_mmHg";
        let e = read(TEXT, &[("time_ms", Dimension::Time), (p, Dimension::Pressure), (p, Dimension::Pressure)]);
        assert!(e.unwrap_err().reason.contains("two signals"));
        let twice = TEXT.replace("ecg_counts", "lv_pressure_mmHg");
        let e = read(&twice, &[("time_ms", Dimension::Time), (p, Dimension::Pressure)]).unwrap_err();
        assert!(e.line == 1 && e.reason.contains("twice"), "{e}");
    }
}
