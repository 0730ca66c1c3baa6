//! Randomised robustness tests ("fuzzing" on stable Rust, with proptest):
//!
//! 1. `model_loader_survives_mutations`: the model JSON loader, its
//!    validation, the assembly and a static solve on random mutations of the
//!    embedded default model (deleted fields, numbers replaced by 0, negative,
//!    1e300, NaN-like tokens, changed types, duplicated array entries, random
//!    node numbers, truncated text, flipped and inserted bytes). Never a
//!    panic; every refusal an `Err` with a message, every `ModelError` names
//!    its field.
//! 2. `state_deserializer_survives_mutations`: `fmi2DeSerializeFMUstate`
//!    through the C ABI on random mutations of a valid serialized state (bit
//!    flips, truncation, inserted/deleted bytes, JSON-aware edits: numbers,
//!    array lengths, field names, deleted fields, types, the mode). Never
//!    fmi2Fatal or a panic, never fmi2OK with a non-finite Real; a damaged
//!    state is either refused with fmi2Error, or fmi2SetFMUstate, fmi2DoStep
//!    and fmi2GetReal of every Real succeed with finite values. When the
//!    blob carries this build's checksum line (UUID v5 of the JSON), half of
//!    the cases are re-signed after editing, so that the validation behind
//!    the checksum is fuzzed too (a re-signed state is one "written by hand":
//!    it may be accepted and then fail to step, but never with fmi2Fatal or
//!    fmi2OK and a non-finite value).
//!    `state_bit_flip_census`: fixed-seed single-bit flips, prints how many
//!    were accepted and how many of those changed the outputs by > 1e-3
//!    (relative, per output, scale at least 1e-12), as damaged and re-signed,
//!    and asserts that no damaged flip is accepted (needs the checksum).
//! 3. `random_call_sequences`: random sequences (up to 42 calls) of
//!    SetupExperiment, Enter/ExitInitializationMode, Set/Get of Real,
//!    Integer, Boolean and String with random and invalid value references
//!    and values (NaN, inf, 1e300, negative, 0, ...), fmi2DoStep with right or
//!    wrong t and h from -1e-3 to 0.02 (NaN, inf, 0, 1e-15 too), Terminate,
//!    Reset and Get/Set/FreeFMUstate, on both drives. After every fmi2DoStep
//!    all Reals are read, as a master does. Never fmi2Fatal or a panic;
//!    every read that returns fmi2OK gives finite values (and Booleans 0/1,
//!    strings non-NULL UTF-8); after the sequence, whatever errors it had,
//!    fmi2Reset gives a usable instance (initialise, a step, finite outputs)
//!    and fmi2FreeFMUstate/fmi2FreeInstance end it. Which calls succeed is
//!    not asserted.
//!
//! Bounded run (part of the test command; about 21 s on one core in release):
//!     cargo test --release --test fuzz
//! Longer runs: the number of cases of every property from `FUZZ_CASES`, or
//! per property `FUZZ_CASES_MODEL`, `FUZZ_CASES_STATE`, `FUZZ_CASES_CALLS`,
//! `FUZZ_BITFLIPS` (the census; default 300). Statistics with `--nocapture`:
//!     FUZZ_CASES=20000 cargo test --release --test fuzz -- --nocapture
//!     FUZZ_CASES_CALLS=5000 cargo test --release --test fuzz random_call_sequences -- --nocapture
//! (a case costs about 0.5 ms in property 1, 1.5 ms in 2, 25 ms in 3.)
//! Seeds: proptest's `PROPTEST_RNG_SEED=<u64>` fixes the random properties
//! (otherwise random per run); `FUZZ_SEED=<u64>` the census (default fixed).
//! `FUZZ_VERBOSE=1` prints every case before it runs (to name the input of
//! an abort, which no test can catch). No regression file is written
//! (failure persistence off): a failure prints its shrunk input.
//!
//! Harness-side limits (counted and printed; each hides a possible finding,
//! reported in the output rather than failing): models of more than
//! `MAX_VALIDATE_NODES` nodes are not validated (validation allocates per
//! node without a bound: a `count` of 1e12 takes all memory, see the ignored
//! `huge_element_count_reproducer`), models of more than `MAX_ASSEMBLY_NODES`
//! are not assembled (time); no fmi2DoStep is taken that would need more than
//! `MAX_INTERNAL_STEPS` Newmark steps (time); `model_file` only names files
//! this test writes, or none (reading /dev/zero would never end).

use drivetrain::assembly::{Assembly, OperatingPoint};
use drivetrain::elements::bearing::BearingKind;
use drivetrain::fmi::abi::*;
use drivetrain::fmi::variables::{Causality, StartValue, VariableTable};
use drivetrain::model::{Drive, Model, ModelError, DEFAULT_MODEL_JSON};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::Value;
use std::cell::RefCell;
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;
use std::time::Instant;

// ---------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------

/// Default case counts: the whole file in about 21 s on one core (release).
const CASES_MODEL: u32 = 10_000;
const CASES_STATE: u32 = 3000;
const CASES_CALLS: u32 = 400;
const BITFLIPS: u32 = 300;

const MAX_VALIDATE_NODES: usize = 100_000;
const MAX_ASSEMBLY_NODES: usize = 300;
const MAX_INTERNAL_STEPS: f64 = 20_000.0;

fn env_u64(names: &[&str]) -> Option<u64> {
    for n in names {
        if let Ok(v) = std::env::var(n) {
            return Some(v.trim().parse().unwrap_or_else(|_| panic!("{n}={v:?}: not a non-negative integer")));
        }
    }
    None
}

fn cases(specific: &str, default: u32) -> u32 {
    env_u64(&[specific, "FUZZ_CASES"]).map_or(default, |n| n.min(u32::MAX as u64) as u32)
}

fn verbose() -> bool {
    std::env::var_os("FUZZ_VERBOSE").is_some_and(|v| v != "0")
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        // Only this file may be created in tests/: no regression files.
        failure_persistence: None,
        max_shrink_iters: 2048,
        ..Config::default()
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "(no message)".into())
}

/// Runs `f`, turning a panic into a test failure that names `what`.
fn no_panic<T>(what: impl FnOnce() -> String, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| TestCaseError::fail(format!("PANIC in {}: {}", what(), panic_message(&*p))))
}

/// Runs a property; on failure panics with proptest's report (the shrunk input).
fn run<S: Strategy>(name: &str, cases: u32, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>) -> f64
where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::new(config(cases));
    let t0 = Instant::now();
    let result = runner.run(&strategy, |v| {
        if verbose() {
            eprintln!("[{name}] case: {v:?}");
        }
        test(v)
    });
    let secs = t0.elapsed().as_secs_f64();
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
    secs
}

// ---------------------------------------------------------------------------
// JSON paths and value mutations (shared by properties 1 and 2)
// ---------------------------------------------------------------------------

#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Idx(usize),
}

fn path_str(p: &[Seg]) -> String {
    let mut s = String::new();
    for seg in p {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Idx(i) => s.push_str(&format!("[{i}]")),
        }
    }
    if s.is_empty() {
        "(root)".into()
    } else {
        s
    }
}

/// Every node of `v` with its path (the root has the empty path), in
/// document order; `elements = false` skips the insides of arrays of numbers.
fn walk(v: &Value, cur: &mut Vec<Seg>, elements: bool, f: &mut dyn FnMut(&[Seg], &Value)) {
    f(cur, v);
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                cur.push(Seg::Key(k.clone()));
                walk(x, cur, elements, f);
                cur.pop();
            }
        }
        Value::Array(a) => {
            if elements || !a.iter().all(Value::is_number) {
                for (i, x) in a.iter().enumerate() {
                    cur.push(Seg::Idx(i));
                    walk(x, cur, elements, f);
                    cur.pop();
                }
            }
        }
        _ => {}
    }
}

fn paths_where(v: &Value, elements: bool, pred: impl Fn(&[Seg], &Value) -> bool) -> Vec<Vec<Seg>> {
    let mut out = Vec::new();
    walk(v, &mut Vec::new(), elements, &mut |p, x| {
        if pred(p, x) {
            out.push(p.to_vec())
        }
    });
    out
}

