//! The speed report of `docs/speed.md`: times the benchmark workloads and
//! prints tables to copy into the docs.
//!
//! ```text
//! cargo run --release --example speed_report                 # the tables (15 runs each)
//! cargo run --release --example speed_report -- table 50     # 50 runs each
//! cargo run --release --example speed_report -- reference ref.csv   # direct model, rtol 1e-12
//! cargo run --release --example speed_report -- peers ref.csv       # anacomp's rows of the peer table
//! cargo run --release --example speed_report -- once         # one copying run (or `once FILE`), for /usr/bin/time -v, callgrind
//! cargo run --release --example speed_report -- once-direct  # one direct-model run, rtol 1e-8
//! cargo run --release --example speed_report -- accuracy 3e-3 1e-4 dop853 0.02   # z and peaks against rtol 1e-12
//! cargo run --release --example speed_report -- config 3e-3 1e-4 dop853 0.02 20  # that setting, timed (dp5x: 5(4) with run.exact_linear)
//! cargo run --release --example speed_report -- config 1e-2 1e-4 dp5x 0.022 20 0.04  # the same with the step control's beta (PI; also `accuracy ... MAX_STEP BETA`)
//! cargo run --release --example speed_report -- exact-sine 1e-2 1e-4 dop853 0.03   # the sine exact: what it would buy
//! cargo run --release --example speed_report -- rhs          # 20 × 5001 bare right-hand sides of each
//! cargo run --release --example speed_report -- sweep 100    # 100 copying runs on the rayon pool (`sweep 100 1e-4`: at rtol 1e-4 only)
//! cargo run --release --example speed_report -- checksum     # a hash of every bundled patch's record
//! ```
//!
//! Times are medians of wall time, one thread (the sweep uses rayon's
//! pool, as many threads as cores).
#[path = "../benches/common/mod.rs"]
mod common;

use common::*;
use rayon::prelude::*;
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cmd = args.first().map_or("table", String::as_str);
    let num = |i: usize, d: usize| {
        args.get(i)
            .and_then(|s| s.parse::<usize>().ok())
            .unwrap_or(d)
    };
    match cmd {
        "table" => table(num(1, 15)),
        "reference" => reference(args.get(1).map_or("ref.csv", String::as_str)),
        "peers" => peers(args.get(1).map_or("ref.csv", String::as_str), num(2, 10)),
        "once" => {
            // the copying run, or the patch file given
            let w = match args.get(1) {
                Some(f) => Workload::load(f, f, None),
                None => copying(),
            };
            let r = w.run();
            println!("{}: {:?}", w.name, r.stats);
        }
        "checksum" => checksum(),
        "accuracy" => {
            // `accuracy RTOL ATOL [dp5|dop853|dp5x] [MAX_STEP] [BETA]`: the
            // bundled scaled patch at these tolerances against itself at
            // rtol 1e-12 and the direct model
            let f = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
            let max_step = args.get(4).and_then(|s| s.parse().ok());
            accuracy(
                f(1, 1e-8),
                f(2, 1e-12),
                args.get(3).map(String::as_str),
                max_step,
                f(5, 0.0),
            );
        }
        "config" => {
            // `config RTOL ATOL dp5|dop853|dp5x [MAX_STEP] [N] [BETA]`: the
            // bundled scaled patch so set, timed: best and median of N runs
            let f = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
            let eighth = args.get(3).map(String::as_str) == Some("dop853");
            let w = with_beta(
                exact_if(
                    scaled_at(
                        f(1, 1e-3),
                        f(2, 1e-6),
                        eighth,
                        args.get(4).and_then(|s| s.parse().ok()),
                    ),
                    args.get(3).map(String::as_str) == Some("dp5x"),
                ),
                f(6, 0.0),
            );
            let s = w.run().stats;
            let t = times(num(5, 20), || w.run());
            println!(
                "{}: {} steps, {} rejected, {} evaluations; best {:.2} ms, median {:.2} ms of {} runs",
                w.name,
                s.steps,
                s.rejected,
                s.rhs_evals,
                t[0] * 1e3,
                median(&t) * 1e3,
                t.len()
            );
        }
        "exact-sine" => {
            // `exact-sine RTOL ATOL dp5|dop853 MAX_STEP [N]`: what integrating
            // the sine generator exactly would buy (docs/speed.md, "Eighth
            // round")
            let f = |i: usize, d: f64| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
            exact_sine(
                f(1, 1e-3),
                f(2, 1e-6),
                args.get(3).map(String::as_str) == Some("dop853"),
                args.get(4).and_then(|s| s.parse().ok()),
                num(5, 10),
            );
        }
        "once-direct" => {
            let r = direct_run(1e-8);
            println!("direct model rtol 1e-8: {:?}", r.stats);
        }
        "rhs" => {
            // for callgrind: the bare right-hand sides, 20 passes over the states each
            let fx = RhsFixture::new();
            let mut ws = fx.w.prog.workspace();
            let mut dx = vec![0.0; fx.w.prog.n_states()];
            let a: f64 = (0..20).map(|_| fx.patch_pass(&mut ws, &mut dx)).sum();
            let b: f64 = (0..20).map(|_| fx.direct_pass()).sum();
            println!("{} states; {a:e} {b:e}", fx.len());
        }
        "sweep" => {
            // `sweep N`: at the patch's rtol and at 1e-4; `sweep N RTOL`: at RTOL only
            let n = num(1, 100);
            match args.get(2).and_then(|s| s.parse::<f64>().ok()) {
                Some(r) => sweep(n, Some(r)),
                None => {
                    sweep(n, None);
                    sweep(n, Some(1e-4));
                }
            }
        }
        other => {
            eprintln!(
                "unknown command `{other}`: table, reference, peers, once, once-direct, rhs, sweep, checksum, accuracy, config, exact-sine"
            );
            std::process::exit(2);
        }
    }
}

