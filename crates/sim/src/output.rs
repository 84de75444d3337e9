//! A whole simulation written to a directory, in the real formats:
//!
//! ```text
//! scene.json                         config, trees, fruits (UTM), counts
//! gt/field_counts.csv                tree,count
//! gt/annotations/TreeNN/fruit_NNNN.txt   GRAP annotation: centre + 8 box corners (UTM)
//! lidar/<pass>.pcap                  VLP-16 data + position packets ($GPRMC, PPS locked)
//! lidar/<pass>.mcap                  the same packets as VelodyneScan + the GNSS as NavSatFix
//! gnss/<pass>.txt                    GRAP TXT track, 20 Hz, noisy
//! gnss/<pass>.nmea                   the same track as $GPGGA/$GPRMC
//! truth/<pass>_points.ply            true hit positions (UTM) + reflectance, label, time...
//! truth/trajectory_<pass>.csv        true sensor and antenna positions, θ, φ
//! truth/visibility.csv               returns per fruit and pass
//! ```

use crate::SimConfig;
use crate::bvh::Bvh;
use crate::error::{Error, Result};
use crate::gnss;
use crate::mtls::{MODEL, PassPlan, PassSpec, PassStats, Scanner, SimPacket, TruthPoint};
use crate::scene::Scene;
use pcap_velodyne::encode::{
    BlockData, ChannelReturn, McapWriter, NavSatFix, PcapWriter, encode_data_packet,
    encode_position_packet, nmea_gprmc,
};
use pcap_velodyne::types::{DATA_PACKET_BYTES, DEFAULT_DATA_PORT, DEFAULT_POSITION_PORT};
use pcap_velodyne::{PpsStatus, ReturnMode};
use pointcloud::atomic::{self, AtomicFile};
use pointcloud::utm::{UtmZone, from_utm};
use pointcloud::{ExtraColumn, Frame, GtFruit, PointCloud, TimeReference};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to write besides the always-written ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Passes to scan, in order.
    pub passes: Vec<PassSpec>,
    /// Write `lidar/<pass>.pcap`.
    pub pcap: bool,
    /// Write `lidar/<pass>.mcap`.
    pub mcap: bool,
    /// Write `truth/<pass>_points.ply`.
    pub truth_cloud: bool,
}

/// The image sensors to simulate besides the LiDAR passes (see [`simulate_with`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sensors {
    /// Render the photo set (photos, masks, cameras, SfM-like cloud).
    pub cameras: bool,
    /// Simulate the RGB-D sensor.
    pub rgbd: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            passes: vec![
                PassSpec::parse("h1-e").expect("valid"),
                PassSpec::parse("h1-w").expect("valid"),
            ],
            pcap: true,
            mcap: true,
            truth_cloud: true,
        }
    }
}

/// One file written.
#[derive(Debug, Clone, Serialize)]
pub struct FileEntry {
    /// Path relative to the output directory.
    pub path: String,
    /// Size [bytes].
    pub bytes: u64,
}

/// One pass in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct PassSummary {
    /// Pass name.
    pub name: String,
    /// UTC start [Unix s].
    pub start_unix_s: f64,
    /// Duration [s].
    pub duration_s: f64,
    /// Counts.
    pub stats: PassStats,
    /// Fruits with at least one return.
    pub fruits_hit: usize,
    /// GNSS epochs written.
    pub gnss_epochs: usize,
    /// Yaw θ and pitch φ of the pass [deg].
    pub theta_phi_deg: [f64; 2],
}

