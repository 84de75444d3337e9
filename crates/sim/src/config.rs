//! Every parameter of the simulator, with thesis-like defaults (P1 §2.3 for the MTLS, P4/P5 for
//! the orchard, METHODS §6 for the reflectance model). Serialized as the `[simulate]` section of
//! `fruitcloud params`; unknown keys are errors.

use serde::{Deserialize, Serialize};

/// The whole simulation: scene, reflectance model, MTLS, GNSS.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Master seed; every random draw derives from it (ChaCha8 streams keyed by purpose).
    pub seed: u64,
    /// The orchard row.
    pub scene: SceneConfig,
    /// The 905 nm reflectance model.
    pub reflectance: ReflectanceConfig,
    /// The mobile terrestrial laser scanner.
    pub mtls: MtlsConfig,
    /// The RTK-GNSS receiver.
    pub gnss: GnssConfig,
    /// The photo set (Fuji-SfM-like, `--cameras`).
    pub cameras: CameraConfig,
    /// Colours and lighting of every RGB render (photos and RGB-D colour).
    pub render: RenderConfig,
    /// Errors of the simulated instance segmenter (`masks/`).
    pub segmenter: SegmenterConfig,
    /// The dense structure-from-motion-like cloud (`sfm/cloud.ply`).
    pub sfm: SfmConfig,
    /// The Kinect v2-like RGB-D sensor (`--rgbd`).
    pub rgbd: RgbdConfig,
    /// The false-positive sources of a real row (`[simulate.clutter]`; off by default, `profile
    /// = "thesis"` or `fruitcloud simulate --clutter thesis` switches them on). Not written when
    /// off, so the default row's files stay byte for byte those without the section.
    #[serde(skip_serializing_if = "ClutterConfig::is_off")]
    pub clutter: ClutterConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            seed: 1,
            scene: SceneConfig::default(),
            reflectance: ReflectanceConfig::default(),
            mtls: MtlsConfig::default(),
            gnss: GnssConfig::default(),
            cameras: CameraConfig::default(),
            render: RenderConfig::default(),
            segmenter: SegmenterConfig::default(),
            sfm: SfmConfig::default(),
            rgbd: RgbdConfig::default(),
            clutter: ClutterConfig::default(),
        }
    }
}

impl SimConfig {
    /// A tiny scene (3 trees, 40 fruits each) that simulates in seconds: `fruitcloud demo`.
    pub fn demo() -> Self {
        let mut c = SimConfig::default();
        c.scene.trees = 3;
        c.scene.fruit.counts = vec![40, 35, 45];
        c.scene.canopy.leaves_per_tree = 4000;
        c.scene.canopy.top_height_m = 2.6;
        c
    }
}

/// The orchard row: trees along the local +y axis (north), the row centre line at x = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// Number of trees.
    pub trees: usize,
    /// Tree spacing along the row, drawn uniformly in `[min, max]` per gap [m].
    pub tree_spacing_m: [f64; 2],
    /// UTM easting, northing, height of the local origin (base of the first trunk) [m].
    pub utm_origin: [f64; 3],
    /// UTM zone (northern hemisphere).
    pub utm_zone: u8,
    /// The canopy and its leaves.
    pub canopy: CanopyConfig,
    /// The fruit.
    pub fruit: FruitConfig,
    /// Leaf displacement by the air flow of the `-af` passes.
    pub air: AirConfig,
    /// Half width of a flat ground band `|x| ≤ w` at z = 0 [m]; 0 = no ground (the thesis's
    /// per-tree clouds are cut above it).
    pub ground_half_width_m: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            trees: 11,
            tree_spacing_m: [0.9, 1.0],
            utm_origin: [300_500.0, 4_611_000.0, 250.0],
            utm_zone: 31,
            canopy: CanopyConfig::default(),
            fruit: FruitConfig::default(),
            air: AirConfig::default(),
            ground_half_width_m: 0.0,
        }
    }
}