fn at_mut<'a>(v: &'a mut Value, p: &[Seg]) -> Option<&'a mut Value> {
    let mut cur = v;
    for seg in p {
        cur = match (seg, cur) {
            (Seg::Key(k), Value::Object(m)) => m.get_mut(k)?,
            (Seg::Idx(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// Removes the node at `p` from its parent.
fn remove_at(v: &mut Value, p: &[Seg]) -> bool {
    let Some((last, parent)) = p.split_last() else { return false };
    match (last, at_mut(v, parent)) {
        (Seg::Key(k), Some(Value::Object(m))) => m.shift_remove(k).is_some(),
        (Seg::Idx(i), Some(Value::Array(a))) if *i < a.len() => {
            a.remove(*i);
            true
        }
        _ => false,
    }
}

/// Tokens that are not JSON values, or JSON values serde_json may trip on,
/// inserted verbatim into the text.
const RAW: &[&str] = &[
    "NaN",
    "-NaN",
    "Infinity",
    "-Infinity",
    "inf",
    "1e400",
    "-1e400",
    "1e-400",
    "-0",
    "-0.0",
    "1E+2",
    "00",
    "01",
    "1.",
    ".5",
    "+1",
    "0x10",
    "18446744073709551616",
    "-9223372036854775809",
    "99999999999999999999999999999999999999999",
    "1e308",
    "2.5e-323",
    "\"NaN\"",
    "\"1e-5\"",
    "1,",
    "]",
    "\"\\ud800\"",
];

const UINTS: &[u64] =
    &[0, 1, 2, 3, 5, 6, 7, 20, 23, 26, 27, 28, 29, 34, 54, 55, 56, 57, 100, 1000, 65_536, 4_294_967_295, 4_294_967_296, 1 << 53, u64::MAX];
const INTS: &[i64] = &[-1, -2, -56, -1_000_000, i64::MIN];
const STRS: &[&str] =
    &["", "NaN", "inf", "-Infinity", "12", "1e-5", "right", "left", "Roller", "StepComplete", "x\u{0}y", "\u{e9}\u{1F600}"];
const SCALES: &[f64] = &[-1.0, 0.0, 2.0, 10.0, 1e6, 1e-6, 0.5, 1.0 + 1e-9, 1.0 - 1e-9, 1e300, 1e-300];

/// Structured values (to add optional blocks or replace by another shape).
const TEMPLATES: &[&str] = &[
    r#"{"alpha_1_s": 0.0, "beta_s": 1e-5}"#,
    r#"{"alpha_1_s": 1.0, "beta_s": -1e-5}"#,
    r#"[{"node": 10, "mass_kg": 5.0, "polar_inertia_kg_m2": 0.1, "diametral_inertia_kg_m2": 0.05}]"#,
    r#"[{"node": 23, "mass_kg": 5.0, "polar_inertia_kg_m2": 0.1, "diametral_inertia_kg_m2": 0.05}]"#,
    r#"{"diameter_m": 0.05, "length_m": 0.025, "radial_clearance_m": 0.0001, "viscosity_pa_s": 0.07}"#,
    r#"{"kxx_n_m": 1e8, "kxy_n_m": 0.0, "kyx_n_m": 0.0, "kyy_n_m": 1e8, "cxx_n_s_m": 0.0, "cxy_n_s_m": 0.0, "cyx_n_s_m": 0.0, "cyy_n_s_m": 0.0}"#,
    r#"{"count": 3, "length_m": 0.05, "outer_diameter_m": 0.05}"#,
    r#"[1, 2, 3]"#,
    r#"[[]]"#,
    r#"{"node": 1}"#,
];

#[derive(Clone, Debug)]
enum Repl {
    F(f64),
    U(u64),
    I(i64),
    Raw(usize),
    S(&'static str),
    B(bool),
    Null,
    Arr,
    Obj,
    T(usize),
}

fn special_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => prop::sample::select(&[
            0.0, -0.0, -1.0, 1.0, 0.5, 2.0, 1e300, -1e300, 1e-300, 5e-324, f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 1e-15, 1e-5,
            1e-3, 1e9, 1e12, 0.105, 0.85, 0.3490658503988659, 0.7, 0.8, 100.0, -100.0,
        ][..]),
        1 => -1e3f64..1e3,
        1 => prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
    ]
}

fn repl() -> impl Strategy<Value = Repl> {
    prop_oneof![
        5 => special_f64().prop_map(Repl::F),
        3 => prop::sample::select(UINTS).prop_map(Repl::U),
        1 => prop::sample::select(INTS).prop_map(Repl::I),
        3 => (0..RAW.len()).prop_map(Repl::Raw),
        1 => prop::sample::select(STRS).prop_map(Repl::S),
        1 => any::<bool>().prop_map(Repl::B),
        1 => Just(Repl::Null),
        1 => Just(Repl::Arr),
        1 => Just(Repl::Obj),
        1 => (0..TEMPLATES.len()).prop_map(Repl::T),
    ]
}

fn repl_value(r: &Repl) -> Value {
    match r {
        Repl::F(x) => serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number),
        Repl::U(u) => Value::from(*u),
        Repl::I(i) => Value::from(*i),
        Repl::Raw(k) => Value::String(format!("@@RAW{k}@@")),
        Repl::S(s) => Value::from(*s),
        Repl::B(b) => Value::Bool(*b),
        Repl::Null => Value::Null,
        Repl::Arr => Value::Array(vec![]),
        Repl::Obj => Value::Object(Default::default()),
        Repl::T(k) => serde_json::from_str(TEMPLATES[*k]).expect("template parses"),
    }
}

fn repl_str(r: &Repl) -> String {
    match r {
        Repl::Raw(k) => RAW[*k].to_string(),
        other => repl_value(other).to_string(),
    }
}

/// Serialises with the raw tokens substituted.
fn render(v: &Value, pretty: bool) -> String {
    let mut text = if pretty { serde_json::to_string_pretty(v).unwrap() } else { serde_json::to_string(v).unwrap() };
    if text.contains("@@RAW") {
        for (k, raw) in RAW.iter().enumerate() {
            text = text.replace(&format!("\"@@RAW{k}@@\""), raw);
        }
    }
    text
}

/// Byte-level edits of a text.
#[derive(Clone, Debug)]
enum ByteEdit {
    /// Keep the first `n·len` bytes.
    Truncate(Index),
    /// XOR a byte with a non-zero mask.
    Flip(Index, u8),
    /// Flip one bit.
    Bit(Index, u8),
    Insert(Index, u8),
    Delete(Index),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let interesting = prop_oneof![
        3 => prop::sample::select(&b"{}[],:\"\\0123456789-+.eE nN \t\n"[..]),
        1 => Just(0u8),
        1 => Just(0xffu8),
        1 => any::<u8>(),
    ];
    prop_oneof![
        2 => any::<Index>().prop_map(ByteEdit::Truncate),
        2 => (any::<Index>(), 1u8..=255).prop_map(|(i, m)| ByteEdit::Flip(i, m)),
        3 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| ByteEdit::Bit(i, b)),
        2 => (any::<Index>(), interesting).prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => any::<Index>().prop_map(ByteEdit::Delete),
    ]
}

fn apply_bytes(bytes: &mut Vec<u8>, e: &ByteEdit) -> String {
    let n = bytes.len();
    match e {
        ByteEdit::Truncate(i) => {
            let k = if n == 0 { 0 } else { i.index(n) };
            bytes.truncate(k);
            format!("truncate to {k} of {n} bytes")
        }
        ByteEdit::Flip(i, m) if n > 0 => {
            let k = i.index(n);
            let old = bytes[k];
            bytes[k] ^= m;
            format!("byte {k}: {:?} -> {:?}", old as char, bytes[k] as char)
        }
        ByteEdit::Bit(i, b) if n > 0 => {
            let k = i.index(n);
            let old = bytes[k];
            bytes[k] ^= 1 << b;
            format!("bit {b} of byte {k}: {:?} -> {:?}", old as char, bytes[k] as char)
        }
        ByteEdit::Insert(i, b) => {
            let k = i.index(n + 1);
            bytes.insert(k, *b);
            format!("insert {:?} at byte {k}", *b as char)
        }
        ByteEdit::Delete(i) if n > 0 => {
            let k = i.index(n);
            let old = bytes.remove(k);
            format!("delete {:?} at byte {k}", old as char)
        }
        _ => "(no-op on empty text)".into(),
    }
}

// ---------------------------------------------------------------------------
// Property 1: model loader and validation
// ---------------------------------------------------------------------------

const ADD_KEYS: &[&str] = &[
    "rated_input_speed_rad_s",
    "newmark_step_s",
    "generator_node",
    "constant_stiffness_n_m",
    "rayleigh_damping",
    "inertias",
    "journal",
    "linear",
    "inner_diameter_m",
    "phase_rad",
    "driver_hand",
    "damping_n_s_m",
    "count",
    "unknown_field",
];

#[derive(Clone, Debug)]
enum ModelEdit {
    /// Delete any field or array entry.
    Delete(Index),
    /// Replace any node by a value of any type.
    Replace(Index, Repl),
    /// Multiply a number.
    Scale(Index, f64),
    /// Replace a number by another (keeps the type: reaches validation).
    Number(Index, f64),
    /// A random node number in a `*node` field.
    Node(Index, Repl),
    /// Duplicate an array entry (in place, after itself).
    Duplicate(Index, Index),
    /// Rename a field.
    Rename(Index, &'static str),
    /// Add a field to an object.
    Add(Index, &'static str, Repl),
}

fn node_repl() -> impl Strategy<Value = Repl> {
    prop_oneof![
        6 => (0u64..=60).prop_map(Repl::U),
        2 => prop::sample::select(UINTS).prop_map(Repl::U),
        1 => prop::sample::select(INTS).prop_map(Repl::I),
        1 => prop::sample::select(&[1.5, 23.0, -1.0, 1e300][..]).prop_map(Repl::F),
        1 => (0..RAW.len()).prop_map(Repl::Raw),
    ]
}

fn model_edit() -> impl Strategy<Value = ModelEdit> {
    prop_oneof![
        3 => any::<Index>().prop_map(ModelEdit::Delete),
        6 => (any::<Index>(), repl()).prop_map(|(i, r)| ModelEdit::Replace(i, r)),
        3 => (any::<Index>(), prop::sample::select(SCALES)).prop_map(|(i, f)| ModelEdit::Scale(i, f)),
        5 => (any::<Index>(), special_f64()).prop_map(|(i, x)| ModelEdit::Number(i, x)),
        4 => (any::<Index>(), node_repl()).prop_map(|(i, r)| ModelEdit::Node(i, r)),
        3 => (any::<Index>(), any::<Index>()).prop_map(|(a, e)| ModelEdit::Duplicate(a, e)),
        1 => (any::<Index>(), prop::sample::select(&["_x", "X", "", " "][..])).prop_map(|(i, s)| ModelEdit::Rename(i, s)),
        2 => (any::<Index>(), prop::sample::select(ADD_KEYS), prop_oneof![3 => special_f64().prop_map(Repl::F), 1 => node_repl(), 2 => (0..TEMPLATES.len()).prop_map(Repl::T)])
            .prop_map(|(i, k, r)| ModelEdit::Add(i, k, r)),
    ]
}

#[derive(Clone, Debug)]
struct ModelCase {
    edits: Vec<ModelEdit>,
    pretty: bool,
    bytes: Vec<ByteEdit>,
}

fn model_case() -> impl Strategy<Value = ModelCase> {
    (
        prop::collection::vec(model_edit(), 0..5),
        any::<bool>(),
        prop_oneof![4 => Just(vec![]), 1 => prop::collection::vec(byte_edit(), 1..3)],
    )
        .prop_map(|(edits, pretty, bytes)| ModelCase { edits, pretty, bytes })
}

fn default_model_value() -> &'static Value {
    static V: OnceLock<Value> = OnceLock::new();
    V.get_or_init(|| serde_json::from_str(DEFAULT_MODEL_JSON).expect("the default model is JSON"))
}

fn apply_model_edit(v: &mut Value, e: &ModelEdit) -> String {
    let pick = |paths: &[Vec<Seg>], i: &Index| if paths.is_empty() { None } else { Some(paths[i.index(paths.len())].clone()) };
    match e {
        ModelEdit::Delete(i) => {
            let Some(p) = pick(&paths_where(v, true, |p, _| !p.is_empty()), i) else { return "delete: nothing".into() };
            remove_at(v, &p);
            format!("delete {}", path_str(&p))
        }
        ModelEdit::Replace(i, r) => {
            let Some(p) = pick(&paths_where(v, true, |p, _| !p.is_empty()), i) else { return "replace: nothing".into() };
            *at_mut(v, &p).unwrap() = repl_value(r);
            format!("{} = {}", path_str(&p), repl_str(r))
        }
        ModelEdit::Scale(i, f) => {
            let Some(p) = pick(&paths_where(v, true, |_, x| x.is_number()), i) else { return "scale: no number".into() };
            let x = at_mut(v, &p).unwrap();
            let old = x.as_f64().unwrap();
            *x = serde_json::Number::from_f64(old * f).map_or(Value::Null, Value::Number);
            format!("{} = {old:e} * {f:e} = {x}", path_str(&p))
        }
        ModelEdit::Number(i, x) => {
            let Some(p) = pick(&paths_where(v, true, |_, x| x.is_number()), i) else { return "number: no number".into() };
            *at_mut(v, &p).unwrap() = serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number);
            format!("{} = {x:e}", path_str(&p))
        }
        ModelEdit::Node(i, r) => {
            let nodes = paths_where(v, true, |p, _| matches!(p.last(), Some(Seg::Key(k)) if k.ends_with("node")));
            let Some(p) = pick(&nodes, i) else { return "node: no node field".into() };
            *at_mut(v, &p).unwrap() = repl_value(r);
            format!("{} = {}", path_str(&p), repl_str(r))
        }
        ModelEdit::Duplicate(a, e) => {
            let arrays = paths_where(v, true, |_, x| x.as_array().is_some_and(|a| !a.is_empty()));
            let Some(p) = pick(&arrays, a) else { return "duplicate: no array".into() };
            let Value::Array(arr) = at_mut(v, &p).unwrap() else { unreachable!() };
            let k = e.index(arr.len());
            let x = arr[k].clone();
            arr.insert(k + 1, x);
            format!("duplicate {}[{k}]", path_str(&p))
        }
        ModelEdit::Rename(i, suffix) => {
            let members = paths_where(v, true, |p, _| matches!(p.last(), Some(Seg::Key(_))));
            let Some(p) = pick(&members, i) else { return "rename: nothing".into() };
            let Some(Seg::Key(k)) = p.last().cloned() else { unreachable!() };
            let Some(Value::Object(m)) = at_mut(v, &p[..p.len() - 1]) else { unreachable!() };
            let new = if suffix.is_empty() { k.to_uppercase() } else { format!("{k}{suffix}") };
            let x = m.shift_remove(&k).unwrap();
            m.insert(new.clone(), x);
            format!("rename {} -> {new:?}", path_str(&p))
        }
        ModelEdit::Add(i, key, r) => {
            let objects = paths_where(v, true, |_, x| x.is_object());
            let Some(p) = pick(&objects, i) else { return "add: no object".into() };
            let Some(Value::Object(m)) = at_mut(v, &p) else { unreachable!() };
            m.insert(key.to_string(), repl_value(r));
            format!("{}.{key} = {}", path_str(&p), repl_str(r))
        }
    }
}

/// The text of a case and what was done to it.
fn model_text(case: &ModelCase) -> (String, Vec<String>) {
    let mut v = default_model_value().clone();
    let mut log: Vec<String> = case.edits.iter().map(|e| apply_model_edit(&mut v, e)).collect();
    let mut bytes = render(&v, case.pretty).into_bytes();
    for e in &case.bytes {
        log.push(apply_bytes(&mut bytes, e));
    }
    (String::from_utf8_lossy(&bytes).into_owned(), log)
}

#[derive(Default, Debug)]
struct ModelStats {
    parse_refused: usize,
    validate_refused: usize,
    torque_drive_refused: usize,
    assembly_refused: usize,
    statics_refused: usize,
    statics_ok: usize,
    skipped_validation_huge: usize,
    skipped_assembly_big: usize,
    huge_example: Option<Vec<String>>,
}

fn check_model_error(stage: &str, e: &ModelError) -> Result<(), TestCaseError> {
    if e.field.trim().is_empty() {
        return Err(TestCaseError::fail(format!("{stage}: ModelError without a field: {e:?}")));
    }
    if e.reason.trim().is_empty() || e.to_string().trim().is_empty() {
        return Err(TestCaseError::fail(format!("{stage}: ModelError without a message: {e:?}")));
    }
    Ok(())
}

fn check_model_text(text: &str, st: &mut ModelStats, log: &[String]) -> Result<(), TestCaseError> {
    let model = match Model::from_json(text) {
        Err(e) => {
            st.parse_refused += 1;
            return check_model_error("Model::from_json", &e);
        }
        Ok(m) => m,
    };
    let nodes = model
        .shafts
        .iter()
        .map(|s| s.elements.iter().fold(1usize, |n, g| n.saturating_add(g.count)))
        .fold(0usize, |a, b| a.saturating_add(b));
    if nodes > MAX_VALIDATE_NODES {
        // Finding: validation pushes one entry per node without a bound.
        st.skipped_validation_huge += 1;
        st.huge_example.get_or_insert_with(|| log.to_vec());
        return Ok(());
    }
    match model.validate() {
        Err(e) => {
            st.validate_refused += 1;
            return check_model_error("Model::validate", &e);
        }
        Ok(topo) => {
            if topo.n_nodes != nodes {
                return Err(TestCaseError::fail(format!("validate: {} nodes, the element counts give {nodes}", topo.n_nodes)));
            }
        }
    }
    // The FMU's view of a valid model: both interfaces and the torque drive.
    for drive in [Drive::Speed, Drive::Torque] {
        let t = VariableTable::for_model(&model, drive);
        if t.guid().is_empty() {
            return Err(TestCaseError::fail(format!("{drive:?} table: empty GUID")));
        }
    }
    if let Err(e) = model.for_drive(Drive::Torque) {
        st.torque_drive_refused += 1;
        check_model_error("Model::for_drive(Torque)", &e)?;
    }
    if nodes > MAX_ASSEMBLY_NODES {
        st.skipped_assembly_big += 1;
        return Ok(());
    }
    let asm = match Assembly::new(&model) {
        Err(e) => {
            st.assembly_refused += 1;
            return check_model_error("Assembly::new", &e);
        }
        Ok(a) => a,
    };
    // Roller bearings; journal bearings too (an iteration on the film
    // forces) when every bearing has journal data.
    let mut kinds = vec![BearingKind::Roller];
    if model.bearings.iter().all(|b| b.journal.is_some()) {
        kinds.push(BearingKind::Journal);
    }
    for kind in kinds {
        match asm.statics(&OperatingPoint::new(100.0, 100.0, kind)) {
            Err(msg) => {
                st.statics_refused += 1;
                if msg.trim().is_empty() {
                    return Err(TestCaseError::fail(format!("statics ({kind:?}): Err with an empty message")));
                }
            }
            Ok(sol) => {
                st.statics_ok += 1;
                if let Some(x) = sol.q.iter().find(|x| !x.is_finite()) {
                    return Err(TestCaseError::fail(format!("statics ({kind:?}): Ok with a non-finite displacement {x}")));
                }
            }
        }
    }
    Ok(())
}

#[test]
fn model_loader_survives_mutations() {
    let n = cases("FUZZ_CASES_MODEL", CASES_MODEL);
    let stats = RefCell::new(ModelStats::default());
    let secs = run("model_loader_survives_mutations", n, model_case(), |case| {
        let (text, log) = model_text(&case);
        let mut st = stats.borrow_mut();
        no_panic(|| format!("the model loader on edits {log:?}\n--- text ---\n{text}"), || check_model_text(&text, &mut st, &log))?
            .map_err(|e| TestCaseError::fail(format!("{e}\nedits: {log:?}")))
    });
    let st = stats.into_inner();
    println!("model_loader_survives_mutations: {n} cases in {secs:.2} s: {st:#?}");
    if let Some(ex) = &st.huge_example {
        println!(
            "  FINDING (harness-guarded): a model with more than {MAX_VALIDATE_NODES} nodes parses and reaches validation, which \
             allocates per node without a bound (a count of 1e12 aborts the process); e.g. edits {ex:?}"
        );
    }
}

/// The fuzzer's finding, fixed: `Model::validate` allocated per node without
/// a bound, so an element count of 10^12 took all memory and aborted the
/// process. Validation now refuses it before allocating, naming the field.
#[test]
fn huge_element_count_is_refused() {
    let text = DEFAULT_MODEL_JSON.replacen("\"count\": 27", "\"count\": 1000000000000", 1);
    let model = Model::from_json(&text).expect("parses");
    let e = model.validate().expect_err("a model of 10^12 elements validated");
    assert_eq!(e.field, "shafts[0].elements[0].count", "{e}");
}

// ---------------------------------------------------------------------------
// FMU helpers
// ---------------------------------------------------------------------------

const FMI_OK: i32 = 0;
const FMI_ERROR: i32 = 3;
const FMI_FATAL: i32 = 4;

struct Iface {
    guid: CString,
    table: VariableTable,
    reals: Vec<u32>,
    outputs: Vec<u32>,
    integers: Vec<u32>,
    booleans: Vec<u32>,
    strings: Vec<u32>,
    /// Inputs and parameters.
    settable: Vec<u32>,
    newmark_vr: Option<u32>,
    newmark_start: f64,
}

fn iface(drive: Drive) -> &'static Iface {
    static SPEED: OnceLock<Iface> = OnceLock::new();
    static TORQUE: OnceLock<Iface> = OnceLock::new();
    let cell = if drive == Drive::Speed { &SPEED } else { &TORQUE };
    cell.get_or_init(|| {
        let table = VariableTable::for_model(&Model::paper_default(), drive);
        let of = |ty: &str| table.variables.iter().filter(|v| v.type_name() == ty).map(|v| v.vr).collect::<Vec<_>>();
        Iface {
            guid: CString::new(table.guid()).unwrap(),
            reals: of("Real"),
            outputs: table.variables.iter().filter(|v| v.type_name() == "Real" && v.causality == Causality::Output).map(|v| v.vr).collect(),
            integers: of("Integer"),
            settable: table.variables.iter().filter(|v| v.causality != Causality::Output).map(|v| v.vr).collect(),
            booleans: of("Boolean"),
            strings: of("String"),
            newmark_vr: table.variables.iter().find(|v| v.name == "newmark_step").map(|v| v.vr),
            newmark_start: table
                .variables
                .iter()
                .find_map(|v| match (v.name.as_str(), &v.start) {
                    ("newmark_step", StartValue::Real(x)) => Some(*x),
                    _ => None,
                })
                .unwrap_or(1e-5),
            table,
        }
    })
}