/// The `--json` summary of a simulation.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Output directory.
    pub out_dir: PathBuf,
    /// Seed.
    pub seed: u64,
    /// Trees.
    pub trees: usize,
    /// Fruits (all trees).
    pub fruits: usize,
    /// Fruits per tree.
    pub fruits_per_tree: Vec<u32>,
    /// Leaves (all trees).
    pub leaves: usize,
    /// Primitives traced.
    pub primitives: usize,
    /// Passes.
    pub passes: Vec<PassSummary>,
    /// Fruits with returns from at least one pass / from every pass.
    pub fruits_seen_any: usize,
    /// Fruits with returns from every pass.
    pub fruits_seen_all: usize,
    /// Every file written.
    pub files: Vec<FileEntry>,
    /// Outputs not written, with the reason.
    pub skipped: Vec<String>,
    /// The photo set, with `--cameras`.
    pub photos: Option<crate::photos::PhotoSummary>,
    /// The RGB-D captures, with `--rgbd`.
    pub rgbd: Option<crate::rgbd::RgbdSummary>,
}

/// The output directory and the list of files written to it.
pub struct Files<'a> {
    root: &'a Path,
    list: Vec<FileEntry>,
}

impl Files<'_> {
    /// The absolute path of `rel`, its directory created.
    pub fn path(&self, rel: &str) -> Result<PathBuf> {
        let p = self.root.join(rel);
        if let Some(dir) = p.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        Ok(p)
    }
    /// Records `rel` as written.
    pub fn done(&mut self, rel: &str) {
        let bytes = std::fs::metadata(self.root.join(rel)).map_or(0, |m| m.len());
        self.list.push(FileEntry {
            path: rel.to_string(),
            bytes,
        });
    }
}

#[derive(Serialize)]
struct SceneJson<'a> {
    generator: &'static str,
    config: &'a SimConfig,
    frame: &'static str,
    trees: Vec<TreeJson>,
    fruits: Vec<FruitJson>,
    leaves: usize,
    primitives: usize,
    passes: Vec<&'a PassPlan>,
}

#[derive(Serialize)]
struct TreeJson {
    name: String,
    base_utm: [f64; 3],
    fruit_count: u32,
}

#[derive(Serialize)]
struct FruitJson {
    id: u32,
    tree: String,
    center_utm: [f64; 3],
    radius_m: f64,
    group: u32,
}

/// The GRAP annotation of a fruit: centre and the axis-aligned box of its sphere, UTM.
pub fn annotation(scene: &Scene, id: u32) -> GtFruit {
    let f = &scene.fruits[id as usize - 1];
    let c = scene.to_utm(f.center);
    GtFruit {
        name: format!("fruit_{:04}", f.id),
        center: c,
        bbox_min: [c[0] - f.radius, c[1] - f.radius, c[2] - f.radius],
        bbox_max: [c[0] + f.radius, c[1] + f.radius, c[2] + f.radius],
    }
}

/// Writes the ground truth of the scene (annotations, field counts).
fn write_ground_truth(scene: &Scene, files: &mut Files) -> Result<()> {
    let mut counts = pointcloud::FieldCounts::default();
    for (i, t) in scene.trees.iter().enumerate() {
        counts.trees.push((t.name.clone(), t.fruit_count));
        for f in scene.fruits.iter().filter(|f| usize::from(f.tree) == i) {
            let rel = format!("gt/annotations/{}/fruit_{:04}.txt", t.name, f.id);
            pointcloud::gt::write_annotation(&files.path(&rel)?, &annotation(scene, f.id))?;
            files.done(&rel);
        }
    }
    let rel = "gt/field_counts.csv";
    counts.write(&files.path(rel)?)?;
    files.done(rel);
    Ok(())
}

/// The truth points of a pass as a cloud in UTM.
pub fn truth_cloud(scene: &Scene, spec: PassSpec, pts: &[TruthPoint]) -> PointCloud {
    let sc = &scene.config.scene;
    PointCloud {
        origin: sc.utm_origin,
        xyz: pts.iter().map(|p| p.local).collect(),
        frame: Frame::Utm {
            zone: sc.utm_zone,
            north: true,
        },
        reflectance: Some(pts.iter().map(|p| f32::from(p.reflectance)).collect()),
        time: Some(pts.iter().map(|p| p.time).collect()),
        time_reference: TimeReference::UnixUtc,
        laser_id: Some(pts.iter().map(|p| p.laser).collect()),
        scan_id: Some(pts.iter().map(|p| p.rotation).collect()),
        pass_id: Some(vec![spec.code(); pts.len()]),
        label: Some(pts.iter().map(|p| p.label).collect()),
        extra: vec![
            ExtraColumn {
                name: "mixed_pixel".into(),
                values: pts.iter().map(|p| f64::from(u8::from(p.mixed))).collect(),
            },
            ExtraColumn {
                // Measured minus true position along the beam [m] (noise, quantisation, mixed pixels).
                name: "range_error_m".into(),
                values: pts.iter().map(|p| f64::from(p.range_error_m)).collect(),
            },
        ],
        ..Default::default()
    }
}

