//! Observables (docs/model.md, "Derived quantities"): one `Sample` per output time, the size distribution and
//! configuration snapshots at selected times, and the output schedule.

use super::chord::chord_with_inverse;
use super::energy::{Overlap, forces, max_force};
use super::foam::Foam;
use super::gas::{ContinuousPhase, film_flux, free_perimeter};
use super::partition::NeighbourList;
use super::simd::Exec;
use super::stepper::StepStats;
use super::structure::{RattlerRule, Z_C, contacts, edges};

/// One row of the time series.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    pub t_star: f64,
    pub n: usize,
    pub mean_r: f64,
    /// ⟨R⟩ over non-rattlers (NaN when every bubble is a rattler).
    pub mean_r_nr: f64,
    pub mean_r2: f64,
    pub min_r: f64,
    pub max_r: f64,
    pub phi: f64,
    pub total_volume: f64,
    /// (Σ V − Σ V at t* = 0) / Σ V at t* = 0.
    pub volume_drift: f64,
    pub z: f64,
    pub z_minus_zc: f64,
    pub z_iso: f64,
    pub rattler_fraction: f64,
    pub backbone_contacts: usize,
    pub energy: f64,
    pub pressure: f64,
    pub shear_stress: f64,
    /// max_i |Σ_j F_ij| (quasistatic diagnostic).
    pub max_residual_force: f64,
    /// max residual force divided by the mean contact force.
    pub residual_rel: f64,
    /// mean_i |Σ_j F_ij| divided by the mean contact force.
    pub mean_residual_rel: f64,
    /// Bubbles removed since t* = 0.
    pub removed: usize,
    /// Step statistics since the previous sample.
    pub steps: StepStats,
    pub neighbour_builds: u64,
    /// The two gas-exchange channels and the film geometry at this time (`exchange`).
    pub exchange: Exchange,
}

/// How much gas moves through each channel, and the geometry of the films, at one time:
/// the paper's arguments for two timescales (film against continuous-phase exchange) and
/// for A ∝ Δφ^½ (film chords against overlaps).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Exchange {
    /// Σ over films of |dV/dt*| through the film (length² per unit t*).
    pub film: f64,
    /// Σ over bubbles of |dV/dt*| of the continuous-phase term (length² per unit t*).
    pub continuous: f64,
    /// Mean overlap R_i + R_j − d of overlapping pairs (length; NaN without any).
    pub mean_overlap: f64,
    /// Mean film chord A_ij of overlapping pairs (length; NaN without any).
    pub mean_chord: f64,
    /// Films whose chord is at its cap 2 min(R_i, R_j) (docs/model.md, "Gas exchange" choice in `chord`).
    pub capped_chords: usize,
}

/// The exchange of a configuration, in units of t* (K = 1, times R̄²: dV/dt* = R̄² dV/dt / K),
/// with the same chord and terms as the dynamics; `films` off counts no film flux.
pub fn exchange(foam: &Foam, pairs: &[super::partition::Pair], cp: &ContinuousPhase, films: bool) -> Exchange {
    let n = foam.len();
    let inv_r: Vec<f64> = foam.radius.iter().map(|r| 1.0 / r).collect();
    let mut covered = vec![0.0; n];
    let (mut film, mut overlap, mut chord_sum, mut count, mut capped) = (0.0, 0.0, 0.0, 0usize, 0usize);
    for p in pairs {
        let (i, j) = (p.i as usize, p.j as usize);
        let [dx, dy] = p.separation(&foam.pos, &foam.bx);
        let (ri, rj) = (foam.radius[i], foam.radius[j]);
        let Some(o) = Overlap::of(dx, dy, ri + rj) else {
            continue;
        };
        let a = chord_with_inverse(o.d2, o.inv_d, ri, rj);
        if o.d2 <= (ri * ri - rj * rj).abs() {
            capped += 1;
        }
        if films {
            film += film_flux(1.0, a, inv_r[i], inv_r[j]).abs();
        }
        overlap += ri + rj - o.d;
        chord_sum += a;
        count += 1;
        covered[i] += a;
        covered[j] += a;
    }
    let free: Vec<f64> = if cp.form == super::params::MeanField::FreePerimeter {
        foam.radius
            .iter()
            .zip(&covered)
            .map(|(&r, &c)| free_perimeter(r, c))
            .collect()
    } else {
        vec![]
    };
    let mut dvol = vec![0.0; n];
    let unit = ContinuousPhase { k: 1.0, ..*cp };
    unit.add(Exec::with_threads(1), &foam.radius, &foam.bx, &inv_r, &free, &mut dvol);
    let r2 = cp.mean_radius * cp.mean_radius;
    let per_pair = |x: f64| if count > 0 { x / count as f64 } else { f64::NAN };
    Exchange {
        film: film * r2,
        continuous: dvol.iter().map(|v| v.abs()).sum::<f64>() * r2,
        mean_overlap: per_pair(overlap),
        mean_chord: per_pair(chord_sum),
        capped_chords: capped,
    }
}

