//! The thesis's scaled analog run (Figure A.5) reproduced: the Appendix III
//! sheet and the committed scaled patch, the scaled patch against the
//! unscaled patch (Figure 22) and the direct model, the pot rounding's
//! share of their difference, the convergence of `Δd`, the utilisation of
//! the thesis's maxima, Tables 1–3 on the scaled patch, and the
//! `reproduce` and `template` commands end to end.
//!
//! Every tolerance is derived in the comment beside it; the measured
//! numbers are printed (`cargo test --test reproduce -- --nocapture`).

mod common;
use anacomp::copying::params::Params;
use anacomp::copying::reproduce::{self, ReproduceError, ScaledOptions, ScaledReproduction};
use anacomp::copying::scaled::{self, Origin, ScaledError, Use, THESIS_MAXIMA};
use anacomp::copying::template::{PRINTED_T, PRINTED_X};
use anacomp::copying::Merit;
use anacomp::patch::{Element, Method};
use common::{anacomp, text};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The default reproduction (scaled, unscaled, realised, direct), run once.
fn default_run() -> &'static ScaledReproduction {
    static RUN: OnceLock<ScaledReproduction> = OnceLock::new();
    RUN.get_or_init(|| {
        reproduce::reproduce_scaled(&Params::default(), ScaledOptions::default())
            .unwrap_or_else(|e| panic!("{e}"))
    })
}

