//! The scaler: scaled runs equal unscaled runs in problem units, loop gains
//! are kept, every diagnostic points at its line, output is reproducible.

use anacomp::exec::Record;
use anacomp::patch::io::{load, parse, to_text};
use anacomp::patch::{Element, Method, Patch};
use anacomp::scaling::*;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// Every sheet in `scaling/`, with its unscaled patch.
fn sheets() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("scaling")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    v.sort();
    v
}

fn sheet_and_patch(sheet: &Path) -> (Sheet, String, Patch, PathBuf) {
    let (s, text) = load_sheet(sheet).unwrap();
    let pp = sheet.parent().unwrap().join(&s.patch);
    let (p, _) = load(&pp).unwrap();
    (s, text, p, pp)
}

fn scale_with(
    s: &Sheet,
    text: &str,
    sheet: &Path,
    p: &Patch,
) -> Result<Scaled, anacomp::patch::Diagnostics> {
    scale(
        s,
        p,
        SheetText {
            text: Some(text),
            file: Some(sheet),
        },
        None,
    )
}

fn run(p: &Patch) -> Record {
    anacomp::run_patch(p).unwrap_or_else(|e| panic!("{}: {e}", p.title))
}

/// Per trace label: the largest |a − b| in problem units, sample by sample,
/// after checking that both records sample the same problem times; and the
/// trace's peak |a|.
fn deviation(a: &Record, b: &Record) -> Vec<(String, f64, f64)> {
    let ta: Vec<f64> = a.problem_times().collect();
    let tb: Vec<f64> = b.problem_times().collect();
    assert_eq!(ta.len(), tb.len(), "sample counts differ");
    for (x, y) in ta.iter().zip(&tb) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "times {x} vs {y}");
    }
    a.traces
        .iter()
        .map(|t| {
            let u = b.trace(&t.label).unwrap();
            let dev = t
                .problem_values()
                .zip(u.problem_values())
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            let peak = t.problem_values().map(f64::abs).fold(0.0, f64::max);
            (t.label.clone(), dev, peak)
        })
        .collect()
}

/// The same patch run by Dormand–Prince at tight tolerances, to isolate the
/// scaling error from the solver's.
fn tight(p: &Patch) -> Patch {
    let mut p = p.clone();
    p.run.method = Method::DormandPrince {
        rtol: 1e-10,
        atol: 1e-12,
        max_step: None,
        beta: 0.0,
    };
    p
}

/// Machine rules, checked independently of the scaler's own check.
fn assert_machine_rules(p: &Patch) {
    assert_eq!(p.machine.kind, anacomp::patch::PatchKind::Scaled);
    for (id, e) in p.elements.iter() {
        match e {
            Element::Integrator { inputs, .. }
            | Element::Summer { inputs, .. }
            | Element::Comparator { inputs, .. }
            | Element::HighGain { inputs, .. } => {
                for i in inputs {
                    assert!(i.gain == 1.0 || i.gain == 10.0, "{id}: gain {}", i.gain);
                }
            }
            Element::Pot { setting, .. } => {
                assert!((0.0..=1.0).contains(setting), "{id}: {setting}");
                let u = setting * 1e4;
                assert!(
                    (u - u.round()).abs() < 1e-6,
                    "{id}: {setting} has more than 4 decimals"
                );
            }
            Element::Gain { .. } => panic!("{id}: a free gain on a scaled patch"),
            Element::Dfg { points, .. } => assert!(points.len() <= 11, "{id}"),
            _ => {}
        }
    }
}

/// Scale → run → compare with the unscaled run on the same problem time.
///
/// Three runs, all Dormand–Prince with rtol 1e-10: the unscaled patch `U`,
/// the scaled patch `S`, and the *realised* unscaled patch `R` (the
/// coefficients the rounded pots really set, mapped back; see
/// `Report::realised_problem`). `S` and `R` are the same problem in
/// different units, so they must agree to the solver's tolerance: with
/// rtol 1e-10 and at most ~1e5 steps the global error stays below 1e-7 of
/// a trace's peak, and 1e-6 leaves room for event times located to 1e-13
/// on a stiff floor. `S` may differ from `U` only by what the pot rounding
/// does (`|R − U|`, the rounding's effect measured rather than guessed),
/// plus that solver tolerance.
#[test]
fn scaled_runs_match_unscaled_runs_in_problem_units() {
    let mut seen = 0;
    for sheet in sheets() {
        let (s, text, p, _) = sheet_and_patch(&sheet);
        let mut p = tight(&p);
        if p.title.starts_with("Lorenz") {
            // chaotic: the largest Lyapunov exponent (0.906/s) amplifies the
            // solver's error by e^(0.906·t); over 5 s that is e^4.5 ≈ 90
            p.run.duration = 5.0;
        }
        let sc = scale_with(&s, &text, &sheet, &p).unwrap();
        assert_machine_rules(&sc.patch);
        assert!(sc.report.loops_ok());
        let u = run(&p);
        let sr = run(&sc.patch);
        let r = run(&sc.report.realised_problem(&p));
        let su = deviation(&sr, &u);
        let sr_r = deviation(&sr, &r);
        let ru = deviation(&r, &u);
        for ((a, b), c) in su.iter().zip(&sr_r).zip(&ru) {
            let (label, d_su, peak) = (&a.0, a.1, a.2.max(1e-300));
            let (d_sr, d_ru) = (b.1, c.1);
            println!(
                "{}: {label}: |S−U| = {d_su:.2e}, |S−R| = {d_sr:.2e}, |R−U| = {d_ru:.2e}, peak {peak:.3}, worst pot rounding {:.1e}",
                sheet.display(),
                sc.report.worst_rounding()
            );
            let tol = 1e-6 * peak;
            assert!(
                d_sr <= tol,
                "{label}: scaled vs realised {d_sr:e} > {tol:e}"
            );
            assert!(
                d_su <= d_ru + tol,
                "{label}: scaled vs unscaled {d_su:e} > {d_ru:e} + {tol:e}"
            );
        }
        // a sheet that fits its patch keeps every amplifier within the unit,
        // except the bouncing ball's spring amplifier (see docs/scaling.md)
        // and the copying system's θ'' under the thesis's maximum θ̈ = 10²
        // (see docs/copying.md), which the suggested sheet raises to 2·10²
        let over: Vec<&str> = sr.overloads.iter().map(|o| o.element.as_str()).collect();
        if p.title.starts_with("Bouncing ball") {
            assert_eq!(over, ["FLOOR_lo"]);
        } else if p.title.starts_with("Hydraulic copying")
            && !sheet.ends_with("copying_suggested.ron")
        {
            assert_eq!(over, ["NTHDD"]);
        } else {
            assert!(over.is_empty(), "{}: overloads {over:?}", sheet.display());
        }
        seen += 1;
    }
    assert!(seen >= 7, "expected the seven bundled sheets");
}