/// R/⟨R⟩ of every bubble at one time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Distribution {
    pub t_star: f64,
    pub r_over_mean: Vec<f64>,
}

/// Positions (wrapped into the box), radii and identities at one time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    pub t_star: f64,
    pub lx: f64,
    pub ly: f64,
    pub id: Vec<u32>,
    pub pos: Vec<[f64; 2]>,
    pub radius: Vec<f64>,
    /// Rattlers by the rule of docs/model.md, "Structure" (contacts with overlap above `contact_tol`).
    pub rattler: Vec<bool>,
}

/// Everything observed at one time; `force` is scratch.
#[allow(clippy::too_many_arguments)]
pub fn sample(
    t_star: f64,
    f0: f64,
    contact_tol: f64,
    foam: &Foam,
    list: &mut NeighbourList,
    initial_volume: f64,
    removed: usize,
    steps: StepStats,
    force: &mut Vec<[f64; 2]>,
) -> Result<Sample, super::partition::BoxTooSmall> {
    let n = foam.len();
    force.resize(n, [0.0; 2]);
    list.ensure(&foam.pos, &foam.radius, &foam.bx)?;
    let sums = forces::<true>(&foam.pos, &foam.radius, &foam.bx, &list.pairs, f0, force);
    let fmax = max_force(force);
    let c = contacts(&foam.pos, &foam.radius, &foam.bx, &list.pairs, contact_tol);
    let bb = RattlerRule::find(n, &edges(&c));
    let nf = n as f64;
    let mean_r = foam.radius.iter().sum::<f64>() / nf;
    let mean_r2 = foam.radius.iter().map(|r| r * r).sum::<f64>() / nf;
    let mean_r_nr = if bb.non_rattlers == 0 {
        f64::NAN
    } else {
        foam.radius
            .iter()
            .zip(&bb.rattler)
            .filter(|(_, r)| !**r)
            .map(|(r, _)| r)
            .sum::<f64>()
            / bb.non_rattlers as f64
    };
    let total_volume = foam.total_volume();
    let area = foam.bx.area();
    let mean_f = sums.mean_contact_force();
    let z = bb.z();
    Ok(Sample {
        t_star,
        n,
        mean_r,
        mean_r_nr,
        mean_r2,
        min_r: foam.radius.iter().cloned().fold(f64::INFINITY, f64::min),
        max_r: foam.radius.iter().cloned().fold(0.0, f64::max),
        phi: total_volume / area,
        total_volume,
        volume_drift: (total_volume - initial_volume) / initial_volume,
        z,
        z_minus_zc: z - Z_C,
        z_iso: bb.z_iso(),
        rattler_fraction: bb.rattler_fraction(),
        backbone_contacts: bb.contacts,
        energy: sums.energy,
        pressure: sums.virial / (2.0 * area),
        shear_stress: -sums.shear / area,
        max_residual_force: fmax,
        residual_rel: fmax / mean_f,
        mean_residual_rel: force.iter().map(|f| (f[0] * f[0] + f[1] * f[1]).sqrt()).sum::<f64>() / nf / mean_f,
        removed,
        steps,
        neighbour_builds: list.builds,
        exchange: Exchange::default(),
    })
}

