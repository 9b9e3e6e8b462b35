//! The imperfect machine: each imperfection does what its documentation
//! says, on a patch where its effect is analytic, and a run is reproducible
//! from its seed.

mod common;
use anacomp::compile::compile;
use anacomp::compile::imperfect::Imperfect;
use anacomp::exec::{run, EventKind, Record, RunPlan};
use anacomp::patch::io::parse;
use anacomp::patch::{Imperfections, Patch};
use common::{DRY_FRICTION, DRY_FRICTION_RUN};

fn patch(imperfections: &str, elements: &str, record: &str, run: &str) -> Patch {
    let text = format!(
        "(\n machine: (reference: 10.0, kind: Scaled, imperfections: {imperfections}),\n elements: {{ {elements} }},\n record: [{record}],\n run: ({run}),\n)\n"
    );
    parse(&text, None).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn go(p: &Patch) -> Record {
    let prog = compile(p).unwrap_or_else(|e| panic!("{e}"));
    let plan = RunPlan::from_patch(p, &prog).unwrap();
    run(&prog, &plan).unwrap_or_else(|e| panic!("{e}"))
}

/// Only one imperfection at a time: everything else zero.
fn only(field: &str, value: f64) -> String {
    let mut fields = [
        ("pot_resolution", 0.0),
        ("pot_loading", 0.0),
        ("offset", 0.0),
        ("noise", 0.0),
        ("drift", 0.0),
        ("capacitor_tolerance", 0.0),
        ("multiplier_error", 0.0),
        ("multiplier_nonlinearity", 0.0),
        ("function_error", 0.0),
        ("hysteresis", 0.0),
        ("comparator_delay", 0.0),
    ];
    for f in fields.iter_mut() {
        if f.0 == field {
            f.1 = value;
        }
    }
    let body: Vec<String> = fields.iter().map(|(k, v)| format!("{k}: {v:e}")).collect();
    format!("(seed: 11, {})", body.join(", "))
}

#[test]
fn offsets_add_to_amplifier_outputs_only() {
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),
               "N": Inverter(input: "S"),"#;
    let p = patch(
        &only("offset", 1e-3),
        e,
        r#"(label: "s", signal: "S"), (label: "n", signal: "N"), (label: "z", signal: "Z")"#,
        "method: Rk4(step: 0.1), duration: 0.1, record_interval: 0.1",
    );
    let r = go(&p);
    let prog = compile(&p).unwrap();
    let im = prog.imperfect().unwrap();
    let slot = |id: &str| prog.names().iter().position(|n| n == id).unwrap();
    let s = r.trace("s").unwrap().values[0];
    let n = r.trace("n").unwrap().values[0];
    // the summer of 0 V outputs its own offset; the inverter inverts it and
    // adds its own; the pot is passive
    assert_eq!(s, im.offset[slot("S")]);
    assert_eq!(n, -s + im.offset[slot("N")]);
    assert_eq!(r.trace("z").unwrap().values[0], 0.0);
    assert!(s.abs() > 1e-6 && s.abs() < 5e-3, "a 1 mV-rms draw: {s}");
}

#[test]
fn integrator_drift_is_a_ramp() {
    // an integrator fed 0 V drifts at its drift rate: out = offset + d·t
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "I": Integrator(inputs: [(from: "Z")]),"#;
    let p = patch(
        &only("drift", 1e-3),
        e,
        r#"(label: "i", signal: "I")"#,
        "method: Rk4(step: 0.01), duration: 10.0, record_interval: 1.0",
    );
    let r = go(&p);
    let d = compile(&p).unwrap().imperfect().unwrap().drift[0];
    for (t, v) in r.times.iter().zip(&r.trace("i").unwrap().values) {
        // RK4 integrates a constant exactly, to rounding
        assert!(
            (v - d * t).abs() < 1e-15 * (1.0 + t),
            "{t}: {v} vs {}",
            d * t
        );
    }
    assert!(d != 0.0);
}

