//! The executor: a run in progress, advanced one stop at a time.
//!
//! [`Executor::advance`] takes the run to its next stop and says why it
//! stopped ([`Stop`]): a sample recorded, a step taken, an event handled, a
//! change of the computer's mode, or the end. [`Executor::run`] is a loop
//! over it that calls an observer at every sample; the server, a realtime
//! run and the analyses drive the same executor themselves. The parts: the
//! right-hand side ([`Rhs`]), the stepper ([`Stepper`]), the events
//! ([`Events`]), the recorder ([`Sampler`]) and the overload tracking
//! ([`Overloads`]); the executor holds the current point and the clock
//! (repetitions and the mode schedule).

use super::events::{init_modes, Events};
use super::overload::Inside;
use super::record::{EventKind, Record, Stats};
use super::rhs::StepEnd;
use super::stepper::{exact::Crest, for_method, Restart, State, Stepper};
use super::{Control, Overloads, Resume, Rhs, RunError, RunPlan, Sample, Sampler};
use crate::compile::Program;
use crate::patch::{Method, Mode};

/// A state beyond this many machine units (or problem units on an unscaled
/// patch) is taken as divergence.
const DIVERGENCE: f64 = 1e12;

/// The signals, the limit flags and the rates of the static check.
pub(super) type StaticPoint<'a> = (&'a [f64], &'a [bool], &'a [f64]);

/// Why [`Executor::advance`] returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// A sample was recorded; [`Executor::sample`] shows it.
    Sample,
    /// A step was taken; the run is at `t` (the run's clock).
    Step {
        /// Computer time.
        t: f64,
    },
    /// One or more switches changed mode at `t`.
    Event {
        /// Computer time.
        t: f64,
    },
    /// The mode schedule changed the computer's mode at `t`.
    Mode {
        /// Computer time.
        t: f64,
    },
    /// The run is over ([`Executor::finish`] gives the record).
    End,
}

/// Where the run is between two stops.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Start the current repetition (from IC, or the resume point).
    Begin,
    /// Take the next step (or change mode, or end the repetition).
    Step,
    /// A step was accepted: samples strictly inside it (before its end or
    /// its first event at fraction `event`) come first, then it is taken.
    Within {
        h: f64,
        t_end: f64,
        event: Option<f64>,
    },
    /// Samples due at the current time, after a step of `h`.
    Due { h: f64 },
    /// The run is over.
    Done,
}

/// Repetitions and the mode schedule.
#[derive(Debug)]
struct Clock {
    rep: u32,
    reps: u32,
    /// A repetition's length (the run's duration if not repetitive).
    period: f64,
    /// Mode changes, in computer time from the start of each repetition.
    schedule: Vec<(f64, Mode)>,
    next_change: usize,
    /// Where the run continues from instead of from IC.
    resume: Option<Resume>,
}

/// A run in progress: the program evaluated, the stepper, the current
/// point, the events, the record and the clock.
#[derive(Debug)]
pub struct Executor<'p> {
    plan: &'p RunPlan,
    rhs: Rhs<'p>,
    stepper: Box<dyn Stepper>,
    /// The current point.
    cur: State,
    /// A point inside the last step (events, samples), and scratch.
    mid: State,
    /// A point inside the last step where a crest is looked for.
    inside: State,
    /// The signals and limit flags at the end of the last step, restored
    /// after evaluations inside it.
    end: StepEnd,
    events: Events,
    sampler: Sampler,
    overloads: Overloads,
    /// The amplifiers on an exactly integrated oscillator, their crests
    /// taken in closed form ([`Executor::exact_crests`]).
    closed: Vec<Crest>,
    clock: Clock,
    stats: Stats,
    max_steps: u64,
    phase: Phase,
    /// Whether the latest sample's state is `mid` (inside a step).
    sample_in_step: bool,
}