/// Tall-spindle canopy: a central leader, scaffold branches with short laterals, leaves clustered
/// in spurs. The defaults were calibrated (`examples/calibrate.rs`, 5 trees, inner 3 scored, seeds
/// 1-2) so that the plain P4 steps localise 0.50-0.54 of the fruit from one side and 0.86 from
/// both (P5: 0.42-0.54 and 0.82-0.89) at the real 0.9-1.0 m spacing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CanopyConfig {
    /// Height of the lowest scaffold branch [m].
    pub base_height_m: f64,
    /// Top of the canopy (leader tip) [m].
    pub top_height_m: f64,
    /// Half width across the row at the canopy base [m] (tapers to 40 % at the top).
    pub half_width_m: f64,
    /// Half length along the row reached by branches [m] (neighbouring canopies interleave).
    pub half_length_m: f64,
    /// Trunk radius at the ground [m].
    pub trunk_radius_m: f64,
    /// Mean vertical spacing of scaffold branches [m].
    pub branch_spacing_m: f64,
    /// Mean spacing of the short laterals along a scaffold branch [m] (0 = none).
    pub lateral_spacing_m: f64,
    /// Maximum length of a lateral [m].
    pub lateral_length_m: f64,
    /// Leaves per tree (before a few are nudged off fruit).
    pub leaves_per_tree: usize,
    /// Leaves per spur, uniform in `[min, max]`.
    pub leaves_per_spur: [u32; 2],
    /// Radius of the leaf cluster around a spur [m].
    pub spur_radius_m: f64,
    /// Leaf disc radius mean and standard deviation [m].
    pub leaf_radius_m: [f64; 2],
    /// Leaf bend: curvature of the shading normal [1/m], uniform in `[min, max]`.
    pub leaf_bend_per_m: [f64; 2],
    /// Exponent biasing spurs to branch tips (0 = uniform along the branch).
    pub spur_tip_bias: f64,
    /// How strongly leaf normals lean upward (0 = isotropic).
    pub leaf_up_bias: f64,
    /// How strongly leaf normals lean outward across the row, toward the light of the alleys
    /// (0 = isotropic).
    pub leaf_outward_bias: f64,
}

impl Default for CanopyConfig {
    fn default() -> Self {
        CanopyConfig {
            base_height_m: 0.55,
            top_height_m: 3.5,
            half_width_m: 0.75,
            half_length_m: 0.85,
            trunk_radius_m: 0.045,
            branch_spacing_m: 0.12,
            lateral_spacing_m: 0.1,
            lateral_length_m: 0.4,
            leaves_per_tree: 12_000,
            leaves_per_spur: [5, 10],
            spur_radius_m: 0.06,
            leaf_radius_m: [0.032, 0.005],
            leaf_bend_per_m: [6.0, 18.0],
            spur_tip_bias: 0.0,
            leaf_up_bias: 0.3,
            leaf_outward_bias: 0.6,
        }
    }
}

/// Apples as spheres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FruitConfig {
    /// Fruits per tree, cycled when there are more trees (default: the field counts of
    /// LFuji-air, METHODS §1.3).
    pub counts: Vec<u32>,
    /// Radius mean and standard deviation [m].
    pub radius_m: [f64; 2],
    /// Height of fruit centres: mean, standard deviation [m] (truncated to `height_range_m`).
    pub height_m: [f64; 2],
    /// Allowed height range of fruit centres [m].
    pub height_range_m: [f64; 2],
    /// Fruit centres lie within `|x| ≤` this of the row centre line [m].
    pub cross_row_half_m: f64,
    /// Shell bias: `|x|` is drawn with density ∝ `|x|^shell_bias` (0 = uniform).
    pub shell_bias: f64,
    /// Share of fruit seeds that get one touching neighbour.
    pub pair_fraction: f64,
    /// Share of fruit seeds that get two touching neighbours.
    pub triple_fraction: f64,
}

impl Default for FruitConfig {
    fn default() -> Self {
        FruitConfig {
            counts: vec![139, 106, 139, 137, 94, 131, 119, 145, 139, 136, 159],
            radius_m: [0.040, 0.004],
            height_m: [1.35, 0.42],
            height_range_m: [0.45, 2.9],
            cross_row_half_m: 0.4,
            shell_bias: 2.0,
            pair_fraction: 0.18,
            triple_fraction: 0.06,
        }
    }
}

/// Forced air (the `-af` passes of LFuji-air): every leaf is shifted and tilted at random, anew
/// for each pass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AirConfig {
    /// Standard deviation of the leaf shift per axis [m].
    pub leaf_shift_m: f64,
    /// Standard deviation of the leaf tilt [deg].
    pub leaf_tilt_deg: f64,
}

impl Default for AirConfig {
    fn default() -> Self {
        AirConfig {
            leaf_shift_m: 0.03,
            leaf_tilt_deg: 30.0,
        }
    }
}

