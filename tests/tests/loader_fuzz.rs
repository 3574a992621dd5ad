//! Fuzzing the loader and the formula parser: arbitrary strings, random TOML documents,
//! and the repository's spec files with random lines deleted, duplicated or swapped and
//! random values or names replaced, fed to `Spec::parse` and to
//! `aftc_core::expr::parse::{parse_expr, parse_condition, parse_interval}` (and
//! `lower_str`). None may panic; an error must be located inside the text it is about
//! (`file:line:col: field: message` with a real line and column, a span on character
//! boundaries), and a spec that loads must also lower into a program and generate code.
//!
//! Inputs are kept small (formulas of at most a few hundred terms): a formula chaining a few
//! thousand binary operators overflows the stack of a test thread in `lower`, which is an
//! abort, not a panic; that is reported separately rather than fuzzed here.
//!
//! The code that mutated specs generate is also built by the real compiler: one crate, a
//! module per spec, one `cargo check`.

use aftc_core::expr::Graph;
use aftc_core::expr::lower::lower_str;
use aftc_core::expr::parse::{parse_condition, parse_expr, parse_interval};
use aftc_core::program::Program;
use aftc_core::spec::{LI2023, Spec, SpecError};
use aftc_tests::proptest_config as config;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::TestCaseError;

const PENDULUM: &str = include_str!("../specs/pendulum.toml");
const DESAI: &str = include_str!("../../aftc-core/specs/desai2001.toml");
const CHAIN: &str = include_str!("../specs/unicycle_chain.toml");
const FILE: &str = "fuzz.toml";

/// The error is located inside `text` and reads `file:line:col: field: message`.
fn check_error(text: &str, e: &SpecError) -> Result<(), TestCaseError> {
    let lines = text.split('\n').count();
    prop_assert_eq!(&e.file, FILE);
    prop_assert!(
        e.line >= 1 && e.line <= lines,
        "line {} of a {lines}-line text: {e}",
        e.line
    );
    let line_len = text
        .split('\n')
        .nth(e.line - 1)
        .map_or(0, |l| l.chars().count());
    prop_assert!(
        e.col >= 1 && e.col <= line_len + 1,
        "column {} of a {line_len}-character line: {e}",
        e.col
    );
    prop_assert!(
        e.span.start <= e.span.end && e.span.end <= text.len(),
        "span {:?} of a {}-byte text: {e}",
        e.span,
        text.len()
    );
    prop_assert!(
        !e.field.is_empty() && !e.message.is_empty(),
        "empty field or message: {e:?}"
    );
    let shown = e.to_string();
    let prefix = format!("{FILE}:{}:{}: {}: ", e.line, e.col, e.field);
    prop_assert!(
        shown.starts_with(&prefix),
        "`{shown}` does not start with `{prefix}`"
    );
    Ok(())
}

/// Loads `text`; a spec that loads and lowers must generate Rust, an error must be located.
fn load(text: &str) -> Result<bool, TestCaseError> {
    match Spec::parse(text, FILE) {
        Ok(spec) => {
            let _ = spec.param_table(None, &[]);
            if let Ok(prog) = Program::new(&spec) {
                let _ = prog.fingerprint();
                // What `controller!` does: the generated text must be Rust tokens and items.
                let code = aftc_core::codegen::generate_pretty(&spec);
                prop_assert!(
                    code.is_ok(),
                    "a spec that loads and lowers generates no Rust: {}\n{text}",
                    code.unwrap_err()
                );
            }
            Ok(true)
        }
        Err(e) => check_error(text, &e).map(|()| false),
    }
}

/// The formula parsers never panic, and their error spans lie on character boundaries.
fn parse_all(text: &str) -> Result<(), TestCaseError> {
    let spans = [
        parse_expr(text).err().map(|e| e.span),
        parse_condition(text).err().map(|e| e.span),
        parse_interval(text).err().map(|e| e.span),
        lower_str(&mut Graph::new(), text).err().map(|e| e.span),
    ];
    for span in spans.into_iter().flatten() {
        prop_assert!(
            span.start <= span.end && span.end <= text.len(),
            "span {span:?} of `{text}`"
        );
        prop_assert!(
            text.is_char_boundary(span.start) && text.is_char_boundary(span.end),
            "span {span:?} of `{text}` splits a character"
        );
    }
    Ok(())
}