/// An instance and the FMU states it handed out; both freed on drop, so no
/// case leaks into the next whatever way it ends.
struct Fmu {
    c: fmi2Component,
    states: Vec<fmi2FMUstate>,
}

impl Fmu {
    fn new(drive: Drive) -> Fmu {
        let name = CString::new("fuzz").unwrap();
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, iface(drive).guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0)
        };
        assert!(!c.is_null(), "fmi2Instantiate of the built-in model ({drive:?}) failed");
        Fmu { c, states: Vec::new() }
    }
    fn time(&self) -> f64 {
        let mut t = f64::NAN;
        let s = unsafe { fmi2GetRealStatus(self.c, 2, &mut t) };
        assert_eq!(s, FMI_OK, "fmi2GetRealStatus(fmi2LastSuccessfulTime)");
        t
    }
    fn get_reals(&self, vrs: &[u32]) -> (i32, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }
    fn free_states(&mut self) -> Vec<i32> {
        let mut statuses = Vec::new();
        for mut s in std::mem::take(&mut self.states) {
            statuses.push(unsafe { fmi2FreeFMUstate(self.c, &mut s) });
        }
        statuses
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        self.free_states();
        unsafe { fmi2FreeInstance(self.c) };
    }
}

fn status_ok_or_error(what: &str, s: i32) -> Result<(), TestCaseError> {
    match s {
        FMI_FATAL => Err(TestCaseError::fail(format!("{what} returned fmi2Fatal"))),
        0..=3 => Ok(()),
        other => Err(TestCaseError::fail(format!("{what} returned the invalid status {other}"))),
    }
}

