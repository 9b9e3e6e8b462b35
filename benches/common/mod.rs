//! Workloads shared by the criterion benches and `examples/speed_report.rs`
//! (included there by `#[path]`), so that the numbers in `docs/speed.md`
//! and the benches measure the same runs.
#![allow(dead_code)]

use anacomp::compile::{compile, Program};
use anacomp::copying::{direct, params::Params, template, unscaled};
use anacomp::exec::{run, RunPlan};
use anacomp::patch::{Method, Patch};
use std::path::Path;
use std::time::Instant;

/// The scaled copying patch, once the scaling branch lands (Figure A.5:
/// 5 s of problem time = 50 s of computer time at βt = 10).
pub const COPYING_SCALED: &str = "patches/copying_scaled.ron";
/// The unscaled copying patch (Figure 22), used until the scaled one exists.
pub const COPYING_UNSCALED: &str = "patches/copying_unscaled.ron";

/// A compiled patch with its run plan.
pub struct Workload {
    /// Short name for tables.
    pub name: String,
    /// What runs: the patch, its method and duration.
    pub what: String,
    /// The patch as loaded (and possibly changed).
    pub patch: Patch,
    /// Its program.
    pub prog: Program,
    /// Its run plan.
    pub plan: RunPlan,
}

impl Workload {
    /// Load `file`, optionally overriding its duration (computer seconds).
    pub fn load(name: &str, file: &str, duration: Option<f64>) -> Workload {
        let (mut patch, _) =
            anacomp::patch::io::load(Path::new(file)).expect("bundled patch loads");
        if let Some(d) = duration {
            patch.run.duration = d;
        }
        Workload::from_patch(name, file, patch)
    }

    /// Compile a patch into a workload.
    pub fn from_patch(name: &str, file: &str, patch: Patch) -> Workload {
        let prog = compile(&patch).expect("patch compiles");
        let plan = RunPlan::from_patch(&patch, &prog).expect("plan");
        let method = match patch.run.method {
            Method::Rk4 { step } => format!("RK4 h = {step}"),
            Method::DormandPrince { rtol, atol, .. } => {
                format!("Dormand–Prince rtol {rtol:e}, atol {atol:e}")
            }
            Method::Dop853 { rtol, atol, .. } => {
                format!("Dormand–Prince 8(5,3) rtol {rtol:e}, atol {atol:e}")
            }
        };
        let what = format!(
            "`{file}`, {} s of computer time, {method}",
            patch.run.duration
        );
        Workload {
            name: name.to_string(),
            what,
            patch,
            prog,
            plan,
        }
    }

    /// Elements evaluated per right-hand-side pass: ops + integrators.
    pub fn elements(&self) -> usize {
        self.prog.ops().len() + self.prog.n_states()
    }

    /// One run.
    pub fn run(&self) -> anacomp::exec::Record {
        run(&self.prog, &self.plan).expect("runs")
    }
}

/// Whether the scaled copying patch is in the tree.
pub fn have_scaled_copying() -> bool {
    Path::new(COPYING_SCALED).exists()
}

/// The copying workload: the scaled patch if it exists, else the unscaled
/// one; 5 s of problem time at the patch's own Dormand–Prince settings
/// (those of `reproduce`).
pub fn copying() -> Workload {
    if have_scaled_copying() {
        Workload::load("copying (scaled)", COPYING_SCALED, None)
    } else {
        Workload::load("copying (unscaled)", COPYING_UNSCALED, None)
    }
}

/// The copying workload at another tolerance (`atol = rtol · 1e-3`, the
/// bundled patch's ratio), under the patch's own method.
pub fn copying_at(rtol: f64) -> Workload {
    let mut w = copying();
    if matches!(w.patch.run.method, Method::DormandPrince { rtol: r, .. } | Method::Dop853 { rtol: r, .. } if r == rtol)
    {
        // the patch's own settings, atol included
        return w;
    }
    w.patch.run.method = at_tolerance(&w.patch.run.method, rtol);
    let name = format!("{} rtol {rtol:e}", w.name);
    let file = if have_scaled_copying() {
        COPYING_SCALED
    } else {
        COPYING_UNSCALED
    };
    Workload::from_patch(&name, file, w.patch)
}

/// `method` at `rtol`, `atol = rtol · 1e-3` (the bundled copying patches'
/// ratio), its family, `max_step` and `beta` kept; a fixed step is returned as it is.
pub fn at_tolerance(method: &Method, rtol: f64) -> Method {
    let atol = rtol * 1e-3;
    match *method {
        Method::DormandPrince { max_step, beta, .. } => Method::DormandPrince {
            rtol,
            atol,
            max_step,
            beta,
        },
        Method::Dop853 { max_step, beta, .. } => Method::Dop853 {
            rtol,
            atol,
            max_step,
            beta,
        },
        ref m @ Method::Rk4 { .. } => m.clone(),
    }
}

