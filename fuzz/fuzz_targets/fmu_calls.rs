//! FMI 2.0 call sequences on the FMU library's exported C functions,
//! in-process: a decoded list of calls (instantiate, setup, the
//! initialization and event modes, get/set of reals and states, time, ME
//! derivatives, CS steps, directional derivatives, FMU state get/set/free,
//! terminate, reset, free) in any order and with any arguments, including
//! null arrays, wrong lengths, unknown value references, non-finite
//! numbers, freed and foreign component pointers. Every call must return a
//! status (errors are fine) and nothing may panic, even a panic the
//! library would catch and turn into fmi2Fatal: libFuzzer's panic hook
//! aborts on it. Simulated time per step is capped at 5 ms.
#![no_main]
#![feature(c_variadic)]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use orrery_fmu::ffi::*;
use std::ffi::{CStr, CString, c_char, c_void};
use std::sync::OnceLock;

/// Calls per input.
const MAX_CALLS: usize = 48;
/// Longest communication step, s.
const MAX_STEP: f64 = 5e-3;

/// The host's logger: reads the strings it is given (so a bad pointer or a
/// missing NUL would show under the address sanitizer) and drops them.
unsafe extern "C" fn logger(
    _env: *mut c_void,
    name: *const c_char,
    _status: Fmi2Status,
    category: *const c_char,
    message: *const c_char,
    _args: ...
) {
    for p in [name, category, message] {
        assert!(!p.is_null(), "the FMU logged a null string");
        // SAFETY: the FMU passes NUL-terminated strings valid for the call.
        let _ = unsafe { CStr::from_ptr(p) }.to_bytes().len();
    }
}

/// The resources directory (`model.gear` of the Simpson rig) and its GUID.
fn resources() -> &'static (CString, CString) {
    static R: OnceLock<(CString, CString)> = OnceLock::new();
    R.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("orrery-fuzz-fmu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary directory");
        let source = orrery::models::SIMPSON_SOURCE;
        std::fs::write(dir.join("model.gear"), source).expect("model.gear");
        let uri = format!("file://{}", dir.display());
        (
            CString::new(uri).unwrap(),
            CString::new(orrery_fmu::guid(source)).unwrap(),
        )
    })
}

#[derive(Arbitrary, Debug)]
enum Call {
    Instantiate {
        slot: u8,
        kind: u8,
        good_guid: bool,
        good_dir: bool,
        no_logger: bool,
    },
    Free {
        slot: u8,
    },
    SetupExperiment {
        slot: u8,
        tol: Option<f64>,
        start: f64,
        stop: Option<f64>,
    },
    EnterInit {
        slot: u8,
    },
    ExitInit {
        slot: u8,
    },
    Terminate {
        slot: u8,
    },
    Reset {
        slot: u8,
    },
    SetDebugLogging {
        slot: u8,
        on: bool,
        categories: Vec<bool>,
    },
    GetReal {
        slot: u8,
        vrs: Vec<u16>,
        null: bool,
    },
    SetReal {
        slot: u8,
        vrs: Vec<u16>,
        values: Vec<f64>,
    },
    SetRealInputDerivatives {
        slot: u8,
        vrs: Vec<u16>,
        orders: Vec<i8>,
        values: Vec<f64>,
    },
    OtherTypes {
        slot: u8,
        which: u8,
        vrs: Vec<u16>,
    },
    SetTime {
        slot: u8,
        t: f64,
    },
    SetStates {
        slot: u8,
        x: Vec<f64>,
        n: Option<u8>,
    },
    GetStates {
        slot: u8,
        n: u8,
    },
    GetDerivatives {
        slot: u8,
        n: u8,
    },
    GetNominals {
        slot: u8,
        n: u8,
    },
    GetEventIndicators {
        slot: u8,
        n: u8,
    },
    EnterEventMode {
        slot: u8,
    },
    NewDiscreteStates {
        slot: u8,
    },
    EnterContinuousTimeMode {
        slot: u8,
    },
    CompletedIntegratorStep {
        slot: u8,
    },
    /// A step from the instance's own time (the usual host).
    DoStepNow {
        slot: u8,
        h: f64,
    },
    /// A step from any time.
    DoStep {
        slot: u8,
        t: f64,
        h: f64,
    },
    CancelStep {
        slot: u8,
    },
    RealStatus {
        slot: u8,
        kind: i8,
    },
    DirectionalDerivative {
        slot: u8,
        unknowns: Vec<u16>,
        knowns: Vec<u16>,
        dv: Vec<f64>,
    },
    GetState {
        slot: u8,
        state: u8,
    },
    SetState {
        slot: u8,
        state: u8,
    },
    FreeState {
        slot: u8,
        state: u8,
    },
    Serialize {
        slot: u8,
        state: u8,
    },
}

