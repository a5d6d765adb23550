//! `wetfoam report` checked as a person would see it, and against the tables it draws:
//! every figure holds as many marks as the data it draws, the fitted lines are the fits of
//! fits.parquet, figures without data are left out with a note, and headless Chromium
//! renders the page (not blank, no console errors).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use wetfoam::store::dataset::{column_f64, column_str, read_all};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_wetfoam");

fn sweep_fit_report(name: &str) -> (common::Scratch, PathBuf) {
    let d = common::scratch(&format!("report-{name}"));
    let m = d.join("tiny.toml");
    // long enough that the κ = 0.2 replicas pass τ_c and have a late window (α exists only
    // there), short enough to stay a few seconds
    let manifest = common::TINY_SWEEP
        .replace("t_end = 5.0", "t_end = 60.0")
        .replace("n_min = 40", "n_min = 10")
        .replace("n_log = 12", "n_log = 40");
    std::fs::write(&m, manifest).unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    for args in [vec!["fit", "--quiet"], vec!["report"]] {
        let o = Command::new(BIN).args(&args).arg(&out).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    (d, out)
}

struct Fig {
    svg: String,
    data: serde_json::Value,
}

/// The figures of index.html by id: their SVG and the data they say they drew.
fn figures(html: &str) -> BTreeMap<String, Fig> {
    let mut out = BTreeMap::new();
    for chunk in html.split("<figure id=\"").skip(1) {
        let id = chunk[..chunk.find('"').unwrap()].to_string();
        let svg = &chunk[chunk.find("<svg").unwrap()..chunk.find("</svg>").unwrap() + 6];
        let json_start = chunk.find("class=\"figure-data\">").unwrap() + "class=\"figure-data\">".len();
        let json = &chunk[json_start..json_start + chunk[json_start..].find("</script>").unwrap()];
        let data = serde_json::from_str(&json.replace("<\\/", "</")).unwrap();
        out.insert(
            id,
            Fig {
                svg: svg.to_string(),
                data,
            },
        );
    }
    out
}

/// Elements `tag` in the data part of an SVG (before the legend group).
fn count(svg: &str, tag: &str) -> usize {
    let data = data_part(svg);
    data.matches(&format!("<{tag} ")).count() + data.matches(&format!("<{tag}\n")).count()
}

/// What a chart draws before its legend: the grid, the axes and the data.
fn data_part(svg: &str) -> &str {
    svg.split("<g class=\"legend\">").next().unwrap()
}

/// The numeric attribute `name` of the element that starts `el`.
fn attr(el: &str, name: &str) -> Option<f64> {
    let el = &el[..el.find('>').unwrap_or(el.len())];
    let key = format!(" {name}=\"");
    let a = el.find(&key)? + key.len();
    el[a..a + el[a..].find('"')?].parse().ok()
}

/// The legend box of a chart (x0, y0, x1, y1), from the first rect of its group.
fn legend_box(svg: &str) -> Option<(f64, f64, f64, f64)> {
    let g = svg.split("<g class=\"legend\">").nth(1)?;
    let r = &g[g.find("<rect")?..];
    let (x, y) = (attr(r, "x")?, attr(r, "y")?);
    Some((x, y, x + attr(r, "width")?, y + attr(r, "height")?))
}

/// Every marker (centre and radius) and every vertex of a line or polygon that a chart
/// draws before its legend.
fn marks(svg: &str) -> Vec<(f64, f64, f64)> {
    let data = data_part(svg);
    let mut out = vec![];
    for c in data.split("<circle").skip(1) {
        out.push((attr(c, "cx").unwrap(), attr(c, "cy").unwrap(), attr(c, "r").unwrap()));
    }
    for tag in ["<polyline", "<polygon"] {
        for p in data.split(tag).skip(1) {
            let a = p.find("points=\"").unwrap() + 8;
            for xy in p[a..a + p[a..].find('"').unwrap()].split_whitespace() {
                let (x, y) = xy.split_once(',').unwrap();
                out.push((x.parse().unwrap(), y.parse().unwrap(), 0.0));
            }
        }
    }
    out
}

/// The conventions every chart keeps: no text under 12 px, and a legend box that covers
/// no marker and no vertex of the data. Returns how many figures have a legend.
fn assert_readable(figs: &BTreeMap<String, Fig>) -> usize {
    let mut legends = 0;
    for (id, f) in figs {
        for t in f.svg.split("<text").skip(1) {
            let px = attr(t, "font-size").unwrap_or_else(|| panic!("{id}: a text without a font size"));
            assert!(px >= 12.0, "{id}: text of {px} px");
        }
        if let Some((x0, y0, x1, y1)) = legend_box(&f.svg) {
            legends += 1;
            let m = marks(&f.svg);
            assert!(!m.is_empty(), "{id}: no data found before the legend");
            for (x, y, r) in m {
                assert!(
                    x + r < x0 || x - r > x1 || y + r < y0 || y - r > y1,
                    "{id}: the legend [{x0}, {x1}] × [{y0}, {y1}] covers a mark at ({x}, {y}) r {r}"
                );
            }
        }
    }
    legends
}

/// Vertex counts of every polyline in an SVG.
fn polylines(svg: &str) -> Vec<usize> {
    svg.split("<polyline")
        .skip(1)
        .map(|p| {
            let a = p.find("points=\"").unwrap() + 8;
            p[a..a + p[a..].find('"').unwrap()].split_whitespace().count()
        })
        .collect()
}

fn series<'a>(f: &'a Fig, kind: &str) -> Vec<&'a serde_json::Value> {
    f.data["series"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["kind"] == kind)
        .collect()
}

