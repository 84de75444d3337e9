//! Agisoft Metashape / PhotoScan camera XML (`File › Export › Cameras`, `document` → `chunk`).
//!
//! - `sensors/sensor` (`type="frame"` or `"fisheye"`) with `resolution width height` and a
//!   `calibration` (the `class="adjusted"` one when several): `f` (or PhotoScan's `fx`, `fy`,
//!   `skew`), `cx`, `cy`, `k1`-`k4`, `p1`, `p2`, `b1`, `b2`. Since PhotoScan 1.3, `cx`, `cy` are
//!   offsets of the principal point from the image centre; files with `fx`/`fy` (PhotoScan ≤ 1.2)
//!   give them as absolute pixel coordinates and are converted (`f = fy`, `b1 = fx − fy`,
//!   `b2 = skew`, `cx −= w/2`, `cy −= h/2`).
//! - `cameras/camera` (also inside `group`) with `sensor_id`, `label` and `transform`: 16 numbers,
//!   the row-major 4×4 `chunk_from_camera` (Metashape's camera frame is x right, y down, z forward,
//!   like COLMAP's). A camera without a transform is not aligned: it is skipped and listed.
//!   With `component_id`, the component's `transform` (rotation, translation, scale) maps the
//!   camera's frame to the chunk first.
//! - `chunk/transform`: `rotation` (9, row-major), `translation` (3), `scale` (1) —
//!   `p_world = s·R·p_chunk + T`. For a geographic reference system the "world" is geocentric
//!   (ECEF) coordinates, as in Metashape.
//!
//! With a scale `s`, `world_from_camera = s·R·R_c·p + C` is a similarity; projection is invariant
//! to the camera frame's scale, so the rigid `camera_from_world` kept here has rotation
//! `(R·R_c)ᵀ` and the camera centre `C = s·R·t_c + T` (or the composition with a component).

use super::{Camera, CameraModel, CameraSet, Intrinsics, SkippedCamera};
use crate::error::{Error, Location, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use quick_xml::events::Event;
use std::collections::BTreeMap;
use std::path::Path;

/// A tiny element tree (name, attributes, text, children, byte offset).
#[derive(Debug, Default)]
struct Node {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    children: Vec<Node>,
    offset: u64,
}

impl Node {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    }
    fn child(&self, k: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == k)
    }
    fn all<'a>(&'a self, k: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == k)
    }
}

fn parse_tree(path: &Path, text: &str) -> Result<Node> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<Node> = vec![Node::default()];
    loop {
        let pos = reader.buffer_position();
        let ev = reader.read_event().map_err(|e| {
            Error::format(
                path,
                Location::Offset(pos),
                "well-formed XML",
                e.to_string(),
            )
        })?;
        let attrs = |e: &quick_xml::events::BytesStart| -> Result<Vec<(String, String)>> {
            let mut v = Vec::new();
            for a in e.attributes() {
                let a = a.map_err(|e| {
                    Error::format(
                        path,
                        Location::Offset(pos),
                        "a valid attribute",
                        e.to_string(),
                    )
                })?;
                let val = a.unescape_value().map_err(|e| {
                    Error::format(
                        path,
                        Location::Offset(pos),
                        "a valid attribute value",
                        e.to_string(),
                    )
                })?;
                v.push((
                    String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                    val.into_owned(),
                ));
            }
            Ok(v)
        };
        match ev {
            Event::Start(e) => stack.push(Node {
                name: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
                attrs: attrs(&e)?,
                offset: pos,
                ..Default::default()
            }),
            Event::Empty(e) => {
                let n = Node {
                    name: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
                    attrs: attrs(&e)?,
                    offset: pos,
                    ..Default::default()
                };
                stack.last_mut().unwrap().children.push(n);
            }
            Event::Text(t) => {
                let s = t.unescape().map_err(|e| {
                    Error::format(path, Location::Offset(pos), "valid text", e.to_string())
                })?;
                stack.last_mut().unwrap().text.push_str(&s);
            }
            Event::End(_) => {
                let n = stack.pop().unwrap();
                match stack.last_mut() {
                    Some(p) => p.children.push(n),
                    None => {
                        return Err(Error::format(
                            path,
                            Location::Offset(pos),
                            "matching tags",
                            "an unmatched end tag",
                        ));
                    }
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if stack.len() != 1 {
        return Err(Error::format(
            path,
            Location::None,
            "closed elements",
            "end of file inside an element",
        ));
    }
    Ok(stack.pop().unwrap())
}

fn numbers(path: &Path, n: &Node, count: usize) -> Result<Vec<f64>> {
    let v: Vec<f64> = n
        .text
        .split_whitespace()
        .map(|t| t.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            Error::format(
                path,
                Location::Offset(n.offset),
                format!("{count} numbers in <{}>", n.name),
                format!("{:?}", n.text.trim()),
            )
        })?;
    if v.len() != count || v.iter().any(|x| !x.is_finite()) {
        return Err(Error::format(
            path,
            Location::Offset(n.offset),
            format!("{count} finite numbers in <{}>", n.name),
            format!("{} values {:?}", v.len(), n.text.trim()),
        ));
    }
    Ok(v)
}

/// How far from orthonormal a rotation read from the XML may be (its files print 15+ digits).
const ROTATION_TOL: f64 = 1e-4;

/// A similarity `p_out = s·R·p_in + T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Translation [m].
    pub translation: [f64; 3],
    /// Scale.
    pub scale: f64,
}

impl Default for Similarity {
    fn default() -> Self {
        Similarity {
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            translation: [0.0; 3],
            scale: 1.0,
        }
    }
}

impl Similarity {
    fn r(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|i, j| self.rotation[i][j])
    }
    fn apply(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.r() * p * self.scale + Vector3::from(self.translation)
    }
}

