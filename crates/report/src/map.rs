//! The orchard map view: an inline SVG of an orchard in its data frame (UTM easting to the
//! right, northing up, one scale for both axes), and the self-contained HTML page that carries
//! it ([`orchard_report_html`]).
//!
//! - Trees are drawn as their polygons (canopy footprint or row segment) filled by a value —
//!   the detection count or the mass in kg ([`MapColour`]) — on a perceptually uniform ramp
//!   (viridis' five anchor colours, interpolated in sRGB), with a legend bar and ticks; a tree
//!   without that value is grey and hatched. Hovering a tree shows its row, number, detections,
//!   predicted count and mass (an SVG `<title>`, the browser's own tooltip: no script).
//! - Fruit are small dots; each row is labelled beyond its first tree, along the row.
//! - A scale bar (1, 2 or 5 × 10ᵏ m, about a fifth of the width), a north arrow and the UTM
//!   coordinates of the lower-left corner tie the drawing to the ground.
//!
//! Pixel positions are `x = m + (E − E_min)·s`, `y = m + (N_max − N)·s` with one scale `s`
//! [px/m] chosen so that the drawing fits [`MAP_MAX_WIDTH_PX`] × [`MAP_MAX_HEIGHT_PX`]. The text
//! is deterministic (fixed decimals), so the same trees give the same bytes.

use std::fmt::Write as _;

use crate::svg::{esc, fmt_num, nice_ticks};

/// Widest drawing [px].
pub const MAP_MAX_WIDTH_PX: f64 = 960.0;
/// Tallest drawing [px].
pub const MAP_MAX_HEIGHT_PX: f64 = 720.0;
/// Margin around the trees [px] (room for row labels).
const MARGIN_PX: f64 = 56.0;
/// Height of the legend strip under the map [px].
const LEGEND_PX: f64 = 64.0;
/// viridis at 0, ¼, ½, ¾, 1.
const RAMP: [[u8; 3]; 5] = [
    [0x44, 0x01, 0x54],
    [0x3b, 0x52, 0x8b],
    [0x21, 0x91, 0x8c],
    [0x5e, 0xc9, 0x62],
    [0xfd, 0xe7, 0x25],
];

/// One tree on the map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapTree {
    /// Row id.
    pub row: String,
    /// Tree number within the row.
    pub tree: u32,
    /// Outline in UTM (easting, northing) [m]; closed or not.
    pub polygon: Vec<[f64; 2]>,
    /// Detected fruit.
    pub detections: u32,
    /// Count predicted by the yield model, if any.
    pub predicted: Option<f64>,
    /// Fruit mass [kg], if known.
    pub mass_kg: Option<f64>,
}

/// What colours the trees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapColour {
    /// Detections per tree.
    Count,
    /// Fruit mass per tree [kg].
    MassKg,
}

impl MapColour {
    fn value(self, t: &MapTree) -> Option<f64> {
        match self {
            MapColour::Count => Some(f64::from(t.detections)),
            MapColour::MassKg => t.mass_kg.filter(|v| v.is_finite()),
        }
    }

    fn label(self) -> &'static str {
        match self {
            MapColour::Count => "detections per tree",
            MapColour::MassKg => "fruit mass per tree [kg]",
        }
    }

    fn id(self) -> &'static str {
        match self {
            MapColour::Count => "count",
            MapColour::MassKg => "mass",
        }
    }
}