#[test]
fn hysteresis_moves_the_switching_points() {
    // I ramps at 10 V/s from −5 V; a comparator on it switches at +h going
    // up (not at 0), which a ramp makes exact
    let h = 0.05;
    let e = r#""I": Integrator(inputs: [(from: "-REF", gain: 1)], ic: "P"),
               "P": Pot(input: "+REF", setting: 0.5),
               "C": Comparator(inputs: [(from: "I")], hi: "+REF", lo: "-REF"),"#;
    let run_s =
        "method: DormandPrince(rtol: 1e-12, atol: 1e-12), duration: 1.2, record_interval: 0.1";
    let p = patch(
        &only("hysteresis", h),
        e,
        r#"(label: "c", signal: "C")"#,
        run_s,
    );
    let r = go(&p);
    // I = −5 + 10·t: crosses 0 at 0.5 s, +h at 0.5 + h/10
    let sw: Vec<_> = r
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Switch)
        .collect();
    assert_eq!(sw.len(), 1, "{:?}", r.events);
    assert!((sw[0].t - (0.5 + h / 10.0)).abs() < 1e-9, "{}", sw[0].t);
    let ideal = patch("None", e, r#"(label: "c", signal: "C")"#, run_s);
    let r0 = go(&ideal);
    assert!((r0.events[0].t - 0.5).abs() < 1e-9);
}

#[test]
fn hysteresis_turns_a_sliding_mode_into_a_limit_cycle() {
    // dry friction with a hysteretic relay chatters with a finite amplitude,
    // as the real machine's comparators did, instead of sticking
    // the physics of patches/coulomb_oscillator.ron on a scaled 10 V
    // machine, x and v with maxima of 1 (10 V per unit)
    let (e, run_s) = (DRY_FRICTION, DRY_FRICTION_RUN);
    let ideal = go(&patch("None", e, r#"(label: "x", signal: "X")"#, run_s));
    let slides = ideal
        .events
        .iter()
        .filter(|e| e.kind == EventKind::SlideStart)
        .count();
    assert_eq!(
        slides, 1,
        "the ideal relay holds the stick: {:?}",
        ideal.events
    );
    let hyst = go(&patch(
        &only("hysteresis", 5e-3),
        e,
        r#"(label: "x", signal: "X")"#,
        run_s,
    ));
    let switches = hyst
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Switch)
        .count();
    assert!(
        switches > 20,
        "chatters at a finite rate: {switches} switches"
    );
    assert!(hyst.events.iter().all(|e| e.kind != EventKind::SlideStart));
}

#[test]
fn pots_are_set_to_the_resolution() {
    let e = r#""P": Pot(input: "+REF", setting: 0.1235),
               "S": Summer(inputs: [(from: "P")]),"#;
    let rec = r#"(label: "s", signal: "S")"#;
    let run_s = "method: Rk4(step: 0.1), duration: 0.1, record_interval: 0.1";
    let r = go(&patch(&only("pot_resolution", 1e-2), e, rec, run_s));
    // 0.1235 → 0.12 on a pot read to two decimals: −10 V · 0.12
    assert!((r.trace("s").unwrap().values[0] + 1.2).abs() < 1e-12);
}

#[test]
fn multiplier_error_is_a_gain_error_and_an_offset() {
    let e = r#""M": Multiplier(x: "+REF", y: "-REF"),"#;
    let rec = r#"(label: "m", signal: "M")"#;
    let run_s = "method: Rk4(step: 0.1), duration: 0.1, record_interval: 0.1";
    let p = patch(&only("multiplier_error", 2e-4), e, rec, run_s);
    let m = go(&p).trace("m").unwrap().values[0];
    let im: Imperfections = p.machine.imperfections.clone().unwrap();
    let (g, b) = Imperfect::multiplier(&im, "M", 10.0);
    // −(+10)(−10)/10 = +10 V, times (1 + g), plus b
    assert!((m - (10.0 * (1.0 + g) + b)).abs() < 1e-12, "{m}");
    assert!((m - 10.0).abs() < 1e-2 && m != 10.0);
}

#[test]
fn noise_has_its_rms_and_the_run_is_reproducible() {
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),"#;
    let rec = r#"(label: "s", signal: "S")"#;
    let run_s = "method: Rk4(step: 0.0005), duration: 20.0, record_interval: 0.0005";
    let p = patch(&only("noise", 1e-3), e, rec, run_s);
    let r = go(&p);
    let v = &r.trace("s").unwrap().values;
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    // a sum of 12 lines of power σ²/12 each: the mean square over a run is
    // σ² to within the lines' incomplete periods and cross terms, which 20 s
    // average to a few tenths of a percent (no line below band/48 = 2 Hz,
    // none closer than 4 Hz to the next); allow 3 %
    assert!((rms / 1e-3 - 1.0).abs() < 0.03, "{rms}");
    // the same seed gives the same run, bit for bit; another seed does not
    assert_eq!(go(&p), r);
    let other = patch(
        &only("noise", 1e-3).replace("seed: 11", "seed: 12"),
        e,
        rec,
        run_s,
    );
    assert_ne!(go(&other).trace("s").unwrap().values, *v);
}

