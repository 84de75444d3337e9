//! `fruitcloud` — the command line. Glue only: flags become library configs, library calls do the
//! work, this crate prints summaries, progress and exit codes (0 success, 1 runtime failure,
//! 2 usage error).

mod cmd;
mod common;
mod error_message;

use clap::{Parser, Subcommand};

/// Finds fruit in 3D: Velodyne captures, RGB-D and photo sets → georeferenced fruit detections,
/// counts per tree, yield and canopy geometry.
#[derive(Parser)]
#[command(name = "fruitcloud", version, about, long_about = None, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "\
Examples:
  fruitcloud demo                                   # simulate a short row and run the whole chain
  fruitcloud decode capture.pcap -o points.csv      # Velodyne packets → timed points
  fruitcloud replay capture.pcap --to 127.0.0.1:2368 # the packets over UDP, with their timing
  fruitcloud decode --listen 127.0.0.1:2368 -o live.csv
  fruitcloud georef --lidar capture.pcap --gnss track.txt --preset grap-mtls -o row.las
  fruitcloud live --lidar 127.0.0.1:2368 --gnss udp://127.0.0.1:10110 -o run/   # counts while driving
  fruitcloud detect row.las --gt annotations/ -o detections.json --json
  fruitcloud convert cloud.ply cloud.las            # any cloud format to any other
  fruitcloud orchard orchard.toml -o results/       # every row of a manifest → GIS map, trees.csv
  fruitcloud params                                 # every stage's defaults as TOML";

#[derive(Subcommand)]
enum Command {
    /// Decode Velodyne packets (pcap, pcapng, ROS 2 MCAP) into timed points.
    Decode(cmd::decode::Args),
    /// Send a capture's packets (and a GNSS track as NMEA) over UDP with the capture's timing.
    Replay(cmd::replay::Args),
    /// Georeference LiDAR points with an RTK-GNSS track.
    Georef(cmd::georef::Args),
    /// Count fruit per tree while the platform drives (UDP packets + NMEA), then write the
    /// offline georef + detect outputs.
    Live(cmd::live::Args),
    /// Detect fruit in LiDAR clouds (P4/P5 pipeline).
    Detect(cmd::detect::Args),
    /// Train the SVM classifiers from annotated trees.
    Train(cmd::train::Args),
    /// Evaluate detections against ground truth.
    Eval(cmd::eval::Args),
    /// Leave-one-tree-out cross-validation.
    Cv(cmd::cv::Args),
    /// Yield prediction from detections and field counts.
    Yield(cmd::yield_::Args),
    /// Canopy geometry (height, width, contour, cross-section, projected areas).
    Canopy(cmd::canopy::Args),
    /// Project 2D detections (masks) from many photos onto a cloud (P7).
    Project(cmd::project::Args),
    /// RGB-D data preparation and 3D location (P6).
    Rgbd(cmd::rgbd::Args),
    /// Simulate an orchard row scanned by a virtual MTLS, cameras and RGB-D.
    Simulate(cmd::simulate::Args),
    /// A whole orchard from a manifest: every row's chain, trees.csv, GeoPackage, GeoJSON, map.
    Orchard(cmd::orchard::Args),
    /// Run the whole chain on a simulated row (no files needed).
    Demo(cmd::demo::Args),
    /// Build the HTML report of a run folder.
    Report(cmd::report::Args),
    /// Convert a cloud between LAS/LAZ, PLY, MAT, TXT/CSV/XYZ and NPY.
    Convert(cmd::convert::Args),
    /// Print every stage's default configuration as TOML.
    Params(cmd::params::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Decode(a) => cmd::decode::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Georef(a) => cmd::georef::run(a),
        Command::Live(a) => cmd::live::run(a),
        Command::Detect(a) => cmd::detect::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Cv(a) => cmd::cv::run(a),
        Command::Yield(a) => cmd::yield_::run(a),
        Command::Canopy(a) => cmd::canopy::run(a),
        Command::Project(a) => cmd::project::run(a),
        Command::Rgbd(a) => cmd::rgbd::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Orchard(a) => cmd::orchard::run(a),
        Command::Demo(a) => cmd::demo::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Params(a) => cmd::params::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_message::error_message(&e));
        std::process::exit(1);
    }
}
