"""The exported FMUs through the real importer, FMPy 0.3.32 (installed by
.ci/fmu.sh into a virtual environment): validation, the nine-speed take-off
as Model Exchange and Co-Simulation against orrery's own run, directional
derivatives and dependencies through the C API, and wrong calls.
"""

import ctypes
import random
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu

from conftest import KINDS, MODELS

# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("kind", KINDS)
def test_validate_fmu_reports_nothing(fmus, model, kind):
    assert validate_fmu(fmus[(model, kind)]) == []


@pytest.mark.parametrize("model", sorted(MODELS))
def test_interfaces_and_variables(fmus, model):
    me = read_model_description(fmus[(model, "me")])
    cs = read_model_description(fmus[(model, "cs")])
    both = read_model_description(fmus[(model, "both")])
    assert me.modelExchange is not None and me.coSimulation is None
    assert cs.coSimulation is not None and cs.modelExchange is None
    assert both.modelExchange is not None and both.coSimulation is not None
    for iface in (both.modelExchange, both.coSimulation):
        assert iface.modelIdentifier == model
        assert iface.providesDirectionalDerivative
        assert iface.canGetAndSetFMUstate
    assert both.coSimulation.canInterpolateInputs
    states = [d.variable.derivative for d in both.derivatives]
    assert len(states) == both.numberOfContinuousStates > 0
    units = {u.name for u in both.unitDefinitions}
    for v in both.modelVariables:
        assert v.description, v.name
        assert v.unit in units, v.name
    for s in states:
        assert s.nominal is not None and float(s.nominal) > 0
        assert s.start is not None
    inputs = [v for v in both.modelVariables if v.causality == "input"]
    assert inputs and all(v.start is not None for v in inputs)
    names = {v.name for v in inputs}
    assert "throttle" in names and any(n.startswith("p_cmd_") for n in names)
    params = [v for v in both.modelVariables if v.causality == "parameter"]
    assert {v.variability for v in params} == {"fixed", "tunable"}
    assert both.defaultExperiment.stopTime is not None


# ---------------------------------------------------------------------------
# The nine-speed take-off against orrery's own run
# ---------------------------------------------------------------------------

INPUT_POINTS = {
    # time [s], value; linear in between, held after the last point.
    "throttle": [(0.0, 1.0)],
    "p_cmd_FC1": [(0.0, 1.5e5), (1.0, 15e5), (1.5, 20e5)],
    "p_cmd_FC2": [(0.0, 20e5)],
    "p_cmd_FC3": [(0.0, 0.0)],
    "p_cmd_FC4": [(0.0, 20e5)],
    "p_cmd_FC5": [(0.0, 0.0)],
    "p_cmd_FC6": [(0.0, 0.0)],
}
BREAKS = [0.0, 1.0, 1.5, 3.0]
STOP = 3.0


def profile(name, t):
    pts = INPUT_POINTS[name]
    return float(np.interp(t, [p[0] for p in pts], [p[1] for p in pts]))


def slope(name, t):
    """Right derivative of the profile at t."""
    pts = INPUT_POINTS[name]
    for (t0, v0), (t1, v1) in zip(pts, pts[1:]):
        if t0 <= t + 1e-12 < t1:
            return (v1 - v0) / (t1 - t0)
    return 0.0


def input_signals():
    """FMPy input signals: a structured array, linear interpolation."""
    dtype = [("time", np.double)] + [(n, np.double) for n in INPUT_POINTS]
    rows = [tuple([t] + [profile(n, t) for n in INPUT_POINTS]) for t in BREAKS]
    return np.array(rows, dtype=dtype)


def state_names(md):
    return [d.variable.derivative.name for d in md.derivatives]


def start_values(md, reference):
    """The reference's initial state (its simulator's consistent start)."""
    return {n: float(reference[n][0]) for n in state_names(md)}


def compared_signals(md):
    """Every speed state (members, wheels, vehicle) and the FC1 torque."""
    states = [d.variable.derivative for d in md.derivatives]
    speeds = [s.name for s in states if s.unit in ("rad/s", "m/s")]
    assert {"omega_in", "omega_c3b4", "omega_front", "v_vehicle"} <= set(speeds)
    return speeds + ["T_FC1"]


