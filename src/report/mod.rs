//! The morning report of a results directory: `index.html` (inline SVG figures, no network,
//! no script needed to see them) and `summary.md`, from the Parquet tables only. The figures
//! are in `figures`, the charts they are made of in `plot`, the table reading in `data`.
//!
//! Data flows store → fit → report: the report reads fits.parquet, it never fits.

pub mod compare;
pub mod data;
pub mod figures;
pub mod plot;

use crate::store::fits::quantity;
use figures::Drawing;
use std::fmt::Write;
use std::path::Path;

/// What the sweep layer knows of the plan (the report itself reads tables only).
#[derive(Clone, Debug, Default)]
pub struct PlanStatus {
    pub sweep: String,
    pub planned: usize,
    pub missing: usize,
    pub orphans: usize,
}

pub struct Written {
    pub figures: usize,
    pub omitted: usize,
    pub warnings: Vec<String>,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Warnings a careful reader needs before trusting the figures.
/// A warning when the local slope d ln⟨R⟩/d ln t* of a point's replicas still drifts over
/// the last two thirds of the run (t* ≥ t*_max/3).
fn still_drifting(d: &data::Data, p: &data::Point, reps: &[&data::ReplicaRun]) -> Option<String> {
    let mut last: Vec<(f64, f64)> = vec![];
    for r in reps {
        last.extend(d.slopes.get(&r.row.run_id).into_iter().flatten().copied());
    }
    let tmax = last.iter().map(|x| x.0).fold(0.0, f64::max);
    let tail: Vec<f64> = last
        .iter()
        .filter(|x| x.0 >= tmax / 3.0 && x.1.is_finite())
        .map(|x| x.1)
        .collect();
    if tail.len() >= 4 {
        let (lo, hi) = tail
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if hi - lo > 0.2 {
            return Some(format!(
                "{}: the local slope d ln⟨R⟩/d ln t* still spans {:.2}–{:.2} over t* ≥ t*_max/3: not yet a scaling state",
                p.label(),
                lo,
                hi
            ));
        }
    }
    None
}

fn warnings(d: &data::Data) -> Vec<String> {
    let mut w = vec![];
    let few: Vec<String> = d
        .points()
        .iter()
        .filter(|(_, reps)| reps.len() < 3)
        .map(|(p, reps)| format!("{} ({})", p.label(), reps.len()))
        .collect();
    if !few.is_empty() {
        w.push(format!(
            "fewer than 3 replicas at {} of {} grid points: spreads and intervals are rough ({})",
            few.len(),
            d.points().len(),
            few.join(", ")
        ));
    }
    for (p, reps) in d.points() {
        let early: Vec<&&data::ReplicaRun> = reps
            .iter()
            .filter(|r| r.row.end_reason == "n_min" || r.row.end_reason == "box_limit")
            .collect();
        if !early.is_empty() {
            let first = early.iter().map(|r| r.row.t_final).fold(f64::INFINITY, f64::min);
            w.push(format!(
                "{}: {} of {} replicas ended at n_min or the box limit (first at t* = {}): later means are over survivors only",
                p.label(),
                early.len(),
                reps.len(),
                plot::short(first)
            ));
        }
        w.extend(still_drifting(d, &p, &reps));
    }
    let modes: std::collections::BTreeSet<String> = d
        .points()
        .iter()
        .map(|(p, _)| {
            if p.dynamics == "quasistatic" {
                "quasistatic (ε_K plays no role)".to_string()
            } else {
                format!("overdamped at ε_K = {}", p.eps_k)
            }
        })
        .collect();
    w.push(format!(
        "dynamics of the data: {}",
        modes.into_iter().collect::<Vec<_>>().join("; ")
    ));
    let unstable: Vec<String> = d
        .mechanics
        .iter()
        .filter(|m| !m.stable && m.tau_r.is_finite())
        .map(|m| {
            format!(
                "{} at t* = {} (G_static = {:.3e})",
                m.run_id,
                plot::short(m.t),
                m.g_static
            )
        })
        .collect();
    if !unstable.is_empty() {
        w.push(format!(
            "{} frozen states are not stable minima (saddles) and are left out of τ_r: {}",
            unstable.len(),
            unstable.join(", ")
        ));
    }
    w
}

fn fits_rows(d: &data::Data) -> Vec<[String; 6]> {
    d.fits
        .iter()
        .filter(|f| f.run_id.is_empty())
        .map(|f| {
            let v = if !f.value.is_finite() {
                "–".to_string()
            } else if f.estimate == "lower_bound" {
                format!("≥ {}", plot::short(f.value))
            } else {
                format!("{:.4}", f.value)
            };
            let ci = crate::store::fits::interval_text(f.ci_low, f.ci_high, plot::short);
            let at = |x: f64| if x.is_finite() { x.to_string() } else { "–".into() };
            if f.quantity == quantity::JAMMING {
                // the class is the result; the fraction behind it goes with the interval
                let why = format!("{v} of the replicas had z < 4 at some t*, interval {ci}");
                return [
                    f.quantity.clone(),
                    at(f.phi),
                    at(f.kappa),
                    f.note.clone(),
                    "–".into(),
                    why,
                ];
            }
            [f.quantity.clone(), at(f.phi), at(f.kappa), v, ci, f.note.clone()]
        })
        .collect()
}

/// The opening of a page of figures (self-contained: inline style, no network).
pub(crate) fn page_head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\nbody{{font-family:sans-serif;margin:1.5em;max-width:1400px;color:#222}}\nfigure{{display:inline-block;vertical-align:top;margin:0 1em 1.5em 0;width:620px}}\nfigure.pic{{width:490px}}\nfigure.panel{{width:330px}}\nfigcaption{{font-size:0.85em;color:#444}}\ntable{{border-collapse:collapse;font-size:0.85em}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}\n.warn{{color:#8a4b00}}\n</style></head><body>\n",
        escape(title)
    )
}

/// A figure with its caption and the data it drew (for checks), or the note of why not.
pub(crate) fn outcome_html(o: &Drawing) -> String {
    match o {
        Drawing::Drawn(f) => {
            let class = if f.id.starts_with("snapshot") {
                " class=\"pic\""
            } else if f.id.starts_with("histogram-") {
                " class=\"panel\""
            } else {
                ""
            };
            format!(
                "<figure id=\"{}\"{class}>{}<figcaption>{}</figcaption><script type=\"application/json\" class=\"figure-data\">{}</script></figure>\n",
                f.id,
                f.svg,
                escape(&f.caption),
                f.data.to_string().replace("</", "<\\/")
            )
        }
        Drawing::Omitted { title, why } => format!(
            "<p class=\"omitted\">Not drawn: {}: {}.</p>\n",
            escape(title),
            escape(why)
        ),
    }
}

/// Write `index.html` and `summary.md` of the results directory `dir` into `out`.
pub fn write(dir: &Path, out: &Path, plan: &PlanStatus) -> Result<Written, String> {
    // `out` is claimed first: a folder that is not a report's is refused before any work.
    // Reports written before ledgers existed lie at DIR/report and are taken over.
    let legacy: &[&str] = if out == dir.join("report") {
        &["index.html", "summary.md"]
    } else {
        &[]
    };
    let mut ledger = crate::store::owned::Ledger::claim(out, "report", legacy, &[])?;
    let d = data::load(dir)?;
    let page = Page::of(dir, &d, plan);
    let html = page.index_html();
    let md = page.summary_md();
    for (name, text) in [("index.html", &html), ("summary.md", &md)] {
        ledger.write(name, text.as_bytes())?;
    }
    let count = |drawn: bool| {
        page.outcomes
            .iter()
            .filter(|o| matches!(o, Drawing::Drawn(_)) == drawn)
            .count()
    };
    Ok(Written {
        figures: count(true),
        omitted: count(false),
        warnings: page.warnings,
    })
}

/// What the page and summary.md say, in the order they say it.
struct Page {
    dir: String,
    title: String,
    /// Grid points, replicas planned, done, failed, missing, engine time.
    counts: String,
    /// One line per grid point: what it is and how many replicas it has.
    points: Vec<String>,
    failures: Vec<String>,
    warnings: Vec<String>,
    /// The fits table's rows (quantity, φ, κ, value, interval, note).
    fits: Vec<[String; 6]>,
    outcomes: Vec<Drawing>,
}

impl Page {
    fn of(dir: &Path, d: &data::Data, plan: &PlanStatus) -> Page {
        let done = d.replicas.iter().filter(|r| r.row.status == "done").count();
        let failed: Vec<&data::ReplicaRun> = d.replicas.iter().filter(|r| r.row.status != "done").collect();
        let wall: f64 = d
            .replicas
            .iter()
            .map(|r| r.row.wall_seconds)
            .filter(|w| w.is_finite())
            .sum();
        let points = d.points();
        let title = if plan.sweep.is_empty() {
            dir.display().to_string()
        } else {
            plan.sweep.clone()
        };
        let orphans = if plan.orphans > 0 {
            format!(" ({} orphans of earlier manifests left out)", plan.orphans)
        } else {
            String::new()
        };
        let counts = format!(
            "{} grid points · replicas: {} planned, {done} done, {} failed, {} missing{orphans} · engine time used: {:.1} h ({:.0} s)",
            points.len(),
            plan.planned.max(d.replicas.len()),
            failed.len(),
            plan.missing,
            wall / 3600.0,
            wall
        );
        let failures = failed
            .iter()
            .map(|r| {
                format!(
                    "{} ({}, replica {}): {}",
                    r.row.run_id,
                    r.point.label(),
                    r.row.replica,
                    r.row.error
                )
            })
            .collect();
        Page {
            dir: dir.display().to_string(),
            title,
            counts,
            points: points
                .iter()
                .map(|(p, reps)| format!("{}: {} replicas", figures::describe(p), reps.len()))
                .collect(),
            failures,
            warnings: warnings(d),
            fits: fits_rows(d),
            outcomes: figures::all(d),
        }
    }