/// Apparent reflectance at 905 nm (METHODS §6):
/// `R = clip(ρ_obj · cos(α)^k · f_edge + N(0, σ), 0, 100)`,
/// `f_edge = 0.5 + 0.5 · min(d_edge / edge_width, 1)`; a share of edge returns are mixed pixels,
/// pushed back along the ray with R scaled down.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReflectanceConfig {
    /// Apple intrinsic ρ per fruit: mean, sd [%]; incidence exponent k.
    pub apple: MaterialConfig,
    /// Leaf intrinsic ρ per leaf.
    pub leaf: MaterialConfig,
    /// Wood intrinsic ρ per segment of `wood_segment_m`.
    pub wood: MaterialConfig,
    /// Ground intrinsic ρ per 0.5 m tile.
    pub ground: MaterialConfig,
    /// Length of wood segments sharing one ρ [m].
    pub wood_segment_m: f64,
    /// Width of the silhouette band with partial beam cover [m].
    pub edge_width_m: f64,
    /// Per-point noise standard deviation [%].
    pub noise_sd: f64,
    /// Share of edge returns (inside the edge band) that become mixed pixels.
    pub mixed_pixel_fraction: f64,
    /// Mixed pixels are pushed back along the ray by U(min, max) [m].
    pub mixed_push_m: [f64; 2],
    /// Mixed pixels' R is multiplied by U(min, max).
    pub mixed_factor: [f64; 2],
    /// Global calibration factor of the sensor's reflectivity byte: every apparent reflectance
    /// is multiplied by it before clipping (1 = the calibrated sensor; another unit or an aged
    /// window reads a few percent off: the domain-shift suite uses 0.90-1.10).
    pub scale: f64,
}

/// One material's intrinsic reflectance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialConfig {
    /// Mean intrinsic ρ [%].
    pub rho_mean: f64,
    /// Standard deviation of ρ between objects [%].
    pub rho_sd: f64,
    /// Incidence exponent k of `cos(α)^k`.
    pub k: f64,
    /// Per-point noise standard deviation of this material [%]; `None` = the common
    /// `noise_sd`. Waxy apple skin returns a specular share near normal incidence that makes its
    /// apparent reflectance much more variable point to point than matte leaves or bark.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_sd: Option<f64>,
}

impl Default for MaterialConfig {
    fn default() -> Self {
        MaterialConfig {
            rho_mean: 50.0,
            rho_sd: 5.0,
            k: 1.0,
            noise_sd: None,
        }
    }
}

/// METHODS §6's model, re-calibrated for the whole P4 pipeline: §6 gives apples ρ ~ N(66.7, 3)
/// and per-point noise N(0, 3) for every material, measured without the false-positive step.
/// With those values the points of a fruit that pass R ≥ 60 % have a mean R̄ ≈ 64 %, below P4's
/// false-positive threshold R̄ ≥ 65.25 %, so S+M2+FPr dropped ~70 % of the apples it had found
/// (demo recall 0.23). P4's threshold implies a fatter upper tail on the fruit: here apples have
/// ρ ~ N(68, 3) and their own per-point noise N(0, 8) (specular skin), leaves and wood keep §6's
/// values, so the class statistics stay those of P4 Table 1 and the thesis pipeline with its
/// thresholds finds most of the fruit again (numbers in the sim crate docs / issue notes).
impl Default for ReflectanceConfig {
    fn default() -> Self {
        ReflectanceConfig {
            apple: MaterialConfig {
                rho_mean: 68.0,
                rho_sd: 3.0,
                k: 1.0,
                noise_sd: Some(8.0),
            },
            leaf: MaterialConfig {
                rho_mean: 48.5,
                rho_sd: 4.0,
                k: 1.4,
                noise_sd: None,
            },
            wood: MaterialConfig {
                rho_mean: 41.0,
                rho_sd: 17.0,
                k: 1.0,
                noise_sd: None,
            },
            ground: MaterialConfig {
                rho_mean: 25.0,
                rho_sd: 6.0,
                k: 1.0,
                noise_sd: None,
            },
            wood_segment_m: 0.15,
            edge_width_m: 0.003,
            noise_sd: 3.0,
            mixed_pixel_fraction: 0.01,
            mixed_push_m: [0.02, 0.20],
            mixed_factor: [0.2, 0.8],
            scale: 1.0,
        }
    }
}