fn blocks_of(p: &SimPacket) -> [BlockData; 12] {
    let mut blocks = [BlockData::default(); 12];
    for (b, blk) in blocks.iter_mut().enumerate() {
        blk.azimuth_centideg = p.azimuth[b];
        for (c, ch) in blk.channels.iter_mut().enumerate() {
            let (units, refl) = p.returns[b][c];
            *ch = ChannelReturn {
                distance_m: (f64::from(units) * MODEL.distance_unit_m()) as f32,
                reflectivity: if units == 0 { 0 } else { refl },
            };
        }
    }
    blocks
}

fn fix_of(scene: &Scene, e: &gnss::Epoch) -> NavSatFix {
    let g = &scene.config.gnss;
    let (lat, lon) = from_utm(
        e.measured[0],
        e.measured[1],
        UtmZone {
            zone: scene.config.scene.utm_zone,
            north: true,
        },
    );
    let h2 = g.horizontal_noise_m.powi(2);
    NavSatFix {
        stamp_unix_s: e.unix_s,
        status: 2,
        service: 1,
        latitude_deg: lat,
        longitude_deg: lon,
        altitude_m: e.measured[2],
        position_covariance: [
            h2,
            0.0,
            0.0,
            0.0,
            h2,
            0.0,
            0.0,
            0.0,
            g.vertical_noise_m.powi(2),
        ],
        position_covariance_type: 2,
    }
}

/// Runs the LiDAR passes of `cfg` and writes everything under `out_dir`
/// (= [`simulate_with`] without image sensors).
pub fn simulate(
    cfg: &SimConfig,
    opts: &RunOptions,
    out_dir: &Path,
    progress: &dyn Fn(&str, u64, u64),
) -> Result<Summary> {
    simulate_with(cfg, opts, Sensors::default(), out_dir, progress)
}

