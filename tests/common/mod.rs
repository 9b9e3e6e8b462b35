//! Helpers shared by the integration tests: load a bundled patch, run it,
//! change its method, read its traces.
#![allow(dead_code)]

use anacomp::exec::{EventKind, Record};
use anacomp::patch::{Method, Patch};
use std::process::{Command, Output};

/// A bundled patch, by file name.
pub fn load(name: &str) -> Patch {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("patches")
        .join(name);
    anacomp::patch::io::load(&path)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .0
}

/// Run a patch that must run.
pub fn run(p: &Patch) -> Record {
    anacomp::run_patch(p).unwrap_or_else(|e| panic!("{}: {e}", p.title))
}

/// The patch with another method.
pub fn with_method(mut p: Patch, m: Method) -> Patch {
    p.run.method = m;
    p
}

/// RK4 with step `step`.
pub fn rk4(step: f64) -> Method {
    Method::Rk4 { step }
}

/// Dormand–Prince with these tolerances.
pub fn dp(rtol: f64, atol: f64) -> Method {
    Method::DormandPrince {
        rtol,
        atol,
        max_step: None,
        beta: 0.0,
    }
}

/// A trace's samples in problem units.
pub fn values(r: &Record, label: &str) -> Vec<f64> {
    r.trace(label)
        .unwrap_or_else(|| panic!("no trace `{label}`"))
        .problem_values()
        .collect()
}

/// The patch with its signal `SIN` (the scaled copying patch's sine
/// generator) recorded too, as the trace `sin`.
pub fn with_sin(mut p: Patch) -> Patch {
    p.record.push(anacomp::patch::Trace {
        label: "sin".into(),
        signal: "SIN".into(),
        unit: String::new(),
        factor: 1.0,
    });
    p
}

/// Largest |SIN − 8 sin 200t| (V) over a record of [`with_sin`]: the
/// scaled copying patch's sine generator against its closed form.
pub fn sin_error(r: &Record) -> f64 {
    let sin = &r.trace("sin").expect("sin").values;
    r.times
        .iter()
        .zip(sin)
        .map(|(&t, s)| (s - 8.0 * (200.0 * t).sin()).abs())
        .fold(0.0, f64::max)
}

/// Largest |a − b| of two equally long series.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Times of the comparator `id`'s switches, in order.
pub fn switch_times(r: &Record, id: &str) -> Vec<f64> {
    r.events
        .iter()
        .filter(|e| e.element == id && e.kind == EventKind::Switch)
        .map(|e| e.t)
        .collect()
}

/// Times of the run's mode changes (scheduled IC, OP, HOLD and the
/// resets of repetitive operation), in order.
pub fn mode_times(r: &Record) -> Vec<f64> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::Mode)
        .map(|e| e.t)
        .collect()
}

/// Run the `anacomp` binary with these arguments.
pub fn anacomp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Standard output and standard error of a finished command, as text.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The physics of patches/coulomb_oscillator.ron on a scaled 10 V
/// machine (x and v with maxima of 1, 10 V per unit): dry friction through
/// a relay, the elements and the run the relay tests share.
pub const DRY_FRICTION: &str = r#""C": Comparator(inputs: [(from: "V")], hi: "+REF", lo: "-REF"),
               "PF": Pot(input: "C", setting: 0.15),
               "V": Integrator(inputs: [(from: "X"), (from: "PF")]),
               "X": Integrator(inputs: [(from: "NV")], ic: "X0"),
               "NV": Inverter(input: "V"),
               "X0": Pot(input: "-REF", setting: 1.0),"#;
pub const DRY_FRICTION_RUN: &str = "method: DormandPrince(rtol: 1e-9, atol: 1e-9, max_step: 0.01), duration: 15.0, record_interval: 0.01";

/// `X = e^{−a t} sin t` V (`x'' + 2a x' + (1 + a²) x = 0`, `x(0) = 0`,
/// `x'(0) = 1`; `a < 0` grows) on a 1 V machine, its negative `NX` an
/// integrator's output, under `method` (RON), recorded every `interval` s
/// for `duration` s.
pub fn damped_sine(a: f64, method: &str, interval: f64, duration: f64) -> Patch {
    anacomp::patch::io::parse(
        &format!(
            r#"(
    title: "damped sine",
    machine: (reference: 1.0, kind: Unscaled),
    elements: {{
        "V": Integrator(inputs: [(from: "V", gain: {g1}), (from: "X", gain: {g2})], ic: "-REF"),
        "NX": Integrator(inputs: [(from: "V")]),
        "X": Inverter(input: "NX"),
    }},
    record: [(label: "x", signal: "X")],
    run: (method: {method}, duration: {duration}, record_interval: {interval}),
)"#,
            g1 = 2.0 * a,
            g2 = 1.0 + a * a,
        ),
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}