/// The copying workload at the patch's own tolerances under Dormand–Prince
/// 5(4) (the bundled patch's method before the third speed round).
pub fn copying_dp5() -> Workload {
    as_dp5(copying())
}

/// `w` with its DOP853 method replaced by Dormand–Prince 5(4) at the same
/// tolerances and `max_step`, named `"<name> DP5"`.
pub fn as_dp5(mut w: Workload) -> Workload {
    if let Method::Dop853 {
        rtol,
        atol,
        max_step,
        beta,
    } = w.patch.run.method
    {
        w.patch.run.method = Method::DormandPrince {
            rtol,
            atol,
            max_step,
            beta,
        };
    }
    let name = format!("{} DP5", w.name);
    Workload::from_patch(&name, COPYING_SCALED, w.patch)
}

/// The teaching workloads: Lorenz (100 time units), Van der Pol and the
/// damped oscillator as bundled.
pub fn teaching() -> Vec<Workload> {
    vec![
        Workload::load("lorenz", "patches/lorenz.ron", Some(100.0)),
        Workload::load("van_der_pol", "patches/van_der_pol.ron", None),
        Workload::load("damped_oscillator", "patches/damped_oscillator.ron", None),
    ]
}

/// The direct (hand-written) model of the Appendix V run.
pub fn direct_run(rtol: f64) -> direct::DirectRun {
    let p = Params::default();
    let s = direct::Settings {
        rtol,
        ..direct::Settings::default()
    };
    anacomp::copying::reproduce::direct_run(&p, &s).expect("direct model runs")
}