fn describe(drive: Drive, vr: u32) -> String {
    iface(drive).table.get(vr).map_or(format!("vr {vr} (unknown)"), |v| format!("vr {vr} {}", v.name))
}

// ---------------------------------------------------------------------------
// Property 2: the FMU state deserializer
// ---------------------------------------------------------------------------

/// Communication step after a restore [s] (100 internal steps).
const RESTORE_STEP: f64 = 1e-3;

struct StateBase {
    blob: Vec<u8>,
    /// Outputs after one step from the unmutated state.
    reference: Vec<f64>,
    /// The blob has this build's checksum line, so the harness can re-sign
    /// edited states (and fuzz the validation behind the checksum too).
    signed: bool,
}

/// The integrity line this build writes before the state's JSON: UUID v5
/// of the JSON (src/fmi/instance.rs). Only used if the blob matches it.
fn checksum_line(json: &[u8]) -> String {
    uuid::Uuid::new_v5(&uuid::Uuid::from_bytes(*b"drivetrain-state"), json).to_string()
}

/// A new checksum line for whatever follows the first newline (or for all
/// of it if there is none): an edited state that passes the integrity check.
fn resign(bytes: &[u8]) -> Vec<u8> {
    let body = match bytes.iter().position(|&b| b == b'\n') {
        Some(p) => &bytes[p + 1..],
        None => bytes,
    };
    let mut out = checksum_line(body).into_bytes();
    out.push(b'\n');
    out.extend_from_slice(body);
    out
}

fn state_base() -> &'static StateBase {
    static B: OnceLock<StateBase> = OnceLock::new();
    B.get_or_init(|| unsafe {
        let f = Fmu::new(Drive::Speed);
        let c = f.c;
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), FMI_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI_OK);
        // 100 N·m on the input (vr 1), as the paper's run.
        assert_eq!(fmi2SetReal(c, [1u32].as_ptr(), 1, [100.0].as_ptr()), FMI_OK);
        assert_eq!(fmi2ExitInitializationMode(c), FMI_OK);
        let mut t = 0.0;
        for _ in 0..4 {
            assert!(fmi_success(fmi2DoStep(c, t, 1e-3, 1)));
            t += 1e-3;
        }
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut st), FMI_OK);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, st, &mut size), FMI_OK);
        let mut blob = vec![0u8; size];
        assert_eq!(fmi2SerializeFMUstate(c, st, blob.as_mut_ptr() as *mut fmi2Byte, size), FMI_OK);
        let mut st2 = st;
        assert_eq!(fmi2FreeFMUstate(c, &mut st2), FMI_OK);
        // The original continues: the reference a restored copy must match.
        assert!(fmi_success(fmi2DoStep(c, t, RESTORE_STEP, 1)));
        let (s, direct) = f.get_reals(&iface(Drive::Speed).outputs);
        assert_eq!(s, FMI_OK);
        drop(f);
        let restored = match try_state(&blob).expect("the unmutated state passes") {
            Outcome::Stepped(out) => out,
            other => panic!("the unmutated state: {other:?}"),
        };
        assert_eq!(restored, direct, "a restored state continues bit for bit");
        let signed = resign(&blob) == blob;
        if !signed {
            println!("note: the serialized state has no checksum line this test recognises: edited states are not re-signed");
        }
        StateBase { blob, reference: restored, signed }
    })
}

/// fmi2OK or fmi2Warning.
fn fmi_success(s: i32) -> bool {
    s == FMI_OK || s == 1
}

#[derive(Debug, PartialEq)]
enum Outcome {
    Refused,
    /// Accepted, stepped, all Reals finite: the outputs after the step.
    Stepped(Vec<f64>),
    /// Accepted, then a read or the step refused with fmi2Error; `explained`
    /// when the edited state itself says so (a mode that does not step, a
    /// max_internal_steps below the step's).
    Degraded {
        why: String,
        explained: bool,
    },
    /// Accepted, but the next step would take this many internal steps
    /// (not taken: harness limit).
    WouldHang(f64),
}

fn find_num(v: &Value, key: &str) -> Option<f64> {
    match v {
        Value::Object(m) => m.get(key).and_then(Value::as_f64).or_else(|| m.values().find_map(|x| find_num(x, key))),
        Value::Array(a) => a.iter().find_map(|x| find_num(x, key)),
        _ => None,
    }
}

/// The JSON part of a (possibly edited) blob, if it still parses.
fn json_part(bytes: &[u8]) -> Option<Value> {
    let a = bytes.iter().position(|&c| c == b'{')?;
    let b = bytes.iter().rposition(|&c| c == b'}')?;
    serde_json::from_slice(bytes.get(a..=b)?).ok()
}

