//! The FMI 2.0 C ABI: the 34 functions of fmi2Functions.h with the
//! standard's exact C types, exported unmangled from the cdylib. Generic:
//! one library serves every [`Slave`] the project packages (the list is
//! [`Component`]); fmi2Instantiate picks the one the FMU's resources name
//! ([`FmuKind::of_resources`]), and every other function dispatches on it. Each body runs
//! inside [`guard`], so a Rust panic becomes fmi2Fatal with a log message
//! and never unwinds into the importer.
//!
//! # Safety contract
//! What every exported function relies on, and what it checks instead of
//! trusting:
//! - **Components.** An `fmi2Component` is used only if this library
//!   allocated it in fmi2Instantiate and has not freed it: the live ones are
//!   kept in a registry ([`COMPONENTS`]), looked up before any dereference,
//!   so NULL, a foreign, a freed or a twice-freed pointer gets fmi2Error and
//!   nothing is read through it. The importer must not call into one
//!   instance from two threads at once (FMI 2.0 §2.1.2); calls on different
//!   instances may run concurrently.
//! - **FMU states.** An `fmi2FMUstate` is used only if this instance made it
//!   (fmi2GetFMUstate or fmi2DeSerializeFMUstate) and has not freed it: each
//!   component lists its states, so a foreign or freed one gets fmi2Error.
//!   fmi2FreeInstance frees the states the importer did not.
//! - **Arrays and strings.** `vr`/`value` arrays must hold `nvr` elements,
//!   strings must be NUL-terminated, out-pointers must be writable, as
//!   fmi2Functions.h requires; NULL is refused (with n > 0), nothing else
//!   about them can be checked.
//! - **Callbacks.** The logger's function pointer and environment are
//!   copied at fmi2Instantiate and called until fmi2FreeInstance, as the
//!   standard allows.

#![allow(non_snake_case, non_camel_case_types, non_upper_case_globals)]
#![deny(unsafe_op_in_unsafe_fn)]

use super::drivetrain::Drivetrain;
use super::instance::{FmiState, Instance, Snapshot};
use super::logging::{Log, LogSink, Status};
use super::slave::Slave;
use super::variables::FmuKind;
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

// fmi2StatusKind (fmi2FunctionTypes.h).
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
pub const fmi2PendingStatus: fmi2StatusKind = 1;
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
pub const fmi2Terminated: fmi2StatusKind = 3;

const OK: Status = Status::Ok;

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

/// One instance of slave `S` and the FMU states it made.
struct Comp<S: Slave> {
    inst: Instance<S>,
    /// FMU states this instance allocated and the importer has not freed.
    states: Vec<*mut Snapshot<S>>,
}

/// What an fmi2Component points to: an instance of one of the slaves this
/// library serves.
enum Component {
    Drivetrain(Comp<Drivetrain>),
    Rotor(Comp<super::rotor::RotorSlave>),
    Controller(Comp<super::controller::ControllerSlave>),
}

/// Runs `$body` with `$k` bound to the instance behind `$comp`, whichever
/// slave it is (the body is compiled once per slave).
macro_rules! each {
    ($comp:expr, $k:ident => $body:expr) => {
        match $comp {
            Component::Drivetrain($k) => $body,
            Component::Rotor($k) => $body,
            Component::Controller($k) => $body,
        }
    };
}

impl<S: Slave> Comp<S> {
    fn new(inst: Instance<S>) -> Comp<S> {
        Comp { inst, states: Vec::new() }
    }

    fn owns(&self, s: fmi2FMUstate) -> bool {
        !s.is_null() && self.states.contains(&(s as *mut Snapshot<S>))
    }

    /// Frees state `s` of this instance (listed: checked by the caller).
    fn free_state(&mut self, s: fmi2FMUstate) {
        let p = s as *mut Snapshot<S>;
        self.states.retain(|&q| q != p);
        // SAFETY: was listed, so a live Box<Snapshot<S>>; delisted first.
        drop(unsafe { Box::from_raw(p) });
    }

