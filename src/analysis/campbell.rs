//! Campbell diagram: modes over a speed sweep, tracked from speed to speed
//! by the modal assurance criterion, with each shaft's 1x line, the mesh
//! line and the critical speeds where a tracked mode crosses them.

use super::modal::{ModalOptions, Mode, Whirl};
use crate::assembly::{Assembly, OperatingPoint};
use faer::c64;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Below this MAC a mode is not the continuation of a track.
pub const MAC_THRESHOLD: f64 = 0.5;

/// One tracked mode's value at one speed.
#[derive(Debug, Clone, Serialize)]
pub struct TrackPoint {
    pub speed_index: usize,
    pub speed_rad_s: f64,
    pub damped_frequency_hz: f64,
    pub natural_frequency_hz: f64,
    pub damping_ratio: f64,
    pub log_decrement: f64,
    pub whirl: Whirl,
    pub whirl_index: f64,
    /// MAC with the track's previous point (1 at its first point).
    pub mac: f64,
    /// Negative log decrement: the mode grows.
    pub unstable: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Track {
    /// 1-based track number, in order of first appearance and frequency.
    pub id: usize,
    pub points: Vec<TrackPoint>,
}

/// A reference line `f = ratio · Ω / 2π`.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceLine {
    pub name: String,
    /// Frequency per unit input speed [Hz per rad/s] times 2π, i.e. the order.
    pub order: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CriticalSpeed {
    pub track: usize,
    pub line: String,
    pub speed_rad_s: f64,
    pub speed_rpm: f64,
    pub frequency_hz: f64,
    pub whirl: Whirl,
    pub log_decrement: f64,
}

/// A sweep speed left out because the linearisation does not exist there
/// (e.g. a journal bearing outside the short-bearing theory).
#[derive(Debug, Clone, Serialize)]
pub struct SkippedSpeed {
    pub speed_rad_s: f64,
    pub reason: String,
}

/// The lowest speed at which a tracked mode's log decrement turns negative:
/// bracketed by the last stable and the first unstable sweep point, then
/// the root of the followed mode's log decrement.
#[derive(Debug, Clone, Serialize)]
pub struct InstabilityOnset {
    pub speed_rad_s: f64,
    pub speed_rpm: f64,
    pub track: usize,
    pub frequency_hz: f64,
    /// True when the track is already unstable at the first speed it is seen:
    /// the onset then lies at or below `speed_rad_s` (a finer sweep locates it).
    pub unstable_from_first_point: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Campbell {
    pub speeds_rad_s: Vec<f64>,
    pub torque_n_m: f64,
    pub bearings: crate::elements::bearing::BearingKind,
    pub lines: Vec<ReferenceLine>,
    pub tracks: Vec<Track>,
    pub critical_speeds: Vec<CriticalSpeed>,
    pub skipped_speeds: Vec<SkippedSpeed>,
    pub instability_onset: Option<InstabilityOnset>,
}

/// Modes of one speed grouped by equal frequency (relative 1e-7): a
/// degenerate pair's shapes are any basis of its plane, so a track is
/// matched against the plane (the MAC of its projection), not against
/// whichever basis vectors the solver returned.
struct Clusters {
    /// Cluster of each mode.
    of: Vec<usize>,
    /// Orthonormal basis of each cluster's span.
    basis: Vec<Vec<Vec<c64>>>,
}

impl Clusters {
    fn new(modes: &[Mode]) -> Clusters {
        let mut order: Vec<usize> = (0..modes.len()).collect();
        order.sort_by(|&a, &b| modes[a].damped_frequency_hz.total_cmp(&modes[b].damped_frequency_hz));
        let mut of = vec![0; modes.len()];
        let mut basis: Vec<Vec<Vec<c64>>> = Vec::new();
        let mut last = f64::NAN;
        for &i in &order {
            let f = modes[i].damped_frequency_hz;
            if !((f - last).abs() <= 1e-7 * f.abs().max(1e-12)) {
                basis.push(Vec::new());
            }
            last = f;
            let c = basis.len() - 1;
            of[i] = c;
            // Gram–Schmidt against the cluster so far.
            let mut v = modes[i].shape.clone();
            for e in &basis[c] {
                let p: c64 = e.iter().zip(&v).map(|(x, y)| x.conj() * y).sum();
                v.iter_mut().zip(e).for_each(|(y, x)| *y -= p * x);
            }
            let n = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            if n > 1e-8 * modes[i].shape.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt() {
                v.iter_mut().for_each(|x| *x /= n);
                basis[c].push(v);
            }
        }
        Clusters { of, basis }
    }