/// The workloads: wall time, steps and evaluations per second, ns per
/// element evaluation; then the limit (patch against the hand-written
/// right-hand side).
fn table(n: usize) {
    println!(
        "{} runs each, median wall time, one thread; copying patch: {}",
        n,
        if have_scaled_copying() {
            COPYING_SCALED
        } else {
            "patches/copying_unscaled.ron (the scaled patch is not in the tree yet)"
        }
    );
    println!();
    println!("| workload | steps | rhs evals | elements | wall | steps/s | rhs evals/s | ns / element eval |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut ws = vec![copying()];
    ws.extend(teaching());
    for w in &ws {
        let stats = w.run().stats;
        let t = median(&times(n, || w.run()));
        let el = w.elements() as f64;
        println!(
            "| {} | {} | {} | {} | {:.2} ms | {:.3e} | {:.3e} | {:.2} |",
            w.name,
            stats.steps,
            stats.rhs_evals,
            w.elements(),
            t * 1e3,
            stats.steps as f64 / t,
            stats.rhs_evals as f64 / t,
            t * 1e9 / (stats.rhs_evals as f64 * el),
        );
    }
    println!();
    for w in &ws {
        println!("- {}: {}", w.name, w.what);
    }
    println!();
    limit(n);
}

/// The cost of interpreting the patch: whole runs and bare right-hand sides.
fn limit(n: usize) {
    let unscaled = Workload::load("copying (unscaled)", COPYING_UNSCALED, None);
    let reference = direct_run(1e-12);
    let z_ref = &reference.z;
    println!(
        "The limit: the unscaled patch against the hand-written model (`src/copying/direct.rs`)"
    );
    println!();
    println!(
        "| run | steps | rhs evals | wall | µs / step | ns / rhs eval | max \\|z − z_ref\\| (in) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let rec = unscaled.run();
    let t = median(&times(n, || unscaled.run()));
    let s = rec.stats;
    println!(
        "| patch, executor DP rtol 1e-8 | {} | {} | {:.2} ms | {:.3} | {:.1} | {:.1e} |",
        s.steps,
        s.rhs_evals,
        t * 1e3,
        t * 1e6 / s.steps as f64,
        t * 1e9 / s.rhs_evals as f64,
        z_error(&rec, z_ref)
    );
    for rtol in [1e-8, 1e-10] {
        let d = direct_run(rtol);
        let t = median(&times(n, || direct_run(rtol)));
        println!(
            "| direct, own DP rtol {rtol:e} | {} | {} | {:.2} ms | {:.3} | {:.1} | {:.1e} |",
            d.stats.steps,
            d.stats.rhs_evals,
            t * 1e3,
            t * 1e6 / d.stats.steps as f64,
            t * 1e9 / d.stats.rhs_evals as f64,
            direct_z_error(&d, z_ref)
        );
    }
    println!();
    let (tp, td, k) = bare_rhs(n.max(5));
    println!(
        "Bare right-hand side at the {k} 1 ms samples of the run (modes set from each state): \
         patch `Program::eval` {:.1} ns, hand-written `Model::derivatives` {:.1} ns: ratio {:.2}",
        tp * 1e9,
        td * 1e9,
        tp / td
    );
}

/// Seconds per evaluation of the patch's program and of the direct model's
/// right-hand side, at the same physical states; and how many states.
fn bare_rhs(n: usize) -> (f64, f64, usize) {
    let fx = RhsFixture::new();
    let mut ws = fx.w.prog.workspace();
    let mut dx = vec![0.0; fx.w.prog.n_states()];
    let k = fx.len() as f64;
    let tp = median(&times(n, || fx.patch_pass(&mut ws, &mut dx))) / k;
    let td = median(&times(n, || fx.direct_pass())) / k;
    (tp, td, fx.len())
}

/// The direct model at rtol 1e-12: `t,z` at the 1 ms samples.
fn reference(path: &str) {
    let r = direct_run(1e-12);
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).expect("create reference"));
    writeln!(f, "t,z").expect("write");
    for (t, z) in r.t.iter().zip(&r.z) {
        writeln!(f, "{t:.17e},{z:.17e}").expect("write");
    }
    eprintln!(
        "reference: direct model, rtol 1e-12: {} steps, {} samples -> {path}",
        r.stats.steps,
        r.t.len()
    );
}

