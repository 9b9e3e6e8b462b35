//! Criterion benchmarks of the flagship circuit, the hydraulic copying
//! system, and of its limit, the hand-written right-hand side.
//!
//! Workloads (numbers for the unscaled patch; `docs/speed.md` has the times):
//! - `copying/patch`: `patches/copying_scaled.ron` if it is in the tree (5 s
//!   of problem time = 50 s of computer time at βt = 10), else
//!   `patches/copying_unscaled.ron` (5 s, `τ = t`): Dormand–Prince 8(5,3) at the
//!   patch's own settings, those of `reproduce` (rtol 1e-8, atol 1e-11):
//!   16 047 steps, 213 481 right-hand-side evaluations of 26 ops and 9
//!   integrators, 20 events, three sliding modes (the slide sticking);
//! - `copying/patch_rtol_1e-4`: the same patch and method at rtol 1e-4, atol
//!   1e-7, the loosest tolerance inside the accuracy target (`max|z − z_ref|`
//!   1.5e-6 in against the 2e-5 in of issue 6): 14 876 steps under 5(4);
//! - `copying/patch_dp5`: the same patch at its own tolerances under
//!   Dormand–Prince 5(4), the bundled method before the third speed round
//!   (110 652 steps, 730 335 evaluations for the scaled patch).
//! - `copying/patch_exact_linear`: the scaled patch under 5(4) at rtol 1e-2,
//!   atol 1e-5 V, `max_step` 22 ms with `run.exact_linear` (its sine
//!   generator integrated exactly): the ninth round's fastest configuration
//!   that keeps both `z` and the sine (4 011 steps, 35 351 evaluations
//!   with the oscillators' crests in closed form);
//! - `copying/patch_exact_linear_pi`: the same at atol 1e-3 V with the PI
//!   step control (`beta` 0.04), the tenth round's fastest: 2 424 steps,
//!   87 rejected, 20 565 evaluations, `z` within 1.3e-5 in;
//! - `copying/direct_rtol_1e-8`, `copying/direct_rtol_1e-10`: the same
//!   physics in `src/copying/direct.rs` (hand-written right-hand side, its
//!   own Dormand–Prince with a different error norm): 19 913 and 49 454 steps;
//! - `copying_imperfect/ideal`, `copying_imperfect/eai680`: the scaled patch
//!   at its own settings on the ideal machine and on the named machine
//!   (`imperfections: Eai680`, seed 0: smooth noise, drift, offsets, errors),
//!   side by side; throughput in right-hand-side evaluations, so the two
//!   compare per evaluation (16 254 steps / 54 rejected / 239 437
//!   evaluations against 25 296 / 1 / 377 927; per step, divide the times
//!   by the steps). Left out without the scaled patch (the machine
//!   refuses imperfections on an unscaled one);
//! - `copying_rhs/patch`, `copying_rhs/direct`: one right-hand side at each
//!   of the 5001 states of the run's 1 ms samples (the patch's `Program::eval`
//!   against `direct::Model::derivatives`, at equivalent states, switch modes
//!   set from each state); throughput in evaluations;
//! - `copying_compile/patch`: compiling the copying patch (as `copying/patch`
//!   loads it) into a `Program`: graph, order, tape and, with the `native`
//!   feature, the tape's native code (build with `--no-default-features` for
//!   the compile without it: the difference is the JIT's);
//! - `copying_sweep/100_runs`: 100 runs of the unscaled patch (the dry friction
//!   `Fw` from 50 to 150 lb, Figure 25), each built, compiled and run, on
//!   rayon's pool (as many threads as cores), at the patch's rtol 1e-8 and at
//!   1e-4 (the accuracy target's tolerance).
#[path = "common/mod.rs"]
mod common;