def lock_instant(t, slip, force, threshold=0.5):
    """First time after 0 at which |slip| falls below the simulator's lock
    threshold (0.5 rad/s) with clamp force on, interpolated linearly."""
    s = np.abs(slip)
    for i in range(1, len(t)):
        if s[i] < threshold <= s[i - 1] and force[i] > 0:
            return t[i - 1] + (s[i - 1] - threshold) / (s[i - 1] - s[i]) * (t[i] - t[i - 1])
    raise AssertionError("FC1 never locks")


def compare(result, reference, md):
    """Each signal within 1e-4 of its range in the reference (signals held
    at zero by kinematics, such as a braked member, within 1e-4 of the
    engine speed's range), and the lock-up instant within 5 ms."""
    t_ref = reference["t"]
    engine_range = np.ptp(reference["omega_in"])
    report = []
    for name in compared_signals(md):
        ref = reference[name]
        got = np.interp(t_ref, result["time"], result[name])
        span = np.ptp(ref)
        tol = 1e-4 * (span if span > 1.0 else engine_range)
        err = np.max(np.abs(got - ref))
        report.append((name, err, tol))
    bad = [r for r in report if not r[1] <= r[2]]
    assert not bad, f"signals off by more than 1e-4 of their range: {bad}"
    t_lock_ref = lock_instant(t_ref, reference["slip_FC1"], reference["F_N_FC1"])
    t_lock = lock_instant(result["time"], result["slip_FC1"], result["F_N_FC1"])
    assert 0.5 < t_lock_ref < 2.5
    assert abs(t_lock - t_lock_ref) <= 5e-3, (t_lock, t_lock_ref)
    worst = max(report, key=lambda r: r[1] / r[2])
    print(f"worst signal {worst[0]}: error {worst[1]:.3g} = {worst[1] / worst[2] * 1e-4:.2g} of its "
          f"range; T_FC1 error {report[-1][1]:.3g} N·m; FC1 locks at {t_lock:.5f} s "
          f"(orrery {t_lock_ref:.5f} s)")
    return report


def test_take_off_model_exchange_matches_orrery(fmus, reference):
    """ME with FMPy's CVode (BDF, its own difference-quotient Jacobian) at
    rtol 1e-8. FMPy 0.3.32's CVode wrapper does not apply the input signals
    inside its right-hand side (fmpy/sundials/__init__.py, `f` sets time
    and states only), so inputs would be held constant across CVode's
    internal steps, which run past the output points; the test therefore
    wraps the instance's setTime to apply FMPy's own Input (the same
    signals, the same linear interpolation) at every time CVode sets."""
    from fmpy.simulation import Input

    path = fmus[("NineSpeed", "me")]
    md = read_model_description(path)
    unzipdir = extract(path)
    try:
        fmu = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="take-off",
        )
        fmu.instantiate()
        signals = input_signals()
        inputs = Input(fmu, md, signals)
        fmi_set_time = fmu.setTime

        def set_time(t):
            fmi_set_time(t)
            inputs.apply(t)

        fmu.setTime = set_time
        # CVode takes at most 500 internal steps per output interval: 0.5 ms.
        result = simulate_fmu(
            path,
            fmi_type="ModelExchange",
            solver="CVode",
            relative_tolerance=1e-8,
            stop_time=STOP,
            output_interval=5e-4,
            start_values=start_values(md, reference),
            input=signals,
            output=compared_signals(md) + ["slip_FC1", "F_N_FC1"],
            fmu_instance=fmu,
        )
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    compare(result, reference, md)


def test_take_off_co_simulation_matches_orrery(fmus, reference):
    """CS with orrery's Rodas4 inside each 1 ms communication step. The
    inputs are FMPy input signals; their rates (the FMU interpolates inputs
    linearly) are passed through FMPy's step_finished hook, because FMPy
    0.3.32's own set_input_derivatives=True path assumes nine inputs (its
    derivative buffer is `c_double * 9`) and the nine-speed model has seven."""
    path = fmus[("NineSpeed", "cs")]
    md = read_model_description(path)
    unzipdir = extract(path)
    try:
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="take-off",
        )
        fmu.instantiate()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = list(INPUT_POINTS)

        def set_rates(t):
            fmu.setRealInputDerivatives(
                [vr[n] for n in names], [1] * len(names), [slope(n, t) for n in names]
            )

        set_rates(0.0)

        def step_finished(t, recorder):
            set_rates(t)
            return True

        result = simulate_fmu(
            path,
            fmi_type="CoSimulation",
            relative_tolerance=1e-8,
            stop_time=STOP,
            output_interval=1e-3,
            start_values=start_values(md, reference),
            input=input_signals(),
            output=compared_signals(md) + ["slip_FC1", "F_N_FC1"],
            fmu_instance=fmu,
            step_finished=step_finished,
        )
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    compare(result, reference, md)