fn read_similarity(path: &Path, n: &Node) -> Result<Similarity> {
    let mut s = Similarity::default();
    if let Some(r) = n.child("rotation") {
        let v = numbers(path, r, 9)?;
        s.rotation = [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]];
        // A non-rotation would later hang `UnitQuaternion::from_matrix` (it iterates until it
        // converges) and is no chunk transform anyway.
        if !super::is_rotation(&s.rotation, ROTATION_TOL) {
            return Err(Error::format(
                path,
                Location::Offset(r.offset),
                "a rotation matrix (orthonormal, determinant +1) in <rotation>",
                format!("{v:?}"),
            ));
        }
    }
    if let Some(t) = n.child("translation") {
        let v = numbers(path, t, 3)?;
        s.translation = [v[0], v[1], v[2]];
    }
    if let Some(k) = n.child("scale") {
        s.scale = numbers(path, k, 1)?[0];
        if s.scale <= 0.0 {
            return Err(Error::format(
                path,
                Location::Offset(k.offset),
                "a positive <scale>",
                format!("{}", s.scale),
            ));
        }
    }
    Ok(s)
}

struct Sensor {
    width: u32,
    height: u32,
    intr: Option<Intrinsics>,
    why: String,
}

fn read_sensor(path: &Path, n: &Node) -> Result<Sensor> {
    let res = n
        .child("resolution")
        .or_else(|| n.child("calibration").and_then(|c| c.child("resolution")));
    let dim = |k: &str| -> Result<u32> {
        res.and_then(|r| r.attr(k))
            .and_then(|v| v.parse::<u32>().ok())
            .filter(|&v| v > 0)
            .ok_or_else(|| {
                Error::format(
                    path,
                    Location::Offset(n.offset),
                    format!("<resolution {k}=\"...\"> in the sensor"),
                    "none",
                )
            })
    };
    let (width, height) = (dim("width")?, dim("height")?);
    let ty = n.attr("type").unwrap_or("frame");
    let model = match ty {
        "frame" => CameraModel::MetashapeFrame,
        "fisheye" => CameraModel::MetashapeFisheye,
        other => {
            return Ok(Sensor {
                width,
                height,
                intr: None,
                why: format!("sensor type {other:?} is not supported (frame, fisheye)"),
            });
        }
    };
    let cals: Vec<&Node> = n.all("calibration").collect();
    let cal = cals
        .iter()
        .find(|c| c.attr("class") == Some("adjusted"))
        .or(cals.first())
        .copied();
    let Some(cal) = cal else {
        return Ok(Sensor {
            width,
            height,
            intr: None,
            why: "sensor has no calibration".into(),
        });
    };
    let get = |k: &str| -> Result<Option<f64>> {
        match cal.child(k) {
            None => Ok(None),
            Some(c) => Ok(Some(numbers(path, c, 1)?[0])),
        }
    };
    let (w2, h2) = (width as f64 / 2.0, height as f64 / 2.0);
    let (f, mut cx, mut cy, mut b1, mut b2) = (
        get("f")?,
        get("cx")?.unwrap_or(0.0),
        get("cy")?.unwrap_or(0.0),
        get("b1")?.unwrap_or(0.0),
        get("b2")?.unwrap_or(0.0),
    );
    let f = match (f, get("fx")?, get("fy")?) {
        (Some(f), _, _) => f,
        (None, Some(fx), Some(fy)) => {
            // PhotoScan ≤ 1.2: absolute principal point, separate focal lengths.
            cx -= w2;
            cy -= h2;
            b1 += fx - fy;
            b2 += get("skew")?.unwrap_or(0.0);
            fy
        }
        _ => {
            return Err(Error::format(
                path,
                Location::Offset(cal.offset),
                "<f> (or <fx> and <fy>) in the calibration",
                "none",
            ));
        }
    };
    let k = |name| -> Result<f64> { Ok(get(name)?.unwrap_or(0.0)) };
    let params = vec![
        f,
        cx,
        cy,
        k("k1")?,
        k("k2")?,
        k("k3")?,
        k("k4")?,
        k("p1")?,
        k("p2")?,
        b1,
        b2,
    ];
    let intr = Intrinsics::new(model, params).map_err(|e| {
        Error::format(
            path,
            Location::Offset(cal.offset),
            "a valid calibration",
            e.to_string(),
        )
    })?;
    Ok(Sensor {
        width,
        height,
        intr: Some(intr),
        why: String::new(),
    })
}