#[test]
fn imperfections_need_a_scaled_patch_and_sane_values() {
    let text = "(\n machine: (reference: 1.0, kind: Unscaled, imperfections: (seed: 1, noise: -1.0)),\n elements: { \"S\": Summer(inputs: [(from: \"+REF\")]) },\n run: (method: Rk4(step: 0.1), duration: 1.0, record_interval: 0.1),\n)\n";
    let p = parse(text, None).unwrap();
    let problems =
        anacomp::patch::validate::validate(&p, Some((std::path::Path::new("x.ron"), text)));
    let msgs: Vec<String> = problems.iter().map(|d| d.to_string()).collect();
    assert!(
        msgs.iter().any(|m| m.contains("needs a scaled patch")),
        "{msgs:?}"
    );
    assert!(
        msgs.iter()
            .any(|m| m.contains("noise must not be negative")),
        "{msgs:?}"
    );
}

#[test]
fn the_lesson_of_scaling_badly_scaled_loses_fifty_times_the_accuracy() {
    use anacomp::scaling::lesson::lesson;
    let sheets = [
        std::path::Path::new("scaling/damped_oscillator.ron"),
        std::path::Path::new("scaling/damped_oscillator_badly.ron"),
    ];
    for seed in 1..4 {
        // the additive errors alone (offsets, noise, drift): the relative
        // ones (capacitors, multipliers, function generators) scale with
        // the signal, not with the maxima
        let additive = Imperfections {
            capacitor_tolerance: 0.0,
            multiplier_nonlinearity: 0.0,
            function_error: 0.0,
            ..Imperfections::eai680(seed)
        };
        let runs = lesson(&sheets, &additive).unwrap();
        let (good, bad) = (&runs[0], &runs[1]);
        assert!(good.worst_utilisation > 0.8 && bad.best_utilisation < 0.025);
        let (eg, eb) = (good.errors[0].2, bad.errors[0].2);
        // the same amplifiers make the same volts of error; the bad sheet's
        // 50x larger maxima turn each volt into 50x more metres. The pot
        // rounding and the nonlinearity of the relay-free loop are tiny, so
        // the ratio is 50 within a few percent
        assert!((eb / eg - 50.0).abs() < 5.0, "seed {seed}: {eg} vs {eb}");
        // and the well-scaled run keeps its accuracy: under 0.1 % of 1 m
        assert!(eg < 1e-3, "{eg}");
        // the whole machine: its relative errors add the same metres to both
        // sheets, so the ratio is below 50, the badly scaled run still much
        // the worse
        let runs = lesson(&sheets, &Imperfections::eai680(seed)).unwrap();
        let (fg, fb) = (runs[0].errors[0].2, runs[1].errors[0].2);
        assert!(
            fg >= eg * 0.5 && fb / fg > 10.0 && fb / fg < 55.0,
            "seed {seed}: {fg} vs {fb}"
        );
    }
}

/// The named machine's values, each pinned with its source (or, where no
/// published figure was found, the assumption; `docs/patch-format.md` gives
/// the reasons at length).
#[test]
fn the_eai680_defaults_are_pinned_with_their_sources() {
    let m = Imperfections::eai680(5);
    assert_eq!(m.seed, 5);
    // assumption: four decimals, a four-digit reading of the loaded wiper
    // (the pot-set readout of the EAI TR-20 Operator's Reference Manual)
    assert_eq!(m.pot_resolution, 1e-4);
    // the handbooks' procedure: pots are set under load (EAI TR-20
    // Operator's Reference Manual, "Attenuators"; Hitachi 505 manual §2.4)
    assert!(m.pot_set);
    // assumption: a 10 kΩ pot into a 100 kΩ gain-1 input (Pease, Electronic
    // Design 2003, part 4: 100 kΩ inputs, 10 to 50 kΩ pots)
    assert_eq!(m.pot_loading, 0.1);
    // no published figure: 1 mV rms offset, 10⁻⁴ of the reference, what
    // balancing against the DVM's last digit leaves
    assert_eq!(m.offset, 1e-3);
    // no published figure: 0.5 mV rms noise in a 100 Hz band (above the
    // copying circuit's 21 Hz in computer time)
    assert_eq!(m.noise, 5e-4);
    assert_eq!(m.noise_interval, 5e-3);
    // no published figure: 0.1 mV/s, 10⁻⁵ of the reference per second
    assert_eq!(m.drift, 1e-4);
    // no published figure: trimmed integrator networks, 10⁻⁴ (untrimmed
    // polystyrene: ±1 %, the PEAC notes on computing capacitors)
    assert_eq!(m.capacitor_tolerance, 1e-4);
    // no published figure: 0.02 % of full scale, half that square-law
    assert_eq!(m.multiplier_error, 2e-4);
    assert_eq!(m.multiplier_nonlinearity, 1e-4);
    // no published figure: 0.1 % of full scale, a DFG trimmed segment by
    // segment (EAI 580 Reference Handbook §8.4.3.10)
    assert_eq!(m.function_error, 1e-3);
    // no published figure: 5 mV, a few times the noise
    assert_eq!(m.hysteresis, 5e-3);
    assert_eq!(m.comparator_delay, 1e-6);
}