    /// Mode `b` alone in its cluster (its basis is its own shape, normed).
    fn lone(&self, b: usize) -> bool {
        self.basis[self.of[b]].len() == 1 && self.of.iter().filter(|&&c| c == self.of[b]).count() == 1
    }

    /// ‖P a‖²/‖a‖² for the span of mode `b`'s cluster (the MAC for a lone mode).
    fn mac(&self, a: &[c64], b: usize) -> f64 {
        let aa: f64 = a.iter().map(|x| x.norm_sqr()).sum();
        let proj: f64 = self.basis[self.of[b]].iter().map(|e| e.iter().zip(a).map(|(x, y)| x.conj() * y).sum::<c64>().norm_sqr()).sum();
        if aa > 0.0 {
            proj / aa
        } else {
            0.0
        }
    }
}

/// Modal assurance criterion |aᴴb|² / (|a|²|b|²).
pub(crate) fn mac(a: &[c64], b: &[c64]) -> f64 {
    let ab: c64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let aa: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let bb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    ab.norm_sqr() / (aa * bb)
}

/// (cluster MAC, MAC, a, b) of every mode `a` of `prev` with every mode `b`
/// of `modes`, best first: the candidates for continuing a track.
fn mac_pairs(prev: &[Mode], modes: &[Mode]) -> Vec<(f64, f64, usize, usize)> {
    let clusters = Clusters::new(modes);
    let norm2 = |m: &Mode| m.shape.iter().map(|x| x.norm_sqr()).sum::<f64>();
    let (pa, pb): (Vec<f64>, Vec<f64>) = (prev.iter().map(norm2).collect(), modes.iter().map(norm2).collect());
    let mut pairs = Vec::with_capacity(prev.len() * modes.len());
    for (a, ma) in prev.iter().enumerate() {
        for (b, mb) in modes.iter().enumerate() {
            // One dot product per pair: the norms are the modes' own, and a
            // lone mode's cluster MAC is its MAC.
            let ab: c64 = ma.shape.iter().zip(&mb.shape).map(|(x, y)| x.conj() * y).sum();
            let m = if pa[a] * pb[b] > 0.0 { ab.norm_sqr() / (pa[a] * pb[b]) } else { 0.0 };
            let cm = if clusters.lone(b) { m } else { clusters.mac(&ma.shape, b) };
            pairs.push((cm, m, a, b));
        }
    }
    pairs.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
    pairs
}

impl Assembly {
    /// The reference lines: each shaft's 1x line `|η_s| Ω`, each mesh's
    /// tooth-pass line `z₁ Ω` and each planetary stage's mesh and
    /// planet-pass lines (orders relative to the input speed).
    pub fn reference_lines(&self) -> Vec<ReferenceLine> {
        let mut lines: Vec<ReferenceLine> = self
            .model
            .shafts
            .iter()
            .zip(&self.topology.speed_ratio)
            .map(|(s, eta)| ReferenceLine { name: format!("1x {}", s.name), order: eta.abs() })
            .collect();
        for m in &self.meshes {
            let eta = self.topology.eta_of_node(m.driver_node).abs();
            let name = if self.meshes.len() == 1 { "mesh".to_string() } else { format!("mesh n{}-n{}", m.driver_node, m.driven_node) };
            lines.push(ReferenceLine { name, order: eta * m.geometry.z1 as f64 });
        }
        // A planetary stage: its mesh frequency z_s |η_s − η_c| Ω (= z_r |η_c| Ω, ring held),
        // and the carrier's planet-pass N |η_c| Ω.
        for st in &self.stages {
            lines.push(ReferenceLine { name: format!("mesh {}", st.name), order: st.mesh_frequency_hz(2.0 * std::f64::consts::PI) });
            lines.push(ReferenceLine { name: format!("planet pass {}", st.name), order: st.n_planets() as f64 * st.eta_carrier.abs() });
        }
        lines
    }