/// RK4 is covariant under a linear change of variables and of time: with the
/// step × βt it takes the same steps, so the scaled run equals the realised
/// problem's run to rounding, far tighter than the DP comparison.
#[test]
fn rk4_scaled_run_is_the_same_computation() {
    let sheet = Path::new("scaling/damped_oscillator.ron");
    let (s, text, p, _) = sheet_and_patch(sheet);
    assert!(matches!(p.run.method, Method::Rk4 { .. }));
    let sc = scale_with(&s, &text, sheet, &p).unwrap();
    let d = deviation(&run(&sc.patch), &run(&sc.report.realised_problem(&p)));
    for (label, dev, peak) in d {
        println!("{label}: {dev:e} (peak {peak})");
        assert!(dev <= 1e-12 * peak, "{label}: {dev:e}");
    }
}

/// The scaler does what the hand-scaled `damped_oscillator_scaled.ron` did
/// (same maxima, βt = 1): the same pot settings and input gains, and the
/// same run (RK4, same step) to rounding.
#[test]
fn scaler_reproduces_the_hand_scaled_oscillator() {
    let (hand, _) = load(Path::new("patches/damped_oscillator_scaled.ron")).unwrap();
    let (p, _) = load(Path::new("patches/damped_oscillator.ron")).unwrap();
    let s = parse_sheet(
        r#"(patch: "", reference: 10.0, time_scale: 1.0, maxima: {
            "I1": (variable: "-x'", unit: "m/s", max: 2.0),
            "I2": (variable: "x", unit: "m", max: 1.0)})"#,
        None,
    )
    .unwrap();
    let sc = scale(&s, &p, SheetText::default(), None).unwrap();
    let settings = |p: &Patch| {
        let mut v: Vec<String> = p
            .elements
            .iter()
            .filter_map(|(_, e)| match e {
                // a pot at 1 is a wire
                Element::Pot { setting, .. } if *setting != 1.0 => Some(format!("pot {setting}")),
                _ => None,
            })
            .chain(p.elements.iter().flat_map(|(_, e)| match e {
                Element::Integrator { inputs, .. } => {
                    inputs.iter().map(|i| format!("gain {}", i.gain)).collect()
                }
                _ => vec![],
            }))
            .collect();
        v.sort();
        v
    };
    assert_eq!(settings(&sc.patch), settings(&hand));
    let (a, b) = (run(&sc.patch), run(&hand));
    let x = |r: &Record| r.trace("x").unwrap().problem_values().collect::<Vec<_>>();
    let worst = x(&a)
        .iter()
        .zip(x(&b))
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    println!("generated vs hand-scaled: {worst:e}");
    assert!(worst < 1e-12, "{worst}");
}

/// A linear loop's gain unscaled and on the machine, and whether the two
/// agree (amplitude rule 3, time rule 2).
fn linear(c: &LoopCheck) -> (f64, f64, bool) {
    match *c {
        LoopCheck::Linear {
            unscaled,
            scaled,
            ok,
            ..
        } => (unscaled, scaled, ok),
        ref c => panic!("not a linear loop: {c:?}"),
    }
}

#[test]
fn loop_products_of_the_damped_oscillator() {
    let sheet = Path::new("scaling/damped_oscillator.ron");
    let (s, text, p, _) = sheet_and_patch(sheet);
    let sc = scale_with(&s, &text, sheet, &p).unwrap();
    let l = &sc.report.loops;
    assert!(!l.capped);
    let find = |ids: &[&str]| {
        l.loops
            .iter()
            .find(|x| x.elements == ids)
            .unwrap_or_else(|| panic!("no loop {ids:?}"))
    };
    // I1 feeds itself with 0.4: gain −0.4; on the machine pot 0.04, so −0.04 = −0.4/βt
    let (unscaled, scaled, ok) = linear(&find(&["I1"]).check);
    assert_eq!(unscaled, -0.4);
    assert!((scaled + 0.04).abs() < 1e-15);
    assert!(ok);
    // I1 → I2 (gain −1) → I1 (gain +4): −4; on the machine −0.2 × (−(−1)·0.2) = −0.04 = −4/βt²
    let l2 = find(&["I1", "I2"]);
    assert_eq!(l2.integrators, 2);
    let (unscaled, scaled, ok) = linear(&l2.check);
    assert_eq!(unscaled, -4.0);
    assert!((scaled + 0.04).abs() < 1e-15);
    assert!(ok);
    assert_eq!(l.loops.len(), 2);
}

/// A loop through a folded gain and a kept inverter, whose numbers are
/// worked out by hand; the patch's own inverter serves a negative
/// coefficient instead of a new one.
#[test]
fn loop_through_folded_gain_and_inverter_by_hand() {
    let patch = r#"(
        machine: (reference: 1.0, kind: Unscaled),
        elements: {
            "A": Integrator(inputs: [(from: "G", gain: 2.0), (from: "B", gain: -1.0)]),
            "G": Gain(input: "N", gain: 0.5),
            "N": Inverter(input: "B"),
            "B": Integrator(inputs: [(from: "A", gain: -3.0)]),
        },
        record: [(label: "a", signal: "A"), (label: "b", signal: "B")],
        run: (method: Rk4(step: 0.01), duration: 1.0, record_interval: 0.1),
    )"#;
    let sheet = r#"(
        patch: "x.ron", reference: 10.0, time_scale: 4.0,
        maxima: { "A": (variable: "a", max: 1.0), "B": (variable: "b", max: 2.0) },
    )"#;
    let p = parse(patch, None).unwrap();
    let s = parse_sheet(sheet, None).unwrap();
    let sc = scale(&s, &p, SheetText::default(), None).unwrap();
    // w_A = 0.1, w_B = w_N = 0.2, w_G = 0.5·0.2 = 0.1 (G folds into N)
    // B.inputs[0]: −3·0.1/0.2/4 = −0.375 → pot 0.375 on the new inverter −A
    // A.inputs[0]: 2·0.1/0.1/4 = 0.5 → pot 0.5 on N
    // A.inputs[1]: −1·0.2/0.1/4 = −0.5 → pot 0.5 on N, the patch's inverter of B
    let el = |id: &str| sc.patch.elements.get(id).unwrap().clone();
    assert_eq!(
        el("B_p0"),
        Element::Pot {
            input: "-A".into(),
            setting: 0.375,
            note: el("B_p0").note().map(String::from)
        }
    );
    assert!(
        matches!(el("A_p0"), Element::Pot { ref input, setting, .. } if input == "N" && setting == 0.5)
    );
    assert!(
        matches!(el("A_p1"), Element::Pot { ref input, setting, .. } if input == "N" && setting == 0.5)
    );
    assert!(sc.patch.elements.get("-B").is_none(), "N serves as −B");
    assert!(sc.patch.elements.get("G").is_none(), "G is folded");
    let added: Vec<&str> = sc.report.added.iter().map(|a| a.id.as_str()).collect();
    assert_eq!(added, ["-A"]);
    // loop A → B → N → G → A: 3·(−1)·0.5·(−2) = 3, two integrators: 3/16 on the machine
    // loop A → B → A: 3·1 = 3 → 3/16 too
    for ids in [vec!["A", "B", "N", "G"], vec!["A", "B"]] {
        let l = sc
            .report
            .loops
            .loops
            .iter()
            .find(|l| l.elements == ids)
            .unwrap();
        let (unscaled, scaled, ok) = linear(&l.check);
        assert!((unscaled - 3.0).abs() < 1e-15, "{ids:?}: {unscaled}");
        assert!((scaled - 0.1875).abs() < 1e-15, "{ids:?}: {scaled}");
        assert!(ok);
    }
    assert_eq!(sc.report.loops.loops.len(), 2);
}

