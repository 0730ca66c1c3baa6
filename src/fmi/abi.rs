//! The FMI 2.0 C ABI: the 34 functions of fmi2Functions.h with the
//! standard's exact C types, exported unmangled from the cdylib. Each body
//! runs inside [`guard`], so a Rust panic becomes fmi2Fatal with a log
//! message and never unwinds into the importer.

#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals, clippy::missing_safety_doc)]

use super::instance::{Instance, Mode, Snapshot, Status};
use libc::{c_char, c_int, c_uint, c_void, size_t};
use std::ffi::{CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, Once, OnceLock};

pub type fmi2Component = *mut c_void;
pub type fmi2ComponentEnvironment = *mut c_void;
pub type fmi2FMUstate = *mut c_void;
pub type fmi2ValueReference = c_uint;
pub type fmi2Real = f64;
pub type fmi2Integer = c_int;
pub type fmi2Boolean = c_int;
pub type fmi2Char = c_char;
pub type fmi2String = *const fmi2Char;
pub type fmi2Byte = c_char;
pub type fmi2Status = c_int;
pub type fmi2Type = c_int;
pub type fmi2StatusKind = c_int;

pub const fmi2ModelExchange: fmi2Type = 0;
pub const fmi2CoSimulation: fmi2Type = 1;
const fmi2True: fmi2Boolean = 1;
const fmi2False: fmi2Boolean = 0;

const OK: fmi2Status = Status::Ok as c_int;
const ERROR: fmi2Status = Status::Error as c_int;
const FATAL: fmi2Status = Status::Fatal as c_int;

pub type fmi2CallbackLogger = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(size_t, size_t) -> *mut c_void;
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
pub type fmi2StepFinished = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status);

#[repr(C)]
pub struct fmi2CallbackFunctions {
    pub logger: Option<fmi2CallbackLogger>,
    pub allocateMemory: Option<fmi2CallbackAllocateMemory>,
    pub freeMemory: Option<fmi2CallbackFreeMemory>,
    pub stepFinished: Option<fmi2StepFinished>,
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// The instance behind an fmi2Component.
struct Component {
    inst: Instance,
}

/// Copyable parts of the callbacks, for the log sink (the struct itself may
/// not outlive fmi2Instantiate).
#[derive(Clone, Copy)]
struct Logger {
    logger: Option<fmi2CallbackLogger>,
    env: usize,
}

fn c_str<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

fn sink(name: &str, l: Logger) -> super::instance::LogSink {
    let name = CString::new(name.replace('\0', "")).unwrap_or_default();
    Box::new(move |status: Status, category: &str, msg: &str| {
        if let Some(f) = l.logger {
            let cat = CString::new(category).unwrap_or_default();
            let msg = CString::new(msg.replace('\0', "")).unwrap_or_default();
            // "%s" so that a '%' in the message is never read as a format.
            unsafe { f(l.env as *mut c_void, name.as_ptr(), status as c_int, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) };
        }
    })
}

/// Where the last panic happened, for the log message that replaces the
/// default hook's stderr text.
static PANIC_SITE: Mutex<Option<String>> = Mutex::new(None);

/// Replaces the default panic hook (which prints to the importer's stderr)
/// by one that only records the site; [`guard_args`] logs it. Safe in a
/// cdylib: the hook belongs to this library's own copy of std, so it never
/// sees the host's panics and cannot outlive the library. The closure
/// captures nothing (no allocation to leak at unload).
fn quiet_panics() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let site = info.location().map(|l| format!("{}:{}", l.file(), l.line()));
            if let (Some(site), Ok(mut last)) = (site, PANIC_SITE.lock()) {
                *last = Some(site);
            }
        }))
    });
}

/// Fault injection for the tests: `DRIVETRAIN_FMU_PANIC_IN=fmi2DoStep`
/// makes that function panic inside its guard, so a test can show what an
/// importer sees (read once per load).
fn injected_panic(func: &str) -> bool {
    static AT: OnceLock<Option<String>> = OnceLock::new();
    AT.get_or_init(|| std::env::var("DRIVETRAIN_FMU_PANIC_IN").ok()).as_deref() == Some(func)
}