/// The MTLS: a VLP-16 mounted vertically (sensor Z forward, Y up, X left of travel) on a
/// platform moving along the row (P1 §2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MtlsConfig {
    /// Forward speed [m/s].
    pub speed_m_s: f64,
    /// Rotation rate [rpm] (600 = 10 Hz).
    pub rpm: f64,
    /// Distance of the sensor path from the row centre line [m].
    pub distance_from_row_m: f64,
    /// Sensor heights of H1 and H2 above the ground [m].
    pub heights_m: [f64; 2],
    /// Lever arms τ (sensor → antenna, sensor frame) of H1 and H2 [m].
    pub lever_arms_m: [[f64; 3]; 2],
    /// Extra path before the first and after the last tree, beyond the canopy and the ±15° beam
    /// fan [m].
    pub run_in_m: f64,
    /// Range noise standard deviation [m].
    pub range_noise_m: f64,
    /// Maximum range; farther surfaces give no return [m].
    pub max_range_m: f64,
    /// Minimum range; nearer surfaces give no return [m].
    pub min_range_m: f64,
    /// UTC start of the first pass [Unix s]; later passes start `pass_gap_s` after the previous
    /// one ends. Default 2018-08-01 08:10:00 UTC (LFuji-air was scanned in August 2018).
    pub start_unix_s: f64,
    /// Gap between passes [s].
    pub pass_gap_s: f64,
    /// The pcap capture clock minus UTC [s] (the real GRAP capture: +2.992).
    pub pcap_clock_offset_s: f64,
    /// One position packet per this many data packets.
    pub position_packet_every: u32,
    /// Rotor azimuth at the start of a pass [deg].
    pub start_azimuth_deg: f64,
}

impl Default for MtlsConfig {
    fn default() -> Self {
        MtlsConfig {
            speed_m_s: 0.125,
            rpm: 600.0,
            distance_from_row_m: 2.4,
            heights_m: [1.8, 2.5],
            lever_arms_m: [[0.0, 1.768, 0.058], [0.0, 1.07, 0.058]],
            run_in_m: 0.3,
            range_noise_m: 0.005,
            max_range_m: 100.0,
            min_range_m: 0.5,
            start_unix_s: 1_533_111_000.0,
            pass_gap_s: 60.0,
            pcap_clock_offset_s: 0.0,
            position_packet_every: 5,
            start_azimuth_deg: 0.0,
        }
    }
}

/// The RTK-GNSS receiver (Leica GPS1200+, 20 Hz, P1 §2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GnssConfig {
    /// Output rate [Hz].
    pub rate_hz: f64,
    /// Horizontal noise standard deviation per axis [m].
    pub horizontal_noise_m: f64,
    /// Vertical noise standard deviation [m].
    pub vertical_noise_m: f64,
    /// Track recorded before and after each pass [s].
    pub margin_s: f64,
    /// Local time minus UTC written in the unused columns 2 and 6 of GRAP TXT [h].
    pub local_utc_offset_h: f64,
}

impl Default for GnssConfig {
    fn default() -> Self {
        GnssConfig {
            rate_hz: 20.0,
            horizontal_noise_m: 0.01,
            vertical_noise_m: 0.015,
            margin_s: 2.0,
            local_utc_offset_h: 2.0,
        }
    }
}

