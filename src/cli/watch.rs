//! How `wetfoam sweep` shows a sweep in progress: on a terminal, a bar that advances by
//! cost (so that its ETA weighs the expensive replicas, which run first) with notes above
//! it; in a log, a timestamped line per replica and a heartbeat every `HEARTBEAT` while
//! long replicas run.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};
use wetfoam::sweep::expand::Replica;
use wetfoam::sweep::watch::{SweepWatch, TurnEnd};

/// How often a sweep whose log is not a terminal prints a progress line.
const HEARTBEAT: Duration = Duration::from_secs(180);

/// The bar's length: it advances by cost, in these units.
const UNITS: u64 = 10_000;

/// The replicas of the turn and what is known of their progress.
struct Board {
    /// run_id, point label, replica number and estimated cost of each replica to run.
    replicas: Vec<(String, String, usize, f64)>,
    total_cost: f64,
    /// Each running replica's cost times the fraction t*/t_end it has reached (f64 bits).
    partial: Vec<AtomicU64>,
    /// The same at its first report in this turn (a resumed replica starts part way), so
    /// that the ETA extrapolates only what this turn did; NaN bits before the first report.
    first: Vec<AtomicU64>,
    done_cost: Mutex<f64>,
}

/// The sum of costs kept as f64 bits, those not yet set (NaN) left out.
fn sum(costs: &[AtomicU64]) -> f64 {
    costs
        .iter()
        .map(|c| f64::from_bits(c.load(Ordering::Relaxed)))
        .filter(|c| !c.is_nan())
        .sum()
}

/// Below this fraction of the turn's cost done in the turn, the ETA is not extrapolated:
/// the first minutes of a replica say little about the rest.
const ETA_AFTER: f64 = 0.01;

impl Board {
    fn new(replicas: Vec<(String, String, usize, f64)>) -> Board {
        Board {
            total_cost: replicas.iter().map(|r| r.3).sum::<f64>().max(f64::MIN_POSITIVE),
            partial: replicas.iter().map(|_| AtomicU64::new(0)).collect(),
            first: replicas.iter().map(|_| AtomicU64::new(f64::NAN.to_bits())).collect(),
            done_cost: Mutex::new(0.0),
            replicas,
        }
    }
}

struct State {
    started: Instant,
    quiet: bool,
    tty: bool,
    pb: ProgressBar,
    board: OnceLock<Board>,
    done: AtomicUsize,
    failed: AtomicUsize,
    running: AtomicUsize,
    finished: AtomicBool,
}

impl State {
    fn counts(&self) -> String {
        let n = self.board.get().map_or(0, |b| b.replicas.len());
        let (d, f) = (self.done.load(Ordering::Relaxed), self.failed.load(Ordering::Relaxed));
        format!(
            "{}/{n} ended · {d} ok · {f} failed · {} running",
            d + f,
            self.running.load(Ordering::Relaxed)
        )
    }

    /// The fraction of the turn's cost done: ended replicas, plus the running ones' share.
    fn fraction(&self) -> f64 {
        let Some(b) = self.board.get() else { return 0.0 };
        (*b.done_cost.lock().expect("lock") + sum(&b.partial)) / b.total_cost
    }

    /// The fraction of the turn's cost done within this turn: `fraction` less what the
    /// resumed replicas had done before it.
    fn gained(&self) -> f64 {
        let Some(b) = self.board.get() else { return 0.0 };
        self.fraction() - sum(&b.first) / b.total_cost
    }

    /// Remaining time at the rate of this turn, once it has done `ETA_AFTER` of its cost.
    fn eta(&self) -> String {
        let (f, g) = (self.fraction(), self.gained());
        if g < ETA_AFTER {
            "not yet known".to_string()
        } else {
            wetfoam::sweep::select::duration(self.started.elapsed().as_secs_f64() * (1.0 - f) / g)
        }
    }

    /// How much of the turn's cost is done, in per cent.
    fn done(&self) -> String {
        format!("{:.1} % done", 100.0 * self.fraction())
    }

    fn stamp(&self) -> String {
        let s = self.started.elapsed().as_secs();
        format!("[+{:02}:{:02}:{:02}]", s / 3600, s / 60 % 60, s % 60)
    }

    fn log(&self, line: String) {
        if self.quiet {
        } else if self.tty {
            self.pb.println(line)
        } else {
            wetfoam::errln!("{line}")
        }
    }

    fn redraw(&self) {
        self.pb.set_position((self.fraction() * UNITS as f64) as u64);
        self.pb.set_message(format!("{} · ETA {}", self.counts(), self.eta()));
    }
}

/// The bar on a terminal, lines in a log, nothing with `--quiet`.
pub struct Shown {
    state: Arc<State>,
    heartbeat: Mutex<Option<std::thread::JoinHandle<()>>>,
}

impl Shown {
    pub fn new(quiet: bool) -> Shown {
        Shown::since(quiet, std::io::stderr().is_terminal(), Instant::now())
    }