    fn summary_md(&self) -> String {
        let Page {
            dir,
            title,
            counts,
            failures,
            warnings: warn,
            fits: rows,
            outcomes,
            ..
        } = self;
        let mut md = String::new();
        let _ = writeln!(md, "# wetfoam report: {title}\n\n{counts}\n");
        for p in &self.points {
            let _ = writeln!(md, "- {p}");
        }
        if !failures.is_empty() {
            let _ = writeln!(md, "\n## Failed replicas\n");
            for f in failures {
                let _ = writeln!(md, "- {f}");
            }
        }
        let _ = writeln!(md, "\n## Warnings\n");
        for w in warn {
            let _ = writeln!(md, "- {w}");
        }
        let _ = writeln!(md, "\n## Fits\n");
        if rows.is_empty() {
            let _ = writeln!(md, "No fits.parquet: run `wetfoam fit {}` first.", dir);
        } else {
            let _ = writeln!(
                md,
                "| quantity | φ | κ | value | 95% interval | note |\n|---|---|---|---|---|---|"
            );
            for r in rows {
                let _ = writeln!(
                    md,
                    "| {} |",
                    r.iter().map(|c| c.replace('|', "/")).collect::<Vec<_>>().join(" | ")
                );
            }
        }
        let _ = writeln!(md, "\n## Figures\n");
        for o in outcomes {
            match o {
                Drawing::Drawn(f) => {
                    let _ = writeln!(md, "- {} (index.html#{})", f.title, f.id);
                }
                Drawing::Omitted { title, why } => {
                    let _ = writeln!(md, "- {title}: not drawn, {why}");
                }
            }
        }
        md
    }