/// Tokens of the expression language, and near misses.
fn formula_tokens() -> impl Strategy<Value = String> {
    let tok = prop_oneof![
        Just("x"),
        Just("y"),
        Just("t"),
        Just("1"),
        Just("2.5"),
        Just(".5"),
        Just("1e3"),
        Just("1e"),
        Just("1e+"),
        Just("1.2.3"),
        Just("9e999"),
        Just("("),
        Just(")"),
        Just(","),
        Just("+"),
        Just("-"),
        Just("*"),
        Just("/"),
        Just("^"),
        Just("<"),
        Just("<="),
        Just(">"),
        Just(">="),
        Just("["),
        Just("]"),
        Just("sin"),
        Just("atan2"),
        Just("min"),
        Just("d"),
        Just("pi"),
        Just("inf"),
        Just(" "),
        Just("é"),
        Just("$"),
        Just("_"),
    ];
    proptest::collection::vec(tok, 0..40).prop_map(|v| v.concat())
}

/// Identifiers that occur in `text` (the vocabulary of a spec, for meaningful mutations).
fn words(text: &str) -> Vec<String> {
    let mut out: Vec<String> = text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| {
            w.chars()
                .next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        })
        .map(str::to_string)
        .collect();
    out.sort();
    out.dedup();
    out
}

/// A formula over the names of a spec: names, numbers, operators, calls (sometimes with the
/// wrong number of arguments), `d(…)`.
fn spec_formula(names: Vec<String>) -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => proptest::sample::select(names),
        1 => Just("t".to_string()),
        1 => (-50i32..50).prop_map(|k| format!("{}", f64::from(k) / 4.0)),
    ];
    leaf.prop_recursive(3, 12, 3, |e| {
        prop_oneof![
            (
                e.clone(),
                e.clone(),
                proptest::sample::select(vec!["+", "-", "*", "/", "^"])
            )
                .prop_map(|(a, b, op)| format!("({a}){op}({b})")),
            (
                proptest::sample::select(vec![
                    "sin", "exp", "sqrt", "atan2", "min", "d", "barrier", "delta", "ppf", "nope"
                ]),
                proptest::collection::vec(e.clone(), 0..4)
            )
                .prop_map(|(f, a)| format!("{f}({})", a.join(", "))),
            e.clone().prop_map(|a| format!("-{a}")),
        ]
    })
}