    /// Campbell diagram over `speeds` [rad/s], roller bearings, no torque.
    pub fn campbell(&self, speeds: &[f64], opts: &ModalOptions) -> Result<Campbell, String> {
        self.campbell_at(&OperatingPoint::roller(0.0), speeds, opts)
    }

    /// Track `track_id` of `camp` (swept from `base`) at input speed
    /// `speed` [rad/s]: the track's mode at its sweep point nearest to
    /// `speed` (re-solved there and picked by its frequency; of a degenerate
    /// pair, either), followed to `speed` by the best MAC, which must reach
    /// the sweep's own [`MAC_THRESHOLD`], so a shape can be drawn between
    /// the sweep's speeds and never silently of another mode.
    pub fn track_mode_at(
        &self,
        base: &OperatingPoint,
        camp: &Campbell,
        track_id: usize,
        speed: f64,
        opts: &ModalOptions,
    ) -> Result<Mode, String> {
        let track = camp.tracks.iter().find(|t| t.id == track_id).ok_or_else(|| {
            format!("track {track_id}: the sweep has tracks 1 to {}", camp.tracks.iter().map(|t| t.id).max().unwrap_or(0))
        })?;
        let (lo, hi) = camp.speeds_rad_s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| (a.min(w), b.max(w)));
        if !(speed >= lo && speed <= hi) {
            return Err(format!("speed {speed} rad/s is outside the sweep ({lo} to {hi} rad/s): a track is followed only inside it"));
        }
        let near = track
            .points
            .iter()
            .min_by(|a, b| (a.speed_rad_s - speed).abs().total_cmp(&(b.speed_rad_s - speed).abs()))
            .ok_or_else(|| format!("track {track_id} has no points"))?;
        let at = |w: f64| self.modal_at(&OperatingPoint { speed_rad_s: w, ..*base }, opts);
        let closest = |modes: Vec<Mode>, key: &dyn Fn(&Mode) -> f64| {
            modes.into_iter().min_by(|a, b| key(a).total_cmp(&key(b))).ok_or_else(|| format!("no modes at {speed} rad/s"))
        };
        // The sweep's own solve at that point: the same mode to round-off.
        let reference = closest(at(near.speed_rad_s)?.modes, &|m| (m.damped_frequency_hz - near.damped_frequency_hz).abs())?;
        if near.speed_rad_s == speed {
            return Ok(reference);
        }
        let best = closest(at(speed)?.modes, &|m| -mac(&reference.shape, &m.shape))?;
        let value = mac(&reference.shape, &best.shape);
        if value < MAC_THRESHOLD {
            return Err(format!(
                "track {track_id} cannot be followed from {} to {speed} rad/s: the best MAC is {value:.3} (< {MAC_THRESHOLD}); pick a sweep speed or refine the sweep",
                near.speed_rad_s
            ));
        }
        Ok(best)
    }

    /// Campbell diagram over `speeds` [rad/s] at the torque and bearing kind
    /// of `base` (its speed is replaced by each sweep speed). Journal
    /// coefficients are recomputed at every speed; a speed where they do not
    /// exist is skipped and listed. Runs on every available core
    /// ([`Assembly::campbell_at_threads`]).
    pub fn campbell_at(&self, base: &OperatingPoint, speeds: &[f64], opts: &ModalOptions) -> Result<Campbell, String> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.campbell_at_threads(base, speeds, opts, threads)
    }

