//! The `anacomp` binary end to end: exit codes, messages, files written.

mod common;
use common::{anacomp, text};
use std::path::PathBuf;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

#[test]
fn check_passes_every_bundled_patch() {
    let mut n = 0;
    for entry in std::fs::read_dir("patches").unwrap() {
        let p: PathBuf = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "ron") {
            let o = anacomp(&["check", p.to_str().unwrap()]);
            let (out, err) = text(&o);
            assert_eq!(o.status.code(), Some(0), "{}: {out}{err}", p.display());
            assert!(out.contains(": ok: "), "{out}");
            n += 1;
        }
    }
    assert!(n >= 3);
}

#[test]
fn syntax_error_names_line_and_column() {
    let d = tmp();
    let p = d.path().join("bad.ron");
    let good = std::fs::read_to_string("patches/damped_oscillator.ron").unwrap();
    // break the 9th line: a missing closing parenthesis is found there or later
    let bad = good.replacen("(from: \"I1\", gain: 0.4", "(from: \"I1\" gain: 0.4", 1);
    std::fs::write(&p, bad).unwrap();
    let o = anacomp(&["check", p.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    let line_of_error = good
        .lines()
        .position(|l| l.contains("(from: \"I1\", gain: 0.4"))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!("bad.ron:{line_of_error}:")),
        "expected line {line_of_error}: {err}"
    );
}