/// The photo set, like Fuji-SfM (P3, P7): a Canon EOS 60D (APS-C, 22.3 × 14.9 mm, 5184 × 3456)
/// with an 18 mm lens, hand-held 3 m from the row centre, a position every 0.22 m along each
/// side, at each position a vertical sweep of pitches (636 photos for the default 11-tree row,
/// seed 1: 53 positions per side × 6 pitches; Fuji-SfM has 582).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width [pixels] (the focal length in pixels scales with it; 5184 = full size).
    pub width: u32,
    /// Image height [pixels] (3456 full size).
    pub height: u32,
    /// Sensor width [mm] (Canon EOS 60D, APS-C: 22.3).
    pub sensor_width_mm: f64,
    /// Focal length [mm].
    pub focal_mm: f64,
    /// Radial distortion `k1, k2` of the normalised radius (COLMAP `RADIAL`; `SIMPLE_RADIAL` when
    /// `k2 = 0`, `SIMPLE_PINHOLE` when both are 0).
    pub radial_k: [f64; 2],
    /// Distance of the camera positions from the row centre line [m].
    pub distance_from_row_m: f64,
    /// Spacing of the positions along the row [m].
    pub spacing_m: f64,
    /// Camera height above the ground [m].
    pub height_m: f64,
    /// Pitches of the vertical sweep at each position [deg, up positive].
    pub pitches_deg: Vec<f64>,
    /// Positions extend this far beyond the row's ends [m].
    pub run_in_m: f64,
    /// Sides photographed: any of `"E"`, `"W"`.
    pub sides: Vec<String>,
    /// Masks only (`fruitcloud simulate --cameras --masks-only`): the same masks, sidecars, truth
    /// masks, camera files and SfM cloud positions and labels as the full render, without
    /// `photos/` (primary rays and labels only: no shading, no shadow rays, no colour in the SfM
    /// cloud).
    pub masks_only: bool,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            width: 640,
            height: 427,
            sensor_width_mm: 22.3,
            focal_mm: 18.0,
            radial_k: [-0.05, 0.0],
            distance_from_row_m: 3.0,
            spacing_m: 0.22,
            height_m: 1.6,
            pitches_deg: vec![-20.0, -10.0, 0.0, 10.0, 20.0, 30.0],
            run_in_m: 0.0,
            sides: vec!["E".into(), "W".into()],
            masks_only: false,
        }
    }
}

/// Colours (8-bit sRGB albedos) and lighting of the RGB renders: Lambert shading under a sun with
/// cast shadows plus sky ambient, a Phong highlight on the waxy apple skin, sensor noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Fuji ground colour (yellow-green).
    pub apple_ground_rgb: [f64; 3],
    /// Fuji blush colour (red).
    pub apple_blush_rgb: [f64; 3],
    /// Share of the skin blushed, uniform per fruit in `[min, max]`.
    pub apple_blush: [f64; 2],
    /// Leaf colour.
    pub leaf_rgb: [f64; 3],
    /// Relative spread of a leaf's brightness (uniform ±).
    pub leaf_spread: f64,
    /// Bark colour.
    pub wood_rgb: [f64; 3],
    /// Ground (grass and soil) colour.
    pub ground_rgb: [f64; 3],
    /// Sky colour at the horizon and at the zenith.
    pub sky_rgb: [[f64; 3]; 2],
    /// Sun azimuth (clockwise from north) and elevation [deg].
    pub sun_az_el_deg: [f64; 2],
    /// Ambient (sky) share of the lighting.
    pub ambient: f64,
    /// Direct (sun) share of the lighting.
    pub direct: f64,
    /// Light let through by a leaf casting a shadow (0 = opaque).
    pub leaf_transmission: f64,
    /// Cast shadows (one shadow ray per lit pixel).
    pub shadows: bool,
    /// Apple highlight strength and Phong exponent.
    pub apple_specular: [f64; 2],
    /// Sensor noise, standard deviation per channel [8-bit levels].
    pub noise_sd: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            apple_ground_rgb: [196.0, 180.0, 84.0],
            apple_blush_rgb: [172.0, 38.0, 36.0],
            apple_blush: [0.45, 0.9],
            leaf_rgb: [58.0, 104.0, 40.0],
            leaf_spread: 0.2,
            wood_rgb: [98.0, 82.0, 68.0],
            ground_rgb: [104.0, 112.0, 66.0],
            sky_rgb: [[200.0, 214.0, 228.0], [120.0, 160.0, 215.0]],
            sun_az_el_deg: [135.0, 50.0],
            ambient: 0.4,
            direct: 0.75,
            leaf_transmission: 0.15,
            shadows: true,
            apple_specular: [0.25, 40.0],
            noise_sd: 2.0,
        }
    }
}

/// Errors of the simulated instance segmenter (a Mask R-CNN stand-in, P7 §2): what `masks/`
/// holds, while `truth/masks/` is error-free. Sizes are relative to an instance's equivalent
/// radius `r = √(area/π)`, so the errors look the same at every resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmenterConfig {
    /// Probability of missing a fully visible fruit.
    pub miss_rate: f64,
    /// Extra miss probability per unit of occluded share (`p = miss_rate + this·(1 − share)`).
    pub miss_occluded: f64,
    /// Fruits with a smaller visible share are always missed.
    pub min_visible_share: f64,
    /// Fruits with fewer visible pixels are always missed.
    pub min_pixels: u32,
    /// Probability that two touching detected fruits come out as one instance.
    pub merge_rate: f64,
    /// False blobs on foliage per photo (Poisson mean).
    pub false_blobs_per_photo: f64,
    /// Radius of a false blob relative to an apple's image radius at that depth, uniform.
    pub false_blob_radius: [f64; 2],
    /// Standard deviation of an instance's erosion (< 0) / dilation (> 0), relative to `r`.
    pub border_sd: f64,
    /// Probability that a pixel on an instance's border flips (in or out).
    pub border_flip: f64,
    /// Score of a fully visible detection, before noise.
    pub score_max: f64,
    /// Score lost per unit of occluded share.
    pub score_occluded: f64,
    /// Standard deviation of the (one-sided) score noise.
    pub score_sd: f64,
    /// Score of false blobs, uniform in `[min, max]`.
    pub false_blob_score: [f64; 2],
}