#[test]
fn loops_through_nonlinear_elements_are_listed_not_checked() {
    let sheet = Path::new("scaling/van_der_pol_unscaled.ron");
    let (s, text, p, _) = sheet_and_patch(sheet);
    let sc = scale_with(&s, &text, sheet, &p).unwrap();
    let kinds: Vec<(Vec<String>, bool)> = sc
        .report
        .loops
        .loops
        .iter()
        .map(|l| {
            (
                l.elements.clone(),
                matches!(l.check, LoopCheck::Linear { .. }),
            )
        })
        .collect();
    assert_eq!(kinds.len(), 3, "{kinds:?}");
    assert_eq!(kinds.iter().filter(|k| k.1).count(), 1);
    // the one linear loop carries the rounding of 0.41667 → 0.4167
    let l = sc
        .report
        .loops
        .loops
        .iter()
        .find(|l| l.elements == ["V", "X"])
        .unwrap();
    match l.check {
        LoopCheck::Linear {
            scaled,
            rel_diff,
            bound,
            ..
        } => {
            // −0.4167 (X → V) × 0.6 (V → X through −V) against −1/βt² = −0.25
            assert!((scaled + 0.4167 * 0.6).abs() < 1e-15);
            assert!((rel_diff - (0.4167 / (0.25 / 0.6) - 1.0)).abs() < 1e-12);
            assert!(rel_diff <= bound);
        }
        ref c => panic!("{c:?}"),
    }
}

#[test]
fn sheets_round_trip() {
    for sheet in sheets() {
        let (s, _) = load_sheet(&sheet).unwrap();
        let t = sheet_to_text(&s).unwrap();
        assert_eq!(parse_sheet(&t, None).unwrap(), s, "{}", sheet.display());
        assert_eq!(sheet_to_text(&parse_sheet(&t, None).unwrap()).unwrap(), t);
    }
    let with_choices = r#"(title: "t", patch: "p.ron", reference: 10.0, time_scale: 2.0,
        maxima: {"B": (variable: "b", unit: "m", max: 3.0), "A": (variable: "a", max: 1.0)},
        choices: {"A": (gain10: [0, 2], label: "a*")})"#;
    let s = parse_sheet(with_choices, None).unwrap();
    let t = sheet_to_text(&s).unwrap();
    let back = parse_sheet(&t, None).unwrap();
    assert_eq!(back, s);
    let keys: Vec<&str> = back.maxima.iter().map(|(k, _)| k).collect();
    assert_eq!(keys, ["B", "A"], "file order is kept");
}

#[test]
fn rescaling_the_same_sheet_gives_identical_bytes() {
    let dir = tempfile::tempdir().unwrap();
    for sheet in sheets() {
        let a = dir.path().join("a.ron");
        let b = dir.path().join("b.ron");
        let sa = scale_to_file(&sheet, &a).unwrap();
        scale_to_file(&sheet, &b).unwrap();
        let first = std::fs::read(&a).unwrap();
        assert_eq!(first, std::fs::read(&b).unwrap(), "{}", sheet.display());
        // again over the same file
        scale_to_file(&sheet, &a).unwrap();
        assert_eq!(first, std::fs::read(&a).unwrap());
        // and what was written is what was returned
        assert_eq!(load(&a).unwrap().0, sa.patch);
        assert_eq!(to_text(&sa.patch).unwrap().as_bytes(), &first[..]);
    }
}

#[test]
fn explain_walks_through_every_rule() {
    for sheet in sheets() {
        let sc = scale_file(&sheet).unwrap();
        for fmt in [Format::Text, Format::Markdown] {
            let t = explain(&sc.report, fmt);
            for h in [
                "Amplitude rule 1",
                "Amplitude rule 2",
                "Amplitude rule 3",
                "Amplitude rule 4",
                "Time rule 1",
                "Time rule 2",
                "Time rule 3",
                "Time rule 4",
                "The loop check",
            ] {
                assert!(t.contains(h), "{}: {h}", sheet.display());
            }
            for e in &sc.report.elements {
                assert!(t.contains(&format!("`{}`", e.id)), "{}", e.id);
            }
            if fmt == Format::Markdown {
                assert!(t.starts_with("# Scaling: "));
                assert!(t.contains("\n## Time rule 4"));
                assert!(t.contains("|---|"));
            }
        }
    }
    let sc = scale_file(Path::new("scaling/damped_oscillator.ron")).unwrap();
    let t = explain(&sc.report, Format::Text);
    assert!(
        t.contains("c' = c·w_a/w_b/βt = 0.4·0.2/0.2/10 = 0.04"),
        "{t}"
    );
    assert!(t.contains("10·x/1 (x in m, max 1)"));
    assert!(t.contains("duration 10 s → 100 s"));
    let t = explain(
        &scale_file(Path::new("scaling/template_follower.ron"))
            .unwrap()
            .report,
        Format::Text,
    );
    assert!(t.contains("`T` feeds `XT`"), "{t}");
}

