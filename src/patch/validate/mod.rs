//! Validation: every problem of a patch at once, each with its element, field
//! and (given the source text) file, line and column.
//!
//! [`validate`] checks a parsed [`Patch`] against the rules of the machine:
//!
//! - ids: unique, not empty, not `+REF`/`-REF`, without `.` (the `.` separates
//!   the id from the field in `ID.FIELD=VALUE`, see [`super::edit`]);
//! - wiring: every signal named (inputs, `ic`, `hi`/`lo`, traces) exists; an
//!   element that needs inputs has some, and no source field is empty
//!   ("unconnected");
//! - a scaled patch: pots in [0, 1] with at most 4 decimals, amplifier input
//!   gains 1 or 10, no free `Gain`, DFGs of at most 10 segments;
//! - everywhere: finite numbers, DFG breakpoints (at least 2, strictly
//!   increasing inputs), `lo < hi` of limiters and dead zones, positive machine
//!   unit, time scale, run length, record interval, step and tolerances, a
//!   schedule inside the run and in order, repetitive period and count not 0,
//!   trace labels unique and not empty, X–Y plots naming traces;
//! - algebraic loops: a cycle of [`Element::ordering_sources`] edges, reported
//!   once per knot with its elements in the order the signal goes round.
//!
//! A source connected twice into one summing element is **not** an error: two
//! cords from one output into one amplifier are legal on the machine and
//! compute the sum of their gains (10 + 1 = 11 is a real trick on a scaled
//! patch). It is usually a slip, though, so [`warnings`] reports it; `check`
//! does not fail on warnings.

use super::diag::{Diagnostic, Diagnostics, Pos};
use super::format::{Element, ImperfectionField, Method, Patch, PatchKind, MINUS_REF, PLUS_REF};
use super::io;
use super::spans::SourceMap;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

mod loops;
use loops::loops;

/// Every problem of `patch`, sorted by position (those without one last).
/// With `source` (the file and the text the patch was parsed from) each
/// diagnostic carries the file and the line and column of the offending
/// value, or failing that of the element's key. An empty list means the
/// patch can be compiled.
pub fn validate(patch: &Patch, source: Option<(&Path, &str)>) -> Vec<Diagnostic> {
    let mut cx = Ctx::new(source.map(|(_, t)| t), source.map(|(p, _)| p));
    rules(&mut cx, patch);
    cx.finish()
}

/// What is legal but probably not meant: today, a source connected to more
/// than one input of the same summing element (integrator, summer,
/// comparator, high-gain). Positions as in [`validate`].
pub fn warnings(patch: &Patch, source: Option<(&Path, &str)>) -> Vec<Diagnostic> {
    let mut cx = Ctx::new(source.map(|(_, t)| t), source.map(|(p, _)| p));
    for ((id, el), n) in patch.elements.0.iter().zip(occurrences(patch)) {
        let inputs = match el {
            Element::Integrator { inputs, .. }
            | Element::Summer { inputs, .. }
            | Element::Comparator { inputs, .. }
            | Element::HighGain { inputs, .. } => inputs,
            _ => continue,
        };
        let mut first: HashMap<&str, usize> = HashMap::new();
        for (i, inp) in inputs.iter().enumerate() {
            match first.get(inp.from.as_str()) {
                Some(&j) => cx.elem(
                    id,
                    n,
                    Some(&format!("inputs[{i}].from")),
                    format!(
                        "`{}` is connected twice (inputs[{j}] and inputs[{i}]): legal, \
                         the gains add, but if one input with the summed gain was meant, \
                         merge them",
                        inp.from
                    ),
                ),
                None => {
                    first.insert(&inp.from, i);
                }
            }
        }
    }
    cx.finish()
}