/// Reads a Metashape/PhotoScan camera XML (the first chunk).
pub fn read_xml(path: &Path) -> Result<CameraSet> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let root = parse_tree(path, &text)?;
    let doc = root.child("document").ok_or_else(|| {
        Error::format(
            path,
            Location::Offset(0),
            "a <document> root element",
            "none",
        )
    })?;
    let chunk = doc.child("chunk").ok_or_else(|| {
        Error::format(
            path,
            Location::Offset(doc.offset),
            "a <chunk> in the document",
            "none",
        )
    })?;
    let world_from_chunk = match chunk.child("transform") {
        Some(t) => read_similarity(path, t)?,
        None => Similarity::default(),
    };
    let mut sensors = BTreeMap::new();
    if let Some(ss) = chunk.child("sensors") {
        for s in ss.all("sensor") {
            let id = s.attr("id").unwrap_or("").to_string();
            sensors.insert(id, read_sensor(path, s)?);
        }
    }
    let mut components = BTreeMap::new();
    if let Some(cs) = chunk.child("components") {
        for c in cs.all("component") {
            if let Some(t) = c.child("transform") {
                components.insert(
                    c.attr("id").unwrap_or("").to_string(),
                    read_similarity(path, t)?,
                );
            }
        }
    }
    let mut cams = Vec::new();
    fn collect<'a>(n: &'a Node, out: &mut Vec<&'a Node>) {
        for c in &n.children {
            match c.name.as_str() {
                "camera" => out.push(c),
                "group" => collect(c, out),
                _ => {}
            }
        }
    }
    if let Some(cs) = chunk.child("cameras") {
        collect(cs, &mut cams);
    }
    let mut out = CameraSet::default();
    for c in cams {
        let label = c.attr("label").unwrap_or("").to_string();
        let skip = |out: &mut CameraSet, reason: String| {
            out.skipped.push(SkippedCamera {
                name: label.clone(),
                reason,
            });
        };
        let Some(sid) = c.attr("sensor_id") else {
            skip(&mut out, "no sensor_id".into());
            continue;
        };
        let Some(sensor) = sensors.get(sid) else {
            return Err(Error::format(
                path,
                Location::Offset(c.offset),
                format!("camera {label:?}: a sensor_id listed in <sensors>"),
                sid.to_string(),
            ));
        };
        let Some(intr) = &sensor.intr else {
            skip(&mut out, sensor.why.clone());
            continue;
        };
        let Some(tn) = c.child("transform") else {
            skip(&mut out, "not aligned (no transform)".into());
            continue;
        };
        let m = numbers(path, tn, 16)?;
        let rc = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
        let tc = Vector3::new(m[3], m[7], m[11]);
        // The camera transform may carry a scale (rare); remove it.
        let sc = rc.determinant().cbrt();
        if !(sc.is_finite() && sc > 0.0) {
            return Err(Error::format(
                path,
                Location::Offset(tn.offset),
                format!("camera {label:?}: a rotation in <transform>"),
                format!("{m:?}"),
            ));
        }
        let rc = rc / sc;
        // Only a rotation times a scale is a camera pose; anything else would also make
        // `UnitQuaternion::from_matrix` below iterate without converging (fuzz metashape_xml
        // timeout-e74e…).
        let rows = [
            [rc[(0, 0)], rc[(0, 1)], rc[(0, 2)]],
            [rc[(1, 0)], rc[(1, 1)], rc[(1, 2)]],
            [rc[(2, 0)], rc[(2, 1)], rc[(2, 2)]],
        ];
        if !super::is_rotation(&rows, ROTATION_TOL) {
            return Err(Error::format(
                path,
                Location::Offset(tn.offset),
                format!("camera {label:?}: a rotation times a scale in <transform>"),
                format!("{m:?}"),
            ));
        }
        let mut centre = tc;
        let mut rot = rc;
        if let Some(comp) = c.attr("component_id").and_then(|id| components.get(id)) {
            centre = comp.apply(centre);
            rot = comp.r() * rot;
        }
        centre = world_from_chunk.apply(centre);
        rot = world_from_chunk.r() * rot;
        let q = UnitQuaternion::from_matrix(&rot.transpose());
        let t = -(q * centre);
        let iso = Isometry3::from_parts(Translation3::from(t), q);
        out.cameras.push(Camera::new(
            label,
            sensor.width,
            sensor.height,
            intr.clone(),
            iso,
        )?);
    }
    Ok(out)
}

