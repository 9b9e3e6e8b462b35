//! The recorder: the record times of a repetition, and the samples taken
//! there into the [`Record`] (all of them, or a ring of the latest).

use super::record::{Record, TraceData};
use super::{Overloads, Rhs, RunPlan};

/// The record being written and the next record time.
#[derive(Debug)]
pub struct Sampler {
    /// The record so far.
    pub record: Record,
    /// The latest sample's trace values and lamps, and where it was taken.
    values: Vec<f64>,
    lamps: Vec<bool>,
    t: f64,
    rep: u32,
    /// The index of the next record time in the repetition.
    next: u64,
    /// The first record time of the repetition.
    origin: f64,
    interval: f64,
    /// Samples kept at most ([`super::Executor::keep_last`]).
    keep: usize,
}

impl Sampler {
    /// An empty record of `plan`'s traces of a program with `amplifiers`.
    pub fn new(plan: &RunPlan, rhs: &Rhs) -> Self {
        let prog = rhs.prog;
        Sampler {
            record: Record {
                title: plan.title.clone(),
                time_scale: prog.time_scale(),
                traces: plan
                    .traces
                    .iter()
                    .map(|t| TraceData {
                        label: t.label.clone(),
                        unit: t.unit.clone(),
                        factor: t.factor,
                        signal: prog.names()[t.slot as usize].clone(),
                        values: Vec::new(),
                    })
                    .collect(),
                xy: plan.xy.clone(),
                reference: prog.scaled().then_some(prog.reference()),
                ..Record::default()
            },
            values: vec![0.0; plan.traces.len()],
            lamps: vec![false; prog.amplifiers().len()],
            t: 0.0,
            rep: 0,
            next: 0,
            origin: 0.0,
            interval: plan.settings.record_interval,
            keep: usize::MAX,
        }
    }

    /// Keep at most `2n − 1` samples (see [`super::Executor::keep_last`]).
    pub fn keep_last(&mut self, n: usize) {
        self.keep = n.max(1);
    }

    /// A new repetition: record times from 0.
    pub fn restart(&mut self) {
        self.origin = 0.0;
        self.next = 0;
    }

    /// The next record time of the repetition.
    pub fn next_time(&self) -> f64 {
        self.time(self.next)
    }

    fn time(&self, k: u64) -> f64 {
        self.origin + k as f64 * self.interval
    }

    /// After a resume at `t`: the next record time strictly after it.
    pub fn skip_to(&mut self, t: f64) {
        let ri = self.interval;
        let mut k = (t / ri).floor().max(0.0) as u64;
        while self.time(k) <= t + 1e-9 * ri {
            k += 1;
        }
        self.next = k;
    }

    /// Record the traces of the last evaluation as the sample at `t` of
    /// repetition `rep` (starting at `offset`), with the overload lamps.
    pub fn take(&mut self, rhs: &Rhs, plan: &RunPlan, overloads: &Overloads, t: f64, rep: u32) {
        let t = rhs.offset + t;
        let rec = &mut self.record;
        if rec.times.len() >= self.keep.saturating_mul(2) {
            // drop the oldest half at once: amortised O(1) a sample, and
            // the vectors keep their capacity (no allocation)
            let old = rec.times.len() - self.keep + 1;
            rec.times.drain(..old);
            rec.repetition.drain(..old);
            for tr in &mut rec.traces {
                tr.values.drain(..old);
            }
        }
        rec.times.push(t);
        rec.repetition.push(rep);
        // each trace's signal read once, into the latest sample and its
        // trace in one pass
        let sig = &rhs.ws.sig;
        let latest = self.values.iter_mut().zip(&plan.traces);
        for ((v, tr), data) in latest.zip(&mut rec.traces) {
            *v = sig[tr.slot as usize];
            data.values.push(*v);
        }
        self.next += 1;
        overloads.lamps(rhs, &mut self.lamps);
        self.t = t;
        self.rep = rep;
    }

    /// The latest sample: time on the run's clock, repetition, values, lamps.
    pub fn latest(&self) -> (f64, u32, &[f64], &[bool]) {
        (self.t, self.rep, &self.values, &self.lamps)
    }
}
