//! No input makes parsing, validation, the span map or editing panic; the
//! span map agrees with ron on what it parsed; canonical text round-trips.

use anacomp::patch::edit::{apply, Edit};
use anacomp::patch::io::{parse, to_text};
use anacomp::patch::spans::{SourceMap, Value};
use anacomp::patch::validate::{check, validate, warnings};
use anacomp::patch::{
    Element, Elements, FixedFunction, Input, Machine, MachineModel, Method, Mode, ModeChange,
    Patch, PatchKind, Repetitive, RunSettings, Trace, XyPlot,
};
use proptest::prelude::*;
use std::path::Path;

const VALID: &str = r##"// a valid patch to mutate
#![enable(implicit_some)]
(
    title: "Van der Pol",
    notes: r#"x'' − μ(1 − x²)x' + x = 0, "μ" = 1"#,
    machine: (reference: 10.0, kind: Scaled, model: Ideal),
    elements: {
        "I1": Integrator(
            inputs: [(from: "S1", gain: 10), (from: "-REF")],
            ic: "+REF", /* x'(0) */
        ),
        "I2": Integrator(inputs: [(from: "I1")], note: "x"),
        "M1": Multiplier(x: "I2", y: "I2"),
        "P1": Pot(input: "M1", setting: 0.1000),
        "S1": Summer(inputs: [(from: "P1"), (from: "I2", gain: 1.0)]),
        "C1": Comparator(inputs: [(from: "I2")], hi: "+REF", lo: "-REF"),
        "F1": Dfg(input: "I2", points: [(-10.0, 0.0), (0.0, 1.0), (10.0, 5.0)]),
        "L1": Limiter(input: "S1", lo: -5.0, hi: 5.0),
        "H1": HighGain(inputs: [(from: "I1"), (from: "M2")], guess: 1.0),
        "M2": Multiplier(x: "H1", y: "H1"),
    },
    record: [(label: "x", signal: "I2", unit: "m", factor: 0.1)],
    xy: [(x: "x", y: "x")],
    run: (method: Rk4(step: 0.001), duration: 10.0, record_interval: 0.01,
          schedule: [(at: 1.0, mode: Hold)], repetitive: Some((period: 1.0, count: 2))),
)
"##;

const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "::",
    "\"",
    "'",
    "\\",
    "r#\"",
    "\"#",
    "r#",
    "b\"",
    "//",
    "/*",
    "*/",
    "#![enable(implicit_some)]",
    "#",
    "!",
    "\n",
    " ",
    "\r\n",
    "NaN",
    "inf",
    "-inf",
    "1e400",
    "-",
    "+",
    ".",
    "0",
    "10",
    "0.5",
    "Some(",
    "None",
    "\"I1\"",
    "\"+REF\"",
    "Pot",
    "Integrator(",
    "inputs",
    "from",
    "gain",
    "setting",
    "ζ",
    "\u{2028}",
    "\\u{",
    "\\x",
    "'\\",
    "\0",
];

/// Every span of a value lies in the text, on character boundaries, and
/// knows its line and column.
fn check_spans(map: &SourceMap, text: &str, v: &Value, depth: usize) {
    let s = v.span;
    assert!(
        s.start <= s.end && s.end <= text.len(),
        "{s:?} in {}",
        text.len()
    );
    assert!(text.is_char_boundary(s.start) && text.is_char_boundary(s.end));
    assert_eq!(map.pos(s.start), s.pos);
    assert_eq!(map.offset(s.pos), Some(s.start));
    assert!(depth < 200);
    if let Some(c) = v.container() {
        assert!(c.open >= s.start && c.close.is_none_or(|cl| cl < s.end));
        for it in &c.items {
            assert!(it.span.start >= s.start && it.span.end <= s.end);
            if let Some(k) = &it.key {
                check_spans(map, text, k, depth + 1);
            }
            check_spans(map, text, &it.value, depth + 1);
            if let Some(k) = it.comma {
                assert_eq!(text.as_bytes().get(k), Some(&b','));
            }
        }
    }
}

