//! The FMI 2.0 C API: the only module of the crate with `unsafe` code.
//!
//! Every exported function
//! * runs its body inside [`std::panic::catch_unwind`], so no panic crosses
//!   the C boundary (a panic poisons the instance and returns fmi2Fatal);
//! * accepts a component only if this library created it and has not
//!   freed it yet (a registry of live instances, checked before the pointer
//!   is dereferenced), so a null, dangling or foreign pointer is an
//!   fmi2Error, not undefined behaviour;
//! * turns every array argument into a slice only after checking it for
//!   null (when its length is not zero) and alignment;
//! * reports every failure through the host's logger (category
//!   `logStatusError`, the message as the format with every `%` doubled)
//!   and returns fmi2Error or fmi2Fatal.
//!
//! The FMI semantics live in the safe [`Instance`]; this module only
//! converts between C and Rust.

use crate::instance::{FmiError, FmiResult, Instance, Kind, Phase, Snapshot, Status};
use std::collections::BTreeSet;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

/// `fmi2Status`.
pub type Fmi2Status = c_int;
/// fmi2OK.
pub const FMI2_OK: Fmi2Status = 0;
/// fmi2Warning.
pub const FMI2_WARNING: Fmi2Status = 1;
/// fmi2Discard.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// fmi2Error.
pub const FMI2_ERROR: Fmi2Status = 3;
/// fmi2Fatal.
pub const FMI2_FATAL: Fmi2Status = 4;

/// `fmi2Boolean`.
pub type Fmi2Boolean = c_int;
/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;

/// `fmi2CallbackLogger` (variadic: the message is a printf format).
pub type Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    /// The logger.
    pub logger: Option<Logger>,
    /// `allocateMemory` (not used: Rust allocates).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (not used: steps are synchronous).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// `componentEnvironment`, passed back to the logger.
    pub component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
pub struct EventInfo {
    /// newDiscreteStatesNeeded.
    pub new_discrete_states_needed: Fmi2Boolean,
    /// terminateSimulation.
    pub terminate_simulation: Fmi2Boolean,
    /// nominalsOfContinuousStatesChanged.
    pub nominals_of_continuous_states_changed: Fmi2Boolean,
    /// valuesOfContinuousStatesChanged.
    pub values_of_continuous_states_changed: Fmi2Boolean,
    /// nextEventTimeDefined.
    pub next_event_time_defined: Fmi2Boolean,
    /// nextEventTime.
    pub next_event_time: f64,
}

/// What a component pointer points to.
struct Component {
    instance: Instance,
    logger: Option<Logger>,
    env: *mut c_void,
    name: CString,
    /// fmi2SetDebugLogging / loggingOn: also log successful calls' notes.
    /// Errors are always logged.
    logging_on: bool,
}

/// Addresses of the live components and FMU states this library handed
/// out: a pointer is dereferenced only if it is in here.
static COMPONENTS: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());
static STATES: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());

