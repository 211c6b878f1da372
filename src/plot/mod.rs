//! SVG plots, written by hand (no plotting crate): self-contained documents that any browser
//! shows and that can be inlined in an HTML report.
//!
//! - [`acc_norm_svg`] (in `acc_norm`): the calibrated accelerometer norm over time, written by
//!   `calibrate --plot`.
//! - [`box_plot_svg`], [`box_panels_svg`] (in `boxplot`): Tukey box plots of an evaluation's
//!   errors, grouped (one x label per data set, one box per option set), like Figures 3 and 4 of
//!   the imu_tk2 report. [`box_stats`] computes the statistics.
//! - [`histograms_svg`] (in `histogram`): a grid of small histograms of calibration parameters,
//!   one panel per parameter, one overlaid series per option set, like imu_tk2's
//!   `plotAllCalibParams`. [`histogram_bins`] chooses the bins.
//!
//! Invariants, for every plot and any input (NaN, infinities, empty slices, odd text):
//! - the output is well-formed XML and user text is escaped; no number is written as `NaN` or
//!   `inf` (pixel coordinates pass through `coord`, numbers shown go through formatters that
//!   only see finite values);
//! - nothing here panics on data; values that cannot be drawn are left out (the box plots and
//!   histograms count them in a note);
//! - series are coloured by name (`SeriesColours`): the same name gets the same colour in every
//!   group and panel of one plot, in the order names first appear in the input, and a series
//!   named "uncalibrated" is always black (the reference every option set is compared with).
//!
//! The box plots and histograms start with `<svg` (no XML declaration) so that a report can
//! inline them in HTML as they are; `acc_norm_svg` keeps its declaration (its output is pinned by
//! a golden file).
//!
//! [`Axes`] and [`nice_ticks`] are the reusable parts: a data-to-pixel mapping and "nice" tick
//! values (1, 2 or 5 times a power of ten).

mod acc_norm;
mod allan;
mod axes;
mod boxplot;
mod histogram;
mod svg;
#[cfg(test)]
mod test_util;

pub use acc_norm::{acc_norm_svg, decimate_min_max, MAX_DRAWN_POINTS};
pub use allan::{allan_svg, AllanPanel};
pub use axes::{format_tick, nice_ticks, Axes, Rect};
pub use boxplot::{box_panels_svg, box_plot_svg, box_stats, BoxGroup, BoxSeries, BoxStats};
pub use histogram::{histogram_bins, histograms_svg, HistPanel};
pub use svg::xml_escape;