    /// The state `s` if this instance made it, else an error naming `func`.
    fn state(&self, func: &str, s: fmi2FMUstate) -> Result<&Snapshot<S>, Status> {
        self.inst.check_states(func)?;
        if self.owns(s) {
            // SAFETY: listed in `states`, so a live Box<Snapshot<S>> of this instance.
            Ok(unsafe { &*(s as *const Snapshot<S>) })
        } else {
            Err(self.inst.error(&format!("{func}: FMUstate {s:p} was not made by this instance (or was freed)")))
        }
    }

    /// Stores `snap` in `*out`: into the state already there (which must be
    /// this instance's) or a new one.
    fn put_state(&mut self, func: &str, out: &mut fmi2FMUstate, snap: Snapshot<S>) -> Status {
        if out.is_null() {
            let p = Box::into_raw(Box::new(snap));
            self.states.push(p);
            *out = p as fmi2FMUstate;
            return OK;
        }
        if !self.owns(*out) {
            return self.inst.error(&format!("{func}: FMUstate {:p} was not made by this instance (or was freed)", *out));
        }
        // SAFETY: listed in `states`: a live Box<Snapshot<S>> of this
        // instance, not otherwise borrowed during this call.
        unsafe { *(*out as *mut Snapshot<S>) = snap };
        OK
    }
}

impl<S: Slave> Drop for Comp<S> {
    fn drop(&mut self) {
        for p in self.states.drain(..) {
            // SAFETY: every listed pointer came from Box::into_raw and is
            // removed from the list when freed, so each is freed once.
            drop(unsafe { Box::from_raw(p) });
        }
    }
}

/// Addresses of the live components (allocated by fmi2Instantiate, not
/// yet freed).
static COMPONENTS: Mutex<Vec<usize>> = Mutex::new(Vec::new());

fn components() -> std::sync::MutexGuard<'static, Vec<usize>> {
    COMPONENTS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Registers a new component; returns how many are live.
fn register(c: *mut Component) -> usize {
    let mut list = components();
    list.push(c as usize);
    list.len()
}

/// Removes `c` from the registry; false if it was not live.
fn unregister(c: fmi2Component) -> bool {
    let mut list = components();
    let Some(i) = list.iter().position(|&p| p == c as usize) else { return false };
    list.swap_remove(i);
    if list.is_empty() {
        // Statics are not dropped at dlclose: hold no heap memory when idle.
        *list = Vec::new();
    }
    true
}

/// Copyable parts of the callbacks, for the log sink (the struct itself may
/// not outlive fmi2Instantiate).
#[derive(Clone, Copy)]
struct Logger {
    logger: Option<fmi2CallbackLogger>,
    env: usize,
}

/// The string at `p`, if not NULL and UTF-8.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string that outlives `'a`.
unsafe fn c_str<'a>(p: fmi2String) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        // SAFETY: not NULL, and NUL-terminated by the caller's contract.
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

