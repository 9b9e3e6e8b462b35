//! Events: the switches' guards, the location of a crossing within a step,
//! and the switching of modes there.
//!
//! After each step the guards are compared with their values at the step's
//! start; a guard that went negative is an event, located on the step's
//! continuous extension ([`Stepper::interpolate`]) by the Illinois variant
//! of regula falsi ([`super::root::illinois`]) to [`EVENT_TOL`]. The state
//! moves to just past the event and the switch changes mode: a comparator
//! settles on a side or slides (Filippov), a function generator moves to
//! the next segment, a limiter to the next region. On a noisy machine a
//! switch's guard is also looked at inside a step, but only where the
//! noise's known bound says it could have crossed and back
//! ([`Events::locate`], `docs/executor.md`): the step itself is not capped.
//! A relay's bound is its sum's noise, any other switch's its input's.
//! On every machine a guard whose parabola through its last three points
//! (the previous step's start, this step's ends) dips to zero within half
//! a step of this one is looked at inside the step too, its minimum sought
//! by successive parabolic interpolation: a guard that crosses and comes
//! back inside one step is a pair of switches, not none.
//!
//! A comparator with a switching delay ([`Events::delay`], the imperfect
//! machine's `comparator_delay`) does not switch at its crossing: the
//! switch is due `delay` later ([`Events::next_due`]), when the executor
//! stops there and [`Events::fire`] changes the relay's side if its sum is
//! still across (an inertial delay: a crossing undone within the delay,
//! noise's, is not followed). The run does not stop at the crossing
//! itself, where nothing changes: [`Events::locate`] notes it and returns
//! the due time as the step's event when it falls inside the step. Such a
//! relay never slides; where an ideal one would, it chatters at the rate
//! its delay allows.

use super::overload::Width;
use super::record::{chatter, Chatter, Event, EventKind};
use super::stepper::{State, Stepper};
use super::{Rhs, RunError};
use crate::compile::imperfect::{line_bounds, terms_bound, NOISE_LINES};
use crate::compile::{Program, SwitchKind, SwitchMode};

/// A comparator's modes.
const LO: SwitchMode = SwitchMode::Lo;
const HI: SwitchMode = SwitchMode::Hi;
const SLIDING: SwitchMode = SwitchMode::Sliding;

/// Relative tolerance on located event times: an event is placed within
/// `EVENT_TOL · max(1, |t|)` computer seconds of the guard's zero on the
/// step's continuous extension.
pub const EVENT_TOL: f64 = 1e-13;

/// Consecutive events at one instant after which a comparator is held in
/// its sliding mode (a Zeno point the sliding-mode logic did not catch: an
/// ideal relay switching back and forth without time passing), and any
/// other switch is declared chattering.
const MAX_EVENTS_AT_ONE_TIME: u32 = 64;

/// On a noisy machine a relay's guard is looked at inside a step, where the
/// noise could have crossed its threshold and back, every
/// `noise_interval / NOISE_STEPS`: 40 points per period of the noise's
/// fastest line (the spacing the step was once capped at).
pub const NOISE_STEPS: f64 = 20.0;

/// Probes a grazing guard's minimum may take inside one step
/// ([`Events::locate`]): successive parabolic interpolation from the
/// parabola through the guard's last three points.
const GRAZE_PROBES: usize = 4;

/// The first probe of a grazing guard is kept this fraction of the step
/// inside its ends (the ends are known).
const GRAZE_EDGE: f64 = 1.0 / 16.0;

/// The parabola through a guard's values `gp, g0, g1` at the previous
/// step's start, this step's start and end (steps `hp` then `h`): when it
/// has a minimum within half a step of this one that could reach zero
/// (counted with twice its departure from the chord, for the curvature's
/// uncertainty, as the overload lamps' crests are), where to look first,
/// as a fraction of the step (kept [`GRAZE_EDGE`] inside it). A heuristic,
/// not a bound: a guard whose third derivative bends the parabola's
/// minimum away by more than that can still dip unseen.
fn graze(gp: f64, g0: f64, g1: f64, hp: f64, h: f64) -> Option<f64> {
    let d1 = (g0 - gp) / hp;
    let d2 = (g1 - g0) / h;
    // half the second derivative
    let curv = (d2 - d1) / (hp + h);
    if curv.is_nan() || curv <= 0.0 {
        return None;
    }
    let x = 0.5 - d2 / (2.0 * curv * h);
    // a vertex up to half a step outside: a minimum at the step's end is
    // placed past it by the parabola's error as often as before it (the
    // next step's parabola then places it before its start)
    if !(x > -0.5 && x < 1.5) {
        return None;
    }
    let chord = g0 + (g1 - g0) * x;
    let depth = curv * x * (1.0 - x) * h * h;
    (chord - depth - depth.abs() <= 0.0).then_some(x.clamp(GRAZE_EDGE, 1.0 - GRAZE_EDGE))
}

