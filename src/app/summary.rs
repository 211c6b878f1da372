//! What a calibration prints on the terminal: its warnings, one line per kind, and the summary
//! of the fitted parameters (`imu_dumper::session::summary` words them). `calibrate` and
//! `record` (and `demo`) print the same.

use imu_dumper::calib;
use imu_dumper::session::summary;

/// The calibration's warnings, one line per kind (the JSON report keeps every one).
pub fn print_warnings(outcome: &calib::Outcome) {
    for line in summary::warning_lines(outcome) {
        tracing::warn!("{line}");
    }
}

/// The fitted parameters of both sensors and the figures of the fit, on stdout.
pub fn print_summary(r: &calib::Report) {
    for line in summary::calibration_lines(r) {
        println!("{line}");
    }
}
