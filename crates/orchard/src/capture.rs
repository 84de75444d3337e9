//! A Velodyne capture as a [`georef::BlockSource`]: pcap-velodyne's streaming decoder
//! ([`pcap_velodyne::Scans`]), rotations gathered into blocks of at least `block_points` points,
//! dated in Unix UTC with the hour the first read (the scan) found — what `fruitcloud georef`
//! streams, so a row is never held in memory.

use georef::stream::{Blocks, SourceScan};
use pcap_velodyne::Scans;
use pointcloud::{PointCloud, TimeReference};
use std::path::PathBuf;

fn source_err(e: impl std::error::Error + Send + Sync + 'static) -> georef::Error {
    georef::Error::Source(Box::new(e))
}

/// A capture file read block by block (see the module docs).
pub struct CaptureSource {
    /// The capture.
    pub path: PathBuf,
    /// Decoding.
    pub cfg: pcap_velodyne::DecodeConfig,
    /// Points per block (at least; whole rotations).
    pub block_points: usize,
    /// The decoder's summary, after [`georef::BlockSource::scan`].
    pub summary: Option<pcap_velodyne::DecodeSummary>,
}

impl georef::BlockSource for CaptureSource {
    fn scan(&mut self) -> georef::Result<SourceScan> {
        // The summary alone: no point is kept beyond its frame and time.
        let s = pcap_velodyne::summarize_file(&self.path, &self.cfg).map_err(source_err)?;
        // The span of the dated points, as to_unix_utc dates them (t + hour).
        let mut probe = PointCloud::new(pointcloud::Frame::Sensor);
        probe.time = Some(s.time_range_past_hour_s.map(Vec::from).unwrap_or_default());
        probe.time_reference = TimeReference::PastHour;
        pcap_velodyne::to_unix_utc(&mut probe, &s).map_err(source_err)?;
        let span = georef::time_span(&probe)?;
        let points = s.points;
        self.summary = Some(s);
        Ok(SourceScan { span, points })
    }

    fn blocks(&mut self) -> georef::Result<Blocks<'_>> {
        let Some(summary) = self.summary.clone() else {
            return Err(georef::Error::Input(format!(
                "{}: scan the capture before reading its blocks",
                self.path.display()
            )));
        };
        // Whole rotations gathered until a block holds `block_points`, decoded straight into
        // the block's columns.
        let n = self.block_points.max(1);
        let mut scans = Scans::open_columns(&self.path, &self.cfg)
            .map_err(source_err)?
            .gather(n, n + n / 4);
        let mut done = false;
        Ok(Box::new(std::iter::from_fn(move || {
            if done {
                return None;
            }
            match scans.next() {
                None => {
                    done = true;
                    None
                }
                Some(Err(e)) => {
                    done = true;
                    Some(Err(source_err(e)))
                }
                Some(Ok(scan)) => {
                    let mut c = scan.points.into_cloud();
                    Some(
                        pcap_velodyne::to_unix_utc(&mut c, &summary)
                            .map(|()| c)
                            .map_err(source_err),
                    )
                }
            }
        })))
    }
}