fn sink(name: &str, l: Logger) -> LogSink {
    let name = CString::new(name.replace('\0', "")).unwrap_or_default();
    Box::new(move |status: Status, category: &str, msg: &str| {
        if let Some(f) = l.logger {
            let cat = CString::new(category).unwrap_or_default();
            let msg = CString::new(msg.replace('\0', "")).unwrap_or_default();
            // SAFETY: the importer's logger, valid until fmi2FreeInstance (the
            // sink dies with the instance); every string argument is a live
            // CString, and "%s" keeps a '%' in the message from being read
            // as a format.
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

/// Runs `f` on a short-lived thread joined before returning (inline if none
/// can be started). Why: faer's dense kernels keep thread-local scratch
/// buffers whose destructors glibc registers against this library, and a
/// library with destructors pending on a live thread is never unmapped by
/// dlclose — every load by a master would stay in memory. A worker thread
/// that ends runs them, so the importer's threads never hold any, and no
/// thread outlives the call. The thread is a bare pthread: `std::thread`
/// itself registers such a destructor on the spawning thread. Log messages
/// are queued meanwhile and reach the importer's logger on its own thread.
fn on_worker<S: Slave>(inst: &mut Instance<S>, f: impl FnOnce(&mut Instance<S>) -> Status) -> Status {
    inst.log.defer(true);
    let mut job = Some(f);
    let mut out: Option<std::thread::Result<Status>> = None;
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
            inst.log.flush();
            std::panic::resume_unwind(payload)
        }
        None => {
            debug_assert!(!ran);
            inst.log.flush();
            match job.take() {
                Some(f) => f(inst),
                None => Status::Fatal,
            }
        }
    };
    inst.log.flush();
    status
}

/// The stack of the worker thread: the importer's default may be small
/// (Windows gives 1 MB), the numerics want a few MB.
const WORKER_STACK_BYTES: usize = 16 << 20;

/// Runs `f` on a new pthread and joins it; false if none could be created.
#[cfg(unix)]
fn run_on_pthread(f: &mut dyn FnMut()) -> bool {
    extern "C" fn trampoline(arg: *mut c_void) -> *mut c_void {
        // SAFETY: `arg` is the `&mut &mut dyn FnMut()` below, alive until the join.
        let f = unsafe { &mut *(arg as *mut &mut dyn FnMut()) };
        // `f` catches its own panics; this keeps any other from unwinding into C.
        if catch_unwind(AssertUnwindSafe(f)).is_err() {
            std::process::abort();
        }
        std::ptr::null_mut()
    }
    let mut obj: &mut dyn FnMut() = f;
    // SAFETY: plain pthread calls on locals; `obj` outlives the thread,
    // which is joined before this function returns.
    unsafe {
        let mut attr: libc::pthread_attr_t = std::mem::zeroed();
        if libc::pthread_attr_init(&mut attr) != 0 {
            return false;
        }
        libc::pthread_attr_setstacksize(&mut attr, WORKER_STACK_BYTES);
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

/// Windows: std's own thread, scoped and joined before returning. Its
/// thread-local destructors (faer's scratch) run when it exits, through
/// the TLS callback of this DLL's copy of std, and spawning leaves nothing
/// on the importer's thread, so FreeLibrary unmaps the DLL as on Linux
/// (the Wine test unloads and reloads it).
#[cfg(not(unix))]
fn run_on_pthread(f: &mut dyn FnMut()) -> bool {
    /// The job crosses to a thread that is joined before the borrow ends.
    struct Job<'a>(&'a mut dyn FnMut());
    // SAFETY: the worker is the only user of the job while it runs and is
    // joined before `f`'s borrow ends (the scope below).
    unsafe impl Send for Job<'_> {}
    impl Job<'_> {
        fn run(self) {
            (self.0)()
        }
    }
    let job = Job(f);
    std::thread::scope(|s| match std::thread::Builder::new().stack_size(WORKER_STACK_BYTES).spawn_scoped(s, move || job.run()) {
        Ok(h) => {
            // `f` catches its own panics; any other is a bug: stop here.
            if h.join().is_err() {
                std::process::abort();
            }
            true
        }
        Err(_) => false,
    })
}

/// Runs `f` on the component behind `c`, turning a panic into fmi2Fatal.
///
/// # Safety
/// See the module's contract: `c` may be any pointer (only a registered
/// one is dereferenced); no other call on the same instance may run.
unsafe fn guard(c: fmi2Component, func: &str, f: impl FnOnce(&mut Component) -> Status) -> fmi2Status {
    // SAFETY: the caller's contract, passed on.
    unsafe { guard_args(c, func, String::new, f) }
}

/// [`guard`] that logs the call's arguments under `logCalls` (formatted only then).
///
/// # Safety
/// As [`guard`].
unsafe fn guard_args(c: fmi2Component, func: &str, args: impl FnOnce() -> String, f: impl FnOnce(&mut Component) -> Status) -> fmi2Status {
    if !components().contains(&(c as usize)) {
        // NULL, foreign or freed: nothing to log to, nothing is read.
        return Status::Error as fmi2Status;
    }
    // SAFETY: registered, so a live Box<Component> from fmi2Instantiate; the
    // importer makes no other call on it meanwhile (the contract).
    let comp = unsafe { &mut *(c as *mut Component) };
    let run = AssertUnwindSafe(|| {
        let log = each!(&*comp, k => &k.inst.log);
        if log.logs_calls() {
            log.log_call(&format!("{func}({})", args()));
        }
        if injected_panic(func) {
            panic!("injected by DRIVETRAIN_FMU_PANIC_IN");
        }
        f(&mut *comp)
    });
    let status = match catch_unwind(run) {
        Ok(s) => s,
        Err(payload) => {
            let why = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let site = PANIC_SITE.lock().ok().and_then(|mut s| s.take()).map(|s| format!(" at {s}")).unwrap_or_default();
            let log = each!(&mut *comp, k => {
                k.inst.state = FmiState::Error;
                &k.inst.log
            });
            let _ = catch_unwind(AssertUnwindSafe(|| log.log(Status::Fatal, &format!("{func}: internal error (panic{site}): {why}"))));
            Status::Fatal
        }
    };
    status as fmi2Status
}

/// A slice from a C array; NULL with n > 0 is refused.
///
/// # Safety
/// `p` is NULL or points to `n` initialised elements that outlive `'a` and
/// are not written meanwhile.
unsafe fn slice<'a, T>(p: *const T, n: size_t) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: not NULL, `n` elements by the caller's contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array; NULL with n > 0 is refused.
///
/// # Safety
/// `p` is NULL or points to `n` writable elements that outlive `'a`, not
/// otherwise accessed meanwhile.
unsafe fn slice_mut<'a, T>(p: *mut T, n: size_t) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: not NULL, `n` writable elements by the caller's contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> fmi2String {
    c"2.0".as_ptr()
}

/// # Safety
/// Strings NULL or NUL-terminated; `functions` NULL or a valid
/// fmi2CallbackFunctions (read here only; the logger pointer is kept).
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
        // SAFETY: NULL or a valid struct (the contract), read once here.
        let logger = match unsafe { functions.as_ref() } {
            None => Logger { logger: None, env: 0 },
            Some(f) => Logger { logger: f.logger, env: f.componentEnvironment as usize },
        };
        // SAFETY: NULL or NUL-terminated (the contract), for the call's duration.
        let (name, guid, resources) = unsafe { (c_str(instanceName), c_str(fmuGUID), c_str(fmuResourceLocation)) };
        let name = name.unwrap_or("").to_string();
        let say = |msg: &str| sink(&name, logger)(Status::Error, "logStatusError", msg);
        if name.is_empty() {
            say("fmi2Instantiate: instanceName must be a non-empty string");
            return std::ptr::null_mut();
        }
        if fmuType != fmi2CoSimulation {
            say(&format!("fmi2Instantiate: fmuType {fmuType}: this FMU supports Co-Simulation only"));
            return std::ptr::null_mut();
        }
        let log = || Log::new(loggingOn != fmi2False, sink(&name, logger));
        // The FMU's resources name its slave (the drivetrain without any).
        let made = match FmuKind::of_resources(resources) {
            FmuKind::Drivetrain => {
                Drivetrain::instantiate(resources, guid).map(|s| Component::Drivetrain(Comp::new(Instance::new(&name, s, log()))))
            }
            FmuKind::Rotor => {
                super::rotor::RotorSlave::instantiate(resources, guid).map(|s| Component::Rotor(Comp::new(Instance::new(&name, s, log()))))
            }
            FmuKind::Controller => super::controller::ControllerSlave::instantiate(resources, guid)
                .map(|s| Component::Controller(Comp::new(Instance::new(&name, s, log())))),
        };
        let comp = match made {
            Ok(c) => c,
            Err(e) => {
                say(&format!("fmi2Instantiate: {e}"));
                return std::ptr::null_mut();
            }
        };
        let c = Box::into_raw(Box::new(comp));
        // Live instances of this library copy, this one included: a master
        // (or a test) sees at once whether freed instances stay allocated.
        let live = register(c);
        // SAFETY: just allocated, not yet shared.
        each!(unsafe { &*c }, k => k.inst.log.log(Status::Ok, &format!("fmi2Instantiate: {live} live instance(s) of this library")));
        c as fmi2Component
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` any pointer (only a live component is freed, once).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if unregister(c) {
        // SAFETY: was registered, so a live Box<Component>; unregistered
        // first, so no later call can reach it.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(c as *mut Component) })));
    }
}

/// # Safety
/// `categories` NULL or `nCategories` strings (each NULL or NUL-terminated).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: size_t,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY (all `unsafe` blocks in these functions): the module's contract.
    unsafe {
        guard(c, "fmi2SetDebugLogging", |any| {
            each!(any, comp => {
                let inst = &mut comp.inst;
                let Some(cats) = slice(categories, nCategories) else { return inst.error("fmi2SetDebugLogging: categories is NULL") };
                let names: Vec<String> = cats.iter().filter_map(|&p| c_str(p).map(str::to_string)).collect();
                if names.len() != cats.len() {
                    return inst.error("fmi2SetDebugLogging: a category name is NULL or not UTF-8");
                }
                inst.set_debug_logging(loggingOn != fmi2False, &names)
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract.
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
    unsafe { guard_args(c, "fmi2SetupExperiment", args, |any| each!(any, comp => comp.inst.setup_experiment(startTime))) }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe { guard(c, "fmi2EnterInitializationMode", |any| each!(any, comp => comp.inst.enter_initialization_mode())) }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        guard(c, "fmi2ExitInitializationMode", |any| each!(any, comp => on_worker(&mut comp.inst, |inst| inst.exit_initialization_mode())))
    }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe { guard(c, "fmi2Terminate", |any| each!(any, comp => comp.inst.terminate())) }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe {
        guard(c, "fmi2Reset", |any| {
            each!(any, comp => {
                comp.inst.reset();
                OK
            })
        })
    }
}

/// fmi2Get* of every `vrs` into `out` through `get`; outputs asked for
/// before the slave's numerics exist build them, on the worker thread.
fn get_values<S: Slave, T>(
    inst: &mut Instance<S>,
    func: &str,
    vrs: &[fmi2ValueReference],
    out: &mut [T],
    get: impl Fn(&mut S, u32, &super::slave::Ctx) -> Result<T, String>,
) -> Status {
    if inst.slave.getters_build() {
        on_worker(inst, |inst| inst.get(func, vrs, out, get))
    } else {
        inst.get(func, vrs, out, get)
    }
}

macro_rules! getter {
    ($fname:ident, $t:ty, $method:ident, $conv:expr) => {
        /// # Safety
        /// `vr` and `value` NULL or `nvr` elements (value writable).
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *mut $t) -> fmi2Status {
            unsafe {
                let args = || slice(vr, nvr).map_or("NULL".into(), |r| format!("vr {r:?}"));
                guard_args(c, stringify!($fname), args, |any| each!(any, comp => {
                    let inst = &mut comp.inst;
                    let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                        return inst.error(concat!(stringify!($fname), ": vr or value is NULL"));
                    };
                    get_values(inst, stringify!($fname), vrs, out, |s, r, ctx| s.$method(r, ctx).map($conv))
                }))
            }
        }
    };
}

getter!(fmi2GetReal, fmi2Real, get_real, |v: f64| v);
getter!(fmi2GetInteger, fmi2Integer, get_integer, |v: i32| v);
getter!(fmi2GetBoolean, fmi2Boolean, get_boolean, |v: bool| if v { fmi2True } else { fmi2False });

/// # Safety
/// `vr` and `value` NULL or `nvr` elements (value writable). The strings
/// returned stay valid until the instance's next fmi2GetString.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *mut fmi2String) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetString", |any| {
            each!(any, comp => {
                let inst = &mut comp.inst;
                let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                    return inst.error("fmi2GetString: vr or value is NULL");
                };
                match inst.get_strings(vrs) {
                    Ok(held) => {
                        for (o, s) in out.iter_mut().zip(held) {
                            *o = s.as_ptr();
                        }
                        OK
                    }
                    Err(s) => s,
                }
            })
        })
    }
}

macro_rules! setter {
    ($fname:ident, $t:ty, $method:ident, $conv:expr) => {
        /// # Safety
        /// `vr` and `value` NULL or `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $fname(c: fmi2Component, vr: *const fmi2ValueReference, nvr: size_t, value: *const $t) -> fmi2Status {
            unsafe {
                let args = || match (slice(vr, nvr), slice(value, nvr)) {
                    (Some(r), Some(v)) => r.iter().zip(v).map(|(r, v)| format!("vr {r} = {:?}", v)).collect::<Vec<_>>().join(", "),
                    _ => "NULL".into(),
                };
                guard_args(c, stringify!($fname), args, |any| each!(any, comp => {
                    let inst = &mut comp.inst;
                    let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                        return inst.error(concat!(stringify!($fname), ": vr or value is NULL"));
                    };
                    inst.set(stringify!($fname), vrs, vals, |s, r, v, ctx| s.$method(r, $conv(v), ctx))
                }))
            }
        }
    };
}