#[test]
fn scaled_patches_are_relabelled() {
    let sc = scale_file(Path::new("scaling/bouncing_ball.ron")).unwrap();
    let note = |id: &str| {
        sc.patch
            .elements
            .get(id)
            .unwrap()
            .note()
            .unwrap()
            .to_string()
    };
    assert!(
        note("Y").starts_with("10·y/1.25 (y in m, max 1.25)"),
        "{}",
        note("Y")
    );
    assert!(note("V_p0").contains("= 0.07848"), "{}", note("V_p0"));
    let y = sc.patch.record.iter().find(|t| t.label == "y").unwrap();
    assert_eq!((y.signal.as_str(), y.factor), ("Y", 0.125));
    assert_eq!(sc.patch.machine.time_scale, 25.0);
    assert_eq!(sc.patch.run.duration, 75.0);
    // pot rounding is reported: 0.07848 is set as 0.0785
    let v = sc.report.elements.iter().find(|e| e.id == "V").unwrap();
    let p = v.inputs[0].realised.pot.as_ref().unwrap();
    assert_eq!(p.setting, 0.0785);
    assert!((p.exact - 0.07848).abs() < 1e-15);
}

// ---- diagnostics, each with its line ----------------------------------

fn damped_sheet(body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let patch = std::fs::canonicalize("patches/damped_oscillator.ron").unwrap();
    let text = body.replace("PATCH", &patch.display().to_string());
    let path = dir.path().join("sheet.ron");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// Scale and return the problems as `(line, element, message)`.
/// The one problem of a refused sheet: its line, element and message
/// (the message must contain `text`).
#[track_caller]
fn assert_one_problem(body: &str, line: usize, element: Option<&str>, text: &str) {
    let p = problems(body);
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!((p[0].0, p[0].1.as_deref()), (line, element), "{p:?}");
    assert!(p[0].2.contains(text), "no `{text}` in {}", p[0].2);
}

fn problems(body: &str) -> Vec<(usize, Option<String>, String)> {
    let (_d, path) = damped_sheet(body);
    let e = scale_file(&path).expect_err("the sheet should be refused");
    for d in &e.0 {
        println!("{d}");
    }
    e.0.into_iter()
        .map(|d| {
            if d.pos.is_some() {
                assert_eq!(d.file.as_deref(), Some(path.as_path()), "{d}");
            }
            (d.pos.map_or(0, |p| p.line), d.element, d.message)
        })
        .collect()
}

const GOOD: &str = r#"(
    patch: "PATCH",
    reference: 10.0,
    time_scale: 10.0,
    maxima: {
        "I1": (variable: "-x'", unit: "m/s", max: 2.0),
        "I2": (variable: "x", unit: "m", max: 1.0),
    },
)"#;

#[test]
fn the_good_sheet_scales() {
    let (_d, path) = damped_sheet(GOOD);
    let sc = scale_file(&path).unwrap();
    assert_eq!(
        sc.report.summary(),
        "2 elements (0 folded) → 2 kept, 3 pots, 1 inverters and 0 amplifiers added; R 1 → 10, βt 10; pots exact; 2 of 2 loops checked"
    );
    assert_eq!("md".parse::<Format>(), Ok(Format::Markdown));
    assert!("html".parse::<Format>().is_err());
}

#[test]
fn duplicate_ids_in_the_patch_are_refused() {
    let p = parse(
        r#"(machine: (reference: 1.0, kind: Unscaled),
            elements: {"A": Integrator(inputs: [(from: "A")]), "A": Integrator(inputs: [(from: "A")])},
            run: (method: Rk4(step: 0.1), duration: 1.0, record_interval: 0.1))"#,
        None,
    )
    .unwrap();
    let s = parse_sheet(
        r#"(patch: "", reference: 10.0, time_scale: 1.0, maxima: {"A": (variable: "a", max: 1.0)})"#,
        None,
    )
    .unwrap();
    let e = scale(&s, &p, SheetText::default(), None).unwrap_err();
    assert!(
        e.0.iter().any(|d| d.message.contains("duplicate id `A`")),
        "{e}"
    );
}

/// `GOOD`'s line of the maximum of `I2` (line 7).
const I2_MAX: &str = "        \"I2\": (variable: \"x\", unit: \"m\", max: 1.0),\n";

#[test]
fn unknown_id_is_reported_at_its_line() {
    let q = "        \"Q\": (variable: \"q\", max: 1.0),\n";
    let body = GOOD.replace(I2_MAX, &format!("{I2_MAX}{q}"));
    assert_one_problem(&body, 8, Some("Q"), "unknown element `Q`");
}

#[test]
fn missing_maximum_is_reported_at_maxima() {
    let body = GOOD.replace(I2_MAX, "");
    assert_one_problem(&body, 5, Some("I2"), "no maximum for `I2`");
}

#[test]
fn bad_maxima_are_reported_at_their_line() {
    let body = GOOD
        .replace("max: 2.0", "max: -2.0")
        .replace("max: 1.0", "max: 0.0");
    let p = problems(&body);
    assert_eq!(p.len(), 2);
    assert_eq!((p[0].0, p[0].1.as_deref()), (6, Some("I1")));
    assert_eq!((p[1].0, p[1].1.as_deref()), (7, Some("I2")));
    assert!(p[0].2.contains("positive magnitude"));
}

#[test]
fn bad_time_scale_is_reported_at_its_line() {
    for bad in ["0.0", "-1.0"] {
        let p = problems(&GOOD.replace("time_scale: 10.0", &format!("time_scale: {bad}")));
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].0, 4);
        assert!(p[0].2.contains("βt"), "{}", p[0].2);
    }
    let p = problems(&GOOD.replace("reference: 10.0", "reference: 0.0"));
    assert_eq!(p[0].0, 3);
}

#[test]
fn coefficient_above_ten_is_reported_with_the_fix() {
    // βt = 0.01: I1's damping c' = 0.4/0.01 = 40
    let p = problems(&GOOD.replace("time_scale: 10.0", "time_scale: 0.01"));
    let big: Vec<_> = p.iter().filter(|x| x.2.contains("above 10")).collect();
    assert!(!big.is_empty());
    let d = big.iter().find(|x| x.2.contains("from `I1`")).unwrap();
    assert_eq!(d.0, 6, "at I1's maximum");
    assert_eq!(d.1.as_deref(), Some("I1"));
    assert!(d.2.contains("= 40 "), "{}", d.2);
    assert!(d.2.contains("raise the maximum of `I1`"));
}