impl Default for SegmenterConfig {
    fn default() -> Self {
        SegmenterConfig {
            miss_rate: 0.04,
            miss_occluded: 0.3,
            min_visible_share: 0.05,
            min_pixels: 4,
            merge_rate: 0.3,
            false_blobs_per_photo: 1.0,
            false_blob_radius: [0.5, 1.0],
            border_sd: 0.08,
            border_flip: 0.15,
            score_max: 0.995,
            score_occluded: 0.3,
            score_sd: 0.02,
            false_blob_score: [0.5, 0.97],
        }
    }
}

/// The dense SfM-like cloud: the surfaces the photos see, on a voxel grid, kept where at least
/// `min_views` photos sample the voxel (a point needs ≥ 2 views to be triangulated), with the
/// mean colour of its samples and Gaussian position noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SfmConfig {
    /// Voxel (point spacing) [m] (3.5 mm gives ~900 points per visible apple, the mean of the
    /// P7 reference model's point counts).
    pub spacing_m: f64,
    /// Photos that must sample a voxel.
    pub min_views: u32,
    /// Position noise per axis [m].
    pub noise_m: f64,
    /// Pixel stride of the samples taken from each photo (0 = automatic: one sample per
    /// `spacing_m` at the row centre).
    pub pixel_stride: u32,
    /// Also write `sfm/cloud.txt`, the Fuji-SfM text format (`x y z R G B` rows).
    pub write_txt: bool,
    /// Keep at most this many points (0 = all): a uniform random subset of the cloud (seeded,
    /// in the cloud's order), so the points kept are those of the whole cloud.
    pub max_points: usize,
}

impl Default for SfmConfig {
    fn default() -> Self {
        SfmConfig {
            spacing_m: 0.0035,
            min_views: 2,
            noise_m: 0.002,
            pixel_stride: 0,
            write_txt: true,
            max_points: 0,
        }
    }
}

/// A Kinect v2-like RGB-D sensor (KFuji, P2/P6): a ToF depth + IR camera (512 × 424, 70.6° ×
/// 60°) and a colour camera (1920 × 1080, 84.1° × 53.8°) 52 mm beside it, on a platform along
/// both sides of the row. IR intensity `E = gain · ρ · cos θ / R²` (ρ the object's intrinsic
/// reflectance, θ the incidence angle, R the range from the sensor) [raw 16-bit counts].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RgbdConfig {
    /// Depth/IR image size [pixels].
    pub depth_size: [u32; 2],
    /// Depth camera `fx, fy, cx, cy` [pixels] (COLMAP `PINHOLE`).
    pub depth_intrinsics: [f64; 4],
    /// Colour image size [pixels].
    pub color_size: [u32; 2],
    /// Colour camera `fx, fy, cx, cy` [pixels].
    pub color_intrinsics: [f64; 4],
    /// Colour camera centre in the depth camera frame (x right, y down, z forward) [m].
    pub color_offset_m: [f64; 3],
    /// Distance of the sensor from the row centre line [m].
    pub distance_from_row_m: f64,
    /// Sensor heights [m]; one capture per height at each position.
    pub heights_m: Vec<f64>,
    /// Spacing of the capture positions along the row [m].
    pub spacing_m: f64,
    /// Sides captured: any of `"E"`, `"W"`.
    pub sides: Vec<String>,
    /// Valid depth range `[min, max]` [m]; outside it the depth is 0 (invalid).
    pub range_m: [f64; 2],
    /// Depth noise `a + b·z²` [m, m⁻¹].
    pub depth_noise: [f64; 2],
    /// IR gain: counts for ρ = 1 [fraction], cos θ = 1, R = 1 m.
    pub ir_gain: f64,
    /// IR noise standard deviation [counts].
    pub ir_noise_sd: f64,
    /// Pixels with a lower IR intensity get no depth (too little signal) [counts].
    pub min_ir: f64,
    /// A ground-truth box is written for fruit with at least this share visible in the colour
    /// image.
    pub box_min_visible_share: f64,
}

