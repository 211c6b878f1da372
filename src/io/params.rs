//! Calibration parameter files: the IMU-TK text layout and the robotology event-driven ini.
//!
//! # IMU-TK layout (`<acc_file>.<suffix>`, `<gyr_file>.<suffix>`)
//!
//! ```text
//! t00 t01 t02        misalignment T, three rows (rows are rows: t01 is row 0, column 1)
//! t10 t11 t12
//! t20 t21 t22
//!
//! sx 0e0 0e0         scale K as a full diagonal 3x3 matrix
//! 0e0 sy 0e0
//! 0e0 0e0 sz
//!
//! bx                 bias, one value a line
//! by
//! bz
//!
//! g00 g01 g02        gyroscope file only: G (raw gyro counts per m/s^2 of calibrated
//! g10 g11 g12        acceleration, see the method doc, section 10), three rows
//! g20 g21 g22
//!
//! ```
//!
//! Values are separated by single spaces and written in Rust's shortest round-trip scientific
//! form (`{:e}`: `1e0`, `-3.359299033e-3`), so a file reads back bit for bit (at least 10
//! significant digits is the requirement; this gives all 17 that matter). Negative zero is
//! written as `0e0`. The reader follows imu_tk2's python `readCalibParams`: blank lines are
//! skipped anywhere, then 3 rows of `T`, 3 rows of `K`, 3 bias lines and optionally 3 rows of
//! `G`; original IMU-TK files (no `G`) and Eigen's column-aligned output (several spaces) parse
//! too. It is stricter than the python in what it accepts inside that shape: every row must hold
//! exactly 3 numbers and every bias line 1, all finite, `K` must be diagonal and `T` must have
//! ones on its diagonal; anything after `G` is an error. Each error names the file and line.
//!
//! # Event-driven ini
//!
//! ```text
//! ACC_BIAS (bx by bz)
//! ACC_GAIN (sx sy sz)
//! ACC_SKEW (t00 t01 t02 t10 t11 t12 t20 t21 t22)
//! GYR_BIAS (bx by bz)
//! GYR_GAIN (sx sy sz)
//! GYR_SKEW (t00 t01 t02 t10 t11 t12 t20 t21 t22)
//! GYR_ACC_SENS (g00 g01 g02 g10 g11 g12 g20 g21 g22)    only when allowed and G != 0
//! ```
//!
//! Every value has exactly 8 decimals (`{:.8}`), the consumer's format. That loses precision:
//! a scale of 0.002412784628 becomes `0.00241278` (6 significant digits; gyroscope scales near
//! 2e-4 keep only 5), and anything below 5e-9 becomes zero. Use the IMU-TK files or the JSON
//! report when precision matters. Matrices are row-major. The ini has no place for `G`; with a
//! non-zero `G`, [`write_ini`] fails unless the extra `GYR_ACC_SENS` line is allowed; that line
//! is ours, not the event-driven stack's.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::FormatError;
use crate::calib::model::{from_rows, rows, Calibration, TriadParams};

/// `T`'s diagonal must be 1 within this (other tools may round it).
const UNIT_DIAGONAL_TOLERANCE: f64 = 1e-9;

/// Where the IMU-TK layout puts the parameters of `data_file`: `<data_file>.<suffix>`.
pub fn params_path(data_file: &Path, suffix: &str) -> PathBuf {
    let mut s = data_file.as_os_str().to_owned();
    s.push(".");
    s.push(suffix);
    PathBuf::from(s)
}

/// Write an accelerometer parameter file (`T`, `K`, bias).
/// Fails with [`io::ErrorKind::InvalidInput`] on a NaN or infinite parameter.
pub fn write_imutk_acc<W: Write>(mut w: W, p: &TriadParams) -> io::Result<()> {
    check_triad_finite(p)?;
    w.write_all(imutk_text(p, None).as_bytes())
}