# ---------------------------------------------------------------------------
# Low-level access: directional derivatives, dependencies, wrong calls
# ---------------------------------------------------------------------------


class Logged:
    """An FMU2Model/FMU2Slave of an exported FMU with a logger that keeps
    the messages. The FMU passes each message as the format with every `%`
    doubled and no arguments, so the logger undoubles them; FMPy's C
    formatting proxy (fmpy.logging.addLoggerProxy) is not used because it
    keeps one process-wide pointer to the last Python logger, which dangles
    once that logger is collected (a later FMU's log call then crashes)."""

    def __init__(self, path, cls):
        from fmpy.fmi2 import calloc, free

        self.md = read_model_description(path)
        self.dir = extract(path)
        iface = self.md.modelExchange if cls is FMU2Model else self.md.coSimulation
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=iface.modelIdentifier,
            instanceName="probe",
        )
        self.messages = []

        def logger(env, name, status, category, message):
            self.messages.append((status, message.decode("utf-8").replace("%%", "%")))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(callbacks=self.callbacks)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.states = [d.variable.derivative for d in self.md.derivatives]
        self.ders = [d.variable for d in self.md.derivatives]
        self.inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]

    def close(self):
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)

    def expect_error(self, call, *words):
        """`call` fails with fmi2Error and logs a message with `words`."""
        before = len(self.messages)
        with pytest.raises(FMICallException) as e:
            call()
        assert "status 3" in str(e.value), str(e.value)
        new = self.messages[before:]
        assert new, "no message was logged"
        assert all(s == 3 for s, _ in new), new
        text = " ".join(m for _, m in new)
        for w in words:
            assert w in text, (w, text)


def _expect_raw_error(self, name, argtypes, *args, words=()):
    """Calls C function `name` of the library directly (one the FMPy class
    of this interface does not load) and expects fmi2Error with `words`."""
    fn = getattr(self.fmu.dll, name)
    fn.argtypes = [ctypes.c_void_p] + argtypes
    fn.restype = ctypes.c_int
    before = len(self.messages)
    assert fn(self.fmu.component, *args) == 3
    text = " ".join(m for _, m in self.messages[before:])
    for w in words:
        assert w in text, (w, text)


Logged.expect_raw_error = _expect_raw_error


def random_point(p, rng):
    """States and inputs away from the model's kinks: pressures above the
    kiss point (clamp force on), slips away from zero."""
    x = []
    for s in p.states:
        nominal = float(s.nominal)
        if s.name.startswith("p_"):
            x.append(rng.uniform(2e5, 2e6))
        elif s.unit == "rad/s" or s.unit == "m/s":
            # Up to 650 rad/s (6200 rpm): the engine curves have slopes there.
            x.append(rng.uniform(5.0, 650.0) * rng.choice([-1, 1]))
        else:
            x.append(rng.uniform(-1.0, 1.0) * nominal)
    u = []
    for v in p.inputs:
        u.append(rng.uniform(0.2, 1.0) if v.name == "throttle" else rng.uniform(2e5, 2e6))
    return x, u


def input_nominal(v):
    return 1.0 if v.name == "throttle" else 1e6


def initialised(path, cls, rng):
    p = Logged(path, cls)
    p.fmu.setupExperiment(startTime=0.0)
    p.fmu.enterInitializationMode()
    x, u = random_point(p, rng)
    p.fmu.setReal([s.valueReference for s in p.states], x)
    p.fmu.setReal([v.valueReference for v in p.inputs], u)
    p.fmu.exitInitializationMode()
    if cls is FMU2Model:
        p.fmu.enterContinuousTimeMode()
    return p, x, u