/// Whether [`graze`] is sure to find nothing for a guard at `gp, g0, g1`
/// (steps `hp` then `h`, both positive), without its divisions: the
/// common case, a guard well away from zero. With `m = min(g0, g1)`, the
/// chord is at least `m − |g1 − g0|/2` over the vertices `graze` takes
/// (within half a step of this one), and twice the parabola's depth below
/// it at most `curv·h²/2 ≤ (|g1 − g0| + |g0 − gp|·h/hp)/2`; this asks for
/// twice that margin, `m·hp > |g1 − g0|·hp + |g0 − gp|·h`, so that the
/// roundings of either (relative, of order 1e-16) cannot bridge it, and
/// `m` a normal number well above underflow. NaN anywhere: not sure.
fn far_from_zero(gp: f64, g0: f64, g1: f64, hp: f64, h: f64) -> bool {
    let m = if g0 < g1 { g0 } else { g1 };
    m > 1e-200 && m * hp > (g1 - g0).abs() * hp + (g0 - gp).abs() * h
}

/// The vertex of the parabola through `(a, ga), (b, gb), (c, gc)`, if it
/// opens upward.
fn vertex(a: f64, ga: f64, b: f64, gb: f64, c: f64, gc: f64) -> Option<f64> {
    let p = (b - a) * (gb - gc);
    let q = (b - c) * (gb - ga);
    let den = 2.0 * (p - q);
    // a minimum: the middle point below the chord of the outer two
    let upward = gb < ga + (gc - ga) * (b - a) / (c - a);
    (upward && den != 0.0).then(|| b - ((b - a) * p - (b - c) * q) / den)
}

/// The guards at both ends of a step, and the events so far.
#[derive(Debug)]
pub struct Events {
    /// The guards at the current point (the step's start).
    pub start: Vec<f64>,
    /// The guards at the end of the step just taken.
    pub end: Vec<f64>,
    /// Every event: time on the run's clock, the element's slot, the kind.
    /// Names are attached when the record is finished, so the step loop
    /// never allocates a string.
    log: Vec<(f64, u32, EventKind)>,
    /// Output slots of the comparators held sliding at a Zeno point, once
    /// per instant.
    held: Vec<u32>,
    /// Events in a row at one instant, and that instant.
    repeats: u32,
    last_t: f64,
    /// The comparators' switching delay, computer seconds (0: a comparator
    /// switches at its crossing).
    pub delay: f64,
    /// Per switch: the repetition time its delayed switch is due at
    /// (infinite: none pending).
    due: Vec<f64>,
    /// Per switch: where in the step [`Events::locate`] is looking at a
    /// delayed comparator crossed, as a fraction (NaN: it did not).
    crossed: Vec<f64>,
    /// Per switch: whether it is a comparator that switches `delay` after
    /// its crossing.
    delayed: Vec<bool>,
    /// Per switch: the bound on each noise line's amplitude in its guard
    /// (volts): a comparator's sum's, its inputs' own noise and what
    /// reaches them from upstream ([`line_bounds`]); a function
    /// generator's, limiter's, dead zone's, absolute value's or signed
    /// root's, its input's (the guard is the input's distance to an edge);
    /// zeros on a machine without noise.
    lines: Vec<[f64; NOISE_LINES]>,
    /// Per switch: the largest swing of that noise, `2·Σₖ ρₖ` (volts).
    swing: Vec<f64>,
    /// The lines' angular frequencies, rad per second.
    omega: [f64; NOISE_LINES],
    /// The spacing of the points inside a step where a guard the noise
    /// could cross is looked at (infinite: no noise).
    probe: f64,
    /// The guards at the start of the last step taken without an event,
    /// that step's length, and its end's guards: a step starting from
    /// these ends (bit for bit: no switch between) has a history of three
    /// points per guard, for the look at a guard that may graze zero
    /// inside a step (falls below it and comes back).
    prev: Vec<f64>,
    prev_h: f64,
    prev_end: Vec<f64>,
    /// This step's ends, copied by [`Events::quiet`]'s pass: the history
    /// after a step without an event (swapped with `prev`, `prev_end`).
    next: Vec<f64>,
    next_end: Vec<f64>,
    /// The width [`Events::quiet`] takes the switches at ([`Width`]).
    lanes: Width,
    /// Whether [`Events::locate`] evaluated inside the step just taken
    /// (the workspace then holds that point, not the step's end).
    pub looked: bool,
}

