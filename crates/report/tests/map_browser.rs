//! The orchard map page ([`report::map::orchard_report_html`]) in headless Chromium: the DOM
//! after loading has every tree polygon with its hover text, the fruit dots, the row labels, the
//! legend and scale bar; the console has no error; the screenshot shows the ramp's colours.
//! Skipped with a message without chromium, unless `FRUITCLOUD_REQUIRE_PEERS=1`.

#[path = "../../../tests/browser/mod.rs"]
mod browser;
#[path = "../../../tests/support/mod.rs"]
mod support;

use report::map::{MapTree, OrchardReport, orchard_report_html, ramp_colour, tree_tooltip};

/// Three rows of eleven trees in UTM zone 31N, 4 m apart, 1.5 m tree spacing, with a few fruit
/// per tree.
fn orchard() -> (Vec<MapTree>, Vec<[f64; 2]>) {
    let (e0, n0) = (301_254.0, 4_615_730.0);
    let mut trees = Vec::new();
    let mut fruit = Vec::new();
    for r in 0..3u32 {
        for t in 0..11u32 {
            let x = e0 + 1.5 * f64::from(t);
            let y = n0 + 4.0 * f64::from(r);
            let polygon: Vec<[f64; 2]> = (0..12)
                .map(|k| {
                    let a = f64::from(k) * std::f64::consts::TAU / 12.0;
                    [x + 0.7 * a.cos(), y + 0.9 * a.sin()]
                })
                .collect();
            let detections = (7 * t + 3 * r) % 23;
            for k in 0..detections {
                let a = f64::from(k) * 2.4;
                fruit.push([x + 0.5 * a.cos(), y + 0.6 * a.sin()]);
            }
            trees.push(MapTree {
                row: format!("row{}", r + 1),
                tree: t + 1,
                polygon,
                detections,
                predicted: Some(f64::from(detections) * 1.3),
                mass_kg: (t != 4).then(|| f64::from(detections) * 0.16),
            });
        }
    }
    (trees, fruit)
}

#[test]
fn orchard_map_renders_in_headless_chromium() {
    let Some(chromium) = browser::chromium() else {
        return;
    };
    let (trees, fruit) = orchard();
    let page = OrchardReport {
        title: "fruitcloud orchard".into(),
        subtitle: "3 rows × 11 trees (synthetic)".into(),
        cards: vec![("trees".into(), "33".into())],
        trees: trees.clone(),
        fruit: fruit.clone(),
        table_header: vec!["row".into(), "tree".into(), "detections".into()],
        table_rows: trees
            .iter()
            .map(|t| vec![t.row.clone(), t.tree.to_string(), t.detections.to_string()])
            .collect(),
        notes: vec!["mass: Σ of the detected fruit's masses".into()],
    };
    let html = orchard_report_html(&page);
    assert_eq!(html, orchard_report_html(&page), "deterministic");
    let art = support::workspace_root().join("target/report-test");
    std::fs::create_dir_all(&art).unwrap();
    let path = art.join("orchard.html");
    std::fs::write(&path, &html).unwrap();
    let shot = art.join("orchard.png");
    let run = browser::run_page(&chromium, &path, &shot);

    let errors = browser::console_errors(&run.log);
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
    let dom = &run.dom;
    // Two maps (count, mass), each with every tree, every fruit and the three row labels.
    assert_eq!(dom.matches("<svg class=\"orchard-map\"").count(), 2);
    assert_eq!(
        dom.matches("<polygon class=\"tree\"").count(),
        2 * trees.len()
    );
    assert_eq!(dom.matches("<circle ").count(), 2 * fruit.len());
    for r in ["row1", "row2", "row3"] {
        assert_eq!(dom.matches(&format!(">{r}</text>")).count(), 2, "{r}");
    }
    // Hover text survives parsing (as the DOM serialises it).
    let tip = tree_tooltip(&trees[13]);
    assert!(tip.contains("row row2 · tree 3"));
    assert!(
        dom.contains(&format!("<title>{tip}</title>")),
        "no tooltip {tip:?}"
    );
    assert!(dom.contains("mass —</title>"), "tree without mass");
    assert!(
        dom.contains(">detections per tree</text>")
            && dom.contains(">fruit mass per tree [kg]</text>")
    );
    assert!(dom.contains("class=\"scale-bar\""));

    // The screenshot shows the ramp's darkest and brightest colours (the trees with the fewest
    // and most detections).
    let img = image::open(&shot).expect("decode screenshot").to_rgb8();
    let near = |hex: &str| {
        let c: Vec<i32> = (0..3)
            .map(|k| i32::from_str_radix(&hex[1 + 2 * k..3 + 2 * k], 16).unwrap())
            .collect();
        img.pixels()
            .filter(|p| (0..3).map(|k| (i32::from(p[k]) - c[k]).abs()).sum::<i32>() < 24)
            .count()
    };
    let (dark, bright) = (near(&ramp_colour(0.0)), near(&ramp_colour(1.0)));
    eprintln!(
        "screenshot {}: {dark} dark, {bright} bright ramp pixels",
        shot.display()
    );
    assert!(
        dark > 50 && bright > 50,
        "ramp colours missing: {dark} {bright}"
    );
}