fn points(s: &serde_json::Value) -> Vec<(f64, f64)> {
    s["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// (quantity, φ, κ) → value of the per-point rows of fits.parquet.
fn point_fits(out: &Path) -> BTreeMap<(String, u64, u64), f64> {
    let b = read_all(&out.join("fits.parquet")).unwrap();
    let (q, id) = (column_str(&b, "quantity").unwrap(), column_str(&b, "run_id").unwrap());
    let (phi, kappa, v) = (
        column_f64(&b, "phi").unwrap(),
        column_f64(&b, "kappa").unwrap(),
        column_f64(&b, "value").unwrap(),
    );
    (0..q.len())
        .filter(|&i| id[i].is_empty() && phi[i].is_finite())
        .map(|i| ((q[i].clone(), phi[i].to_bits(), kappa[i].to_bits()), v[i]))
        .collect()
}

#[test]
fn every_figure_draws_its_data_and_the_fitted_lines_are_the_stored_fits() {
    let (_dir, out) = sweep_fit_report("figures");
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    let md = std::fs::read_to_string(out.join("report/summary.md")).unwrap();
    for fetch in ["src=\"http", "href=\"http", "<link", "url(http", "<script src"] {
        assert!(!html.contains(fetch), "the page must need no network: {fetch}");
    }
    let figs = figures(&html);
    let legends = assert_readable(&figs);
    assert!(legends >= 8, "{legends} figures with a legend");
    for id in [
        "growth-kappa0",
        "growth-kappa1",
        "count-kappa0",
        "slopes-kappa0",
        "distribution-kappa0",
        "distribution-last",
        "alpha-phi",
        "tau_c-phi",
        "z-kappa0",
        "z-kappa1",
        "snapshot-0-0",
    ] {
        assert!(figs.contains_key(id), "figure {id} missing; have {:?}", figs.keys());
    }
    // what the sweep lacks is said, not drawn empty
    for absent in ["G'(ω) and G''(ω)", "τ_r against age", "τ_c against φ − φ_c"] {
        assert!(html.contains(&format!("Not drawn: {absent}")), "{absent}");
        assert!(md.contains(absent), "{absent} in summary.md");
    }
    assert!(!figs.keys().any(|k| k.starts_with("moduli")));
    assert!(md.contains("8 planned, 8 done, 0 failed, 0 missing"), "{md}");
    assert!(
        html.contains("8 planned, 8 done, 0 failed, 0 missing"),
        "the page opens with the same counts"
    );

    // α against φ: one dot per grid point whose fitted α is finite, as in fits.parquet
    let fits = point_fits(&out);
    let alpha = &figs["alpha-phi"];
    let finite_alpha = fits
        .iter()
        .filter(|((q, _, _), v)| q == "alpha" && v.is_finite())
        .count();
    let drawn: usize = series(alpha, "ErrorBars").iter().map(|s| points(s).len()).sum();
    assert_eq!(drawn, finite_alpha);
    assert_eq!(
        count(&alpha.svg, "circle"),
        finite_alpha,
        "one dot per value in the SVG"
    );
    for s in series(alpha, "ErrorBars") {
        let k: f64 = s["label"].as_str().unwrap().trim_start_matches("κ = ").parse().unwrap();
        for (phi, v) in points(s) {
            assert_eq!(fits[&("alpha".to_string(), phi.to_bits(), k.to_bits())], v);
        }
    }

    // growth: each mean curve is a polyline of as many vertices as output times, and the
    // dashed lines have the slope α of fits.parquet
    let mut fit_lines = 0;
    for (ki, k) in [0.0f64, 0.2].into_iter().enumerate() {
        let g = &figs[&format!("growth-kappa{ki}")];
        let lines = polylines(&g.svg);
        for s in series(g, "Line") {
            let n = points(s).len();
            assert!(
                n > 5 && lines.contains(&n),
                "a curve of {n} points is not in the SVG ({lines:?})"
            );
        }
        for s in series(g, "Fit") {
            let label = s["label"].as_str().unwrap();
            let phi: f64 = label[label.find("φ = ").unwrap() + "φ = ".len()..label.len() - 1]
                .parse()
                .unwrap();
            let p = points(s);
            let slope = (p[1].1 / p[0].1).ln() / (p[1].0 / p[0].0).ln();
            let alpha = fits[&("alpha".to_string(), phi.to_bits(), k.to_bits())];
            assert!(
                (slope - alpha).abs() < 1e-9,
                "{label}: drawn slope {slope}, fitted {alpha}"
            );
            fit_lines += 1;
        }
    }
    assert!(fit_lines >= 1, "no fitted α line was drawn");

    // a configuration picture: one circle per bubble of that snapshot
    let snap = &figs["snapshot-0-0"];
    let bubbles = snap.data["bubbles"].as_u64().unwrap() as usize;
    assert_eq!(count(&snap.svg, "circle"), bubbles);
    let runs = read_all(&out.join("runs.parquet")).unwrap();
    let ids = column_str(&runs, "run_id").unwrap();
    let sizes: Vec<usize> = ids
        .iter()
        .map(|id| {
            let s = read_all(&out.join(format!("snapshots/{id}.parquet"))).unwrap();
            let t = column_f64(&s, "t_star").unwrap();
            t.iter().filter(|&&x| x == t[0]).count()
        })
        .collect();
    assert!(
        sizes.contains(&bubbles),
        "{bubbles} bubbles drawn; first snapshots hold {sizes:?}"
    );
    // a disk across the periodic boundary is drawn again where it enters (one image per
    // edge crossed, three at a corner), clipped to the box
    let images: Vec<usize> = ids
        .iter()
        .map(|id| {
            let s = read_all(&out.join(format!("snapshots/{id}.parquet"))).unwrap();
            let [t, lx, ly, x, y, r] = ["t_star", "lx", "ly", "x", "y", "radius"].map(|c| column_f64(&s, c).unwrap());
            (0..t.len())
                .filter(|&i| t[i] == t[0])
                .map(|i| {
                    let (px, py) = (x[i].rem_euclid(lx[i]), y[i].rem_euclid(ly[i]));
                    let ex = usize::from(px - r[i] < 0.0 || px + r[i] > lx[i]);
                    let ey = usize::from(py - r[i] < 0.0 || py + r[i] > ly[i]);
                    (1 + ex) * (1 + ey) - 1
                })
                .sum()
        })
        .collect();
    let drawn_images = snap.svg.matches("<use ").count();
    assert!(
        drawn_images > 0 && images.contains(&drawn_images),
        "{drawn_images} images drawn; the tables give {images:?}"
    );
    assert!(
        snap.svg.contains("clip-path=\"url(#snapshot-0-0-box)\""),
        "the disks are clipped to the box"
    );
    // the histograms table bins the distributions table's values, and the figure draws it
    let id = &ids[0];
    let raw = read_all(&out.join(format!("distributions/{id}.parquet"))).unwrap();
    let hist = read_all(&out.join(format!("histograms/{id}.parquet"))).unwrap();
    let (rt, rv) = (
        column_f64(&raw, "t_star").unwrap(),
        column_f64(&raw, "r_over_mean").unwrap(),
    );
    let [ht, lo, hi, c] = ["t_star", "bin_lo", "bin_hi", "count"].map(|k| column_f64(&hist, k).unwrap());
    for i in 0..ht.len() {
        let inside = (0..rt.len())
            .filter(|&k| rt[k] == ht[i] && rv[k] >= lo[i] - 1e-12 && rv[k] < hi[i] - 1e-12)
            .count();
        assert_eq!(inside as f64, c[i], "bin [{}, {}) at t* = {}", lo[i], hi[i], ht[i]);
    }
    let dist = &figs["distribution-kappa0"];
    assert!(series(dist, "Line").iter().all(|s| points(s).len() == 30));
    // small multiples: every grid point has a panel and its log view; the last time as a
    // dashed step line (two vertices a bin), the time before with Poisson bars, whose
    // squared half-width over the density is 1/(total × width), the same in every bin
    for pi in 0..4 {
        assert!(
            figs.contains_key(&format!("histogram-{pi}")) && figs.contains_key(&format!("histogram-{pi}-log")),
            "panel {pi}"
        );
    }
    assert!(!figs.contains_key("histogram-4"), "one panel per grid point, 4 points");
    let h = &figs["histogram-0"];
    assert_eq!(points(series(h, "Fit")[0]).len(), 60, "30 bins as steps");
    let bars = series(h, "ErrorBars")[0];
    let ratio: Vec<f64> = points(bars)
        .iter()
        .zip(bars["spread"].as_array().unwrap())
        .filter(|(p, _)| p.1 > 0.0)
        .map(|(p, s)| {
            let half = 0.5 * (s[1].as_f64().unwrap() - s[0].as_f64().unwrap());
            half * half / p.1
        })
        .collect();
    assert!(ratio.len() > 5);
    assert!(
        ratio.iter().all(|r| (r / ratio[0] - 1.0).abs() < 1e-9),
        "Poisson bars: {ratio:?}"
    );

    // rattlers are the hollow circles, as many as the snapshot table marks
    let hollow = snap
        .svg
        .split("<circle")
        .skip(1)
        .filter(|c| c[..c.find("/>").unwrap()].contains("fill=\"none\""))
        .count();
    let marked: Vec<usize> = ids
        .iter()
        .map(|id| {
            let s = read_all(&out.join(format!("snapshots/{id}.parquet"))).unwrap();
            let t = column_f64(&s, "t_star").unwrap();
            let r = s.column_by_name("rattler").unwrap();
            let r = r.as_any().downcast_ref::<arrow_array::BooleanArray>().unwrap();
            (0..t.len()).filter(|&i| t[i] == t[0] && r.value(i)).count()
        })
        .collect();
    assert_eq!(snap.data["rattlers"].as_u64().unwrap() as usize, hollow);
    assert!(
        marked.contains(&hollow),
        "{hollow} hollow circles; first snapshots mark {marked:?}"
    );
}

/// `compare` of a directory with itself: every curve drawn twice alike, every difference
/// zero; `--by kappa` splits it into its κ values.
#[test]
fn compare_of_a_directory_with_itself_shows_no_difference() {
    let (_dir, out) = sweep_fit_report("compare");
    let page = out.join("cmp");
    let o = Command::new(BIN)
        .args(["compare"])
        .arg(&out)
        .arg(&out)
        .arg("--out")
        .arg(&page)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains(", 0 quantities beyond"), "{text}");
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.ends_with(" ok") || l.ends_with("MOVED") || l.ends_with("no se"))
        .collect();
    assert!(rows.len() > 20, "{text}");
    assert!(rows.iter().all(|l| l.ends_with(" ok")), "{text}");
    let html = std::fs::read_to_string(page.join("index.html")).unwrap();
    let figs = figures(&html);
    for id in [
        "compare-r-0",
        "compare-n-0",
        "compare-z-0",
        "compare-p-0",
        "compare-alpha-phi",
        "compare-tau_c-phi",
    ] {
        assert!(figs.contains_key(id), "{id} missing: {:?}", figs.keys());
    }
    let lines = series(&figs["compare-r-0"], "Line");
    assert_eq!(lines.len(), 2);
    assert_eq!(points(lines[0]), points(lines[1]));
    assert!(points(lines[0]).len() > 5);
    assert!(assert_readable(&figs) >= 4);

    // the values of one axis as sides: κ = 0 against κ = 0.2, matched on φ
    let o = Command::new(BIN)
        .args(["compare", "--by", "kappa", "--out"])
        .arg(out.join("cmp-kappa"))
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        text.contains("kappa = 0 (reference column) against kappa = 0.2"),
        "{text}"
    );
    let html = std::fs::read_to_string(out.join("cmp-kappa/index.html")).unwrap();
    let figs = figures(&html);
    let lines = series(&figs["compare-r-0"], "Line");
    assert_eq!(lines.len(), 2, "one curve per κ");
    assert_ne!(points(lines[0]), points(lines[1]), "κ changes the growth");
    // one directory without --by is refused
    let o = Command::new(BIN).arg("compare").arg(&out).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("or one with --by"));
}

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser"].into_iter().find_map(|c| {
        let o = Command::new("which").arg(c).output().ok()?;
        o.status
            .success()
            .then(|| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
    })
}