setter!(fmi2SetReal, fmi2Real, set_real, |v: f64| v);
setter!(fmi2SetInteger, fmi2Integer, set_integer, |v: i32| v);
setter!(fmi2SetBoolean, fmi2Boolean, set_boolean, |v: c_int| v != fmi2False);

/// # Safety
/// `vr` and `value` NULL or `nvr` elements, each string NULL or NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        guard(c, "fmi2SetString", |any| {
            each!(any, comp => {
                let inst = &mut comp.inst;
                let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                    return inst.error("fmi2SetString: vr or value is NULL");
                };
                inst.set("fmi2SetString", vrs, vals, |s, r, v: fmi2String, ctx| match c_str(v) {
                    Some(v) => s.set_string(r, v, ctx),
                    None => Err("value is NULL or not UTF-8".into()),
                })
            })
        })
    }
}

/// # Safety
/// `state` NULL or writable; `*state` NULL or a state of this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetFMUstate", |any| {
            each!(any, comp => {
                let Some(out) = state.as_mut() else { return comp.inst.error("fmi2GetFMUstate: FMUstate pointer is NULL") };
                if let Err(s) = comp.inst.check_states("fmi2GetFMUstate") {
                    return s;
                }
                let snap = comp.inst.snapshot();
                comp.put_state("fmi2GetFMUstate", out, snap)
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract (`state` is checked).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard(c, "fmi2SetFMUstate", |any| {
            each!(any, comp => match comp.state("fmi2SetFMUstate", state) {
                Ok(snap) => {
                    let snap = snap.clone();
                    comp.inst.restore(&snap);
                    OK
                }
                Err(s) => s,
            })
        })
    }
}