    /// [`Assembly::campbell_at`] on `threads` threads. The sweep's speeds,
    /// then the crossings' refinements, are independent solves handed out
    /// one at a time and collected in order, so the result is the same for
    /// any thread count.
    pub fn campbell_at_threads(
        &self,
        base: &OperatingPoint,
        speeds: &[f64],
        opts: &ModalOptions,
        threads: usize,
    ) -> Result<Campbell, String> {
        let solved = par_map(speeds.len(), threads, |k| {
            let op = OperatingPoint { speed_rad_s: speeds[k], ..*base };
            match self.bearing_coefficients(&op) {
                Err(reason) => Ok(Err(reason)),
                Ok(_) => self.modal_at(&op, opts).map(|r| Ok(r.modes)),
            }
        });
        let mut skipped = Vec::new();
        // The solved speeds: (index, speed, modes).
        let mut points = Vec::new();
        for (k, (&w, res)) in speeds.iter().zip(solved).enumerate() {
            match res? {
                Ok(modes) => points.push((k, w, modes)),
                Err(reason) => skipped.push(SkippedSpeed { speed_rad_s: w, reason }),
            }
        }
        // Each mode's MACs with the previous solved speed's modes, best
        // first: computed in parallel, so that the tracking is a cheap pass.
        let candidates = par_map(points.len(), threads, |p| match p {
            0 => Vec::new(),
            _ => mac_pairs(&points[p - 1].2, &points[p].2),
        });
        let mut tracks: Vec<Track> = Vec::new();
        // The track of each mode of the previous solved speed.
        let mut alive: Vec<usize> = Vec::new();
        // Every point's mode number and shape, per track (to follow a mode between points).
        let mut samples: Vec<Vec<(usize, Vec<c64>)>> = Vec::new();
        for ((k, w, modes), pairs) in points.into_iter().zip(candidates) {
            let mut track_of_mode: Vec<Option<(usize, f64)>> = vec![None; modes.len()];
            let mut used = vec![false; alive.len()];
            for (value, _, a, b) in pairs {
                if value < MAC_THRESHOLD {
                    break;
                }
                if !used[a] && track_of_mode[b].is_none() {
                    used[a] = true;
                    track_of_mode[b] = Some((alive[a], value));
                }
            }
            let mut next_alive = Vec::new();
            for (b, md) in modes.into_iter().enumerate() {
                let (t, value) = match track_of_mode[b] {
                    Some(tv) => tv,
                    None => {
                        tracks.push(Track { id: tracks.len() + 1, points: Vec::new() });
                        samples.push(Vec::new());
                        (tracks.len() - 1, 1.0)
                    }
                };
                tracks[t].points.push(TrackPoint {
                    speed_index: k,
                    speed_rad_s: w,
                    damped_frequency_hz: md.damped_frequency_hz,
                    natural_frequency_hz: md.natural_frequency_hz,
                    damping_ratio: md.damping_ratio,
                    log_decrement: md.log_decrement,
                    whirl: md.whirl,
                    whirl_index: md.whirl_index,
                    mac: value,
                    unstable: md.is_unstable(),
                });
                samples[t].push((md.number, md.shape));
                next_alive.push(t);
            }
            alive = next_alive;
        }
        if tracks.is_empty() {
            let why = skipped.first().map(|s| format!(": at {} rad/s, {}", s.speed_rad_s, s.reason)).unwrap_or_default();
            return Err(format!("no speed of the sweep could be analysed{why}"));
        }
        let lines = self.reference_lines();
        // The mode of track t at speed w between its points i and i + 1,
        // followed from point i by MAC (None when no mode there resembles
        // it). Only the modes up to FOLLOW_MARGIN above the track's numbers
        // at the two points are solved for (a smaller Krylov space: a low
        // track's solve costs a fraction of the sweep's), all of them if
        // that finds none.
        let follow = |t: usize, i: usize, w: f64| -> Option<Mode> {
            let op = OperatingPoint { speed_rad_s: w, ..*base };
            let near = &samples[t][i].1;
            let pick = |n_modes: usize| -> Option<Mode> {
                let modes = self.modal_at(&op, &ModalOptions { n_modes, ..*opts }).ok()?.modes;
                let clusters = Clusters::new(&modes);
                let scores: Vec<(f64, f64)> = (0..modes.len()).map(|b| (clusters.mac(near, b), mac(near, &modes[b].shape))).collect();
                let best =
                    (0..modes.len()).max_by(|&a, &b| scores[a].0.total_cmp(&scores[b].0).then(scores[a].1.total_cmp(&scores[b].1)))?;
                (scores[best].0 >= MAC_THRESHOLD).then(|| modes[best].clone())
            };
            let highest = samples[t][i..].iter().take(2).map(|s| s.0).max().unwrap_or(opts.n_modes);
            let n = (highest + FOLLOW_MARGIN).min(opts.n_modes);
            pick(n).or_else(|| if n < opts.n_modes { pick(opts.n_modes) } else { None })
        };
        let brackets = brackets(&tracks, &lines);
        let roots = par_map(brackets.len(), threads, |j| {
            let br = &brackets[j];
            let pts = &tracks[br.track].points;
            let g = |w: f64| follow(br.track, br.point, w).map(|m| (br.root.value(&lines, m.damped_frequency_hz, m.log_decrement, w), m));
            let (points, first) = sweep_points(br, pts, &lines);
            refine_root(&points, first, &g)
        });
        let critical_speeds = critical_speeds(&tracks, &lines, &brackets, &roots);
        let instability_onset = instability_onset(&tracks, &lines, &brackets, &roots);
        Ok(Campbell {
            speeds_rad_s: speeds.to_vec(),
            torque_n_m: base.torque_n_m,
            bearings: base.bearings,
            lines,
            tracks,
            critical_speeds,
            skipped_speeds: skipped,
            instability_onset,
        })
    }
}