use common::*;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rayon::prelude::*;
use std::time::Duration;

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("copying");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    let w = copying();
    let evals = w.run().stats.rhs_evals;
    g.throughput(Throughput::Elements(evals));
    g.bench_function("patch", |b| b.iter(|| w.run()));
    let w4 = copying_at(1e-4);
    g.throughput(Throughput::Elements(w4.run().stats.rhs_evals));
    g.bench_function("patch_rtol_1e-4", |b| b.iter(|| w4.run()));
    let w5 = copying_dp5();
    g.throughput(Throughput::Elements(w5.run().stats.rhs_evals));
    g.bench_function("patch_dp5", |b| b.iter(|| w5.run()));
    // the peers' fastest configuration that keeps the sine (docs/speed.md,
    // "Eighth round"): 5(4), the sine generator integrated exactly
    let wx = exact_if(scaled_at(1e-2, 1e-5, false, Some(0.022)), true);
    g.throughput(Throughput::Elements(wx.run().stats.rhs_evals));
    g.bench_function("patch_exact_linear", |b| b.iter(|| wx.run()));
    // the same with a PI step control at atol 1e-3 V, the fastest found
    // that keeps z and the sine (docs/speed.md, "Tenth round")
    let wpi = with_beta(
        exact_if(scaled_at(1e-2, 1e-3, false, Some(0.022)), true),
        0.04,
    );
    g.throughput(Throughput::Elements(wpi.run().stats.rhs_evals));
    g.bench_function("patch_exact_linear_pi", |b| b.iter(|| wpi.run()));
    for (name, rtol) in [("direct_rtol_1e-8", 1e-8), ("direct_rtol_1e-10", 1e-10)] {
        g.throughput(Throughput::Elements(direct_run(rtol).stats.rhs_evals));
        g.bench_function(name, |b| b.iter(|| direct_run(rtol)));
    }
    g.finish();
}

fn imperfect(c: &mut Criterion) {
    if !have_scaled_copying() {
        return;
    }
    let mut g = c.benchmark_group("copying_imperfect");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    let ideal = copying();
    let mut patch = ideal.patch.clone();
    patch.machine.imperfections = Some(anacomp::patch::Imperfections::eai680(0));
    let named = Workload::from_patch("copying (scaled) on the EAI-680", COPYING_SCALED, patch);
    for (name, w) in [("ideal", &ideal), ("eai680", &named)] {
        g.throughput(Throughput::Elements(w.run().stats.rhs_evals));
        g.bench_function(name, |b| b.iter(|| w.run()));
    }
    g.finish();
}

fn rhs(c: &mut Criterion) {
    let fx = RhsFixture::new();
    let mut ws = fx.w.prog.workspace();
    let mut dx = vec![0.0; fx.w.prog.n_states()];
    let mut g = c.benchmark_group("copying_rhs");
    g.throughput(Throughput::Elements(fx.len() as u64));
    g.bench_function("patch", |b| b.iter(|| fx.patch_pass(&mut ws, &mut dx)));
    g.bench_function("direct", |b| b.iter(|| fx.direct_pass()));
    g.finish();
}

fn compile(c: &mut Criterion) {
    let w = copying();
    let mut g = c.benchmark_group("copying_compile");
    g.bench_function("patch", |b| {
        b.iter(|| anacomp::compile::compile(&w.patch).expect("compiles"))
    });
    g.finish();
}

fn sweep(c: &mut Criterion) {
    let mut g = c.benchmark_group("copying_sweep");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, rtol) in [("100_runs", None), ("100_runs_rtol_1e-4", Some(1e-4))] {
        let patches: Vec<_> = (0..100).map(|k| sweep_patch(k, 100, rtol)).collect();
        g.bench_function(name, |b| {
            b.iter(|| {
                patches
                    .par_iter()
                    .map(|p| anacomp::run_patch(p).expect("sweep run").stats.steps)
                    .sum::<u64>()
            })
        });
    }
    g.finish();
}

criterion_group!(copying_benches, runs, imperfect, rhs, compile, sweep);
criterion_main!(copying_benches);