/// Largest `|z_record − z_ref|` (in) over the common 1 ms samples.
pub fn z_error(rec: &anacomp::exec::Record, z_ref: &[f64]) -> f64 {
    let z = rec.trace("z").expect("z trace");
    z.problem_values()
        .zip(z_ref)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Largest `|z − z_ref|` of a direct run.
pub fn direct_z_error(run: &direct::DirectRun, z_ref: &[f64]) -> f64 {
    run.z
        .iter()
        .zip(z_ref)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// States of the unscaled patch (`u = 0.1 in`, `ω̂ = 1 rad/s`, integrators
/// `T S CS ZD Z THD TH P1 P2`) equivalent to the direct model's samples,
/// for evaluating both right-hand sides at the same points.
pub fn patch_states(run: &direct::DirectRun) -> Vec<Vec<f64>> {
    let p = Params::default();
    let (u, w) = (unscaled::DEFAULT_U, unscaled::DEFAULT_OMEGA_HAT);
    let wf = p.omega_f_star(w);
    run.t
        .iter()
        .zip(&run.states)
        .map(|(&t, s)| {
            let tau = w * t;
            vec![
                tau,
                (wf * tau).sin(),
                (wf * tau).cos(),
                s[1] / (u * w),
                s[0] / u,
                s[3] / w,
                s[2],
                s[4] / p.Ps,
                s[5] / p.Ps,
            ]
        })
        .collect()
}

/// The thesis's stylus input (Appendix V, `v = 2 in/s`, `γ = 45°`).
pub fn thesis_input() -> template::StylusInput {
    let p = Params::default();
    template::thesis_input(p.v, p.gamma_deg).expect("input")
}

/// Wall times of `n` calls of `f` (seconds), sorted.
pub fn times<T>(n: usize, mut f: impl FnMut() -> T) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            let t0 = Instant::now();
            std::hint::black_box(f());
            t0.elapsed().as_secs_f64()
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Median of sorted times.
pub fn median(v: &[f64]) -> f64 {
    v[v.len() / 2]
}

/// The unscaled copying patch of sweep run `k` of `n`: the dry friction
/// `Fw` from 50 to 150 lb (Figure 25), at the patch's rtol or at `rtol`
/// (`atol = rtol · 1e-3`).
pub fn sweep_patch(k: usize, n: usize, rtol: Option<f64>) -> Patch {
    let p = Params {
        Fw: 50.0 + 100.0 * k as f64 / n.saturating_sub(1).max(1) as f64,
        ..Params::default()
    };
    let mut patch = unscaled::unscaled_patch(&p, unscaled::DEFAULT_U, unscaled::DEFAULT_OMEGA_HAT)
        .expect("patch");
    if let Some(r) = rtol {
        patch.run.method = at_tolerance(&patch.run.method, r);
    }
    patch
}

/// The two right-hand sides of the copying system at the same physical
/// states: the 1 ms samples of a direct run, mapped to the unscaled patch's
/// states, with each state's switch modes (by the executor's own rule) and
/// friction/flow/segment modes.
pub struct RhsFixture {
    /// The unscaled patch.
    pub w: Workload,
    /// Patch states.
    pub states: Vec<Vec<f64>>,
    /// Patch switch modes per state.
    pub modes: Vec<Vec<anacomp::compile::SwitchMode>>,
    /// The direct run the states come from.
    pub run: direct::DirectRun,
    /// The direct model's modes per state.
    pub dmodes: Vec<direct::Modes>,
    /// The model's parameters and input.
    pub params: Params,
    /// The stylus input.
    pub input: template::StylusInput,
}

impl RhsFixture {
    /// Build the fixture (a direct run at rtol 1e-10).
    pub fn new() -> RhsFixture {
        let w = Workload::load("copying (unscaled)", COPYING_UNSCALED, None);
        let run = direct_run(1e-10);
        let states = patch_states(&run);
        let prog = &w.prog;
        let mut ws = prog.workspace();
        let mut dx = vec![0.0; prog.n_states()];
        let modes = states
            .iter()
            .map(|x| {
                for _ in 0..4 {
                    prog.eval(x, true, &mut ws, &mut dx);
                    for i in 0..prog.switches().len() {
                        let cur = ws.modes[i];
                        ws.modes[i] = prog.natural_mode(i, &ws.sig, cur);
                    }
                }
                ws.modes.clone()
            })
            .collect();
        let input = thesis_input();
        let dmodes = run
            .t
            .iter()
            .zip(&run.states)
            .map(|(&t, s)| direct::Modes {
                friction: if s[1] > 0.0 {
                    direct::Friction::Forward
                } else if s[1] < 0.0 {
                    direct::Friction::Backward
                } else {
                    direct::Friction::Stick
                },
                forward_flow: s[2] >= 0.0,
                segment: input.segment(t),
            })
            .collect();
        RhsFixture {
            w,
            states,
            modes,
            run,
            dmodes,
            params: Params::default(),
            input,
        }
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// One patch evaluation at every state.
    #[inline(never)]
    pub fn patch_pass(&self, ws: &mut anacomp::compile::Workspace, dx: &mut [f64]) -> f64 {
        let mut acc = 0.0;
        for (x, m) in self.states.iter().zip(&self.modes) {
            ws.modes.copy_from_slice(m);
            self.w.prog.eval(x, true, ws, dx);
            acc += dx[3];
        }
        acc
    }

    /// One direct-model evaluation at every state.
    #[inline(never)]
    pub fn direct_pass(&self) -> f64 {
        let model = direct::Model {
            p: &self.params,
            input: &self.input,
        };
        let mut acc = 0.0;
        for ((t, s), m) in self.run.t.iter().zip(&self.run.states).zip(&self.dmodes) {
            acc += std::hint::black_box(model.derivatives(*t, s, m))[1];
        }
        acc
    }
}

/// The bundled scaled copying patch with its method set to Dormand–Prince
/// 8(5,3) (`eighth`) or 5(4) at `rtol`, `atol`, and `max_step` (none: the
/// patch's own), as a user sets it in the patch's `run`.
pub fn scaled_at(rtol: f64, atol: f64, eighth: bool, max_step: Option<f64>) -> Workload {
    let mut w = copying();
    if let Method::DormandPrince { max_step: m, .. } | Method::Dop853 { max_step: m, .. } =
        w.patch.run.method
    {
        let max_step = max_step.or(m);
        w.patch.run.method = if eighth {
            Method::Dop853 {
                rtol,
                atol,
                max_step,
                beta: 0.0,
            }
        } else {
            Method::DormandPrince {
                rtol,
                atol,
                max_step,
                beta: 0.0,
            }
        };
    }
    let name = format!(
        "copying (scaled) {} rtol {rtol:e} atol {atol:e} max_step {}",
        if eighth { "DOP853" } else { "DP5" },
        max_step.map_or("as bundled".to_string(), |m| format!("{m:e}"))
    );
    Workload::from_patch(&name, COPYING_SCALED, w.patch)
}

/// The workload with its adaptive method's step control `beta` set (a PI
/// controller if > 0; a fixed step is left as it is).
pub fn with_beta(w: Workload, beta: f64) -> Workload {
    if beta == 0.0 {
        return w;
    }
    let mut patch = w.patch;
    if let Method::DormandPrince { beta: b, .. } | Method::Dop853 { beta: b, .. } =
        &mut patch.run.method
    {
        *b = beta;
    }
    Workload::from_patch(&format!("{}, beta {beta}", w.name), COPYING_SCALED, patch)
}

/// The workload with `run.exact_linear` set (`exact`): its sine generator
/// integrated exactly (5(4) only).
pub fn exact_if(w: Workload, exact: bool) -> Workload {
    if !exact {
        return w;
    }
    let mut patch = w.patch;
    patch.run.exact_linear = true;
    Workload::from_patch(&format!("{}, exact_linear", w.name), COPYING_SCALED, patch)
}