fn read_reference(path: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).expect("read reference");
    text.lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).expect("t,z").parse().expect("number"))
        .collect()
}

/// anacomp's rows of the peer table, tab-separated:
/// `peer, configuration, best wall s of n runs, rhs evals, max|z − z_ref|`
/// (the best, as the Python peers' best of 3: on a shared machine the
/// minimum is the least disturbed run), and for the patch's rows two more:
/// the sine generator's largest difference from the rtol-1e-12 run and its
/// amplitude at the end, both as fractions of its amplitude (a run counts
/// for the peers' ratio only if it keeps the sine as well as `z`).
fn peers(ref_path: &str, n: usize) {
    let z_ref = read_reference(ref_path);
    let sine = Sine::reference();
    // the bundled DOP853 at several tolerances, then the same patch under
    // Dormand–Prince 5(4), its method before: at loose tolerances its cheaper
    // steps win (DOP853 sits at the patch's max_step there, 12 evaluations a
    // step)
    let dop853 = [1e-3, 1e-4, 1e-5, 1e-6, 1e-8].map(copying_at);
    let dp5 = [1e-3, 1e-4, 1e-5].map(|rtol| as_dp5(copying_at(rtol)));
    // the loosest settings found to keep z within the criterion (2e-5 in),
    // as a user sets them in the patch's `run` (docs/speed.md, "Eighth
    // round"): DOP853 at rtol 1e-2 and 3e-3 with atol 1e-4 V and steps of
    // 20–30 ms (computer time), 5(4) with atol 1e-5 V at 4.8 ms. All three
    // keep z but lose the sine (DOP853 damps it to nothing in steps that
    // long, 5(4) bends it: the SIN columns say how much); the fourth is
    // the longest step found that keeps both: DOP853 at 7 ms keeps SIN
    // within 1.0 % of its amplitude (7.5 ms 1.8 %, 8 ms 3.0 %, 11 ms 35 %:
    // `speed_report accuracy 1e-3 1e-6 dop853 0.007`)
    let loose = [
        scaled_at(1e-2, 1e-4, true, Some(0.03)),
        scaled_at(3e-3, 1e-4, true, Some(0.02)),
        scaled_at(1e-3, 1e-5, false, Some(0.0048)),
        scaled_at(1e-3, 1e-6, true, Some(0.007)),
        // the sine generator integrated exactly (`run.exact_linear`): the
        // step is no longer the sine's; 22 ms keeps the slide's mode
        // (ZD, Z, THD, TH, P1, P2) within 5(4)'s stability (`anacomp run`
        // warns above 22.5 ms)
        exact_if(scaled_at(3e-3, 1e-5, false, Some(0.022)), true),
        exact_if(scaled_at(1e-2, 1e-5, false, Some(0.022)), true),
        // and with a PI step control (`beta` 0.04, Hairer's DOPRI5): the
        // stylus's mode holds the step at its stability limit, where the I
        // controller's grow-reject cycle costs evaluations and accuracy
        // (docs/speed.md, "Tenth round"); atol 1e-4 V keeps z at half the
        // criterion (9.0e-6 in), rtol 3e-2 at its edge (1.9e-5 in), as
        // the fastest peer's row is at its own; atol 1e-3 V, the fastest
        // found that keeps z with a margin (1.3e-5 in; 5e-4 to 1.5e-3 V
        // keep 1.2–1.4e-5, 2e-3 V misses, and so does 1e-3 V without the
        // PI control: 2.3e-5), its steps mostly at max_step
        with_beta(
            exact_if(scaled_at(1e-2, 1e-4, false, Some(0.022)), true),
            0.04,
        ),
        with_beta(
            exact_if(scaled_at(3e-2, 1e-4, false, Some(0.022)), true),
            0.04,
        ),
        with_beta(
            exact_if(scaled_at(1e-2, 1e-3, false, Some(0.022)), true),
            0.04,
        ),
    ];
    for w in dop853.iter().chain(&dp5).chain(&loose) {
        let rec = w.run();
        let t = times(n, || w.run())[0];
        let (sin_err, sin_end) = sine.error(w);
        println!(
            "anacomp\t{}, {} steps\t{t:.6e}\t{}\t{:.3e}\t{sin_err:.4}\t{sin_end:.4}",
            w.name,
            rec.stats.steps,
            rec.stats.rhs_evals,
            z_error(&rec, &z_ref)
        );
    }
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let d = direct_run(rtol);
        let t = times(n, || direct_run(rtol))[0];
        println!(
            "anacomp-direct\tdirect model (hand-written) rtol {rtol:e}, {} steps\t{t:.6e}\t{}\t{:.3e}",
            d.stats.steps,
            d.stats.rhs_evals,
            direct_z_error(&d, &z_ref)
        );
    }
}