/// # Safety
/// `state` NULL or writable (`*state` is checked).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        guard(c, "fmi2FreeFMUstate", |any| {
            each!(any, comp => {
                let Some(s) = state.as_mut() else { return OK };
                if s.is_null() {
                    return OK;
                }
                if !comp.owns(*s) {
                    return comp.inst.error(&format!("fmi2FreeFMUstate: FMUstate {:p} was not made by this instance (or was freed)", *s));
                }
                comp.free_state(*s);
                *s = std::ptr::null_mut();
                OK
            })
        })
    }
}

/// # Safety
/// `size` NULL or writable (`state` is checked).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, state: fmi2FMUstate, size: *mut size_t) -> fmi2Status {
    unsafe {
        guard(c, "fmi2SerializedFMUstateSize", |any| {
            each!(any, comp => {
                let Some(size) = size.as_mut() else { return comp.inst.error("fmi2SerializedFMUstateSize: size is NULL") };
                match comp.state("fmi2SerializedFMUstateSize", state) {
                    Ok(snap) => {
                        *size = comp.inst.serialize(snap).len();
                        OK
                    }
                    Err(s) => s,
                }
            })
        })
    }
}

/// # Safety
/// `bytes` NULL or `size` writable bytes (`state` is checked).
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: fmi2Component, state: fmi2FMUstate, bytes: *mut fmi2Byte, size: size_t) -> fmi2Status {
    unsafe {
        guard(c, "fmi2SerializeFMUstate", |any| {
            each!(any, comp => {
                let snap = match comp.state("fmi2SerializeFMUstate", state) {
                    Ok(snap) => snap,
                    Err(s) => return s,
                };
                let data = comp.inst.serialize(snap);
                let Some(out) = slice_mut(bytes as *mut u8, size) else { return comp.inst.error("fmi2SerializeFMUstate: bytes is NULL") };
                if data.len() > out.len() {
                    return comp.inst.error(&format!("fmi2SerializeFMUstate: buffer of {size} bytes, the state needs {}", data.len()));
                }
                out[..data.len()].copy_from_slice(&data);
                OK
            })
        })
    }
}