@pytest.mark.parametrize("model", sorted(MODELS))
def test_directional_derivatives_equal_central_differences(fmus, model):
    """fmi2GetDirectionalDerivative along every state and input direction
    equals a central difference of fmi2GetDerivatives (ẋ) and fmi2GetReal
    (outputs), at random states; and fmi2GetReal of der(x) is ẋ."""
    rng = random.Random(13)
    p, x, u = initialised(fmus[(model, "me")], FMU2Model, rng)
    try:
        der_vrs = [d.valueReference for d in p.ders]
        out_vrs = [v.valueReference for v in p.outputs]
        unknown_vrs = der_vrs + out_vrs

        def evaluate(xv, uv):
            """ẋ from fmi2GetDerivatives, then the outputs from fmi2GetReal."""
            p.fmu.setContinuousStates((ctypes.c_double * len(xv))(*xv), len(xv))
            p.fmu.setReal([v.valueReference for v in p.inputs], uv)
            return np.array(derivatives(p.fmu, len(xv)) + p.fmu.getReal(out_vrs))

        knowns = [(s.valueReference, float(s.nominal), ("x", j)) for j, s in enumerate(p.states)]
        knowns += [(v.valueReference, input_nominal(v), ("u", k)) for k, v in enumerate(p.inputs)]
        columns = []
        for vr, nominal, (what, idx) in knowns:
            evaluate(x, u)
            dd = np.array(p.fmu.getDirectionalDerivative(unknown_vrs, [vr], [1.0]))
            h = 1e-6 * nominal
            xp, xm, up, um = list(x), list(x), list(u), list(u)
            if what == "x":
                xp[idx] += h
                xm[idx] -= h
            else:
                up[idx] += h
                um[idx] -= h
            fd = (evaluate(xp, up) - evaluate(xm, um)) / (2 * h)
            columns.append((nominal, dd, fd))
        # Row scale: the largest change of each unknown under a nominal
        # change of any known.
        row = np.max([np.abs(dd) * nominal for nominal, dd, _ in columns], axis=0)
        assert np.all(row > 0)
        for (vr, _, _), (nominal, dd, fd) in zip(knowns, columns):
            # Each entry to 1e-5 of itself plus 1e-8 of its row's scale (the
            # difference quotient's rounding and truncation are far below).
            tol = 1e-5 * np.maximum(np.abs(dd), np.abs(fd)) + 1e-8 * row / nominal
            bad = np.flatnonzero(np.abs(dd - fd) > tol)
            known = p.md.modelVariables[vr].name
            assert not len(bad), [
                (p.md.modelVariables[unknown_vrs[i]].name, known, dd[i], fd[i]) for i in bad[:5]
            ]
        evaluate(x, u)
        assert p.fmu.getReal(der_vrs) == derivatives(p.fmu, len(x))
        # Linearity of the seed: J·(a e_i + b e_j) = a J e_i + b J e_j.
        a, b = 0.3, -1.7
        vi, vj = p.states[0].valueReference, p.inputs[0].valueReference
        both = np.array(p.fmu.getDirectionalDerivative(unknown_vrs, [vi, vj], [a, b]))
        single = a * np.array(p.fmu.getDirectionalDerivative(unknown_vrs, [vi], [1.0])) + b * np.array(
            p.fmu.getDirectionalDerivative(unknown_vrs, [vj], [1.0])
        )
        np.testing.assert_allclose(both, single, rtol=1e-12, atol=1e-300)
    finally:
        p.close()


@pytest.mark.parametrize("model", sorted(MODELS))
def test_dependencies_equal_the_sparsity_of_the_derivatives(fmus, model):
    """The ModelStructure dependencies of every derivative and output equal,
    as sets, the entries of ∂(ẋ, y)/∂(x, u) that are non-zero at some of
    several random states (directional derivatives along each known)."""
    rng = random.Random(7)
    md = read_model_description(fmus[(model, "me")])
    index = {v.name: i + 1 for i, v in enumerate(md.modelVariables)}
    declared = set()
    for u in list(md.derivatives) + list(md.outputs):
        assert u.dependencies is not None, u.variable.name
        for d in u.dependencies:
            declared.add((u.variable.name, d.name))
    found = set()
    for _ in range(8):
        p, _, _ = initialised(fmus[(model, "me")], FMU2Model, rng)
        try:
            unknowns = p.ders + p.outputs
            for k in p.states + p.inputs:
                dd = p.fmu.getDirectionalDerivative(
                    [v.valueReference for v in unknowns], [k.valueReference], [1.0]
                )
                found |= {(v.name, k.name) for v, d in zip(unknowns, dd) if d != 0.0}
        finally:
            p.close()
    assert found <= declared, sorted(found - declared)[:10]
    assert declared == found, sorted(declared - found)[:10]
    assert index  # the names resolve to ScalarVariables


