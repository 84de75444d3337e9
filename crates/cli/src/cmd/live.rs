//! `fruitcloud live` — in-field fruit counts while the platform drives (`orchard::live`): one
//! provisional line per tree passed, and on stop `OUTDIR/cloud.las` and `OUTDIR/detections.json`
//! as `fruitcloud georef` then `fruitcloud detect --no-cloud` write them from the spooled
//! packets. Glue only: flags, signals, printing.

use super::georef::GeorefFlags;
use crate::common::{Common, spinner};
use crate::say;
use anyhow::{Context, Result};
use cluster::pipeline::Preset;
use georef::TreeSplit;
use georef::gnss::live::NmeaInput;
use orchard::live::{Event, LiveConfig, LiveOptions};
use pcap_velodyne::udp::ListenConfig;
use pointcloud::io::WriteOptions;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Flags of `fruitcloud live`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  fruitcloud live --lidar 0.0.0.0:2368 --position-listen 0.0.0.0:8308 \\
      --gnss udp://0.0.0.0:10110 --lever-arm h1 --split-trees auto -o run/
  fruitcloud live --lidar 127.0.0.1:2368 --gnss tcp://127.0.0.1:2947 --json -o run/
  fruitcloud replay pass.pcap --to 127.0.0.1:2368 --position-to 127.0.0.1:8308 \\
      --gnss track.txt --utm-zone 31N --gnss-to 127.0.0.1:10110 --speed 4

The per-tree lines (`tree 3: 41 detections (total 118)`) are provisional: they are counted
while the row is scanned, on the track and the trunks known so far. On stop (idle timeout or
Ctrl-C) OUTDIR/cloud.las and OUTDIR/detections.json are written exactly as
  fruitcloud georef --lidar OUTDIR/capture.pcap --gnss OUTDIR/gnss.nmea [same flags] -o OUTDIR/cloud.las
  fruitcloud detect OUTDIR/cloud.las --no-cloud -o OUTDIR/detections.json
write them: every packet received is spooled to OUTDIR/capture.pcap, every NMEA sentence to
OUTDIR/gnss.nmea. `[live]` in --config: pass_margin_m, reach_quantile, track_window_s, axis_baseline_m,
flush_interval_s, max_tree_length_m; `[listen]`: recv_buffer_bytes, queue_packets.")]
pub struct Args {
    /// Data socket to listen on (HOST:PORT; port 0 lets the OS choose, printed first).
    #[arg(long, value_name = "HOST:PORT")]
    lidar: String,
    /// Position-packet socket to listen on.
    #[arg(long, value_name = "HOST:PORT")]
    position_listen: Option<String>,
    /// GNSS: NMEA over udp://HOST:PORT or tcp://HOST:PORT (listened on), or a track FILE (any
    /// format georef reads).
    #[arg(long, value_name = "udp://HOST:PORT|tcp://HOST:PORT|FILE")]
    gnss: String,
    #[command(flatten)]
    flags: GeorefFlags,
    /// Cut the row into trees: `auto` (trunks) or a boundaries file; also given to the final
    /// georeference (tree files beside cloud.las). Without it the lines use `auto`.
    #[arg(long, value_name = "auto|FILE")]
    split_trees: Option<String>,
    /// Stop after this long without a data packet [s] (default 2, `[listen] idle_timeout_s`).
    #[arg(long, value_name = "S")]
    idle_timeout: Option<f64>,
    /// Output folder: capture.pcap, gnss.nmea, cloud.las, detections.json.
    #[arg(short, long, value_name = "OUTDIR")]
    output: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    args.common.init()?;
    let georef = args.flags.config(&args.common)?;
    let mut listen: ListenConfig = args.common.section("listen")?;
    if let Some(t) = args.idle_timeout {
        listen.idle_timeout_s = t;
    }
    listen.validate()?;
    let live: LiveConfig = args.common.section("live")?;
    let lidar = super::replay::resolve("--lidar", &args.lidar)?;
    let position = args
        .position_listen
        .as_deref()
        .map(|s| super::replay::resolve("--position-listen", s))
        .transpose()?;
    let gnss = NmeaInput::parse(&args.gnss).with_context(|| format!("--gnss {:?}", args.gnss))?;
    let split = match args.split_trees.as_deref() {
        None => None,
        Some("auto") => Some(TreeSplit::Auto),
        Some(file) => Some(TreeSplit::File(PathBuf::from(file))),
    };
    let opts = LiveOptions {
        lidar,
        position,
        gnss,
        listen,
        decode: args.common.section("decode")?,
        georef,
        detect: args.common.detect_config(None, Preset::default())?,
        split,
        write: args.common.section::<WriteOptions>("convert")?,
        out_dir: args.output.clone(),
        live,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second Ctrl-C ends the process at once; the first finishes cleanly.
        signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone())
            .context("installing the SIGINT handler")?;
        signal_hook::flag::register(sig, stop.clone()).context("installing the SIGINT handler")?;
    }
    let json = args.common.json;
    let idle = opts.listen.idle_timeout_s;
    let sp = spinner("live");
    let summary = orchard::live::run(&opts, stop, &mut |e: Event| match e {
        // set_message takes the bar's lock, which suspend holds: not inside it.
        Event::Progress(m) => sp.set_message(m.to_string()),
        e => sp.suspend(|| print_event(&e, json, idle)),
    })?;
    sp.finish_and_clear();
    for w in &summary.warnings {
        say!("warning: {w}");
    }
    let (d, p) = (&summary.packets.data, &summary.packets.position);
    say!(
        "{} trees online ({} provisional detections, latency max {}); final: {} detections in {}, {} points in {}",
        summary.trees,
        summary.online_detections,
        summary
            .latency_s_max
            .map_or("-".into(), |l| format!("{l:.3} s")),
        summary.detections,
        summary.outputs.detections.display(),
        summary.cloud_points,
        summary.outputs.cloud.display()
    );
    say!(
        "  data: {} packets, {} lost, {} duplicated, {} reordered, {} corrupt; position: {} packets, {} corrupt; {} NMEA sentences",
        d.packets,
        d.lost,
        d.duplicated,
        d.reordered,
        d.corrupt,
        p.packets,
        p.corrupt,
        summary.nmea_sentences
    );
    args.common.emit(&summary)
}

/// The human line of an event (stderr) and, with `--json`, the JSON line of a tree (stdout).
fn print_event(e: &Event, json: bool, idle: f64) {
    match e {
        Event::Listening {
            lidar,
            position,
            gnss,
        } => say!(
            "listening on {lidar} (data){}{}; stops {idle} s after the last packet, or on Ctrl-C",
            position.map_or(String::new(), |a| format!(" and {a} (position)")),
            gnss.map_or(String::new(), |a| format!(", NMEA on {a}"))
        ),
        Event::Tree(t) => {
            say!(
                "tree {}: {} detections (total {})",
                t.tree,
                t.detections,
                t.total
            );
            if json && let Ok(s) = serde_json::to_string(t) {
                println!("{s}");
            }
        }
        Event::Stopped(by) => say!(
            "stopped by {by}; writing the outputs{}",
            peak_rss_mb().map_or(String::new(), |m| format!(
                " (peak memory while receiving: {m:.1} MB)"
            ))
        ),
        Event::Progress(m) => say!("{m}"),
    }
}

/// The process's peak resident memory so far [MB] (Linux `VmHWM`; `None` elsewhere).
fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}