/// Converts intrinsics to the Metashape frame model when exactly representable (COLMAP pinhole,
/// simple radial, radial, OpenCV, and full OpenCV without rational terms; the Metashape models
/// themselves). `None` otherwise (fisheye COLMAP models, FOV, thin prism).
pub fn to_metashape(intr: &Intrinsics, width: u32, height: u32) -> Option<Intrinsics> {
    let p = &intr.params;
    let (w2, h2) = (width as f64 / 2.0, height as f64 / 2.0);
    use CameraModel::*;
    // (fx, fy, cx, cy, k1, k2, k3, opencv p1, opencv p2)
    let v = match intr.model {
        MetashapeFrame | MetashapeFisheye => return Some(intr.clone()),
        SimplePinhole => [p[0], p[0], p[1], p[2], 0.0, 0.0, 0.0, 0.0, 0.0],
        Pinhole => [p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0, 0.0, 0.0],
        SimpleRadial => [p[0], p[0], p[1], p[2], p[3], 0.0, 0.0, 0.0, 0.0],
        Radial => [p[0], p[0], p[1], p[2], p[3], p[4], 0.0, 0.0, 0.0],
        OpenCv => [p[0], p[1], p[2], p[3], p[4], p[5], 0.0, p[6], p[7]],
        FullOpenCv if p[9] == 0.0 && p[10] == 0.0 && p[11] == 0.0 => {
            [p[0], p[1], p[2], p[3], p[4], p[5], p[8], p[6], p[7]]
        }
        _ => return None,
    };
    let [fx, fy, cx, cy, k1, k2, k3, cp1, cp2] = v;
    Some(Intrinsics {
        model: MetashapeFrame,
        params: vec![
            fy,
            cx - w2,
            cy - h2,
            k1,
            k2,
            k3,
            0.0,
            cp2,
            cp1,
            fx - fy,
            0.0,
        ],
    })
}