fn registry(r: &'static Mutex<BTreeSet<usize>>) -> std::sync::MutexGuard<'static, BTreeSet<usize>> {
    r.lock().unwrap_or_else(|e| e.into_inner())
}

/// A line on stderr for failures with no logger to tell; never panics
/// (`eprintln!` would on a closed stderr).
fn stderr(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{args}");
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

/// Calls the host's logger with `message`.
fn log_to(
    logger: Option<Logger>,
    env: *mut c_void,
    name: &CStr,
    status: Fmi2Status,
    category: &str,
    message: &str,
) {
    if let Some(logger) = logger {
        let category = cstring(category);
        // The message is the format, with every `%` doubled: a printf-style
        // host prints it as is, and a host that does not format (FMPy's
        // logger without its C proxy) still gets the text.
        let message = cstring(&message.replace('%', "%%"));
        // SAFETY: `logger` is the host's fmi2CallbackLogger, called as the
        // FMI standard defines it: the environment pointer the host gave
        // us and valid NUL-terminated strings that outlive the call; the
        // format has no conversion (every `%` is escaped), so no vararg is
        // read.
        unsafe {
            logger(
                env,
                name.as_ptr(),
                status,
                category.as_ptr(),
                message.as_ptr(),
            );
        }
    }
}

fn status_code(s: Status) -> Fmi2Status {
    match s {
        Status::Error => FMI2_ERROR,
        Status::Fatal => FMI2_FATAL,
    }
}

/// Runs `body` on the component `c`: checks the pointer against the
/// registry, catches panics (poisoning the instance: fmi2Fatal), logs
/// errors and returns the status.
fn with_component(
    c: Fmi2Component,
    function: &str,
    body: impl FnOnce(&mut Component) -> FmiResult<Fmi2Status>,
) -> Fmi2Status {
    if c.is_null() || !registry(&COMPONENTS).contains(&(c as usize)) {
        // No instance, so no logger to tell: stderr is all there is.
        stderr(format_args!(
            "orrery-fmu: {function}: the component pointer {c:p} is null or not a live \
             instance of this FMU"
        ));
        return FMI2_ERROR;
    }
    // SAFETY: `c` is in the registry, so it is a `Box<Component>` this
    // library leaked in fmi2Instantiate and has not freed yet (it is
    // removed from the registry before it is freed). FMI forbids calling
    // one instance from two threads at once, so this is the only reference.
    let comp = unsafe { &mut *(c as *mut Component) };
    let result = catch_unwind(AssertUnwindSafe(|| body(&mut *comp)));
    match result {
        Ok(Ok(status)) => status,
        Ok(Err(e)) => {
            if e.status == Status::Fatal {
                comp.instance.poison();
            }
            log_to(
                comp.logger,
                comp.env,
                &comp.name,
                status_code(e.status),
                "logStatusError",
                &e.message,
            );
            status_code(e.status)
        }
        Err(panic) => {
            comp.instance.poison();
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            log_to(
                comp.logger,
                comp.env,
                &comp.name,
                FMI2_FATAL,
                "logStatusError",
                &format!("{function}: internal error ({what}); the instance is unusable"),
            );
            FMI2_FATAL
        }
    }
}

/// A slice from a C array of `n` elements: empty for n = 0 (any pointer),
/// an error for a null or misaligned pointer.
fn slice<'a, T>(function: &str, what: &str, p: *const T, n: usize) -> FmiResult<&'a [T]> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() || !p.is_aligned() {
        return Err(FmiError::error(format!(
            "{function}: `{what}` is a null or misaligned pointer for {n} elements"
        )));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(FmiError::error(format!(
            "{function}: `{what}`: {n} elements is too many"
        )));
    }
    // SAFETY: non-null, aligned, and the FMI standard makes the caller
    // pass an array of `n` initialised elements that stays valid and
    // unaliased by writes for the duration of the call.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A mutable slice from a C array of `n` elements (see [`slice`]).
fn slice_mut<'a, T>(function: &str, what: &str, p: *mut T, n: usize) -> FmiResult<&'a mut [T]> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() || !p.is_aligned() {
        return Err(FmiError::error(format!(
            "{function}: `{what}` is a null or misaligned pointer for {n} elements"
        )));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(FmiError::error(format!(
            "{function}: `{what}`: {n} elements is too many"
        )));
    }
    // SAFETY: non-null, aligned, and the FMI standard makes the caller
    // pass a writable array of `n` elements that nothing else accesses
    // during the call.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string argument, or an error naming it.
fn c_str<'a>(function: &str, what: &str, p: *const c_char) -> FmiResult<&'a str> {
    if p.is_null() {
        return Err(FmiError::error(format!(
            "{function}: `{what}` is a null pointer"
        )));
    }
    // SAFETY: non-null; the FMI standard passes NUL-terminated strings
    // valid for the duration of the call.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map_err(|_| FmiError::error(format!("{function}: `{what}` is not UTF-8")))
}

/// A pointer to one value to write, or an error naming it.
fn out<'a, T>(function: &str, what: &str, p: *mut T) -> FmiResult<&'a mut T> {
    slice_mut(function, what, p, 1).map(|s| &mut s[0])
}

fn ok(r: FmiResult<()>) -> FmiResult<Fmi2Status> {
    r.map(|()| FMI2_OK)
}

// ----- Inquiry ---------------------------------------------------------------

/// `fmi2GetTypesPlatform`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n_categories: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    with_component(c, F, |comp| {
        for &p in slice(F, "categories", categories, n_categories)? {
            let cat = c_str(F, "categories[i]", p)?;
            if cat != "logStatusError" {
                return Err(FmiError::error(format!(
                    "{F}: unknown log category `{cat}` (the FMU has `logStatusError`)"
                )));
            }
        }
        comp.logging_on = logging_on != 0;
        Ok(FMI2_OK)
    })
}