#[test]
fn the_named_machine_reads_in_all_its_forms() {
    let e = r#""S": Summer(inputs: [(from: "+REF")]),"#;
    let run_s = "method: Rk4(step: 0.1), duration: 0.1, record_interval: 0.1";
    let im = |text: &str| patch(text, e, "", run_s).machine.imperfections.unwrap();
    assert_eq!(im("Eai680"), Imperfections::eai680(0));
    assert_eq!(im("Eai680()"), Imperfections::eai680(0));
    assert_eq!(im("Eai680(seed: 3)"), Imperfections::eai680(3));
    assert_eq!(im("(seed: 3)"), Imperfections::eai680(3));
    assert_eq!(
        im("Eai680(seed: 3, noise: 1e-3, pot_set: false)"),
        Imperfections {
            noise: 1e-3,
            pot_set: false,
            ..Imperfections::eai680(3)
        }
    );
    // an unknown field is a parse error at its position; so is an unknown
    // machine name (ron drops a struct's name, the text has it)
    let bad = "(\n machine: (reference: 10.0, kind: Scaled, imperfections: Eai680(nosie: 1.0)),\n elements: { \"S\": Summer(inputs: [(from: \"+REF\")]) },\n run: (method: Rk4(step: 0.1), duration: 1.0, record_interval: 0.1),\n)\n";
    let err = anacomp::patch::validate::check(bad, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nosie") && err.contains("2:"), "{err}");
    for name in ["Eai860", "Eai860(seed: 1)"] {
        let text = bad.replace("Eai680(nosie: 1.0)", name);
        let err = anacomp::patch::validate::check(&text, None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("unknown machine `Eai860`") && err.contains("Eai680"),
            "{err}"
        );
    }
    // every entry point that reads patch text reports the unknown name at
    // its position (line 2, the value's column), not only `check`: the
    // parser (serve's), the loader (run's) and the editor
    let text = bad.replace("Eai680(nosie: 1.0)", "Eai860(seed: 1)");
    let col = text.lines().nth(1).unwrap().find("Eai860").unwrap() + 1;
    let at = format!("bad.ron:2:{col}: field `machine.imperfections`: unknown machine `Eai860`");
    let file = std::path::Path::new("bad.ron");
    let err = anacomp::patch::io::parse(&text, Some(file))
        .unwrap_err()
        .to_string();
    assert!(err.starts_with(&at), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ron");
    std::fs::write(&path, &text).unwrap();
    let err = anacomp::patch::io::load(&path).unwrap_err().to_string();
    assert!(
        err.contains(&at) && err.contains(&*path.to_string_lossy()),
        "{err}"
    );
    let edit = anacomp::patch::edit::Edit::Set {
        id: "S".into(),
        field: "note".into(),
        value: "\"x\"".into(),
    };
    let err = anacomp::patch::edit::apply(&text, Some(file), &[edit])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown machine `Eai860`") && err.contains("bad.ron:"),
        "{err}"
    );
    // and the machine writes back as its fields, which read as the same
    let p = patch("Eai680(seed: 9)", e, "", run_s);
    let text = anacomp::patch::io::to_text(&p).unwrap();
    assert_eq!(parse(&text, None).unwrap(), p);
}

/// The voltage at the wiper of a pot of resistance 1 set to `k` between
/// `v` and ground, a load of resistance `load` from the wiper to ground:
/// the divider solved as a circuit (the lower arm in parallel with the
/// load, in series with the upper arm), not the model's closed form.
fn loaded_wiper(v: f64, k: f64, load: f64) -> f64 {
    let lower = k * load / (k + load);
    v * lower / (lower + (1.0 - k))
}

#[test]
fn an_unset_pot_is_pulled_down_by_its_load() {
    // pot_loading 1: a gain-1 input's resistance is the pot's own, a
    // gain-g input's 1/g of it. H is set to 0.6180 into one gain-1 input:
    // Pease's "63 %" for half gain, the dial's 4 decimals of (√5 − 1)/2, at
    // which an equally loaded pot gives half the reference (k/(1 + k(1 − k))
    // = ½ is k² + k − 1 = 0), so its summer reads −5 V but for the setting's
    // rounding: 3.4·10⁻⁵ off the root, times the slope (1 + k²)/(1 + k − k²)²
    // ≈ 0.90 and 10 V, is 3·10⁻⁴ V, inside the 10⁻³ V allowed
    let e = r#""P": Pot(input: "+REF", setting: 0.618),
               "S": Summer(inputs: [(from: "P")]),
               "T": Summer(inputs: [(from: "P", gain: 10.0)]),
               "Q": Pot(input: "+REF", setting: 0.618),
               "U": Summer(inputs: [(from: "Q", gain: 10.0)]),
               "H": Pot(input: "+REF", setting: 0.6180),
               "V": Summer(inputs: [(from: "H")]),"#;
    let rec = r#"(label: "s", signal: "S"), (label: "u", signal: "U"), (label: "v", signal: "V")"#;
    let run_s = "method: Rk4(step: 0.1), duration: 0.1, record_interval: 0.1";
    let base = only("pot_loading", 1.0);
    let unset = base.replace("seed: 11,", "seed: 11, pot_set: false,");
    let r = go(&patch(&unset, e, rec, run_s));
    let at = |label: &str| r.trace(label).unwrap().values[0];
    // 1e-12 V: a few roundings of 10 V values in the divider and the summer
    assert!((at("v") + loaded_wiper(10.0, 0.618, 1.0)).abs() < 1e-12);
    assert!((at("v") + 5.0).abs() < 1e-3, "{}", at("v"));
    // P feeds a gain-1 and a gain-10 input: loads 1 and 1/10 in parallel;
    // Q feeds one gain-10 input: a load of 1/10
    let p_load = 1.0 / (1.0 + 10.0);
    assert!((at("s") + loaded_wiper(10.0, 0.618, p_load)).abs() < 1e-12);
    assert!((at("u") + 10.0 * loaded_wiper(10.0, 0.618, 0.1)).abs() < 1e-12);
    // the load pulls the wiper down: below the dial's 6.18 V, and more for
    // P's heavier load than Q's
    assert!(-at("s") < 6.18 && -at("s") < -at("u") / 10.0);
    // set under load (the default) the output is the dial's
    let r = go(&patch(&base, e, rec, run_s));
    assert!((r.trace("s").unwrap().values[0] + 6.18).abs() < 1e-12);
    assert!((r.trace("v").unwrap().values[0] + 6.18).abs() < 1e-12);
}

#[test]
fn capacitor_function_and_multiplier_errors_do_what_they_say() {
    let e = r#""I": Integrator(inputs: [(from: "-REF")]),
               "F": Function(function: Square, input: "+REF"),
               "M": Multiplier(x: "+REF", y: "-REF"),"#;
    let rec = r#"(label: "i", signal: "I"), (label: "f", signal: "F"), (label: "m", signal: "M")"#;
    let run_s = "method: Rk4(step: 0.01), duration: 1.0, record_interval: 1.0";
    let fields = only("capacitor_tolerance", 1e-3)
        .replace("function_error: 0e0", "function_error: 1e-3")
        .replace(
            "multiplier_nonlinearity: 0e0",
            "multiplier_nonlinearity: 1e-3",
        );
    let p = patch(&fields, e, rec, run_s);
    let r = go(&p);
    let prog = compile(&p).unwrap();
    let imp = prog.imperfect().unwrap();
    let im = p.machine.imperfections.clone().unwrap();
    // I integrates +10 V/s times (1 + ε): a ramp RK4 integrates exactly
    let g = imp.gain[0];
    assert!((g - 1.0).abs() > 1e-6 && (g - 1.0).abs() < 5e-3, "{g}");
    let i = *r.trace("i").unwrap().values.last().unwrap();
    assert!((i - 10.0 * g).abs() < 1e-12, "{i} vs {}", 10.0 * g);
    // F = ref·(1)² with its gain error and offset
    let (fg, fb) = Imperfect::function(&im, "F", 10.0);
    let f = r.trace("f").unwrap().values[0];
    assert!((f - (10.0 * (1.0 + fg) + fb)).abs() < 1e-12, "{f}");
    // M = −(+10)(−10)/10 plus c·(10² + 10²)/10
    let c = Imperfect::multiplier_curve(&im, "M");
    let m = r.trace("m").unwrap().values[0];
    assert!((m - (10.0 + 20.0 * c)).abs() < 1e-12 && c != 0.0, "{m}");
}

/// The bundled copying patch on the ideal machine and on the named one
/// (seed 0), at the bundled method and tolerances (Dormand–Prince 8(5,3),
/// rtol 1e-8), and the named one at `rtol`, `atol` if given.
fn copying_ideal_and_named(tolerances: Option<(f64, f64)>) -> (Patch, Patch) {
    let text = std::fs::read_to_string("patches/copying_scaled.ron").unwrap();
    assert!(text.contains("method: Dop853("));
    let ideal = parse(&text, None).unwrap();
    let named = text.replacen(
        "time_scale: 10.0,\n    ),",
        "time_scale: 10.0,\n        imperfections: Eai680,\n    ),",
        1,
    );
    assert_ne!(named, text);
    let mut named = parse(&named, None).unwrap();
    assert!(named.machine.imperfections.is_some());
    if let (Some((r, a)), anacomp::patch::Method::Dop853 { rtol, atol, .. }) =
        (tolerances, &mut named.run.method)
    {
        (*rtol, *atol) = (r, a);
    }
    (ideal, named)
}

/// The copying run of the thesis on the named machine and on seeds 1 to 7
/// of it: the noise, drift and offsets cost the adaptive stepper no more
/// than twice the ideal run's steps and rejected steps (issue 11's target;
/// the piecewise-linear noise took 3.5 and 32 times), under the bundled
/// method. Without the step control's memory of the noise
/// (`exec/stepper/adaptive.rs`) seed 0 took 109 times the ideal's rejected
/// steps (5 885 against 54); with the memory but each state's error weighed
/// against its momentary magnitude, seed 3 took 2.25 times its steps and
/// 2.67 times its rejected steps (36 496 and 144), its THD swung through
/// zero by the noise (`docs/executor.md`, "The step control under noise").
#[test]
fn the_imperfect_copying_run_costs_at_most_twice_the_steps_on_every_seed() {
    let (ideal, named) = copying_ideal_and_named(None);
    let a = go(&ideal).stats;
    for seed in 0..8 {
        let mut p = named.clone();
        p.machine.imperfections = Some(Imperfections::eai680(seed));
        let b = go(&p).stats;
        assert!(b.steps <= 2 * a.steps, "seed {seed}: {b:?} vs {a:?}");
        assert!(b.rejected <= 2 * a.rejected, "seed {seed}: {b:?} vs {a:?}");
    }
}

/// The named machine's run at the bundled tolerances is as accurate as the
/// ideal machine's: `z` against the same machine (the same noise, the same
/// draws) at rtol 1e-12. The ideal run is within 4.9e-11 in of its own
/// rtol-1e-12 run (docs/speed.md); the named one must be no farther from
/// its own (measured: 5.2e-12 in; 8.1e-13 when its weights followed THD
/// through zero and its steps were shorter), so the memory that keeps its
/// step from the noise's crests and the weights that keep a state's scale
/// through zero cost no accuracy beyond the tolerance's.
#[test]
fn the_named_copying_run_is_accurate_at_the_bundled_tolerances() {
    let (_, named) = copying_ideal_and_named(None);
    let (_, fine) = copying_ideal_and_named(Some((1e-12, 1e-15)));
    let (r, f) = (go(&named), go(&fine));
    let z = |r: &Record| r.trace("z").unwrap().problem_values().collect::<Vec<f64>>();
    let (zr, zf) = (z(&r), z(&f));
    assert_eq!(zr.len(), zf.len());
    let worst = zr
        .iter()
        .zip(&zf)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst < 4.9e-11, "{worst:e} in");
}