#[test]
fn random_bytes_exit_2_without_panic() {
    let d = tmp();
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    for i in 0..20 {
        let bytes: Vec<u8> = (0..(64 + i * 37))
            .map(|_| {
                // xorshift: reproducible noise
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 24) as u8
            })
            .collect();
        let p = d.path().join(format!("noise{i}.ron"));
        std::fs::write(&p, &bytes).unwrap();
        for cmd in ["check", "run", "static-check"] {
            let o = anacomp(&[cmd, p.to_str().unwrap()]);
            let (_, err) = text(&o);
            assert_eq!(o.status.code(), Some(2), "{cmd} noise{i}: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
}

#[test]
fn run_writes_csv_and_plots() {
    let d = tmp();
    let csv = d.path().join("ball.csv");
    let svg = d.path().join("ball.svg");
    let png = d.path().join("xy.png");
    let o = anacomp(&[
        "run",
        "patches/bouncing_ball.ron",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
        "--xy",
        png.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert!(out.contains("events 6"), "{out}");
    let data = std::fs::read_to_string(&csv).unwrap();
    let mut lines = data.lines();
    assert_eq!(lines.next(), Some("t,y,v"));
    assert_eq!(lines.next(), Some("0,1,0"));
    assert_eq!(data.lines().count(), 1 + 3001);
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.contains("Bouncing ball"));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn static_check_prints_outputs_and_derivatives() {
    let o = anacomp(&["static-check", "patches/bouncing_ball.ron"]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0));
    // V integrates g: its derivative in IC is −g; Y starts at h = 1
    let v = out
        .lines()
        .find(|l| l.trim_start().starts_with("V "))
        .unwrap();
    assert!(v.contains("-9.810000"), "{v}");
    let y = out
        .lines()
        .find(|l| l.trim_start().starts_with("Y "))
        .unwrap();
    assert!(y.contains("1.000000"), "{y}");
}

#[test]
fn realtime_keeps_the_wall_clock() {
    // 3 s of computer time at speed 10: at least 0.3 s of wall time
    let start = std::time::Instant::now();
    let o = anacomp(&[
        "run",
        "patches/bouncing_ball.ron",
        "--realtime",
        "--speed",
        "10",
    ]);
    let wall = start.elapsed().as_secs_f64();
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert!(wall >= 0.3, "finished in {wall} s");
    assert!(out.contains("worst lateness"), "{out}");
    // the live display printed the traces while running (not a terminal: lines)
    assert!(
        out.lines().filter(|l| l.starts_with("t = ")).count() >= 1,
        "{out}"
    );
    let bad = anacomp(&[
        "run",
        "patches/bouncing_ball.ron",
        "--realtime",
        "--speed",
        "0",
    ]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn scaled_patch_with_unknown_id_and_pot_out_of_range_names_both() {
    let d = tmp();
    let p = d.path().join("scaled.ron");
    let body = r#"(
    title: "two problems",
    machine: (reference: 10.0, kind: Scaled),
    elements: {
        "P1": Pot(input: "+REF", setting: 1.5),
        "I1": Integrator(inputs: [(from: "P1"), (from: "NOPE")]),
    },
    record: [(label: "x", signal: "I1", unit: "V")],
    run: (method: Rk4(step: 0.01), duration: 1.0, record_interval: 0.1),
)
"#;
    std::fs::write(&p, body).unwrap();
    let o = anacomp(&["check", p.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    let pot = err
        .lines()
        .find(|l| l.contains("`P1`"))
        .expect("names the pot");
    assert!(pot.contains("scaled.ron:5:"), "{pot}");
    assert!(pot.contains("setting"), "{pot}");
    let unknown = err
        .lines()
        .find(|l| l.contains("NOPE"))
        .expect("names the unknown id");
    assert!(unknown.contains("scaled.ron:6:"), "{unknown}");
    assert!(err.contains("2 problems"), "{err}");
}

#[test]
fn edits_are_validated_written_atomically_and_keep_the_rest() {
    let d = tmp();
    let p = d.path().join("osc.ron");
    let original = std::fs::read_to_string("patches/damped_oscillator.ron").unwrap();
    std::fs::write(&p, &original).unwrap();
    let ps = p.to_str().unwrap();

    // dry run: prints the change, writes nothing
    let o = anacomp(&["set", ps, "I1.inputs[0].gain=0.8", "--dry-run"]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        out.contains("-                (from: \"I1\", gain: 0.4"),
        "{out}"
    );
    assert!(
        out.contains("+                (from: \"I1\", gain: 0.8"),
        "{out}"
    );
    assert_eq!(std::fs::read_to_string(&p).unwrap(), original);

    // a real edit changes exactly that number
    let o = anacomp(&["set", ps, "I1.inputs[0].gain=0.8"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let edited = std::fs::read_to_string(&p).unwrap();
    assert_eq!(edited, original.replacen("gain: 0.4,", "gain: 0.8,", 1));

    // add, connect, disconnect, remove round trip to the edited text
    assert_eq!(
        anacomp(&["add", ps, "P9", "Pot(input: \"I2\", setting: 0.5)"])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        anacomp(&["connect", ps, "I1", "P9", "--gain", "2"])
            .status
            .code(),
        Some(0)
    );
    let runs = anacomp(&["run", ps, "-q"]);
    assert_eq!(runs.status.code(), Some(0), "{:?}", text(&runs));
    assert_eq!(
        anacomp(&["disconnect", ps, "I1", "P9"]).status.code(),
        Some(0)
    );
    assert_eq!(anacomp(&["remove", ps, "P9"]).status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&p).unwrap(), edited);

    // refused edits leave the file alone and exit 2
    for bad in [
        vec!["remove", ps, "I2"],
        vec!["connect", ps, "I1", "NOPE"],
        vec!["set", ps, "I9.gain=1"],
        vec!["set", ps, "I1.inputs[0].gain=inf"],
    ] {
        let o = anacomp(&bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {:?}", text(&o));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), edited, "{bad:?}");
    }
    // nothing but the patch in the directory: no temporary files left
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn save_is_stable() {
    // load then save is canonical: a second save is byte-identical
    for entry in std::fs::read_dir("patches").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "ron") {
            let (patch, _) = anacomp::patch::io::load(&p).unwrap();
            let once = anacomp::patch::io::to_text(&patch).unwrap();
            let again =
                anacomp::patch::io::to_text(&anacomp::patch::io::parse(&once, None).unwrap())
                    .unwrap();
            assert_eq!(once, again, "{}", p.display());
            assert_eq!(anacomp::patch::io::parse(&once, None).unwrap(), patch);
        }
    }
}

#[test]
fn scaled_runs_report_utilisation() {
    let o = anacomp(&["run", "patches/damped_oscillator_scaled.ron"]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        out.contains(
            "utilisation (peak |V| / reference): 3 amplifiers, 0 under 10 %, 0 over 100 %"
        ),
        "{out}"
    );
    // library: the peaks are those of the recorded traces (checked at every
    // step end, so at least the sampled peak, and within one step of it)
    let (patch, _) =
        anacomp::patch::io::load(std::path::Path::new("patches/damped_oscillator_scaled.ron"))
            .unwrap();
    let r = anacomp::run_patch(&patch).unwrap();
    let list = r.utilisation();
    for tr in &r.traces {
        let u = list.iter().find(|u| u.element == tr.signal).unwrap();
        let sampled = tr.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            u.peak >= sampled && u.peak - sampled < 1e-3,
            "{}: {} vs {sampled}",
            tr.label,
            u.peak
        );
        // the fraction of the machine's reference the sampled trace uses,
        // to the same 1 mV (not the report's own peak divided again)
        let reference = patch.machine.reference;
        assert_eq!(reference, 10.0, "the patch is on a ±10 V machine");
        assert!(
            (u.fraction - sampled / reference).abs() < 1e-3 / reference,
            "{}: {} vs {}",
            tr.label,
            u.fraction,
            sampled / reference
        );
    }
    // the unscaled patch has no machine range to use
    let (p, _) =
        anacomp::patch::io::load(std::path::Path::new("patches/damped_oscillator.ron")).unwrap();
    assert!(anacomp::run_patch(&p).unwrap().utilisation().is_empty());
}

#[test]
fn scale_explain_and_suggest_work_on_every_sheet_and_unscaled_patch() {
    let d = tmp();
    let mut sheets = 0;
    for entry in std::fs::read_dir("scaling").unwrap() {
        let sheet = entry.unwrap().path();
        if sheet.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        sheets += 1;
        let name = sheet.file_name().unwrap().to_str().unwrap().to_string();
        let out = d.path().join(&name);
        let o = anacomp(&[
            "scale",
            sheet.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        let (so, se) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {so}{se}");
        assert!(so.contains("loops checked"), "{so}");
        // the scaled patch checks and runs
        let c = anacomp(&["check", out.to_str().unwrap()]);
        assert_eq!(c.status.code(), Some(0), "{name}: {:?}", text(&c));
        let md = d.path().join(format!("{name}.md"));
        let e = anacomp(&[
            "explain",
            sheet.to_str().unwrap(),
            "--format",
            "md",
            "-o",
            md.to_str().unwrap(),
        ]);
        assert_eq!(e.status.code(), Some(0), "{name}: {:?}", text(&e));
        let handout = std::fs::read_to_string(&md).unwrap();
        assert!(
            handout.contains("Rule 3") || handout.contains("rule 3"),
            "{name}: no loop check in the handout"
        );
    }
    assert!(sheets >= 5);
    for entry in std::fs::read_dir("patches").unwrap() {
        let p = entry.unwrap().path();
        let body = std::fs::read_to_string(&p).unwrap();
        if !body.contains("kind: Unscaled") {
            continue;
        }
        let sheet = d.path().join("suggested.ron");
        let o = anacomp(&[
            "suggest",
            p.to_str().unwrap(),
            "--sheet-out",
            sheet.to_str().unwrap(),
        ]);
        let (so, se) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{}: {so}{se}", p.display());
        assert!(so.contains("needs a maximum"), "{so}");
        // the written sheet parses and names the patch relative to itself
        let (s, _) = anacomp::scaling::load_sheet(&sheet).unwrap();
        assert!(
            d.path().join(&s.patch).canonicalize().unwrap() == p.canonicalize().unwrap(),
            "{}",
            s.patch
        );
    }
}

#[test]
fn suggested_sheet_for_the_oscillator_scales_and_runs_like_the_unscaled_patch() {
    let d = tmp();
    let sheet = d.path().join("osc.ron");
    let scaled = d.path().join("osc_scaled.ron");
    let o = anacomp(&[
        "suggest",
        "patches/damped_oscillator.ron",
        "--time-scale",
        "10",
        "--sheet-out",
        sheet.to_str().unwrap(),
    ]);
    let (out, _) = text(&o);
    // peaks 1.7252 and 1 m, a quarter of headroom, up the 1-2-5 series; I1
    // is named by its note (`−x'`), I2 by its trace (`x`, in m)
    let row = |id: &str| {
        out.lines()
            .find(|l| l.trim_start().starts_with(id))
            .map(|l| l.split_whitespace().collect::<Vec<_>>())
            .unwrap_or_default()
    };
    assert_eq!(row("I1 ")[2..5], ["−x'", "1.7252", "-"], "{out}");
    assert_eq!(row("I2 ")[2..5], ["x", "1", "m"], "{out}");
    assert!(out.contains("the sheet scales"), "{out}");
    let written = std::fs::read_to_string(&sheet).unwrap();
    assert!(written.contains("variable: \"−x'\""), "{written}");
    assert_eq!(
        anacomp(&[
            "scale",
            sheet.to_str().unwrap(),
            "-o",
            scaled.to_str().unwrap()
        ])
        .status
        .code(),
        Some(0)
    );
    let a = anacomp::run_file(std::path::Path::new("patches/damped_oscillator.ron")).unwrap();
    let b = anacomp::run_file(&scaled).unwrap();
    // same problem times (the scaled run is 10x slower in computer time)
    assert_eq!(a.times.len(), b.times.len());
    let (xa, xb) = (a.trace("x").unwrap(), b.trace("x").unwrap());
    for ((ta, va), (tb, vb)) in a
        .problem_times()
        .zip(&xa.values)
        .zip(b.problem_times().zip(&xb.values))
    {
        assert!((ta - tb).abs() < 1e-12);
        // maxima 5 and 2 make every pot exact: only RK4 at h = 1 ms in
        // problem time on both sides, identical arithmetic up to scaling
        assert!(
            (va * xa.factor - vb * xb.factor).abs() < 1e-9,
            "t {ta}: {va} vs {}",
            vb * xb.factor
        );
    }
}

/// Run the binary in directory `dir`.
fn anacomp_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Every `.ron` file under `dir` (recursively), relative to `root`.
fn ron_files(root: &std::path::Path, dir: &str, out: &mut Vec<String>) {
    for entry in std::fs::read_dir(root.join(dir)).unwrap() {
        let entry = entry.unwrap();
        let rel = format!("{dir}/{}", entry.file_name().to_string_lossy());
        if entry.file_type().unwrap().is_dir() {
            ron_files(root, &rel, out);
        } else if rel.ends_with(".ron") {
            out.push(rel);
        }
    }
}

#[test]
fn examples_writes_every_bundled_file_and_the_readme_commands_run_there() {
    let d = tmp();
    let o = anacomp_in(d.path(), &["examples", "files"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut want = Vec::new();
    ron_files(repo, "patches", &mut want);
    ron_files(repo, "scaling", &mut want);
    let mut got = Vec::new();
    let files = d.path().join("files");
    ron_files(&files, "patches", &mut got);
    ron_files(&files, "scaling", &mut got);
    want.sort();
    got.sort();
    assert_eq!(
        got, want,
        "the repository's patches and sheets, no more, no less"
    );
    for f in &want {
        let same = std::fs::read(repo.join(f)).unwrap() == std::fs::read(files.join(f)).unwrap();
        assert!(same, "{f}: not the repository's file byte for byte");
    }
    assert!(
        out.contains(&format!("{} bundled files written", want.len())),
        "{out}"
    );
    // the README's commands as written, from that directory: the sheet finds
    // its patch, and `out/` is made by the first write into it
    for args in [
        &[
            "run",
            "patches/coulomb_oscillator.ron",
            "--plot",
            "out/coulomb.png",
        ][..],
        &[
            "scale",
            "scaling/damped_oscillator.ron",
            "-o",
            "out/osc_scaled.ron",
        ],
        &["run", "out/osc_scaled.ron", "--csv", "out/osc.csv"],
        &["explain", "scaling/copying_appendix3.ron"],
    ] {
        let o = anacomp_in(&files, args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {out}{err}");
    }
}

#[test]
fn examples_never_overwrites_a_changed_file_unless_forced() {
    let d = tmp();
    let dir = d.path().to_str().unwrap();
    assert_eq!(anacomp(&["examples", dir]).status.code(), Some(0));
    // a second time: everything is there already, nothing changes
    let o = anacomp(&["examples", dir]);
    let (out, _) = text(&o);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        out.contains(": 0 bundled files written") && out.contains("already there"),
        "{out}"
    );

    let mine = d.path().join("patches/lorenz.ron");
    std::fs::write(&mine, "my own patch").unwrap();
    let gone = d.path().join("scaling/lorenz.ron");
    std::fs::remove_file(&gone).unwrap();
    let o = anacomp(&["examples", dir]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&mine.display().to_string()) && err.contains("--force"),
        "names the file and the fix: {err}"
    );
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "my own patch");
    assert!(
        !gone.exists(),
        "nothing is written when anything would be overwritten"
    );

    let o = anacomp(&["examples", dir, "--force"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{err}");
    assert_eq!(
        std::fs::read_to_string(&mine).unwrap(),
        anacomp::bundled::get("patches/lorenz.ron").unwrap()
    );
    assert!(gone.exists() && out.contains("1 replaced"), "{out}");
}

/// Each wrong file, wrong name or wrong value a newcomer tries gets a message
/// that names the fix (issue 16): the command to use, or what to set.
#[test]
fn errors_name_the_fix() {
    let d = tmp();
    let err = |args: &[&str]| {
        let o = anacomp(args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {out}{err}");
        (out, err)
    };
    // a scaling sheet given to `run`, a patch given to `scale`
    let (_, e) = err(&["run", "scaling/damped_oscillator.ron"]);
    assert!(
        e.contains("is a scaling sheet") && e.contains("anacomp scale"),
        "{e}"
    );
    let out = d.path().join("s.ron");
    let (_, e) = err(&[
        "scale",
        "patches/damped_oscillator.ron",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("is a patch") && e.contains("anacomp run"), "{e}");
    // not a patch at all
    let (_, e) = err(&["run", "README.md"]);
    assert!(e.contains("`README.md` is not a patch"), "{e}");
    // a plot name with no format is refused before the run: nothing written
    let csv = d.path().join("x.csv");
    let (out, e) = err(&[
        "run",
        "patches/damped_oscillator.ron",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        "x.jpg",
    ]);
    assert!(e.contains("x.jpg") && e.contains(".svg or .png"), "{e}");
    assert!(out.is_empty() && !csv.exists(), "{out}");
    // an integrator's ic is a signal, not a number
    let p = d.path().join("osc.ron");
    std::fs::copy("patches/damped_oscillator.ron", &p).unwrap();
    let ps = p.to_str().unwrap();
    let (_, e) = err(&["set", ps, "I2.ic=0.5"]);
    assert!(
        e.contains("takes a signal id") && e.contains("Pot(input: \"-REF\""),
        "{e}"
    );
}

/// `set` edits the run settings too, and a problem shows its line with a
/// caret under the column.
#[test]
fn set_edits_run_settings_and_problems_show_their_line() {
    let d = tmp();
    let p = d.path().join("osc.ron");
    let original = std::fs::read_to_string("patches/damped_oscillator.ron").unwrap();
    std::fs::write(&p, &original).unwrap();
    let ps = p.to_str().unwrap();
    let o = anacomp(&["set", ps, "run.duration=2.0", "run.max_steps=50000"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let edited = std::fs::read_to_string(&p).unwrap();
    let want = original
        .replacen("duration: 10.0", "duration: 2.0", 1)
        .replacen("0.01)", "0.01, max_steps: 50000)", 1);
    assert_eq!(edited, want);

    // an unknown signal: `file:line:col: ...`, then the line and a caret
    let bad = original.replacen("(from: \"I1\")], ic", "(from: \"I7\")], ic", 1);
    std::fs::write(&p, &bad).unwrap();
    let o = anacomp(&["check", ps]);
    let (_, e) = text(&o);
    assert_eq!(o.status.code(), Some(2));
    let (n, line) = bad
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains("\"I7\""))
        .unwrap();
    let quoted = format!("{} | {line}", n + 1);
    assert!(e.contains(&quoted), "{e}");
    // the caret is under a character of the line, on the next line
    let caret_line = e.lines().skip_while(|l| *l != quoted).nth(1).unwrap();
    let col = caret_line.find('^').unwrap() - (quoted.len() - line.len());
    assert!(col < line.len(), "{e}");
}

/// `set` turns the exact oscillators on (`run.exact_linear`, a flag that
/// may be left out) and refuses a value that is not `true` or `false`.
#[test]
fn set_edits_the_exact_oscillators_flag() {
    let d = tmp();
    let p = d.path().join("sine.ron");
    let original = std::fs::read_to_string("patches/sine_generator.ron").unwrap();
    std::fs::write(&p, &original).unwrap();
    let ps = p.to_str().unwrap();
    let o = anacomp(&["set", ps, "run.exact_linear=true"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let edited = std::fs::read_to_string(&p).unwrap();
    let want = original.replacen(
        "record_interval: 0.1)",
        "record_interval: 0.1, exact_linear: true)",
        1,
    );
    assert_eq!(edited, want);
    let o = anacomp(&["set", ps, "run.exact_linear=1.0"]);
    let (_, e) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("true, false"), "{e}");
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        want,
        "a refused edit writes nothing"
    );
}

#[test]
fn examples_reads_what_is_there_within_the_file_limit() {
    let d = tmp();
    let dir = d.path().to_str().unwrap();
    assert_eq!(anacomp(&["examples", dir]).status.code(), Some(0));
    // every file is there with the bundled text: read in full it is `Same`
    // (exit 0); under a 16-byte limit the first one is refused unread, as
    // every other file anacomp reads is
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_anacomp"))
        .args(["examples", dir])
        .env("ANACOMP_MAX_FILE_BYTES", "16")
        .output()
        .expect("the binary runs");
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}{err}");
    assert!(
        err.contains(dir) && err.contains("cannot read") && err.contains("ANACOMP_MAX_FILE_BYTES"),
        "names the file and the limit: {err}"
    );
}