/// The ramp colour of `t` ∈ [0, 1] as `#rrggbb`.
pub fn ramp_colour(t: f64) -> String {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (RAMP.len() - 1) as f64;
    let i = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - i as f64;
    let c: Vec<u8> = (0..3)
        .map(|k| {
            let (a, b) = (f64::from(RAMP[i][k]), f64::from(RAMP[i + 1][k]));
            (a + (b - a) * f).round() as u8
        })
        .collect();
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The hover text of a tree (lines joined by newlines).
pub fn tree_tooltip(t: &MapTree) -> String {
    let mut s = format!(
        "row {} · tree {}\ndetections {}",
        t.row, t.tree, t.detections
    );
    match t.predicted {
        Some(p) if p.is_finite() => {
            let _ = write!(s, "\npredicted {}", fmt_num(p, 1));
        }
        _ => s.push_str("\npredicted —"),
    }
    match t.mass_kg {
        Some(m) if m.is_finite() => {
            let _ = write!(s, "\nmass {} kg", fmt_num(m, 2));
        }
        _ => s.push_str("\nmass —"),
    }
    s
}

fn fnv(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// A "nice" length (1, 2 or 5 × 10ᵏ m) not above `target` [m].
fn nice_length(target: f64) -> f64 {
    if !(target > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&l| l <= target)
        .unwrap_or(p)
}

fn centroid(poly: &[[f64; 2]]) -> [f64; 2] {
    let n = poly.len().max(1) as f64;
    let s = poly
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n, s[1] / n]
}

/// The SVG map of `trees` and `fruit` (UTM metres), trees coloured by `colour` (see the module
/// doc).
pub fn orchard_map_svg(trees: &[MapTree], fruit: &[[f64; 2]], colour: MapColour) -> String {
    let pts = trees
        .iter()
        .flat_map(|t| t.polygon.iter())
        .chain(fruit.iter())
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in pts {
        b = [
            b[0].min(p[0]),
            b[1].max(p[0]),
            b[2].min(p[1]),
            b[3].max(p[1]),
        ];
    }
    if !b[0].is_finite() {
        return format!(
            "<svg class=\"orchard-map\" data-colour=\"{}\" xmlns=\"http://www.w3.org/2000/svg\" width=\"480\" height=\"60\" viewBox=\"0 0 480 60\"><text x=\"10\" y=\"35\" class=\"note\">No trees or fruit to map.</text></svg>",
            colour.id()
        );
    }
    let (dx, dy) = ((b[1] - b[0]).max(1.0), (b[3] - b[2]).max(1.0));
    let s = ((MAP_MAX_WIDTH_PX - 2.0 * MARGIN_PX) / dx)
        .min((MAP_MAX_HEIGHT_PX - 2.0 * MARGIN_PX - LEGEND_PX) / dy);
    let (w, h_map) = (dx * s + 2.0 * MARGIN_PX, dy * s + 2.0 * MARGIN_PX);
    let w = w.max(480.0);
    let h = h_map + LEGEND_PX;
    let px = |e: f64| MARGIN_PX + (e - b[0]) * s;
    let py = |n: f64| MARGIN_PX + (b[3] - n) * s;
    let f1 = |v: f64| fmt_num(v, 1);

    let values: Vec<f64> = trees.iter().filter_map(|t| colour.value(t)).collect();
    let (vmin, vmax) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &v| {
            (a.min(v), c.max(v))
        });
    let (lo, hi) = if values.is_empty() {
        (0.0, 1.0)
    } else if vmax > vmin {
        (vmin, vmax)
    } else {
        (vmin - 0.5, vmax + 0.5)
    };
    let norm = |v: f64| (v - lo) / (hi - lo);

    let mut body = String::new();
    // Trees.
    body.push_str("<g class=\"trees\">");
    for t in trees {
        let points: Vec<String> = t
            .polygon
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| format!("{},{}", f1(px(p[0])), f1(py(p[1]))))
            .collect();
        let fill = match colour.value(t) {
            Some(v) => ramp_colour(norm(v)),
            None => "url(#ID-nodata)".into(),
        };
        let _ = write!(
            body,
            "<polygon class=\"tree\" data-row=\"{}\" data-tree=\"{}\" points=\"{}\" fill=\"{}\"><title>{}</title></polygon>",
            esc(&t.row),
            t.tree,
            points.join(" "),
            fill,
            esc(&tree_tooltip(t))
        );
    }
    body.push_str("</g>");
    // Fruit.
    body.push_str("<g class=\"fruit\">");
    for p in fruit
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
    {
        let _ = write!(
            body,
            "<circle cx=\"{}\" cy=\"{}\" r=\"1.6\"/>",
            f1(px(p[0])),
            f1(py(p[1]))
        );
    }
    body.push_str("</g>");
    // Row labels: beyond the row's first tree, along the row (above it for a one-tree row).
    body.push_str("<g class=\"row-labels\">");
    let mut rows: Vec<&str> = trees.iter().map(|t| t.row.as_str()).collect();
    rows.sort_unstable();
    rows.dedup();
    for row in rows {
        let mut in_row: Vec<&MapTree> = trees
            .iter()
            .filter(|t| t.row == row && !t.polygon.is_empty())
            .collect();
        in_row.sort_by_key(|t| t.tree);
        let (Some(first), Some(last)) = (in_row.first(), in_row.last()) else {
            continue;
        };
        let (c0, c1) = (centroid(&first.polygon), centroid(&last.polygon));
        let (ux, uy) = (px(c0[0]) - px(c1[0]), py(c0[1]) - py(c1[1]));
        let len = ux.hypot(uy);
        let reach = first
            .polygon
            .iter()
            .map(|p| (px(p[0]) - px(c0[0])).hypot(py(p[1]) - py(c0[1])))
            .fold(0.0, f64::max);
        let (x, y) = if len > 1e-9 {
            let k = (reach + 18.0) / len;
            (px(c0[0]) + ux * k, py(c0[1]) + uy * k)
        } else {
            (px(c0[0]), py(c0[1]) - reach - 10.0)
        };
        let (x, y) = (x.clamp(16.0, w - 16.0), y.clamp(14.0, h_map - 6.0));
        let _ = write!(
            body,
            "<text class=\"row-label\" x=\"{}\" y=\"{}\" text-anchor=\"middle\" dominant-baseline=\"middle\">{}</text>",
            f1(x),
            f1(y),
            esc(row)
        );
    }
    body.push_str("</g>");
    // North arrow.
    let (nx, ny) = (w - 28.0, 18.0);
    let _ = write!(
        body,
        "<g class=\"north\"><path d=\"M{x} {y0} L{xl} {y1} L{x} {y2} L{xr} {y1} Z\"/><text x=\"{x}\" y=\"{yt}\" text-anchor=\"middle\">N</text></g>",
        x = f1(nx),
        y0 = f1(ny),
        xl = f1(nx - 6.0),
        xr = f1(nx + 6.0),
        y1 = f1(ny + 20.0),
        y2 = f1(ny + 15.0),
        yt = f1(ny + 32.0)
    );
    // Scale bar and the corner's coordinates.
    let len_m = nice_length((w - 2.0 * MARGIN_PX) / s / 5.0);
    let (sx, sy) = (MARGIN_PX, h_map - 18.0);
    let _ = write!(
        body,
        "<g class=\"scale-bar\" data-metres=\"{m}\"><path d=\"M{x0} {ya} V{y} H{x1} V{ya}\"/><text x=\"{xm}\" y=\"{yt}\" text-anchor=\"middle\">{m} m</text></g>",
        m = fmt_num(len_m, if len_m < 1.0 { 1 } else { 0 }),
        x0 = f1(sx),
        x1 = f1(sx + len_m * s),
        xm = f1(sx + len_m * s / 2.0),
        y = f1(sy),
        ya = f1(sy - 5.0),
        yt = f1(sy - 8.0)
    );
    let _ = write!(
        body,
        "<text class=\"corner\" x=\"{}\" y=\"{}\" text-anchor=\"end\">lower left: E {} m, N {} m (UTM)</text>",
        f1(w - 8.0),
        f1(h_map - 6.0),
        fmt_num(b[0], 1),
        fmt_num(b[2], 1)
    );
    // Legend: the ramp from the smallest to the largest value.
    let (lx, ly, lw) = (MARGIN_PX, h_map + 8.0, (w - 2.0 * MARGIN_PX).min(360.0));
    let stops: String = (0..=10)
        .map(|i| {
            let t = f64::from(i) / 10.0;
            format!(
                "<stop offset=\"{}\" stop-color=\"{}\"/>",
                fmt_num(t, 1),
                ramp_colour(t)
            )
        })
        .collect();
    let _ = write!(
        body,
        "<g class=\"legend\"><text x=\"{}\" y=\"{}\">{}</text><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"12\" fill=\"url(#ID-ramp)\"/>",
        f1(lx),
        f1(ly + 8.0),
        colour.label(),
        f1(lx),
        f1(ly + 14.0),
        f1(lw)
    );
    if !values.is_empty() {
        for v in nice_ticks(lo, hi, 5)
            .into_iter()
            .filter(|v| (lo..=hi).contains(v))
        {
            let x = lx + norm(v) * lw;
            let dec = if hi - lo < 5.0 { 2 } else { 0 };
            let _ = write!(
                body,
                "<path d=\"M{x} {y0} V{y1}\"/><text x=\"{x}\" y=\"{yt}\" text-anchor=\"middle\">{}</text>",
                fmt_num(v, dec),
                x = f1(x),
                y0 = f1(ly + 26.0),
                y1 = f1(ly + 30.0),
                yt = f1(ly + 42.0)
            );
        }
    } else {
        let _ = write!(
            body,
            "<text x=\"{}\" y=\"{}\">no tree has a value</text>",
            f1(lx),
            f1(ly + 42.0)
        );
    }
    let _ = write!(
        body,
        "<rect x=\"{}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"url(#ID-nodata)\"/><text x=\"{}\" y=\"{}\">no value</text></g>",
        f1(lx + lw + 16.0),
        f1(ly + 14.0),
        f1(lx + lw + 32.0),
        f1(ly + 24.0)
    );
    // Ids of this drawing's own (two maps on a page must not share them).
    let id = format!("map-{}-{:08x}", colour.id(), fnv(&body) as u32);
    let body = body.replace("#ID-", &format!("#{id}-"));
    format!(
        "<svg class=\"orchard-map\" data-colour=\"{c}\" xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" role=\"img\" aria-label=\"orchard map, trees coloured by {label}\">\
<defs><linearGradient id=\"{id}-ramp\">{stops}</linearGradient>\
<pattern id=\"{id}-nodata\" width=\"6\" height=\"6\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\"><rect width=\"6\" height=\"6\" fill=\"#d8d8d8\"/><path d=\"M0 0 V6\" stroke=\"#999\" stroke-width=\"2\"/></pattern></defs>\
<style>.orchard-map .tree{{stroke:#333;stroke-width:0.8}}.orchard-map .tree:hover{{stroke:#d62728;stroke-width:2}}.orchard-map .fruit circle{{fill:#e4572e;fill-opacity:0.85;stroke:#fff;stroke-width:0.3;pointer-events:none}}.orchard-map text{{font:12px system-ui,sans-serif;fill:#222}}.orchard-map .row-label{{font-weight:600;paint-order:stroke;stroke:#fff;stroke-width:3px}}.orchard-map .scale-bar path,.orchard-map .legend path{{fill:none;stroke:#222;stroke-width:1.2}}.orchard-map .north path{{fill:#222}}.orchard-map .corner{{font-size:10px;fill:#666}}</style>\
{body}</svg>",
        c = colour.id(),
        w = f1(w),
        h = f1(h),
        label = colour.label(),
    )
}