#[test]
fn a_noisy_relay_without_hysteresis_runs_to_the_end() {
    // the dry-friction oscillator of the hysteresis test, its relay with no
    // hysteresis and 1 mV of noise on every amplifier: the crossings the
    // noise makes are settled by the sum's whole rate (the noise's with the
    // flow's), the stick is held in its slide, and the run ends
    let (e, run_s) = (DRY_FRICTION, DRY_FRICTION_RUN);
    let r = go(&patch(
        &only("noise", 1e-3),
        e,
        r#"(label: "x", signal: "X")"#,
        run_s,
    ));
    assert!((r.times.last().unwrap() - 15.0).abs() < 1e-9);
    let c = r.chatter.iter().find(|c| c.element == "C").unwrap();
    assert!(c.switches >= 1, "{c:?}");
}

/// A comparator with hysteresis h = 0.5 mV on `seen`, whose only signal is
/// noise (σ = 1 mV, lines to 100 Hz): the relay goes high when the noise
/// passes +h, low when it passes −h. The reference count: the pure noise
/// function sampled every 10 µs (a hundredth of the fastest line's period)
/// with the same hysteresis; the run must switch as often, to a switch or
/// two missed between samples.
fn relay_follows_the_noise(elements: &str, seen: &str) {
    let (h, sigma, duration) = (5e-4, 1e-3, 10.0);
    let fields = only("noise", sigma).replace("hysteresis: 0e0", &format!("hysteresis: {h:e}"));
    let run_s = format!(
        "method: DormandPrince(rtol: 1e-9, atol: 1e-12), duration: {duration}, record_interval: 0.001"
    );
    let e = format!(
        r#"{elements} "C": Comparator(inputs: [(from: "{seen}")], hi: "+REF", lo: "-REF"),"#
    );
    let p = patch(&fields, &e, r#"(label: "c", signal: "C")"#, &run_s);
    let r = go(&p);
    let prog = compile(&p).unwrap();
    let imp = prog.imperfect().unwrap();
    let s_slot = prog.names().iter().position(|n| n == "S").unwrap() as u32;
    let mut high = imp.noise_at(s_slot, 0.0) > 0.0;
    let mut count = 0u64;
    let n = (duration / 1e-5) as usize;
    for j in 1..=n {
        let s = imp.noise_at(s_slot, j as f64 * 1e-5);
        if (high && s < -h) || (!high && s > h) {
            high = !high;
            count += 1;
        }
    }
    let c = r.chatter.iter().find(|c| c.element == "C").unwrap();
    assert!(count > 100, "the noise crosses its band often: {count}");
    assert!(
        c.switches.abs_diff(count) <= 2,
        "{} switches, the sampled noise {count}",
        c.switches
    );
    // between two switches the noise must cross the whole band 2h: the
    // switching is bursty at the noise's own time scale, not Zeno
    assert!(c.shortest > 1e-5, "{c:?}");
}

#[test]
fn a_hysteretic_relay_on_noise_switches_as_the_noise_crosses_its_band() {
    // the comparator on a summer of 0 V: its input's own noise
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),"#;
    relay_follows_the_noise(e, "S");
}