/// Modes solved for above a followed track's own mode numbers: room for the
/// modes that overtake it between two sweep points.
const FOLLOW_MARGIN: usize = 2;

/// `f(0)`, …, `f(n − 1)` on up to `threads` scoped threads, each taking the
/// next index when it is free, returned in index order.
fn par_map<T: Send>(n: usize, threads: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = threads.clamp(1, n.max(1));
    if threads == 1 {
        return (0..n).map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            return done;
                        }
                        done.push((i, f(i)));
                    }
                })
            })
            .collect();
        for w in workers {
            for (i, v) in w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)) {
                out[i] = Some(v);
            }
        }
    });
    out.into_iter().map(|v| v.expect("every index is taken by a worker")).collect()
}

/// What a bracket's root is a root of.
#[derive(Debug, Clone, Copy)]
enum Root {
    /// The damped frequency minus reference line `l` [Hz].
    Line(usize),
    /// The log decrement (the onset of instability).
    Onset,
}

impl Root {
    fn value(self, lines: &[ReferenceLine], damped_frequency_hz: f64, log_decrement: f64, w: f64) -> f64 {
        match self {
            Root::Line(l) => damped_frequency_hz - lines[l].order * w / (2.0 * PI),
            Root::Onset => log_decrement,
        }
    }
}

/// A sign change of `root`'s function between points `point` and
/// `point + 1` of track `track`.
struct Bracket {
    track: usize,
    point: usize,
    root: Root,
}

/// Every crossing of a track's damped frequency with a reference line
/// between consecutive sweep points (tracks, then lines, then speed), and
/// the tracks' first changes from stable to unstable that can hold the
/// lowest onset (a bracket starting above another's end, or above a track
/// unstable where it first appears, cannot).
fn brackets(tracks: &[Track], lines: &[ReferenceLine]) -> Vec<Bracket> {
    let mut out = Vec::new();
    let mut onsets = Vec::new();
    // The lowest speed known to be unstable.
    let mut bound = f64::INFINITY;
    for (ti, t) in tracks.iter().enumerate() {
        for l in 0..lines.len() {
            let g = |p: &TrackPoint| Root::Line(l).value(lines, p.damped_frequency_hz, p.log_decrement, p.speed_rad_s);
            for (ia, pair) in t.points.windows(2).enumerate() {
                let (a, b) = (&pair[0], &pair[1]);
                let (ga, gb) = (g(a), g(b));
                if b.speed_index == a.speed_index + 1 && (ga > 0.0 && gb <= 0.0 || ga < 0.0 && gb >= 0.0) {
                    out.push(Bracket { track: ti, point: ia, root: Root::Line(l) });
                }
            }
        }
        if t.points[0].unstable {
            bound = bound.min(t.points[0].speed_rad_s);
        } else if let Some(ia) = t.points.windows(2).position(|p| !p[0].unstable && p[1].unstable) {
            let (a, b) = (t.points[ia].speed_rad_s, t.points[ia + 1].speed_rad_s);
            bound = bound.min(a.max(b));
            onsets.push((a.min(b), Bracket { track: ti, point: ia, root: Root::Onset }));
        }
    }
    out.extend(onsets.into_iter().filter(|(start, _)| *start < bound).map(|(_, br)| br));
    out
}