impl Default for RgbdConfig {
    fn default() -> Self {
        RgbdConfig {
            depth_size: [512, 424],
            depth_intrinsics: [365.0, 365.0, 256.0, 212.0],
            color_size: [1920, 1080],
            color_intrinsics: [1064.0, 1064.0, 960.0, 540.0],
            color_offset_m: [-0.052, 0.0, 0.0],
            distance_from_row_m: 1.8,
            heights_m: vec![1.2, 2.2],
            spacing_m: 0.5,
            sides: vec!["E".into(), "W".into()],
            range_m: [0.5, 4.5],
            depth_noise: [0.0015, 0.0015],
            ir_gain: 30_000.0,
            ir_noise_sd: 40.0,
            min_ir: 60.0,
            box_min_visible_share: 0.1,
        }
    }
}

/// Which false-positive sources `[simulate.clutter]` switches on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ClutterProfile {
    /// None: the clean row of METHODS §6 (the default; every existing fixture).
    #[default]
    None,
    /// Every source of [`ClutterConfig`] with its knob; the defaults of the knobs are the values
    /// calibrated so that the plain P4 pipeline on H1 E+W reproduces P4 Table 2's false-positive
    /// pattern and P5 Table 2's FS → FPr step (`benches/cluster/fp-calibration.md`).
    Thesis,
}

impl std::str::FromStr for ClutterProfile {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" | "off" => Ok(ClutterProfile::None),
            "thesis" => Ok(ClutterProfile::Thesis),
            _ => Err(format!("clutter profile {s:?}: expected none or thesis")),
        }
    }
}