/// Runs the simulation of `cfg` — LiDAR passes, then the photo set and the RGB-D captures when
/// asked — and writes everything under `out_dir`. `progress(stage, done, total)` reports per
/// pass, then per photo (`"photos"`) and per capture (`"rgbd"`).
pub fn simulate_with(
    cfg: &SimConfig,
    opts: &RunOptions,
    sensors: Sensors,
    out_dir: &Path,
    progress: &dyn Fn(&str, u64, u64),
) -> Result<Summary> {
    let (cameras, rgbd) = (sensors.cameras, sensors.rgbd);
    if opts.passes.is_empty() && !cameras && !rgbd {
        return Err(Error::Config(
            "nothing to simulate: no LiDAR pass, no cameras, no RGB-D".into(),
        ));
    }
    let n_fruit: u32 = cfg
        .scene
        .fruit
        .counts
        .iter()
        .cycle()
        .take(cfg.scene.trees)
        .sum();
    if (cameras || rgbd) && n_fruit > u32::from(u16::MAX) {
        return Err(Error::Config(format!(
            "{n_fruit} fruits: 16-bit instance masks hold at most 65535"
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let scene = Scene::generate(cfg);
    let mut files = Files {
        root: out_dir,
        list: Vec::new(),
    };
    let mut skipped = Vec::new();
    write_ground_truth(&scene, &mut files)?;
    // Plan the passes back to back.
    let mut plans = Vec::new();
    let mut t = cfg.mtls.start_unix_s;
    for spec in &opts.passes {
        let plan = PassPlan::new(&scene, *spec, t)?;
        t = plan.end_unix_s() + cfg.mtls.pass_gap_s;
        plans.push(plan);
    }
    let mut visibility: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    let mut pass_summaries = Vec::new();
    let calm = Bvh::build(scene.prims_for(None));
    for (pi, plan) in plans.iter().enumerate() {
        let name = plan.spec.name();
        let air_bvh;
        let bvh = if plan.spec.air {
            air_bvh = Bvh::build(scene.prims_for(Some(u64::from(plan.spec.code()))));
            &air_bvh
        } else {
            &calm
        };
        let epochs = gnss::track(&scene, plan);
        let rel_txt = format!("gnss/{name}.txt");
        gnss::write_grap_txt(&files.path(&rel_txt)?, &epochs, cfg.gnss.local_utc_offset_h)?;
        files.done(&rel_txt);
        let rel_nmea = format!("gnss/{name}.nmea");
        gnss::write_nmea(&files.path(&rel_nmea)?, &epochs, cfg.scene.utm_zone)?;
        files.done(&rel_nmea);
        write_trajectory(&scene, plan, &epochs, &mut files)?;

        let rel_pcap = format!("lidar/{name}.pcap");
        let rel_mcap = format!("lidar/{name}.mcap");
        let mut pcap = if opts.pcap {
            let f = AtomicFile::create(files.path(&rel_pcap)?)?;
            Some(PcapWriter::new(f).map_err(|e| Error::io(out_dir.join(&rel_pcap), e))?)
        } else {
            None
        };
        // MCAP needs a seekable sink: build it in memory, then publish it atomically.
        let mut mcap = if opts.mcap {
            Some(McapWriter::new(
                std::io::Cursor::new(Vec::new()),
                "/velodyne_packets",
                "/gnss/fix",
            )?)
        } else {
            None
        };
        let mut scan_buf: Vec<(f64, [u8; DATA_PACKET_BYTES])> = Vec::new();
        let mut last_az: Option<u16> = None;
        let mut fix_i = 0usize;
        let offset = cfg.mtls.pcap_clock_offset_s;
        let every = u64::from(cfg.mtls.position_packet_every.max(1));
        let mut truth: Vec<TruthPoint> = Vec::new();
        let keep_truth = opts.truth_cloud;
        let mut per_fruit: BTreeMap<u32, u32> = BTreeMap::new();
        let zone = cfg.scene.utm_zone;
        let pcap_path = out_dir.join(&rel_pcap);
        let stats = Scanner::new(&scene, bvh, plan).run(
            |p| {
                for t in &p.truth {
                    if t.label >= 1 {
                        *per_fruit.entry(t.label as u32).or_default() += 1;
                    }
                }
                let bytes = encode_data_packet(
                    &blocks_of(&p),
                    p.timestamp_us,
                    ReturnMode::Strongest,
                    MODEL,
                );
                if let Some(w) = pcap.as_mut() {
                    w.write_udp(p.unix_s + offset, DEFAULT_DATA_PORT, &bytes)
                        .map_err(|e| Error::io(&pcap_path, e))?;
                    if p.index % every == every - 1 {
                        // The sensor's own GPS fix of the antenna, $GPRMC of the last PPS second.
                        let a = scene.to_utm(plan.antenna_at(p.unix_s));
                        let (lat, lon) = from_utm(a[0], a[1], UtmZone { zone, north: true });
                        let pos = encode_position_packet(
                            p.timestamp_us,
                            PpsStatus::Locked,
                            &nmea_gprmc(p.unix_s, lat, lon),
                        );
                        w.write_udp(p.unix_s + offset + 2e-5, DEFAULT_POSITION_PORT, &pos)
                            .map_err(|e| Error::io(&pcap_path, e))?;
                    }
                }
                if let Some(m) = mcap.as_mut() {
                    // One VelodyneScan per rotation: cut where the first block azimuth wraps.
                    if let Some(prev) = last_az
                        && p.azimuth[0] < prev
                        && !scan_buf.is_empty()
                    {
                        let stamp = scan_buf[0].0;
                        while fix_i < epochs.len() && epochs[fix_i].unix_s <= stamp {
                            m.write_navsatfix(&fix_of(&scene, &epochs[fix_i]), "gnss")?;
                            fix_i += 1;
                        }
                        m.write_scan(stamp, "velodyne", &scan_buf)?;
                        scan_buf.clear();
                    }
                    last_az = Some(p.azimuth[0]);
                    scan_buf.push((p.unix_s, bytes));
                }
                if keep_truth {
                    truth.extend_from_slice(&p.truth);
                }
                Ok(())
            },
            &|done, total| progress(&name, done, total),
        )?;
        if let Some(w) = pcap {
            let f = w.finish().map_err(|e| Error::io(&pcap_path, e))?;
            f.commit()?;
            files.done(&rel_pcap);
        }
        if let Some(mut m) = mcap {
            if !scan_buf.is_empty() {
                let stamp = scan_buf[0].0;
                while fix_i < epochs.len() && epochs[fix_i].unix_s <= stamp {
                    m.write_navsatfix(&fix_of(&scene, &epochs[fix_i]), "gnss")?;
                    fix_i += 1;
                }
                m.write_scan(stamp, "velodyne", &scan_buf)?;
            }
            for e in &epochs[fix_i..] {
                m.write_navsatfix(&fix_of(&scene, e), "gnss")?;
            }
            let bytes = m.finish()?.into_inner();
            atomic::write_bytes(files.path(&rel_mcap)?, &bytes)?;
            files.done(&rel_mcap);
        }
        if keep_truth {
            let rel = format!("truth/{name}_points.ply");
            let cloud = truth_cloud(&scene, plan.spec, &truth);
            match pointcloud::io::write(&files.path(&rel)?, &cloud, None) {
                Ok(()) => files.done(&rel),
                Err(pointcloud::Error::Unsupported { what, .. }) => {
                    skipped.push(format!("{rel}: {what}"))
                }
                Err(e) => return Err(e.into()),
            }
        }
        for (id, n) in &per_fruit {
            visibility
                .entry(*id)
                .or_insert_with(|| vec![0; plans.len()])[pi] = *n;
        }
        pass_summaries.push(PassSummary {
            name,
            start_unix_s: plan.start_unix_s,
            duration_s: plan.duration_s(),
            fruits_hit: per_fruit.len(),
            stats,
            gnss_epochs: epochs.len(),
            theta_phi_deg: [plan.theta_deg, plan.phi_deg],
        });
    }
    let (photo_views, stems, photo_summary) = if cameras {
        let (v, s, p) = crate::photos::write_photo_set(&scene, &mut files, progress)?;
        (v, s, Some(p))
    } else {
        (Vec::new(), Vec::new(), None)
    };
    let rgbd_summary = if rgbd {
        Some(crate::rgbd::write_captures(&scene, &mut files, progress)?)
    } else {
        None
    };
    // Visibility table: LiDAR returns per pass, then the visible share per photo.
    let mut shares: BTreeMap<u32, Vec<(usize, f64)>> = BTreeMap::new();
    for v in &photo_views {
        shares
            .entry(v.fruit)
            .or_default()
            .push((v.photo as usize, v.share()));
    }
    let rel = "truth/visibility.csv";
    atomic::write_with(files.path(rel)?, |w| {
        write!(w, "fruit,tree")?;
        for p in &plans {
            write!(w, ",{}", p.spec.name())?;
        }
        for s in &stems {
            write!(w, ",{s}")?;
        }
        writeln!(w)?;
        let mut row = vec![0.0; stems.len()];
        for f in &scene.fruits {
            write!(w, "{},{}", f.id, scene.trees[usize::from(f.tree)].name)?;
            let v = visibility.get(&f.id);
            for pi in 0..plans.len() {
                write!(w, ",{}", v.map_or(0, |v| v[pi]))?;
            }
            row.iter_mut().for_each(|x| *x = 0.0);
            for &(k, sh) in shares.get(&f.id).map_or(&[][..], |v| v.as_slice()) {
                row[k] = sh;
            }
            for x in &row {
                if *x == 0.0 {
                    write!(w, ",0")?;
                } else {
                    write!(w, ",{x:.4}")?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    })?;
    files.done(rel);
    if cameras {
        let rel = "truth/visibility_photos.csv";
        atomic::write_with(files.path(rel)?, |w| {
            writeln!(w, "photo,fruit,tree,visible_px,footprint_px,share")?;
            for v in &photo_views {
                let tree = &scene.trees[usize::from(scene.fruits[v.fruit as usize - 1].tree)].name;
                writeln!(
                    w,
                    "{},{},{tree},{},{},{:.4}",
                    stems[v.photo as usize],
                    v.fruit,
                    v.visible_px,
                    v.footprint_px,
                    v.share()
                )?;
            }
            Ok(())
        })?;
        files.done(rel);
    }
    let seen_any = visibility.len();
    let seen_all = visibility
        .values()
        .filter(|v| v.iter().all(|&n| n > 0))
        .count();
    // scene.json last: it describes the passes too.
    let sj = SceneJson {
        generator: concat!("fruitcloud sim ", env!("CARGO_PKG_VERSION")),
        config: cfg,
        frame: "UTM (E, N, h); local x = E − E0, y = N − N0, z = h − h0",
        trees: scene
            .trees
            .iter()
            .map(|t| TreeJson {
                name: t.name.clone(),
                base_utm: scene.to_utm(t.base),
                fruit_count: t.fruit_count,
            })
            .collect(),
        fruits: scene
            .fruits
            .iter()
            .map(|f| FruitJson {
                id: f.id,
                tree: scene.trees[usize::from(f.tree)].name.clone(),
                center_utm: scene.to_utm(f.center),
                radius_m: f.radius,
                group: f.group,
            })
            .collect(),
        leaves: scene.leaf_count(),
        primitives: scene.prims.len(),
        passes: plans.iter().collect(),
    };
    let rel = "scene.json";
    let text = serde_json::to_string_pretty(&sj).map_err(|e| Error::Config(e.to_string()))?;
    atomic::write_bytes(files.path(rel)?, text.as_bytes())?;
    files.done(rel);
    Ok(Summary {
        out_dir: out_dir.to_path_buf(),
        seed: cfg.seed,
        trees: scene.trees.len(),
        fruits: scene.fruits.len(),
        fruits_per_tree: scene.trees.iter().map(|t| t.fruit_count).collect(),
        leaves: scene.leaf_count(),
        primitives: scene.prims.len(),
        passes: pass_summaries,
        fruits_seen_any: seen_any,
        fruits_seen_all: seen_all,
        files: files.list,
        skipped,
        photos: photo_summary,
        rgbd: rgbd_summary,
    })
}

fn write_trajectory(
    scene: &Scene,
    plan: &PassPlan,
    epochs: &[gnss::Epoch],
    files: &mut Files,
) -> Result<()> {
    let rel = format!("truth/trajectory_{}.csv", plan.spec.name());
    atomic::write_with(files.path(&rel)?, |w| {
        writeln!(
            w,
            "time_unix_s,sensor_e,sensor_n,sensor_h,antenna_e,antenna_n,antenna_h,theta_deg,phi_deg"
        )?;
        for e in epochs {
            let t = e.unix_s.clamp(plan.start_unix_s, plan.end_unix_s());
            let s = scene.to_utm(plan.sensor_at(t));
            let a = scene.to_utm(plan.antenna_at(t));
            writeln!(
                w,
                "{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.6},{:.6}",
                e.unix_s, s[0], s[1], s[2], a[0], a[1], a[2], plan.theta_deg, plan.phi_deg
            )?;
        }
        Ok(())
    })?;
    files.done(&rel);
    Ok(())
}