/// Sweep points on each side of a bracket that seed its refinement.
const SWEEP_NEIGHBOURS: usize = 3;

/// The sweep's values (speed, g) of a bracket's function, in speed order:
/// its two points and up to [`SWEEP_NEIGHBOURS`] more on each side where
/// the track runs on at consecutive speeds; with the index of the
/// bracket's first point.
fn sweep_points(br: &Bracket, pts: &[TrackPoint], lines: &[ReferenceLine]) -> (Vec<(f64, f64)>, usize) {
    let (i, j) = (br.point, br.point + 1);
    let mut lo = i;
    while i - lo < SWEEP_NEIGHBOURS && lo > 0 && pts[lo - 1].speed_index + 1 == pts[lo].speed_index {
        lo -= 1;
    }
    let mut hi = j;
    while hi - j < SWEEP_NEIGHBOURS && hi + 1 < pts.len() && pts[hi].speed_index + 1 == pts[hi + 1].speed_index {
        hi += 1;
    }
    let values = pts[lo..=hi].iter().map(|p| (p.speed_rad_s, br.root.value(lines, p.damped_frequency_hz, p.log_decrement, p.speed_rad_s)));
    (values.collect(), i - lo)
}

/// Relative speed step below which a root counts as found.
const ROOT_TOLERANCE: f64 = 1e-10;

/// Most points an estimate interpolates through.
const INTERPOLATION_POINTS: usize = 8;

/// The root of `g` bracketed by sweep points (speed, g): `points` in speed
/// order, the sign change between `points[first]` and `points[first + 1]`.
/// Each estimate is the inverse interpolation, at g = 0, through the
/// [`INTERPOLATION_POINTS`] known points of smallest |g| (fewer, down to
/// two, if g is not monotone over them or the estimate leaves the bracket;
/// a regula falsi step on the bracket if none fits). It stops once an
/// estimate moves less than [`ROOT_TOLERANCE`] of the speed from the last
/// solved speed: seeded by the sweep's neighbouring points, most crossings
/// take one or two solves. Returns the root and the mode at the last solve;
/// `None` if `g` cannot be evaluated somewhere on the way.
fn refine_root(points: &[(f64, f64)], first: usize, g: &dyn Fn(f64) -> Option<(f64, Mode)>) -> Option<(f64, Mode)> {
    let (mut lo, mut hi) = (points[first], points[first + 1]);
    let mut known = points.to_vec();
    let mut last: Option<(f64, Mode)> = None;
    for _ in 0..60 {
        let (x0, x1) = (lo.0.min(hi.0), lo.0.max(hi.0));
        known.sort_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let w = (2..=known.len().min(INTERPOLATION_POINTS))
            .rev()
            .find_map(|k| {
                let mut near = known[..k].to_vec();
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                let monotone = near.windows(2).all(|p| p[1].1 > p[0].1) || near.windows(2).all(|p| p[1].1 < p[0].1);
                Some(inverse_interpolation(&near)).filter(|w| monotone && *w > x0 && *w < x1)
            })
            .unwrap_or((lo.0 * hi.1 - hi.0 * lo.1) / (hi.1 - lo.1));
        if let Some((wl, _)) = &last {
            let tol = ROOT_TOLERANCE * w.abs().max(1.0);
            if (w - wl).abs() <= tol || x1 - x0 <= tol {
                return last.map(|(_, m)| (w, m));
            }
        }
        let (gw, mode) = g(w)?;
        if gw == 0.0 {
            return Some((w, mode));
        }
        if (gw > 0.0) == (lo.1 > 0.0) {
            lo = (w, gw);
        } else {
            hi = (w, gw);
        }
        known.push((w, gw));
        last = Some((w, mode));
    }
    last
}

