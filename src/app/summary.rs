//! What a calibration prints on the terminal: its warnings, one line per kind, and the summary
//! of the fitted parameters. `calibrate` and `record` (and `demo`) print the same.

use imu_dumper::calib;

/// The calibration's warnings, one line per kind (the JSON report keeps every one).
pub fn print_warnings(outcome: &calib::Outcome) {
    let pose_changes = outcome.report.gyroscope.n_pose_pairs;
    for line in calib::warning::summarize(&outcome.warnings, pose_changes) {
        tracing::warn!("{line}");
    }
}

/// The fitted parameters of both sensors and the figures of the fit, on stdout.
pub fn print_summary(r: &calib::Report) {
    let a = &r.accelerometer;
    let g = &r.gyroscope;
    println!(
        "accelerometer: multiplier {}, {} static intervals, residual RMS {:.5} m/s^2, {} after {} iterations",
        a.threshold_multiplier, a.n_intervals, a.residual_rms_mps2, a.solve.termination, a.solve.iterations
    );
    print_triad(&a.params);
    println!(
        "gyroscope: {} pose changes, residual RMS {:.5}, bias from {}, {} after {} iterations",
        g.n_pose_pairs, g.residual_rms, g.bias_source, g.solve.termination, g.solve.iterations
    );
    print_triad(&g.params);
    println!(
        "coverage of gravity directions (eigenvalues, uniform 0.333): {:.3} {:.3} {:.3}",
        r.quality.coverage_eigenvalues[0],
        r.quality.coverage_eigenvalues[1],
        r.quality.coverage_eigenvalues[2]
    );
}

fn print_triad(p: &calib::model::TriadParamsJson) {
    for row in &p.misalignment_rows {
        println!("  T  {:>14.9} {:>14.9} {:>14.9}", row[0], row[1], row[2]);
    }
    println!(
        "  K  {:>14.9e} {:>14.9e} {:>14.9e}",
        p.scale[0], p.scale[1], p.scale[2]
    );
    println!(
        "  b  {:>14.6} {:>14.6} {:>14.6}",
        p.bias_counts[0], p.bias_counts[1], p.bias_counts[2]
    );
}