# ---------------------------------------------------------------------------
# Wrong calls get errors, not crashes
# ---------------------------------------------------------------------------


def derivatives(f, nx):
    dx = (ctypes.c_double * nx)()
    f.getDerivatives(dx, nx)
    return list(dx)


def test_model_exchange_wrong_calls_are_errors(fmus):
    p = Logged(fmus[("NineSpeed", "me")], FMU2Model)
    f = p.fmu
    try:
        nx = len(p.states)
        # Wrong order: exit before enter, continuous-time calls before init.
        p.expect_error(f.exitInitializationMode, "fmi2ExitInitializationMode", "Instantiated")
        p.expect_error(lambda: derivatives(f, nx), "fmi2GetDerivatives")
        p.expect_error(f.enterContinuousTimeMode, "fmi2EnterContinuousTimeMode")
        # Co-Simulation calls on a Model Exchange instance.
        p.expect_raw_error("fmi2DoStep", [ctypes.c_double, ctypes.c_double, ctypes.c_int],
                           0.0, 1e-3, 0, words=["only for a CoSimulation instance"])
        # Bad value references, NaN and infinite values, computed variables.
        p.expect_error(lambda: f.setReal([10**6], [1.0]), "unknown value reference 1000000")
        p.expect_error(lambda: f.getReal([len(p.md.modelVariables)]), "unknown value reference")
        thr = p.vr["throttle"]
        p.expect_error(lambda: f.setReal([thr], [float("nan")]), "throttle", "not a finite")
        p.expect_error(lambda: f.setReal([thr], [float("inf")]), "throttle")
        assert f.getReal([thr]) == [0.0]  # unchanged
        p.expect_error(lambda: f.setReal([p.vr["T_FC1"]], [1.0]), "T_FC1", "cannot be set")
        p.expect_error(lambda: f.setReal([p.ders[0].valueReference], [1.0]), "der(")
        p.expect_error(lambda: f.setupExperiment(tolerance=-1.0), "tolerance")
        p.expect_error(lambda: f.setInteger([0], [1]), "no Integer variables")
        # Null pointers where the API takes arrays.
        raw = f._functions
        assert raw["fmi2GetReal"](f.component, None, 2, None) == 3
        assert raw["fmi2SetReal"](f.component, None, 1, None) == 3
        assert raw["fmi2GetFMUstate"](f.component, None) == 3
        assert raw["fmi2SetFMUstate"](f.component, None) == 3
        assert raw["fmi2EnterInitializationMode"](None) == 3
        assert any("null" in m for _, m in p.messages)
        # A correct sequence still works after all that.
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal([thr], [0.5])
        p.expect_error(lambda: f.setReal([p.vr["J_in"]], [float("nan")]), "J_in")
        f.exitInitializationMode()
        # A fixed parameter cannot change after initialization, a tunable can.
        p.expect_error(lambda: f.setReal([p.vr["J_in"]], [1.0]), "J_in", "fixed")
        f.setReal([p.vr["tau_FC1"]], [0.05])
        assert f.getReal([p.vr["tau_FC1"]]) == [0.05]
        p.expect_error(lambda: f.setReal([p.states[0].valueReference], [1.0]), "fmi2SetContinuousStates")
        f.enterContinuousTimeMode()
        p.expect_error(lambda: f.setReal([p.vr["tau_FC1"]], [0.04]), "tau_FC1", "event mode")
        x = (ctypes.c_double * nx)(*([1.0] * nx))
        assert raw["fmi2SetContinuousStates"](f.component, x, nx - 1) == 3
        bad = (ctypes.c_double * nx)(*([float("nan")] + [1.0] * (nx - 1)))
        assert raw["fmi2SetContinuousStates"](f.component, bad, nx) == 3
        f.setContinuousStates(x, nx)
        dx = derivatives(f, nx)
        assert len(dx) == nx and all(np.isfinite(dx))
        # Directional derivative of a non-derivative unknown, a non-state known.
        p.expect_error(
            lambda: f.getDirectionalDerivative([p.states[0].valueReference], [p.states[0].valueReference], [1.0]),
            "neither a state derivative nor an output",
        )
        p.expect_error(
            lambda: f.getDirectionalDerivative([p.ders[0].valueReference], [p.vr["J_in"]], [1.0]),
            "neither a state nor an input",
        )
        # FMU state: get, change, set back; a freed state is refused.
        state = f.getFMUstate()
        before = derivatives(f, nx)
        f.setContinuousStates((ctypes.c_double * nx)(*([2.0] * nx)), nx)
        assert derivatives(f, nx) != before
        f.setFMUstate(state)
        assert derivatives(f, nx) == before
        f.freeFMUstate(state)
        assert raw["fmi2SetFMUstate"](f.component, state) == 3
        other = f.getFMUstate()
        p.expect_error(lambda: f.serializeFMUstate(other), "serialization")
        f.freeFMUstate(other)
        f.terminate()
        p.expect_error(f.terminate, "fmi2Terminate")
    finally:
        p.close()