/// Deserialises `bytes` into a fresh instance; if accepted, restores, reads
/// every variable, steps and reads again. Hard failures (fmi2Fatal, a
/// status out of range, fmi2OK with a non-finite Real or a NULL string,
/// fmi2SetFMUstate of an accepted state refused) are Err.
fn try_state(bytes: &[u8]) -> Result<Outcome, TestCaseError> {
    let ifc = iface(Drive::Speed);
    let mut f = Fmu::new(Drive::Speed);
    let c = f.c;
    let mut st: fmi2FMUstate = std::ptr::null_mut();
    let s = unsafe { fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut st) };
    if !st.is_null() {
        f.states.push(st);
    }
    status_ok_or_error("fmi2DeSerializeFMUstate", s)?;
    match s {
        FMI_ERROR => return Ok(Outcome::Refused),
        FMI_OK => {}
        other => return Err(TestCaseError::fail(format!("fmi2DeSerializeFMUstate returned {other} (neither OK nor Error)"))),
    }
    if st.is_null() {
        return Err(TestCaseError::fail("fmi2DeSerializeFMUstate returned OK and no state"));
    }
    let s = unsafe { fmi2SetFMUstate(c, st) };
    if s != FMI_OK {
        return Err(TestCaseError::fail(format!("fmi2SetFMUstate of an accepted state returned {s}")));
    }
    // What the edits made of the state (if still JSON): mode, steps, carry.
    let parsed = json_part(bytes);
    let param = |k: &str| parsed.as_ref().and_then(|v| v.get("params")).and_then(|p| p.get(k)).and_then(Value::as_f64);
    let fmi_state = parsed.as_ref().and_then(|v| v.get("fmi_state")).and_then(Value::as_str).map(str::to_string);
    let steppable = fmi_state.as_deref().is_none_or(|m| m == "StepComplete");
    let dt = param("newmark_step");
    let carry = parsed.as_ref().and_then(|v| v.get("plant")).and_then(|p| find_num(p, "carry")).unwrap_or(0.0);
    let internal = dt.map(|dt| (RESTORE_STEP + carry.max(0.0)) / dt);
    let bounded = matches!((param("max_internal_steps"), internal), (Some(m), Some(n)) if n > m);
    let explained = !steppable || bounded;
    let degraded = |why: String| Ok(Outcome::Degraded { why, explained });
    // Every getter on the restored state, before any step.
    let (s, before) = f.get_reals(&ifc.reals);
    status_ok_or_error("fmi2GetReal (all Reals, after fmi2SetFMUstate)", s)?;
    if fmi_success(s) {
        if let Some((vr, x)) = ifc.reals.iter().zip(&before).find(|(_, x)| !x.is_finite()) {
            return Err(TestCaseError::fail(format!("fmi2GetReal after restore: OK with {} = {x}", describe(Drive::Speed, *vr))));
        }
    } else if steppable {
        return degraded(format!("fmi2GetReal of all Reals after the restore returned {s}"));
    }
    unsafe {
        let mut iv = vec![0i32; ifc.integers.len()];
        status_ok_or_error("fmi2GetInteger", fmi2GetInteger(c, ifc.integers.as_ptr(), iv.len(), iv.as_mut_ptr()))?;
        let mut bv = vec![0i32; ifc.booleans.len()];
        status_ok_or_error("fmi2GetBoolean", fmi2GetBoolean(c, ifc.booleans.as_ptr(), bv.len(), bv.as_mut_ptr()))?;
        let mut sv = vec![std::ptr::null::<fmi2Char>(); ifc.strings.len()];
        let s = fmi2GetString(c, ifc.strings.as_ptr(), sv.len(), sv.as_mut_ptr());
        status_ok_or_error("fmi2GetString", s)?;
        if fmi_success(s) && sv.iter().any(|p| p.is_null()) {
            return Err(TestCaseError::fail("fmi2GetString: OK with a NULL string"));
        }
    }
    // Harness limit: a step that would take too long is not taken (a finding).
    if let Some(n) = internal.filter(|&n| n > MAX_INTERNAL_STEPS) {
        return Ok(Outcome::WouldHang(n));
    }
    let t = f.time();
    let s = unsafe { fmi2DoStep(c, t, RESTORE_STEP, 1) };
    status_ok_or_error("fmi2DoStep after fmi2SetFMUstate", s)?;
    let stepped = fmi_success(s);
    let (s2, after) = f.get_reals(&ifc.reals);
    status_ok_or_error("fmi2GetReal after fmi2DoStep", s2)?;
    if fmi_success(s2) {
        if let Some((vr, x)) = ifc.reals.iter().zip(&after).find(|(_, x)| !x.is_finite()) {
            return Err(TestCaseError::fail(format!(
                "fmi2GetReal after the step (which returned {s}): OK with {} = {x}",
                describe(Drive::Speed, *vr)
            )));
        }
    }
    let statuses = f.free_states();
    if statuses.iter().any(|&s| s != FMI_OK) {
        return Err(TestCaseError::fail(format!("fmi2FreeFMUstate returned {statuses:?}")));
    }
    if !stepped {
        return degraded(format!("fmi2DoStep({t}, {RESTORE_STEP}) after the restore returned {s} (fmi_state {fmi_state:?})"));
    }
    if !fmi_success(s2) {
        return degraded(format!("fmi2GetReal after the step returned {s2}"));
    }
    Ok(Outcome::Stepped(ifc.reals.iter().zip(&after).filter(|(vr, _)| ifc.outputs.contains(vr)).map(|(_, x)| *x).collect()))
}

/// Outputs that differ from the reference by more than 1e-3 relative (the
/// scale of an output at least 1e-12, so exact zeros do not count noise).
fn changed(out: &[f64], reference: &[f64]) -> bool {
    out.iter().zip(reference).any(|(a, b)| (a - b).abs() > 1e-3 * b.abs().max(1e-12))
}

