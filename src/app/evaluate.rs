//! The `evaluate` command: load calibrations and test recordings (two files or one file with
//! both sensors each), run the experiment matrix
//! (`imu_dumper::eval::matrix`), and write the table, CSV, JSON and plots.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use imu_dumper::calib::model::{Calibration, TriadParamsJson};
use imu_dumper::eval::closed_loop::{Baseline, EvalOptions};
use imu_dumper::eval::matrix::{self, Candidate, Row, UNCALIBRATED};
use imu_dumper::eval::BiasPolicy;
use imu_dumper::io::bag::BagOptions;
use imu_dumper::io::dumper::TableOptions;
use imu_dumper::io::{input, params};
use imu_dumper::plot::{self, BoxGroup, BoxSeries, HistPanel};
use imu_dumper::sample::Recording;

use super::args::EvaluateArgs;
use super::errors::InvalidOption;
use super::heading;
use super::inputs::{self, Source};

/// Short, unique names for a list of acc files: the parent folders when every file has the same
/// name (`trial03/acc.txt` -> `trial03`), else the file stems (of the name without `.gz`) when
/// they differ, else the whole paths.
fn labels(accs: &[&Path]) -> Vec<String> {
    let unique = |v: &Vec<String>| v.iter().collect::<BTreeSet<_>>().len() == v.len();
    let stems: Vec<String> = accs
        .iter()
        .map(|p| {
            // `acc.txt.gz` is labelled as `acc.txt` would be.
            input::without_gz(p)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    let same_name = stems.iter().all(|s| *s == stems[0]);
    if unique(&stems) && !same_name {
        return stems;
    }
    let parents: Vec<String> = accs
        .iter()
        .map(|p| {
            p.parent()
                .and_then(|d| d.file_name())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    if unique(&parents) && parents.iter().all(|p| !p.is_empty()) {
        return parents;
    }
    if unique(&stems) {
        return stems;
    }
    accs.iter().map(|p| p.display().to_string()).collect()
}

fn pairs(v: &[PathBuf]) -> Vec<(&Path, &Path)> {
    v.chunks_exact(2)
        .map(|c| (c[0].as_path(), c[1].as_path()))
        .collect()
}

/// The recordings of `--calib`/`--test` (file pairs), then of `--calib-imu`/`--test-imu` (one
/// file each), then of `--calib-bag`/`--test-bag`.
fn sources<'a>(
    pairs_of: &'a [PathBuf],
    ones: &'a [PathBuf],
    bags: &'a [PathBuf],
    table: &TableOptions,
    bag: &BagOptions,
) -> Vec<Source<'a>> {
    pairs(pairs_of)
        .into_iter()
        .map(|(a, g)| Source::Pair(a, g))
        .chain(ones.iter().map(|f| Source::One(f, table.clone())))
        .chain(bags.iter().map(|f| Source::Bag(f, bag.clone())))
        .collect()
}

fn load_recordings(files: &[Source<'_>]) -> Result<Vec<(String, Recording)>> {
    let names = labels(&files.iter().map(|s| s.main()).collect::<Vec<_>>());
    let recs = inputs::read_all(files)?;
    Ok(names.into_iter().zip(recs).collect())
}

pub fn evaluate(a: &EvaluateArgs) -> Result<()> {
    let t0 = Instant::now();
    if a.params.is_empty() && a.calib.is_empty() && a.calib_imu.is_empty() && a.calib_bag.is_empty()
    {
        tracing::info!("no --params or --calib: scoring the uncalibrated baseline only");
    }
    let bad = |m: String| anyhow::Error::new(InvalidOption(m));
    for (name, v) in [("--beta", a.beta), ("--g", a.g)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!(
                "{name}: expected a finite value >= 0, got {v}"
            )));
        }
    }
    if !(a.discard.is_finite() && a.discard >= 0.0 && a.still.is_finite() && a.still > 0.0) {
        return Err(bad("--discard must be >= 0 and --still > 0 seconds".into()));
    }
    // A bag's values are SI: its baseline is the values as they are, unless told otherwise.
    let si = a.test.is_empty() && a.test_imu.is_empty() && !a.test_bag.is_empty();
    let acc_counts_per_g = a
        .baseline_acc_counts_per_g
        .unwrap_or(if si { a.g } else { 16384.0 });
    let gyr_full_scale_dps =
        a.baseline_gyr_full_scale_dps
            .unwrap_or(if si { 32768f64.to_degrees() } else { 250.0 });
    for (name, v) in [
        ("--baseline-acc-counts-per-g", acc_counts_per_g),
        ("--baseline-gyr-full-scale-dps", gyr_full_scale_dps),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(format!("{name}: expected a finite value > 0, got {v}")));
        }
    }
    let opts = EvalOptions {
        beta: a.beta,
        g_mag: a.g,
        discard_s: a.discard,
        still_s: a.still,
    };
    let baseline = Baseline {
        acc_scale: a.g / acc_counts_per_g,
        gyr_scale: gyr_full_scale_dps.to_radians() / 32768.0,
        acc_offset: a.baseline_acc_offset,
    };

    let one_file = inputs::table_options(&a.table)?;
    if a.calib_bag.is_empty() && a.test_bag.is_empty() {
        inputs::no_bag_options(&a.bag_args)?;
    }
    let bag = inputs::bag_options(&a.bag_args);
    let tests = load_recordings(&sources(&a.test, &a.test_imu, &a.test_bag, &one_file, &bag))?;
    let mut candidates: Vec<Candidate> = Vec::new();
    let given = pairs(&a.params);
    let given_names = labels(&given.iter().map(|(a, _)| *a).collect::<Vec<_>>());
    if a.mag_params.len() > given.len() {
        return Err(bad(format!(
            "{} --mag-params for {} --params calibrations: give one for each of the first, in order",
            a.mag_params.len(),
            given.len()
        )));
    }
    let mut with_mag = Vec::new();
    for (i, ((acc, gyr), name)) in given.iter().zip(given_names).enumerate() {
        let cal = params::load_calibration(acc, gyr)
            .with_context(|| format!("reading {} and {}", acc.display(), gyr.display()))?;
        if let Some(m) = a.mag_params.get(i) {
            with_mag.push((name.clone(), cal, m.clone()));
        }
        candidates.push(Candidate {
            trial: name,
            option_set: "given".into(),
            calibration: Ok(cal),
        });
    }
    if !a.calib.is_empty() || !a.calib_imu.is_empty() || !a.calib_bag.is_empty() {
        let base = a.calib_options.to_options();
        base.validate()
            .map_err(|e| anyhow::anyhow!("calibration options: {e}"))?;
        let mut sets = Vec::new();
        for name in &a.option_sets {
            let o = matrix::option_set(&base, name).ok_or_else(|| {
                bad(format!(
                    "--option-sets: unknown set `{name}`: expected base or a +-joined list of opt_gyr_b, acc_use_means, use_gyr_G"
                ))
            })?;
            sets.push((name.clone(), o));
        }
        let recs = load_recordings(&sources(
            &a.calib,
            &a.calib_imu,
            &a.calib_bag,
            &one_file,
            &bag,
        ))?;
        let t_cal = Instant::now();
        let cands = matrix::calibrate_all(&recs, &sets);
        tracing::info!(
            "{} calibrations in {:.2} s",
            cands.len(),
            t_cal.elapsed().as_secs_f64()
        );
        for c in &cands {
            if let Err(e) = &c.calibration {
                tracing::warn!("{} / {}: calibration failed: {e}", c.trial, c.option_set);
            }
        }
        candidates.extend(cands);
    }
    let t_run = Instant::now();
    let rows = matrix::run(&candidates, &tests, &baseline, &opts);
    tracing::info!(
        "{} scores ({} calibrations + baseline x {} tests x 2 bias policies) in {:.2} s, {:.2} s in all",
        rows.len(),
        candidates.iter().filter(|c| c.calibration.is_ok()).count(),
        tests.len(),
        t_run.elapsed().as_secs_f64(),
        t0.elapsed().as_secs_f64()
    );

    print!("{}", table(&rows));
    let mag_rows = heading::score(&tests, &a.test_mag, &with_mag, &baseline, &opts)?;
    if !mag_rows.is_empty() {
        print!("{}", heading::table(&mag_rows, a.discard));
    }
    if let Some(p) = &a.csv {
        write(p, csv(&rows).as_bytes())?;
    }
    if let Some(p) = &a.json {
        let doc = serde_json::json!({
            "settings": opts,
            "baseline": baseline,
            "calibrations": candidates.iter().map(|c| match &c.calibration {
                Ok(cal) => serde_json::json!({
                    "trial": c.trial, "option_set": c.option_set,
                    "acc": TriadParamsJson::from(&cal.acc), "gyr": TriadParamsJson::from(&cal.gyr),
                    "gyr_g_rows": imu_dumper::calib::model::rows(&cal.gyr_g),
                }),
                Err(e) => serde_json::json!({"trial": c.trial, "option_set": c.option_set, "error": e}),
            }).collect::<Vec<_>>(),
            "rows": rows,
            "magnetometer": mag_rows,
        });
        let text = serde_json::to_string_pretty(&doc).context("encoding the JSON")?;
        write(p, text.as_bytes())?;
    }
    if let Some(dir) = &a.plots {
        fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (policy, suffix) in [
            (BiasPolicy::Calibration, "calibration_bias"),
            (BiasPolicy::TestInitialStill, "test_bias"),
        ] {
            write(
                &dir.join(format!("errors_by_trial_{suffix}.svg")),
                by_trial_svg(&rows, policy).as_bytes(),
            )?;
            write(
                &dir.join(format!("errors_by_option_set_{suffix}.svg")),
                by_option_set_svg(&rows, policy).as_bytes(),
            )?;
        }
        write(
            &dir.join("parameters.svg"),
            parameters_svg(&candidates).as_bytes(),
        )?;
    }
    Ok(())
}