impl Events {
    /// No events yet, for the switches of `prog`; its comparators switch
    /// the machine's `comparator_delay` after their crossings.
    pub fn new(prog: &Program) -> Self {
        let n = prog.switches().len();
        let noise = prog.imperfect().filter(|im| im.noise > 0.0);
        let rho = noise.map(|im| line_bounds(prog, im));
        let lines: Vec<[f64; NOISE_LINES]> = prog
            .switches()
            .iter()
            .map(|w| match (&w.kind, &rho) {
                (SwitchKind::Comparator { terms, .. }, Some(rho)) => terms_bound(prog, rho, *terms),
                // the other guards are their input's distance to an edge
                // (a breakpoint, a limit, zero): its noise, at slope ±1
                (
                    SwitchKind::Dfg { input, .. }
                    | SwitchKind::Limiter { input, .. }
                    | SwitchKind::DeadZone { input, .. }
                    | SwitchKind::Abs { input }
                    | SwitchKind::SignedRoot { input, .. },
                    Some(rho),
                ) => rho[*input as usize],
                _ => [0.0; NOISE_LINES],
            })
            .collect();
        let swing = lines.iter().map(|l| 2.0 * l.iter().sum::<f64>()).collect();
        let omega = noise.map_or([0.0; NOISE_LINES], |im| im.omega);
        let probe = noise.map_or(f64::INFINITY, |im| im.noise_interval / NOISE_STEPS);
        let delay = prog.imperfect().map_or(0.0, |im| im.comparator_delay);
        let delayed = prog
            .switches()
            .iter()
            .map(|w| delay > 0.0 && matches!(w.kind, SwitchKind::Comparator { .. }))
            .collect();
        Events {
            start: vec![0.0; n],
            end: vec![0.0; n],
            log: Vec::new(),
            held: Vec::new(),
            repeats: 0,
            last_t: f64::NAN,
            delay,
            due: vec![f64::INFINITY; n],
            crossed: vec![f64::NAN; n],
            delayed,
            lines,
            swing,
            omega,
            probe,
            prev: vec![f64::NAN; n],
            prev_h: f64::NAN,
            prev_end: vec![f64::NAN; n],
            next: vec![f64::NAN; n],
            next_end: vec![f64::NAN; n],
            lanes: Width::detect(),
            looked: false,
        }
    }

    /// Whether switch `i`'s noise could have taken its guard below zero and
    /// back inside a step of `h` whose ends are `g0, g1 ≥ 0`: a line of
    /// amplitude `ρ` and frequency `ω` departs from its chord between the
    /// ends by at most `min(ρ·ω²h²/8, 2ρ)` (the interpolation error bound
    /// from `|n''| ≤ ρω²`, and its whole swing), the noise on the sum by at
    /// most the sum of its lines' (upstream noise included, [`line_bounds`]);
    /// the sum's smooth part is resolved by the step control as on the
    /// ideal machine.
    fn noise_may_cross(&self, i: usize, g0: f64, g1: f64, h: f64) -> bool {
        let g = g0.min(g1);
        if self.swing[i] == 0.0 || h <= self.probe || g > self.swing[i] {
            return false;
        }
        let dev: f64 = self.lines[i]
            .iter()
            .zip(&self.omega)
            .map(|(r, w)| r * (0.125 * (w * h) * (w * h)).min(2.0))
            .sum();
        g <= dev
    }

    /// The screen of [`Events::locate`], one pass over the switches side by
    /// side without a branch: whether the guards' last three points are
    /// known (the step starts, bit for bit, where the last one without an
    /// event ended), and whether no guard has anything to look at in a
    /// step of `h`: every guard at both ends a normal number above zero and
    /// above its noise's swing (no crossing, none the noise could make,
    /// [`Events::noise_may_cross`]) and, with the history, far from zero
    /// ([`far_from_zero`], the same operations: no dip to look for). Where
    /// that holds the loop over the switches would pass over every one.
    /// The pass also copies the step's ends into `next`, `next_end`.
    fn quiet(&mut self, h: f64) -> (bool, bool) {
        #[cfg(target_arch = "x86_64")]
        if self.lanes == Width::Four {
            // SAFETY: the processor has AVX (`Width::Four`)
            return unsafe { self.quiet_avx(h) };
        }
        self.quiet_from(0, [true; 3], h)
    }

    /// [`Events::quiet`] on the switches from `from`, one at a time, after
    /// the ones before: whether every start matched its history's end,
    /// every guard was clear of zero and its noise, every one far from
    /// zero (`so_far`).
    #[inline(always)]
    fn quiet_from(&mut self, from: usize, so_far: [bool; 3], h: f64) -> (bool, bool) {
        let hp = self.prev_h;
        let n = self.start.len();
        let (start, end) = (&self.start[..n], &self.end[..n]);
        let (prev, prev_end, swing) = (&self.prev[..n], &self.prev_end[..n], &self.swing[..n]);
        let (next, next_end) = (&mut self.next[..n], &mut self.next_end[..n]);
        let [mut same, mut clear, mut far] = so_far;
        for i in from..n {
            let (g0, g1, gp) = (start[i], end[i], prev[i]);
            let m = if g0 < g1 { g0 } else { g1 };
            same &= g0 == prev_end[i];
            clear &= (g0 > 1e-200) & (g1 > 1e-200) & (m > swing[i]);
            far &= m * hp > (g1 - g0).abs() * hp + (g0 - gp).abs() * h;
            (next[i], next_end[i]) = (g0, g1);
        }
        let history = hp > 0.0 && same;
        (history, clear && (far || !history))
    }