/// A TOML value as text, for replacing a value in a spec.
fn toml_value(names: Vec<String>) -> impl Strategy<Value = String> {
    let scalar = prop_oneof![
        3 => spec_formula(names.clone()).prop_map(|s| format!("{s:?}")),
        1 => formula_tokens().prop_map(|s| format!("{s:?}")),
        1 => (-1e6f64..1e6).prop_map(|v| format!("{v:?}")),
        1 => (-5i64..50).prop_map(|v| v.to_string()),
        1 => proptest::sample::select(vec![
            "nan", "inf", "-inf", "0", "-0.0", "1e308", "99999999999999999999", "true", "false", "1979-05-27",
            "\"\"", "\"(0, 1]\"", "\"[0, inf)\"", "\"(a, b\"", "\"0 < l_min < l_max\"", "\"holds\"", "[]", "{}",
        ]).prop_map(str::to_string),
        1 => proptest::sample::select(names).prop_map(|n| format!("{n:?}")),
    ];
    scalar.prop_recursive(2, 8, 4, |v| {
        prop_oneof![
            proptest::collection::vec(v.clone(), 0..5).prop_map(|a| format!("[{}]", a.join(", "))),
            proptest::collection::vec(
                (
                    proptest::sample::select(vec![
                        "body", "eq", "init", "rate", "value", "args", "domain", "bound",
                        "healthy", "within", "unit", "x"
                    ]),
                    v
                ),
                0..4
            )
            .prop_map(|kv| format!(
                "{{ {} }}",
                kv.iter()
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        ]
    })
}

/// One change to a spec file's lines.
#[derive(Clone, Debug)]
enum Mutation {
    Delete(Index),
    Duplicate(Index),
    Swap(Index, Index),
    /// Replace the value of a `key = value` line.
    Value(Index, String),
    /// Replace one identifier or number on a line by another name or a formula.
    Word(Index, Index, String),
    Insert(Index, String),
}

fn mutation(names: Vec<String>) -> impl Strategy<Value = Mutation> {
    let idx = any::<Index>;
    prop_oneof![
        3 => idx().prop_map(Mutation::Delete),
        1 => idx().prop_map(Mutation::Duplicate),
        1 => (idx(), idx()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        4 => (idx(), toml_value(names.clone())).prop_map(|(a, v)| Mutation::Value(a, v)),
        4 => (idx(), idx(), prop_oneof![proptest::sample::select(names.clone()), spec_formula(names.clone())]).prop_map(|(a, b, w)| Mutation::Word(a, b, w)),
        1 => (idx(), (proptest::sample::select(names.clone()), toml_value(names))).prop_map(|(a, (k, v))| Mutation::Insert(a, format!("{k} = {v}"))),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in muts {
        if lines.is_empty() {
            break;
        }
        match m {
            Mutation::Delete(i) => {
                lines.remove(i.index(lines.len()));
            }
            Mutation::Duplicate(i) => {
                let k = i.index(lines.len());
                lines.insert(k, lines[k].clone());
            }
            Mutation::Swap(a, b) => {
                let (a, b) = (a.index(lines.len()), b.index(lines.len()));
                lines.swap(a, b);
            }
            Mutation::Value(i, v) => {
                // Among the `key = value` lines, pick one.
                let kv: Vec<usize> = (0..lines.len())
                    .filter(|&k| lines[k].contains(" = "))
                    .collect();
                if let Some(&k) = kv.get(i.index(kv.len().max(1))) {
                    let key = lines[k].split(" = ").next().unwrap_or_default().to_string();
                    lines[k] = format!("{key} = {v}");
                }
            }
            Mutation::Word(i, j, w) => {
                let k = i.index(lines.len());
                let line = &lines[k];
                let spans: Vec<(usize, usize)> = word_spans(line);
                if !spans.is_empty() {
                    let (a, b) = spans[j.index(spans.len())];
                    lines[k] = format!("{}{w}{}", &line[..a], &line[b..]);
                }
            }
            Mutation::Insert(i, l) => {
                let k = i.index(lines.len() + 1);
                lines.insert(k, l.clone());
            }
        }
    }
    lines.join("\n")
}

/// Byte ranges of identifiers and numbers on a line.
fn word_spans(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'.' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_' || b[i] == b'.') {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// A random TOML document: sections and subsections named like a spec's, random entries.
fn toml_document() -> impl Strategy<Value = String> {
    let names: Vec<String> = ["x", "t", "l_min", "l_max", "v", "omega", "s", "barrier"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let section = proptest::sample::select(vec![
        "meta",
        "formation",
        "params",
        "functions",
        "reference",
        "plant",
        "plant.leader",
        "plant.params",
        "plant.signals",
        "plant.states",
        "faults",
        "faults.channels",
        "controller",
        "controller.signals",
        "controller.states",
        "controller.outputs",
        "controller.fuzzy",
        "modes.a",
        "requires",
        "[claims]",
        "[faults.windows]",
        "bogus",
    ]);
    let key = proptest::sample::select(vec![
        "name",
        "title",
        "followers",
        "follows",
        "measures",
        "x",
        "v",
        "l_min",
        "l_max",
        "body",
        "eq",
        "args",
        "period",
        "basis",
        "leader",
        "1",
        "\"quoted key\"",
        "a.b",
    ]);
    let entry = (key, toml_value(names)).prop_map(|(k, v)| format!("{k} = {v}"));
    let table = (section, proptest::collection::vec(entry, 0..5))
        .prop_map(|(s, es)| format!("[{s}]\n{}", es.join("\n")));
    proptest::collection::vec(table, 0..8).prop_map(|ts| ts.join("\n"))
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn arbitrary_strings_never_panic(text in any::<String>()) {
        load(&text)?;
        parse_all(&text)?;
    }

    #[test]
    fn spec_like_strings_never_panic(text in "[\\[\\]{}=\"'., #\n a-z_0-9+*/^()<>-]{0,300}") {
        load(&text)?;
        parse_all(&text)?;
    }

    #[test]
    fn formula_token_soup_never_panics(text in formula_tokens()) {
        parse_all(&text)?;
    }

    #[test]
    fn random_toml_documents_never_panic(text in toml_document()) {
        load(&text)?;
    }
}

proptest! {
    #![proptest_config(config(384))]

    #[test]
    fn mutated_pendulum_spec_never_panics(muts in proptest::collection::vec(mutation(words(PENDULUM)), 1..4)) {
        load(&apply(PENDULUM, &muts))?;
    }
}

proptest! {
    #![proptest_config(config(192))]

    #[test]
    fn mutated_paper_spec_never_panics(muts in proptest::collection::vec(mutation(words(LI2023)), 1..4)) {
        load(&apply(LI2023, &muts))?;
    }
}

/// The mutations are not vacuous: they break the spec in many different places (and some
/// mutated specs still load).
#[test]
fn mutations_reach_many_fields() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[3; 32]),
    );
    let strategy = proptest::collection::vec(mutation(words(PENDULUM)), 1..3);
    let mut fields = std::collections::BTreeSet::new();
    let mut loaded = 0;
    for _ in 0..200 {
        let muts = strategy.new_tree(&mut runner).unwrap().current();
        match Spec::parse(&apply(PENDULUM, &muts), FILE) {
            Ok(_) => loaded += 1,
            Err(e) => {
                fields.insert(
                    e.field
                        .split(['.', '['])
                        .next()
                        .unwrap_or_default()
                        .to_string(),
                );
            }
        }
    }
    eprintln!(
        "{loaded} of 200 mutated specs load; errors in {} top-level fields: {fields:?}",
        fields.len()
    );
    assert!(
        loaded > 0 && loaded < 200,
        "{loaded} of 200 mutated specs load"
    );
    assert!(fields.len() >= 8, "errors only in {fields:?}");
}

#[test]
fn the_unmutated_specs_load() {
    assert!(load(PENDULUM).unwrap());
    assert!(load(LI2023).unwrap());
}

/// How many mutated specs that load and lower [`generated_code_builds`] compiles.
const BUILT: usize = 40;

/// Mutated specs (of the pendulum, the paper, and both writings of the l–ψ formation) that
/// load and lower generate Rust that the real compiler accepts: their modules, one per
/// spec, in one crate that depends on `aftc-core` as the generated code does, checked by
/// `cargo check` in the test's scratch directory (the workspace's lock file pins the same
/// dependencies). The mutations are drawn from a fixed seed, so a failure names a spec
/// that reproduces.
#[test]
fn generated_code_builds() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(ProptestConfig::default(), rng);
    let bases = [PENDULUM, LI2023, DESAI, CHAIN];
    let (mut modules, mut texts) = (Vec::new(), Vec::new());
    for k in 0..4000 {
        if modules.len() == BUILT {
            break;
        }
        let base = bases[k % bases.len()];
        let muts = proptest::collection::vec(mutation(words(base)), 1..4)
            .new_tree(&mut runner)
            .unwrap()
            .current();
        let text = apply(base, &muts);
        let Ok(spec) = Spec::parse(&text, FILE) else {
            continue;
        };
        if Program::new(&spec).is_err() {
            continue;
        }
        let code = aftc_core::codegen::generate_pretty(&spec)
            .unwrap_or_else(|e| panic!("a spec that loads generates no Rust: {e}\n{text}"));
        modules.push(format!("pub mod case_{} {{\n{code}\n}}\n", modules.len()));
        texts.push(text);
    }
    assert_eq!(modules.len(), BUILT, "too few mutated specs load");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("generated_code_builds");
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let core = root.join("aftc-core").canonicalize().unwrap();
    let manifest = format!(
        "[package]\nname = \"generated-code-builds\"\nversion = \"0.0.0\"\nedition = \"2024\"\n\n\
         [lib]\npath = \"lib.rs\"\n\n[dependencies]\naftc-core = {{ path = {:?}, default-features = false }}\n\n[workspace]\n",
        core.display().to_string()
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
    std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
    std::fs::write(dir.join("lib.rs"), modules.concat()).unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["check", "--offline", "--quiet", "--message-format=short"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .output()
        .unwrap();
    let errors = String::from_utf8_lossy(&out.stderr);
    // The spec of the first error: the module whose lines hold the error's line.
    let line = errors
        .split("lib.rs:")
        .nth(1)
        .and_then(|r| r.split(':').next())
        .and_then(|n| n.parse::<usize>().ok());
    let mut first = 1;
    let case = line.and_then(|l| {
        modules.iter().position(|m| {
            first += m.lines().count();
            l < first
        })
    });
    assert!(
        out.status.success(),
        "the generated code does not build:\n{errors}\n{}",
        case.map_or_else(String::new, |k| format!(
            "the spec of case_{k}:\n{}",
            texts[k]
        ))
    );
}