fn write(p: &Path, bytes: &[u8]) -> Result<()> {
    fs::write(p, bytes).with_context(|| format!("writing {}", p.display()))
}

fn policy_name(p: BiasPolicy) -> &'static str {
    match p {
        BiasPolicy::Calibration => "calibration",
        BiasPolicy::TestInitialStill => "test_initial_still",
    }
}

/// Option sets in order of first appearance, the baseline first.
fn option_sets(rows: &[Row]) -> Vec<String> {
    let mut v: Vec<String> = vec![UNCALIBRATED.into()];
    for r in rows {
        if !v.contains(&r.option_set) {
            v.push(r.option_set.clone());
        }
    }
    v
}

fn trials(rows: &[Row]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in rows.iter().filter(|r| r.option_set != UNCALIBRATED) {
        if !v.contains(&r.trial) {
            v.push(r.trial.clone());
        }
    }
    v
}

fn select<'a>(
    rows: &'a [Row],
    policy: BiasPolicy,
    pred: impl Fn(&Row) -> bool + 'a,
) -> impl Iterator<Item = &'a Row> + 'a {
    rows.iter()
        .filter(move |r| r.bias_policy == policy && pred(r))
}

/// Per (option set, trial): medians and maxima over the tests, under both bias policies.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<26} {:<16} {:>5} | {:>10} {:>10} {:>10} | {:>10} {:>10} {:>10}",
        "option set",
        "trial",
        "tests",
        "orient.",
        "orient.",
        "velocity",
        "orient.",
        "orient.",
        "velocity"
    );
    let _ = writeln!(
        s,
        "{:<26} {:<16} {:>5} | {:>10} {:>10} {:>10} | {:>10} {:>10} {:>10}",
        "", "", "", "med [deg]", "max [deg]", "med [m/s]", "med [deg]", "max [deg]", "med [m/s]"
    );
    let _ = writeln!(
        s,
        "{:<26} {:<16} {:>5} | {:^32} | {:^32}",
        "", "", "", "calibration's gyro bias", "bias from the test's start"
    );
    for set in option_sets(rows) {
        let ts = if set == UNCALIBRATED {
            vec!["-".to_owned()]
        } else {
            trials(rows)
        };
        for trial in ts {
            let pick = |p| {
                let v: Vec<&Row> =
                    select(rows, p, |r| r.option_set == set && r.trial == trial).collect();
                let o = matrix::median(v.iter().map(|r| r.orientation_error_deg));
                let omax = v
                    .iter()
                    .map(|r| r.orientation_error_deg)
                    .fold(f64::NAN, f64::max);
                let vel = matrix::median(v.iter().map(|r| r.velocity_error_mps));
                (v.len(), o, omax, vel)
            };
            let (n, o1, m1, v1) = pick(BiasPolicy::Calibration);
            let (_, o2, m2, v2) = pick(BiasPolicy::TestInitialStill);
            if n == 0 {
                continue;
            }
            let _ = writeln!(
                s,
                "{set:<26} {trial:<16} {n:>5} | {o1:>10.3} {m1:>10.3} {v1:>10.3} | {o2:>10.3} {m2:>10.3} {v2:>10.3}"
            );
        }
    }
    s
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "trial,option_set,test,bias_policy,orientation_error_deg,velocity_error_mps\n",
    );
    let field = |v: &str| {
        if v.contains([',', '"', '\n']) {
            format!("\"{}\"", v.replace('"', "\"\""))
        } else {
            v.to_owned()
        }
    };
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            field(&r.trial),
            field(&r.option_set),
            field(&r.test),
            policy_name(r.bias_policy),
            r.orientation_error_deg,
            r.velocity_error_mps
        );
    }
    s
}

