//! The `fruitcloud decode` CSV layout, streamed scan by scan:
//! `x,y,z,intensity,laser_id,azimuth_deg,distance_m,time_us,return_type,frame`.
//!
//! `x,y,z` sensor frame (VeloView axes) [m], shortest round-trip f32; `intensity` the reflectivity
//! byte; `laser_id` the firing index within the sequence; `azimuth_deg` the firing azimuth [°]
//! (4 decimals); `distance_m` the range (3 decimals: exact for 2 and 4 mm units); `time_us` µs past
//! the top of the UTC hour of the first packet (3 decimals); `return_type` 1 strongest, 2 last,
//! 3 both; `frame` the rotation index.

use crate::columns::PointColumns;
use crate::packet::Point;
use std::io::Write;

/// The header row.
pub const CSV_HEADER: &str =
    "x,y,z,intensity,laser_id,azimuth_deg,distance_m,time_us,return_type,frame";

/// Writes the header row.
pub fn write_header(w: &mut dyn Write) -> std::io::Result<()> {
    writeln!(w, "{CSV_HEADER}")
}

/// Writes one row per point.
pub fn write_points(w: &mut dyn Write, points: &[Point]) -> std::io::Result<()> {
    for p in points {
        write_row(w, p)?;
    }
    Ok(())
}

/// Writes one row per point of `columns` (the same text as [`write_points`]).
pub fn write_columns(w: &mut dyn Write, columns: &PointColumns) -> std::io::Result<()> {
    for p in columns.iter() {
        write_row(w, &p)?;
    }
    Ok(())
}

#[inline]
fn write_row(w: &mut dyn Write, p: &Point) -> std::io::Result<()> {
    writeln!(
        w,
        "{},{},{},{},{},{:.4},{:.3},{:.3},{},{}",
        p.xyz[0],
        p.xyz[1],
        p.xyz[2],
        p.reflectivity,
        p.laser_id,
        p.azimuth_deg,
        p.distance_m,
        p.time_s * 1e6,
        p.return_type,
        p.frame
    )
}