/// The workload with the sine generator's output SIN recorded too: the
/// cutting force's sine, which `z` hardly shows (10 % of an 8 lb force).
/// Recording changes no number of the run. Compiled unchecked: `w`'s
/// patch compiled already (checked, or for `exact-sine` deliberately not).
fn with_sine(w: &Workload) -> Workload {
    let mut patch = w.patch.clone();
    patch.record.push(anacomp::patch::Trace {
        label: "sin".into(),
        signal: "SIN".into(),
        unit: String::new(),
        factor: 1.0,
    });
    unchecked(&w.name, patch)
}

/// A workload compiled without validation.
fn unchecked(name: &str, patch: anacomp::patch::Patch) -> Workload {
    let prog = anacomp::compile::compile_unchecked(&patch).expect("compiles");
    let plan = anacomp::exec::RunPlan::from_patch(&patch, &prog).expect("plan");
    Workload {
        name: name.into(),
        what: String::new(),
        patch,
        prog,
        plan,
    }
}

/// The sine generator's output in the scaled patch at rtol 1e-12 (atol
/// 1e-15 V, its own largest step), against which a run's sine is judged.
struct Sine {
    fine: Vec<f64>,
    amplitude: f64,
}

impl Sine {
    fn reference() -> Sine {
        Sine::of(&with_sine(&scaled_at(1e-12, 1e-15, false, None)).run())
    }

    fn of(fine: &anacomp::exec::Record) -> Sine {
        let fine = fine.trace("sin").expect("sin").values.clone();
        let amplitude = fine.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        Sine { fine, amplitude }
    }

    /// The largest difference of the run's sine from the reference's, and
    /// its amplitude over the last 40 samples (longer than its period), both
    /// as fractions of the reference's amplitude.
    fn error(&self, w: &Workload) -> (f64, f64) {
        self.error_of(&with_sine(w).run())
    }

    fn error_of(&self, rec: &anacomp::exec::Record) -> (f64, f64) {
        let sin = &rec.trace("sin").expect("sin").values;
        let err = sin
            .iter()
            .zip(&self.fine)
            .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
        let end = sin
            .iter()
            .rev()
            .take(40)
            .fold(0.0, |m: f64, v| m.max(v.abs()));
        (err / self.amplitude, end / self.amplitude)
    }
}