fn policy_title(p: BiasPolicy) -> &'static str {
    match p {
        BiasPolicy::Calibration => "gyroscope bias from the calibration",
        BiasPolicy::TestInitialStill => "gyroscope bias from each test's initial still period",
    }
}

/// The report's Figure 3: one group per calibration trial, a box per option set.
fn by_trial_svg(rows: &[Row], policy: BiasPolicy) -> String {
    let sets = option_sets(rows);
    let groups = |metric: fn(&Row) -> f64| -> Vec<BoxGroup> {
        let mut g = vec![BoxGroup {
            label: UNCALIBRATED.into(),
            series: vec![BoxSeries {
                name: UNCALIBRATED.into(),
                values: select(rows, policy, |r| r.option_set == UNCALIBRATED)
                    .map(metric)
                    .collect(),
            }],
        }];
        for trial in trials(rows) {
            g.push(BoxGroup {
                label: trial.clone(),
                series: sets
                    .iter()
                    .filter(|s| *s != UNCALIBRATED)
                    .map(|set| BoxSeries {
                        name: set.clone(),
                        values: select(rows, policy, |r| &r.option_set == set && r.trial == trial)
                            .map(metric)
                            .collect(),
                    })
                    .collect(),
            });
        }
        g
    };
    error_panels("Errors per calibration trial", policy, groups)
}