    fn index_html(&self) -> String {
        let Page {
            title,
            counts,
            failures,
            warnings: warn,
            fits: rows,
            outcomes,
            ..
        } = self;
        let mut html = page_head(&format!("wetfoam report: {title}"));
        let _ = writeln!(
            html,
            "<h1>wetfoam report: {}</h1>\n<p>{}</p>",
            escape(title),
            escape(counts)
        );
        if !failures.is_empty() {
            let _ = writeln!(html, "<h2>Failed replicas</h2><ul>");
            for f in failures {
                let _ = writeln!(html, "<li>{}</li>", escape(f));
            }
            let _ = writeln!(html, "</ul>");
        }
        let _ = writeln!(html, "<h2>Warnings</h2><ul>");
        for w in warn {
            let _ = writeln!(html, "<li class=\"warn\">{}</li>", escape(w));
        }
        let _ = writeln!(html, "</ul><h2>Figures</h2>");
        for o in outcomes {
            html.push_str(&outcome_html(o));
        }
        let _ = writeln!(html, "<h2>Fits</h2>");
        if rows.is_empty() {
            let _ = writeln!(html, "<p>No fits.parquet: run <code>wetfoam fit</code> first.</p>");
        } else {
            let _ = writeln!(
                html,
                "<table><tr><th>quantity</th><th>φ</th><th>κ</th><th>value</th><th>95% interval</th><th>note</th></tr>"
            );
            for r in rows {
                let _ = writeln!(
                    html,
                    "<tr>{}</tr>",
                    r.iter().map(|c| format!("<td>{}</td>", escape(c))).collect::<String>()
                );
            }
            let _ = writeln!(html, "</table>");
        }
        let _ = writeln!(html, "</body></html>");
        html
    }
}