// ----- Creation and destruction ----------------------------------------------

fn instantiate(
    name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resources: *const c_char,
    functions: *const CallbackFunctions,
    logging_on: Fmi2Boolean,
) -> Result<Component, (Option<Logger>, *mut c_void, CString, String)> {
    const F: &str = "fmi2Instantiate";
    let (logger, env) = if functions.is_null() || !functions.is_aligned() {
        (None, std::ptr::null_mut())
    } else {
        // SAFETY: non-null and aligned; the FMI standard passes a valid
        // fmi2CallbackFunctions that outlives the instance. The fields are
        // copied out (Option<fn> has the nullable-pointer layout of C's
        // function pointers).
        let f = unsafe { &*functions };
        (f.logger, f.component_environment)
    };
    let fail = |name: CString, msg: String| (logger, env, name, msg);
    let name_str = match c_str(F, "instanceName", name) {
        Ok(s) => s.to_string(),
        Err(e) => return Err(fail(cstring("?"), e.message)),
    };
    let cname = cstring(&name_str);
    if logger.is_none() {
        return Err(fail(
            cname,
            format!("{F}: `functions` is null or has no logger"),
        ));
    }
    let kind = match fmu_type {
        0 => Kind::ModelExchange,
        1 => Kind::CoSimulation,
        t => {
            return Err(fail(
                cname,
                format!(
                    "{F}: fmuType {t} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"
                ),
            ));
        }
    };
    let guid = c_str(F, "fmuGUID", guid).map_err(|e| fail(cname.clone(), e.message))?;
    let location =
        c_str(F, "fmuResourceLocation", resources).map_err(|e| fail(cname.clone(), e.message))?;
    let dir = crate::file_uri_path(location).ok_or_else(|| {
        fail(
            cname.clone(),
            format!("{F}: fmuResourceLocation `{location}` is not a local file: URI"),
        )
    })?;
    let path = dir.join("model.gear");
    let source = std::fs::read_to_string(&path).map_err(|e| {
        fail(
            cname.clone(),
            format!(
                "{F}: cannot read the model declaration `{}`: {e}",
                path.display()
            ),
        )
    })?;
    let expected = crate::guid(&source);
    if guid != expected {
        return Err(fail(
            cname,
            format!(
                "{F}: fmuGUID {guid} does not match the declaration in `{}` (GUID {expected}): \
                 modelDescription.xml and resources/model.gear are from different exports",
                path.display()
            ),
        ));
    }
    let instance =
        Instance::new(&name_str, kind, &source).map_err(|e| fail(cname.clone(), e.message))?;
    Ok(Component {
        instance,
        logger,
        env,
        name: cname,
        logging_on: logging_on != 0,
    })
}

/// `fmi2Instantiate`: reads and compiles `resources/model.gear`; null (with
/// a logged message) on any problem.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    fmu_resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        instantiate(
            instance_name,
            fmu_type,
            fmu_guid,
            fmu_resource_location,
            functions,
            logging_on,
        )
    }));
    match result {
        Ok(Ok(comp)) => {
            let p = Box::into_raw(Box::new(comp));
            registry(&COMPONENTS).insert(p as usize);
            p as Fmi2Component
        }
        Ok(Err((logger, env, name, message))) => {
            if logger.is_none() {
                stderr(format_args!("orrery-fmu: {message}"));
            }
            log_to(logger, env, &name, FMI2_ERROR, "logStatusError", &message);
            std::ptr::null_mut()
        }
        Err(_) => {
            stderr(format_args!(
                "orrery-fmu: fmi2Instantiate: internal error (panic)"
            ));
            std::ptr::null_mut()
        }
    }
}

/// `fmi2FreeInstance`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    let removed = !c.is_null() && registry(&COMPONENTS).remove(&(c as usize));
    if removed {
        // SAFETY: it was in the registry, so it is a live Box<Component>
        // from fmi2Instantiate; it is now out of the registry, so no later
        // call can reach it.
        let comp = unsafe { Box::from_raw(c as *mut Component) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(comp)));
    } else {
        stderr(format_args!(
            "orrery-fmu: fmi2FreeInstance: {c:p} is null or not a live instance"
        ));
    }
}

// ----- Initialization, termination, reset --------------------------------------