/// A screenshot of `page` by headless Chromium; returns the PNG's size and Chromium's log.
fn screenshot(browser: &Path, page: &Path, png: &Path) -> (u64, String) {
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--window-size=1300,1800",
        ])
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (
        std::fs::metadata(png).unwrap().len(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn headless_chromium_renders_the_page_without_errors() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var("WETFOAM_CHROMIUM_REQUIRED").is_err(),
            "CI installed Chromium but it is not found"
        );
        eprintln!("SKIPPED: no chromium on this machine");
        return;
    };
    let (_dir, out) = sweep_fit_report("chromium");
    let page = std::fs::canonicalize(out.join("report/index.html")).unwrap();
    let (size, log) = screenshot(&browser, &page, &out.join("page.png"));
    // the control: an empty page of the same size
    let blank = out.join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>").unwrap();
    let (blank_size, _) = screenshot(
        &browser,
        &std::fs::canonicalize(&blank).unwrap(),
        &out.join("blank.png"),
    );
    assert!(
        size > 8 * blank_size,
        "the screenshot ({size} bytes) is hardly more than a blank page's ({blank_size} bytes)"
    );
    for line in log.lines() {
        assert!(
            !line.contains("CONSOLE") && !line.contains("Uncaught"),
            "page error: {line}"
        );
    }
    let dom = Command::new(&browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--dump-dom"])
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    let html = std::fs::read_to_string(&page).unwrap();
    assert_eq!(
        dom.matches("<svg").count(),
        html.matches("<svg").count(),
        "every figure reaches the rendered page"
    );
}