#[test]
fn a_relay_behind_a_pot_sees_the_noise_from_upstream() {
    // the same noise reaching the comparator through a pot set to 1, a
    // passive element with no noise of its own: the in-step guard bound
    // once counted only the comparator's own noisy inputs (none here), so
    // it looked only at the steps' ends and missed the crossings the noise
    // made and undid inside a step (781 switches against the sampled 791)
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),
               "P": Pot(input: "S", setting: 1.0),"#;
    relay_follows_the_noise(e, "P");
}

/// A function generator whose input is only noise (σ = 1 mV, lines to
/// 100 Hz) hovering at its breakpoint at 0 V: it must change segment at
/// every crossing the noise makes, as a relay does. The reference count:
/// the noise's sign changes sampled every 10 µs. Before the in-step bound
/// covered the other switches' guards (their input's distance to an edge),
/// only the step's ends were compared and a crossing and its return inside
/// one step were missed: on seed 1 of the copying run two breakpoints of
/// `X` 1.5 ms apart, and `z` 2.3e-7 in from the same machine at rtol 1e-12.
#[test]
fn a_function_generator_on_noise_changes_segment_at_every_crossing() {
    let duration = 10.0;
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),
               "F": Dfg(input: "S", points: [(-10.0, -5.0), (0.0, 0.0), (10.0, 5.0)]),"#;
    let run_s = format!(
        "method: DormandPrince(rtol: 1e-9, atol: 1e-12), duration: {duration}, record_interval: 0.001"
    );
    let p = patch(
        &only("noise", 1e-3),
        e,
        r#"(label: "f", signal: "F")"#,
        &run_s,
    );
    let r = go(&p);
    let prog = compile(&p).unwrap();
    let imp = prog.imperfect().unwrap();
    let s_slot = prog.names().iter().position(|n| n == "S").unwrap() as u32;
    let mut above = imp.noise_at(s_slot, 0.0) >= 0.0;
    let mut count = 0u64;
    for j in 1..=(duration / 1e-5) as usize {
        let now = imp.noise_at(s_slot, j as f64 * 1e-5) >= 0.0;
        count += u64::from(now != above);
        above = now;
    }
    let seen = r
        .events
        .iter()
        .filter(|e| e.element == "F" && e.kind == EventKind::Breakpoint)
        .count() as u64;
    assert!(count > 100, "the noise crosses zero often: {count}");
    assert!(
        seen.abs_diff(count) <= 2,
        "{seen} breakpoint crossings, the sampled noise {count}"
    );
}

