//! [`GeorefConfig`] (`[georef]` of a config file, printed by `fruitcloud params`) and the named
//! presets. Defaults are the thesis values (METHODS §1.2): 15-sample smoothing, the H1 lever arm,
//! the reference filters, per-point interpolation (the papers' improvement over the reference
//! code's eighth-of-a-frame steps) and a constant attitude from the direction of travel.

use crate::error::{Error, Result};
use crate::filter::SensorFilters;
use crate::gnss::GnssConfig;
use crate::mount::{LEVER_ARM_GRAP_SAMPLE_M, LEVER_ARM_H1_M, LEVER_ARM_H2_M};
use crate::split::SplitConfig;
use serde::{Deserialize, Serialize};

/// When the antenna position is looked up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Interpolation {
    /// At each point's own time.
    #[default]
    Point,
    /// Once per chunk of a frame (`chunks_per_frame` chunks of the filtered points of each
    /// `scan_id`, at the time of the chunk's middle point): the reference code's
    /// `pos_per_frame = 8`.
    Chunk,
}

/// How the platform attitude (yaw θ, pitch φ) is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Orientation {
    /// One attitude for the pass from the smoothed positions at the ends of the LiDAR span
    /// (the reference code, for straight passes).
    #[default]
    Constant,
    /// An attitude per track interval from the smoothed track's direction over
    /// `segment_length_m` around it (curved passes); stretches without that much travel take
    /// the constant attitude.
    Segment,
}

/// Georeferencing parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeorefConfig {
    /// How to read the GNSS track.
    pub gnss: GnssConfig,
    /// Added to the LiDAR times to look up the track: t_gnss = t_lidar + offset [s].
    pub time_offset_s: f64,
    /// Moving-average window of the GNSS positions [samples]; 0 or 1 = none.
    pub smooth: usize,
    /// Antenna position per point or per chunk of a frame.
    pub interpolation: Interpolation,
    /// Chunks per frame for [`Interpolation::Chunk`].
    pub chunks_per_frame: usize,
    /// Constant or per-segment attitude.
    pub orientation: Orientation,
    /// Travel over which a per-segment heading is measured [m].
    pub segment_length_m: f64,
    /// Lever arm τ, the antenna in the sensor frame [m] (see [`crate::mount`]).
    pub lever_arm_m: [f64; 3],
    /// Sensor-frame filters.
    pub filters: SensorFilters,
    /// Longest interval between GNSS samples to interpolate across [s]; points in longer gaps are
    /// dropped and counted. ≤ 0 disables.
    pub max_gap_s: f64,
    /// Pass id written in the `pass_id` column (none: the input's column is kept as is).
    pub pass_id: Option<u16>,
    /// Points per block when streaming a capture.
    pub stream_chunk_points: usize,
    /// Tree splitting.
    pub split: SplitConfig,
}

impl Default for GeorefConfig {
    fn default() -> Self {
        GeorefConfig {
            gnss: GnssConfig::default(),
            time_offset_s: 0.0,
            smooth: 15,
            interpolation: Interpolation::Point,
            chunks_per_frame: 8,
            orientation: Orientation::Constant,
            segment_length_m: 2.0,
            lever_arm_m: LEVER_ARM_H1_M,
            filters: SensorFilters::reference(),
            max_gap_s: 1.0,
            pass_id: None,
            stream_chunk_points: 1 << 18,
            split: SplitConfig::default(),
        }
    }
}

/// Names of the presets.
pub const PRESETS: &[&str] = &["grap-mtls", "h1", "h2"];

impl GeorefConfig {
    /// Applies a named preset over `self`:
    /// - `grap-mtls`: the reference code's sample capture — τ = (0, 0.3, 0.06) m, smoothing 15,
    ///   reference filters, constant attitude, UTM zone 31N;
    /// - `h1` / `h2`: the thesis sensor heights' lever arms.
    pub fn apply_preset(&mut self, name: &str) -> Result<()> {
        match name.to_ascii_lowercase().as_str() {
            "grap-mtls" | "grap" => {
                self.lever_arm_m = LEVER_ARM_GRAP_SAMPLE_M;
                self.smooth = 15;
                self.filters = SensorFilters::reference();
                self.orientation = Orientation::Constant;
                self.chunks_per_frame = 8;
                if self.gnss.utm_zone.is_none() {
                    self.gnss.utm_zone = Some("31N".into());
                }
            }
            "h1" => self.lever_arm_m = LEVER_ARM_H1_M,
            "h2" => self.lever_arm_m = LEVER_ARM_H2_M,
            other => {
                return Err(Error::Config(format!(
                    "unknown preset {other:?}; presets: {}",
                    PRESETS.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// A preset over the defaults.
    pub fn preset(name: &str) -> Result<GeorefConfig> {
        let mut c = GeorefConfig::default();
        c.apply_preset(name)?;
        Ok(c)
    }

    /// Checks the values' domains.
    pub fn validate(&self) -> Result<()> {
        if !self.time_offset_s.is_finite() {
            return Err(Error::Config("time_offset_s must be finite".into()));
        }
        if self.chunks_per_frame == 0 {
            return Err(Error::Config("chunks_per_frame must be ≥ 1".into()));
        }
        if !(self.segment_length_m > 0.0) {
            return Err(Error::Config("segment_length_m must be > 0".into()));
        }
        if self.lever_arm_m.iter().any(|v| !v.is_finite()) {
            return Err(Error::Config("lever_arm_m must be finite".into()));
        }
        if self.stream_chunk_points == 0 {
            return Err(Error::Config("stream_chunk_points must be ≥ 1".into()));
        }
        if self.split.sample_points == 0 {
            return Err(Error::Config("split.sample_points must be ≥ 1".into()));
        }
        if let Some([lo, hi]) = self.filters.range_m
            && !(lo >= 0.0 && hi > lo)
        {
            return Err(Error::Config(format!(
                "filters.range_m [{lo}, {hi}]: expected 0 ≤ min < max"
            )));
        }
        Ok(())
    }
}
