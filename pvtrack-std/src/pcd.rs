//! PCD (Point Cloud Library) files: a binary writer and a reader for the
//! `ascii` and `binary` encodings (v0.7 header).
//!
//! The reader keeps every field as `f64` columns, which holds every PCD
//! scalar type except 64-bit integers above 2^53 exactly.

use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Most elements (sum of `COUNT`) a point may have: far above any real
/// cloud, low enough that a hostile header cannot make us allocate much.
pub const MAX_ELEMENTS: usize = 4096;

/// Scalar kind of a field (`TYPE` line).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PcdType {
    /// `F`: IEEE float (size 4 or 8).
    Float,
    /// `U`: unsigned integer (size 1, 2, 4 or 8).
    Unsigned,
    /// `I`: signed integer (size 1, 2, 4 or 8).
    Signed,
}

/// One field of a point.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PcdField {
    /// Its name (`FIELDS` line).
    pub name: String,
    /// Bytes per element (`SIZE`).
    pub size: usize,
    /// Element kind (`TYPE`).
    pub kind: PcdType,
    /// Elements per point (`COUNT`).
    pub count: usize,
}

impl PcdField {
    /// A scalar field.
    pub fn new(name: &str, kind: PcdType, size: usize) -> Self {
        Self {
            name: name.to_owned(),
            size,
            kind,
            count: 1,
        }
    }
}

/// A cloud read from a PCD file.
#[derive(Clone, Debug, PartialEq)]
pub struct Pcd {
    /// The fields, in file order.
    pub fields: Vec<PcdField>,
    /// Number of points.
    pub points: usize,
    /// One column per field element, `points` long (a field of count `n`
    /// gives `n` consecutive columns).
    pub columns: Vec<Vec<f64>>,
}