/// Run everything on a text; only a panic fails.
fn exercise(text: &str) {
    let map = SourceMap::new(text);
    if let Some(root) = map.root() {
        check_spans(&map, text, root, 0);
    }
    for e in map.errors() {
        assert!(e.at <= text.len());
    }
    for path in [
        "",
        "machine.kind",
        "run.method.step",
        "record[0].signal",
        "run.repetitive.period",
        "elements",
        "a..b",
        "[",
        "x[99999999999999999999]",
        ".",
    ] {
        let _ = map.get(path);
    }
    let _ = map.pos(text.len() + 7);
    for b in [
        0,
        text.len() / 3,
        text.len() / 2,
        text.len(),
        text.len() + 1,
    ] {
        let _ = map.path_at(b);
    }
    for (line, col) in [
        (0, 0),
        (1, 0),
        (1, 1),
        (2, 5),
        (usize::MAX, usize::MAX),
        (1, usize::MAX),
    ] {
        let _ = map.offset(anacomp::patch::Pos { line, col });
    }
    let ids: Vec<String> = map
        .elements()
        .map(|c| {
            c.items
                .iter()
                .filter_map(|it| it.key.as_ref()?.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    for id in ids.iter().take(12) {
        for n in 0..2 {
            let _ = map.element_key(id, n);
            for f in [
                "setting",
                "inputs[1].gain",
                "inputs[0].from",
                "points[2]",
                "points[1].0",
                "ic",
            ] {
                let _ = map.element_field_span(id, n, f);
            }
        }
    }
    let file = Path::new("fuzz.ron");
    if let Ok(p) = parse(text, Some(file)) {
        let _ = validate(&p, Some((file, text)));
        let _ = warnings(&p, Some((file, text)));
        let _ = validate(&p, None);
    }
    let _ = check(text, Some(file));
    let some_id = ids.first().cloned().unwrap_or_else(|| "I1".to_string());
    for e in [
        Edit::Set {
            id: some_id.clone(),
            field: "setting".into(),
            value: "0.5".into(),
        },
        Edit::Set {
            id: some_id.clone(),
            field: "inputs[0].gain".into(),
            value: "10".into(),
        },
        Edit::Set {
            id: some_id.clone(),
            field: "ic".into(),
            value: "I2".into(),
        },
        Edit::Set {
            id: some_id.clone(),
            field: "points[1]".into(),
            value: "(0.0, 1.0)".into(),
        },
        Edit::Connect {
            id: some_id.clone(),
            from: "I2".into(),
            gain: 1.0,
        },
        Edit::Disconnect {
            id: some_id.clone(),
            from: "I2".into(),
        },
        Edit::Add {
            id: "NEW".into(),
            element: "Inverter(input: \"+REF\")".into(),
        },
        Edit::Remove { id: some_id },
    ] {
        let _ = apply(text, Some(file), &[e]);
    }
}

fn mutate(base: &str, ops: &[(u8, usize, usize, u8)]) -> String {
    let mut bytes = base.as_bytes().to_vec();
    for &(op, at, len, x) in ops {
        let at = if bytes.is_empty() {
            0
        } else {
            at % (bytes.len() + 1)
        };
        match op % 3 {
            0 => {
                if let Some(b) = bytes.get_mut(at) {
                    *b ^= x.max(1);
                }
            }
            1 => {
                let end = (at + len % 8).min(bytes.len());
                bytes.drain(at..end);
            }
            _ => {
                let tok = TOKENS[x as usize % TOKENS.len()];
                bytes.splice(at..at, tok.bytes());
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

// ---- generated patches ----------------------------------------------------

fn ids() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(vec!["I1", "I2", "S1", "P1", "A1", "M1", "C1", "H1"]),
        1 => prop::sample::select(vec!["+REF", "-REF", "", "nowhere", "a.b"]),
    ]
    .prop_map(str::to_string)
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof!["[a-z0-9 ]{0,8}", "\\PC{0,8}", "[\"\\\\#r\n\t\r'ζ→ ]{0,8}",]
}

fn number(finite: bool) -> BoxedStrategy<f64> {
    let finite_numbers = prop_oneof![
        Just(0.0),
        Just(1.0),
        Just(10.0),
        Just(-1.0),
        (0..=10_000u32).prop_map(|k| f64::from(k) / 1e4),
        -100.0..100.0f64,
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ];
    if finite {
        finite_numbers.boxed()
    } else {
        prop_oneof![
            8 => finite_numbers,
            1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
        ]
        .boxed()
    }
}

fn input(finite: bool) -> impl Strategy<Value = Input> {
    (ids(), number(finite), prop::option::of(text())).prop_map(|(from, gain, note)| Input {
        from,
        gain,
        note,
    })
}

fn element(finite: bool) -> impl Strategy<Value = Element> {
    let n = move || number(finite);
    let inputs = move || prop::collection::vec(input(finite), 0..4);
    let note = || prop::option::of(text());
    prop_oneof![
        (inputs(), prop::option::of(ids()), note())
            .prop_map(|(inputs, ic, note)| Element::Integrator { inputs, ic, note }),
        (inputs(), note()).prop_map(|(inputs, note)| Element::Summer { inputs, note }),
        (ids(), note()).prop_map(|(input, note)| Element::Inverter { input, note }),
        (ids(), n(), note()).prop_map(|(input, setting, note)| Element::Pot {
            input,
            setting,
            note
        }),
        (ids(), n(), note()).prop_map(|(input, gain, note)| Element::Gain { input, gain, note }),
        (ids(), ids(), note()).prop_map(|(x, y, note)| Element::Multiplier { x, y, note }),
        (ids(), ids(), note()).prop_map(|(num, den, note)| Element::Divider { num, den, note }),
        (ids(), note()).prop_map(|(input, note)| Element::Root { input, note }),
        (inputs(), ids(), ids(), note()).prop_map(|(inputs, hi, lo, note)| {
            Element::Comparator {
                inputs,
                hi,
                lo,
                note,
            }
        }),
        (ids(), prop::collection::vec((n(), n()), 0..13), note()).prop_map(
            |(input, points, note)| Element::Dfg {
                input,
                points,
                note
            }
        ),
        (
            prop::sample::select(vec![
                FixedFunction::Square,
                FixedFunction::Sqrt,
                FixedFunction::Sin,
                FixedFunction::Cos,
                FixedFunction::Log,
                FixedFunction::Abs,
            ]),
            ids(),
            note()
        )
            .prop_map(|(function, input, note)| Element::Function {
                function,
                input,
                note
            }),
        (ids(), n(), n(), note()).prop_map(|(input, lo, hi, note)| Element::Limiter {
            input,
            lo,
            hi,
            note
        }),
        (ids(), n(), n(), note()).prop_map(|(input, lo, hi, note)| Element::DeadZone {
            input,
            lo,
            hi,
            note
        }),
        (inputs(), n(), note()).prop_map(|(inputs, guess, note)| Element::HighGain {
            inputs,
            guess,
            note
        }),
    ]
}

fn patch(finite: bool) -> impl Strategy<Value = Patch> {
    let n = move || number(finite);
    let machine = (
        n(),
        prop::bool::ANY,
        prop::bool::ANY,
        prop_oneof![Just(1.0), n()],
    )
        .prop_map(|(reference, scaled, real, time_scale)| Machine {
            reference,
            kind: if scaled {
                PatchKind::Scaled
            } else {
                PatchKind::Unscaled
            },
            model: if real {
                MachineModel::Realistic
            } else {
                MachineModel::Ideal
            },
            time_scale,
            imperfections: None,
        });
    let method = prop_oneof![
        n().prop_map(|step| Method::Rk4 { step }),
        (n(), n(), prop::option::of(n())).prop_map(|(rtol, atol, max_step)| {
            Method::DormandPrince {
                rtol,
                atol,
                max_step,
                beta: 0.0,
            }
        }),
    ];
    let mode = prop::sample::select(vec![Mode::Ic, Mode::Op, Mode::Hold]);
    let run = (
        method,
        n(),
        n(),
        prop::collection::vec(
            (n(), mode).prop_map(|(at, mode)| ModeChange { at, mode }),
            0..3,
        ),
        prop::option::of((n(), 0..4u32).prop_map(|(period, count)| Repetitive { period, count })),
    )
        .prop_map(
            |(method, duration, record_interval, schedule, repetitive)| RunSettings {
                method,
                duration,
                record_interval,
                schedule,
                repetitive,
                max_steps: None,
                exact_linear: false,
            },
        );
    let trace = (text(), ids(), text(), n()).prop_map(|(label, signal, unit, factor)| Trace {
        label,
        signal,
        unit,
        factor,
    });
    (
        text(),
        text(),
        machine,
        prop::collection::vec((ids(), element(finite)), 0..8),
        prop::collection::vec(trace, 0..3),
        prop::collection::vec((text(), text()).prop_map(|(x, y)| XyPlot { x, y }), 0..2),
        run,
    )
        .prop_map(|(title, notes, machine, els, record, xy, run)| Patch {
            title,
            notes,
            machine,
            elements: Elements(els),
            record,
            xy,
            run,
        })
}

/// Cases per property: `default`, or `ANACOMP_FUZZ_CASES` for a deeper run
/// (`ANACOMP_FUZZ_CASES=100000 cargo test --test fuzz`).
fn cases(default: u32) -> u32 {
    std::env::var("ANACOMP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The string a span of canonical text holds, read back by ron.
fn ron_string_at(text: &str, v: &Value) -> Option<String> {
    let s = text.get(v.span.start..v.span.end)?;
    ron::from_str::<String>(s).ok()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(500), ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_do_not_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        exercise(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_strings_do_not_panic(s in "\\PC{0,120}") {
        exercise(&s);
    }

    #[test]
    fn token_soup_does_not_panic(toks in prop::collection::vec(0..TOKENS.len(), 0..60)) {
        let s: String = toks.iter().map(|&i| TOKENS[i]).collect();
        exercise(&s);
    }

    #[test]
    fn random_edits_do_not_panic(
        id in prop::sample::select(vec!["I1", "I2", "P1", "S1", "F1", "L1", "H1", "+REF", "", "nope"]),
        field in prop_oneof!["[a-z_]{0,8}(\\[[0-9]{1,2}\\])?(\\.[a-z0-9]{0,5})?", "\\PC{0,10}"],
        value in prop_oneof!["\\PC{0,12}", "[-0-9.e]{1,6}", "\\([-0-9., ]{0,10}\\)"],
        toks in prop::collection::vec(0..TOKENS.len(), 0..6),
        gain in number(false),
    ) {
        let element: String = toks.iter().map(|&i| TOKENS[i]).collect();
        let edits = [
            Edit::Set { id: id.into(), field: field.clone(), value: value.clone() },
            Edit::Connect { id: id.into(), from: value.clone(), gain },
            Edit::Disconnect { id: id.into(), from: value.clone() },
            Edit::Add { id: value.clone(), element: element.clone() },
            Edit::Add { id: value.clone(), element: format!("Pot(input: \"I1\", setting: {value})") },
            Edit::Remove { id: value.clone() },
            Edit::Remove { id: id.into() },
        ];
        for e in &edits {
            let _ = apply(VALID, None, std::slice::from_ref(e));
        }
        let _ = apply(VALID, None, &edits);
        let _ = anacomp::patch::edit::parse_assignment(&format!("{id}.{field}={value}"));
    }

    #[test]
    fn mutated_patches_do_not_panic(
        ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<u8>()), 1..5)
    ) {
        exercise(&mutate(VALID, &ops));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(200), ..ProptestConfig::default() })]

    #[test]
    fn generated_patches_do_not_panic(p in patch(false)) {
        let _ = validate(&p, None);
        let _ = warnings(&p, None);
        if let Ok(t) = to_text(&p) {
            exercise(&t);
        }
    }

    #[test]
    fn canonical_text_round_trips(p in patch(false)) {
        let t = to_text(&p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let q = parse(&t, None).map_err(|e| TestCaseError::fail(format!("{e}\n{t}")))?;
        let t2 = to_text(&q).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&t, &t2);
    }

    #[test]
    fn finite_patches_round_trip_to_equal_patches(p in patch(true)) {
        let t = to_text(&p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let q = parse(&t, None).map_err(|e| TestCaseError::fail(format!("{e}\n{t}")))?;
        prop_assert_eq!(&to_text(&q).map_err(|e| TestCaseError::fail(e.to_string()))?, &t);
        prop_assert_eq!(p, q);
    }

    /// The span map finds every element and every signal where ron read it.
    #[test]
    fn span_map_agrees_with_ron(p in patch(false)) {
        let t = to_text(&p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let q = parse(&t, None).map_err(|e| TestCaseError::fail(format!("{e}\n{t}")))?;
        let map = SourceMap::new(&t);
        prop_assert!(map.errors().is_empty(), "{:?}", map.errors());
        let mut seen: std::collections::HashMap<&str, usize> = Default::default();
        for (id, el) in q.elements.iter() {
            let n = *seen.entry(id).and_modify(|k| *k += 1).or_insert(0);
            let key = map.element_entry(id, n).and_then(|it| it.key.as_deref());
            let key = key.ok_or_else(|| TestCaseError::fail(format!("no key {id:?} #{n}")))?;
            prop_assert_eq!(ron_string_at(&t, key), Some(id.to_string()));
            let v = map.element(id, n).ok_or_else(|| TestCaseError::fail("no element"))?;
            prop_assert_eq!(v.name(), Some(el.kind_name()));
            for (field, src) in el.sources() {
                let path = if field.starts_with("inputs[") { format!("{field}.from") } else { field };
                let at = map.element_field(id, n, &path)
                    .ok_or_else(|| TestCaseError::fail(format!("{id}.{path} not found")))?;
                prop_assert_eq!(ron_string_at(&t, at), Some(src.to_string()));
                prop_assert_eq!(map.path_at(at.span.start), (Some(id.to_string()), Some(path)));
            }
        }
        for (i, tr) in q.record.iter().enumerate() {
            let at = map.get(&format!("record[{i}].signal"))
                .ok_or_else(|| TestCaseError::fail("no trace"))?;
            prop_assert_eq!(ron_string_at(&t, at), Some(tr.signal.clone()));
        }
    }

    /// Validation of a generated patch names only elements it has, and a
    /// patch with no problems passes `check`.
    #[test]
    fn validation_is_consistent(p in patch(false)) {
        let t = to_text(&p).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let q = parse(&t, None).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let ds = validate(&q, Some((Path::new("g.ron"), &t)));
        for d in &ds {
            if let Some(e) = &d.element {
                prop_assert!(q.elements.get(e).is_some(), "{}", d);
                prop_assert!(d.pos.is_some(), "no position: {}", d);
            }
        }
        prop_assert_eq!(ds.is_empty(), check(&t, None).is_ok());
        prop_assert_eq!(ds.len(), validate(&q, None).len());
    }

    /// Setting a field of the valid patch and setting it back gives the
    /// text back.
    #[test]
    fn set_and_set_back(k in 0..=10_000u32, lo in -100.0..4.9f64, which in 0..4usize) {
        let (id, field, value) = match which {
            0 => ("P1", "setting", format!("{}", f64::from(k) / 1e4)),
            1 => ("L1", "lo", format!("{lo:?}")),
            2 => ("F1", "points[1]", format!("(0.0, {lo:?})")),
            _ => ("I1", "inputs[0].gain", if k % 2 == 0 { "10".into() } else { "1.0".into() }),
        };
        let map = SourceMap::new(VALID);
        let old = map.element_field_span(id, 0, field)
            .and_then(|s| VALID.get(s.start..s.end))
            .ok_or_else(|| TestCaseError::fail("no field"))?;
        let set = |v: &str| Edit::Set { id: id.into(), field: field.into(), value: v.into() };
        let once = apply(VALID, None, &[set(&value)]).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = apply(&once, None, &[set(old)]).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back, VALID);
    }
}

#[test]
fn the_mutated_patch_is_valid_to_start_with() {
    check(VALID, None).unwrap();
    assert!(SourceMap::new(VALID).errors().is_empty());
}

#[test]
fn deep_nesting_and_long_texts_do_not_overflow() {
    for open in ["[", "(", "{", "Some(", "{\"a\": ", "(a: "] {
        exercise(&open.repeat(20_000));
    }
    let nested = format!("{}1{}", "[".repeat(150), "]".repeat(150));
    let map = SourceMap::new(&nested);
    assert!(
        !map.errors().is_empty(),
        "nesting beyond the limit is reported"
    );
    exercise(&nested);
    let shallow = format!("{}1{}", "[".repeat(100), "]".repeat(100));
    assert!(SourceMap::new(&shallow).errors().is_empty());
    // a long single line of values
    let long = format!("[{}]", "ζ, ".repeat(200_000));
    let t = std::time::Instant::now();
    let map = SourceMap::new(&long);
    assert!(map.errors().is_empty());
    assert!(t.elapsed().as_secs() < 5, "quadratic column counting?");
    exercise(&"\"".repeat(10_001));
    exercise(&"/*".repeat(10_000));
}

/// Hostile flags and files through the binary: each ends with exit 0, 1 or
/// 2 and an error message, never a panic (101), an abort or a hang. Each
/// case is bounded (a few seconds at most on a loaded machine: the limits
/// are checked before any work starts).
#[test]
fn hostile_command_lines_end_with_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("patches/damped_oscillator_scaled.ron");
    let p = p.to_str().unwrap();
    let garbage = dir.path().join("garbage.ron");
    std::fs::write(&garbage, "\u{0}\u{1}(((\"]]]").unwrap();
    let g = garbage.to_str().unwrap();
    let huge_run = dir.path().join("huge.ron");
    std::fs::write(
        &huge_run,
        std::fs::read_to_string(p)
            .unwrap()
            .replace("record_interval: 0.01", "record_interval: 1e-300"),
    )
    .unwrap();
    let h = huge_run.to_str().unwrap();
    let d = dir.path().to_str().unwrap();
    let cases: &[&[&str]] = &[
        &["check", "/dev/zero"],
        &["check", d],
        &["check", g],
        &["check", h],
        &["run", h],
        &["run", p, "--duration", "1e300"],
        &["run", p, "--duration", "-1"],
        &["run", p, "--duration", "NaN"],
        &["run", p, "--realtime", "--speed", "1e-300"],
        &["run", p, "--realtime", "--speed", "inf"],
        &["run", p, "--csv", "/dev/full"],
        &["run", p, "--csv", d],
        &["run", p, "--plot", "/dev/null"],
        &["run", p, "--plot", "x.pdf"],
        &[
            "sweep",
            p,
            "--param",
            "P_DAMP.setting",
            "--range",
            "0:1:18446744073709551615",
        ],
        &[
            "sweep",
            p,
            "--param",
            "P_DAMP.setting",
            "--range",
            "0:1:100000000000",
        ],
        &[
            "sweep",
            p,
            "--param",
            "P_DAMP.setting",
            "--range",
            "nan:1:3",
        ],
        &["sweep", p, "--param", "NOPE.setting", "--values", "1"],
        &["set", g, "P1.setting=0.5"],
        &["set", p, "P_DAMP.setting=NaN", "--dry-run"],
        &["set", p, "P_DAMP.setting=((((((((", "--dry-run"],
        &["dot", p, "-o", "/dev/full"],
        &["stability", g],
        &["explain", "/dev/zero"],
    ];
    for args in cases {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
            .args(*args)
            .env("ANACOMP_MAX_FILE_BYTES", "1000000")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let code = o.status.code();
        assert!(
            matches!(code, Some(1 | 2)),
            "{args:?}: exit {code:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.len() < 20_000, "{args:?}: a {} byte message", err.len());
    }
    // nothing was written where it was refused
    assert!(!Path::new("x.pdf").exists());
}