#[test]
fn coefficient_below_pot_resolution_is_reported() {
    // βt = 10000: I1's damping c' = 0.4/1e4 = 4e-5 rounds to a pot of 0
    let p = problems(&GOOD.replace("time_scale: 10.0", "time_scale: 10000.0"));
    let d = p.iter().find(|x| x.2.contains("resolution")).unwrap();
    assert_eq!((d.0, d.1.as_deref()), (6, Some("I1")));
    assert!(d.2.contains("a pot set to 4e-5"), "{}", d.2);
    // βt = 300: 0.4/300 = 0.001333 → 0.0013, a 2.5 % error
    let p = problems(&GOOD.replace("time_scale: 10.0", "time_scale: 300.0"));
    let d = p.iter().find(|x| x.2.contains("rounds to 0.0013")).unwrap();
    assert_eq!(d.0, 6);
    assert!(d.2.contains("2.50 %"), "{}", d.2);
}

#[test]
fn initial_condition_beyond_its_maximum_is_reported() {
    let body = GOOD.replace("max: 1.0", "max: 0.5");
    assert_one_problem(&body, 7, Some("I2"), "initial condition");
}

#[test]
fn unreadable_patch_is_reported_at_the_patch_field() {
    let p = problems(&GOOD.replace("PATCH", "/no/such/patch.ron"));
    assert_eq!(p[0].0, 2);
    assert!(p[0].2.contains("cannot use the patch"));
}

#[test]
fn duplicate_and_unknown_choices_are_reported() {
    let body = GOOD.replace(
        "    },\n)",
        "        \"I1\": (variable: \"y\", max: 1.0),\n    },\n    choices: {\"Z\": (), \"I2\": (gain10: [3])},\n)",
    );
    let p = problems(&body);
    let lines: Vec<usize> = p.iter().map(|x| x.0).collect();
    assert_eq!(lines, [8, 10, 10], "{p:?}");
    assert!(p[0].2.contains("second maximum"));
    assert!(p[1].2.contains("unknown element `Z`"));
    assert!(p[2].2.contains("no input 3"));
}

#[test]
fn syntax_errors_in_a_sheet_have_a_position() {
    let (_d, path) = damped_sheet("(\n  patch: \"x\",\n  bogus: 1,\n)");
    let e = scale_file(&path).unwrap_err();
    assert_eq!(e.0[0].pos.map(|p| p.line), Some(3));
}

#[test]
fn gain10_choice_is_honoured() {
    let body = GOOD.replace(
        "    },\n)",
        "    },\n    choices: {\"I2\": (gain10: [0])},\n)",
    );
    let (_d, path) = damped_sheet(&body);
    let sc = scale_file(&path).unwrap();
    // I2.inputs[0]: c' = 0.2 → pot 0.02 × gain 10
    match sc.patch.elements.get("I2").unwrap() {
        Element::Integrator { inputs, .. } => assert_eq!(inputs[0].gain, 10.0),
        e => panic!("{e:?}"),
    }
    assert!(
        matches!(sc.patch.elements.get("I2_p0"), Some(Element::Pot { setting, .. }) if *setting == 0.02)
    );
}

// ---- property tests -----------------------------------------------------

/// A small deterministic generator, so that proptest shrinks a seed.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

struct Case {
    patch: Patch,
    sheet: Sheet,
    /// Every drawn junction input: (element id, input index, scaled coefficient c').
    coefficients: Vec<(String, usize, f64)>,
}

/// A random linear unscaled patch: 2–4 integrators, up to 2 summers (fed by
/// integrators and the reference), up to 2 free gains (of integrators or
/// summers), random maxima over three decades, and every *scaled*
/// coefficient drawn first, in [1e-3, 10], on the pot grid (`on_grid`) or
/// anywhere in [1e-2, 10]; the unscaled coefficient is then
/// `c = c'·w_b·βt/w_a`. The run is short enough (in units of the fastest
/// possible rate) that nothing grows by more than e⁵.
fn random_case(seed: u64, on_grid: bool) -> Case {
    // splitmix64 spreads neighbouring seeds apart (xorshift needs a non-zero state)
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    let mut g = Rng((z ^ (z >> 31)) | 1);
    let n_int = 2 + g.below(3) as usize;
    let n_sum = g.below(3) as usize;
    let n_gain = g.below(3) as usize;
    let r_u = [1.0, 10.0][g.below(2) as usize];
    let r_s = [10.0, 100.0][g.below(2) as usize];
    let beta = [0.5, 1.0, 2.0, 10.0][g.below(4) as usize];
    let mut max = std::collections::HashMap::new();
    let mut w = std::collections::HashMap::new();
    let mut els: Vec<(String, Element)> = Vec::new();
    let mut maxima = Vec::new();
    let draw_c = |g: &mut Rng| -> f64 {
        let sign = if g.below(2) == 0 { 1.0 } else { -1.0 };
        let m = if on_grid {
            if g.below(3) == 0 {
                (1000 + g.below(9001)) as f64 / 1e4 * 10.0
            } else {
                (10 + g.below(9991)) as f64 / 1e4
            }
        } else {
            10f64.powf(-2.0 + 3.0 * g.unit())
        };
        sign * m
    };
    let ints: Vec<String> = (0..n_int).map(|i| format!("I{i}")).collect();
    let sums: Vec<String> = (0..n_sum).map(|i| format!("S{i}")).collect();
    for id in ints.iter().chain(&sums) {
        let m = 10f64.powf(-1.0 + 3.0 * g.unit());
        max.insert(id.clone(), m);
        w.insert(id.clone(), m / r_s);
        maxima.push((
            id.clone(),
            Maximum {
                variable: id.to_lowercase(),
                unit: String::new(),
                max: m,
            },
        ));
    }
    w.insert("+REF".to_string(), r_u / r_s);
    w.insert("-REF".to_string(), r_u / r_s);
    let mut coefficients = Vec::new();
    let mut gains = Vec::new();
    let mut gain_source = std::collections::HashMap::new();
    for k in 0..n_gain {
        let pool: Vec<&String> = ints.iter().chain(&sums).collect();
        let a = pool[g.below(pool.len() as u64) as usize].clone();
        let a_src = a.clone();
        let f = (if g.below(2) == 0 { 1.0 } else { -1.0 }) * 10f64.powf(-1.0 + 2.0 * g.unit());
        let id = format!("G{k}");
        w.insert(id.clone(), f * w[&a]);
        els.push((
            id.clone(),
            Element::Gain {
                input: a,
                gain: f,
                note: None,
            },
        ));
        gain_source.insert(id.clone(), a_src);
        gains.push(id);
    }
    // the largest |c'| into each junction, to bound the rates
    let mut rate = std::collections::HashMap::new();
    for s in &sums {
        let n = 1 + g.below(2) as usize;
        let mut inputs = Vec::new();
        let mut total = 0.0;
        for _ in 0..n {
            let pool: Vec<String> = ints
                .iter()
                .cloned()
                .chain(["+REF".to_string(), "-REF".to_string()])
                .collect();
            let a = pool[g.below(pool.len() as u64) as usize].clone();
            let cp = draw_c(&mut g);
            total += cp.abs();
            coefficients.push((s.clone(), inputs.len(), cp));
            inputs.push(anacomp::patch::Input {
                from: a.clone(),
                gain: cp * w[s] / w[&a],
                note: None,
            });
        }
        rate.insert(s.clone(), total);
        els.push((s.clone(), Element::Summer { inputs, note: None }));
    }
    let mut fastest: f64 = 1.0;
    for (k, id) in ints.iter().enumerate() {
        let n = 1 + g.below(2) as usize;
        let mut inputs = Vec::new();
        let mut total = 0.0;
        for _ in 0..n {
            let pool: Vec<String> = ints
                .iter()
                .chain(&sums)
                .chain(&gains)
                .cloned()
                .chain(["+REF".to_string(), "-REF".to_string()])
                .collect();
            let a = pool[g.below(pool.len() as u64) as usize].clone();
            let cp = draw_c(&mut g);
            // through a summer (or a gain of one) the rates multiply
            let via = gain_source.get(&a).unwrap_or(&a);
            let through = rate.get(via).copied().unwrap_or(1.0).max(1.0);
            total += cp.abs() * through;
            coefficients.push((id.clone(), inputs.len(), cp));
            inputs.push(anacomp::patch::Input {
                from: a.clone(),
                gain: cp * w[id] * beta / w[&a],
                note: None,
            });
        }
        fastest = fastest.max(total);
        let u = (g.below(20001) as f64 - 10000.0) / 1e4;
        let ic = if u == 0.0 {
            None
        } else {
            let icid = format!("C{k}");
            els.push((
                icid.clone(),
                Element::Gain {
                    input: "+REF".into(),
                    gain: -u * max[id] / r_u,
                    note: None,
                },
            ));
            Some(icid)
        };
        els.push((
            id.clone(),
            Element::Integrator {
                inputs,
                ic,
                note: None,
            },
        ));
    }
    // computer time such that e^(rate·t) ≤ e^5
    let computer = (5.0 / fastest).min(2.0);
    let duration = computer / beta;
    let record = ints
        .iter()
        .chain(&sums)
        .map(|id| anacomp::patch::Trace {
            label: id.clone(),
            signal: id.clone(),
            unit: String::new(),
            factor: 1.0,
        })
        .collect();
    let patch = Patch {
        title: format!("random {seed}"),
        notes: String::new(),
        machine: anacomp::patch::Machine {
            reference: r_u,
            kind: anacomp::patch::PatchKind::Unscaled,
            model: anacomp::patch::MachineModel::Ideal,
            time_scale: 1.0,
            imperfections: None,
        },
        elements: anacomp::patch::Elements(els),
        record,
        xy: vec![],
        run: anacomp::patch::RunSettings {
            method: Method::DormandPrince {
                rtol: 1e-10,
                atol: 1e-12,
                max_step: None,
                beta: 0.0,
            },
            duration,
            record_interval: duration / 50.0,
            schedule: vec![],
            repetitive: None,
            max_steps: None,
            exact_linear: false,
        },
    };
    let sheet = Sheet {
        title: String::new(),
        patch: "random.ron".into(),
        reference: r_s,
        time_scale: beta,
        maxima: Keyed(maxima),
        choices: Keyed::default(),
    };
    Case {
        patch,
        sheet,
        coefficients,
    }
}