/// Two component slots (a freed slot keeps its stale pointer: calls on it
/// must be refused by the registry) and four FMU state slots.
struct Host {
    comps: [Fmi2Component; 2],
    live: [bool; 2],
    states: [Fmi2FmuState; 4],
    functions: CallbackFunctions,
}

impl Host {
    fn comp(&self, slot: u8) -> Fmi2Component {
        self.comps[slot as usize % 2]
    }

    fn state(&mut self, s: u8) -> &mut Fmi2FmuState {
        &mut self.states[s as usize % 4]
    }

    fn call(&mut self, call: Call) {
        match call {
            Call::Instantiate {
                slot,
                kind,
                good_guid,
                good_dir,
                no_logger,
            } => {
                let i = slot as usize % 2;
                if self.live[i] {
                    return;
                }
                let (dir, guid) = resources();
                let bad = c"{00000000-0000-0000-0000-000000000000}";
                let nowhere = c"file:///nonexistent/orrery-fuzz";
                let empty = CallbackFunctions {
                    logger: None,
                    allocate_memory: None,
                    free_memory: None,
                    step_finished: None,
                    component_environment: std::ptr::null_mut(),
                };
                let functions = if no_logger { &empty } else { &self.functions };
                let c = fmi2Instantiate(
                    c"fuzz".as_ptr(),
                    i32::from(kind % 3),
                    if good_guid {
                        guid.as_ptr()
                    } else {
                        bad.as_ptr()
                    },
                    if good_dir {
                        dir.as_ptr()
                    } else {
                        nowhere.as_ptr()
                    },
                    functions,
                    0,
                    1,
                );
                if !c.is_null() {
                    self.comps[i] = c;
                    self.live[i] = true;
                }
            }
            Call::Free { slot } => {
                let i = slot as usize % 2;
                if self.live[i] {
                    self.free_states_with(self.comps[i]);
                    fmi2FreeInstance(self.comps[i]);
                    self.live[i] = false;
                }
            }
            Call::SetupExperiment {
                slot,
                tol,
                start,
                stop,
            } => {
                // A tolerance far below double precision only makes steps slow.
                let tol = tol.map(|t| {
                    if t.is_finite() && t > 0.0 {
                        t.max(1e-10)
                    } else {
                        t
                    }
                });
                fmi2SetupExperiment(
                    self.comp(slot),
                    i32::from(tol.is_some()),
                    tol.unwrap_or(0.0),
                    start,
                    i32::from(stop.is_some()),
                    stop.unwrap_or(0.0),
                );
            }
            Call::EnterInit { slot } => {
                fmi2EnterInitializationMode(self.comp(slot));
            }
            Call::ExitInit { slot } => {
                fmi2ExitInitializationMode(self.comp(slot));
            }
            Call::Terminate { slot } => {
                fmi2Terminate(self.comp(slot));
            }
            Call::Reset { slot } => {
                fmi2Reset(self.comp(slot));
            }
            Call::SetDebugLogging {
                slot,
                on,
                categories,
            } => {
                let names: Vec<*const c_char> = categories
                    .iter()
                    .take(4)
                    .map(|&good| {
                        if good {
                            c"logStatusError".as_ptr()
                        } else {
                            c"other".as_ptr()
                        }
                    })
                    .collect();
                fmi2SetDebugLogging(self.comp(slot), i32::from(on), names.len(), names.as_ptr());
            }
            Call::GetReal { slot, vrs, null } => {
                let vrs: Vec<u32> = vrs.iter().take(64).map(|&v| u32::from(v)).collect();
                let mut values = vec![0.0; vrs.len()];
                let out = if null {
                    std::ptr::null_mut()
                } else {
                    values.as_mut_ptr()
                };
                fmi2GetReal(self.comp(slot), vrs.as_ptr(), vrs.len(), out);
            }
            Call::SetReal { slot, vrs, values } => {
                let n = vrs.len().min(values.len()).min(64);
                let vrs: Vec<u32> = vrs.iter().take(n).map(|&v| u32::from(v)).collect();
                fmi2SetReal(self.comp(slot), vrs.as_ptr(), n, values.as_ptr());
            }
            Call::SetRealInputDerivatives {
                slot,
                vrs,
                orders,
                values,
            } => {
                let n = vrs.len().min(values.len()).min(orders.len()).min(64);
                let vrs: Vec<u32> = vrs.iter().take(n).map(|&v| u32::from(v)).collect();
                let orders: Vec<i32> = orders.iter().take(n).map(|&o| i32::from(o)).collect();
                fmi2SetRealInputDerivatives(
                    self.comp(slot),
                    vrs.as_ptr(),
                    n,
                    orders.as_ptr(),
                    values.as_ptr(),
                );
            }
            Call::OtherTypes { slot, which, vrs } => {
                let vrs: Vec<u32> = vrs.iter().take(8).map(|&v| u32::from(v)).collect();
                let c = self.comp(slot);
                let mut ints = vec![0; vrs.len()];
                let mut strs = vec![std::ptr::null::<c_char>(); vrs.len()];
                let (p, n) = (vrs.as_ptr(), vrs.len());
                match which % 6 {
                    0 => fmi2GetInteger(c, p, n, ints.as_mut_ptr()),
                    1 => fmi2GetBoolean(c, p, n, ints.as_mut_ptr()),
                    2 => fmi2GetString(c, p, n, strs.as_mut_ptr()),
                    3 => fmi2SetInteger(c, p, n, ints.as_ptr()),
                    4 => fmi2SetBoolean(c, p, n, ints.as_ptr()),
                    _ => fmi2SetString(c, p, n, strs.as_ptr()),
                };
            }
            Call::SetTime { slot, t } => {
                fmi2SetTime(self.comp(slot), t);
            }
            Call::SetStates { slot, x, n } => {
                let n = n.map_or(x.len(), |n| usize::from(n).min(x.len()));
                fmi2SetContinuousStates(self.comp(slot), x.as_ptr(), n);
            }
            Call::GetStates { slot, n } => {
                let mut x = vec![0.0; usize::from(n)];
                fmi2GetContinuousStates(self.comp(slot), x.as_mut_ptr(), x.len());
            }
            Call::GetDerivatives { slot, n } => {
                let mut dx = vec![0.0; usize::from(n)];
                fmi2GetDerivatives(self.comp(slot), dx.as_mut_ptr(), dx.len());
            }
            Call::GetNominals { slot, n } => {
                let mut x = vec![0.0; usize::from(n)];
                fmi2GetNominalsOfContinuousStates(self.comp(slot), x.as_mut_ptr(), x.len());
            }
            Call::GetEventIndicators { slot, n } => {
                let mut z = vec![0.0; usize::from(n)];
                fmi2GetEventIndicators(self.comp(slot), z.as_mut_ptr(), z.len());
            }
            Call::EnterEventMode { slot } => {
                fmi2EnterEventMode(self.comp(slot));
            }
            Call::NewDiscreteStates { slot } => {
                let mut info = EventInfo {
                    new_discrete_states_needed: 0,
                    terminate_simulation: 0,
                    nominals_of_continuous_states_changed: 0,
                    values_of_continuous_states_changed: 0,
                    next_event_time_defined: 0,
                    next_event_time: 0.0,
                };
                fmi2NewDiscreteStates(self.comp(slot), &mut info);
            }
            Call::EnterContinuousTimeMode { slot } => {
                fmi2EnterContinuousTimeMode(self.comp(slot));
            }
            Call::CompletedIntegratorStep { slot } => {
                let (mut enter, mut terminate) = (0, 0);
                fmi2CompletedIntegratorStep(self.comp(slot), 1, &mut enter, &mut terminate);
            }
            Call::DoStepNow { slot, h } => {
                let c = self.comp(slot);
                let mut t = 0.0;
                fmi2GetRealStatus(c, 2, &mut t);
                fmi2DoStep(c, t, cap_step(h), 1);
            }
            Call::DoStep { slot, t, h } => {
                fmi2DoStep(self.comp(slot), t, cap_step(h), 1);
            }
            Call::CancelStep { slot } => {
                fmi2CancelStep(self.comp(slot));
            }
            Call::RealStatus { slot, kind } => {
                let mut v = 0.0;
                fmi2GetRealStatus(self.comp(slot), i32::from(kind), &mut v);
            }
            Call::DirectionalDerivative {
                slot,
                unknowns,
                knowns,
                dv,
            } => {
                let unknowns: Vec<u32> = unknowns.iter().take(32).map(|&v| u32::from(v)).collect();
                let nk = knowns.len().min(dv.len()).min(32);
                let knowns: Vec<u32> = knowns.iter().take(nk).map(|&v| u32::from(v)).collect();
                let mut out = vec![0.0; unknowns.len()];
                fmi2GetDirectionalDerivative(
                    self.comp(slot),
                    unknowns.as_ptr(),
                    unknowns.len(),
                    knowns.as_ptr(),
                    nk,
                    dv.as_ptr(),
                    out.as_mut_ptr(),
                );
            }
            Call::GetState { slot, state } => {
                let c = self.comp(slot);
                fmi2GetFMUstate(c, self.state(state));
            }
            Call::SetState { slot, state } => {
                let c = self.comp(slot);
                let s = *self.state(state);
                fmi2SetFMUstate(c, s);
            }
            Call::FreeState { slot, state } => {
                let c = self.comp(slot);
                fmi2FreeFMUstate(c, self.state(state));
            }
            Call::Serialize { slot, state } => {
                let c = self.comp(slot);
                let s = *self.state(state);
                let mut size = 0usize;
                fmi2SerializedFMUstateSize(c, s, &mut size);
            }
        }
    }