/// Writes a Metashape camera XML (document version 1.5.0, one chunk) for `cameras`, with
/// `world_from_chunk` as the chunk transform (camera transforms are written in chunk
/// coordinates). Cameras with equal size and intrinsics share a sensor. Fails for models that
/// Metashape cannot represent (see [`to_metashape`]).
pub fn write_xml(path: &Path, cameras: &[Camera], world_from_chunk: &Similarity) -> Result<()> {
    let mut sensors: Vec<(u32, u32, Intrinsics)> = Vec::new();
    let mut sid = Vec::with_capacity(cameras.len());
    for c in cameras {
        let ms = to_metashape(&c.intrinsics, c.width, c.height).ok_or_else(|| {
            Error::unsupported(path, format!("camera {:?}: model {} has no Metashape equivalent (use frame-type models: pinhole, radial, OpenCV)", c.image_name, c.intrinsics.model))
        })?;
        let key = (c.width, c.height, ms);
        let k = match sensors.iter().position(|s| *s == key) {
            Some(k) => k,
            None => {
                sensors.push(key);
                sensors.len() - 1
            }
        };
        sid.push(k);
    }
    if world_from_chunk.scale.is_nan() || world_from_chunk.scale <= 0.0 {
        return Err(Error::Invalid(format!(
            "chunk scale must be positive, got {}",
            world_from_chunk.scale
        )));
    }
    let r = world_from_chunk.r();
    let rt = r.transpose();
    let tw = Vector3::from(world_from_chunk.translation);
    pointcloud::atomic::write_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>")?;
        writeln!(w, "<document version=\"1.5.0\">")?;
        writeln!(w, "  <chunk label=\"Chunk 1\" enabled=\"true\">")?;
        writeln!(w, "    <sensors next_id=\"{}\">", sensors.len())?;
        for (i, (wd, ht, intr)) in sensors.iter().enumerate() {
            let ty = if intr.model == CameraModel::MetashapeFisheye {
                "fisheye"
            } else {
                "frame"
            };
            writeln!(
                w,
                "      <sensor id=\"{i}\" label=\"sensor {i}\" type=\"{ty}\">"
            )?;
            writeln!(w, "        <resolution width=\"{wd}\" height=\"{ht}\"/>")?;
            writeln!(w, "        <calibration type=\"{ty}\" class=\"adjusted\">")?;
            writeln!(w, "          <resolution width=\"{wd}\" height=\"{ht}\"/>")?;
            for (name, v) in intr.model.param_names().iter().zip(&intr.params) {
                if *name == "f" || *v != 0.0 {
                    writeln!(w, "          <{name}>{v:?}</{name}>")?;
                }
            }
            writeln!(w, "        </calibration>")?;
            writeln!(w, "      </sensor>")?;
        }
        writeln!(w, "    </sensors>")?;
        writeln!(
            w,
            "    <cameras next_id=\"{}\" next_group_id=\"0\">",
            cameras.len()
        )?;
        for (i, c) in cameras.iter().enumerate() {
            let wc = c.camera_from_world.inverse();
            let rwc = wc.rotation.to_rotation_matrix().into_inner();
            let cw = wc * Point3::origin();
            let rc = rt * rwc;
            let tc = rt * (cw.coords - tw) / world_from_chunk.scale;
            let label = xml_escape(super::image_stem(&c.image_name));
            writeln!(
                w,
                "      <camera id=\"{i}\" sensor_id=\"{}\" label=\"{label}\">",
                sid[i]
            )?;
            write!(w, "        <transform>")?;
            for row in 0..3 {
                for col in 0..3 {
                    write!(w, "{:?} ", rc[(row, col)])?;
                }
                write!(w, "{:?} ", tc[row])?;
            }
            writeln!(w, "0 0 0 1</transform>")?;
            writeln!(w, "      </camera>")?;
        }
        writeln!(w, "    </cameras>")?;
        writeln!(w, "    <transform>")?;
        let m = &world_from_chunk.rotation;
        writeln!(
            w,
            "      <rotation locked=\"false\">{:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?}</rotation>",
            m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]
        )?;
        let t = &world_from_chunk.translation;
        writeln!(
            w,
            "      <translation locked=\"false\">{:?} {:?} {:?}</translation>",
            t[0], t[1], t[2]
        )?;
        writeln!(
            w,
            "      <scale locked=\"false\">{:?}</scale>",
            world_from_chunk.scale
        )?;
        writeln!(w, "    </transform>")?;
        writeln!(w, "  </chunk>")?;
        writeln!(w, "</document>")?;
        Ok(())
    })?;
    Ok(())
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