/// Write a gyroscope parameter file (`T`, `K`, bias, `G`).
/// Fails with [`io::ErrorKind::InvalidInput`] on a NaN or infinite parameter.
pub fn write_imutk_gyr<W: Write>(mut w: W, p: &TriadParams, g: &Matrix3<f64>) -> io::Result<()> {
    check_triad_finite(p)?;
    if !g.iter().all(|v| v.is_finite()) {
        return Err(invalid("G has a NaN or infinite entry"));
    }
    w.write_all(imutk_text(p, Some(g)).as_bytes())
}

fn invalid(msg: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg.to_owned())
}

fn check_triad_finite(p: &TriadParams) -> io::Result<()> {
    if p.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            "a misalignment, scale or bias value is NaN or infinite",
        ))
    }
}

fn imutk_text(p: &TriadParams, g: Option<&Matrix3<f64>>) -> String {
    let mut s = String::with_capacity(512);
    push_matrix(&mut s, &p.t);
    s.push('\n');
    push_matrix(&mut s, &p.k());
    s.push('\n');
    for b in p.bias.iter() {
        s.push_str(&exact(*b));
        s.push('\n');
    }
    s.push('\n');
    if let Some(g) = g {
        push_matrix(&mut s, g);
        s.push('\n');
    }
    s
}

/// Rows as rows: nalgebra iterates columns, so go through [`rows`].
pub(crate) fn push_matrix(s: &mut String, m: &Matrix3<f64>) {
    for row in rows(m) {
        let cells: Vec<String> = row.iter().map(|v| exact(*v)).collect();
        s.push_str(&cells.join(" "));
        s.push('\n');
    }
}

/// Shortest round-trip scientific form; `+ 0.0` turns `-0` into `0`.
pub(crate) fn exact(v: f64) -> String {
    format!("{:e}", v + 0.0)
}

/// What the reader is looking for, in file order.
#[derive(Clone, Copy)]
enum Part {
    T,
    K,
    Bias,
    G,
}

impl Part {
    fn describe(self, i: usize) -> String {
        let nth = ["1st", "2nd", "3rd"][i];
        match self {
            Part::T => format!("the {nth} row of the misalignment matrix T"),
            Part::K => format!("the {nth} row of the scale matrix K"),
            Part::Bias => format!("the {nth} bias value"),
            Part::G => format!("the {nth} row of the acceleration sensitivity G"),
        }
    }
}

/// Parse an IMU-TK parameter file; returns the triad and `G` if the file has one.
pub fn read_imutk(
    text: &str,
    path: &Path,
) -> Result<(TriadParams, Option<Matrix3<f64>>), FormatError> {
    read_imutk_at(text, path).map(|(p, g)| (p, g.map(|g| from_rows(&g.rows))))
}

type Rows = [[f64; 3]; 3];

/// Three rows read from a parameter file, and the line of the first.
#[derive(Default)]
struct Block {
    rows: Rows,
    first_line: usize,
}

