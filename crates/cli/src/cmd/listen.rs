//! `fruitcloud decode --listen` — live packets over UDP through the same decoder as a capture's
//! (`pcap_velodyne::udp::UdpSource` behind `PacketSource::from_feed`), written as the offline
//! decode writes them. Glue only: binds, waits for idle or SIGINT, writes, reports.

use crate::common::{Common, spinner};
use crate::say;
use anyhow::{Context, Result};
use pcap_velodyne::udp::{ListenConfig, ListenReport, UdpSource};
use pcap_velodyne::{
    DecodeConfig, DecodeSummary, PacketSource, PointColumns, ScanBuffer, Scans, csv_out,
};
use pointcloud::io::{self, Format, WriteOptions};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// What `--listen` was given.
pub struct Live<'a> {
    /// Data socket address.
    pub listen: &'a str,
    /// Position socket address.
    pub position_listen: Option<&'a str>,
    /// `--idle-timeout`.
    pub idle_timeout_s: Option<f64>,
    /// Output cloud.
    pub output: Option<&'a Path>,
    /// The output's format (`None`: CSV or no output).
    pub format: Option<Format>,
    /// `--json`, `--config`.
    pub common: &'a Common,
}

/// The summary printed with `--json`: the decode summary's keys, and `live`.
#[derive(Serialize)]
struct Summary {
    #[serde(flatten)]
    decode: DecodeSummary,
    live: ListenReport,
}

/// Receives, decodes and writes (see the module docs); `two_pass` formats (PLY, NPY, MAT) hold
/// the points until the end, as their header needs the count.
pub fn run(live: Live<'_>, cfg: &DecodeConfig, two_pass: bool) -> Result<()> {
    let mut lcfg: ListenConfig = live.common.section("listen")?;
    if let Some(t) = live.idle_timeout_s {
        lcfg.idle_timeout_s = t;
    }
    lcfg.validate()?;
    let data = super::replay::resolve("--listen", live.listen)?;
    let position = live
        .position_listen
        .map(|s| super::replay::resolve("--position-listen", s))
        .transpose()?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second Ctrl-C ends the process at once; the first finishes cleanly.
        signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone())
            .context("installing the SIGINT handler")?;
        signal_hook::flag::register(sig, stop.clone()).context("installing the SIGINT handler")?;
    }
    let (src, handle) = UdpSource::bind(data, position, &lcfg, stop)?;
    say!(
        "listening on {} (data){}; stops {} s after the last packet, or on Ctrl-C",
        handle.data_addr,
        handle
            .position_addr
            .map_or(String::new(), |a| format!(" and {a} (position)")),
        lcfg.idle_timeout_s
    );
    let name = PathBuf::from(format!("udp://{}", handle.data_addr));
    let source = PacketSource::from_feed(Box::new(src), &name);
    let mut scans: Scans<_, PointColumns> = Scans::with_buffer(source, cfg)?;
    let bar = spinner("receiving");
    let options: WriteOptions = live.common.section("convert")?;
    enum Out {
        None,
        Csv(pointcloud::atomic::AtomicFile, PathBuf),
        Cloud(Box<dyn io::CloudWriter>),
        Held(PointColumns, PathBuf, Format),
    }
    let mut out = match (live.output, live.format) {
        (None, _) => Out::None,
        (Some(o), None) => {
            let mut f = pointcloud::atomic::AtomicFile::create(o)?;
            csv_out::write_header(f.writer())
                .with_context(|| format!("writing {}", o.display()))?;
            Out::Csv(f, o.to_path_buf())
        }
        (Some(o), Some(fmt)) if two_pass => {
            Out::Held(PointColumns::default(), o.to_path_buf(), fmt)
        }
        (Some(o), Some(fmt)) => {
            let schema = PointColumns::default().into_cloud();
            Out::Cloud(io::create_writer(o, Some(fmt), &schema, 0, &options)?)
        }
    };
    let mut points = 0u64;
    while let Some(scan) = scans.next() {
        let mut scan = scan?;
        points += scan.points.len() as u64;
        match &mut out {
            Out::None => {}
            Out::Csv(f, o) => csv_out::write_columns(f.writer(), &scan.points)
                .with_context(|| format!("writing {}", o.display()))?,
            Out::Cloud(w) => w.write_chunk(&scan.points.into_cloud())?,
            Out::Held(all, _, _) => all.append_points(&mut scan.points),
        }
        bar.set_message(format!(
            "{} points, {:.1} MB received",
            points,
            scans.bytes_read() as f64 / 1e6
        ));
        bar.tick();
    }
    match out {
        Out::None => {}
        Out::Csv(mut f, o) => {
            f.writer()
                .flush()
                .with_context(|| format!("writing {}", o.display()))?;
            f.commit()?;
        }
        Out::Cloud(w) => w.finish()?,
        Out::Held(all, o, fmt) => {
            let cloud = all.into_cloud();
            let mut w = io::create_writer(&o, Some(fmt), &cloud, cloud.len() as u64, &options)?;
            w.write_chunk(&cloud)?;
            w.finish()?;
        }
    }
    bar.finish_and_clear();
    let decode = scans.summary();
    drop(scans);
    let report = handle.report().unwrap_or_default();
    for w in &decode.warnings {
        say!("warning: {w}");
    }
    let d = &report.data;
    say!(
        "{}: {} points in {} frames from {} data packets ({}), {} position packets; received {} data packets ({:.1} MB, {:.0}/s): {} lost, {} duplicated, {} reordered, {} corrupt; stopped by {}{}",
        name.display(),
        decode.points,
        decode.frames,
        decode.data_packets,
        decode.model.map_or("?".into(), |m| m.to_string()),
        decode.position_packets,
        d.packets,
        d.bytes as f64 / 1e6,
        report.data_packets_per_s,
        d.lost,
        d.duplicated,
        d.reordered,
        d.corrupt,
        report.stopped_by,
        live.output
            .map_or(String::new(), |o| format!(" → {}", o.display()))
    );
    say!(
        "  receive buffer {} bytes granted ({} requested); queue peak {} packets",
        report.recv_buffer_granted_bytes,
        report.recv_buffer_requested_bytes,
        report.queue_peak
    );
    live.common.emit(&Summary {
        decode,
        live: report,
    })
}