/// Parse and validate a patch text; `file` labels the diagnostics.
///
/// # Errors
/// The syntax or type error (with the element and field it is in, when the
/// text shows them), or every problem [`validate`] finds (warnings do not
/// count).
pub fn check(text: &str, file: Option<&Path>) -> Result<Patch, Diagnostics> {
    // one source map for everything: the element and field of a syntax
    // error, the machine's name, every position
    let mut cx = Ctx::new(Some(text), file);
    let patch = match io::parse_syntax(text, file) {
        Ok(p) => p,
        Err(mut ds) => {
            cx.name_paths(&mut ds.0);
            return Err(ds);
        }
    };
    known_machine(&mut cx, &patch);
    if !cx.out.is_empty() {
        let mut d = std::mem::take(&mut cx.out);
        cx.name_paths(&mut d);
        return Err(Diagnostics(d));
    }
    rules(&mut cx, &patch);
    let d = cx.finish();
    if d.is_empty() {
        Ok(patch)
    } else {
        Err(Diagnostics(d))
    }
}

/// The named machine of `patch.machine.imperfections`, checked against
/// [`crate::patch::MACHINE_NAMES`] in the text: ron does not hand a
/// struct's name to the reader, so `Eai690` and `Eai690(seed: 3)` would
/// otherwise read as the EAI-680. [`io::parse`] calls this, so every entry
/// point that reads patch text (load, check, edit, serve) reports an
/// unknown name with its line and column.
///
/// # Errors
/// An unknown machine name, naming the field and its position.
pub fn machine_name(text: &str, file: Option<&Path>, patch: &Patch) -> Result<(), Diagnostics> {
    if patch.machine.imperfections.is_none() {
        return Ok(());
    }
    let mut cx = Ctx::new(Some(text), file);
    known_machine(&mut cx, patch);
    let d = cx.finish();
    if d.is_empty() {
        Ok(())
    } else {
        Err(Diagnostics(d))
    }
}

/// [`machine_name`] on the source map `cx` already holds.
fn known_machine(cx: &mut Ctx, patch: &Patch) {
    if patch.machine.imperfections.is_none() {
        return;
    }
    let name = cx
        .map
        .as_ref()
        .and_then(|m| m.get("machine.imperfections"))
        .and_then(|v| match &v.through_some().kind {
            crate::patch::spans::ValueKind::Ident(n) => Some(n.clone()),
            _ => v.through_some().name().map(str::to_string),
        });
    if let Some(name) = name {
        if !crate::patch::MACHINE_NAMES.contains(&name.as_str()) {
            cx.top(
                "machine.imperfections",
                format!(
                    "unknown machine `{name}`: the named machines are {}, or give the fields, `(seed: 7, ...)`",
                    crate::patch::MACHINE_NAMES.join(", ")
                ),
            );
        }
    }
}

/// Read, parse and validate a patch file; returns the patch and its text.
///
/// # Errors
/// The file cannot be read or is not UTF-8, or as [`check`].
pub fn check_file(path: &Path) -> Result<(Patch, String), Diagnostics> {
    let text = io::read_text(path)?;
    let patch = check(&text, Some(path))?;
    Ok((patch, text))
}

/// Where diagnostics go and how their positions are found.
struct Ctx {
    map: Option<SourceMap>,
    file: Option<PathBuf>,
    out: Vec<Diagnostic>,
}

/// `inputs[1].gain`, then `inputs[1]`, then `inputs`.
fn prefixes(path: &str) -> impl Iterator<Item = &str> {
    let mut cur = Some(path);
    std::iter::from_fn(move || {
        let p = cur?;
        cur = p
            .rfind(['.', '['])
            .and_then(|i| p.get(..i))
            .filter(|s| !s.is_empty());
        Some(p)
    })
}

impl Ctx {
    fn new(text: Option<&str>, file: Option<&Path>) -> Ctx {
        Ctx {
            map: text.map(SourceMap::new),
            file: file.map(Path::to_path_buf),
            out: Vec::new(),
        }
    }

    /// The position of a field of the `n`-th element `id` (or of the nearest
    /// enclosing value that is written), else of the element's key.
    fn elem_pos(&self, id: &str, n: usize, field: Option<&str>) -> Option<Pos> {
        let map = self.map.as_ref()?;
        field
            .and_then(|f| prefixes(f).find_map(|p| map.element_field_span(id, n, p)))
            .or_else(|| map.element_key(id, n))
            .map(|s| s.pos)
    }