/// `fmi2SetupExperiment`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    with_component(c, "fmi2SetupExperiment", |comp| {
        ok(comp.instance.setup_experiment(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        ))
    })
}

/// `fmi2EnterInitializationMode`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2EnterInitializationMode", |comp| {
        ok(comp.instance.enter_initialization_mode())
    })
}

/// `fmi2ExitInitializationMode`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2ExitInitializationMode", |comp| {
        ok(comp.instance.exit_initialization_mode())
    })
}

/// `fmi2Terminate`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2Terminate", |comp| ok(comp.instance.terminate()))
}

/// `fmi2Reset`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2Reset", |comp| {
        comp.instance.reset();
        Ok(FMI2_OK)
    })
}

// ----- Getting and setting values --------------------------------------------

/// `fmi2GetReal`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    const F: &str = "fmi2GetReal";
    with_component(c, F, |comp| {
        let vr = slice(F, "vr", vr, nvr)?;
        let value = slice_mut(F, "value", value, nvr)?;
        ok(comp.instance.get_real(vr, value))
    })
}

/// `fmi2SetReal`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    const F: &str = "fmi2SetReal";
    with_component(c, F, |comp| {
        let vr = slice(F, "vr", vr, nvr)?;
        let value = slice(F, "value", value, nvr)?;
        ok(comp.instance.set_real(vr, value))
    })
}

/// The model has only Real variables: any reference to another type is
/// unknown.
fn no_variables_of(
    function: &str,
    type_name: &str,
    vr: *const u32,
    nvr: usize,
) -> FmiResult<Fmi2Status> {
    let vr = slice(function, "vr", vr, nvr)?;
    match vr.first() {
        None => Ok(FMI2_OK),
        Some(v) => Err(FmiError::error(format!(
            "{function}: unknown value reference {v}: the model has no {type_name} variables"
        ))),
    }
}

/// `fmi2GetInteger`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *mut c_int,
) -> Fmi2Status {
    with_component(c, "fmi2GetInteger", |_| {
        no_variables_of("fmi2GetInteger", "Integer", vr, nvr)
    })
}

/// `fmi2GetBoolean`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *mut c_int,
) -> Fmi2Status {
    with_component(c, "fmi2GetBoolean", |_| {
        no_variables_of("fmi2GetBoolean", "Boolean", vr, nvr)
    })
}

/// `fmi2GetString`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *mut *const c_char,
) -> Fmi2Status {
    with_component(c, "fmi2GetString", |_| {
        no_variables_of("fmi2GetString", "String", vr, nvr)
    })
}

/// `fmi2SetInteger`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *const c_int,
) -> Fmi2Status {
    with_component(c, "fmi2SetInteger", |_| {
        no_variables_of("fmi2SetInteger", "Integer", vr, nvr)
    })
}

/// `fmi2SetBoolean`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *const c_int,
) -> Fmi2Status {
    with_component(c, "fmi2SetBoolean", |_| {
        no_variables_of("fmi2SetBoolean", "Boolean", vr, nvr)
    })
}

/// `fmi2SetString`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    _value: *const *const c_char,
) -> Fmi2Status {
    with_component(c, "fmi2SetString", |_| {
        no_variables_of("fmi2SetString", "String", vr, nvr)
    })
}

// ----- FMU state --------------------------------------------------------------

/// `fmi2GetFMUstate`: a new snapshot if `*state` is null, else overwrites
/// the snapshot `*state` (which must be one of this library's).
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    with_component(c, F, |comp| {
        let slot = out(F, "FMUstate", state)?;
        let snap = comp.instance.snapshot()?;
        if slot.is_null() {
            let p = Box::into_raw(Box::new(snap));
            registry(&STATES).insert(p as usize);
            *slot = p as Fmi2FmuState;
        } else {
            if !registry(&STATES).contains(&(*slot as usize)) {
                return Err(FmiError::error(format!(
                    "{F}: *FMUstate {:p} is neither null nor a live state of this FMU",
                    *slot
                )));
            }
            // SAFETY: in the registry, so a live Box<Snapshot> made above
            // and not yet freed; FMI gives the FMU exclusive use of it
            // during the call.
            unsafe { *(*slot as *mut Snapshot) = snap };
        }
        Ok(FMI2_OK)
    })
}