/// Runs `f` on the instance behind `c`, turning a panic into fmi2Fatal.
fn guard(c: fmi2Component, func: &str, f: impl FnOnce(&mut Instance) -> fmi2Status) -> fmi2Status {
    guard_args(c, func, String::new, f)
}

/// [`guard`] that logs the call's arguments under `logCalls` (formatted only then).
fn guard_args(c: fmi2Component, func: &str, args: impl FnOnce() -> String, f: impl FnOnce(&mut Instance) -> fmi2Status) -> fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    let comp = unsafe { &mut *(c as *mut Component) };
    if comp.inst.logs_calls() {
        comp.inst.log_call(&format!("{func}({})", args()));
    }
    let run = || {
        if injected_panic(func) {
            panic!("injected by DRIVETRAIN_FMU_PANIC_IN");
        }
        f(&mut comp.inst)
    };
    match catch_unwind(AssertUnwindSafe(run)) {
        Ok(s) => s,
        Err(payload) => {
            let why = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let site = PANIC_SITE.lock().ok().and_then(|mut s| s.take()).map(|s| format!(" at {s}")).unwrap_or_default();
            let inst = &mut comp.inst;
            inst.mode = Mode::Error;
            let _ = catch_unwind(AssertUnwindSafe(|| inst.log(Status::Fatal, &format!("{func}: internal error (panic{site}): {why}"))));
            FATAL
        }
    }
}

/// Runs `f` on a short-lived thread joined before returning (inline if none
/// can be started). Why: faer's dense kernels keep thread-local scratch
/// buffers whose destructors glibc registers against this library, and a
/// library with destructors pending on a live thread is never unmapped by
/// dlclose — every load by a master would stay in memory. A worker thread
/// that ends runs them, so the importer's threads never hold any, and no
/// thread outlives the call. The thread is a bare pthread: `std::thread`
/// itself registers such a destructor on the spawning thread. Log messages
/// are queued meanwhile and reach the importer's logger on its own thread.
fn on_worker(inst: &mut Instance, f: impl FnOnce(&mut Instance) -> fmi2Status) -> fmi2Status {
    inst.defer_logs(true);
    let mut job = Some(f);
    let mut out: Option<std::thread::Result<fmi2Status>> = None;
    let ran = {
        let inst_ref = &mut *inst;
        let mut body = || {
            if let Some(f) = job.take() {
                out = Some(catch_unwind(AssertUnwindSafe(|| f(&mut *inst_ref))));
            }
        };
        run_on_pthread(&mut body)
    };
    let status = match out {
        Some(Ok(s)) => s,
        Some(Err(payload)) => {
            inst.flush_logs();
            std::panic::resume_unwind(payload)
        }
        None => {
            debug_assert!(!ran);
            inst.flush_logs();
            match job.take() {
                Some(f) => f(inst),
                None => FATAL,
            }
        }
    };
    inst.flush_logs();
    status
}

/// Runs `f` on a new pthread and joins it; false if none could be created.
fn run_on_pthread(f: &mut dyn FnMut()) -> bool {
    extern "C" fn trampoline(arg: *mut c_void) -> *mut c_void {
        // SAFETY: `arg` is the `&mut &mut dyn FnMut()` below, alive until the join.
        let f = unsafe { &mut *(arg as *mut &mut dyn FnMut()) };
        // `f` catches its own panics; this keeps any other from unwinding into C.
        if catch_unwind(AssertUnwindSafe(|| f())).is_err() {
            std::process::abort();
        }
        std::ptr::null_mut()
    }
    let mut obj: &mut dyn FnMut() = f;
    unsafe {
        let mut attr: libc::pthread_attr_t = std::mem::zeroed();
        if libc::pthread_attr_init(&mut attr) != 0 {
            return false;
        }
        // The importer's default may be small; the numerics want a few MB.
        libc::pthread_attr_setstacksize(&mut attr, 16 << 20);
        let mut tid: libc::pthread_t = std::mem::zeroed();
        let rc = libc::pthread_create(&mut tid, &attr, trampoline, &mut obj as *mut &mut dyn FnMut() as *mut c_void);
        libc::pthread_attr_destroy(&mut attr);
        if rc != 0 {
            return false;
        }
        libc::pthread_join(tid, std::ptr::null_mut());
    }
    true
}