    fn top_pos(&self, path: &str) -> Option<Pos> {
        let map = self.map.as_ref()?;
        prefixes(path).find_map(|p| map.span(p)).map(|s| s.pos)
    }

    fn elem(&mut self, id: &str, n: usize, field: Option<&str>, msg: impl Into<String>) {
        let mut d = Diagnostic::new(msg)
            .element(id)
            .at(self.elem_pos(id, n, field))
            .in_file(self.file.clone());
        if let Some(f) = field {
            d = d.field(f);
        }
        self.out.push(d);
    }

    fn top(&mut self, path: &str, msg: impl Into<String>) {
        let d = Diagnostic::new(msg)
            .field(path)
            .at(self.top_pos(path))
            .in_file(self.file.clone());
        self.out.push(d);
    }

    /// Name the element and field each of `ds` is in, where its position
    /// shows them and it names none.
    fn name_paths(&self, ds: &mut [Diagnostic]) {
        let Some(map) = &self.map else { return };
        for d in ds {
            if let Some(b) = d.pos.and_then(|p| map.offset(p)) {
                let (el, field) = map.path_at(b);
                d.element = d.element.take().or(el);
                d.field = d.field.take().or(field);
            }
        }
    }

    fn finish(mut self) -> Vec<Diagnostic> {
        self.out.sort_by_key(|d| (d.pos.is_none(), d.pos));
        self.out
    }
}

/// For each element, how many earlier elements have the same id.
fn occurrences(patch: &Patch) -> Vec<usize> {
    let mut seen: HashMap<&str, usize> = HashMap::new();
    patch
        .elements
        .0
        .iter()
        .map(|(id, _)| {
            let n = seen.entry(id.as_str()).or_insert(0);
            *n += 1;
            *n - 1
        })
        .collect()
}

fn rules(cx: &mut Ctx, patch: &Patch) {
    let occ = occurrences(patch);
    let mut known: HashSet<&str> = patch.elements.iter().map(|(id, _)| id).collect();
    known.insert(PLUS_REF);
    known.insert(MINUS_REF);
    let scaled = patch.machine.kind == PatchKind::Scaled;
    ids(cx, patch, &occ);
    for ((id, el), &n) in patch.elements.0.iter().zip(&occ) {
        element(cx, id, n, el, &known, scaled);
    }
    machine(cx, patch);
    run(cx, patch);
    recorder(cx, patch, &known);
    loops(cx, patch, &occ);
}

fn ids(cx: &mut Ctx, patch: &Patch, occ: &[usize]) {
    for ((id, _), &n) in patch.elements.0.iter().zip(occ) {
        if id.is_empty() {
            cx.elem(id, n, None, "the id is empty; an element needs a name");
        } else if id == PLUS_REF || id == MINUS_REF {
            cx.elem(
                id,
                n,
                None,
                format!("`{id}` is the machine's reference signal; an element cannot use it as id"),
            );
        } else if id.contains('.') {
            cx.elem(
                id,
                n,
                None,
                "an id may not contain `.` (it separates id and field in `ID.FIELD=VALUE`)",
            );
        }
        if n > 0 {
            let first = cx.elem_pos(id, 0, None);
            let msg = match first {
                Some(p) => format!(
                    "duplicate id `{id}`: the element at line {} already has it",
                    p.line
                ),
                None => format!("duplicate id `{id}`: an earlier element already has it"),
            };
            cx.elem(id, n, None, msg);
        }
    }
}

/// Report a non-finite number; true if the number is finite.
fn finite_elem(cx: &mut Ctx, id: &str, n: usize, field: &str, v: f64) -> bool {
    if !v.is_finite() {
        cx.elem(id, n, Some(field), format!("{v} is not a finite number"));
    }
    v.is_finite()
}

fn finite_top(cx: &mut Ctx, path: &str, v: f64) -> bool {
    if !v.is_finite() {
        cx.top(path, format!("{v} is not a finite number"));
    }
    v.is_finite()
}