/// `fmi2SetFMUstate`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    with_component(c, F, |comp| {
        if state.is_null() || !registry(&STATES).contains(&(state as usize)) {
            return Err(FmiError::error(format!(
                "{F}: FMUstate {state:p} is null or not a live state of this FMU"
            )));
        }
        // SAFETY: in the registry, so a live Box<Snapshot>; only read.
        let snap = unsafe { &*(state as *const Snapshot) };
        ok(comp.instance.restore(snap))
    })
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to null.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    with_component(c, F, |_| {
        let slot = out(F, "FMUstate", state)?;
        if slot.is_null() {
            return Ok(FMI2_OK);
        }
        if !registry(&STATES).remove(&(*slot as usize)) {
            return Err(FmiError::error(format!(
                "{F}: *FMUstate {:p} is not a live state of this FMU",
                *slot
            )));
        }
        // SAFETY: it was in the registry (a live Box<Snapshot>) and is now
        // removed, so this is the only release.
        drop(unsafe { Box::from_raw(*slot as *mut Snapshot) });
        *slot = std::ptr::null_mut();
        Ok(FMI2_OK)
    })
}

fn no_serialization(function: &str) -> FmiResult<Fmi2Status> {
    Err(FmiError::error(format!(
        "{function}: serialization of FMU states is not implemented \
         (canSerializeFMUstate=\"false\"); fmi2GetFMUstate/fmi2SetFMUstate work"
    )))
}

/// `fmi2SerializedFMUstateSize`: not implemented (fmi2Error).
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    _s: Fmi2FmuState,
    _size: *mut usize,
) -> Fmi2Status {
    with_component(c, "fmi2SerializedFMUstateSize", |_| {
        no_serialization("fmi2SerializedFMUstateSize")
    })
}

/// `fmi2SerializeFMUstate`: not implemented (fmi2Error).
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    _s: Fmi2FmuState,
    _b: *mut c_char,
    _size: usize,
) -> Fmi2Status {
    with_component(c, "fmi2SerializeFMUstate", |_| {
        no_serialization("fmi2SerializeFMUstate")
    })
}

/// `fmi2DeSerializeFMUstate`: not implemented (fmi2Error).
#[unsafe(no_mangle)]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    _b: *const c_char,
    _size: usize,
    _s: *mut Fmi2FmuState,
) -> Fmi2Status {
    with_component(c, "fmi2DeSerializeFMUstate", |_| {
        no_serialization("fmi2DeSerializeFMUstate")
    })
}

// ----- Directional derivatives -------------------------------------------------

/// `fmi2GetDirectionalDerivative`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    v_unknown_ref: *const u32,
    n_unknown: usize,
    v_known_ref: *const u32,
    n_known: usize,
    dv_known: *const f64,
    dv_unknown: *mut f64,
) -> Fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    with_component(c, F, |comp| {
        let unknowns = slice(F, "vUnknown_ref", v_unknown_ref, n_unknown)?;
        let knowns = slice(F, "vKnown_ref", v_known_ref, n_known)?;
        let dv_known = slice(F, "dvKnown", dv_known, n_known)?;
        let dv_unknown = slice_mut(F, "dvUnknown", dv_unknown, n_unknown)?;
        ok(comp
            .instance
            .directional_derivative(unknowns, knowns, dv_known, dv_unknown))
    })
}

// ----- Model Exchange ------------------------------------------------------------

/// `fmi2EnterEventMode`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2EnterEventMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2EnterEventMode", |comp| {
        ok(comp.instance.enter_event_mode())
    })
}

/// `fmi2NewDiscreteStates`: no discrete states, no time events.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2NewDiscreteStates(c: Fmi2Component, info: *mut EventInfo) -> Fmi2Status {
    const F: &str = "fmi2NewDiscreteStates";
    with_component(c, F, |comp| {
        let info = out(F, "fmi2eventInfo", info)?;
        comp.instance.new_discrete_states()?;
        *info = EventInfo {
            new_discrete_states_needed: 0,
            terminate_simulation: 0,
            nominals_of_continuous_states_changed: 0,
            values_of_continuous_states_changed: 0,
            next_event_time_defined: 0,
            next_event_time: 0.0,
        };
        Ok(FMI2_OK)
    })
}

/// `fmi2EnterContinuousTimeMode`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2EnterContinuousTimeMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2EnterContinuousTimeMode", |comp| {
        ok(comp.instance.enter_continuous_time_mode())
    })
}