#[test]
fn the_noise_bound_follows_the_noise_through_pots_summers_and_integrators() {
    // the bound on each line of the noise, per slot: a summer's own line
    // amplitude a = σ·√(2/K), times the spline's gain λₖ (the bound on a
    // line's spline, `Imperfect::knot_factor`: 1 < λₖ < 1.17); a pot at
    // 0.5 behind it half of that; a summer of gain 10 on the pot its own a
    // plus 10·a/2; an integrator (capacitor exact) of the summer its own a
    // plus a/ωₖ, the integral's amplitude
    let e = r#""Z": Pot(input: "+REF", setting: 0.0),
               "S": Summer(inputs: [(from: "Z")]),
               "P": Pot(input: "S", setting: 0.5),
               "T": Summer(inputs: [(from: "P", gain: 10.0)]),
               "I": Integrator(inputs: [(from: "S")]),"#;
    let p = patch(
        &only("noise", 1e-3),
        e,
        r#"(label: "i", signal: "I")"#,
        DRY_FRICTION_RUN,
    );
    let prog = compile(&p).unwrap();
    let im = prog.imperfect().unwrap();
    let rho = anacomp::compile::imperfect::line_bounds(&prog, im);
    let slot = |n: &str| prog.names().iter().position(|m| m == n).unwrap();
    // a few roundings of sums of two terms
    let close = |x: f64, y: f64| (x - y).abs() <= 4.0 * f64::EPSILON * y;
    for (k, (w, f)) in im.omega.iter().zip(im.knot_factor()).enumerate() {
        assert!(f > 1.0 && f < 1.17);
        let a = im.line_amplitude() * f;
        assert!(close(rho[slot("S")][k], a));
        assert!(close(rho[slot("P")][k], 0.5 * a));
        assert!(close(rho[slot("T")][k], 6.0 * a));
        assert!(close(rho[slot("I")][k], a + a / w));
    }
}