/// A sweep with a [mechanics] section: G'(ω), G''(ω) per age and τ_r against age are drawn
/// from the moduli and mechanics tables, point for point.
#[test]
fn mechanics_figures_draw_the_moduli_and_relaxation_times() {
    let d = common::scratch("report-mech");
    let m = d.join("m.toml");
    let manifest = r#"
schema_version = 1
[sweep]
name = "mech"
seed = 5
[model]
n = 150
t_end = 4.0
n_min = 30
kappa = 0.0
compress_time = 20.0
eps_k = 4e-3
[grid]
phi = [0.9]
replicas = 2
[output]
n_log = 8
[mechanics]
ages = [0.0, 4.0]
omega = { from = 1e-3, to = 10.0, n = 9 }
"#;
    std::fs::write(&m, manifest).unwrap();
    let out = d.join("out");
    common::sweep_ok(&m, &out, &[]);
    for args in [vec!["fit", "--quiet"], vec!["report"]] {
        let o = Command::new(BIN).args(&args).arg(&out).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    let figs = figures(&html);
    assert!(assert_readable(&figs) >= 2, "the moduli and τ_r figures have legends");
    let g = &figs["moduli-0"];
    let lines = series(g, "Line");
    assert_eq!(lines.len(), 2, "one G' curve per age");
    assert!(lines.iter().all(|s| points(s).len() == 9), "one point per ω");
    let dots: usize = series(g, "Points").iter().map(|s| points(s).len()).sum();
    assert_eq!(count(&g.svg, "circle"), dots, "G'' dots in the SVG");
    // G' = G'' is marked where the curves cross: one cross per sign change of G' − G'',
    // where both curves, interpolated in ln ω and ln G, meet the cross
    let interp = |c: &[(f64, f64)], w: f64| -> Option<f64> {
        c.windows(2).find(|p| p[0].0 <= w && w <= p[1].0).map(|p| {
            let s = (w.ln() - p[0].0.ln()) / (p[1].0.ln() - p[0].0.ln());
            (p[0].1.ln() + s * (p[1].1.ln() - p[0].1.ln())).exp()
        })
    };
    type Curve = Vec<(f64, f64)>;
    let pairs: Vec<(Curve, Curve)> = lines
        .iter()
        .zip(series(g, "Points"))
        .map(|(a, b)| (points(a), points(b)))
        .collect();
    let changes: usize = pairs
        .iter()
        .map(|(a, b)| {
            let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x.1 - y.1).collect();
            d.windows(2).filter(|w| w[0] * w[1] < 0.0).count()
        })
        .sum();
    let crosses: Vec<(f64, f64)> = series(g, "Crosses").iter().flat_map(|s| points(s)).collect();
    assert_eq!(crosses.len(), changes, "one cross per crossing of G' and G''");
    for &(w, gx) in &crosses {
        assert!(
            pairs.iter().any(|(a, b)| {
                let (ga, gb) = (interp(a, w), interp(b, w));
                ga.zip(gb)
                    .is_some_and(|(ga, gb)| ((ga - gx) / gx).abs() < 1e-9 && ((gb - gx) / gx).abs() < 1e-9)
            }),
            "the cross at ω = {w} is not where G' = G''"
        );
    }
    assert!(
        !crosses.is_empty(),
        "this sweep's moduli cross (a solid at low ω, viscous at high ω)"
    );
    // τ_r against age: the replica mean of the mechanics table at each age
    let tau = &figs["tau-r"];
    let drawn = points(series(tau, "Line")[0]);
    let mut by_age: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for e in std::fs::read_dir(out.join("mechanics")).unwrap() {
        let b = read_all(&e.unwrap().path()).unwrap();
        let (t, tr) = (column_f64(&b, "t_star").unwrap(), column_f64(&b, "tau_r").unwrap());
        let stable = b.column_by_name("stable").unwrap();
        let stable = stable.as_any().downcast_ref::<arrow_array::BooleanArray>().unwrap();
        for i in 0..t.len() {
            if tr[i].is_finite() && stable.value(i) {
                by_age.entry(t[i].to_bits()).or_default().push(tr[i]);
            }
        }
    }
    let expect: Vec<(f64, f64)> = by_age
        .into_iter()
        .map(|(t, v)| (f64::from_bits(t), v.iter().sum::<f64>() / v.len() as f64))
        .collect();
    assert_eq!(drawn, expect);
    // age 0 is among them, and the SVG draws every age (a symmetric log axis keeps 0)
    assert!(expect.iter().any(|p| p.0 == 0.0), "the sweep has age 0: {expect:?}");
    let curves: Vec<usize> = data_part(&tau.svg)
        .split("<polyline")
        .skip(1)
        .filter(|p| p[..p.find("/>").unwrap()].contains("stroke=\"#1F77B4\""))
        .map(|p| {
            let a = p.find("points=\"").unwrap() + 8;
            p[a..a + p[a..].find('"').unwrap()].split_whitespace().count()
        })
        .collect();
    assert_eq!(
        curves,
        [expect.len()],
        "the τ_r curve (the first colour) draws every age"
    );
    assert!(tau.data["x_symlog"].is_number());
}
