//! Sample types shared by the recorder, the file formats and the calibration.
//!
//! A [`Recording`] is the calibration's input: accelerometer and gyroscope samples matched by
//! timestamp, sorted by strictly increasing time, in raw sensor units. Units are in the names.

use nalgebra::Vector3;

/// One matched IMU sample in raw sensor units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Seconds since the first sample of the recording.
    pub t_s: f64,
    pub acc_raw: Vector3<f64>,
    pub gyr_raw: Vector3<f64>,
}

/// A recording in structure-of-arrays form: `t_s`, `acc_raw` and `gyr_raw` have the same length
/// and `t_s` increases strictly.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    pub t_s: Vec<f64>,
    pub acc_raw: Vec<Vector3<f64>>,
    pub gyr_raw: Vec<Vector3<f64>>,
}

impl Recording {
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t_s: Vec::with_capacity(n),
            acc_raw: Vec::with_capacity(n),
            gyr_raw: Vec::with_capacity(n),
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    pub fn push(&mut self, s: Sample) {
        self.t_s.push(s.t_s);
        self.acc_raw.push(s.acc_raw);
        self.gyr_raw.push(s.gyr_raw);
    }

    /// A copy of the first `n` samples (all of them when there are fewer).
    pub fn prefix(&self, n: usize) -> Recording {
        let n = n.min(self.len());
        Recording {
            t_s: self.t_s[..n].to_vec(),
            acc_raw: self.acc_raw[..n].to_vec(),
            gyr_raw: self.gyr_raw[..n].to_vec(),
        }
    }

    pub fn get(&self, i: usize) -> Sample {
        Sample {
            t_s: self.t_s[i],
            acc_raw: self.acc_raw[i],
            gyr_raw: self.gyr_raw[i],
        }
    }

    /// Duration from the first to the last sample, seconds.
    pub fn duration_s(&self) -> f64 {
        match (self.t_s.first(), self.t_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Median sample period in seconds (robust against gaps and jitter); `None` below 2 samples.
    pub fn median_period_s(&self) -> Option<f64> {
        if self.t_s.len() < 2 {
            return None;
        }
        let mut dts: Vec<f64> = self.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        let mid = dts.len() / 2;
        let (_, m, _) = dts.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        Some(*m)
    }
}

/// Magnetometer readings in raw units at their own rate, on the time origin of the
/// [`Recording`] they were recorded with (a magnetometer usually runs slower than the
/// accelerometer, so its samples are not paired). `t_s` increases strictly.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MagRecording {
    pub t_s: Vec<f64>,
    pub mag_raw: Vec<Vector3<f64>>,
}

impl MagRecording {
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    pub fn push(&mut self, t_s: f64, mag_raw: Vector3<f64>) {
        self.t_s.push(t_s);
        self.mag_raw.push(mag_raw);
    }

    /// The index range of the samples with `from_s <= t < to_s`.
    pub fn range(&self, from_s: f64, to_s: f64) -> std::ops::Range<usize> {
        let a = self.t_s.partition_point(|t| *t < from_s);
        let b = self.t_s.partition_point(|t| *t < to_s);
        a..b.max(a)
    }

    /// The readings up to and including `t_end_s`.
    pub fn up_to(&self, t_end_s: f64) -> Self {
        let n = self.t_s.partition_point(|t| *t <= t_end_s);
        Self {
            t_s: self.t_s[..n].to_vec(),
            mag_raw: self.mag_raw[..n].to_vec(),
        }
    }
}