pub fn distribution(t_star: f64, foam: &Foam) -> Distribution {
    let mean = foam.radius.iter().sum::<f64>() / foam.len() as f64;
    Distribution {
        t_star,
        r_over_mean: foam.radius.iter().map(|r| r / mean).collect(),
    }
}

/// The configuration at one time; `pairs` must be a current neighbour list of `foam`.
pub fn snapshot(t_star: f64, foam: &Foam, pairs: &[super::partition::Pair], contact_tol: f64) -> Snapshot {
    let c = contacts(&foam.pos, &foam.radius, &foam.bx, pairs, contact_tol);
    Snapshot {
        rattler: RattlerRule::find(foam.len(), &edges(&c)).rattler,
        t_star,
        lx: foam.bx.lx,
        ly: foam.bx.ly,
        id: foam.id.clone(),
        pos: foam.pos.iter().map(|&p| foam.bx.wrap(p)).collect(),
        radius: foam.radius.clone(),
    }
}

/// When to record, in coarsening time t*.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Schedule {
    /// Log-spaced sample times between `t_first` and t_end (count).
    pub n_log: usize,
    pub t_first: f64,
    /// Linear sample interval (0 = none).
    pub dt_linear: f64,
    pub distribution_times: Vec<f64>,
    pub snapshot_times: Vec<f64>,
    /// Also record a distribution and a snapshot of the final state.
    pub final_state: bool,
}

impl Default for Schedule {
    fn default() -> Self {
        Schedule {
            n_log: 40,
            t_first: 1e-2,
            dt_linear: 0.0,
            distribution_times: vec![0.0],
            snapshot_times: vec![0.0],
            final_state: true,
        }
    }
}

/// A time to stop at and what to record there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub t_star: f64,
    pub distribution: bool,
    pub snapshot: bool,
}

/// What is wrong with a schedule, and which of its keys.
#[derive(Clone, Debug, PartialEq)]
pub struct ScheduleError {
    pub key: &'static str,
    pub message: String,
}

/// The largest number of log-spaced or linear output times a schedule may ask for.
pub const MAX_OUTPUT_TIMES: usize = 1_000_000;

/// The most memory one replica's recorded snapshots and distributions may take.
pub const MAX_RECORDED_BYTES: f64 = 4e9;

impl Schedule {
    /// Check the schedule against a run's end: every requested time within [0, t_end] and
    /// at most `MAX_OUTPUT_TIMES` stops. The error names the key at fault.
    /// What the recorded snapshots and distributions of `n` bubbles would hold in memory
    /// (a replica keeps them until its tables are written), against `MAX_RECORDED_BYTES`:
    /// refused before anything is allocated.
    pub fn check_size(&self, n: usize) -> Result<(), ScheduleError> {
        // a snapshot row holds about six 8-byte columns per bubble, a distribution two
        let bytes = (self.snapshot_times.len() as f64 + 1.0) * n as f64 * 48.0
            + (self.distribution_times.len() as f64 + 1.0) * n as f64 * 16.0;
        if bytes > MAX_RECORDED_BYTES {
            let key = if self.snapshot_times.len() >= self.distribution_times.len() {
                "snapshot_times"
            } else {
                "distribution_times"
            };
            return Err(ScheduleError {
                key,
                message: format!(
                    "{} snapshots and {} distributions of {n} bubbles would hold {:.1} GB in memory, expected at most {:.0} GB",
                    self.snapshot_times.len(),
                    self.distribution_times.len(),
                    bytes / 1e9,
                    MAX_RECORDED_BYTES / 1e9
                ),
            });
        }
        Ok(())
    }