impl Pcd {
    /// The column of the scalar field `name` (the first element, if `COUNT`
    /// is more than one).
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let mut at = 0;
        for f in &self.fields {
            if f.name == name {
                return self.columns.get(at).map(Vec::as_slice);
            }
            at += f.count;
        }
        None
    }

    /// Read a PCD file.
    pub fn read(path: &Path) -> Result<Self, PcdError> {
        let bytes =
            std::fs::read(path).map_err(|e| PcdError::new(path, 0, format!("cannot read: {e}")))?;
        Self::parse(&bytes).map_err(|(line, message)| PcdError::new(path, line, message))
    }

    /// Parse PCD bytes; an error is (1-based header line, message).
    pub fn parse(bytes: &[u8]) -> Result<Self, (usize, String)> {
        let mut names: Vec<String> = Vec::new();
        let (mut sizes, mut kinds, mut counts) = (Vec::new(), Vec::new(), Vec::new());
        let mut points = None;
        let (mut width, mut height) = (None, None);
        let mut at = 0;
        let mut line_no = 0;
        let (encoding, body) = loop {
            let end = bytes[at..].iter().position(|&b| b == b'\n').map(|i| at + i);
            let line_end = end.unwrap_or(bytes.len());
            line_no += 1;
            let line = std::str::from_utf8(&bytes[at..line_end])
                .map_err(|_| (line_no, "header line is not UTF-8".to_owned()))?
                .trim();
            at = (line_end + 1).min(bytes.len());
            if line.is_empty() || line.starts_with('#') {
                if end.is_none() {
                    return Err((line_no, "header ends without a DATA line".to_owned()));
                }
                continue;
            }
            let mut words = line.split_whitespace();
            let key = words.next().unwrap_or_default();
            let rest: Vec<&str> = words.collect();
            let numbers = |what: &str| -> Result<Vec<usize>, (usize, String)> {
                rest.iter()
                    .map(|w| {
                        w.parse::<usize>()
                            .map_err(|_| (line_no, format!("{what}: `{w}` is not a count")))
                    })
                    .collect()
            };
            match key {
                "VERSION" | "VIEWPOINT" => {}
                "FIELDS" => names = rest.iter().map(|s| s.to_string()).collect(),
                "SIZE" => sizes = numbers("SIZE")?,
                "COUNT" => counts = numbers("COUNT")?,
                "TYPE" => {
                    kinds = rest
                        .iter()
                        .map(|w| match *w {
                            "F" => Ok(PcdType::Float),
                            "U" => Ok(PcdType::Unsigned),
                            "I" => Ok(PcdType::Signed),
                            other => Err((line_no, format!("TYPE `{other}` is not F, U or I"))),
                        })
                        .collect::<Result<_, _>>()?
                }
                "WIDTH" => width = numbers("WIDTH")?.first().copied(),
                "HEIGHT" => height = numbers("HEIGHT")?.first().copied(),
                "POINTS" => points = numbers("POINTS")?.first().copied(),
                "DATA" => {
                    break (
                        rest.first().copied().unwrap_or_default().to_owned(),
                        &bytes[at..],
                    )
                }
                other => return Err((line_no, format!("unknown header key `{other}`"))),
            }
            if end.is_none() {
                return Err((line_no, "header ends without a DATA line".to_owned()));
            }
        };
        if counts.is_empty() {
            counts = vec![1; names.len()];
        }
        if names.is_empty()
            || sizes.len() != names.len()
            || kinds.len() != names.len()
            || counts.len() != names.len()
        {
            return Err((
                line_no,
                "FIELDS, SIZE, TYPE and COUNT differ in length".to_owned(),
            ));
        }
        let points = points
            .or(width.zip(height).map(|(w, h)| w * h))
            .ok_or((line_no, "no POINTS (nor WIDTH and HEIGHT)".to_owned()))?;
        let mut fields = Vec::with_capacity(names.len());
        for (((name, size), kind), count) in names.into_iter().zip(sizes).zip(kinds).zip(counts) {
            let ok = match kind {
                PcdType::Float => size == 4 || size == 8,
                _ => matches!(size, 1 | 2 | 4 | 8),
            };
            if !ok || count == 0 {
                return Err((
                    line_no,
                    format!("field `{name}`: size {size} / count {count} not valid"),
                ));
            }
            fields.push(PcdField {
                name,
                size,
                kind,
                count,
            });
        }
        let total = fields
            .iter()
            .try_fold(0usize, |sum, f| sum.checked_add(f.count));
        if total.is_none_or(|n| n > MAX_ELEMENTS) {
            return Err((
                line_no,
                format!("more than {MAX_ELEMENTS} elements per point"),
            ));
        }
        let elements: Vec<(PcdType, usize)> = fields
            .iter()
            .flat_map(|f| std::iter::repeat_n((f.kind, f.size), f.count))
            .collect();
        let mut columns = vec![Vec::new(); elements.len()];
        match encoding.as_str() {
            "binary" => {
                let stride: usize = elements.iter().map(|e| e.1).sum();
                let need = stride
                    .checked_mul(points)
                    .ok_or((line_no, "POINTS too large".to_owned()))?;
                if body.len() < need {
                    return Err((
                        line_no,
                        format!(
                            "binary data has {} bytes, {points} points need {need}",
                            body.len()
                        ),
                    ));
                }
                for row in body[..need].chunks_exact(stride) {
                    let mut o = 0;
                    for (column, &(kind, size)) in columns.iter_mut().zip(&elements) {
                        column.push(scalar(kind, &row[o..o + size]));
                        o += size;
                    }
                }
            }
            "ascii" => {
                let text = std::str::from_utf8(body)
                    .map_err(|_| (line_no, "ascii data is not UTF-8".to_owned()))?;
                let mut rows = text.lines().filter(|l| !l.trim().is_empty());
                for p in 0..points {
                    let row = rows
                        .next()
                        .ok_or((line_no + p + 1, format!("ascii data ends after {p} points")))?;
                    let mut values = row.split_whitespace();
                    for column in columns.iter_mut() {
                        let v = values
                            .next()
                            .and_then(|w| w.parse::<f64>().ok())
                            .ok_or((line_no + p + 1, format!("point {p}: missing or bad value")))?;
                        column.push(v);
                    }
                }
            }
            other => {
                return Err((
                    line_no,
                    format!("DATA `{other}` not supported (ascii or binary)"),
                ))
            }
        }
        Ok(Self {
            fields,
            points,
            columns,
        })
    }
}

fn scalar(kind: PcdType, b: &[u8]) -> f64 {
    let mut le = [0u8; 8];
    le[..b.len()].copy_from_slice(b);
    match (kind, b.len()) {
        (PcdType::Float, 4) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        (PcdType::Float, _) => f64::from_le_bytes(le),
        (PcdType::Unsigned, _) => u64::from_le_bytes(le) as f64,
        (PcdType::Signed, n) => {
            let shift = 64 - 8 * n as u32;
            ((i64::from_le_bytes(le) << shift) >> shift) as f64
        }
    }
}