/// The report's Figure 4: one box per option set, over all trials and tests.
fn by_option_set_svg(rows: &[Row], policy: BiasPolicy) -> String {
    let sets = option_sets(rows);
    let groups = |metric: fn(&Row) -> f64| -> Vec<BoxGroup> {
        sets.iter()
            .map(|set| BoxGroup {
                label: set.clone(),
                series: vec![BoxSeries {
                    name: set.clone(),
                    values: select(rows, policy, |r| &r.option_set == set)
                        .map(metric)
                        .collect(),
                }],
            })
            .collect()
    };
    error_panels("Errors per option set", policy, groups)
}

/// Orientation error above velocity error, log axes (the baseline is often 10-100x worse).
fn error_panels(
    title: &str,
    policy: BiasPolicy,
    groups: impl Fn(fn(&Row) -> f64) -> Vec<BoxGroup>,
) -> String {
    plot::box_panels_svg(
        &format!("{title} ({})", policy_title(policy)),
        &[
            (
                "orientation error [deg]".into(),
                groups(|r| r.orientation_error_deg),
                true,
            ),
            (
                "velocity error [m/s]".into(),
                groups(|r| r.velocity_error_mps),
                true,
            ),
        ],
    )
}

/// The dispersion of every parameter across trials, per option set (imu_tk2's
/// `plotAllCalibParams`).
fn parameters_svg(candidates: &[Candidate]) -> String {
    let mut sets: Vec<String> = Vec::new();
    for c in candidates {
        if !sets.contains(&c.option_set) {
            sets.push(c.option_set.clone());
        }
    }
    type Get = Box<dyn Fn(&Calibration) -> f64>;
    let axes = ["x", "y", "z"];
    let mut entries: Vec<(String, &str, Get)> = Vec::new();
    for (triad, unit_s) in [("acc", "m/s^2 per count"), ("gyr", "rad/s per count")] {
        for (i, ax) in axes.iter().enumerate() {
            let t = triad == "acc";
            entries.push((
                format!("{triad} scale {ax}"),
                unit_s,
                Box::new(move |c: &Calibration| if t { c.acc.scale[i] } else { c.gyr.scale[i] }),
            ));
        }
        for r in 0..3 {
            for col in 0..3 {
                // The accelerometer's T is upper triangular: its lower entries are zero by model.
                if r == col || (triad == "acc" && r > col) {
                    continue;
                }
                let t = triad == "acc";
                entries.push((
                    format!("{triad} misalignment T[{r}][{col}]"),
                    "",
                    Box::new(move |c: &Calibration| {
                        if t {
                            c.acc.t[(r, col)]
                        } else {
                            c.gyr.t[(r, col)]
                        }
                    }),
                ));
            }
        }
        for (i, ax) in axes.iter().enumerate() {
            let t = triad == "acc";
            entries.push((
                format!("{triad} bias {ax}"),
                "counts",
                Box::new(move |c: &Calibration| if t { c.acc.bias[i] } else { c.gyr.bias[i] }),
            ));
        }
    }
    let panels: Vec<HistPanel> = entries
        .iter()
        .map(|(title, unit, get)| HistPanel {
            title: title.clone(),
            unit: (*unit).to_owned(),
            series: sets
                .iter()
                .map(|set| {
                    (
                        set.clone(),
                        candidates
                            .iter()
                            .filter(|c| &c.option_set == set)
                            .filter_map(|c| c.calibration.as_ref().ok().map(get))
                            .collect(),
                    )
                })
                .collect(),
        })
        .collect();
    plot::histograms_svg("Calibration parameters across trials", &panels, 4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_short_and_unique() {
        let p = |s: &str| PathBuf::from(s);
        let a = [p("d/t1_acc.txt"), p("d/t2_acc.txt")];
        assert_eq!(
            labels(&a.iter().map(|x| x.as_path()).collect::<Vec<_>>()),
            ["t1_acc", "t2_acc"]
        );
        let b = [p("trial01/acc.txt"), p("trial02/acc.txt")];
        assert_eq!(
            labels(&b.iter().map(|x| x.as_path()).collect::<Vec<_>>()),
            ["trial01", "trial02"]
        );
        let one = [p("runs/trial07/acc.txt")];
        assert_eq!(
            labels(&one.iter().map(|x| x.as_path()).collect::<Vec<_>>()),
            ["trial07"]
        );
        let c = [p("x/a/acc.txt"), p("y/a/acc.txt")];
        assert_eq!(
            labels(&c.iter().map(|x| x.as_path()).collect::<Vec<_>>()),
            ["x/a/acc.txt", "y/a/acc.txt"]
        );
    }

    #[test]
    fn csv_quotes_fields_that_need_it() {
        let rows = vec![Row {
            trial: "a,b".into(),
            option_set: "base".into(),
            test: "t\"1".into(),
            bias_policy: BiasPolicy::TestInitialStill,
            orientation_error_deg: 0.5,
            velocity_error_mps: 0.25,
        }];
        let s = csv(&rows);
        assert_eq!(
            s.lines().nth(1),
            Some("\"a,b\",base,\"t\"\"1\",test_initial_still,0.5,0.25")
        );
    }
}