/// The false positives of a real row, which the clean simulator lacks (issue 17): on LFuji-air
/// the P4 false-positive thresholds cut FDR_L from 15.6 % to 9.8 % at the same Success_L (P4
/// Table 2), while on the clean simulator 80-89 % of the clusters are fruit before any filter.
/// Every source is physical; each knob set to 0 switches its source off. Everything is drawn
/// from its own random streams, so a row with clutter has the same trees, fruit and leaves as
/// the row without. Labels: leaves stay `LEAF`, twigs `WOOD`, hardware and tags `OTHER`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClutterConfig {
    /// `none` (default) or `thesis`.
    pub profile: ClutterProfile,
    /// Share of leaf spurs whose leaves are glossy (young, waxy leaves of the shoot tips, wet
    /// leaves): a specular lobe adds `lobe · cos(α)^lobe_exponent` to their apparent
    /// reflectance, so they read as bright as fruit, but only near normal incidence — bright
    /// patches of a few cm on neighbouring leaves, fruit-sized blobs after DBSCAN.
    pub glossy_spur_share: f64,
    /// Peak of a glossy leaf's lobe at normal incidence [%], uniform per spur in `[min, max]`.
    pub glossy_leaf_lobe: [f64; 2],
    /// Share of wood segments with a lobe (smooth young bark, wet bark).
    pub glossy_wood_share: f64,
    /// Peak of a glossy wood segment's lobe [%], uniform in `[min, max]`.
    pub glossy_wood_lobe: [f64; 2],
    /// Exponent `n` of the lobe's `cos(α)^n` (its width: n = 20 halves it at 15°).
    pub lobe_exponent: f64,
    /// Bright twigs per tree: water sprouts and pruning stubs with pale, smooth bark, straight
    /// cylinders hanging off the scaffolds in the canopy volume.
    pub twigs_per_tree: u32,
    /// Twig radius, uniform in `[min, max]` [m] (3-8 mm).
    pub twig_radius_m: [f64; 2],
    /// Twig length, uniform in `[min, max]` [m].
    pub twig_length_m: [f64; 2],
    /// Twig intrinsic ρ: mean, sd [%] (pale bark reads like fruit).
    pub twig_rho: [f64; 2],
    /// One trellis post every this many trees (0 = none), between two trunks, plus one beyond
    /// each end of the row: wooden, concrete or galvanised posts, a bright stripe where the
    /// beam meets them square and a cut top.
    pub post_every_trees: u32,
    /// Post radius, uniform in `[min, max]` [m] (8-12 cm posts).
    pub post_radius_m: [f64; 2],
    /// Post height above the ground [m].
    pub post_height_m: f64,
    /// Post intrinsic ρ: mean, sd [%], one per post.
    pub post_rho: [f64; 2],
    /// Heights of the trellis wires along the row centre line [m] (empty = none).
    pub wire_heights_m: Vec<f64>,
    /// Wire radius [m] (2-4 mm wires).
    pub wire_radius_m: f64,
    /// Wire ρ: mean, sd [%], one per 0.5 m (galvanised steel, specular where it faces the beam).
    pub wire_rho: [f64; 2],
    /// Height of the drip line along the row centre line [m] (0 = none).
    pub drip_height_m: f64,
    /// Drip-line radius [m] (16 mm polyethylene tube).
    pub drip_radius_m: f64,
    /// Drip-line ρ: mean, sd [%] (black tube, glossy).
    pub drip_rho: [f64; 2],
    /// Spacing of the drippers (emitters) on the line [m] (0 = none): small bulges.
    pub dripper_spacing_m: f64,
    /// Dripper radius [m].
    pub dripper_radius_m: f64,
    /// Dripper ρ: mean, sd [%].
    pub dripper_rho: [f64; 2],
    /// Tree tags and labels per tree (retro-reflective markers and labels on the scaffolds).
    pub tags_per_tree: u32,
    /// Tag radius [m] (round cards).
    pub tag_radius_m: f64,
    /// Tag ρ: mean, sd on the sensor's byte scale; above 100 is a retro-reflector (VLP-16
    /// bytes 101-255), clipped to 255.
    pub tag_rho: [f64; 2],
    /// Incidence exponent `k` of posts, wires, drip line and drippers.
    pub hardware_k: f64,
    /// Incidence exponent `k` of tags (retro-reflective sheeting has a flat angular response).
    pub tag_k: f64,
    /// Subsurface scattering in the fruit flesh: 905 nm light penetrates apple tissue several
    /// mm before it scatters back, so a return from an apple comes from inside the skin, from a
    /// depth that varies from pulse to pulse — its range is pushed back by `max(0, N(mean, sd))`
    /// [m] (`[0, 0]` = off). Real fruit caps are therefore thicker along the beam than a
    /// surface: with a pure surface the one-sided caps that pass R ≥ 60 % are so flat that a
    /// quarter of them fall under P4's Ψ ≥ 0.46 and its false-positive thresholds remove fruit,
    /// while on LFuji-air they keep Success_L (P4 Table 2).
    pub apple_subsurface_m: [f64; 2],
}

impl ClutterConfig {
    /// Whether the clutter is off (the profile `none`).
    pub fn is_off(&self) -> bool {
        self.profile == ClutterProfile::None
    }

    /// The calibrated thesis profile (the knobs' defaults, switched on).
    pub fn thesis() -> Self {
        ClutterConfig {
            profile: ClutterProfile::Thesis,
            ..ClutterConfig::default()
        }
    }
}

impl Default for ClutterConfig {
    fn default() -> Self {
        ClutterConfig {
            profile: ClutterProfile::None,
            glossy_spur_share: 0.055,
            glossy_leaf_lobe: [15.0, 35.0],
            glossy_wood_share: 0.05,
            glossy_wood_lobe: [20.0, 40.0],
            lobe_exponent: 20.0,
            twigs_per_tree: 20,
            twig_radius_m: [0.003, 0.008],
            twig_length_m: [0.08, 0.25],
            twig_rho: [68.0, 6.0],
            post_every_trees: 5,
            post_radius_m: [0.04, 0.06],
            post_height_m: 3.2,
            post_rho: [55.0, 12.0],
            wire_heights_m: vec![1.0, 2.0, 3.0],
            wire_radius_m: 0.0015,
            wire_rho: [75.0, 10.0],
            drip_height_m: 0.4,
            drip_radius_m: 0.008,
            drip_rho: [30.0, 5.0],
            dripper_spacing_m: 0.5,
            dripper_radius_m: 0.012,
            dripper_rho: [45.0, 10.0],
            tags_per_tree: 1,
            tag_radius_m: 0.025,
            tag_rho: [200.0, 30.0],
            hardware_k: 1.0,
            tag_k: 0.5,
            apple_subsurface_m: [0.003, 0.006],
        }
    }
}