def test_co_simulation_wrong_calls_are_errors(fmus):
    p = Logged(fmus[("NineSpeed", "cs")], FMU2Slave)
    f = p.fmu
    try:
        p.expect_error(lambda: f.doStep(0.0, 1e-3), "fmi2DoStep", "Instantiated")
        f.setupExperiment(tolerance=1e-6, startTime=0.0)
        f.enterInitializationMode()
        f.setReal([p.vr["omega_in"], p.vr["throttle"]], [100.0, 0.3])
        f.exitInitializationMode()
        p.expect_error(lambda: f.doStep(0.5, 1e-3), "currentCommunicationPoint 0.5")
        p.expect_error(lambda: f.doStep(0.0, 0.0), "communicationStepSize")
        p.expect_error(lambda: f.doStep(0.0, float("nan")), "communicationStepSize")
        p.expect_error(lambda: f.doStep(float("inf"), 1e-3), "currentCommunicationPoint")
        p.expect_error(
            lambda: f.setRealInputDerivatives([p.vr["T_FC1"]], [1], [1.0]), "not an input"
        )
        p.expect_error(
            lambda: f.setRealInputDerivatives([p.vr["throttle"]], [2], [1.0]), "order 2"
        )
        dx = (ctypes.c_double * 29)()
        p.expect_raw_error("fmi2GetDerivatives", [ctypes.c_void_p, ctypes.c_size_t], dx, 29,
                           words=["only for a ModelExchange instance"])
        f.doStep(0.0, 1e-3)
        w = f.getReal([p.vr["omega_in"]])[0]
        assert np.isfinite(w) and w != 100.0
        # Get the state, step on, set it back: the same step gives the same result.
        state = f.getFMUstate()
        f.doStep(1e-3, 1e-3)
        first = f.getReal([p.vr["omega_in"]])
        f.setFMUstate(state)
        assert f.getRealStatus(2) == pytest.approx(1e-3)
        f.doStep(1e-3, 1e-3)
        assert f.getReal([p.vr["omega_in"]]) == first
        f.freeFMUstate(state)
        f.terminate()
    finally:
        p.close()


def test_instantiate_with_wrong_guid_or_location_fails_cleanly(fmus):
    md = read_model_description(fmus[("Simpson", "me")])
    unzipdir = extract(fmus[("Simpson", "me")])
    try:
        for guid, moved in [("{not-the-guid}", False), (md.guid, True)]:
            if moved:
                shutil.move(f"{unzipdir}/resources", f"{unzipdir}/elsewhere")
            fmu = FMU2Model(guid=guid, unzipDirectory=unzipdir,
                            modelIdentifier=md.modelExchange.modelIdentifier, instanceName="x")
            with pytest.raises(Exception, match="Failed to instantiate"):
                fmu.instantiate()
            fmu.freeLibrary()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