/// Seed 2's dry-friction relay `SGN` switches in pairs inside one step where
/// ż's own motion grazes its stick (the first pair at 43.6 ms, 0.18 ms
/// apart, inside a 1.5 ms step): at the bundled tolerances the run sees
/// every switch its rtol-1e-12 run sees (2 491; 2 487 and `z` 5.9e-6 in
/// off before the look at a grazing guard, `exec/events.rs`), and `z` is
/// then as close to that run (measured 5.7e-12 in) as seed 0's is to its
/// own, within the ideal run's distance from its own fine run (4.9e-11 in).
#[test]
fn seed_2_sees_the_switch_pairs_its_fine_run_sees() {
    let seed2 = |p: &mut Patch| p.machine.imperfections = Some(Imperfections::eai680(2));
    let (_, mut named) = copying_ideal_and_named(None);
    let (_, mut fine) = copying_ideal_and_named(Some((1e-12, 1e-15)));
    seed2(&mut named);
    seed2(&mut fine);
    let (r, f) = (go(&named), go(&fine));
    assert_eq!(r.stats.events, f.stats.events);
    let z = |r: &Record| r.trace("z").unwrap().problem_values().collect::<Vec<f64>>();
    let worst = z(&r)
        .iter()
        .zip(&z(&f))
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst < 4.9e-11, "{worst:e} in");
}