/// Report a value that must be finite and positive.
fn positive_top(cx: &mut Ctx, path: &str, what: &str, v: f64) {
    if finite_top(cx, path, v) && v <= 0.0 {
        cx.top(path, format!("{what} must be positive, not {v}"));
    }
}

fn element(cx: &mut Ctx, id: &str, n: usize, el: &Element, known: &HashSet<&str>, scaled: bool) {
    let kind = el.kind_name();
    for (field, src) in el.sources() {
        let field = if field.starts_with("inputs[") {
            format!("{field}.from")
        } else {
            field
        };
        if src.is_empty() {
            cx.elem(id, n, Some(&field), "unconnected: the signal id is empty");
        } else if !known.contains(src) {
            cx.elem(
                id,
                n,
                Some(&field),
                format!("unknown signal `{src}`: no element has this id"),
            );
        }
    }
    match el {
        Element::Integrator { inputs, .. }
        | Element::Summer { inputs, .. }
        | Element::Comparator { inputs, .. }
        | Element::HighGain { inputs, .. } => {
            if inputs.is_empty() {
                cx.elem(
                    id,
                    n,
                    Some("inputs"),
                    format!("unconnected: a {kind} needs at least one input"),
                );
            }
            for (i, inp) in inputs.iter().enumerate() {
                let f = format!("inputs[{i}].gain");
                if finite_elem(cx, id, n, &f, inp.gain)
                    && scaled
                    && inp.gain != 1.0
                    && inp.gain != 10.0
                {
                    cx.elem(
                        id,
                        n,
                        Some(&f),
                        format!(
                            "gain {} on a scaled patch: an amplifier input has gain 1 or 10 \
                             (make other coefficients with a pot)",
                            inp.gain
                        ),
                    );
                }
            }
            if let Element::HighGain { guess, .. } = el {
                finite_elem(cx, id, n, "guess", *guess);
            }
        }
        Element::Pot { setting, .. } => {
            let s = *setting;
            if finite_elem(cx, id, n, "setting", s) && scaled {
                if !(0.0..=1.0).contains(&s) {
                    cx.elem(
                        id,
                        n,
                        Some("setting"),
                        format!("setting {s} is outside [0, 1], the range of a pot"),
                    );
                } else {
                    let units = s * 10_000.0;
                    if (units - units.round()).abs() > 1e-6 {
                        cx.elem(
                            id,
                            n,
                            Some("setting"),
                            format!(
                                "setting {s} has more than 4 decimals; a pot is set to 4 \
                                 (e.g. {s:.4})"
                            ),
                        );
                    }
                }
            }
        }
        Element::Gain { gain, .. } => {
            finite_elem(cx, id, n, "gain", *gain);
            if scaled {
                cx.elem(
                    id,
                    n,
                    None,
                    "a free Gain belongs to unscaled patches; on a scaled patch use a pot \
                     and an amplifier input of gain 1 or 10",
                );
            }
        }
        Element::Dfg { points, .. } => {
            let mut finite = true;
            for (i, &(x, y)) in points.iter().enumerate() {
                let f = format!("points[{i}]");
                if let Some(bad) = [x, y].into_iter().find(|v| !v.is_finite()) {
                    finite = false;
                    cx.elem(
                        id,
                        n,
                        Some(&f),
                        format!("breakpoint ({x}, {y}): {bad} is not a finite number"),
                    );
                }
            }
            if points.len() < 2 {
                cx.elem(
                    id,
                    n,
                    Some("points"),
                    format!(
                        "{} breakpoint(s): a function generator needs at least 2",
                        points.len()
                    ),
                );
            }
            if finite {
                for (i, w) in points.windows(2).enumerate() {
                    if let [(x0, _), (x1, _)] = w {
                        if x1 <= x0 {
                            cx.elem(
                                id,
                                n,
                                Some(&format!("points[{}]", i + 1)),
                                format!(
                                    "breakpoint inputs must increase strictly: {x1} follows {x0}"
                                ),
                            );
                        }
                    }
                }
            }
            if scaled && points.len() > 11 {
                cx.elem(
                    id,
                    n,
                    Some("points"),
                    format!(
                        "{} segments: a diode function generator of a scaled patch has at \
                         most 10 (11 points)",
                        points.len() - 1
                    ),
                );
            }
        }
        Element::Limiter { lo, hi, .. } | Element::DeadZone { lo, hi, .. } => {
            let a = finite_elem(cx, id, n, "lo", *lo);
            let b = finite_elem(cx, id, n, "hi", *hi);
            if a && b && lo >= hi {
                cx.elem(
                    id,
                    n,
                    Some("lo"),
                    format!("lo ({lo}) must be below hi ({hi})"),
                );
            }
        }
        Element::Inverter { .. }
        | Element::Multiplier { .. }
        | Element::Divider { .. }
        | Element::Root { .. }
        | Element::Function { .. } => {}
    }
}