    pub fn check(&self, t_end: f64) -> Result<(), ScheduleError> {
        let err = |key: &'static str, message: String| Err(ScheduleError { key, message });
        if !(self.t_first.is_finite() && self.t_first > 0.0) {
            return err("t_first", format!("{}: expected a finite time t* > 0", self.t_first));
        }
        if self.n_log >= 2 && self.t_first >= t_end {
            return err(
                "t_first",
                format!(
                    "{} is not below t_end = {t_end}: the {} log-spaced output times would never be recorded",
                    self.t_first, self.n_log
                ),
            );
        }
        if !(self.dt_linear.is_finite() && self.dt_linear >= 0.0) {
            return err(
                "dt_linear",
                format!("{}: expected a finite interval >= 0 (0: none)", self.dt_linear),
            );
        }
        if self.n_log > MAX_OUTPUT_TIMES {
            return err(
                "n_log",
                format!("{} output times, expected at most {MAX_OUTPUT_TIMES}", self.n_log),
            );
        }
        if self.dt_linear > 0.0 && t_end / self.dt_linear > MAX_OUTPUT_TIMES as f64 {
            return err(
                "dt_linear",
                format!(
                    "{}: t_end / dt_linear = {:.3e} output times, expected at most {MAX_OUTPUT_TIMES}",
                    self.dt_linear,
                    t_end / self.dt_linear
                ),
            );
        }
        for (key, times) in [
            ("distribution_times", &self.distribution_times),
            ("snapshot_times", &self.snapshot_times),
        ] {
            if times.len() > MAX_OUTPUT_TIMES {
                return err(
                    key,
                    format!("{} times, expected at most {MAX_OUTPUT_TIMES}", times.len()),
                );
            }
            if let Some(t) = times.iter().find(|&&t| !(t.is_finite() && t >= 0.0)) {
                return err(key, format!("times must be finite and >= 0, found {t}"));
            }
            if let Some(t) = times.iter().find(|&&t| t > t_end) {
                return err(
                    key,
                    format!("{t} is beyond t_end = {t_end} (it would never be recorded)"),
                );
            }
        }
        Ok(())
    }

    /// The sorted stops in [0, t_end] (t = 0 and t_end always included); times closer
    /// than 1e-12 t_end are merged.
    pub fn stops(&self, t_end: f64) -> Vec<Stop> {
        let mut times: Vec<(f64, bool, bool)> = vec![(0.0, false, false), (t_end, false, false)];
        if self.n_log >= 2 && self.t_first > 0.0 && self.t_first < t_end {
            let (a, b) = (self.t_first.ln(), t_end.ln());
            for k in 0..self.n_log {
                // the ends exactly as given: the last sample is at t_end, not 79.9999999999999
                let t = match k {
                    0 => self.t_first,
                    k if k == self.n_log - 1 => t_end,
                    k => (a + (b - a) * k as f64 / (self.n_log - 1) as f64).exp(),
                };
                times.push((t.min(t_end), false, false));
            }
        } else if self.n_log == 1 {
            times.push((self.t_first.min(t_end), false, false));
        }
        if self.dt_linear > 0.0 {
            let m = (t_end / self.dt_linear).floor() as usize;
            times.extend((1..=m).map(|k| (k as f64 * self.dt_linear, false, false)));
        }
        times.extend(
            self.distribution_times
                .iter()
                .filter(|&&t| t <= t_end)
                .map(|&t| (t, true, false)),
        );
        times.extend(
            self.snapshot_times
                .iter()
                .filter(|&&t| t <= t_end)
                .map(|&t| (t, false, true)),
        );
        times.retain(|t| t.0 >= 0.0);
        times.sort_by(|a, b| a.0.total_cmp(&b.0));
        let merge = 1e-12 * t_end;
        let mut out: Vec<Stop> = Vec::new();
        for (t, d, s) in times {
            match out.last_mut() {
                Some(last) if t - last.t_star <= merge => {
                    last.distribution |= d;
                    last.snapshot |= s;
                }
                _ => out.push(Stop {
                    t_star: t,
                    distribution: d,
                    snapshot: s,
                }),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The log-spaced times start and end exactly where asked: a reader's `t_star == 80`
    /// finds the last sample.
    #[test]
    fn log_spaced_outputs_end_exactly_at_t_end() {
        for t_end in [80.0, 100.0, 7.3, 1e4] {
            let s = Schedule::default().stops(t_end);
            assert_eq!(s.last().unwrap().t_star, t_end);
            assert!(s.iter().any(|x| x.t_star == 1e-2));
            assert!(s.windows(2).all(|w| w[0].t_star < w[1].t_star));
        }
    }
}