/// `n` runs of the copying system on rayon's pool, the dry friction `Fw`
/// swept over 50–150 lb (Figure 25), each patch built, compiled and run.
fn sweep(n: usize, rtol: Option<f64>) {
    let t0 = std::time::Instant::now();
    let steps: u64 = (0..n)
        .into_par_iter()
        .map(|k| {
            anacomp::run_patch(&sweep_patch(k, n, rtol))
                .expect("sweep run")
                .stats
                .steps
        })
        .sum();
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "sweep: {n} runs of the unscaled copying patch (Fw 50–150 lb, {}) on {} threads: {:.3} s, {steps} steps",
        rtol.map_or("the patch's rtol 1e-8".to_string(), |r| format!("rtol {r:e}")),
        rayon::current_num_threads(),
        wall
    );
}

/// A hash (FNV-1a over the bits) of every bundled patch's record: times,
/// traces, events and stats, as bundled, on a saturating machine and on the
/// named EAI-680, seed 7 (where the patch allows them), to check that an
/// optimisation changed no bit.
fn checksum() {
    let mut files: Vec<_> = std::fs::read_dir("patches")
        .expect("patches/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    for f in files {
        let Ok((base, _)) = anacomp::patch::io::load(&f) else {
            continue;
        };
        let mut realistic = base.clone();
        realistic.machine.model = anacomp::patch::MachineModel::Realistic;
        let mut imperfect = base.clone();
        imperfect.machine.imperfections = Some(anacomp::patch::Imperfections::eai680(7));
        for (variant, patch) in [
            ("", base),
            (" realistic", realistic),
            (" imperfect", imperfect),
        ] {
            let mut h: u64 = 0xcbf2_9ce4_8422_2325;
            let mut eat = |v: u64| {
                for b in v.to_le_bytes() {
                    h ^= u64::from(b);
                    h = h.wrapping_mul(0x0100_0000_01b3);
                }
            };
            match anacomp::run_patch(&patch) {
                Ok(r) => {
                    r.times.iter().for_each(|t| eat(t.to_bits()));
                    for tr in &r.traces {
                        tr.values.iter().for_each(|v| eat(v.to_bits()));
                    }
                    for e in &r.events {
                        eat(e.t.to_bits());
                    }
                    let s = r.stats;
                    [s.steps, s.rejected, s.rhs_evals, s.events]
                        .into_iter()
                        .for_each(&mut eat);
                    println!("{h:016x} {}{variant} {s:?}", f.display());
                }
                Err(e) => println!("error {}{variant}: {e}", f.display()),
            }
        }
    }
}

/// The bundled scaled copying patch at `rtol`, `atol` under Dormand–Prince
/// 5(4) (or 8(5,3)), its own largest step or `max_step`: steps, rejections,
/// evaluations, the largest `|z − z_ref|` against the same patch at rtol
/// 1e-12 (atol 1e-15 V, its own largest step) and against the direct model
/// at rtol 1e-12 (the peers' criterion), and the amplifiers' peaks against
/// the rtol-1e-12 run's: the largest difference, relative to the reference.
fn accuracy(rtol: f64, atol: f64, method: Option<&str>, max_step: Option<f64>, beta: f64) {
    let fine = with_sine(&scaled_at(1e-12, 1e-15, false, None)).run();
    let sine = Sine::of(&fine);
    let z_fine: Vec<f64> = fine.trace("z").expect("z").problem_values().collect();
    let z_direct = direct_run(1e-12).z;
    let eighth = method == Some("dop853");
    let rec = with_sine(&with_beta(
        exact_if(
            scaled_at(rtol, atol, eighth, max_step),
            method == Some("dp5x"),
        ),
        beta,
    ))
    .run();
    let (sin_err, sin_end) = sine.error_of(&rec);
    let s = rec.stats;
    let reference = 10.0; // the EAI-680's ±10 V
    let (worst, name) = rec
        .peaks
        .iter()
        .zip(&fine.peaks)
        .map(|(a, b)| ((a.peak - b.peak).abs() / reference, &a.element))
        .fold(
            (0.0, None),
            |m, (d, n)| if d > m.0 { (d, Some(n)) } else { m },
        );
    println!(
        "{} rtol {rtol:e} atol {atol:e} max_step {} beta {beta}: {} steps, {} rejected, {} evaluations; \
         max|z - z(rtol 1e-12)| {:.2e} in ({} steps), max|z - z_direct| {:.2e} in; \
         peaks: largest difference {:.2e} of the reference ({}); \
         the sine SIN: largest difference {:.1} % of its amplitude, amplitude at the end {:.1} %",
        method_name(eighth),
        step_cap(max_step),
        s.steps,
        s.rejected,
        s.rhs_evals,
        z_error(&rec, &z_fine),
        fine.stats.steps,
        z_error(&rec, &z_direct),
        worst,
        name.map_or("none", String::as_str),
        100.0 * sin_err,
        100.0 * sin_end,
    );
}