fn print_merit(what: &str, m: &Merit) {
    println!(
        "{what:28} Δ1 = {:.6e}  Δ2 = {:.6e}  Δe = {:.6e}  Δd = {:.6e} in",
        m.delta1, m.delta2, m.delta_e, m.delta_d
    );
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------------------
// The sheet and the committed scaled patch

#[test]
fn the_committed_scaled_patch_is_what_anacomp_scale_writes() {
    // as `anacomp scale scaling/copying_appendix3.ron -o patches/copying_scaled.ron`
    let sheet = root().join(scaled::SHEET_FILE);
    let s = anacomp::scaling::scale_file(&sheet).unwrap_or_else(|d| panic!("{d}"));
    let text = anacomp::patch::io::to_text(&s.patch).unwrap();
    let path = root().join(scaled::SCALED_FILE);
    if std::env::var_os("ANACOMP_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let file = std::fs::read_to_string(&path).unwrap();
    assert!(
        file == text,
        "{} is not what the sheet gives; regenerate with \
         `anacomp scale {} -o {}` (or ANACOMP_BLESS=1 cargo test --test reproduce committed)",
        scaled::SCALED_FILE,
        scaled::SHEET_FILE,
        scaled::SCALED_FILE
    );
    // the library's in-memory scaling (the sheet compiled in, the patch
    // rebuilt from the parameters) is the same patch: what `reproduce` runs
    let (_, mem) = scaled::scaled_patch(&Params::default()).unwrap();
    assert_eq!(mem.patch, s.patch);
    // the compiled-in sheet is the file
    assert_eq!(std::fs::read_to_string(&sheet).unwrap(), scaled::SHEET_TEXT);
    // and it is a scaled patch the machine accepts, with every loop's gain kept
    let problems = anacomp::patch::validate::validate(&s.patch, None);
    assert!(problems.is_empty(), "{problems:?}");
    assert!(s.report.loops_ok());
    println!("{}", s.report.summary());
}

#[test]
fn the_sheet_gives_the_thesis_maxima_and_marks_whose_each_is() {
    let sheet = scaled::sheet().unwrap();
    assert_eq!(sheet.time_scale, scaled::THESIS_TIME_SCALE);
    assert_eq!(sheet.reference, scaled::THESIS_REFERENCE);
    assert_eq!(sheet.time_scale, 10.0, "Appendix III: βt = 10");
    assert_eq!(sheet.reference, 10.0, "the EAI-680's ±10 V");
    for m in THESIS_MAXIMA {
        let got = sheet
            .maxima
            .get(m.element)
            .unwrap_or_else(|| panic!("the sheet has no maximum for {}", m.element));
        assert_eq!(got.max, m.max, "{} ({})", m.element, m.symbol);
    }
    // the ten values of Appendix III, as printed
    let printed = [10.0, 1e2, 5e3, 1.0, 10.0, 1e2, 1.0, 1e3, 1.0, 1e3];
    let ours: Vec<f64> = THESIS_MAXIMA.iter().map(|m| m.max).collect();
    assert_eq!(ours, printed);
    // each maximum's line says whose it is: THESIS on exactly the thesis's
    // ten, OURS on every other
    let mut thesis_lines = 0;
    for (id, _) in sheet.maxima.iter() {
        let key = format!("\"{id}\":");
        let line = scaled::SHEET_TEXT
            .lines()
            .find(|l| l.trim_start().starts_with(&key))
            .unwrap_or_else(|| panic!("no line for {id}"));
        let is_thesis = scaled::thesis_maximum(id).is_some();
        if is_thesis {
            thesis_lines += 1;
            assert!(line.contains("// THESIS"), "{id}: {line}");
        } else {
            assert!(line.contains("// OURS"), "{id}: {line}");
        }
    }
    assert_eq!(thesis_lines, THESIS_MAXIMA.len());
}

// ---------------------------------------------------------------------------
// Three implementations of one model

/// The unscaled patch, the scaled patch and the direct model agree on z(t)
/// to 1e-6 in and on Δe to 0.1 %.
///
/// Why these tolerances hold, and what they rest on: the direct model is
/// good to about 1e-12 in (`tests/copying.rs`), the unscaled patch to about
/// 1e-10 in (its rtol 1e-8), and the scaled patch solves its own problem as
/// accurately (below). What separates the scaled patch from the other two
/// is its pots, set to 4 decimals: the realised problem (the unscaled
/// patch with every coefficient as the rounded pots set it) differs from
/// the unscaled one by 8.2e-7 in, mostly through the pots of ż (0.1028 for
/// 0.102827) and of the leakage (0.0600 for 0.059983) in the continuity
/// summers N1, N2. So 1e-6 in holds, by a factor 1.2 only, and not by
/// solver accuracy but because 4-decimal pots are good to 3·10⁻⁴ here; Δe
/// (6.26e-3 in) moves by 2·10⁻⁴ of itself, inside 0.1 %.
#[test]
fn unscaled_scaled_and_direct_agree_on_z_and_delta_e() {
    let r = default_run();
    let u = r.unscaled_run.as_ref().unwrap();
    let s = &r.scaled_run;
    print_merit("direct model", &r.direct.merit);
    print_merit("unscaled patch", &u.merit);
    print_merit("scaled patch", &s.merit);
    println!(
        "max |z − z_direct|: unscaled {:.2e} in (t = {:.3} s), scaled {:.2e} in (t = {:.3} s)",
        u.z_difference.0, u.z_difference.1, s.z_difference.0, s.z_difference.1
    );
    let (su, su_t) = reproduce::record_difference(&s.record, &u.record, "z").unwrap();
    println!("max |z_scaled − z_unscaled| = {su:.2e} in (t = {su_t:.3} s)");
    println!(
        "run times (test profile): direct {:.3} s, unscaled {:.3} s, scaled {:.3} s; scaling {:.4} s",
        r.direct_seconds, u.seconds, s.seconds, r.scale_seconds
    );
    // the whole template at 1 ms: 5001 samples on the same grid
    assert_eq!(s.record.times.len(), r.direct.t.len());
    assert!(r.direct.t.len() > 5000);
    assert!(u.z_difference.0 < 1e-6, "{:?}", u.z_difference);
    assert!(s.z_difference.0 < 1e-6, "{:?}", s.z_difference);
    assert!(su < 1e-6, "{su}");
    let d = &r.direct.merit;
    for (what, m) in [("unscaled", &u.merit), ("scaled", &s.merit)] {
        let e = rel(m.delta_e, d.delta_e);
        println!(
            "{what}: Δe differs from the direct model's by {:.3} %",
            e * 100.0
        );
        assert!(e < 1e-3, "{what}: Δe off by {:.3} %", e * 100.0);
    }
}

/// The scaled patch's difference from the unscaled one is the pot rounding
/// and nothing else: it solves the realised problem (`Report::realised_problem`)
/// to the solver's tolerance. Both runs are Dormand–Prince at rtol 1e-8,
/// each accurate to about 1e-10 in (measured for the unscaled patch
/// against the direct model), so 1e-9 in leaves a factor 10; the rounding's
/// own effect, 8.2e-7 in, is pinned to within a factor 2 so that a change
/// of the sheet's maxima (and so of the pots) is noticed.
#[test]
fn the_pot_rounding_alone_separates_the_scaled_patch_from_the_unscaled() {
    let r = default_run();
    let u = r.unscaled_run.as_ref().unwrap();
    let q = r.realised_run.as_ref().unwrap();
    let s = &r.scaled_run;
    let (sr, sr_t) = reproduce::record_difference(&s.record, &q.record, "z").unwrap();
    let (ru, ru_t) = reproduce::record_difference(&q.record, &u.record, "z").unwrap();
    println!("|z_scaled − z_realised| = {sr:.2e} in (t = {sr_t:.3} s)");
    println!("|z_realised − z_unscaled| = {ru:.2e} in (t = {ru_t:.3} s): the rounding's effect");
    println!(
        "worst pot rounding {:.1e} relative (the ε sin ωf t term's pot, 0.0057)",
        r.scaled.report.worst_rounding()
    );
    assert!(sr < 1e-9, "scaled vs realised {sr:e}");
    assert!((4e-7..1.6e-6).contains(&ru), "rounding effect {ru:e}");
    // the merit index likewise
    let d = (s.merit.delta_e - q.merit.delta_e).abs();
    assert!(d < 1e-10, "Δe scaled vs realised {d:e}");
    // every pot of the written patch is one the report lists, to 4 decimals
    for (id, e) in r.scaled.patch.elements.iter() {
        if let Element::Pot { setting, .. } = e {
            let k = setting * 1e4;
            assert!((k - k.round()).abs() < 1e-6, "{id}: {setting}");
        }
    }
}

/// Δd of the scaled patch converges as the Dormand–Prince tolerance is
/// tightened and as a fixed RK4 step is refined, to the same value.
///
/// Measured (reference rtol 1e-10, 283 041 steps): rtol 1e-6 is off by
/// 6.5e-9 in, 1e-7 by 2.2e-10, 1e-8 (the patch's own) by 7.5e-11; RK4 with
/// a computer-time step of 2, 1, 0.5 ms is off by 2.5e-6, 1.8e-7, 8.0e-9 in
/// (a factor 14 and 22 per halving: fourth order, the friction and
/// breakpoint events being located, not stepped over). The bounds below are
/// those numbers with a factor 3 to 10 of room.
#[test]
fn delta_d_of_the_scaled_patch_converges_with_tolerance_and_step() {
    let p = Params::default();
    let (_, s) = scaled::scaled_patch(&p).unwrap();
    let dd = |method: Method| {
        let mut q = s.patch.clone();
        q.run.method = method;
        let rec = anacomp::run_patch(&q).unwrap_or_else(|e| panic!("{e}"));
        let m = reproduce::record_merit(&rec, p.gamma()).unwrap();
        (m.delta_d, rec.stats.steps)
    };
    // the scaled patch's atol is 1e-12 V at rtol 1e-8: keep the ratio
    let dp = |rtol: f64| {
        dd(Method::DormandPrince {
            rtol,
            atol: rtol * 1e-4,
            max_step: None,
            beta: 0.0,
        })
    };
    let (reference, ref_steps) = dp(1e-10);
    println!("Dormand–Prince rtol 1e-10: Δd = {reference:.12e} in, {ref_steps} steps");
    let mut last = f64::INFINITY;
    for (rtol, bound) in [(1e-6, 3e-8), (1e-7, 2e-9), (1e-8, 5e-10)] {
        let (d, steps) = dp(rtol);
        let err = (d - reference).abs();
        println!("  rtol {rtol:e}: Δd = {d:.12e} in, off by {err:.1e}, {steps} steps");
        assert!(err < bound, "rtol {rtol:e}: off by {err:e}");
        assert!(
            err < last,
            "rtol {rtol:e}: no better than a looser tolerance"
        );
        assert!(steps < ref_steps);
        last = err;
    }
    let mut last = f64::INFINITY;
    for (h, bound) in [(2e-3, 1e-5), (1e-3, 1e-6), (5e-4, 5e-8)] {
        let (d, steps) = dd(Method::Rk4 { step: h });
        let err = (d - reference).abs();
        println!(
            "  RK4 step {h:e} s (computer): Δd = {d:.12e} in, off by {err:.1e}, {steps} steps"
        );
        assert!(err < bound, "RK4 {h:e}: off by {err:e}");
        // at least third order: halving the step divides the error by 8
        assert!(err < last / 8.0, "RK4 {h:e}: {err:e} after {last:e}");
        last = err;
    }
    // the limit is the realised problem's, 2·10⁻⁴ below the direct model's
    let r = default_run();
    let q = r.realised_run.as_ref().unwrap();
    assert!((reference - q.merit.delta_d).abs() < 1e-9);
    println!(
        "  limit {reference:.6e} in; direct model {:.6e} in ({:+.1e} relative: the pot rounding)",
        r.direct.merit.delta_d,
        (reference - r.direct.merit.delta_d) / r.direct.merit.delta_d
    );
}

// ---------------------------------------------------------------------------
// The thesis's maxima on the machine

#[test]
fn utilisation_of_the_appendix_iii_maxima() {
    let r = default_run();
    let list = r.utilisation();
    for u in &list {
        println!(
            "  {:8} {:>6.1} %  {:?}  {:?}",
            u.element,
            u.fraction * 100.0,
            u.verdict,
            u.origin.thesis().map(|m| m.symbol)
        );
    }
    // every amplifier of the scaled patch is in the report
    let amplifiers = r
        .scaled
        .patch
        .elements
        .iter()
        .filter(|(_, e)| e.is_amplifier())
        .count();
    assert_eq!(list.len(), amplifiers);
    let by = |v: Use, thesis: bool| -> Vec<&str> {
        list.iter()
            .filter(|u| u.verdict == v && matches!(u.origin, Origin::Thesis(_)) == thesis)
            .map(|u| u.element.as_str())
            .collect()
    };
    // the thesis's maxima: θ'' overloads (the break-away transient), five
    // use under 10 % (θ only 0.18 %), four fit
    assert_eq!(by(Use::Overload, true), ["NTHDD"]);
    assert_eq!(by(Use::Low, true), ["ZD", "THD", "TH", "NP1D", "NP2D"]);
    assert_eq!(by(Use::Fine, true), ["NZDD", "Z", "P1", "P2"]);
    // ours never overload
    assert!(by(Use::Overload, false).is_empty());
    let find = |id: &str| list.iter().find(|u| u.element == id).unwrap();
    let nthdd = find("NTHDD");
    assert!((1.4..1.7).contains(&nthdd.fraction), "{nthdd:?}");
    let (first, over) = nthdd.overload.unwrap();
    println!(
        "NTHDD: {:.1} % from t = {:.2} ms for {:.1} ms",
        nthdd.fraction * 100.0,
        first * 1e3,
        over * 1e3
    );
    assert!(first < 0.002 && over < 0.02, "{nthdd:?}");
    assert!(find("TH").fraction < 0.005);
    // the thesis's Ṗ* = 10³ leaves the dividers, and so their numerators,
    // under 2 %: a structural consequence, N1 ≤ Ṗ1*·D1 with D1 ≤ 100 %
    assert!(find("NP1D").fraction < 0.02 && find("N1").fraction < 0.02);
}

// ---------------------------------------------------------------------------
// Changed parameters: re-scaled and run

#[test]
fn a_changed_friction_is_rescaled_and_changes_delta_e() {
    let mut p = Params::default();
    p.set_assignment("Fw=150").unwrap();
    let opts = ScaledOptions {
        unscaled: false,
        realised: false,
    };
    let r = reproduce::reproduce_scaled(&p, opts).unwrap();
    let base = &default_run().scaled_run.merit;
    let m = &r.scaled_run.merit;
    print_merit("scaled, Fw = 100 lb", base);
    print_merit("scaled, Fw = 150 lb", m);
    print_merit("direct, Fw = 150 lb", &r.direct.merit);
    // more friction, a wider dead zone at each reversal: Δe grows, by far
    // more than the 0.1 % the models agree to
    assert!(m.delta_e > base.delta_e * 1.01, "{m:?} vs {base:?}");
    assert!(rel(m.delta_e, r.direct.merit.delta_e) < 1e-3);
    assert!(
        r.scaled_run.z_difference.0 < 2e-6,
        "{:?}",
        r.scaled_run.z_difference
    );
    // the patch really was rebuilt: the friction pot moved
    assert_ne!(r.scaled.patch, default_run().scaled.patch);
}

#[test]
fn parameters_the_sheet_cannot_scale_are_refused_with_the_reason() {
    // a 40× stiffer contact makes DEL's coefficient into NTHDD 320 > 10
    let mut p = Params::default();
    p.set_assignment("Km=1.6e7").unwrap();
    let e = reproduce::reproduce_scaled(&p, ScaledOptions::default()).unwrap_err();
    println!("{e}");
    // the scaler's own problem, at the element and in the sheet's file
    let ReproduceError::Scaled(ScaledError::Scale(d)) = &e else {
        panic!("not the scaler's refusal: {e}")
    };
    let at =
        d.0.iter()
            .find(|p| p.element.as_deref() == Some("NTHDD"))
            .unwrap_or_else(|| panic!("no problem at NTHDD: {e}"));
    assert!(at.message.contains("above 10"), "{}", at.message);
    let file = at.file.as_deref().and_then(|f| f.file_name());
    assert_eq!(
        file,
        Some(std::ffi::OsStr::new("copying_appendix3.ron")),
        "{e}"
    );
}

// ---------------------------------------------------------------------------
// Tables 1–3 on the scaled patch

#[test]
fn the_tables_after_a_reproduction_are_the_tables_run_afresh() {
    // `reproduce copying` takes the rows at the run's own parameters from
    // its reproduction instead of running them again: the tables must not
    // change by a bit, nor the progress miss a row
    let p = Params::default();
    let sheet = scaled::CopyingSheet::appendix3().unwrap();
    let r = reproduce::reproduce_scaled_with(&p, ScaledOptions::default(), &sheet).unwrap();
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let after = reproduce::tables_after(&r, &sheet, &|| {
        ticks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(ticks.into_inner(), reproduce::table_rows());
    let afresh = reproduce::tables_with(&p, &Default::default(), Some(&sheet), &|| {}).unwrap();
    assert_eq!(after, afresh);
    // and run beside the reproduction (what `reproduce copying` does): the
    // same reproduction, the same tables, every row ticked once
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let (joint, tables) =
        reproduce::reproduce_with_tables(&p, ScaledOptions::default(), &sheet, &|| {
            ticks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
    assert_eq!(ticks.into_inner(), reproduce::table_rows());
    assert_eq!(tables.unwrap(), afresh);
    assert_eq!(joint.scaled_run.record.traces, r.scaled_run.record.traces);
    assert_eq!(joint.scaled_run.merit, r.scaled_run.merit);
    assert_eq!(joint.direct.merit, r.direct.merit);
}

#[test]
fn thesis_tables_on_the_scaled_patch() {
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let tables = reproduce::tables_with(
        &Params::default(),
        &Default::default(),
        Some(&scaled::CopyingSheet::appendix3().unwrap()),
        &|| {
            ticks.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
    )
    .unwrap();
    // one tick a row, though the rows at the base values run once
    assert_eq!(ticks.into_inner(), reproduce::table_rows());
    assert_eq!(tables.len(), 3);
    let mut rows = 0;
    for t in &tables {
        println!("{} ({}, {}):", t.title, t.parameter, t.unit);
        for row in &t.rows {
            let s = row.scaled.as_ref().unwrap();
            for (i, v) in &row.thesis {
                println!(
                    "  {:>7} {}: thesis {:.2}, scaled {:.3}, direct {:.3} (10⁻³ in); z within {:.1e} in; overloads {:?}",
                    row.value,
                    i.symbol(),
                    v * 1e3,
                    i.of(&s.merit) * 1e3,
                    i.of(&row.measured) * 1e3,
                    s.z_difference,
                    s.overloads
                );
                // scaled and direct agree as in the default case: the pot
                // rounding moves the indices by a few 10⁻⁴ of themselves
                assert!(rel(i.of(&s.merit), i.of(&row.measured)) < 1e-3);
            }
            // z to the rounding's 1e-6 in (γ = 30°: 1.1e-6, a larger x*)
            assert!(s.z_difference < 2e-6, "{}: {}", row.value, s.z_difference);
            // only the thesis's θ'' overloads
            assert!(s.overloads.iter().all(|(id, _)| id == "NTHDD"));
            rows += 1;
        }
    }
    assert_eq!(rows, reproduce::table_rows());
    // the default row of each table (λk = 10 lb, ms = 1.5e-3, γ = 45°) is
    // the default run, in each table
    let base = default_run();
    for (t, r) in [(0, 0), (1, 0), (2, 1)] {
        let row = &tables[t].rows[r];
        assert_eq!(row.scaled.as_ref().unwrap().merit, base.scaled_run.merit);
        assert_eq!(row.measured, base.direct.merit);
    }
}

// ---------------------------------------------------------------------------
// The commands

#[test]
fn the_csv_header_is_exactly_t_x_z_e() {
    let r = default_run();
    let rec = reproduce::csv_record(&r.scaled_run.record).unwrap();
    let mut buf = Vec::new();
    anacomp::exec::csv::write_csv(&rec, &Default::default(), &mut buf).unwrap();
    let csv = String::from_utf8(buf).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x,z,e"));
    // problem seconds and inches: the last row is t = 5 s, x = 0.361 in
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        (last[0] - 5.0).abs() < 1e-9 && (last[1] - 0.361).abs() < 1e-9,
        "{last:?}"
    );
    assert_eq!(csv.lines().count(), 1 + r.direct.t.len());
}

/// One end-to-end run of the command with a changed parameter: exit 0, the
/// CSV with its header, both plots, and a Δe that differs from the default
/// run's.
#[test]
fn reproduce_copying_writes_csv_plots_and_the_changed_run() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("out");
    let o = anacomp(&[
        "reproduce",
        "copying",
        "--out",
        out.to_str().unwrap(),
        "--parameter",
        "Fw=150",
        "--no-tables",
    ]);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    println!("{stdout}");
    let csv = std::fs::read_to_string(out.join("copying.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("t,x,z,e"));
    for png in ["figure_23b.png", "figure_24.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }
    // the scaled row's Δe (10⁻³ in, the third number) is not the default's
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("scaled patch (Figure A.5)"))
        .unwrap();
    let nums: Vec<f64> = line
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let de = nums[2] * 1e-3;
    let base = default_run().scaled_run.merit.delta_e;
    println!("Δe with Fw = 150 lb: {de:.3e} in; default {base:.3e} in");
    assert!(rel(de, base) > 0.01, "{de} vs {base}");
    assert!(stdout.contains("Fw=150"));
    assert!(stdout.contains("NTHDD") && stdout.contains("OVERLOAD"));
}

#[test]
fn reproduce_refuses_bad_parameters() {
    for (arg, want) in [
        ("Nope=1", "unknown parameter"),
        ("Fw=abc", "NAME=VALUE"),
        ("M=-1", "must be"),
    ] {
        let o = anacomp(&["reproduce", "copying", "--parameter", arg, "--no-tables"]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{arg}: {out}{err}");
        assert!(err.contains(want), "{arg}: {err}");
        assert!(err.contains(arg), "{arg}: {err}");
    }
    let o = anacomp(&["reproduce", "nothing"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn template_prints_tempcon_beside_the_printed_table() {
    let o = anacomp(&["template"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert!(out.contains("every row is the printed table's"), "{out}");
    for (t, x) in PRINTED_T.iter().zip(PRINTED_X) {
        assert!(out.contains(&format!("{t:.3}")) && out.contains(&format!("{x:.3}")));
    }
    // with the true π six rows differ (docs/copying.md)
    let o = anacomp(&["template", "--pi", "exact"]);
    let (out, _) = text(&o);
    assert!(out.contains("6 of 11 rows differ"), "{out}");
    // another v: no printed table to compare with
    let o = anacomp(&["template", "--v", "4"]);
    let (out, _) = text(&o);
    assert!(!out.contains("printed"), "{out}");
    assert!(out.contains("2.500"), "t_end = 5 s / 2: {out}");
}

#[test]
fn template_writes_dfg_breakpoints_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let dfg = dir.path().join("dfg.ron");
    let figs = dir.path().join("figs");
    let o = anacomp(&[
        "template",
        "--dfg-out",
        dfg.to_str().unwrap(),
        "--plots",
        figs.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    // the breakpoints read back as a DFG element: the printed table
    let body = std::fs::read_to_string(&dfg).unwrap();
    let e: Element = anacomp::patch::io::options().from_str(&body).unwrap();
    let Element::Dfg { input, points, .. } = e else {
        panic!("not a Dfg: {body}")
    };
    assert_eq!(input, "T");
    let want: Vec<(f64, f64)> = PRINTED_T.iter().copied().zip(PRINTED_X).collect();
    assert_eq!(points, want);
    for f in ["figure_23a", "figure_23b", "figure_38", "figure_39"] {
        let bytes = std::fs::read(figs.join(format!("{f}.png"))).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{f}");
    }
    // any template: points on the command line, or from a file
    let o = anacomp(&[
        "template", "--point", "0,0", "--point", "1,0.5", "--gamma", "30",
    ]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    // Δt = (1 + 0.5/tan 30°)/2, Δx = 0.5/sin 30° (π = 22/7 moves them in the 4th decimal)
    assert!(out.contains("0.933") && out.contains("1.000"), "{out}");
    let pts = dir.path().join("pts.txt");
    std::fs::write(&pts, "# X Y\n0 0\n1.367, 0.233\n2.089 oops\n\n3 1 2\n").unwrap();
    let o = anacomp(&["template", "--points", pts.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}{err}");
    assert!(
        err.contains("pts.txt:4:") && err.contains("pts.txt:6:"),
        "{err}"
    );
    // a template the stylus cannot follow
    let o = anacomp(&["template", "--point", "0,0", "--point", "0,-1"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("cannot follow"), "{err}");
}

/// Which pots' rounding moves z: each rounding alone, mapped back onto the
/// unscaled patch (the realised problem with every other coefficient
/// exact), beside the unscaled run. The numbers of `docs/copying.md`;
/// 24 runs, so not part of the default suite:
/// `cargo test --release --test reproduce -- --ignored --nocapture`.
#[test]
#[ignore]
fn pot_rounding_one_pot_at_a_time() {
    let r = default_run();
    let u = r.unscaled_run.as_ref().unwrap();
    let rep = &r.scaled.report;
    let mut worst = (0.0f64, String::new());
    for (i, e) in rep.elements.iter().enumerate() {
        for (j, c) in e.inputs.iter().enumerate() {
            if c.realised.rel_error() < 1e-12 {
                continue;
            }
            let mut one = rep.clone();
            for (a, ea) in one.elements.iter_mut().enumerate() {
                for (b, cb) in ea.inputs.iter_mut().enumerate() {
                    if (a, b) != (i, j) {
                        cb.realised.value = cb.realised.exact;
                    }
                }
                for h in ea.signals.iter_mut() {
                    h.realised.value = h.realised.exact;
                }
            }
            let rec = anacomp::run_patch(&one.realised_problem(&r.unscaled_patch)).unwrap();
            let (dz, t) = reproduce::record_difference(&rec, &u.record, "z").unwrap();
            let m = reproduce::record_merit(&rec, r.params.gamma()).unwrap();
            let name = format!("{} {} (from {})", e.id, c.field, c.from);
            println!(
                "{name:28} pot {} for {:.6}: {:+.1e} relative; max |Δz| {dz:.1e} in at {t:.3} s; Δe {:+.1e} in",
                c.realised
                    .pot
                    .as_ref()
                    .map_or("none".to_string(), |p| format!("{:.4}", p.setting)),
                c.realised.exact,
                c.realised.value / c.realised.exact - 1.0,
                m.delta_e - u.merit.delta_e
            );
            if dz > worst.0 {
                worst = (dz, name);
            }
        }
    }
    println!("largest: {} ({:.1e} in)", worst.1, worst.0);
    assert!(
        worst.1.starts_with("N1") || worst.1.starts_with("N2"),
        "{worst:?}"
    );
}