/// `fmi2CompletedIntegratorStep`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2CompletedIntegratorStep(
    c: Fmi2Component,
    _no_set_fmu_state_prior: Fmi2Boolean,
    enter_event_mode: *mut Fmi2Boolean,
    terminate_simulation: *mut Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2CompletedIntegratorStep";
    with_component(c, F, |comp| {
        let enter = out(F, "enterEventMode", enter_event_mode)?;
        let terminate = out(F, "terminateSimulation", terminate_simulation)?;
        comp.instance.completed_integrator_step()?;
        *enter = 0;
        *terminate = 0;
        Ok(FMI2_OK)
    })
}

/// `fmi2SetTime`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetTime(c: Fmi2Component, time: f64) -> Fmi2Status {
    with_component(c, "fmi2SetTime", |comp| ok(comp.instance.set_time(time)))
}

/// `fmi2SetContinuousStates`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetContinuousStates(
    c: Fmi2Component,
    x: *const f64,
    nx: usize,
) -> Fmi2Status {
    const F: &str = "fmi2SetContinuousStates";
    with_component(c, F, |comp| {
        let x = slice(F, "x", x, nx)?;
        ok(comp.instance.set_continuous_states(x))
    })
}

/// `fmi2GetDerivatives`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetDerivatives(
    c: Fmi2Component,
    derivatives: *mut f64,
    nx: usize,
) -> Fmi2Status {
    const F: &str = "fmi2GetDerivatives";
    with_component(c, F, |comp| {
        let dx = slice_mut(F, "derivatives", derivatives, nx)?;
        ok(comp.instance.get_derivatives(dx))
    })
}

/// `fmi2GetEventIndicators`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetEventIndicators(c: Fmi2Component, _z: *mut f64, ni: usize) -> Fmi2Status {
    with_component(c, "fmi2GetEventIndicators", |comp| {
        ok(comp.instance.get_event_indicators(ni))
    })
}

/// `fmi2GetContinuousStates`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetContinuousStates(c: Fmi2Component, x: *mut f64, nx: usize) -> Fmi2Status {
    const F: &str = "fmi2GetContinuousStates";
    with_component(c, F, |comp| {
        let x = slice_mut(F, "x", x, nx)?;
        ok(comp.instance.get_continuous_states(x))
    })
}

/// `fmi2GetNominalsOfContinuousStates`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: Fmi2Component,
    x_nominal: *mut f64,
    nx: usize,
) -> Fmi2Status {
    const F: &str = "fmi2GetNominalsOfContinuousStates";
    with_component(c, F, |comp| {
        let x = slice_mut(F, "x_nominal", x_nominal, nx)?;
        ok(comp.instance.get_nominals(x))
    })
}

// ----- Co-Simulation -------------------------------------------------------------

/// `fmi2SetRealInputDerivatives`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    vr: *const u32,
    nvr: usize,
    order: *const c_int,
    value: *const f64,
) -> Fmi2Status {
    const F: &str = "fmi2SetRealInputDerivatives";
    with_component(c, F, |comp| {
        let vr = slice(F, "vr", vr, nvr)?;
        let order = slice(F, "order", order, nvr)?;
        let value = slice(F, "value", value, nvr)?;
        ok(comp.instance.set_real_input_derivatives(vr, order, value))
    })
}

/// `fmi2GetRealOutputDerivatives`: maxOutputDerivativeOrder is 0.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const u32,
    nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    const F: &str = "fmi2GetRealOutputDerivatives";
    with_component(c, F, |_| {
        if nvr == 0 {
            Ok(FMI2_OK)
        } else {
            Err(FmiError::error(format!(
                "{F}: output derivatives are not provided (maxOutputDerivativeOrder=\"0\")"
            )))
        }
    })
}

/// `fmi2DoStep`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: Fmi2Boolean,
) -> Fmi2Status {
    with_component(c, "fmi2DoStep", |comp| {
        ok(comp
            .instance
            .do_step(current_communication_point, communication_step_size))
    })
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    with_component(c, "fmi2CancelStep", |_| {
        Err(FmiError::error(
            "fmi2CancelStep: fmi2DoStep never returns fmi2Pending, so there is no step to cancel",
        ))
    })
}

fn status_kind_error(function: &str) -> FmiResult<Fmi2Status> {
    Err(FmiError::error(format!(
        "{function}: fmi2DoStep is synchronous (never fmi2Pending), so this status is not provided"
    )))
}