/// The scaled copying patch at these settings with its sine generator
/// (S, NS, SIN_p0, SIN, CS, NCS: `SIN = 8 sin 200t` V, computer time)
/// replaced by a sine function generator of a ramp, `SIN = 0.8 · 10
/// sin(π T/10)`, `T = (2000/π) t` V: a ramp is integrated exactly by every
/// Runge–Kutta method, so the rest of the patch sees the exact sine at
/// every stage, as integrating the linear block exactly would give it. An
/// experiment, not a patch for a real machine (the ramp leaves the
/// machine's range within 16 ms; the ideal machine does not clip it).
/// Prints what `accuracy` does (z against the direct model, SIN against
/// the rtol-1e-12 run of the bundled patch) and the best wall time of `n`.
fn exact_sine(rtol: f64, atol: f64, eighth: bool, max_step: Option<f64>, n: usize) {
    use anacomp::patch::{Element, FixedFunction, Input};
    let sine = Sine::reference();
    let z_ref = direct_run(1e-12).z;
    let mut patch = scaled_at(rtol, atol, eighth, max_step).patch;
    let loop_ids = ["S", "NS", "SIN_p0", "SIN", "CS", "CS_ic", "NCS"];
    patch
        .elements
        .0
        .retain(|(id, _)| !loop_ids.contains(&id.as_str()));
    let input = |from: &str| Input {
        from: from.into(),
        gain: 10.0,
        note: None,
    };
    // T' = 10 · 10 · 0.6366… · 10 V/s: ten inputs of gain 10 from −(2/π)·(−REF)
    let rate = 2.0 / std::f64::consts::PI;
    patch.elements.0.extend([
        (
            "T_p".to_string(),
            Element::Pot {
                input: "-REF".into(),
                setting: rate,
                note: None,
            },
        ),
        (
            "T_RAMP".to_string(),
            Element::Integrator {
                inputs: (0..10).map(|_| input("T_p")).collect(),
                ic: None,
                note: None,
            },
        ),
        (
            "FSIN".to_string(),
            Element::Function {
                function: FixedFunction::Sin,
                input: "T_RAMP".into(),
                note: None,
            },
        ),
        (
            "SIN".to_string(),
            Element::Pot {
                input: "FSIN".into(),
                setting: 0.8,
                note: None,
            },
        ),
    ]);
    // compiled unchecked: the ramp's pot is set to 2/π exactly, not to a
    // pot's 4 decimals (which would turn the phase by 0.3 rad in 50 s)
    let w = unchecked("copying (scaled), the sine exact", patch);
    let rec = with_sine(&w).run();
    let (sin_err, sin_end) = sine.error_of(&rec);
    let t = times(n, || w.run())[0];
    let s = rec.stats;
    println!(
        "the sine exact, {} rtol {rtol:e} atol {atol:e} max_step {}: {} steps, {} rejected, \
         {} evaluations, best {:.2} ms of {n}; max|z - z_direct| {:.2e} in; \
         the sine SIN: largest difference {:.2} % of its amplitude, amplitude at the end {:.1} %",
        method_name(eighth),
        step_cap(max_step),
        s.steps,
        s.rejected,
        s.rhs_evals,
        t * 1e3,
        z_error(&rec, &z_ref),
        100.0 * sin_err,
        100.0 * sin_end,
    );
}

/// The method's name in the accuracy lines.
fn method_name(eighth: bool) -> &'static str {
    if eighth {
        "DOP853"
    } else {
        "DP5"
    }
}

/// A `max_step` in the accuracy lines (none: the patch's own).
fn step_cap(max_step: Option<f64>) -> String {
    max_step.map_or("as bundled".to_string(), |m| format!("{m:e}"))
}