/// Write a binary PCD of `points` points to `out`; `row(i, buf)` appends
/// point `i`'s fields, little-endian, in `fields` order.
pub fn write_binary<W: Write>(
    mut out: W,
    fields: &[PcdField],
    points: usize,
    mut row: impl FnMut(usize, &mut Vec<u8>),
) -> std::io::Result<()> {
    let join = |f: &dyn Fn(&PcdField) -> String| fields.iter().map(f).collect::<Vec<_>>().join(" ");
    let letter = |k: PcdType| match k {
        PcdType::Float => "F",
        PcdType::Unsigned => "U",
        PcdType::Signed => "I",
    };
    write!(
        out,
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\n\
         WIDTH {points}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA binary\n",
        join(&|f| f.name.clone()),
        join(&|f| f.size.to_string()),
        join(&|f| letter(f.kind).to_owned()),
        join(&|f| f.count.to_string()),
    )?;
    let stride: usize = fields.iter().map(|f| f.size * f.count).sum();
    let mut buf = Vec::with_capacity(stride * 1024);
    for i in 0..points {
        let before = buf.len();
        row(i, &mut buf);
        if buf.len() - before != stride {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "point {i} wrote {} bytes, the fields take {stride}",
                    buf.len() - before
                ),
            ));
        }
        if buf.len() >= stride * 1024 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)?;
    out.flush()
}

/// A PCD file that could not be read.
#[derive(Debug)]
#[non_exhaustive]
pub struct PcdError {
    /// The file.
    pub path: PathBuf,
    /// 1-based header line (0: the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl PcdError {
    fn new(path: &Path, line: usize, message: String) -> Self {
        Self {
            path: path.to_owned(),
            line,
            message,
        }
    }
}

impl fmt::Display for PcdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.path.display(), self.line, self.message)
    }
}

impl std::error::Error for PcdError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_round_trip_with_mixed_types() {
        let fields = [
            PcdField::new("x", PcdType::Float, 4),
            PcdField::new("ring", PcdType::Unsigned, 2),
            PcdField::new("dt", PcdType::Signed, 1),
            PcdField::new("t", PcdType::Float, 8),
        ];
        let mut bytes = Vec::new();
        write_binary(&mut bytes, &fields, 3, |i, b| {
            b.extend_from_slice(&(i as f32 * 1.5).to_le_bytes());
            b.extend_from_slice(&(i as u16 * 300).to_le_bytes());
            b.push((-(i as i8)) as u8);
            b.extend_from_slice(&(i as f64 * 0.25).to_le_bytes());
        })
        .unwrap();
        let pcd = Pcd::parse(&bytes).unwrap();
        assert_eq!(pcd.points, 3);
        assert_eq!(pcd.column("x").unwrap(), &[0.0, 1.5, 3.0]);
        assert_eq!(pcd.column("ring").unwrap(), &[0.0, 300.0, 600.0]);
        assert_eq!(pcd.column("dt").unwrap(), &[0.0, -1.0, -2.0]);
        assert_eq!(pcd.column("t").unwrap(), &[0.0, 0.25, 0.5]);
        assert!(pcd.column("y").is_none());
    }

    #[test]
    fn writer_rejects_rows_of_the_wrong_size() {
        let fields = [PcdField::new("x", PcdType::Float, 4)];
        let err = write_binary(Vec::new(), &fields, 1, |_, b| b.push(0)).unwrap_err();
        assert_eq!(err.kind(), std::io::ErrorKind::InvalidInput);
    }

    #[test]
    fn reads_ascii_and_reports_bad_headers() {
        let text = b"VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2\n3 4.5\n";
        let pcd = Pcd::parse(text).unwrap();
        assert_eq!(pcd.column("y").unwrap(), &[2.0, 4.5]);
        assert_eq!(
            Pcd::parse(b"VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE Q\n")
                .unwrap_err()
                .0,
            4
        );
        assert!(Pcd::parse(b"FIELDS x\nSIZE 4\nTYPE F\nPOINTS 9\nDATA binary\n\0\0").is_err());
        assert!(Pcd::parse(b"FIELDS x\nSIZE 4\nTYPE F\nPOINTS 1\n").is_err());
        assert!(
            Pcd::parse(b"FIELDS x\nSIZE 4\nTYPE F\nPOINTS 1\nDATA binary_compressed\n").is_err()
        );
        assert!(Pcd::parse(b"").is_err());
        // A COUNT in the billions is refused before anything is allocated.
        let huge = b"FIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 501111111111\nPOINTS 2\nDATA ascii\n";
        assert!(Pcd::parse(huge)
            .unwrap_err()
            .1
            .contains("elements per point"));
    }
}