/// `fmi2GetStatus`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut Fmi2Status,
) -> Fmi2Status {
    with_component(c, "fmi2GetStatus", |_| status_kind_error("fmi2GetStatus"))
}

/// `fmi2GetRealStatus`: fmi2LastSuccessfulTime (2) is the time reached.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with_component(c, F, |comp| {
        if kind != 2 {
            return status_kind_error(F);
        }
        let v = out(F, "value", value)?;
        *v = comp.instance.time();
        Ok(FMI2_OK)
    })
}

/// `fmi2GetIntegerStatus`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    with_component(c, "fmi2GetIntegerStatus", |_| {
        status_kind_error("fmi2GetIntegerStatus")
    })
}

/// `fmi2GetBooleanStatus`: fmi2Terminated (3) is false while running.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    with_component(c, F, |comp| {
        if kind != 3 {
            return status_kind_error(F);
        }
        let v = out(F, "value", value)?;
        *v = Fmi2Boolean::from(comp.instance.phase() == Phase::Terminated);
        Ok(FMI2_OK)
    })
}

/// `fmi2GetStringStatus`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    with_component(c, "fmi2GetStringStatus", |_| {
        status_kind_error("fmi2GetStringStatus")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_and_foreign_components_are_errors() {
        assert_eq!(
            fmi2EnterInitializationMode(std::ptr::null_mut()),
            FMI2_ERROR
        );
        let mut x = 0u64;
        let foreign = &mut x as *mut u64 as Fmi2Component;
        assert_eq!(fmi2Terminate(foreign), FMI2_ERROR);
        fmi2FreeInstance(foreign);
        assert_eq!(x, 0);
    }

    /// A component registered as fmi2Instantiate would (without a logger:
    /// a variadic logger cannot be written in stable Rust; the Python tests
    /// check the messages).
    fn component() -> Fmi2Component {
        let source = include_str!("../../models/simpson.gear");
        let comp = Component {
            instance: Instance::new("t", Kind::CoSimulation, source).unwrap(),
            logger: None,
            env: std::ptr::null_mut(),
            name: cstring("t"),
            logging_on: false,
        };
        let p = Box::into_raw(Box::new(comp));
        registry(&COMPONENTS).insert(p as usize);
        p as Fmi2Component
    }

    #[test]
    fn a_panic_is_fatal_and_poisons_the_instance() {
        let c = component();
        assert_eq!(with_component(c, "test", |_| panic!("boom")), FMI2_FATAL);
        // Poisoned: every further call is refused, not run.
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_ERROR);
        assert_eq!(fmi2Reset(c), FMI2_OK);
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        fmi2FreeInstance(c);
        // Freed: no longer a live component.
        assert_eq!(fmi2Terminate(c), FMI2_ERROR);
    }

    #[test]
    fn instantiate_without_callbacks_is_null() {
        let c = fmi2Instantiate(
            c"i".as_ptr(),
            0,
            c"{}".as_ptr(),
            c"file:///nonexistent".as_ptr(),
            std::ptr::null(),
            0,
            0,
        );
        assert!(c.is_null());
    }

    #[test]
    fn set_real_refuses_non_finite_and_out_of_range_values() {
        let c = component();
        // The value references of Simpson's throttle and first pressure
        // command (the same layout as the component's).
        let probe = Instance::new(
            "p",
            Kind::CoSimulation,
            include_str!("../../models/simpson.gear"),
        )
        .unwrap();
        let l = probe.structure().layout;
        let thr = l.vr(crate::structure::Var::Input(0));
        let p = l.vr(crate::structure::Var::Input(1));
        assert_eq!(probe.var_name(crate::structure::Var::Input(0)), "throttle");
        let set = |vr: u32, v: f64| fmi2SetReal(c, &vr, 1, &v);
        assert_eq!(set(thr, 0.5), FMI2_OK);
        assert_eq!(set(thr, f64::NAN), FMI2_ERROR);
        assert_eq!(set(thr, 2.0), FMI2_ERROR);
        assert_eq!(set(p, -1.0), FMI2_ERROR);
        assert_eq!(set(p, 1e5), FMI2_OK);
        // An error is not fatal: the instance goes on.
        assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
        fmi2FreeInstance(c);
    }
}