    /// Frees the FMU states through `c` (states are the library's, not an
    /// instance's, but freeing needs a live instance).
    fn free_states_with(&mut self, c: Fmi2Component) {
        for s in &mut self.states {
            if !s.is_null() && fmi2FreeFMUstate(c, s) == FMI2_OK {
                assert!(s.is_null(), "fmi2FreeFMUstate did not null the pointer");
            }
        }
    }
}

/// Any step size the instance must judge (NaN, ±∞, ≤ 0 stay), finite
/// positive ones capped to keep an execution short.
fn cap_step(h: f64) -> f64 {
    if h.is_finite() && h > 0.0 {
        h.min(MAX_STEP)
    } else {
        h
    }
}

fuzz_target!(|calls: Vec<Call>| {
    let mut host = Host {
        comps: [std::ptr::null_mut(); 2],
        live: [false; 2],
        states: [std::ptr::null_mut(); 4],
        functions: CallbackFunctions {
            logger: Some(logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        },
    };
    for call in calls.into_iter().take(MAX_CALLS) {
        if orrery_fuzz::print_inputs() {
            eprintln!("{call:?}");
        }
        host.call(call);
    }
    // Clean up like a correct host: states first (through a live instance,
    // made for the purpose if none is left), then the instances.
    if host.states.iter().any(|s| !s.is_null()) {
        if !host.live.iter().any(|&l| l) {
            host.call(Call::Instantiate {
                slot: 0,
                kind: 1,
                good_guid: true,
                good_dir: true,
                no_logger: false,
            });
        }
        if let Some(i) = host.live.iter().position(|&l| l) {
            let c = host.comps[i];
            host.free_states_with(c);
        }
    }
    for i in 0..2 {
        if host.live[i] {
            fmi2FreeInstance(host.comps[i]);
        }
    }
});