    /// [`Events::quiet`]'s pass on the switches four at a time in packed
    /// AVX operations, the same operations on each lane (`min_pd` is
    /// `if g0 < g1 { g0 } else { g1 }`), the rest one at a time.
    ///
    /// # Safety
    /// The processor must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn quiet_avx(&mut self, h: f64) -> (bool, bool) {
        use std::arch::x86_64::*;
        let n = self.start.len();
        let quads = n / 4 * 4;
        // every vector is one per switch: the loads and stores below are
        // of lanes `i` to `i + 3 < n`
        let (start, end) = (&self.start[..n], &self.end[..n]);
        let (prev, prev_end, swing) = (&self.prev[..n], &self.prev_end[..n], &self.swing[..n]);
        let (next, next_end) = (&mut self.next[..n], &mut self.next_end[..n]);
        let k = |v: f64| _mm256_set1_pd(v);
        let abs = |x: __m256d| _mm256_andnot_pd(k(-0.0), x);
        let (hp, hv, tiny) = (k(self.prev_h), k(h), k(1e-200));
        let all = _mm256_cmp_pd::<_CMP_EQ_OQ>(k(0.0), k(0.0));
        let (mut same, mut clear, mut far) = (all, all, all);
        for i in (0..quads).step_by(4) {
            let g0 = _mm256_loadu_pd(start.as_ptr().add(i));
            let g1 = _mm256_loadu_pd(end.as_ptr().add(i));
            let pe = _mm256_loadu_pd(prev_end.as_ptr().add(i));
            let gp = _mm256_loadu_pd(prev.as_ptr().add(i));
            let sw = _mm256_loadu_pd(swing.as_ptr().add(i));
            let m = _mm256_min_pd(g0, g1);
            same = _mm256_and_pd(same, _mm256_cmp_pd::<_CMP_EQ_OQ>(g0, pe));
            let above = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(g0, tiny),
                _mm256_cmp_pd::<_CMP_GT_OQ>(g1, tiny),
            );
            let above = _mm256_and_pd(above, _mm256_cmp_pd::<_CMP_GT_OQ>(m, sw));
            clear = _mm256_and_pd(clear, above);
            let apart = _mm256_add_pd(
                _mm256_mul_pd(abs(_mm256_sub_pd(g1, g0)), hp),
                _mm256_mul_pd(abs(_mm256_sub_pd(g0, gp)), hv),
            );
            let margin = _mm256_cmp_pd::<_CMP_GT_OQ>(_mm256_mul_pd(m, hp), apart);
            far = _mm256_and_pd(far, margin);
            _mm256_storeu_pd(next.as_mut_ptr().add(i), g0);
            _mm256_storeu_pd(next_end.as_mut_ptr().add(i), g1);
        }
        let every = |v: __m256d| _mm256_movemask_pd(v) == 0b1111;
        self.quiet_from(quads, [every(same), every(clear), every(far)], h)
    }

    /// The repetition time of the earliest delayed switch still to come
    /// (infinite: none).
    pub fn next_due(&self) -> f64 {
        self.due.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Forget the delayed switches (a reset: the relays are set afresh).
    pub fn clear_due(&mut self) {
        self.due.fill(f64::INFINITY);
    }

    /// At a delayed switch's time (the state `rhs.t`, evaluated, its guards
    /// in `start`): every relay due by now changes side if its sum is still
    /// across. Returns whether one did.
    pub fn fire(&mut self, rhs: &mut Rhs) -> bool {
        let mut switched = false;
        for i in 0..self.due.len() {
            if self.due[i] > rhs.t {
                continue;
            }
            self.due[i] = f64::INFINITY;
            if self.start[i] >= 0.0 {
                continue; // crossed back within the delay
            }
            let m = &mut rhs.ws.modes[i];
            *m = if *m == HI { LO } else { HI };
            let out = rhs.prog.switches()[i].out;
            self.push(rhs.offset, rhs.t, out, EventKind::Switch);
            switched = true;
        }
        switched
    }

    /// Note an event at time `t` of the repetition starting at `offset`.
    pub fn push(&mut self, offset: f64, t: f64, slot: u32, kind: EventKind) {
        self.log.push((offset + t, slot, kind));
    }

    /// The number of events so far.
    pub fn count(&self) -> u64 {
        self.log.len() as u64
    }

    /// A new stretch of stepping (a repetition or a mode of the schedule):
    /// the count of events at one instant starts again.
    pub fn new_stretch(&mut self) {
        self.repeats = 0;
        self.last_t = f64::NAN;
    }

    /// The earliest event in the last step (from `cur` at `rhs.t`, of
    /// length `h`), as a fraction of the step just past it, or `None`: a
    /// guard's crossing, or, for a delayed comparator, the time its switch
    /// falls due, `delay` after the crossing. A delayed comparator that
    /// crossed before the event (or in a step without one) has its switch
    /// due from then on. `mid` is scratch for the points inside the step.
    ///
    /// # Errors
    /// An evaluation's.
    pub fn locate(
        &mut self,
        rhs: &mut Rhs,
        stepper: &mut dyn Stepper,
        cur: &State,
        mid: &mut State,
        h: f64,
    ) -> Result<Option<f64>, RunError> {
        let mut earliest: Option<f64> = None;
        let tol = EVENT_TOL * rhs.t.abs().max(1.0) / h;
        // the guards' last three points, if no switch came between, and
        // whether the loop below would pass over every switch (the common
        // case, then skipped)
        let (history, quiet) = self.quiet(h);
        let n = if quiet { 0 } else { self.start.len() };
        let mut looked = false;
        // guards at fraction `m` of the step (modes frozen)
        let mut guard_at = |m: f64, i: usize, rhs: &mut Rhs| -> Result<f64, RunError> {
            looked = true;
            stepper.interpolate(rhs, cur, m, h, &mut mid.x)?;
            rhs.eval(rhs.t + m * h, &mid.x, &mut mid.f)?;
            Ok(rhs.ws.guards[i])
        };
        for i in 0..n {
            let (g0, g1) = (self.start[i], self.end[i]);
            // a relay whose switch is due later has crossed already
            if g1.is_nan() || self.due[i].is_finite() {
                continue;
            }
            if g0 < 0.0 {
                // started (just) on the wrong side: only act if it worsens
                if g1 < g0 && g0 < -1e-9 * g0.abs().max(1.0) {
                    earliest = Some(0.0);
                }
                continue;
            }
            // where the noise could have crossed (and back) inside the
            // step, its guard is looked at every `probe` up to the earliest
            // crossing so far: the first point past zero ends the bracket
            let probing = rhs.ws.modes[i] != SLIDING && self.noise_may_cross(i, g0, g1, h);
            // a guard whose parabola dips to zero inside the step may have
            // crossed and come back (a pair of switches inside one step)
            let grazing = g1 >= 0.0 && history && rhs.ws.modes[i] != SLIDING;
            let gp = self.prev[i];
            let dip = if grazing && !far_from_zero(gp, g0, g1, self.prev_h, h) {
                graze(gp, g0, g1, self.prev_h, h)
            } else {
                None
            };
            if g1 >= 0.0 && !probing && dip.is_none() {
                continue;
            }
            let (mut a, mut ga, mut b, mut gb) = (0.0, g0, earliest.unwrap_or(1.0), g1);
            let mut inside = false;
            if probing {
                let n = (h / self.probe).ceil();
                for j in 1..n as usize {
                    let m = j as f64 / n;
                    if m >= b {
                        break;
                    }
                    let g = guard_at(m, i, rhs)?;
                    if g < 0.0 {
                        (b, gb, inside) = (m, g, true);
                        break;
                    }
                    (a, ga) = (m, g);
                }
            }
            if let Some(x) = dip.filter(|_| !inside) {
                // successive parabolic interpolation towards the minimum,
                // from the ends and the parabola's vertex: the first probe
                // below zero ends the bracket, the best one before it starts it
                let (mut l, mut gl, mut r, mut gr) = (0.0, g0, 1.0, g1);
                let mut m = x;
                for _ in 0..GRAZE_PROBES {
                    if !(m > l && m < r) || m >= b {
                        break;
                    }
                    let g = guard_at(m, i, rhs)?;
                    if g < 0.0 {
                        (a, ga, b, gb, inside) = (l, gl, m, g, true);
                        break;
                    }
                    let Some(v) = vertex(l, gl, m, g, r, gr) else {
                        break;
                    };
                    // keep the bracket of the minimum around the best point
                    if v < m {
                        (r, gr) = (m, g);
                    } else {
                        (l, gl) = (m, g);
                    }
                    let next = v;
                    if (next - m).abs() <= 1e-6 {
                        break;
                    }
                    m = next;
                }
                if !inside && g1 >= 0.0 {
                    continue;
                }
            }
            // Illinois: regula falsi with halving of the stale end's value
            if !inside && b < 1.0 {
                gb = guard_at(b, i, rhs)?;
            }
            if gb >= 0.0 {
                continue; // no crossing, or after the earliest so far
            }
            let b = super::root::illinois(a, ga, b, gb, tol, |m| guard_at(m, i, rhs))?;
            let b = if self.delayed[i] {
                // nothing changes at the crossing: the event is the switch
                // falling due, if it does within the step
                self.crossed[i] = b;
                let due = b + self.delay / h;
                if due > 1.0 {
                    continue;
                }
                due
            } else {
                b
            };
            earliest = Some(earliest.map_or(b, |e: f64| e.min(b)));
        }
        // delayed comparators that crossed before the event: due from now
        // on (at the time the executor computes for the event, to the bit,
        // if theirs is it)
        // (only a delayed comparator is ever crossed)
        let stop = earliest.unwrap_or(f64::INFINITY);
        if self.delay > 0.0 {
            for (c, due) in self.crossed.iter_mut().zip(&mut self.due) {
                if *c < stop {
                    *due = rhs.t + (*c + self.delay / h) * h;
                }
                *c = f64::NAN;
            }
        }
        self.looked = looked;
        // the history for the next step's grazing guards: this step's
        // ends, as the screen copied them
        if earliest.is_none() {
            std::mem::swap(&mut self.prev, &mut self.next);
            std::mem::swap(&mut self.prev_end, &mut self.next_end);
            self.prev_h = h;
        } else {
            self.prev_h = f64::NAN;
        }
        Ok(earliest)
    }

    /// Just past an event at `rhs.t` (the state `cur`, evaluated): change
    /// the mode of every switch whose guard is negative there. `scratch`
    /// is for a comparator's settling.
    ///
    /// # Errors
    /// A switch that keeps switching at one instant, two comparators
    /// sliding at once, or an evaluation's.
    pub fn switch(
        &mut self,
        rhs: &mut Rhs,
        cur: &State,
        scratch: &mut [f64],
    ) -> Result<(), RunError> {
        let te = rhs.t;
        if te == self.last_t {
            self.repeats += 1;
        } else {
            self.repeats = 0;
            self.last_t = te;
        }
        let repeats = self.repeats;
        let prog = rhs.prog;
        // settling a comparator re-evaluates: decide from a snapshot
        self.end.copy_from_slice(&rhs.ws.guards);
        for i in 0..prog.switches().len() {
            if self.end[i] >= 0.0 {
                continue;
            }
            let sw = &prog.switches()[i];
            let comparator = matches!(sw.kind, SwitchKind::Comparator { .. });
            if comparator && self.delay > 0.0 {
                // a delayed relay: its switch is due later (once)
                if self.due[i].is_infinite() {
                    self.due[i] = te + self.delay;
                }
                continue;
            }
            // a comparator switching endlessly at one instant is held in its
            // slide (Filippov) once; if even that does not settle it, or for
            // any other switch, the run stops
            if repeats >= MAX_EVENTS_AT_ONE_TIME
                && (!comparator || repeats >= 2 * MAX_EVENTS_AT_ONE_TIME)
            {
                return Err(RunError::Chattering {
                    element: prog.names()[sw.out as usize].clone(),
                    t: rhs.now(),
                });
            }
            let cur_mode = rhs.ws.modes[i];
            if comparator && repeats == MAX_EVENTS_AT_ONE_TIME && cur_mode != SLIDING {
                if let Some(c) = prog.sliding(&rhs.ws).filter(|&c| c != i) {
                    return Err(RunError::MultipleSliding {
                        first: prog.names()[prog.switches()[c].out as usize].clone(),
                        second: prog.names()[sw.out as usize].clone(),
                        t: rhs.now(),
                    });
                }
                rhs.ws.modes[i] = SLIDING;
                self.held.push(sw.out);
                self.push(rhs.offset, rhs.t, sw.out, EventKind::SlideStart);
                continue;
            }
            let kind = match sw.kind {
                SwitchKind::Comparator { .. } => {
                    let prefer = match cur_mode {
                        SwitchMode::Hi => LO,
                        SwitchMode::Lo => HI,
                        // leaving a slide: to the side that stopped attracting
                        _ if -rhs.ws.sdot.0 < rhs.ws.sdot.1 => HI,
                        _ => LO,
                    };
                    let m = settle(rhs, i, prefer, &cur.x, scratch)?;
                    let m = if cur_mode == SLIDING && m == SLIDING {
                        prefer
                    } else {
                        m
                    };
                    rhs.ws.modes[i] = m;
                    match (cur_mode, m) {
                        (_, SLIDING) => EventKind::SlideStart,
                        (SLIDING, _) => EventKind::SlideEnd,
                        _ => EventKind::Switch,
                    }
                }
                SwitchKind::Dfg { .. } => {
                    rhs.ws.modes[i] = prog.next_mode(i, &rhs.ws.sig, cur_mode);
                    EventKind::Breakpoint
                }
                _ => {
                    rhs.ws.modes[i] = prog.next_mode(i, &rhs.ws.sig, cur_mode);
                    EventKind::Corner
                }
            };
            self.push(rhs.offset, rhs.t, sw.out, kind);
        }
        Ok(())
    }

    /// The events with their elements' names, and the chatter summary over
    /// windows of `interval`.
    pub fn finish(&self, names: &[String], interval: f64) -> (Vec<Event>, Vec<Chatter>) {
        let events: Vec<Event> = self
            .log
            .iter()
            .map(|&(t, slot, kind)| Event {
                t,
                element: if kind == EventKind::Mode {
                    "machine".to_string()
                } else {
                    names[slot as usize].clone()
                },
                kind,
            })
            .collect();
        let held: Vec<String> = self
            .held
            .iter()
            .map(|&s| names[s as usize].clone())
            .collect();
        let mut chatter = chatter(&events, interval, &held);
        for c in &mut chatter {
            c.delay = self.delay;
        }
        (events, chatter)
    }
}