/// How far each trace of the unscaled run `u` may move when every scaled
/// coefficient is off by up to half a pot step: a 4-decimal pot sets c' to
/// ±POT_RESOLUTION/2 (gain 1, |c'| ≤ 1) or ±10·POT_RESOLUTION/2 (gain 10,
/// |c'| up to 10). Each coefficient is moved by that much both ways in its
/// own rerun of the unscaled patch, and the larger of the two moves (the
/// largest |U' − U| over the samples) is summed over the coefficients: to
/// first order in the rounding this bounds what any rounding within the
/// resolution does, whatever its signs. Returned per trace label.
fn rounding_sensitivity(c: &Case, u: &Record) -> std::collections::HashMap<String, f64> {
    let mut sum: std::collections::HashMap<String, f64> =
        u.traces.iter().map(|t| (t.label.clone(), 0.0)).collect();
    for (id, index, cp) in &c.coefficients {
        let step = if cp.abs() <= 1.0 { 1.0 } else { 10.0 } * POT_RESOLUTION / 2.0;
        let mut worst: std::collections::HashMap<String, f64> = Default::default();
        for sign in [1.0, -1.0] {
            let mut p = c.patch.clone();
            match p.elements.get_mut(id) {
                Some(Element::Integrator { inputs, .. } | Element::Summer { inputs, .. }) => {
                    inputs[*index].gain *= 1.0 + sign * step / cp.abs();
                }
                other => panic!("{id}: not a junction: {other:?}"),
            }
            for (label, dev, _) in deviation(&run(&p), u) {
                let w = worst.entry(label).or_insert(0.0);
                *w = w.max(dev);
            }
        }
        for (label, w) in worst {
            *sum.get_mut(&label).unwrap() += w;
        }
    }
    sum
}

/// What `check_case` allows between the scaled run `S` and the unscaled `U`.
#[derive(Clone, Copy)]
enum Allowed {
    /// The solver's tolerance only (1e-6 of the scale, see below): the
    /// coefficients are on the pot grid.
    Solver,
    /// The patch's own sensitivity to a rounding within the pot resolution
    /// ([`rounding_sensitivity`]), with room for what is second order in it.
    Rounding,
}

/// Second-order room over the first-order rounding bound. The rounding moves
/// a coefficient by at most 0.5 % and the runs grow by at most e⁵, so the
/// neglected terms are below ~(5 · 0.005)² / 2 ≈ 3e-4 of the trace relative to
/// a first-order term of up to 2.5e-2: a few per cent of the bound. 1.25
/// leaves room for that; over 5 000 random cases (19 941 traces) the largest
/// measured |S − U| was 0.996 of the first-order bound (a single dominant
/// coefficient rounded by nearly half a step).
const SECOND_ORDER: f64 = 1.25;

fn check_case(c: &Case, allowed: Allowed) -> Result<(), TestCaseError> {
    let sc = scale(&c.sheet, &c.patch, SheetText::default(), None)
        .map_err(|e| TestCaseError::fail(format!("{e}")))?;
    assert_machine_rules(&sc.patch);
    prop_assert!(sc.report.loops_ok());
    prop_assert!(!sc.report.loops.capped);
    for l in &sc.report.loops.loops {
        prop_assert!(
            matches!(l.check, LoopCheck::Linear { .. } | LoopCheck::Zero),
            "{:?}",
            l
        );
    }
    let u = run(&c.patch);
    let s = run(&sc.patch);
    let r = run(&sc.report.realised_problem(&c.patch));
    check_runs(c, &u, &s, Some(&r), allowed)
}