#[derive(Clone, Debug)]
enum StateEdit {
    Bytes(ByteEdit),
    /// Replace a field (or, with the second index, an element of an array
    /// field) by any value.
    Value(Index, Option<Index>, Repl),
    /// Multiply a number (field or array element).
    Scale(Index, Option<Index>, f64),
    /// Change an array's length: drop the last, duplicate one, empty it.
    Length(Index, u8),
    Rename(Index, &'static str),
    Delete(Index),
    Mode(&'static str),
}

const MODES: &[&str] = &["Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated", "Error", "stepComplete", ""];

fn state_edit() -> impl Strategy<Value = StateEdit> {
    let elem = prop_oneof![1 => Just(None), 2 => any::<Index>().prop_map(Some)];
    prop_oneof![
        6 => byte_edit().prop_map(StateEdit::Bytes),
        5 => (any::<Index>(), elem.clone(), repl()).prop_map(|(i, e, r)| StateEdit::Value(i, e, r)),
        3 => (any::<Index>(), elem, prop::sample::select(SCALES)).prop_map(|(i, e, f)| StateEdit::Scale(i, e, f)),
        3 => (any::<Index>(), 0u8..4).prop_map(|(i, k)| StateEdit::Length(i, k)),
        1 => (any::<Index>(), prop::sample::select(&["_x", "X", ""][..])).prop_map(|(i, s)| StateEdit::Rename(i, s)),
        2 => any::<Index>().prop_map(StateEdit::Delete),
        1 => prop::sample::select(MODES).prop_map(StateEdit::Mode),
    ]
}

/// A field of the state (not an element of a number array).
fn state_fields(v: &Value) -> Vec<Vec<Seg>> {
    paths_where(v, false, |p, _| !p.is_empty())
}

fn element_of(v: &Value, p: &[Seg], e: &Option<Index>) -> Vec<Seg> {
    let mut p = p.to_vec();
    if let (Some(e), Some(Value::Array(a))) = (
        e,
        (|| -> Option<&Value> {
            let mut cur = v;
            for seg in &p {
                cur = match (seg, cur) {
                    (Seg::Key(k), Value::Object(m)) => m.get(k)?,
                    (Seg::Idx(i), Value::Array(a)) => a.get(*i)?,
                    _ => return None,
                };
            }
            Some(cur)
        })(),
    ) {
        if !a.is_empty() {
            p.push(Seg::Idx(e.index(a.len())));
        }
    }
    p
}

/// The mutated blob and what was done. JSON edits act on the JSON and are
/// written back as compact JSON (any framing around it is kept).
fn mutate_state(edits: &[StateEdit]) -> (Vec<u8>, Vec<String>) {
    let base = state_base();
    let mut bytes = base.blob.clone();
    let mut log = Vec::new();
    for e in edits {
        if let StateEdit::Bytes(b) = e {
            log.push(apply_bytes(&mut bytes, b));
            continue;
        }
        // JSON edit: on the current bytes' JSON part, if it still parses.
        let (a, b) = match (bytes.iter().position(|&c| c == b'{'), bytes.iter().rposition(|&c| c == b'}')) {
            (Some(a), Some(b)) if a < b => (a, b),
            _ => {
                log.push("(json edit skipped: no JSON)".into());
                continue;
            }
        };
        let Ok(mut v) = serde_json::from_slice::<Value>(&bytes[a..=b]) else {
            log.push("(json edit skipped: not JSON any more)".into());
            continue;
        };
        let fields = state_fields(&v);
        let pick = |i: &Index| fields[i.index(fields.len())].clone();
        let msg = match e {
            StateEdit::Bytes(_) => unreachable!(),
            StateEdit::Value(i, el, r) => {
                let p = element_of(&v, &pick(i), el);
                *at_mut(&mut v, &p).unwrap() = repl_value(r);
                format!("{} = {}", path_str(&p), repl_str(r))
            }
            StateEdit::Scale(i, el, f) => {
                let p = element_of(&v, &pick(i), el);
                let x = at_mut(&mut v, &p).unwrap();
                match x.as_f64() {
                    Some(old) => {
                        *x = serde_json::Number::from_f64(old * f).map_or(Value::Null, Value::Number);
                        format!("{} = {old:e} * {f:e}", path_str(&p))
                    }
                    None => format!("(scale of non-number {} skipped)", path_str(&p)),
                }
            }
            StateEdit::Length(i, k) => {
                let arrays = paths_where(&v, false, |_, x| x.is_array());
                let p = arrays[i.index(arrays.len())].clone();
                let Some(Value::Array(arr)) = at_mut(&mut v, &p) else { unreachable!() };
                let n = arr.len();
                match k {
                    0 => {
                        arr.pop();
                    }
                    1 => {
                        if let Some(x) = arr.last().cloned() {
                            arr.push(x)
                        } else {
                            arr.push(Value::from(0.0))
                        }
                    }
                    2 => arr.clear(),
                    _ => {
                        if n > 0 {
                            arr.remove(0);
                        }
                    }
                }
                format!("{}: length {n} -> {} (op {k})", path_str(&p), arr.len())
            }
            StateEdit::Rename(i, suffix) => {
                let members: Vec<_> = fields.iter().filter(|p| matches!(p.last(), Some(Seg::Key(_)))).cloned().collect();
                let p = members[i.index(members.len())].clone();
                let Some(Seg::Key(k)) = p.last().cloned() else { unreachable!() };
                let Some(Value::Object(m)) = at_mut(&mut v, &p[..p.len() - 1]) else { unreachable!() };
                let new = if suffix.is_empty() { k.to_uppercase() } else { format!("{k}{suffix}") };
                let x = m.shift_remove(&k).unwrap();
                m.insert(new.clone(), x);
                format!("rename {} -> {new:?}", path_str(&p))
            }
            StateEdit::Delete(i) => {
                let p = pick(i);
                remove_at(&mut v, &p);
                format!("delete {}", path_str(&p))
            }
            StateEdit::Mode(m) => {
                if let Some(x) = v.get_mut("fmi_state") {
                    *x = Value::from(*m);
                }
                format!("fmi_state = {m:?}")
            }
        };
        log.push(msg);
        let mut out = bytes[..a].to_vec();
        out.extend_from_slice(render(&v, false).as_bytes());
        out.extend_from_slice(&bytes[b + 1..]);
        bytes = out;
    }
    (bytes, log)
}

#[derive(Clone, Debug)]
struct StateCase {
    edits: Vec<StateEdit>,
    /// Re-sign the edited state (when the build's checksum is recognised):
    /// fuzzes the validation behind the integrity check.
    resign: bool,
}

#[derive(Default, Debug)]
struct StateStats {
    refused: usize,
    accepted: usize,
    accepted_changed: usize,
    accepted_degraded: usize,
    /// Of those, not explained by the edited mode or max_internal_steps.
    accepted_degraded_unexplained: usize,
    accepted_would_hang: usize,
    unchanged_bytes: usize,
    accepted_examples: Vec<String>,
    unexplained_examples: Vec<String>,
    hang_examples: Vec<String>,
}

impl StateStats {
    fn record(&mut self, outcome: &Outcome, log: &[String]) {
        match outcome {
            Outcome::Refused => self.refused += 1,
            Outcome::Stepped(out) => {
                self.accepted += 1;
                let ch = changed(out, &state_base().reference);
                self.accepted_changed += ch as usize;
                if self.accepted_examples.len() < 8 {
                    self.accepted_examples.push(format!("{log:?}{}", if ch { " (outputs changed > 1e-3)" } else { "" }));
                }
            }
            Outcome::Degraded { why, explained } => {
                self.accepted += 1;
                self.accepted_degraded += 1;
                if !explained {
                    self.accepted_degraded_unexplained += 1;
                    if self.unexplained_examples.len() < 6 {
                        self.unexplained_examples.push(format!("{log:?} then {why}"));
                    }
                } else if self.accepted_examples.len() < 8 {
                    self.accepted_examples.push(format!("{log:?} then {why}"));
                }
            }
            Outcome::WouldHang(n) => {
                self.accepted += 1;
                self.accepted_would_hang += 1;
                if self.hang_examples.len() < 6 {
                    self.hang_examples.push(format!("{log:?}: next fmi2DoStep({RESTORE_STEP}) = {n:.3e} internal steps"));
                }
            }
        }
    }
    fn print(&self, label: &str) {
        println!(
            "  {label}: refused {}, accepted {} (outputs changed > 1e-3: {}, a later call refused: {} of which {} not explained by \
             the edited mode or max_internal_steps, next step too long: {}), byte-identical after the edits: {}",
            self.refused,
            self.accepted,
            self.accepted_changed,
            self.accepted_degraded,
            self.accepted_degraded_unexplained,
            self.accepted_would_hang,
            self.unchanged_bytes
        );
        for ex in &self.accepted_examples {
            println!("    accepted: {ex}");
        }
        for ex in &self.unexplained_examples {
            println!("    accepted, then refused: {ex}");
        }
        for ex in &self.hang_examples {
            println!("    FINDING (harness-limited): an accepted state whose next step runs away: {ex}");
        }
    }
}

#[test]
fn state_deserializer_survives_mutations() {
    let base = state_base();
    let n = cases("FUZZ_CASES_STATE", CASES_STATE);
    let stats = RefCell::new((StateStats::default(), StateStats::default()));
    let strategy =
        (prop_oneof![3 => prop::collection::vec(state_edit(), 1..2), 1 => prop::collection::vec(state_edit(), 2..4)], any::<bool>())
            .prop_map(|(edits, resign)| StateCase { edits, resign });
    let secs = run("state_deserializer_survives_mutations", n, strategy, |case| {
        let (mut bytes, mut log) = mutate_state(&case.edits);
        let signed = case.resign && base.signed;
        if signed {
            bytes = resign(&bytes);
            log.push("re-signed".into());
        }
        let outcome = no_panic(|| format!("fmi2DeSerializeFMUstate and after, edits {log:?}"), || try_state(&bytes))?
            .map_err(|e| TestCaseError::fail(format!("{e}\nedits: {log:?}")))?;
        // An accepted damaged state must at least step (a re-signed one is a
        // state written by hand: it may be one the FMU cannot continue).
        if let Outcome::Degraded { why, explained: false } = &outcome {
            if !signed {
                return Err(TestCaseError::fail(format!("a damaged state was accepted, then {why}\nedits: {log:?}")));
            }
        }
        let mut st = stats.borrow_mut();
        let st = if signed { &mut st.1 } else { &mut st.0 };
        if bytes == base.blob {
            st.unchanged_bytes += 1;
        } else {
            st.record(&outcome, &log);
        }
        Ok(())
    });
    let (plain, signed) = stats.into_inner();
    println!("state_deserializer_survives_mutations: {n} cases in {secs:.2} s (state of {} bytes)", base.blob.len());
    plain.print("as damaged (checksum not updated)");
    if base.signed {
        signed.print("re-signed (the validation behind the checksum)");
    }
}

fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The JSON key a byte of the state belongs to (the nearest key before it).
fn field_at(blob: &[u8], k: usize) -> String {
    let text = String::from_utf8_lossy(&blob[..k.min(blob.len())]);
    let mut end = text.len();
    while let Some(q) = text[..end].rfind("\":") {
        if let Some(open) = text[..q].rfind('"') {
            let key = &text[open + 1..q];
            if !key.is_empty() && key.bytes().all(|c| c.is_ascii_alphanumeric() || c == b'_') {
                return key.to_string();
            }
        }
        end = q;
    }
    "(checksum line)".into()
}

#[derive(Default)]
struct Census {
    accepted: usize,
    changed: usize,
    degraded: usize,
    hard: Vec<String>,
    /// Per field: (flips, accepted).
    by_field: std::collections::BTreeMap<String, (usize, usize)>,
    examples: Vec<String>,
}

impl Census {
    fn add(&mut self, what: &str, field: &str, result: Result<Result<Outcome, TestCaseError>, TestCaseError>) {
        let entry = self.by_field.entry(field.to_string()).or_default();
        entry.0 += 1;
        match result {
            Err(e) | Ok(Err(e)) => self.hard.push(format!("{what}: {e}")),
            Ok(Ok(Outcome::Refused)) => {}
            Ok(Ok(o)) => {
                self.accepted += 1;
                entry.1 += 1;
                let ch = matches!(&o, Outcome::Stepped(out) if changed(out, &state_base().reference));
                self.changed += ch as usize;
                self.degraded += matches!(o, Outcome::Degraded { .. }) as usize;
                if self.examples.len() < 10 {
                    self.examples.push(format!(
                        "{what}: {}",
                        match &o {
                            Outcome::Stepped(_) if ch => "accepted, outputs changed > 1e-3".to_string(),
                            Outcome::Stepped(_) => "accepted, outputs within 1e-3".to_string(),
                            other => format!("accepted: {other:?}"),
                        }
                    ));
                }
            }
        }
    }
    fn print(&self, n: u64, label: &str) {
        println!(
            "  {label}: of {n} random single-bit flips, {} were accepted ({} changed outputs by > 1e-3, {} then refused a read or \
             the step), {} hard failures",
            self.accepted,
            self.changed,
            self.degraded,
            self.hard.len()
        );
        let accepted: Vec<String> =
            self.by_field.iter().filter(|(_, (_, a))| *a > 0).map(|(k, (f, a))| format!("{k}: {a} of {f}")).collect();
        println!("    accepted by field: {}", if accepted.is_empty() { "none".into() } else { accepted.join(", ") });
        for ex in &self.examples {
            println!("    {ex}");
        }
    }
}

/// Single-bit flips of a valid state (fixed seed): the figures, then the
/// assertion that every flip is refused. With the build's checksum
/// recognised, the same flips re-signed measure the validation behind it.
#[test]
fn state_bit_flip_census() {
    let base = state_base();
    let n = env_u64(&["FUZZ_BITFLIPS", "FUZZ_CASES"]).unwrap_or(BITFLIPS as u64);
    let seed0 = env_u64(&["FUZZ_SEED"]).unwrap_or(0x5eed_f11b);
    let mut seed = seed0;
    let t0 = Instant::now();
    let (mut plain, mut signed) = (Census::default(), Census::default());
    for _ in 0..n {
        let k = (splitmix(&mut seed) % base.blob.len() as u64) as usize;
        let bit = (splitmix(&mut seed) % 8) as u8;
        let mut bytes = base.blob.clone();
        bytes[k] ^= 1 << bit;
        let field = field_at(&base.blob, k);
        let what = format!("bit {bit} of byte {k} ({:?} -> {:?}, in `{field}`)", base.blob[k] as char, bytes[k] as char);
        plain.add(&what, &field, no_panic(|| what.clone(), || try_state(&bytes)));
        if base.signed {
            let bytes = resign(&bytes);
            signed.add(&what, &field, no_panic(|| format!("{what}, re-signed"), || try_state(&bytes)));
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    println!("state_bit_flip_census: seed {seed0:#x}, state of {} bytes, {secs:.2} s", base.blob.len());
    plain.print(n, "as damaged");
    if base.signed {
        signed.print(n, "re-signed (validation only, no checksum)");
    }
    let hard: Vec<&String> = plain.hard.iter().chain(&signed.hard).collect();
    assert!(hard.is_empty(), "bit flips that panic, return fmi2Fatal or give non-finite outputs with fmi2OK:\n{hard:#?}");
    // DEPENDS ON THE STATE CHECKSUM (the fix for "101 of 300 single-bit
    // flips accepted"): without one, a flip inside a number gives another
    // valid number and the state is accepted; with it, every single-bit flip
    // must be refused with fmi2Error.
    assert_eq!(
        plain.accepted, 0,
        "of {n} single-bit flips of a serialized FMU state, {} were accepted ({} changed outputs by > 1e-3): a damaged \
         state must be refused (checksum)",
        plain.accepted, plain.changed
    );
}

// ---------------------------------------------------------------------------
// Property 3: random fmi2 call sequences
// ---------------------------------------------------------------------------

#[derive(Clone, Debug)]
enum Vr {
    /// A value reference of the interface (any type).
    Valid(Index),
    /// An input or parameter (what setters are meant for).
    Settable(Index),
    /// Any number (mostly none of the interface).
    Raw(u32),
}

fn vr() -> impl Strategy<Value = Vr> {
    prop_oneof![
        4 => any::<Index>().prop_map(Vr::Valid),
        3 => any::<Index>().prop_map(Vr::Settable),
        1 => prop_oneof![Just(80u32), Just(200), Just(9999), Just(u32::MAX), Just(i32::MAX as u32 + 1), any::<u32>()].prop_map(Vr::Raw),
    ]
}

#[derive(Clone, Debug)]
enum TimeArg {
    /// The FMU's current time plus an offset.
    Current(f64),
    Raw(f64),
}

#[derive(Clone, Debug)]
enum Call {
    Setup(f64),
    Enter,
    Exit,
    SetReal(Vec<(Vr, f64)>),
    GetReal(Vec<Vr>),
    SetInteger(Vec<(Vr, i32)>),
    GetInteger(Vec<Vr>),
    SetBoolean(Vec<(Vr, i32)>),
    GetBoolean(Vec<Vr>),
    SetString(Vec<(Vr, usize)>),
    GetString(Vec<Vr>),
    DoStep(TimeArg, f64),
    Terminate,
    Reset,
    /// Into a new state, or (Some) overwriting a held one.
    GetState(Option<Index>),
    SetState(Option<Index>),
    FreeState(Option<Index>),
}

fn real_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => prop::sample::select(&[
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 1e160, -1e160, 1e20, 0.0, -0.0, -1.0, 1.0, 1e-15, 1e-300, 5e-324,
            2.0, 10.0, 100.0, 1000.0, -100.0, 1e4, 1e6, 1e-7, 1e-5, 2e-5, 1e-4, 1e-3, 0.5,
        ][..]),
        2 => -1e3f64..1e3,
        1 => any::<f64>(),
    ]
}

fn step_size() -> impl Strategy<Value = f64> {
    prop_oneof![
        5 => prop::sample::select(&[
            0.0, -0.0, -1e-3, 1e-15, 1e-12, 1e-9, 1e-6, 1e-5, 1.5e-5, 1e-3, 5e-3, 0.01, 0.02, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1e300,
        ][..]),
        2 => 0.0f64..0.02,
    ]
}

fn time_arg() -> impl Strategy<Value = TimeArg> {
    prop_oneof![
        8 => prop::sample::select(&[0.0, 0.0, 0.0, 1e-12, -1e-12, 1e-6, -1e-3, 1.0][..]).prop_map(TimeArg::Current),
        1 => prop::sample::select(&[f64::NAN, f64::INFINITY, -1.0, 0.0, 1e300][..]).prop_map(TimeArg::Raw),
    ]
}

/// Value references for setters: mostly inputs and parameters.
fn settable_vr() -> impl Strategy<Value = Vr> {
    prop_oneof![
        2 => any::<Index>().prop_map(Vr::Valid),
        5 => any::<Index>().prop_map(Vr::Settable),
        1 => prop_oneof![Just(80u32), Just(9999), Just(u32::MAX), any::<u32>()].prop_map(Vr::Raw),
    ]
}

fn vrs<T: Strategy>(v: T) -> impl Strategy<Value = Vec<(Vr, T::Value)>> {
    prop::collection::vec((settable_vr(), v), 0..4)
}

fn call() -> impl Strategy<Value = Call> {
    let ints = prop::sample::select(&[0, 1, 2, 3, -1, i32::MIN, i32::MAX][..]);
    let bools = prop::sample::select(&[0, 1, 2, -1, i32::MIN][..]);
    prop_oneof![
        1 => prop::sample::select(&[0.0, 1.0, -1.0, 1e300, f64::NAN, f64::INFINITY, 1e-3][..]).prop_map(Call::Setup),
        2 => Just(Call::Enter),
        2 => Just(Call::Exit),
        4 => vrs(real_value()).prop_map(Call::SetReal),
        3 => prop::collection::vec(vr(), 0..6).prop_map(Call::GetReal),
        1 => vrs(ints).prop_map(Call::SetInteger),
        1 => prop::collection::vec(vr(), 0..3).prop_map(Call::GetInteger),
        1 => vrs(bools).prop_map(Call::SetBoolean),
        1 => prop::collection::vec(vr(), 0..3).prop_map(Call::GetBoolean),
        1 => vrs(any::<usize>()).prop_map(Call::SetString),
        1 => prop::collection::vec(vr(), 0..3).prop_map(Call::GetString),
        7 => (time_arg(), step_size()).prop_map(|(t, h)| Call::DoStep(t, h)),
        1 => Just(Call::Terminate),
        1 => Just(Call::Reset),
        2 => prop::option::of(any::<Index>()).prop_map(Call::GetState),
        2 => prop::option::of(any::<Index>()).prop_map(Call::SetState),
        1 => prop::option::of(any::<Index>()).prop_map(Call::FreeState),
    ]
}

#[derive(Clone, Debug)]
struct Sequence {
    drive: Drive,
    /// Start with SetupExperiment, Enter and Exit (reaches stepping more often).
    init: bool,
    /// Read all Reals after every call (else after Exit and DoStep).
    read_all: bool,
    calls: Vec<Call>,
}

fn sequence() -> impl Strategy<Value = Sequence> {
    (prop_oneof![Just(Drive::Speed), Just(Drive::Torque)], prop::bool::weighted(0.7), any::<bool>(), prop::collection::vec(call(), 1..40))
        .prop_map(|(drive, init, read_all, calls)| Sequence { drive, init, read_all, calls })
}

/// The strings fmi2SetString may pass: model files this test writes, names
/// of files that do not exist, odd text.
fn model_files_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("drivetrain-fuzz-{}", std::process::id()))
}