/// Set every switch from the signals at `cur` (comparators exactly at
/// zero by their flow), evaluating with the integrators stopped. `scratch`
/// is for a comparator's settling.
///
/// # Errors
/// An evaluation's, or two comparators sliding at once.
pub fn init_modes(rhs: &mut Rhs, cur: &mut State, scratch: &mut [f64]) -> Result<(), RunError> {
    let prog = rhs.prog;
    // a slide is re-decided from the state, never carried over
    for m in rhs.ws.modes.iter_mut() {
        if *m == SLIDING {
            *m = LO;
        }
    }
    for _ in 0..=prog.switches().len() + 1 {
        let op = rhs.operate;
        rhs.operate = false;
        let r = rhs.eval(rhs.t, &cur.x, &mut cur.f);
        rhs.operate = op;
        r?;
        let mut changed = false;
        for i in 0..prog.switches().len() {
            let m_cur = rhs.ws.modes[i];
            let m = prog.natural_mode(i, &rhs.ws.sig, m_cur);
            if m != m_cur {
                rhs.ws.modes[i] = m;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    // comparators exactly at zero: slide, or take the side the flow goes to
    for i in 0..prog.switches().len() {
        if let SwitchKind::Comparator { terms, .. } = prog.switches()[i].kind {
            rhs.eval(rhs.t, &cur.x, &mut cur.f)?;
            if prog.sum(terms, &rhs.ws.sig) == 0.0 && rhs.ws.modes[i] != SLIDING {
                let m_cur = rhs.ws.modes[i];
                settle(rhs, i, m_cur, &cur.x, scratch)?;
            }
        }
    }
    Ok(())
}

/// Settle comparator `i` at state `x`, enforcing one sliding mode.
fn settle(
    rhs: &mut Rhs,
    i: usize,
    prefer: SwitchMode,
    x: &[f64],
    scratch: &mut [f64],
) -> Result<SwitchMode, RunError> {
    let prog = rhs.prog;
    let other = prog.sliding(&rhs.ws).filter(|&c| c != i);
    rhs.evals += 2;
    rhs.ws.t = rhs.now();
    let m = prog.settle_comparator(i, x, &mut rhs.ws, scratch, prefer);
    if m == SLIDING {
        if let Some(c) = other {
            return Err(RunError::MultipleSliding {
                first: prog.names()[prog.switches()[c].out as usize].clone(),
                second: prog.names()[prog.switches()[i].out as usize].clone(),
                t: rhs.now(),
            });
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exec::overload::tests::Lcg;

    /// The screen never passes over a guard `graze` would look at: over
    /// a million guards sampled where both answers occur (values from
    /// far above zero to just across it, slopes and curvatures of every
    /// size, step ratios 1/100 to 100, NaN), whenever `far_from_zero`
    /// says so `graze` finds nothing; and it spares most of the guards
    /// well away from zero (else it would screen nothing).
    #[test]
    fn the_screen_passes_over_no_graze() {
        let mut rng = Lcg(14);
        let (mut screened, mut grazes, mut far) = (0, 0, 0);
        for k in 0..1_000_000 {
            let scale = 10f64.powf(-6.0 + 9.0 * rng.next());
            let h = 10f64.powf(-7.0 + 5.0 * rng.next());
            let hp = h * 10f64.powf(-2.0 + 4.0 * rng.next());
            // a parabola's values at -hp, 0, h: every other one with its
            // vertex near the step and its minimum near zero (the grazes
            // and the screen's edge), the others any height, slope and
            // curvature
            let a = scale / (h * h) * (rng.next() - 0.3) * 10f64.powf(-4.0 + 4.0 * rng.next());
            let (b, c) = if k % 2 == 0 {
                let tv = h * (4.0 * rng.next() - 1.5);
                let low = scale * (rng.next() - 0.3) * 10f64.powf(-6.0 + 6.0 * rng.next());
                (-2.0 * a * tv, a * tv * tv + low)
            } else {
                let b = scale / h * (rng.next() - 0.5) * 10f64.powf(-3.0 + 3.0 * rng.next());
                (b, scale * (rng.next() - 0.2))
            };
            let (mut gp, g0, g1) = (a * hp * hp - b * hp + c, c, a * h * h + b * h + c);
            if k % 1000 == 0 {
                gp = f64::NAN;
            }
            if g0 < 0.0 || g1 < 0.0 {
                continue;
            }
            let dip = graze(gp, g0, g1, hp, h);
            grazes += usize::from(dip.is_some());
            if far_from_zero(gp, g0, g1, hp, h) {
                screened += 1;
                assert_eq!(dip, None, "{gp:e} {g0:e} {g1:e} {hp:e} {h:e}");
            }
            far += usize::from(g0.min(g1) > 10.0 * (g1 - g0).abs().max((g0 - gp).abs()));
        }
        assert!(grazes > 10_000, "{grazes} grazes");
        assert!(
            screened >= far && far > 100_000,
            "{screened} screened, {far} far"
        );
    }

    /// Events on `n` switches whose noise swings by `swing` (a machine
    /// without a program: only the fields the screen reads matter).
    fn bare(swing: &[f64], probe: f64) -> Events {
        let n = swing.len();
        let nan = vec![f64::NAN; n];
        Events {
            start: vec![0.0; n],
            end: vec![0.0; n],
            log: Vec::new(),
            held: Vec::new(),
            repeats: 0,
            last_t: f64::NAN,
            delay: 0.0,
            due: vec![f64::INFINITY; n],
            crossed: nan.clone(),
            delayed: vec![false; n],
            lines: swing
                .iter()
                .map(|&s| [0.5 * s / NOISE_LINES as f64; NOISE_LINES])
                .collect(),
            swing: swing.to_vec(),
            omega: [1e3; NOISE_LINES],
            probe,
            prev: nan.clone(),
            prev_h: f64::NAN,
            prev_end: nan.clone(),
            next: nan.clone(),
            next_end: nan,
            lanes: Width::detect(),
            looked: false,
        }
    }

    /// The quiet pass says "nothing to look at" only where the loop of
    /// `locate` passes over every switch: each guard at or above zero at
    /// both ends, none the noise could take across ([`Events::noise_may_cross`]),
    /// and with the history none `far_from_zero` leaves to `graze`; its
    /// history is the slice comparison it replaces, and it copies the
    /// step's ends; four lanes wide (where the processor has AVX) and one
    /// at a time it answers the same. Over 200 000 sets of one to nine
    /// guards, from far above zero to across it, with and without noise,
    /// NaN and -0 among them; and it is quiet for most sets well away from
    /// zero (else it screens nothing).
    #[test]
    fn the_quiet_pass_is_the_loop_passing_over() {
        let mut rng = Lcg(15);
        let (mut quiet_far, mut far_sets, mut loud) = (0, 0, 0);
        for k in 0..200_000 {
            let noisy = k % 3 == 0;
            let n = 1 + k % 9;
            let swing: Vec<f64> = (0..n)
                .map(|_| if noisy { 1e-3 * rng.next() } else { 0.0 })
                .collect();
            let mut ev = bare(&swing, if noisy { 1e-4 } else { f64::INFINITY });
            let h = 10f64.powf(-6.0 + 4.0 * rng.next());
            ev.prev_h = if k % 7 == 0 {
                f64::NAN
            } else {
                h * 10f64.powf(-1.0 + 2.0 * rng.next())
            };
            let low = k % 2 == 0;
            for i in 0..n {
                let g = |rng: &mut Lcg| {
                    let v = if low {
                        1e-2 * (rng.next() - 0.1)
                    } else {
                        1.0 + 1e-3 * rng.next()
                    };
                    match (rng.next() * 1000.0) as u32 {
                        0 => f64::NAN,
                        1 => -0.0,
                        _ => v,
                    }
                };
                ev.start[i] = g(&mut rng);
                ev.end[i] = g(&mut rng);
                ev.prev[i] = g(&mut rng);
                ev.prev_end[i] = if rng.next() < 0.9 {
                    ev.start[i]
                } else {
                    g(&mut rng)
                };
            }
            let (history, quiet) = ev.quiet(h);
            ev.lanes = Width::One;
            assert_eq!(ev.quiet(h), (history, quiet), "set {k}");
            assert_eq!(history, ev.prev_h > 0.0 && ev.start == ev.prev_end);
            assert!(ev
                .next
                .iter()
                .zip(&ev.start)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            assert!(ev
                .next_end
                .iter()
                .zip(&ev.end)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            let passes = (0..n).all(|i| {
                let (g0, g1) = (ev.start[i], ev.end[i]);
                g0 >= 0.0
                    && g1 >= 0.0
                    && !ev.noise_may_cross(i, g0, g1, h)
                    && (!history || far_from_zero(ev.prev[i], g0, g1, ev.prev_h, h))
            });
            assert!(!quiet || passes, "set {k}");
            loud += usize::from(!quiet);
            if !low && history {
                far_sets += 1;
                quiet_far += usize::from(quiet);
            }
        }
        assert!(loud > 50_000, "{loud} sets looked at");
        assert!(
            quiet_far * 10 > far_sets * 9,
            "{quiet_far} of {far_sets} far sets quiet"
        );
    }
}