/// # Safety
/// `bytes` NULL or `size` bytes; `state` NULL or writable, `*state` NULL
/// or a state of this instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: size_t,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        guard(c, "fmi2DeSerializeFMUstate", |any| {
            each!(any, comp => {
                let (Some(data), Some(out)) = (slice(bytes as *const u8, size), state.as_mut()) else {
                    return comp.inst.error("fmi2DeSerializeFMUstate: NULL argument");
                };
                if let Err(s) = comp.inst.check_states("fmi2DeSerializeFMUstate") {
                    return s;
                }
                if !out.is_null() && !comp.owns(*out) {
                    return comp
                        .inst
                        .error(&format!("fmi2DeSerializeFMUstate: FMUstate {:p} was not made by this instance (or was freed)", *out));
                }
                let mut result = None;
                let status = on_worker(&mut comp.inst, |inst| match inst.deserialize(data) {
                    Ok(snap) => {
                        result = Some(snap);
                        OK
                    }
                    Err(e) => inst.error(&format!("fmi2DeSerializeFMUstate: {e}")),
                });
                match result {
                    Some(snap) => comp.put_state("fmi2DeSerializeFMUstate", out, snap),
                    None => status,
                }
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract; nothing else is read.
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
    unsafe {
        guard(c, "fmi2GetDirectionalDerivative", |any| {
            each!(any, comp => {
                comp.inst.error("fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)")
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract; nothing else is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: size_t,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        guard(c, "fmi2SetRealInputDerivatives", |any| {
            each!(any, comp => {
                comp.inst.error("fmi2SetRealInputDerivatives: inputs are held over a step (canInterpolateInputs=false)")
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract; nothing else is read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: size_t,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetRealOutputDerivatives", |any| {
            each!(any, comp => {
                comp.inst.error("fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)")
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    let args = || format!("t = {currentCommunicationPoint:?} s, h = {communicationStepSize:?} s");
    unsafe {
        guard_args(c, "fmi2DoStep", args, |any| {
            each!(any, comp => {
                on_worker(&mut comp.inst, |inst| inst.do_step(currentCommunicationPoint, communicationStepSize))
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe { guard(c, "fmi2CancelStep", |any| each!(any, comp => comp.inst.error("fmi2CancelStep: fmi2DoStep never returns fmi2Pending"))) }
}

/// # Safety
/// `c` as in the module's contract; `value` is not written.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: fmi2StatusKind, _value: *mut fmi2Status) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetStatus", |any| {
            each!(any, comp => {
                comp.inst.error(&format!("fmi2GetStatus: status kind {s}: no asynchronous steps, nothing to report"))
            })
        })
    }
}

/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetRealStatus", |any| {
            each!(any, comp => match (s, value.as_mut()) {
                (fmi2LastSuccessfulTime, Some(v)) => {
                    *v = comp.inst.time;
                    OK
                }
                _ => comp.inst.error(&format!("fmi2GetRealStatus: status kind {s} not provided (or value is NULL)")),
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract; `value` is not written.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, s: fmi2StatusKind, _value: *mut fmi2Integer) -> fmi2Status {
    unsafe {
        guard(
            c,
            "fmi2GetIntegerStatus",
            |any| each!(any, comp => comp.inst.error(&format!("fmi2GetIntegerStatus: status kind {s} not provided"))),
        )
    }
}

/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status {
    unsafe {
        guard(c, "fmi2GetBooleanStatus", |any| {
            each!(any, comp => match (s, value.as_mut()) {
                // Never asks the master to stop.
                (fmi2Terminated, Some(v)) => {
                    *v = fmi2False;
                    OK
                }
                _ => comp.inst.error(&format!("fmi2GetBooleanStatus: status kind {s} not provided (or value is NULL)")),
            })
        })
    }
}

/// # Safety
/// `c` as in the module's contract; `value` is not written.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, s: fmi2StatusKind, _value: *mut fmi2String) -> fmi2Status {
    unsafe {
        guard(
            c,
            "fmi2GetStringStatus",
            |any| each!(any, comp => comp.inst.error(&format!("fmi2GetStringStatus: status kind {s} not provided"))),
        )
    }
}