/// The scaled run `s` against the unscaled `u` (within `allowed`) and, when
/// given, against the realised problem's run `r` (to the solver's tolerance).
fn check_runs(
    c: &Case,
    u: &Record,
    s: &Record,
    r: Option<&Record>,
    allowed: Allowed,
) -> Result<(), TestCaseError> {
    let sensitivity = match allowed {
        Allowed::Solver => Default::default(),
        Allowed::Rounding => rounding_sensitivity(c, u),
    };
    let d_sr: std::collections::HashMap<String, f64> = r
        .map(|r| {
            deviation(s, r)
                .into_iter()
                .map(|(l, d, _)| (l, d))
                .collect()
        })
        .unwrap_or_default();
    for (label, d_su, peak) in deviation(s, u) {
        // the trace's peak, or its maximum on the sheet if it stays small
        let m = c.sheet.maxima.get(&label).map_or(1.0, |m| m.max);
        let scale = peak.max(1e-3 * m);
        let solver = 1e-6 * scale;
        if let Some(&d_sr) = d_sr.get(&label) {
            prop_assert!(d_sr <= solver, "{label}: S vs R {d_sr:e} (peak {peak:e})");
        }
        let rounding = SECOND_ORDER * sensitivity.get(&label).copied().unwrap_or(0.0);
        prop_assert!(
            d_su <= rounding + solver,
            "{label}: S vs U {d_su:e}, allowed {rounding:e} + {solver:e} (peak {peak:e})"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Scaled coefficients on the pot grid: no rounding at all, so the
    /// scaled run equals the unscaled one to the solver's tolerance
    /// (rtol 1e-10, growth at most e⁵: 1e-6 of the peak is generous).
    #[test]
    fn random_linear_patches_scale_exactly(seed in any::<u64>()) {
        check_case(&random_case(seed, true), Allowed::Solver)?;
    }

    /// Scaled coefficients anywhere in [1e-2, 10]: pots round (≤ 0.5 %
    /// each); the scaled run equals the realised problem's to the solver's
    /// tolerance, the unscaled one within what a rounding inside the pot
    /// resolution can do to this patch ([`rounding_sensitivity`]), and the
    /// loop check holds within the rounding.
    #[test]
    fn random_linear_patches_scale_within_rounding(seed in any::<u64>()) {
        check_case(&random_case(seed, false), Allowed::Rounding)?;
    }

    /// No input makes the scaler panic: random maxima, βt and references,
    /// including zero, negative, tiny and huge values.
    #[test]
    fn no_panic_on_odd_numbers(m1 in prop_oneof![Just(0.0), Just(-1.0), Just(1e-300), Just(1e300), 1e-6f64..1e6],
                               m2 in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), 1e-6f64..1e6],
                               beta in prop_oneof![Just(0.0), Just(f64::NAN), 1e-6f64..1e6],
                               r in prop_oneof![Just(0.0), 1e-3f64..1e3]) {
        let p = load(Path::new("patches/bouncing_ball.ron")).unwrap().0;
        let sheet = Sheet {
            title: String::new(),
            patch: String::new(),
            reference: r,
            time_scale: beta,
            maxima: Keyed(vec![
                ("Y".into(), Maximum { variable: "y".into(), unit: String::new(), max: m1 }),
                ("V".into(), Maximum { variable: "v".into(), unit: String::new(), max: m2 }),
                ("FLOOR".into(), Maximum { variable: "f".into(), unit: String::new(), max: m1 * 1000.0 }),
            ]),
            choices: Keyed::default(),
        };
        if let Ok(sc) = scale(&sheet, &p, SheetText::default(), None) {
            let _ = explain(&sc.report, Format::Markdown);
        }
    }

    /// Nor does any sheet text.
    #[test]
    fn no_panic_on_odd_sheet_text(cut in 0usize..400, junk in "[ -~\n]{0,20}") {
        let mut t = GOOD.replace("PATCH", "patches/damped_oscillator.ron");
        let cut = cut.min(t.len());
        t.insert_str(cut, &junk);
        if let Ok(s) = parse_sheet(&t, None) {
            let p = load(Path::new("patches/damped_oscillator.ron")).unwrap().0;
            let _ = scale(&s, &p, SheetText { text: Some(&t), file: None }, None);
        }
    }
}

/// The seed that failed the old fixed rule (|S − U| ≤ 10 % of the trace's
/// scale): S1 moved by 2.5e-3 against a peak of 6.2e-3, while S agreed with
/// the realised problem to 1e-6. The patch is ill-conditioned in its
/// coefficients: half a pot step on each moves S1 by up to its own peak, so
/// no fixed fraction of the peak is a fair bound. Held to its own
/// sensitivity, the scaler passes.
#[test]
fn an_ill_conditioned_patch_is_held_to_its_own_sensitivity() {
    let c = random_case(7_990_012_971_042_489_167, false);
    let u = run(&c.patch);
    let sensitivity = rounding_sensitivity(&c, &u);
    let (_, _, peak) = deviation(&u, &u)
        .into_iter()
        .find(|(l, _, _)| l == "S1")
        .unwrap();
    assert!(
        sensitivity["S1"] > 0.5 * peak,
        "S1: {:e} of a peak {peak:e}",
        sensitivity["S1"]
    );
    check_case(&c, Allowed::Rounding).unwrap();
}

/// The rounding bound has teeth: a scaler that set its pots to 3 decimals
/// instead of 4 (ten times the rounding) is caught on most patches. Measured:
/// 39 of these 40 seeds. (Some patches pass because their coarse
/// roundings cancel or land near the 3-decimal grid.)
#[test]
fn pots_set_to_three_decimals_fail_the_rounding_bound() {
    let mut caught = 0;
    for seed in 1..=40u64 {
        let c = random_case(seed, false);
        let mut sc = scale(&c.sheet, &c.patch, SheetText::default(), None).unwrap();
        for (_, e) in sc.patch.elements.0.iter_mut() {
            if let Element::Pot { setting, .. } = e {
                *setting = (*setting * 1e3).round() / 1e3;
            }
        }
        let u = run(&c.patch);
        let s = run(&sc.patch);
        if check_runs(&c, &u, &s, None, Allowed::Rounding).is_err() {
            caught += 1;
        }
    }
    println!("caught {caught} of 40");
    assert!(caught >= 36, "caught {caught} of 40");
}