/// Slices from C arrays; null with n > 0 is refused.
unsafe fn slice<'a, T>(p: *const T, n: size_t) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts(p, n))
    }
}
unsafe fn slice_mut<'a, T>(p: *mut T, n: size_t) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        Some(std::slice::from_raw_parts_mut(p, n))
    }
}

const GET_STATES: &[Mode] = &[Mode::InitializationMode, Mode::StepComplete, Mode::StepFailed, Mode::Terminated, Mode::Error];
const SET_STATES: &[Mode] = &[Mode::Instantiated, Mode::InitializationMode, Mode::StepComplete];

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> fmi2String {
    c"2.0".as_ptr()
}

/// Reads the packaged model from `resources/model.json` under the resource
/// URI; the embedded default when there is none.
fn packaged_model(resource_location: Option<&str>) -> Result<(crate::model::Model, Option<std::path::PathBuf>), String> {
    let Some(uri) = resource_location.filter(|u| !u.is_empty()) else { return Ok((crate::model::Model::paper_default(), None)) };
    let dir = std::path::PathBuf::from(file_uri_path(uri));
    let file = dir.join("model.json");
    // A packaged FMU always has its model: never fall back silently to another.
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{} (from resource location {uri:?}): {e}", file.display()))?;
    let model = crate::model::Model::from_json(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    Ok((model, Some(dir)))
}

/// The path a `file:` URI names (RFC 8089: file:///p, file://localhost/p and
/// file:/p all name /p; percent-escapes decoded); anything else unchanged.
pub(crate) fn file_uri_path(uri: &str) -> String {
    let path = if let Some(rest) = uri.strip_prefix("file://") {
        rest.strip_prefix("localhost").unwrap_or(rest)
    } else if let Some(rest) = uri.strip_prefix("file:") {
        rest
    } else {
        return uri.to_string();
    };
    percent_decode(path)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Some(v) = std::str::from_utf8(&b[i + 1..i + 3]).ok().and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // faer's default is a rayon pool: in an FMU its threads would outlive
        // every instance and pin the library. The systems are a few hundred
        // DOFs, where threads do not pay: sequential (this library's own faer).
        faer::set_global_parallelism(faer::Par::Seq);
        quiet_panics();
        let logger = if functions.is_null() {
            Logger { logger: None, env: 0 }
        } else {
            Logger { logger: (*functions).logger, env: (*functions).componentEnvironment as usize }
        };
        let name = c_str(instanceName).unwrap_or("").to_string();
        let say = |msg: &str| sink(&name, logger)(Status::Error, "logStatusError", msg);
        if name.is_empty() {
            say("fmi2Instantiate: instanceName must be a non-empty string");
            return std::ptr::null_mut();
        }
        if fmuType != fmi2CoSimulation {
            say(&format!("fmi2Instantiate: fmuType {fmuType}: this FMU supports Co-Simulation only"));
            return std::ptr::null_mut();
        }
        let (model, resource_dir) = match packaged_model(c_str(fmuResourceLocation)) {
            Ok(m) => m,
            Err(e) => {
                say(&format!("fmi2Instantiate: cannot read the packaged model: {e}"));
                return std::ptr::null_mut();
            }
        };
        if let Err(e) = model.validate() {
            say(&format!("fmi2Instantiate: packaged model: {e}"));
            return std::ptr::null_mut();
        }
        // One binary serves both drives: the GUID the importer read from
        // modelDescription.xml says which interface it was packaged with.
        use crate::fmi::variables::{model_identifier, VariableTable};
        use crate::model::Drive;
        let tables: Vec<(Drive, String)> =
            [Drive::Speed, Drive::Torque].into_iter().map(|d| (d, VariableTable::for_model(&model, d).guid())).collect();
        let Some(&(drive, _)) = tables.iter().find(|(_, g)| c_str(fmuGUID) == Some(g.as_str())) else {
            say(&format!(
                "fmi2Instantiate: GUID {:?} matches neither this FMU's speed drive ({}, {}) nor its torque drive ({}, {})",
                c_str(fmuGUID),
                model_identifier(Drive::Speed),
                tables[0].1,
                model_identifier(Drive::Torque),
                tables[1].1
            ));
            return std::ptr::null_mut();
        };
        if let Err(e) = model.for_drive(drive) {
            say(&format!("fmi2Instantiate: packaged model, {} drive: {e}", drive.name()));
            return std::ptr::null_mut();
        }
        let mut inst = Instance::new(&name, model, drive, loggingOn != fmi2False, sink(&name, logger));
        inst.resource_dir = resource_dir;
        // Live instances of this library copy, this one included: a master
        // (or a test) sees at once whether freed instances stay allocated.
        let live = LIVE_INSTANCES.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        inst.log(Status::Ok, &format!("fmi2Instantiate: {live} live instance(s) of this library"));
        Box::into_raw(Box::new(Component { inst })) as fmi2Component
    }));
    result.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Component))));
        LIVE_INSTANCES.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
    }
}

