//! `fruitcloud params` — every stage's default configuration as TOML, one section per stage.
//! Any section can be copied into a file given to `--config`.

use anyhow::Result;
use serde::Serialize;

/// Flags of `fruitcloud params`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print only this section (e.g. `detect`).
    #[arg(long)]
    section: Option<String>,
}

fn section<T: Serialize>(out: &mut toml::Table, name: &str, value: &T) -> Result<()> {
    out.insert(name.to_string(), toml::Value::try_from(value)?);
    Ok(())
}

/// Runs the subcommand.
pub fn run(args: Args) -> Result<()> {
    let mut t = toml::Table::new();
    section(&mut t, "convert", &pointcloud::io::WriteOptions::default())?;
    section(&mut t, "decode", &pcap_velodyne::DecodeConfig::default())?;
    section(
        &mut t,
        "listen",
        &pcap_velodyne::udp::ListenConfig::default(),
    )?;
    section(&mut t, "live", &orchard::live::LiveConfig::default())?;
    section(&mut t, "georef", &georef::GeorefConfig::default())?;
    section(&mut t, "report", &report::ReportOptions::default())?;
    section(&mut t, "demo", &report::demo::DemoConfig::default())?;
    section(
        &mut t,
        "detect",
        &cluster::pipeline::DetectConfig::default(),
    )?;
    section(&mut t, "train", &cluster::pipeline::TrainConfig::default())?;
    section(&mut t, "eval", &cluster::eval::EvalConfig::default())?;
    section(&mut t, "cv", &cluster::cv::CvConfig::default())?;
    section(&mut t, "canopy", &cluster::canopy::CanopyConfig::default())?;
    section(
        &mut t,
        "yield",
        &cluster::yield_model::YieldConfig::default(),
    )?;
    section(
        &mut t,
        "distributions",
        &cluster::distributions::DistributionConfig::default(),
    )?;
    section(&mut t, "simulate", &sim::SimConfig::default())?;
    section(
        &mut t,
        "project",
        &project::multiview::ProjectConfig::default(),
    )?;
    section(
        &mut t,
        "rgbd_prepare",
        &project::rgbd::PrepareConfig::default(),
    )?;
    section(
        &mut t,
        "rgbd_locate",
        &project::rgbd::LocateConfig::default(),
    )?;
    section(
        &mut t,
        "train_sfm",
        &project::fp_train::FpTrainConfig::default(),
    )?;
    section(&mut t, "orchard", &orchard::ManifestDefaults::default())?;
    // Each stage adds its section here as its library Config lands.
    if let Some(name) = &args.section {
        let v = t.get(name).ok_or_else(|| {
            anyhow::anyhow!(
                "no section {name:?}; sections: {}",
                t.keys().cloned().collect::<Vec<_>>().join(", ")
            )
        })?;
        let mut one = toml::Table::new();
        one.insert(name.clone(), v.clone());
        t = one;
    }
    print!("{}", toml::to_string_pretty(&t)?);
    Ok(())
}