/// The speed where the polynomial through `points` (speed, g), taken as a
/// function of g, gives g = 0 (Lagrange form).
fn inverse_interpolation(points: &[(f64, f64)]) -> f64 {
    points
        .iter()
        .enumerate()
        .map(|(i, &(w, gi))| w * points.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, &(_, gj))| -gj / (gi - gj)).product::<f64>())
        .sum()
}

fn instability_onset(
    tracks: &[Track],
    lines: &[ReferenceLine],
    brackets: &[Bracket],
    roots: &[Option<(f64, Mode)>],
) -> Option<InstabilityOnset> {
    let mut best: Option<InstabilityOnset> = None;
    for (ti, t) in tracks.iter().enumerate() {
        let first = &t.points[0];
        let found = if first.unstable {
            Some((first.speed_rad_s, first.damped_frequency_hz, true))
        } else {
            brackets.iter().zip(roots).find(|(br, _)| br.track == ti && matches!(br.root, Root::Onset)).map(|(br, root)| {
                let (a, b) = (&t.points[br.point], &t.points[br.point + 1]);
                let (w, f) = root.as_ref().map_or_else(
                    || (interpolated_root(a, b, Root::Onset, lines), a.damped_frequency_hz),
                    |(w, m)| (*w, m.damped_frequency_hz),
                );
                (w, f, false)
            })
        };
        if let Some((w, f, from_first)) = found {
            if best.as_ref().is_none_or(|b| w < b.speed_rad_s) {
                best = Some(InstabilityOnset {
                    speed_rad_s: w,
                    speed_rpm: w * 60.0 / (2.0 * PI),
                    track: t.id,
                    frequency_hz: f,
                    unstable_from_first_point: from_first,
                });
            }
        }
    }
    best
}

/// The linear interpolate of `root`'s function between two sweep points:
/// the estimate kept when the followed mode is lost in between.
fn interpolated_root(a: &TrackPoint, b: &TrackPoint, root: Root, lines: &[ReferenceLine]) -> f64 {
    let ga = root.value(lines, a.damped_frequency_hz, a.log_decrement, a.speed_rad_s);
    let gb = root.value(lines, b.damped_frequency_hz, b.log_decrement, b.speed_rad_s);
    a.speed_rad_s + ga / (ga - gb) * (b.speed_rad_s - a.speed_rad_s)
}

/// Crossings of each track's damped frequency with each reference line:
/// bracketed by consecutive sweep points, then solved for (the mode
/// followed by MAC), so the speed does not depend on the grid.
fn critical_speeds(tracks: &[Track], lines: &[ReferenceLine], brackets: &[Bracket], roots: &[Option<(f64, Mode)>]) -> Vec<CriticalSpeed> {
    let mut out = Vec::new();
    for (br, root) in brackets.iter().zip(roots) {
        let Root::Line(l) = br.root else { continue };
        let t = &tracks[br.track];
        let (a, b) = (&t.points[br.point], &t.points[br.point + 1]);
        let (w, whirl, log_decrement) = match root {
            Some((w, m)) => (*w, m.whirl, m.log_decrement),
            None => {
                let w = interpolated_root(a, b, br.root, lines);
                let near = if (w - a.speed_rad_s).abs() < (b.speed_rad_s - w).abs() { a } else { b };
                (w, near.whirl, near.log_decrement)
            }
        };
        out.push(CriticalSpeed {
            track: t.id,
            line: lines[l].name.clone(),
            speed_rad_s: w,
            speed_rpm: w * 60.0 / (2.0 * PI),
            frequency_hz: lines[l].order * w / (2.0 * PI),
            whirl,
            log_decrement,
        });
    }
    out.sort_by(|a, b| a.speed_rad_s.partial_cmp(&b.speed_rad_s).unwrap());
    out
}

/// `n` speeds from `a` to `b` inclusive.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![a],
        _ => (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect(),
    }
}
