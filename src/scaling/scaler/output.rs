//! The scaled patch's other parts: its traces, its run settings (time
//! rule 1), the assembled patch, and the report.

use super::{is_ref, Scaler};
use crate::patch::{
    Diagnostic, Element, Machine, Method, ModeChange, Patch, PatchKind, Repetitive, RunSettings,
    Trace,
};
use crate::scaling::report::*;
use std::path::Path;

impl Scaler<'_> {
    pub(super) fn traces(&mut self) -> (Vec<Trace>, Vec<TraceReport>) {
        let mut rec = Vec::new();
        let mut rep = Vec::new();
        for t in &self.patch.record {
            match self.real_of(&t.signal) {
                Some(a) => {
                    rec.push(Trace {
                        label: t.label.clone(),
                        signal: a.id.clone(),
                        unit: t.unit.clone(),
                        factor: t.factor * a.w,
                    });
                    rep.push(TraceReport {
                        label: t.label.clone(),
                        signal: t.signal.clone(),
                        scaled_signal: a.id,
                        factor: (t.factor, t.factor * a.w),
                    });
                }
                None => self.diags.push(
                    Diagnostic::new(format!(
                        "trace `{}` records unknown signal `{}`",
                        t.label, t.signal
                    ))
                    .in_file(self.patch_file.map(Path::to_path_buf))
                    .field("record"),
                ),
            }
        }
        (rec, rep)
    }

    /// Time rule 1: every computer time of the run is `βt` times longer.
    pub(super) fn run_settings(&self) -> (RunSettings, RunReport) {
        let b = self.beta;
        let old = &self.patch.run;
        let m_int = self
            .patch
            .elements
            .iter()
            .filter(|(_, e)| matches!(e, Element::Integrator { .. }))
            .filter_map(|(id, _)| self.max_of(id).map(|m| m.max))
            .fold(0.0, f64::max);
        let atol_factor = if m_int > 0.0 {
            self.r_s / m_int
        } else {
            self.r_s / self.r_u
        };
        let (method, step, atol) = match &old.method {
            Method::Rk4 { step } => (
                Method::Rk4 { step: step * b },
                Some((*step, step * b)),
                None,
            ),
            Method::DormandPrince {
                rtol,
                atol,
                max_step,
                beta,
            } => (
                Method::DormandPrince {
                    rtol: *rtol,
                    atol: atol * atol_factor,
                    max_step: max_step.map(|m| m * b),
                    // the step control's weight: a pure number
                    beta: *beta,
                },
                max_step.map(|m| (m, m * b)),
                Some((*atol, atol * atol_factor)),
            ),
            Method::Dop853 {
                rtol,
                atol,
                max_step,
                beta,
            } => (
                Method::Dop853 {
                    rtol: *rtol,
                    atol: atol * atol_factor,
                    max_step: max_step.map(|m| m * b),
                    // the step control's weight: a pure number
                    beta: *beta,
                },
                max_step.map(|m| (m, m * b)),
                Some((*atol, atol * atol_factor)),
            ),
        };
        let run = RunSettings {
            method,
            duration: old.duration * b,
            record_interval: old.record_interval * b,
            schedule: old
                .schedule
                .iter()
                .map(|m| ModeChange {
                    at: m.at * b,
                    mode: m.mode,
                })
                .collect(),
            repetitive: old.repetitive.as_ref().map(|r| Repetitive {
                period: r.period * b,
                count: r.count,
            }),
            // the same steps of problem time: the budget carries over
            max_steps: old.max_steps,
            exact_linear: old.exact_linear,
        };
        let rep = RunReport {
            duration: (old.duration, run.duration),
            record_interval: (old.record_interval, run.record_interval),
            step,
            atol,
            schedule: old.schedule.len(),
            period: old.repetitive.as_ref().map(|r| (r.period, r.period * b)),
        };
        (run, rep)
    }

    pub(super) fn title(&self) -> String {
        if self.sheet.title.is_empty() {
            format!("{} (scaled)", self.patch.title)
        } else {
            self.sheet.title.clone()
        }
    }

    pub(super) fn assemble(&mut self, record: Vec<Trace>, run: RunSettings) -> Patch {
        let mut els = Vec::new();
        for i in 0..self.patch.elements.len() {
            els.append(&mut self.before[i]);
            if let Some(m) = self.main[i].take() {
                els.push(m);
            }
            els.append(&mut self.after[i]);
        }
        els.append(&mut self.tail);
        // the sheet's own words, so that the file does not depend on the
        // directory the scaler ran in
        let sheet = self
            .at
            .file()
            .and_then(Path::file_name)
            .map(|f| format!(" by the sheet `{}`", f.to_string_lossy()))
            .unwrap_or_default();
        let notes = format!(
            "Scaled by anacomp from `{}`{sheet}: machine unit {} (was {}), βt = {} (computer seconds per problem second). Traces read problem units on problem time. {}",
            self.sheet.patch,
            num(self.r_s),
            num(self.r_u),
            num(self.beta),
            self.patch.notes
        );
        Patch {
            title: self.title(),
            notes: notes.trim_end().to_string(),
            machine: Machine {
                reference: self.r_s,
                kind: PatchKind::Scaled,
                model: self.patch.machine.model,
                time_scale: self.beta * self.patch.machine.time_scale,
                // an imperfect machine written on the unscaled patch is meant
                // for the machine it is scaled for
                imperfections: self.patch.machine.imperfections.clone(),
            },
            elements: crate::patch::Elements(els),
            record,
            xy: self.patch.xy.clone(),
            run,
        }
    }

    /// Integrators fed by the reference alone, and what they feed.
    pub(super) fn time_bases(&self) -> Vec<TimeBase> {
        let mut out = Vec::new();
        for (id, e) in self.patch.elements.iter() {
            let Element::Integrator { inputs, .. } = e else {
                continue;
            };
            let from_ref = !inputs.is_empty()
                && inputs
                    .iter()
                    .all(|inp| self.real_of(&inp.from).is_some_and(|r| is_ref(&r.id)));
            if from_ref {
                let feeds = self
                    .patch
                    .elements
                    .iter()
                    .filter(|(_, e)| e.sources().iter().any(|(f, s)| *s == id && f != "ic"))
                    .map(|(k, _)| k.to_string())
                    .collect();
                out.push(TimeBase {
                    id: id.to_string(),
                    feeds,
                });
            }
        }
        out
    }

    pub(super) fn report(
        &mut self,
        elements: Vec<ElementReport>,
        traces: Vec<TraceReport>,
        run: RunReport,
    ) -> Report {
        Report {
            title: self.title(),
            sheet_file: self.at.file().map(Path::to_path_buf),
            patch_file: self.patch_file.map(Path::to_path_buf),
            unscaled_reference: self.r_u,
            reference: self.r_s,
            time_scale: self.beta,
            unscaled_time_scale: self.patch.machine.time_scale,
            elements,
            added: std::mem::take(&mut self.added),
            traces,
            run,
            time_bases: self.time_bases(),
            loops: LoopTable {
                loops: Vec::new(),
                capped: false,
                cap: 0,
            },
            remarks: std::mem::take(&mut self.remarks),
        }
    }
}