fn machine(cx: &mut Ctx, patch: &Patch) {
    let m = &patch.machine;
    positive_top(
        cx,
        "machine.reference",
        "the reference (machine unit)",
        m.reference,
    );
    positive_top(cx, "machine.time_scale", "the time scale", m.time_scale);
    if let Some(im) = &m.imperfections {
        if m.kind == crate::patch::PatchKind::Unscaled {
            cx.top(
                "machine.imperfections",
                "the imperfect machine needs a scaled patch: its offsets and noise are volts",
            );
        }
        for &(field, kind) in crate::patch::IMPERFECTION_FIELDS {
            let path = format!("machine.imperfections.{field}");
            let Some(v) = im.number(field) else { continue };
            match kind {
                ImperfectionField::Interval => {
                    positive_top(cx, &path, &format!("the {}", field.replace('_', " ")), v)
                }
                _ => {
                    if finite_top(cx, &path, v) && v < 0.0 {
                        cx.top(&path, format!("{field} must not be negative, not {v}"));
                    }
                }
            }
        }
    }
    if m.kind == crate::patch::PatchKind::Unscaled
        && m.model == crate::patch::MachineModel::Realistic
    {
        cx.top(
            "machine.model",
            "a realistic (saturating) machine needs a scaled patch: an unscaled patch's signals are problem variables, with no machine limits".to_string(),
        );
    }
}

fn run(cx: &mut Ctx, patch: &Patch) {
    let r = &patch.run;
    if r.max_steps == Some(0) {
        cx.top(
            "run.max_steps",
            "the step budget must be at least 1 (leave it out for the default, 10⁸)",
        );
    }
    match &r.method {
        Method::Rk4 { step } => positive_top(cx, "run.method.step", "the step", *step),
        Method::DormandPrince {
            rtol,
            atol,
            max_step,
            beta,
        }
        | Method::Dop853 {
            rtol,
            atol,
            max_step,
            beta,
        } => {
            positive_top(cx, "run.method.rtol", "the relative tolerance", *rtol);
            positive_top(cx, "run.method.atol", "the absolute tolerance", *atol);
            if let Some(h) = max_step {
                positive_top(cx, "run.method.max_step", "the largest step", *h);
            }
            if !crate::patch::BETA_RANGE.contains(beta) {
                cx.top(
                    "run.method.beta",
                    format!(
                        "the step control's beta must be within 0 to 0.2 (0, the default: the \
                         last attempt's error alone; Hairer's DOPRI5 uses 0.04), not {beta}"
                    ),
                );
            }
        }
    }
    positive_top(cx, "run.duration", "the duration", r.duration);
    positive_top(
        cx,
        "run.record_interval",
        "the record interval",
        r.record_interval,
    );
    let mut prev: Option<f64> = None;
    for (i, ch) in r.schedule.iter().enumerate() {
        let path = format!("run.schedule[{i}].at");
        if !finite_top(cx, &path, ch.at) {
            continue;
        }
        if ch.at < 0.0 || (r.duration.is_finite() && ch.at > r.duration) {
            cx.top(
                &path,
                format!(
                    "mode change at {} is outside the run [0, {}]",
                    ch.at, r.duration
                ),
            );
        }
        if let Some(p) = prev {
            if ch.at <= p {
                cx.top(
                    &path,
                    format!(
                        "mode changes must be in increasing time: {} follows {p}",
                        ch.at
                    ),
                );
            }
        }
        prev = Some(ch.at);
    }
    if let Some(msg) = too_many_samples(r) {
        cx.top("run.record_interval", msg);
    }
    if let Some(rep) = &r.repetitive {
        positive_top(
            cx,
            "run.repetitive.period",
            "the repetition period",
            rep.period,
        );
        if rep.count == 0 {
            cx.top(
                "run.repetitive.count",
                "the repetition count must be at least 1",
            );
        }
    }
}