fn model_files() -> &'static Vec<CString> {
    static F: OnceLock<Vec<CString>> = OnceLock::new();
    F.get_or_init(|| {
        let dir = model_files_dir();
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p.to_string_lossy().into_owned()
        };
        let mut other = Model::paper_default();
        other.bearings.pop();
        let mut soft = Model::paper_default();
        soft.shafts[0].material.youngs_modulus_pa *= 0.5;
        [
            String::new(),
            write("default.json", DEFAULT_MODEL_JSON),
            write("soft.json", &soft.to_json_pretty()),
            write("other_nodes.json", &other.to_json_pretty()),
            write("garbage.json", "{\"name\": 1,"),
            write("empty.json", ""),
            dir.join("does-not-exist.json").to_string_lossy().into_owned(),
            "relative/does-not-exist.json".into(),
            "\u{e9}\u{1F600}%20".into(),
            dir.to_string_lossy().into_owned(), // a directory
        ]
        .into_iter()
        .map(|s| CString::new(s).unwrap())
        .collect()
    })
}

#[derive(Default, Debug)]
struct CallStats {
    calls: usize,
    ok: usize,
    warning: usize,
    error: usize,
    other_status: usize,
    steps_ok: usize,
    steps_refused: usize,
    get_real_ok: usize,
    guarded_steps: usize,
    torque_cases: usize,
}

fn resolve(ifc: &Iface, v: &Vr) -> u32 {
    match v {
        Vr::Valid(i) => ifc.table.variables[i.index(ifc.table.variables.len())].vr,
        Vr::Settable(i) => ifc.settable[i.index(ifc.settable.len())],
        Vr::Raw(x) => *x,
    }
}

