//! Honest uncertainties of the calibration (placeholder, filled in below).