/// The content of an orchard report page (see [`orchard_report_html`]). Build it with
/// `OrchardReport { title: ..., trees: ..., ..Default::default() }`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrchardReport {
    /// Page title.
    pub title: String,
    /// A line under the title (tool, version, manifest...).
    pub subtitle: String,
    /// Summary cards: (label, value).
    pub cards: Vec<(String, String)>,
    /// The trees on the map.
    pub trees: Vec<MapTree>,
    /// Fruit positions, UTM (easting, northing) [m].
    pub fruit: Vec<[f64; 2]>,
    /// Column names of the per-tree table (empty: no table).
    pub table_header: Vec<String>,
    /// Rows of the per-tree table, already formatted.
    pub table_rows: Vec<Vec<String>>,
    /// Notes shown under the table (e.g. which mass the table gives).
    pub notes: Vec<String>,
}

const REPORT_CSS: &str = include_str!("../assets/report.css");

/// A self-contained HTML page (inline CSS and SVG; no script, no network) with the report's
/// cards, the orchard map coloured by count and — when any tree has a mass — by mass, and the
/// per-tree table.
pub fn orchard_report_html(r: &OrchardReport) -> String {
    let mut s = String::with_capacity(1 << 16);
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{}</title><style>{REPORT_CSS}</style></head><body><header><h1>{}</h1><div class=\"sub\">{}</div></header><main>",
        esc(&r.title),
        esc(&r.title),
        esc(&r.subtitle)
    );
    if !r.cards.is_empty() {
        s.push_str("<div class=\"cards\">");
        for (k, v) in &r.cards {
            let _ = write!(
                s,
                "<div class=\"card\"><div class=\"v\">{}</div><div class=\"k\">{}</div></div>",
                esc(v),
                esc(k)
            );
        }
        s.push_str("</div>");
    }
    s.push_str("<section id=\"orchard-map\"><h2>Orchard map</h2><p class=\"note\">UTM easting → , northing ↑, one scale for both axes. Hover a tree for its values; dots are detected fruit.</p>");
    s.push_str("<h3>Detections per tree</h3>");
    s.push_str(&orchard_map_svg(&r.trees, &r.fruit, MapColour::Count));
    if r.trees
        .iter()
        .any(|t| t.mass_kg.is_some_and(f64::is_finite))
    {
        s.push_str("<h3>Fruit mass per tree</h3>");
        s.push_str(&orchard_map_svg(&r.trees, &r.fruit, MapColour::MassKg));
    }
    s.push_str("</section>");
    if !r.table_header.is_empty() {
        s.push_str("<section id=\"orchard-trees\"><h2>Trees</h2><table><tr>");
        for h in &r.table_header {
            let _ = write!(s, "<th>{}</th>", esc(h));
        }
        s.push_str("</tr>");
        for row in &r.table_rows {
            s.push_str("<tr>");
            for c in row {
                let _ = write!(s, "<td>{}</td>", esc(c));
            }
            s.push_str("</tr>");
        }
        s.push_str("</table>");
        for n in &r.notes {
            let _ = write!(s, "<p class=\"note\">{}</p>", esc(n));
        }
        s.push_str("</section>");
    }
    s.push_str("</main><footer>Generated by fruitcloud · self-contained: no network needed to view it.</footer></body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trees() -> Vec<MapTree> {
        let (e0, n0) = (300_000.0, 4_615_000.0);
        let mut v = Vec::new();
        for (r, row) in ["r1", "r2"].iter().enumerate() {
            for t in 0..3u32 {
                let x = e0 + 2.0 * f64::from(t);
                let y = n0 + 4.0 * r as f64;
                v.push(MapTree {
                    row: row.to_string(),
                    tree: t + 1,
                    polygon: vec![
                        [x, y - 0.8],
                        [x + 1.8, y - 0.8],
                        [x + 1.8, y + 0.8],
                        [x, y + 0.8],
                    ],
                    detections: 10 * t + r as u32,
                    predicted: Some(12.5 * f64::from(t + 1)),
                    mass_kg: if t == 1 && r == 1 {
                        None
                    } else {
                        Some(0.5 + f64::from(t))
                    },
                });
            }
        }
        v
    }

    #[test]
    fn ramp_ends_and_middle() {
        assert_eq!(ramp_colour(0.0), "#440154");
        assert_eq!(ramp_colour(1.0), "#fde725");
        assert_eq!(ramp_colour(0.5), "#21918c");
        assert_eq!(ramp_colour(2.0), "#fde725");
        assert_eq!(ramp_colour(f64::NAN), "#440154");
    }

    #[test]
    fn nice_scale_lengths() {
        assert_eq!(nice_length(7.3), 5.0);
        assert_eq!(nice_length(19.0), 10.0);
        assert_eq!(nice_length(0.3), 0.2);
        assert_eq!(nice_length(2.0), 2.0);
    }

    #[test]
    fn map_has_trees_fruit_rows_legend_and_equal_scale() {
        let t = trees();
        let fruit = [[300_000.5, 4_615_000.1], [300_004.2, 4_615_004.3]];
        let svg = orchard_map_svg(&t, &fruit, MapColour::Count);
        assert_eq!(svg, orchard_map_svg(&t, &fruit, MapColour::Count));
        assert_eq!(svg.matches("<polygon class=\"tree\"").count(), 6);
        assert_eq!(svg.matches("<circle").count(), 2);
        assert_eq!(svg.matches("class=\"row-label\"").count(), 2);
        assert!(
            svg.contains(
                "<title>row r2 · tree 3\ndetections 21\npredicted 37.5\nmass 2.50 kg</title>"
            ),
            "{svg}"
        );
        assert!(svg.contains(">detections per tree</text>"));
        // Smallest count (0) darkest, largest (21) brightest.
        assert!(
            svg.contains("data-row=\"r1\" data-tree=\"1\" points")
                && svg.contains("fill=\"#440154\"")
        );
        assert!(svg.contains("fill=\"#fde725\""));
        // One scale: the first tree is 1.8 m by 1.6 m, so its pixel sides keep that ratio.
        let poly = svg.split("data-tree=\"1\" points=\"").nth(1).unwrap();
        let xy: Vec<(f64, f64)> = poly
            .split('"')
            .next()
            .unwrap()
            .split(' ')
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        let (wpx, hpx) = ((xy[1].0 - xy[0].0), (xy[0].1 - xy[2].1));
        assert!(hpx > 0.0, "north is up");
        assert!((wpx / hpx - 1.8 / 1.6).abs() < 0.02, "{wpx} {hpx}");
        // The scale bar is a nice number of metres, drawn at the same scale.
        assert!(
            svg.contains("class=\"scale-bar\" data-metres=\"1\""),
            "{svg}"
        );
    }

    #[test]
    fn mass_map_hatches_trees_without_mass() {
        let svg = orchard_map_svg(&trees(), &[], MapColour::MassKg);
        assert_eq!(
            svg.matches("fill=\"url(#map-mass-").count(),
            1 + 1 + 1,
            "{svg}"
        ); // tree, legend ramp, legend swatch
        assert!(svg.contains("mass —</title>"));
        assert!(svg.contains(">fruit mass per tree [kg]</text>"));
        let empty = orchard_map_svg(&[], &[], MapColour::Count);
        assert!(empty.contains("No trees or fruit"));
    }

    #[test]
    fn page_is_self_contained() {
        let r = OrchardReport {
            title: "Orchard <A>".into(),
            trees: trees(),
            fruit: vec![[300_001.0, 4_615_000.0]],
            table_header: vec!["row".into(), "tree".into()],
            table_rows: vec![vec!["r1".into(), "1".into()]],
            cards: vec![("trees".into(), "6".into())],
            ..Default::default()
        };
        let html = orchard_report_html(&r);
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<title>Orchard &lt;A&gt;</title>"));
        assert_eq!(html.matches("<svg class=\"orchard-map\"").count(), 2);
        assert!(!html.contains("<script"));
        assert!(
            !html.contains("http://")
                || html.matches("http://").count()
                    == html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count()
        );
        assert!(!html.contains("https://"));
    }
}