/// The most samples a run records by default: 10⁷, 80 MB a trace. The
/// record is kept in memory, and a run that would record more is nearly
/// always a mistyped interval (`1e-9` for `1e-3`).
pub const DEFAULT_MAX_SAMPLES: u64 = 10_000_000;

/// The environment variable that changes [`DEFAULT_MAX_SAMPLES`].
pub const MAX_SAMPLES_VAR: &str = "ANACOMP_MAX_SAMPLES";

/// The sample limit in force: `ANACOMP_MAX_SAMPLES` if set to a whole
/// number, else [`DEFAULT_MAX_SAMPLES`].
pub fn max_samples() -> u64 {
    super::fsio::limit_from_env(MAX_SAMPLES_VAR, DEFAULT_MAX_SAMPLES)
}

/// The samples a run of these settings records, `duration /
/// record_interval` (over each period of a repetitive run, times the
/// count; the first sample is not counted). `None` for settings that are not
/// positive numbers (reported on their own).
pub fn expected_samples(r: &crate::patch::RunSettings) -> Option<f64> {
    let (span, times) = match &r.repetitive {
        Some(rep) => (rep.period, f64::from(rep.count)),
        None => (r.duration, 1.0),
    };
    let ok = |v: f64| v.is_finite() && v > 0.0;
    (ok(span) && ok(r.record_interval)).then(|| span / r.record_interval * times)
}

/// The message of a run that would record more than [`max_samples`], if it
/// would. Checked before a run starts (`check`, `run --duration`, the
/// server), so that a mistyped interval fails at once.
pub fn too_many_samples(r: &crate::patch::RunSettings) -> Option<String> {
    let n = expected_samples(r)?;
    let limit = max_samples();
    (n > limit as f64).then(|| {
        format!(
            "the run would record {n:.3e} samples (one every {} s), more than the {limit} anacomp keeps: \
             a longer record_interval or a shorter duration, or set {MAX_SAMPLES_VAR} to raise the limit",
            r.record_interval
        )
    })
}

fn recorder(cx: &mut Ctx, patch: &Patch, known: &HashSet<&str>) {
    let mut labels: HashMap<&str, usize> = HashMap::new();
    for (i, t) in patch.record.iter().enumerate() {
        let label = format!("record[{i}].label");
        if t.label.is_empty() {
            cx.top(&label, "the trace label is empty");
        } else if let Some(j) = labels.get(t.label.as_str()) {
            cx.top(
                &label,
                format!("trace label `{}` is already used by record[{j}]", t.label),
            );
        } else {
            labels.insert(&t.label, i);
        }
        let signal = format!("record[{i}].signal");
        if t.signal.is_empty() {
            cx.top(&signal, "unconnected: the trace's signal id is empty");
        } else if !known.contains(t.signal.as_str()) {
            cx.top(
                &signal,
                format!("unknown signal `{}`: no element has this id", t.signal),
            );
        }
        finite_top(cx, &format!("record[{i}].factor"), t.factor);
    }
    for (i, p) in patch.xy.iter().enumerate() {
        for (axis, l) in [("x", &p.x), ("y", &p.y)] {
            if !labels.contains_key(l.as_str()) {
                cx.top(
                    &format!("xy[{i}].{axis}"),
                    format!("no trace has the label `{l}`"),
                );
            }
        }
    }
}