fn run_sequence(seq: &Sequence, st: &mut CallStats) -> Result<(), TestCaseError> {
    let drive = seq.drive;
    let ifc = iface(drive);
    let mut f = Fmu::new(drive);
    let c = f.c;
    st.torque_cases += (drive == Drive::Torque) as usize;
    let mut calls: Vec<Call> = Vec::new();
    if seq.init {
        calls.extend([Call::Setup(0.0), Call::Enter, Call::Exit]);
    }
    calls.extend(seq.calls.iter().cloned());
    // The Newmark step the plant will use (for the harness's step limit).
    let default_newmark = || ifc.newmark_start;
    let mut newmark = default_newmark();
    for (k, call) in calls.iter().enumerate() {
        let what = || format!("call #{k} {call:?}");
        let status: i32 = unsafe {
            match call {
                Call::Setup(t0) => fmi2SetupExperiment(c, 0, 0.0, *t0, 0, 0.0),
                Call::Enter => fmi2EnterInitializationMode(c),
                Call::Exit => fmi2ExitInitializationMode(c),
                Call::SetReal(pairs) => {
                    let r: Vec<u32> = pairs.iter().map(|(v, _)| resolve(ifc, v)).collect();
                    let x: Vec<f64> = pairs.iter().map(|p| p.1).collect();
                    let s = fmi2SetReal(c, r.as_ptr(), r.len(), x.as_ptr());
                    if fmi_success(s) {
                        if let Some((_, x)) = r.iter().zip(&x).rev().find(|(vr, _)| Some(**vr) == ifc.newmark_vr) {
                            newmark = *x;
                        }
                    }
                    s
                }
                Call::GetReal(v) => {
                    let r: Vec<u32> = v.iter().map(|v| resolve(ifc, v)).collect();
                    let (s, out) = f.get_reals(&r);
                    if fmi_success(s) {
                        st.get_real_ok += 1;
                        if let Some((vr, x)) = r.iter().zip(&out).find(|(_, x)| !x.is_finite()) {
                            return Err(TestCaseError::fail(format!("{}: fmi2OK with {} = {x}", what(), describe(drive, *vr))));
                        }
                    }
                    s
                }
                Call::SetInteger(pairs) => {
                    let r: Vec<u32> = pairs.iter().map(|(v, _)| resolve(ifc, v)).collect();
                    let x: Vec<i32> = pairs.iter().map(|p| p.1).collect();
                    fmi2SetInteger(c, r.as_ptr(), r.len(), x.as_ptr())
                }
                Call::GetInteger(v) => {
                    let r: Vec<u32> = v.iter().map(|v| resolve(ifc, v)).collect();
                    let mut out = vec![i32::MIN; r.len()];
                    fmi2GetInteger(c, r.as_ptr(), r.len(), out.as_mut_ptr())
                }
                Call::SetBoolean(pairs) => {
                    let r: Vec<u32> = pairs.iter().map(|(v, _)| resolve(ifc, v)).collect();
                    let x: Vec<i32> = pairs.iter().map(|p| p.1).collect();
                    fmi2SetBoolean(c, r.as_ptr(), r.len(), x.as_ptr())
                }
                Call::GetBoolean(v) => {
                    let r: Vec<u32> = v.iter().map(|v| resolve(ifc, v)).collect();
                    let mut out = vec![-7; r.len()];
                    let s = fmi2GetBoolean(c, r.as_ptr(), r.len(), out.as_mut_ptr());
                    if fmi_success(s) && out.iter().any(|x| *x != 0 && *x != 1) {
                        return Err(TestCaseError::fail(format!("{}: fmi2OK with a Boolean other than 0/1: {out:?}", what())));
                    }
                    s
                }
                Call::SetString(pairs) => {
                    let files = model_files();
                    let r: Vec<u32> = pairs.iter().map(|(v, _)| resolve(ifc, v)).collect();
                    let x: Vec<fmi2String> = pairs.iter().map(|p| files[p.1 % files.len()].as_ptr()).collect();
                    fmi2SetString(c, r.as_ptr(), r.len(), x.as_ptr())
                }
                Call::GetString(v) => {
                    let r: Vec<u32> = v.iter().map(|v| resolve(ifc, v)).collect();
                    let mut out = vec![std::ptr::null::<fmi2Char>(); r.len()];
                    let s = fmi2GetString(c, r.as_ptr(), r.len(), out.as_mut_ptr());
                    if fmi_success(s) {
                        for p in &out {
                            if p.is_null() || CStr::from_ptr(*p).to_str().is_err() {
                                return Err(TestCaseError::fail(format!("{}: fmi2OK with a NULL or non-UTF-8 string", what())));
                            }
                        }
                    }
                    s
                }
                Call::DoStep(t, h) => {
                    let t = match t {
                        TimeArg::Current(dt) => f.time() + dt,
                        TimeArg::Raw(x) => *x,
                    };
                    if h.is_finite() && *h > 0.0 && *h / newmark > MAX_INTERNAL_STEPS {
                        st.guarded_steps += 1;
                        continue;
                    }
                    let s = fmi2DoStep(c, t, *h, 1);
                    if fmi_success(s) {
                        st.steps_ok += 1;
                    } else {
                        st.steps_refused += 1;
                    }
                    s
                }
                Call::Terminate => fmi2Terminate(c),
                Call::Reset => {
                    let s = fmi2Reset(c);
                    newmark = default_newmark();
                    s
                }
                Call::GetState(over) => match over {
                    Some(i) if !f.states.is_empty() => {
                        let k = i.index(f.states.len());
                        let mut p = f.states[k];
                        let s = fmi2GetFMUstate(c, &mut p);
                        if p != f.states[k] {
                            return Err(TestCaseError::fail(format!("{}: overwriting a state changed its pointer", what())));
                        }
                        s
                    }
                    _ => {
                        let mut p: fmi2FMUstate = std::ptr::null_mut();
                        let s = fmi2GetFMUstate(c, &mut p);
                        if !p.is_null() {
                            f.states.push(p);
                        } else if s == FMI_OK {
                            return Err(TestCaseError::fail(format!("{}: fmi2OK and no state", what())));
                        }
                        s
                    }
                },
                Call::SetState(i) => {
                    let p = match i {
                        Some(i) if !f.states.is_empty() => f.states[i.index(f.states.len())],
                        _ => std::ptr::null_mut(), // NULL: must be refused
                    };
                    let s = fmi2SetFMUstate(c, p);
                    if p.is_null() && fmi_success(s) {
                        return Err(TestCaseError::fail(format!("{}: fmi2SetFMUstate(NULL) returned fmi2OK", what())));
                    }
                    if fmi_success(s) {
                        // The restored newmark step (for the harness guard).
                        let mut x = [0.0];
                        if let Some(vr) = ifc.newmark_vr {
                            if fmi2GetReal(c, [vr].as_ptr(), 1, x.as_mut_ptr()) == FMI_OK {
                                newmark = x[0];
                            }
                        }
                    }
                    s
                }
                Call::FreeState(i) => {
                    let mut p = match i {
                        Some(i) if !f.states.is_empty() => f.states.swap_remove(i.index(f.states.len())),
                        _ => std::ptr::null_mut(),
                    };
                    let s = fmi2FreeFMUstate(c, &mut p);
                    if s == FMI_OK && !p.is_null() {
                        return Err(TestCaseError::fail(format!("{}: the freed state pointer was not set to NULL", what())));
                    }
                    s
                }
            }
        };
        st.calls += 1;
        match status {
            FMI_OK => st.ok += 1,
            1 => st.warning += 1,
            FMI_ERROR => st.error += 1,
            _ => st.other_status += 1,
        }
        status_ok_or_error(&what(), status)?;
        // A master reads every output after fmi2ExitInitializationMode and
        // each step, whatever they returned (with `read_all`, after every call).
        if seq.read_all || matches!(call, Call::Exit | Call::DoStep(..)) {
            let (s, out) = f.get_reals(&ifc.reals);
            status_ok_or_error(&format!("fmi2GetReal (all Reals) after {}", what()), s)?;
            if fmi_success(s) {
                st.get_real_ok += 1;
                if let Some((vr, x)) = ifc.reals.iter().zip(&out).find(|(_, x)| !x.is_finite()) {
                    return Err(TestCaseError::fail(format!(
                        "fmi2GetReal (all Reals) after {} (which returned {status}): fmi2OK with {} = {x}",
                        what(),
                        describe(drive, *vr)
                    )));
                }
            }
        }
    }
    // Whatever happened, fmi2Reset gives a usable instance again.
    unsafe {
        let expect_ok = |what: &str, s: i32| {
            if fmi_success(s) {
                Ok(())
            } else {
                Err(TestCaseError::fail(format!("after the sequence: {what} returned {s} (the instance is not usable after fmi2Reset)")))
            }
        };
        expect_ok("fmi2Reset", fmi2Reset(c))?;
        expect_ok("fmi2SetupExperiment", fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))?;
        expect_ok("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c))?;
        expect_ok("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c))?;
        expect_ok("fmi2DoStep(0, 1e-3)", fmi2DoStep(c, 0.0, 1e-3, 1))?;
        let (s, out) = f.get_reals(&ifc.reals);
        expect_ok("fmi2GetReal (all Reals)", s)?;
        if let Some((vr, x)) = ifc.reals.iter().zip(&out).find(|(_, x)| !x.is_finite()) {
            return Err(TestCaseError::fail(format!("after reset and a step: {} = {x}", describe(drive, *vr))));
        }
    }
    let statuses = f.free_states();
    if statuses.iter().any(|&s| s != FMI_OK) {
        return Err(TestCaseError::fail(format!("fmi2FreeFMUstate returned {statuses:?}")));
    }
    drop(f); // fmi2FreeInstance
    Ok(())
}

#[test]
fn random_call_sequences() {
    let n = cases("FUZZ_CASES_CALLS", CASES_CALLS);
    // The model files of fmi2SetString go when the test ends, pass or fail.
    struct RemoveOnDrop;
    impl Drop for RemoveOnDrop {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(model_files_dir());
        }
    }
    let _cleanup = RemoveOnDrop;
    let stats = RefCell::new(CallStats::default());
    let secs = run("random_call_sequences", n, sequence(), |seq| {
        let mut st = stats.borrow_mut();
        no_panic(|| format!("the call sequence {seq:?}"), || run_sequence(&seq, &mut st))?
    });
    let st = stats.into_inner();
    println!("random_call_sequences: {n} sequences in {secs:.2} s: {st:?}");
}