/// Instances allocated by fmi2Instantiate and not yet freed.
static LIVE_INSTANCES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: size_t,
    categories: *const fmi2String,
) -> fmi2Status {
    guard(c, "fmi2SetDebugLogging", |inst| {
        let Some(cats) = slice(categories, nCategories) else { return inst.error("fmi2SetDebugLogging: categories is NULL") as c_int };
        let names: Vec<String> = cats.iter().filter_map(|&p| c_str(p).map(str::to_string)).collect();
        if names.len() != cats.len() {
            return inst.error("fmi2SetDebugLogging: a category name is NULL or not UTF-8") as c_int;
        }
        inst.set_debug_logging(loggingOn != fmi2False, &names) as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    let args = || format!("startTime = {startTime:?} s");
    guard_args(c, "fmi2SetupExperiment", args, |inst| {
        if let Err(s) = inst.check("fmi2SetupExperiment", &[Mode::Instantiated]) {
            return s as c_int;
        }
        if !startTime.is_finite() {
            return inst.error(&format!("fmi2SetupExperiment: startTime = {startTime} must be finite")) as c_int;
        }
        inst.start_time = startTime;
        inst.time = startTime;
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2EnterInitializationMode", |inst| inst.enter_initialization_mode() as c_int)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2ExitInitializationMode", |inst| on_worker(inst, |inst| inst.exit_initialization_mode() as c_int))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2Terminate", |inst| {
        if let Err(s) = inst.check("fmi2Terminate", &[Mode::StepComplete, Mode::StepFailed]) {
            return s as c_int;
        }
        inst.mode = Mode::Terminated;
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2Reset", |inst| {
        inst.reset();
        OK
    })
}

macro_rules! getter {
    ($fname:ident, $t:ty, $method:ident, $conv:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *mut $t) -> fmi2Status {
            let args = || slice(vr, nvr).map_or("NULL".into(), |r| format!("vr {r:?}"));
            guard_args(c, stringify!($fname), args, |inst| {
                let body = |inst: &mut Instance| {
                    if let Err(s) = inst.check(stringify!($fname), GET_STATES) {
                        return s as c_int;
                    }
                    let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                        return inst.error(concat!(stringify!($fname), ": vr or value is NULL")) as c_int;
                    };
                    for (r, o) in vrs.iter().zip(out.iter_mut()) {
                        match inst.$method(*r) {
                            Ok(v) => *o = $conv(v),
                            Err(e) => return inst.error(&format!("{}: {e}", stringify!($fname))) as c_int,
                        }
                    }
                    OK
                };
                // Outputs asked for before the plant exists build it: numerics.
                if inst.plant.is_none() {
                    on_worker(inst, body)
                } else {
                    body(inst)
                }
            })
        }
    };
}