    /// A watch whose turn began at `started`, drawn on a terminal when `tty`.
    fn since(quiet: bool, tty: bool, started: Instant) -> Shown {
        let pb = ProgressBar::new(UNITS);
        if quiet || !tty {
            pb.set_draw_target(ProgressDrawTarget::hidden());
        }
        pb.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {percent}% {msg} (by cost, and t*/t_end or the bubbles left)",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        Shown {
            state: Arc::new(State {
                started,
                quiet,
                tty,
                pb,
                board: OnceLock::new(),
                done: AtomicUsize::new(0),
                failed: AtomicUsize::new(0),
                running: AtomicUsize::new(0),
                finished: AtomicBool::new(false),
            }),
            heartbeat: Mutex::new(None),
        }
    }
}

impl SweepWatch for Shown {
    fn begin(&self, replicas: &[&Replica]) {
        let s = &self.state;
        let _ = s.board.set(Board::new(
            replicas
                .iter()
                .map(|r| (r.run_id.clone(), r.point_label(), r.replica, r.cost()))
                .collect(),
        ));
        s.redraw();
        // a log that is not a terminal gets a line every HEARTBEAT even while long replicas run
        if !s.tty && !s.quiet {
            let s = Arc::clone(s);
            *self.heartbeat.lock().expect("lock") = Some(std::thread::spawn(move || {
                let mut last = Instant::now();
                while !s.finished.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(200));
                    if last.elapsed() >= HEARTBEAT {
                        last = Instant::now();
                        s.log(format!("{} {} · {} · ETA {}", s.stamp(), s.counts(), s.done(), s.eta()));
                    }
                }
            }));
        }
    }

    fn started(&self, _k: usize) {
        self.state.running.fetch_add(1, Ordering::Relaxed);
        self.state.redraw();
    }

    fn advanced(&self, k: usize, fraction: f64) {
        let s = &self.state;
        if let Some(b) = s.board.get() {
            let c = (b.replicas[k].3 * fraction).to_bits();
            b.partial[k].store(c, Ordering::Relaxed);
            let _ = b.first[k].compare_exchange(f64::NAN.to_bits(), c, Ordering::Relaxed, Ordering::Relaxed);
        }
        s.redraw();
    }

    fn ended(&self, k: usize, how: TurnEnd<'_>, seconds: f64) {
        let s = &self.state;
        let Some(b) = s.board.get() else { return };
        let (id, point, replica, cost) = &b.replicas[k];
        b.partial[k].store(0, Ordering::Relaxed);
        s.running.fetch_sub(1, Ordering::Relaxed);
        *b.done_cost.lock().expect("lock") += cost;
        match how {
            TurnEnd::Done => {
                s.done.fetch_add(1, Ordering::Relaxed);
                if !s.tty {
                    s.log(format!(
                        "{} {} · done {id} {point} replica {replica} ({seconds:.1} s) · {} · ETA {}",
                        s.stamp(),
                        s.counts(),
                        s.done(),
                        s.eta()
                    ));
                }
            }
            TurnEnd::Suspended(t_star) => s.log(format!("  checkpointed {id} at t* = {t_star:.6}")),
            TurnEnd::Interrupted => s.log(format!("  stopped {id} while it prepared its packing (nothing kept)")),
            TurnEnd::Failed(e) => {
                s.failed.fetch_add(1, Ordering::Relaxed);
                s.log(format!("  FAILED {id} {point} replica {replica}: {e}"));
            }
            TurnEnd::StoreError(e) => s.log(format!("  STORE ERROR {id}: {e}")),
        }
        s.redraw();
    }

    fn note(&self, line: String) {
        self.state.log(line);
    }

    fn finish(&self) {
        self.state.finished.store(true, Ordering::Relaxed);
        if let Some(h) = self.heartbeat.lock().expect("lock").take() {
            let _ = h.join();
        }
        self.state.pb.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quiet watch of replicas of these costs, started `ago` seconds before now.
    fn watch(costs: &[f64], ago: u64) -> Shown {
        let w = Shown::since(true, false, Instant::now() - Duration::from_secs(ago));
        let replicas = costs
            .iter()
            .enumerate()
            .map(|(k, &c)| (format!("r{k}"), String::new(), k, c));
        let _ = w.state.board.set(Board::new(replicas.collect()));
        w
    }

    /// A replica resumed half way does not make the ETA short: only what this turn did
    /// is extrapolated, and not before it has done 1 % of the turn's cost.
    #[test]
    fn the_eta_extrapolates_only_what_this_turn_did() {
        let w = watch(&[1.0, 1.0], 1000);
        let s = &w.state;
        assert_eq!(s.eta(), "not yet known");
        w.advanced(0, 0.5);
        assert_eq!(s.done(), "25.0 % done");
        assert_eq!(s.eta(), "not yet known", "the resumed part is not this turn's work");
        w.advanced(0, 0.6);
        // 5 % of the cost in 1000 s, 70 % left: 14 000 s
        assert!((s.gained() - 0.05).abs() < 1e-12);
        assert_eq!(s.eta(), wetfoam::sweep::select::duration(14_000.0));
        // a fresh replica first reports its start (t* = 0), so all it does is this turn's
        w.advanced(1, 0.0);
        w.advanced(1, 0.1);
        assert!((s.gained() - 0.10).abs() < 1e-12, "{}", s.gained());
    }
}