/// [`read_imutk`], with the line where `G` starts.
fn read_imutk_at(text: &str, path: &Path) -> Result<(TriadParams, Option<Block>), FormatError> {
    let err = |line: usize, msg: String| FormatError::Params {
        path: path.to_path_buf(),
        line,
        msg,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let last_line = text.lines().count().max(1);

    let mut read_rows = |part: Part, width: usize| -> Result<Option<Block>, FormatError> {
        let mut out: Rows = [[0.0; 3]; 3];
        let mut first_line = 0;
        for (r, row) in out.iter_mut().enumerate() {
            let Some((no, line)) = lines.next() else {
                // A file may end cleanly before G, nowhere else.
                if matches!(part, Part::G) && r == 0 {
                    return Ok(None);
                }
                return Err(err(
                    last_line,
                    format!(
                        "the file ends where {} was expected (layout: 3 rows of T, 3 rows of K, \
                         3 bias lines, optionally 3 rows of G)",
                        part.describe(r)
                    ),
                ));
            };
            if r == 0 {
                first_line = no;
            }
            let tokens: Vec<&str> = line.split_whitespace().collect();
            if tokens.len() != width {
                return Err(err(
                    no,
                    format!(
                        "expected {} with {width} number{}, found {} value{}: `{}`",
                        part.describe(r),
                        if width == 1 { "" } else { "s" },
                        tokens.len(),
                        if tokens.len() == 1 { "" } else { "s" },
                        line.trim()
                    ),
                ));
            }
            for (c, tok) in tokens.iter().enumerate() {
                let v: f64 = tok.parse().map_err(|_| {
                    err(
                        no,
                        format!("{}: expected a number, found `{tok}`", part.describe(r)),
                    )
                })?;
                if !v.is_finite() {
                    return Err(err(
                        no,
                        format!(
                            "{}: expected a finite number, found `{tok}`",
                            part.describe(r)
                        ),
                    ));
                }
                row[c] = v;
            }
            match part {
                Part::T if (row[r] - 1.0).abs() > UNIT_DIAGONAL_TOLERANCE => {
                    return Err(err(
                        no,
                        format!(
                            "{} has {} on the diagonal; T must have ones there",
                            part.describe(r),
                            row[r]
                        ),
                    ));
                }
                Part::K if (0..3).any(|c| c != r && row[c] != 0.0) => {
                    return Err(err(
                        no,
                        format!(
                            "{} has a non-zero off-diagonal entry; K must be diagonal",
                            part.describe(r)
                        ),
                    ));
                }
                _ => {}
            }
        }
        Ok(Some(Block {
            rows: out,
            first_line,
        }))
    };

    // `None` is only possible for G; the other parts report their end of file as an error.
    let t = read_rows(Part::T, 3)?.unwrap_or_default().rows;
    let k = read_rows(Part::K, 3)?.unwrap_or_default().rows;
    let b = read_rows(Part::Bias, 1)?.unwrap_or_default().rows;
    let g = read_rows(Part::G, 3)?;
    if let Some((no, line)) = lines.next() {
        return Err(err(
            no,
            format!(
                "unexpected `{}` after the last row of G (a parameter file ends there)",
                line.trim()
            ),
        ));
    }
    let p = TriadParams {
        t: from_rows(&t),
        scale: Vector3::new(k[0][0], k[1][1], k[2][2]),
        bias: Vector3::new(b[0][0], b[1][0], b[2][0]),
    };
    Ok((p, g))
}

fn read_text(path: &Path) -> Result<String, FormatError> {
    std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Load a calibration from the two IMU-TK parameter files.
///
/// `G` comes from the gyroscope file (zero when absent) and is taken in this project's convention
/// (raw gyro counts per m/s^2 of calibrated acceleration). An accelerometer file may carry a `G`
/// block only if it is all zeros: the model has no accelerometer `G`.
pub fn load_calibration(acc_params: &Path, gyr_params: &Path) -> Result<Calibration, FormatError> {
    let (acc, acc_g) = read_imutk_at(&read_text(acc_params)?, acc_params)?;
    if let Some(Block {
        first_line: line, ..
    }) = acc_g.filter(|g| g.rows.iter().flatten().any(|v| *v != 0.0))
    {
        return Err(FormatError::Params {
            path: acc_params.to_path_buf(),
            line,
            msg: "the accelerometer file has a non-zero G block; only the gyroscope has an \
                  acceleration sensitivity in this model"
                .to_owned(),
        });
    }
    let (gyr, gyr_g) = read_imutk(&read_text(gyr_params)?, gyr_params)?;
    Ok(Calibration {
        acc,
        gyr,
        gyr_g: gyr_g.unwrap_or_else(Matrix3::zeros),
    })
}

/// Write both IMU-TK parameter files (the gyroscope's with `G`). Plain writes, not atomic.
pub fn save_calibration(
    acc_params: &Path,
    gyr_params: &Path,
    cal: &Calibration,
) -> Result<(), FormatError> {
    let io_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FormatError::Io { path, source }
    };
    check_calibration_finite(cal)?;
    std::fs::write(acc_params, imutk_text(&cal.acc, None)).map_err(io_err(acc_params))?;
    std::fs::write(gyr_params, imutk_text(&cal.gyr, Some(&cal.gyr_g))).map_err(io_err(gyr_params))
}

fn check_calibration_finite(cal: &Calibration) -> Result<(), FormatError> {
    let parts: [(&'static str, &[f64]); 7] = [
        ("the accelerometer misalignment", cal.acc.t.as_slice()),
        ("the accelerometer scale", cal.acc.scale.as_slice()),
        ("the accelerometer bias", cal.acc.bias.as_slice()),
        ("the gyroscope misalignment", cal.gyr.t.as_slice()),
        ("the gyroscope scale", cal.gyr.scale.as_slice()),
        ("the gyroscope bias", cal.gyr.bias.as_slice()),
        ("the gyroscope G", cal.gyr_g.as_slice()),
    ];
    for (name, vals) in parts {
        if let Some(&value) = vals.iter().find(|v| !v.is_finite()) {
            return Err(FormatError::NotFinite {
                what: "the calibration",
                name,
                value,
            });
        }
    }
    Ok(())
}

/// Write the event-driven ini. See the module doc for the layout and its precision loss.
///
/// With a non-zero `G`: [`FormatError::IniHasG`] unless `allow_g_line`, which adds the
/// `GYR_ACC_SENS` line. Nothing is written when an error is returned.
pub fn write_ini<W: Write>(
    mut w: W,
    cal: &Calibration,
    allow_g_line: bool,
) -> Result<(), FormatError> {
    let text = ini_text(cal, allow_g_line)?;
    w.write_all(text.as_bytes())
        .map_err(|source| FormatError::Write {
            what: "the event-driven ini",
            source,
        })
}

/// [`write_ini`] to a file.
pub fn save_ini(path: &Path, cal: &Calibration, allow_g_line: bool) -> Result<(), FormatError> {
    let text = ini_text(cal, allow_g_line)?;
    std::fs::write(path, text).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn ini_text(cal: &Calibration, allow_g_line: bool) -> Result<String, FormatError> {
    check_calibration_finite(cal)?;
    let has_g = cal.gyr_g != Matrix3::zeros();
    if has_g && !allow_g_line {
        return Err(FormatError::IniHasG);
    }
    let mut s = String::with_capacity(1024);
    for (prefix, p) in [("ACC", &cal.acc), ("GYR", &cal.gyr)] {
        push_ini_line(&mut s, &format!("{prefix}_BIAS"), p.bias.as_slice());
        push_ini_line(&mut s, &format!("{prefix}_GAIN"), p.scale.as_slice());
        push_ini_line(&mut s, &format!("{prefix}_SKEW"), rows(&p.t).as_flattened());
    }
    if has_g {
        push_ini_line(&mut s, "GYR_ACC_SENS", rows(&cal.gyr_g).as_flattened());
    }
    Ok(s)
}

fn push_ini_line(s: &mut String, key: &str, vals: &[f64]) {
    let cells: Vec<String> = vals.iter().map(|v| eight_decimals(*v)).collect();
    s.push_str(key);
    s.push_str(" (");
    s.push_str(&cells.join(" "));
    s.push_str(")\n");
}

/// `{:.8}` without the `-0.00000000` that tiny negative values would print.
fn eight_decimals(v: f64) -> String {
    let s = format!("{v:.8}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => s,
    }
}

impl Calibration {
    /// Load a calibration from the two IMU-TK parameter files (`<acc_file>.params`,
    /// `<gyr_file>.params`) that `imu-dumper calibrate` and imu_tk2 write.
    ///
    /// ```no_run
    /// use imu_dumper::calib::Calibration;
    /// use nalgebra::Vector3;
    /// # fn main() -> Result<(), imu_dumper::io::FormatError> {
    /// let cal = Calibration::load("acc.params".as_ref(), "gyr.params".as_ref())?;
    /// let a = cal.apply_acc(&Vector3::new(33108.0, 33329.0, 36429.0)); // m/s^2
    /// let w = cal.apply_gyr(&Vector3::new(32786.0, 32429.0, 32499.0), &a); // rad/s
    /// # let _ = w;
    /// # Ok(())
    /// # }
    /// ```
    pub fn load(acc_params: &Path, gyr_params: &Path) -> Result<Self, FormatError> {
        load_calibration(acc_params, gyr_params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::golden::assert_golden;

    /// Asymmetric everywhere: every off-diagonal entry differs, so writing columns instead of
    /// rows changes the file. (A real accelerometer `T` is upper triangular; the writer must not
    /// care.)
    fn fixture() -> Calibration {
        Calibration {
            acc: TriadParams {
                t: from_rows(&[
                    [1.0, -0.003359299033, -0.008906394743],
                    [0.0012, 1.0, -0.02133411939],
                    [-0.0045, 0.00067, 1.0],
                ]),
                scale: Vector3::new(0.002412784628, 0.002427122796, 0.002411680276),
                bias: Vector3::new(33124.18256, 33275.17943, 32364.41565),
            },
            gyr: TriadParams {
                t: from_rows(&[
                    [1.0, 0.005936340457, 0.001111009494],
                    [0.008088118406, 1.0, -0.05355686184],
                    [0.02530672142, -0.002551302866, 1.0],
                ]),
                scale: Vector3::new(0.0002092945259, 0.0002098985397, 0.0002094829842),
                bias: Vector3::new(32777.13994, 32459.80288, 32511.84746),
            },
            gyr_g: from_rows(&[
                [0.011, -0.012, 0.013],
                [-0.021, 0.022, -0.023],
                [0.031, -0.032, 0.0333],
            ]),
        }
    }

    fn acc_text(p: &TriadParams) -> String {
        let mut out = Vec::new();
        write_imutk_acc(&mut out, p).unwrap();
        String::from_utf8(out).unwrap()
    }

    fn gyr_text(p: &TriadParams, g: &Matrix3<f64>) -> String {
        let mut out = Vec::new();
        write_imutk_gyr(&mut out, p, g).unwrap();
        String::from_utf8(out).unwrap()
    }

    fn ini(cal: &Calibration, allow: bool) -> Result<String, FormatError> {
        let mut out = Vec::new();
        write_ini(&mut out, cal, allow)?;
        Ok(String::from_utf8(out).unwrap())
    }

    #[test]
    fn acc_params_match_golden_and_read_back() {
        let cal = fixture();
        let text = acc_text(&cal.acc);
        assert_golden("acc.params", &text);
        let (p, g) = read_imutk(&text, Path::new("acc.params")).unwrap();
        assert_eq!(p, cal.acc);
        assert_eq!(g, None);
    }

    #[test]
    fn gyr_params_match_golden_and_read_back() {
        let cal = fixture();
        let text = gyr_text(&cal.gyr, &cal.gyr_g);
        assert_golden("gyr.params", &text);
        let (p, g) = read_imutk(&text, Path::new("gyr.params")).unwrap();
        assert_eq!(p, cal.gyr);
        assert_eq!(g, Some(cal.gyr_g));
    }

    #[test]
    fn ini_matches_golden() {
        let mut cal = fixture();
        cal.gyr_g = Matrix3::zeros();
        assert_golden("calib.ini", &ini(&cal, false).unwrap());
        assert_eq!(
            ini(&cal, true).unwrap(),
            ini(&cal, false).unwrap(),
            "no G line for zero G"
        );
    }

    #[test]
    fn ini_with_g_needs_permission() {
        let cal = fixture();
        assert!(matches!(ini(&cal, false), Err(FormatError::IniHasG)));
        assert_golden("calib_g.ini", &ini(&cal, true).unwrap());
    }

    #[test]
    fn ini_values_have_eight_decimals_and_no_negative_zero() {
        assert_eq!(eight_decimals(-1e-12), "0.00000000");
        assert_eq!(eight_decimals(-0.0), "0.00000000");
        assert_eq!(eight_decimals(-0.003359299033), "-0.00335930");
        assert_eq!(eight_decimals(33124.18256), "33124.18256000");
    }

    #[test]
    fn files_the_writer_did_not_make_parse_too() {
        // Original IMU-TK output: Eigen's aligned columns, no G, extra blank lines at the end.
        let text = "         1 -0.00335930 -0.00890639\n\
                    \x20        0          1  -0.0213341\n\
                    \x20        0          0           1\n\
                    \n\
                    0.00241278          0          0\n\
                    \x20        0 0.00242712          0\n\
                    \x20        0          0 0.00241168\n\
                    \n\
                    33124.2\n\
                    33275.2\n\
                    32364.4\n\
                    \n\n\n";
        let (p, g) = read_imutk(text, Path::new("imu_tk.params")).unwrap();
        assert_eq!(g, None);
        assert_eq!(p.t[(0, 1)], -0.00335930, "row 0 column 1");
        assert_eq!(p.t[(1, 0)], 0.0);
        assert_eq!(p.scale, Vector3::new(0.00241278, 0.00242712, 0.00241168));
        assert_eq!(p.bias.z, 32364.4);
    }

    #[test]
    fn malformed_params_name_file_line_and_problem() {
        let good = gyr_text(&fixture().gyr, &fixture().gyr_g);
        let lines: Vec<&str> = good.lines().collect();
        let with = |i: usize, replacement: &str| {
            let mut l = lines.clone();
            l[i] = replacement;
            l.join("\n")
        };
        let cases: Vec<(String, &str)> = vec![
            (with(1, "0 1"), "f.params:2: expected the 2nd row of the misalignment matrix T with 3 numbers, found 2 values: `0 1`"),
            (with(0, "1 x 0"), "f.params:1: the 1st row of the misalignment matrix T: expected a number, found `x`"),
            (with(2, "0 0 1.1"), "f.params:3: the 3rd row of the misalignment matrix T has 1.1 on the diagonal"),
            (with(5, "1e-3 0 2e-4"), "f.params:6: the 2nd row of the scale matrix K has a non-zero off-diagonal entry"),
            (with(8, "1 2 3"), "f.params:9: expected the 1st bias value with 1 number, found 3 values"),
            (with(10, "NaN"), "f.params:11: the 3rd bias value: expected a finite number, found `NaN`"),
            (lines[..7].join("\n"), "f.params:7: the file ends where the 1st bias value was expected"),
            (lines[..14].join("\n"), "f.params:14: the file ends where the 3rd row of the acceleration sensitivity G was expected"),
            (format!("{good}\n1 2 3\n"), "f.params:18: unexpected `1 2 3` after the last row of G"),
            (String::new(), "f.params:1: the file ends where the 1st row of the misalignment matrix T was expected"),
        ];
        for (text, want) in cases {
            let e = read_imutk(&text, Path::new("f.params"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(want), "\nwant {want}\ngot  {e}");
        }
    }

    #[test]
    fn load_and_save_round_trip_through_files() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g) = (dir.path().join("acc.params"), dir.path().join("gyr.params"));
        let cal = fixture();
        save_calibration(&a, &g, &cal).unwrap();
        assert_eq!(load_calibration(&a, &g).unwrap(), cal);
        // A gyroscope file without G loads with G = 0.
        std::fs::write(&g, acc_text(&cal.gyr)).unwrap();
        assert_eq!(load_calibration(&a, &g).unwrap().gyr_g, Matrix3::zeros());
        let e = load_calibration(&dir.path().join("missing"), &g).unwrap_err();
        assert!(matches!(e, FormatError::Io { .. }), "{e}");
    }

    #[test]
    fn non_finite_parameters_are_refused() {
        let mut cal = fixture();
        cal.gyr.scale.y = f64::NAN;
        assert!(write_imutk_acc(Vec::new(), &cal.gyr).is_err());
        assert!(matches!(
            ini(&cal, true),
            Err(FormatError::NotFinite { .. })
        ));
    }

    #[test]
    fn params_path_appends_the_suffix() {
        assert_eq!(
            params_path(Path::new("/d/xsens_acc.mat"), "calib.txt"),
            PathBuf::from("/d/xsens_acc.mat.calib.txt")
        );
    }
}