getter!(fmi2GetReal, fmi2Real, get_real, |v: f64| v);
getter!(fmi2GetInteger, fmi2Integer, get_integer, |v: i32| v);
getter!(fmi2GetBoolean, fmi2Boolean, get_boolean, |v: bool| if v { fmi2True } else { fmi2False });

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *mut fmi2String) -> fmi2Status {
    // The returned strings live in the instance until its next fmi2GetString.
    guard(c, "fmi2GetString", |inst| {
        if let Err(s) = inst.check("fmi2GetString", GET_STATES) {
            return s as c_int;
        }
        let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
            return inst.error("fmi2GetString: vr or value is NULL") as c_int;
        };
        let mut held = Vec::new();
        for r in vrs {
            match inst.get_string(*r) {
                Ok(s) => held.push(CString::new(s).unwrap_or_default()),
                Err(e) => return inst.error(&format!("fmi2GetString: {e}")) as c_int,
            }
        }
        for (o, s) in out.iter_mut().zip(&held) {
            *o = s.as_ptr();
        }
        inst.string_buffer = held;
        OK
    })
}

macro_rules! setter {
    ($fname:ident, $t:ty, $method:ident, $conv:expr) => {
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *const $t) -> fmi2Status {
            let args = || match (slice(vr, nvr), slice(value, nvr)) {
                (Some(r), Some(v)) => r.iter().zip(v).map(|(r, v)| format!("vr {r} = {:?}", v)).collect::<Vec<_>>().join(", "),
                _ => "NULL".into(),
            };
            guard_args(c, stringify!($fname), args, |inst| {
                if let Err(s) = inst.check(stringify!($fname), SET_STATES) {
                    return s as c_int;
                }
                let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                    return inst.error(concat!(stringify!($fname), ": vr or value is NULL")) as c_int;
                };
                // All or nothing: validate on a copy so a refused value
                // leaves the instance as it was.
                let before = inst.settings();
                for (r, v) in vrs.iter().zip(vals) {
                    if let Err(e) = inst.$method(*r, $conv(*v)) {
                        inst.restore_settings(before);
                        return inst.error(&format!("{}: {e}", stringify!($fname))) as c_int;
                    }
                }
                OK
            })
        }
    };
}