impl<'p> Executor<'p> {
    /// Prepare a run.
    ///
    /// # Errors
    /// Unusable run settings (non-positive step, duration or interval).
    pub fn new(prog: &'p Program, plan: &'p RunPlan) -> Result<Self, RunError> {
        let s = &plan.settings;
        let positive = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RunError::Settings(format!(
                    "{what} must be a positive number, not {v}"
                )))
            }
        };
        positive(s.record_interval, "record_interval")?;
        if s.repetitive.is_none() {
            positive(s.duration, "duration")?;
        }
        let stepper = for_method(s, prog, positive)?;
        if let Some(r) = &s.repetitive {
            positive(r.period, "the repetitive period")?;
            if r.count == 0 {
                return Err(RunError::Settings(
                    "the repetitive count must be at least 1".into(),
                ));
            }
        }
        let (reps, period) = match &s.repetitive {
            Some(r) => (r.count, r.period),
            None => (1, s.duration),
        };
        let mut schedule: Vec<(f64, Mode)> = s
            .schedule
            .iter()
            .filter(|m| m.at > 0.0 && m.at < period)
            .map(|m| (m.at, m.mode))
            .collect();
        schedule.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n = prog.n_states();
        let rhs = Rhs::new(prog);
        let sampler = Sampler::new(plan, &rhs);
        let end = StepEnd::new(&rhs);
        // the accuracy the peaks are located to (a fixed step: the finest)
        let rtol = match s.method {
            Method::DormandPrince { rtol, .. } | Method::Dop853 { rtol, .. } => rtol,
            Method::Rk4 { .. } => 0.0,
        };
        let mut overloads = Overloads::new(prog.amplifiers(), rtol);
        let closed = stepper.exact().map_or(Vec::new(), |e| e.crests_of(prog));
        for c in &closed {
            overloads.close(c.amp);
        }
        Ok(Executor {
            plan,
            rhs,
            stepper,
            cur: State::new(n),
            mid: State::new(n),
            inside: State::new(n),
            end,
            events: Events::new(prog),
            sampler,
            overloads,
            closed,
            clock: Clock {
                rep: 0,
                reps,
                period,
                schedule,
                next_change: 0,
                resume: None,
            },
            stats: Stats::default(),
            max_steps: s.max_steps.unwrap_or(crate::patch::DEFAULT_MAX_STEPS),
            phase: Phase::Begin,
            sample_in_step: false,
        })
    }

    /// Keep only the latest samples in the returned record, from `n` (at
    /// least 1) to `2n − 1` of them (the oldest `n` are dropped at once, so
    /// a sample costs O(1) and nothing is reallocated): for a run watched
    /// live (the server), whose record would otherwise grow without end.
    /// The observer still sees every sample; peaks and overloads still
    /// cover the whole run.
    pub fn keep_last(mut self, n: usize) -> Self {
        self.sampler.keep_last(n);
        self
    }

    /// Continue the run from `from` instead of from IC (before the first
    /// [`Executor::advance`]): the clock starts at `from.t` of repetition
    /// `from.rep`, each integrator at its carried output (or its IC), the
    /// switches re-decided from that state, the mode schedule in the mode
    /// it has at that time (in IC the carried outputs give way to the ICs;
    /// HOLD holds them). The first sample is at `from.t` itself, with this
    /// program's outputs there; the record holds that sample and what
    /// follows, nothing before `from.t`. Later repetitions start from IC as
    /// usual.
    ///
    /// # Errors
    /// `from` with a time that is not finite or not within the repetition,
    /// a repetition beyond the run's, or a state count other than the
    /// program's integrators; and a run already started.
    pub fn start_from(&mut self, from: &Resume) -> Result<(), RunError> {
        let (reps, end) = (self.clock.reps, self.clock.period);
        if self.phase != Phase::Begin || self.clock.rep != 0 || self.stats.steps > 0 {
            return Err(RunError::Settings(
                "a run can only be resumed before it starts".into(),
            ));
        }
        if !(from.t.is_finite() && from.t >= 0.0 && from.t <= end) || from.rep >= reps {
            return Err(RunError::Settings(format!(
                "cannot resume at t = {} s of repetition {}: the run has {reps} of {end} s",
                from.t, from.rep
            )));
        }
        let n = self.rhs.prog.n_states();
        if from.states.len() != n {
            return Err(RunError::Settings(format!(
                "cannot resume with {} states: the program has {n} integrators",
                from.states.len(),
            )));
        }
        self.clock.rep = from.rep;
        self.clock.resume = Some(from.clone());
        Ok(())
    }

    /// Run to the end, calling `observer` at every recorded sample. The
    /// observer can stop the run early; the record so far is returned.
    ///
    /// # Errors
    /// Divergence, a domain error, a failed implicit solve, step underflow,
    /// chattering, two simultaneous sliding modes, or a spent step budget.
    pub fn run(mut self, observer: &mut dyn FnMut(&Sample) -> Control) -> Result<Record, RunError> {
        loop {
            match self.advance()? {
                Stop::End => break,
                Stop::Sample => {
                    if observer(&self.sample()) == Control::Stop {
                        break;
                    }
                }
                Stop::Step { .. } | Stop::Event { .. } | Stop::Mode { .. } => {}
            }
        }
        Ok(self.finish())
    }

    /// [`Executor::start_from`] `from`, then [`Executor::run`].
    ///
    /// # Errors
    /// As those two.
    pub fn resume(
        mut self,
        from: &Resume,
        observer: &mut dyn FnMut(&Sample) -> Control,
    ) -> Result<Record, RunError> {
        self.start_from(from)?;
        self.run(observer)
    }

    /// The latest sample (after [`Stop::Sample`]).
    pub fn sample(&self) -> Sample<'_> {
        let (t, rep, values, lamps) = self.sampler.latest();
        Sample {
            t,
            rep,
            values,
            lamps,
            states: if self.sample_in_step {
                &self.mid.x
            } else {
                &self.cur.x
            },
        }
    }

    /// The current time on the run's clock.
    pub fn now(&self) -> f64 {
        self.rhs.now()
    }

    /// Take the run to its next stop. After [`Stop::End`] or an error the
    /// run is over and every further call returns [`Stop::End`].
    ///
    /// # Errors
    /// As [`Executor::run`].
    pub fn advance(&mut self) -> Result<Stop, RunError> {
        let r = self.next_stop();
        if r.is_err() {
            self.phase = Phase::Done;
        }
        r
    }

    fn next_stop(&mut self) -> Result<Stop, RunError> {
        loop {
            match self.phase {
                Phase::Done => return Ok(Stop::End),
                Phase::Begin => {
                    self.begin()?;
                    return Ok(Stop::Sample);
                }
                Phase::Step => {
                    let due = self.events.next_due();
                    if self.rhs.t >= due {
                        self.fire_due()?;
                        return Ok(Stop::Event { t: self.now() });
                    }
                    let end = self.clock.period;
                    let stop = self
                        .clock
                        .schedule
                        .get(self.clock.next_change)
                        .map_or(end, |c| c.0.min(end));
                    if self.rhs.t >= stop {
                        if stop >= end {
                            self.clock.rep += 1;
                            if self.clock.rep >= self.clock.reps {
                                self.phase = Phase::Done;
                                return Ok(Stop::End);
                            }
                            self.phase = Phase::Begin;
                            continue;
                        }
                        let mode = self.clock.schedule[self.clock.next_change].1;
                        self.clock.next_change += 1;
                        self.change_mode(mode)?;
                        self.events.new_stretch();
                        return Ok(Stop::Mode { t: self.now() });
                    }
                    self.step(stop.min(due))?;
                }
                Phase::Within { h, t_end, event } => {
                    let tr = self.sampler.next_time();
                    if tr > self.rhs.t && tr < t_end - 1e-9 * h {
                        // a sample inside the step, from its extension
                        let theta = (tr - self.rhs.t) / h;
                        let rhs = &mut self.rhs;
                        self.stepper
                            .interpolate(rhs, &self.cur, theta, h, &mut self.mid.x)?;
                        rhs.eval(tr, &self.mid.x, &mut self.mid.f)?;
                        self.overloads.look(&self.rhs, tr);
                        self.take_sample(tr, true);
                        return Ok(Stop::Sample);
                    }
                    self.phase = Phase::Due { h };
                    return match event {
                        None => {
                            self.commit(t_end)?;
                            Ok(Stop::Step { t: self.now() })
                        }
                        Some(theta) => {
                            self.handle_event(theta, h, t_end)?;
                            Ok(Stop::Event { t: self.now() })
                        }
                    };
                }
                Phase::Due { h } => {
                    let tr = self.sampler.next_time();
                    if tr <= self.rhs.t + 1e-9 * h {
                        self.take_sample(tr, false);
                        return Ok(Stop::Sample);
                    }
                    self.phase = Phase::Step;
                }
            }
        }
    }

    /// Start repetition `clock.rep`: from IC, or from the resume point.
    fn begin(&mut self) -> Result<(), RunError> {
        let rep = self.clock.rep;
        self.rhs.offset = rep as f64 * self.clock.period;
        self.rhs.t = 0.0;
        self.rhs.operate = true;
        self.sampler.restart();
        self.clock.next_change = 0;
        self.events.new_stretch();
        let resumed = self.clock.resume.take_if(|r| r.rep == rep);
        if let Some(r) = &resumed {
            self.clock.next_change = self.resume_at(r)?;
        } else {
            self.reset()?;
            if rep > 0 {
                self.events.push(self.rhs.offset, 0.0, 0, EventKind::Mode);
            }
        }
        self.overloads.track(&self.rhs, self.rhs.t);
        self.take_sample(self.rhs.t, false);
        if resumed.is_some() {
            self.sampler.skip_to(self.rhs.t);
        }
        self.phase = Phase::Step;
        Ok(())
    }

    /// Take one step towards `stop` (retrying rejected ones), locate its
    /// first event, and move to the samples inside it.
    fn step(&mut self, stop: f64) -> Result<(), RunError> {
        let (h, tn) = loop {
            if self.stats.steps + self.stats.rejected >= self.max_steps {
                return Err(RunError::StepBudget {
                    steps: self.stats.steps + self.stats.rejected,
                    t: self.now(),
                });
            }
            let target = if self.stepper.lands_on_samples() {
                // equal steps land on every record time
                stop.min(self.sampler.next_time().max(self.rhs.t))
            } else {
                stop
            };
            let (h, tn) = self.stepper.choose(&mut self.rhs, &mut self.cur, target)?;
            if self.stepper.try_step(&mut self.rhs, &self.cur, h)? {
                break (h, tn);
            }
            self.stats.rejected += 1;
        };
        self.stats.steps += 1;
        let rec = &mut self.sampler.record;
        rec.largest_step = rec.largest_step.max(h);
        self.events.end.copy_from_slice(&self.rhs.ws.guards);
        self.end.save(&self.rhs);
        // earliest event in the step, as a fraction of it
        let event = self.events.locate(
            &mut self.rhs,
            self.stepper.as_mut(),
            &self.cur,
            &mut self.mid,
            h,
        )?;
        if self.events.looked {
            // the workspace holds a point inside the step: the overload
            // lamps read the step's end
            self.end.restore(&mut self.rhs);
        }
        let t_end = match event {
            None => {
                self.exact_crests(h, 1.0);
                if self.overloads.track(&self.rhs, tn) {
                    self.crests(h, 1.0)?;
                    self.end.restore(&mut self.rhs);
                }
                tn
            }
            Some(theta) => self.rhs.t + theta * h,
        };
        self.phase = Phase::Within { h, t_end, event };
        Ok(())
    }

    /// Move to the end `tn` of the step just taken (no event in it).
    fn commit(&mut self, tn: f64) -> Result<(), RunError> {
        self.rhs.t = tn;
        self.stepper.accept(&mut self.cur);
        self.end.restore(&mut self.rhs);
        self.events.start.copy_from_slice(&self.events.end);
        self.check_divergence()
    }

    /// Move to just past the event at fraction `theta` of the step of
    /// length `h` (time `te`) and switch there.
    fn handle_event(&mut self, theta: f64, h: f64, te: f64) -> Result<(), RunError> {
        self.stepper
            .interpolate(&mut self.rhs, &self.cur, theta, h, &mut self.mid.x)?;
        self.rhs.eval(te, &self.mid.x, &mut self.mid.f)?;
        self.exact_crests(h, theta);
        if self.overloads.track(&self.rhs, te) {
            self.crests(h, theta)?;
            self.rhs.eval(te, &self.mid.x, &mut self.mid.f)?;
        }
        std::mem::swap(&mut self.cur, &mut self.mid);
        self.rhs.t = te;
        self.events
            .switch(&mut self.rhs, &self.cur, &mut self.mid.f)?;
        self.after_switch()?;
        self.check_divergence()?;
        self.stepper.restart(Restart::Event);
        Ok(())
    }

    /// Look for the crests [`Overloads::track`] found possible in the step
    /// of length `h` just taken, up to its fraction `hi`.
    fn crests(&mut self, h: f64, hi: f64) -> Result<(), RunError> {
        let mut inside = Inside {
            rhs: &mut self.rhs,
            stepper: self.stepper.as_mut(),
            cur: &self.cur,
            at: &mut self.inside,
            h,
        };
        self.overloads.crests(&mut inside, hi)
    }

    /// The crests of the exact oscillators' amplifiers in the step of
    /// length `h` just taken, up to its fraction `hi`, from their closed
    /// form: no evaluation (in OP only: elsewhere the oscillators stand).
    fn exact_crests(&mut self, h: f64, hi: f64) {
        if self.closed.is_empty() || !self.rhs.operate {
            return;
        }
        let Some(e) = self.stepper.exact() else {
            return;
        };
        let (rhs, overloads) = (&self.rhs, &mut self.overloads);
        e.crests(&self.closed, &self.cur.x, hi * h, |amp, v, tau| {
            if overloads.tops(amp, v) {
                overloads.offer(rhs, amp, v, rhs.t + tau());
            }
        });
    }

    /// At the time a delayed comparator switch is due: switch there.
    fn fire_due(&mut self) -> Result<(), RunError> {
        if self.events.fire(&mut self.rhs) {
            self.after_switch()?;
            self.stepper.restart(Restart::Event);
        }
        Ok(())
    }

    fn take_sample(&mut self, t: f64, in_step: bool) {
        let rep = self.clock.rep;
        self.sampler
            .take(&self.rhs, self.plan, &self.overloads, t, rep);
        self.sample_in_step = in_step;
    }

    /// The record of the run so far, with its statistics, events, chatter
    /// and overloads.
    pub fn finish(mut self) -> Record {
        self.stats.rhs_evals = self.rhs.evals;
        self.stats.events = self.events.count();
        let mut record = std::mem::take(&mut self.sampler.record);
        record.stats = self.stats;
        let (events, chatter) = self
            .events
            .finish(self.rhs.prog.names(), self.plan.settings.record_interval);
        record.events = events;
        record.chatter = chatter;
        self.overloads.finish(&self.rhs, &mut record);
        record
    }

    /// Reset: integrators to −IC, switches to their natural modes.
    pub(super) fn reset(&mut self) -> Result<(), RunError> {
        let prog = self.rhs.prog;
        self.events.clear_due();
        self.cur.x.iter_mut().for_each(|v| *v = 0.0);
        // IC inputs may read other integrators: iterate to a fixed point.
        for _ in 0..=prog.n_states() + 1 {
            // Until the ICs settle the states are provisional (all zero at
            // first): an input outside its domain there, such as a divider
            // by an integrator whose IC is not yet applied, is no error. The
            // evaluation below, at the settled ICs, decides.
            match init_modes(&mut self.rhs, &mut self.cur, &mut self.mid.f) {
                Ok(()) | Err(RunError::Domain { .. } | RunError::HighGain { .. }) => {}
                Err(e) => return Err(e),
            }
            let mut changed = false;
            for (i, integ) in prog.integrators().iter().enumerate() {
                let v = integ.ic.map_or(0.0, |s| -self.rhs.ws.sig[s as usize]);
                if v != self.cur.x[i] {
                    self.cur.x[i] = v;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        init_modes(&mut self.rhs, &mut self.cur, &mut self.mid.f)?;
        self.after_switch()?;
        self.stepper.restart(Restart::Reset);
        Ok(())
    }

    /// Put the run at `r` (checked by [`Executor::start_from`]): reset at
    /// `r.t` for the ICs, the carried states over them unless the schedule
    /// has the machine in IC then, the switches re-decided. Returns the
    /// index of the first schedule entry still to come.
    fn resume_at(&mut self, r: &Resume) -> Result<usize, RunError> {
        let schedule = &self.clock.schedule;
        self.rhs.t = r.t;
        let next_change = schedule.iter().take_while(|c| c.0 <= r.t).count();
        let mode = next_change
            .checked_sub(1)
            .map_or(Mode::Op, |i| schedule[i].1);
        self.rhs.operate = mode == Mode::Op;
        self.reset()?;
        if mode != Mode::Ic {
            for (x, s) in self.cur.x.iter_mut().zip(&r.states) {
                if let Some(v) = s {
                    *x = *v;
                }
            }
            init_modes(&mut self.rhs, &mut self.cur, &mut self.mid.f)?;
            self.after_switch()?;
        }
        Ok(next_change)
    }

    /// Re-evaluate at the current state after a change of modes.
    fn after_switch(&mut self) -> Result<(), RunError> {
        self.rhs.eval(self.rhs.t, &self.cur.x, &mut self.cur.f)?;
        self.overloads.restart(&self.rhs, self.rhs.t);
        self.events.start.copy_from_slice(&self.rhs.ws.guards);
        Ok(())
    }

    fn change_mode(&mut self, mode: Mode) -> Result<(), RunError> {
        self.events
            .push(self.rhs.offset, self.rhs.t, 0, EventKind::Mode);
        match mode {
            Mode::Op => self.rhs.operate = true,
            Mode::Hold => self.rhs.operate = false,
            Mode::Ic => {
                self.rhs.operate = false;
                let t = self.rhs.t;
                self.reset()?;
                self.rhs.t = t;
                self.rhs.operate = false;
            }
        }
        self.after_switch()?;
        self.stepper.restart(Restart::Mode);
        Ok(())
    }

    fn check_divergence(&self) -> Result<(), RunError> {
        let prog = self.rhs.prog;
        let x = &self.cur.x;
        let limit = DIVERGENCE * prog.reference().max(1.0);
        // the common case, every state finite and within the limit
        if x.iter().all(|v| v.abs() <= limit) {
            return Ok(());
        }
        let mut worst = (0usize, 0.0f64);
        for (i, v) in x.iter().enumerate() {
            let size = if v.is_finite() {
                v.abs()
            } else {
                f64::INFINITY
            };
            if size > limit && size > worst.1 {
                worst = (i, size);
            }
        }
        if worst.1 > 0.0 {
            let slot = prog.integrators()[worst.0].out;
            return Err(RunError::Diverged {
                element: prog.names()[slot as usize].clone(),
                t: self.now(),
                value: x[worst.0],
            });
        }
        Ok(())
    }

    /// For the static check: reset, then evaluate in OP at t = 0; the
    /// signals and the rates there.
    pub(super) fn static_point(&mut self) -> Result<StaticPoint<'_>, RunError> {
        self.reset()?;
        self.rhs.operate = true;
        self.rhs.eval(0.0, &self.cur.x, &mut self.cur.f)?;
        Ok((&self.rhs.ws.sig, &self.rhs.ws.clipped, &self.cur.f))
    }
}