// ---- every element kind ---------------------------------------------------

const EVERY_KIND: &str = r#"(
    title: "every element kind",
    machine: (reference: 1.0, kind: Unscaled),
    elements: {
        "T": Integrator(inputs: [(from: "-REF")], note: "t"),
        "V": Integrator(inputs: [(from: "X")], note: "v = −sin t"),
        "X": Integrator(inputs: [(from: "V", gain: -1.0)], ic: "-REF", note: "x = cos t"),
        "NX": Inverter(input: "X"),
        "P": Summer(inputs: [(from: "-REF", gain: 2.0), (from: "NX")], note: "2 + x"),
        "D": Divider(num: "X", den: "P"),
        "R": Root(input: "P"),
        "Q": Function(function: Square, input: "V"),
        "SR": Function(function: Sqrt, input: "X"),
        "S": Function(function: Sin, input: "X"),
        "C": Function(function: Cos, input: "V"),
        "L": Function(function: Log, input: "P"),
        "A": Function(function: Abs, input: "V"),
        "LIM": Limiter(input: "X", lo: -0.5, hi: 0.5),
        "NLIM": Limiter(input: "NV", lo: -0.4, hi: 0.2),
        "NV": Gain(input: "V", gain: -2.0),
        "DZ": DeadZone(input: "V", lo: -0.3, hi: 0.3),
        "H": HighGain(inputs: [(from: "X"), (from: "H", gain: 2.0)], guess: -0.5, note: "−x/2"),
        "G": Gain(input: "X", gain: 3.0),
        "N": Inverter(input: "V"),
        "PT": Pot(input: "X", setting: 0.3),
        "CMP": Comparator(inputs: [(from: "X"), (from: "PT", gain: -2.0)], hi: "T", lo: "D"),
        "F": Dfg(input: "NV", points: [(-2.0, 1.0), (0.0, 0.0), (1.0, 0.5), (2.0, -1.0)]),
        "Y": Integrator(
            inputs: [
                (from: "D"), (from: "R", gain: 0.5), (from: "Q"), (from: "S"), (from: "LIM"),
                (from: "H"), (from: "CMP"), (from: "L"), (from: "A"), (from: "DZ"), (from: "G"),
                (from: "N"), (from: "SR"), (from: "C"), (from: "NLIM"), (from: "F"),
            ],
        ),
    },
    record: [
        (label: "t", signal: "T"), (label: "x", signal: "X"), (label: "d", signal: "D"),
        (label: "r", signal: "R"), (label: "q", signal: "Q"), (label: "sr", signal: "SR"),
        (label: "s", signal: "S"), (label: "c", signal: "C"), (label: "l", signal: "L"),
        (label: "a", signal: "A"), (label: "lim", signal: "LIM"), (label: "nlim", signal: "NLIM"),
        (label: "dz", signal: "DZ"), (label: "h", signal: "H"), (label: "g", signal: "G"),
        (label: "n", signal: "N"), (label: "pt", signal: "PT"), (label: "cmp", signal: "CMP"),
        (label: "f", signal: "F"), (label: "y", signal: "Y"),
    ],
    run: (method: DormandPrince(rtol: 1e-10, atol: 1e-12), duration: 4.0, record_interval: 0.01),
)"#;

const EVERY_KIND_SHEET: &str = r#"(
    patch: "every.ron", reference: 10.0, time_scale: 5.0,
    maxima: {
        "T": (variable: "t", unit: "s", max: 4.0),
        "V": (variable: "v", max: 1.0),
        "X": (variable: "x", max: 2.0),
        "P": (variable: "p", max: 3.0),
        "H": (variable: "h", max: 1.0),
        "G": (variable: "g", max: 5.0),
        "N": (variable: "n", max: 2.0),
        "F": (variable: "f", max: 1.0),
        "Y": (variable: "y", max: 20.0),
        "D": (variable: "d", max: 1.0),
    },
)"#;

/// Every element kind's scale rule, checked by running: the scaled patch and
/// the realised unscaled problem agree trace by trace (tolerance as in
/// `scaled_runs_match_unscaled_runs_in_problem_units`).
#[test]
fn every_element_kind_scales() {
    let p = parse(EVERY_KIND, None).unwrap();
    let s = parse_sheet(EVERY_KIND_SHEET, None).unwrap();
    let sc = match scale(&s, &p, SheetText::default(), None) {
        Ok(sc) => sc,
        Err(e) => panic!("{e}"),
    };
    println!("{}", explain(&sc.report, Format::Text));
    assert_machine_rules(&sc.patch);
    assert!(sc.report.loops_ok());
    let u = run(&p);
    let sr = run(&sc.patch);
    let r = run(&sc.report.realised_problem(&p));
    for ((label, d_su, peak), (_, d_sr, _)) in
        deviation(&sr, &u).into_iter().zip(deviation(&sr, &r))
    {
        let (_, d_ru, _) = deviation(&r, &u)
            .into_iter()
            .find(|x| x.0 == label)
            .unwrap();
        println!("{label}: |S−U| {d_su:.2e} |S−R| {d_sr:.2e} |R−U| {d_ru:.2e} peak {peak:.3}");
        let tol = 1e-6 * peak.max(1e-3);
        assert!(d_sr <= tol, "{label}: {d_sr:e}");
        assert!(d_su <= d_ru + tol, "{label}: {d_su:e}");
    }
    // the derived scales, by their formulas (R_s = 10, R_u = 1)
    let w = |id: &str| sc.report.elements.iter().find(|e| e.id == id).unwrap().w;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs().max(1.0);
    assert!(close(w("D"), 1.0 * 0.2 / (10.0 * 0.3)), "divider");
    assert!(close(w("R"), (0.3f64 / 10.0).sqrt()), "root");
    assert!(close(w("Q"), 0.1 * 0.1 * 10.0), "square");
    assert!(close(w("SR"), (0.2f64 / 10.0).sqrt()), "signed root");
    assert!(
        close(w("S"), 0.1) && close(w("L"), 0.1),
        "prescaled functions"
    );
    assert!(close(w("A"), 0.1), "abs");
    assert!(close(w("NLIM"), -0.2), "limiter of a negative scale");
    assert!(
        close(w("CMP"), 0.4),
        "contact: the larger of w(T) = 0.4 and w(D)"
    );
    // the sine's input is prescaled by k = R_s·w_X/R_u = 2: an amplifier
    let s_rep = sc.report.elements.iter().find(|e| e.id == "S").unwrap();
    assert_eq!(s_rep.signals[0].purpose, Purpose::Input);
    assert!(s_rep.signals[0].realised.amplifier.is_some());
}