setter!(fmi2SetReal, fmi2Real, set_real, |v: f64| v);
setter!(fmi2SetInteger, fmi2Integer, set_integer, |v: i32| v);
setter!(fmi2SetBoolean, fmi2Boolean, set_boolean, |v: c_int| v != fmi2False);

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2String,
) -> fmi2Status {
    guard(c, "fmi2SetString", |inst| {
        if let Err(s) = inst.check("fmi2SetString", SET_STATES) {
            return s as c_int;
        }
        let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
            return inst.error("fmi2SetString: vr or value is NULL") as c_int;
        };
        let before = inst.settings();
        for (r, &v) in vrs.iter().zip(vals) {
            let Some(s) = c_str(v) else {
                inst.restore_settings(before);
                return inst.error("fmi2SetString: value is NULL or not UTF-8") as c_int;
            };
            if let Err(e) = inst.set_string(*r, s) {
                inst.restore_settings(before);
                return inst.error(&format!("fmi2SetString: {e}")) as c_int;
            }
        }
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    guard(c, "fmi2GetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2GetFMUstate: FMUstate pointer is NULL") as c_int;
        }
        let snap = inst.snapshot();
        if !(*state).is_null() {
            // Overwrite the state the importer passes back in.
            *((*state) as *mut Snapshot) = snap;
        } else {
            *state = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
        }
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    guard(c, "fmi2SetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2SetFMUstate: FMUstate is NULL") as c_int;
        }
        let snap = &*(state as *const Snapshot);
        inst.restore(snap);
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    guard(c, "fmi2FreeFMUstate", |_inst| {
        if !state.is_null() && !(*state).is_null() {
            drop(Box::from_raw((*state) as *mut Snapshot));
            *state = std::ptr::null_mut();
        }
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, state: fmi2FMUstate, size: *mut size_t) -> fmi2Status {
    guard(c, "fmi2SerializedFMUstateSize", |inst| {
        if state.is_null() || size.is_null() {
            return inst.error("fmi2SerializedFMUstateSize: NULL argument") as c_int;
        }
        *size = inst.serialize(&*(state as *const Snapshot)).len();
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: fmi2Component, state: fmi2FMUstate, bytes: *mut fmi2Byte, size: size_t) -> fmi2Status {
    guard(c, "fmi2SerializeFMUstate", |inst| {
        if state.is_null() || bytes.is_null() {
            return inst.error("fmi2SerializeFMUstate: NULL argument") as c_int;
        }
        let data = inst.serialize(&*(state as *const Snapshot));
        if data.len() > size {
            return inst.error(&format!("fmi2SerializeFMUstate: buffer of {size} bytes, the state needs {}", data.len())) as c_int;
        }
        std::ptr::copy_nonoverlapping(data.as_ptr(), bytes as *mut u8, data.len());
        OK
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: size_t,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, "fmi2DeSerializeFMUstate", |inst| {
        on_worker(inst, |inst| {
            let (Some(data), false) = (slice(bytes as *const u8, size), state.is_null()) else {
                return inst.error("fmi2DeSerializeFMUstate: NULL argument") as c_int;
            };
            match inst.deserialize(data) {
                Ok(snap) => {
                    if !(*state).is_null() {
                        *((*state) as *mut Snapshot) = snap;
                    } else {
                        *state = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
                    }
                    OK
                }
                Err(e) => inst.error(&format!("fmi2DeSerializeFMUstate: {e}")) as c_int,
            }
        })
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown: *const fmi2ValueReference,
    _nUnknown: size_t,
    _vKnown: *const fmi2ValueReference,
    _nKnown: size_t,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2GetDirectionalDerivative", |inst| {
        inst.error("fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)") as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: size_t,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2SetRealInputDerivatives", |inst| {
        inst.error("fmi2SetRealInputDerivatives: inputs are held over a step (canInterpolateInputs=false)") as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: size_t,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, "fmi2GetRealOutputDerivatives", |inst| {
        inst.error("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)") as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let args = || format!("t = {currentCommunicationPoint:?} s, h = {communicationStepSize:?} s");
    guard_args(c, "fmi2DoStep", args, |inst| {
        on_worker(inst, |inst| inst.do_step(currentCommunicationPoint, communicationStepSize) as c_int)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    guard(c, "fmi2CancelStep", |inst| inst.error("fmi2CancelStep: fmi2DoStep never returns fmi2Pending") as c_int)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, _s: fmi2StatusKind, _value: *mut fmi2Status) -> fmi2Status {
    guard(c, "fmi2GetStatus", |inst| inst.error("fmi2GetStatus: no asynchronous steps, nothing to report") as c_int)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    guard(c, "fmi2GetRealStatus", |inst| {
        // fmi2LastSuccessfulTime = 2
        if s == 2 && !value.is_null() {
            *value = inst.time;
            OK
        } else {
            inst.error(&format!("fmi2GetRealStatus: status kind {s} not provided")) as c_int
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, s: fmi2StatusKind, _value: *mut fmi2Integer) -> fmi2Status {
    guard(c, "fmi2GetIntegerStatus", |inst| inst.error(&format!("fmi2GetIntegerStatus: status kind {s} not provided")) as c_int)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status {
    guard(c, "fmi2GetBooleanStatus", |inst| {
        // fmi2Terminated = 3: never asks the master to stop.
        if s == 3 && !value.is_null() {
            *value = fmi2False;
            OK
        } else {
            inst.error(&format!("fmi2GetBooleanStatus: status kind {s} not provided")) as c_int
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, s: fmi2StatusKind, _value: *mut fmi2String) -> fmi2Status {
    guard(c, "fmi2GetStringStatus", |inst| inst.error(&format!("fmi2GetStringStatus: status kind {s} not provided")) as c_int)
}
