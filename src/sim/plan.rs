//! Shift planning from a model's gears table, and the defaults a scenario
//! takes from the model's ratios: the forward gears in order, upshift
//! speeds, and how long a run up through them takes.
//!
//! Everything here reads the resolved [`Topology`] (the model's declaration)
//! and its kinematics (`orrery_compiler::analysis::kinematics`); nothing is
//! specific to one gearbox.

use orrery_compiler::analysis::kinematics;
use orrery_compiler::topology::Topology;

/// rad/s per rpm.
pub const RPM: f64 = std::f64::consts::PI / 30.0;

/// Standard gravity, m/s² (rolling resistance of the duration estimate).
const G: f64 = 9.81;

/// The gears table of a model with each gear's kinematic ratio.
#[derive(Clone, Debug)]
pub struct GearTable {
    /// Model name (for messages).
    pub model: String,
    /// Gear names, in table order.
    pub names: Vec<String>,
    /// The clutches and brakes each gear applies (indices into the model's
    /// shift elements), sorted: what the controller commands. A freewheel
    /// needs no command and is not among them.
    pub elements: Vec<Vec<usize>>,
    /// Every element each gear names, freewheels included: what holds the
    /// gear rigid (kinematics, initial speeds, statics).
    pub rigid: Vec<Vec<usize>>,
    /// ω_in/ω_out of each gear, if it has one.
    pub ratios: Vec<Option<f64>>,
    /// Shift element names.
    pub element_names: Vec<String>,
}

impl GearTable {
    /// The table of `topo`, with the ratios of its kinematics.
    pub fn new(topo: &Topology) -> GearTable {
        GearTable {
            model: topo.name.clone(),
            names: topo.gears.iter().map(|g| g.name.clone()).collect(),
            elements: topo
                .gears
                .iter()
                .map(|g| {
                    let mut e: Vec<usize> = (g.elements.iter().copied())
                        .filter(|&e| topo.shift_elements[e].hydraulic().is_some())
                        .collect();
                    e.sort_unstable();
                    e.dedup();
                    e
                })
                .collect(),
            rigid: topo.gears.iter().map(|g| g.elements.clone()).collect(),
            ratios: topo
                .gears
                .iter()
                .map(|g| {
                    kinematics(topo, &g.elements)
                        .ratio
                        .filter(|r| r.is_finite())
                })
                .collect(),
            element_names: topo.shift_elements.iter().map(|s| s.name.clone()).collect(),
        }
    }

    /// The gear called `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// `` `R`, `1`, `2` `` (or `none` for a model without a gears table).
    pub fn list(&self) -> String {
        quoted_list(&self.names)
    }

    /// `` `C1`, `B1` `` — the shift element names.
    pub fn element_list(&self) -> String {
        quoted_list(&self.element_names)
    }

    /// The forward gears (positive ratio), lowest gear (largest ratio) first.
    pub fn forward(&self) -> Vec<usize> {
        let mut fwd: Vec<usize> = (0..self.names.len())
            .filter(|&g| self.ratios[g].is_some_and(|r| r > 0.0))
            .collect();
        fwd.sort_by(|&a, &b| {
            let (ra, rb) = (self.ratios[a].unwrap_or(0.0), self.ratios[b].unwrap_or(0.0));
            rb.total_cmp(&ra)
        });
        fwd
    }

    fn names_of(&self, elements: &[usize]) -> String {
        if elements.is_empty() {
            return "nothing".into();
        }
        elements
            .iter()
            .map(|&e| self.element_names.get(e).map_or("?", |s| s.as_str()))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// `` `a`, `b` ``, or `none`.
pub fn quoted_list(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One change between two gears of the table that swaps at most one
/// element out and one in.
#[derive(Clone, Debug, PartialEq)]
pub struct ShiftStep {
    /// Gear left (table index).
    pub from: usize,
    /// Gear reached (table index).
    pub to: usize,
    /// Off-going elements (released).
    pub off: Vec<usize>,
    /// On-coming elements (applied).
    pub on: Vec<usize>,
    /// Whether the ratio falls (an upshift): torque phase first, then the
    /// inertia phase. A downshift (coast or kick-down) uses the downshift
    /// ramps.
    pub upshift: bool,
}

fn diff(a: &[usize], b: &[usize]) -> Vec<usize> {
    a.iter().copied().filter(|e| !b.contains(e)).collect()
}

/// Whether gears `a` and `b` differ by at most one element out and one in.
fn single_swap(table: &GearTable, a: usize, b: usize) -> bool {
    let off = diff(&table.elements[a], &table.elements[b]);
    let on = diff(&table.elements[b], &table.elements[a]);
    off.len() <= 1 && on.len() <= 1 && !(off.is_empty() && on.is_empty())
}

fn step(table: &GearTable, from: usize, to: usize) -> ShiftStep {
    let upshift = match (table.ratios[from], table.ratios[to]) {
        (Some(a), Some(b)) => b.abs() < a.abs(),
        _ => false,
    };
    ShiftStep {
        from,
        to,
        off: diff(&table.elements[from], &table.elements[to]),
        on: diff(&table.elements[to], &table.elements[from]),
        upshift,
    }
}

/// Shortest chain of single swaps from `from` to `to` through the gears
/// allowed by `allowed` (breadth first, in table order).
fn search(
    table: &GearTable,
    from: usize,
    to: usize,
    allowed: &dyn Fn(usize) -> bool,
) -> Option<Vec<usize>> {
    let n = table.names.len();
    let mut prev: Vec<Option<usize>> = vec![None; n];
    let mut seen = vec![false; n];
    seen[from] = true;
    let mut queue = std::collections::VecDeque::from([from]);
    while let Some(g) = queue.pop_front() {
        if g == to {
            let mut path = vec![to];
            let mut at = to;
            while let Some(p) = prev[at] {
                path.push(p);
                at = p;
            }
            path.reverse();
            return Some(path);
        }
        for h in 0..n {
            if !seen[h] && (h == to || allowed(h)) && single_swap(table, g, h) {
                seen[h] = true;
                prev[h] = Some(g);
                queue.push_back(h);
            }
        }
    }
    None
}

/// The steps that take the gearbox from gear `from` to gear `to` (table
/// indices): one step when the gears differ by a single swap; otherwise the
/// shortest sequence of single swaps through intermediate gears of the
/// table — first through gears whose ratio lies between the two, then
/// through any gear turning the same way — or an error naming both gears.
pub fn plan_shift(table: &GearTable, from: usize, to: usize) -> Result<Vec<ShiftStep>, String> {
    if from == to {
        return Ok(Vec::new());
    }
    let ratio = |g: usize| table.ratios[g];
    let between = |h: usize| match (ratio(from), ratio(to), ratio(h)) {
        (Some(a), Some(b), Some(r)) => {
            let (lo, hi) = (a.min(b), a.max(b));
            r >= lo - 1e-9 * lo.abs() && r <= hi + 1e-9 * hi.abs()
        }
        _ => false,
    };
    let same_sign = |h: usize| match (ratio(to), ratio(h)) {
        (Some(b), Some(r)) => b.signum() == r.signum(),
        _ => false,
    };
    let path = search(table, from, to, &between).or_else(|| search(table, from, to, &same_sign));
    match path {
        Some(path) => Ok(path.windows(2).map(|w| step(table, w[0], w[1])).collect()),
        None => Err(format!(
            "the gears table of `{}` cannot change from gear `{}` ({}) to gear `{}` ({}): that \
             swaps {} for {}, and no sequence of single swaps through the table's gears ({}) \
             connects them",
            table.model,
            table.names[from],
            table.names_of(&table.elements[from]),
            table.names[to],
            table.names_of(&table.elements[to]),
            table.names_of(&diff(&table.elements[from], &table.elements[to])),
            table.names_of(&diff(&table.elements[to], &table.elements[from])),
            table.list()
        )),
    }
}

/// Piecewise-linear interpolation of an engine curve (ω rad/s ⇒ N·m), held
/// beyond its ends. (The model itself interpolates monotone-cubically; this
/// is for estimates only.)
pub fn engine_torque(curve: &[(f64, f64)], w: f64) -> f64 {
    let Some(first) = curve.first() else {
        return 0.0;
    };
    if w <= first.0 {
        return first.1;
    }
    for pair in curve.windows(2) {
        let ((w0, t0), (w1, t1)) = (pair[0], pair[1]);
        if w <= w1 {
            return if w1 > w0 {
                t0 + (t1 - t0) * (w - w0) / (w1 - w0)
            } else {
                t1
            };
        }
    }
    curve[curve.len() - 1].1
}

/// The input speed of the full-load curve's maximum power, within the
/// curve's speed range, rad/s.
pub fn peak_power_speed(curve: &[(f64, f64)]) -> Option<f64> {
    let (lo, hi) = (curve.first()?.0, curve.last()?.0);
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let steps = 2000;
    (0..=steps)
        .map(|i| lo + (hi - lo) * i as f64 / steps as f64)
        .map(|w| (w, w * engine_torque(curve, w)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|p| p.0)
        .filter(|&w| w > 0.0)
}

/// A rigid one-degree-of-freedom view of one gear at full throttle, for
/// estimates: member speeds per unit input speed, the inertia reduced to the
/// input and the load torque reduced to the input.
struct RigidGear<'t> {
    topo: &'t Topology,
    /// Member speeds with ω_in = 1.
    speeds: Vec<f64>,
}

impl<'t> RigidGear<'t> {
    fn new(topo: &'t Topology, elements: &[usize]) -> Option<RigidGear<'t>> {
        let kin = kinematics(topo, elements);
        kin.ratio?;
        Some(RigidGear {
            topo,
            speeds: kin.speeds?,
        })
    }

    /// Wheel speed and vehicle speed per unit input speed.
    fn wheel_and_vehicle(&self) -> Option<(Vec<f64>, f64)> {
        let topo = self.topo;
        topo.vehicle.as_ref()?;
        let mut wheels = vec![0.0; topo.wheels.len()];
        for s in &topo.shafts {
            if let Some(w) = wheels.get_mut(s.to) {
                *w = self.speeds[s.from] / s.ratio;
            }
        }
        let v = topo
            .shafts
            .first()
            .map_or(0.0, |s| wheels[s.to] * topo.wheels[s.to].radius);
        Some((wheels, v))
    }

    /// Inertia reduced to the input, kg·m².
    fn inertia(&self) -> f64 {
        let topo = self.topo;
        let mut j: f64 = topo
            .members
            .iter()
            .zip(&self.speeds)
            .map(|(m, s)| m.inertia * s * s)
            .sum();
        if let (Some((wheels, v)), Some(veh)) = (self.wheel_and_vehicle(), &topo.vehicle) {
            j += topo
                .wheels
                .iter()
                .zip(&wheels)
                .map(|(w, s)| w.inertia * s * s)
                .sum::<f64>();
            j += veh.mass * v * v;
        }
        j
    }

    /// Load torque reduced to the input at input speed w, N·m.
    fn load(&self, w: f64) -> f64 {
        let topo = self.topo;
        let mut t: f64 = topo
            .loads
            .iter()
            .map(|l| l.viscous * self.speeds[l.member].powi(2) * w)
            .sum();
        if let (Some((_, v1)), Some(veh)) = (self.wheel_and_vehicle(), &topo.vehicle) {
            let v = v1 * w;
            let rolling = if topo.wheels.is_empty() {
                0.0
            } else {
                topo.wheels.iter().map(|w| w.rolling).sum::<f64>() / topo.wheels.len() as f64
            };
            let force = veh.drag * v * v + rolling * veh.mass * G;
            t += force * v1;
        }
        t
    }

    /// Net accelerating torque at the input at full throttle.
    fn net(&self, w: f64) -> f64 {
        let engine = self
            .topo
            .engine
            .as_ref()
            .map_or(0.0, |e| engine_torque(&e.curve, w));
        engine - self.load(w)
    }

    /// The input speed where the full-load torque meets the load, if the
    /// load ever catches up within `limit`.
    fn steady_speed(&self, limit: f64) -> Option<f64> {
        if self.net(limit) > 0.0 {
            return None;
        }
        let (mut lo, mut hi) = (0.0, limit);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.net(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// Time to accelerate from `w0` to `w1` at full throttle, s (None if the
    /// load stops the run first).
    fn time_to(&self, w0: f64, w1: f64) -> Option<f64> {
        let j = self.inertia();
        if w1 <= w0 {
            return Some(0.0);
        }
        let steps = 4000;
        let dw = (w1 - w0) / steps as f64;
        let mut t = 0.0;
        for i in 0..steps {
            let w = w0 + (i as f64 + 0.5) * dw;
            let net = self.net(w);
            if net <= 0.0 {
                return None;
            }
            t += j * dw / net;
        }
        Some(t)
    }
}

/// Upshift input speeds (rad/s) for each pair `order[i]` → `order[i+1]`
/// from the model's ratios: the engine's peak-power speed, or 85 % of the
/// steady full-throttle input speed of the lower gear where the load side
/// (rig loads, or the vehicle's drag and rolling resistance) does not let
/// the engine get there.
pub fn default_upshift_speeds(
    topo: &Topology,
    table: &GearTable,
    order: &[usize],
) -> Result<Vec<f64>, String> {
    let engine = topo.engine.as_ref().ok_or_else(|| {
        format!(
            "model `{}` has no engine: the upshift speeds cannot default to its power peak; give \
             `controller.upshift_rpm` or `controller.upshift_output_rpm`",
            topo.name
        )
    })?;
    let peak = peak_power_speed(&engine.curve).ok_or_else(|| {
        format!(
            "model `{}`: the engine's full-load curve has no speed range with power",
            topo.name
        )
    })?;
    let limit = engine.curve.last().map_or(peak, |p| p.0);
    Ok(order
        .windows(2)
        .map(|w| {
            let steady = RigidGear::new(topo, &table.rigid[w[0]])
                .and_then(|g| g.steady_speed(limit.max(peak)));
            match steady {
                Some(s) => peak.min(0.85 * s),
                None => peak,
            }
        })
        .collect())
}

/// The input speed a run-up starts at: a quarter of the peak-power speed,
/// but not below the first point of the full-load curve.
pub fn launch_speed(topo: &Topology) -> Option<f64> {
    let curve = &topo.engine.as_ref()?.curve;
    let peak = peak_power_speed(curve)?;
    Some((0.25 * peak).max(curve.first()?.0))
}

/// Estimated time of a full-throttle run through `order` (each upshift at
/// `upshift[i]`, rad/s) from input speed `start`, with `per_shift` seconds
/// for every shift (ramp and settling): the rigid-gear acceleration times
/// added up. `None` if a gear cannot reach its upshift speed.
pub fn run_up_time(
    topo: &Topology,
    table: &GearTable,
    order: &[usize],
    upshift: &[f64],
    start: f64,
    per_shift: f64,
) -> Option<f64> {
    let mut w = start;
    let mut total = 0.0;
    for (i, pair) in order.windows(2).enumerate() {
        let gear = RigidGear::new(topo, &table.rigid[pair[0]])?;
        total += gear.time_to(w, upshift[i])? + per_shift;
        let (r0, r1) = (table.ratios[pair[0]]?, table.ratios[pair[1]]?);
        w = upshift[i] * r1 / r0;
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topo(source: &str) -> Topology {
        orrery_compiler::compile_str(source)
            .unwrap_or_else(|e| panic!("{}", e.render("model", source)))
            .topology
    }

    const FIXTURE: &str = include_str!("../../tests/fixtures/lepelletier.gear");

    fn names(t: &GearTable, gears: &[usize]) -> Vec<String> {
        gears.iter().map(|&g| t.names[g].clone()).collect()
    }

    #[test]
    fn forward_gears_are_ordered_by_ratio_and_leave_out_reverse() {
        let t = GearTable::new(&topo(FIXTURE));
        assert_eq!(names(&t, &t.forward()), ["1", "2", "3", "4", "5", "6"]);
        let nine = GearTable::new(&topo(crate::models::NINE_SPEED_SOURCE));
        assert_eq!(
            names(&nine, &nine.forward()),
            ["1", "2", "3", "4", "5", "6", "7", "8", "9"]
        );
    }

    #[test]
    fn single_swaps_are_one_step_with_off_going_and_on_coming() {
        let t = GearTable::new(&topo(crate::models::NINE_SPEED_SOURCE));
        let (g4, g5) = (t.find("4").unwrap(), t.find("5").unwrap());
        let steps = plan_shift(&t, g4, g5).unwrap();
        assert_eq!(steps.len(), 1);
        let s = &steps[0];
        assert_eq!(t.names_of(&s.off), "FC1");
        assert_eq!(t.names_of(&s.on), "FC2");
        assert!(s.upshift);
        let back = plan_shift(&t, g5, g4).unwrap();
        assert_eq!(t.names_of(&back[0].off), "FC2");
        assert!(!back[0].upshift);
    }

    #[test]
    fn several_swaps_go_through_intermediate_gears_in_ratio_order() {
        let t = GearTable::new(&topo(FIXTURE));
        // 1 (F A D) → 5 (F B E) swaps two elements: the shortest chain of
        // single swaps through gears between them.
        let (g1, g5) = (t.find("1").unwrap(), t.find("5").unwrap());
        let steps = plan_shift(&t, g1, g5).unwrap();
        let path: Vec<&str> = std::iter::once(t.names[steps[0].from].as_str())
            .chain(steps.iter().map(|s| t.names[s.to].as_str()))
            .collect();
        assert!(path.len() >= 3, "{path:?}");
        for s in &steps {
            assert!(s.off.len() <= 1 && s.on.len() <= 1, "{s:?}");
            assert!(s.upshift, "{path:?}");
        }
        // Every intermediate gear lies between 1st and 5th.
        for g in &path[1..path.len() - 1] {
            let r = t.ratios[t.find(g).unwrap()].unwrap();
            assert!(
                r < t.ratios[g1].unwrap() && r > t.ratios[g5].unwrap(),
                "{path:?}"
            );
        }
        // 6 → 2 is one swap (E for A); a kick-down 6 → 1 is a sequence of
        // downshifts.
        let steps = plan_shift(&t, t.find("6").unwrap(), t.find("2").unwrap()).unwrap();
        assert_eq!(steps.len(), 1);
        let steps = plan_shift(&t, t.find("6").unwrap(), t.find("1").unwrap()).unwrap();
        assert!(
            steps.len() >= 2 && steps.iter().all(|s| !s.upshift),
            "{steps:?}"
        );
    }

    #[test]
    fn a_change_the_table_cannot_make_names_both_gears() {
        let source = "pub model Two;
            input member inp { inertia: 0.05 }
            member sun { inertia: 0.01 }
            output member out { inertia: 0.1 }
            member ring { inertia: 0.02 }
            gearset G: simple { sun: sun, carrier: out, ring: ring, teeth: 30 / 70 }
            friction wet { curve: [0 => 0.10, 2 => 0.12], sigma0: 3000 }
            clutch C1 from inp to sun { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
            clutch C2 from inp to ring { friction: wet, plates: 6, radius: 0.08, piston: 0.01, spring: 1000 }
            brake B1 on ring { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
            brake B2 on sun { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }
            gears { 1: C1 B1, 2: C2 B2 }";
        let t = GearTable::new(&topo(source));
        let e = plan_shift(&t, 0, 1).unwrap_err();
        for needle in ["`1`", "`2`", "C1 B1", "C2 B2", "swaps C1 B1 for C2 B2"] {
            assert!(e.contains(needle), "`{needle}` not in: {e}");
        }
    }

    #[test]
    fn engine_curve_interpolates_and_peaks() {
        let curve = [(0.0, 300.0), (100.0, 300.0), (200.0, 100.0)];
        assert_eq!(engine_torque(&curve, 50.0), 300.0);
        assert_eq!(engine_torque(&curve, 150.0), 200.0);
        assert_eq!(engine_torque(&curve, 500.0), 100.0);
        // P = ω(500 − 2ω) on [100, 200] peaks at 125 rad/s.
        let peak = peak_power_speed(&curve).unwrap();
        assert!((peak - 125.0).abs() < 0.1, "{peak}");
    }

    #[test]
    fn default_upshift_speeds_stay_below_what_each_gear_can_reach() {
        let tp = topo(FIXTURE);
        let t = GearTable::new(&tp);
        let order = t.forward();
        let ups = default_upshift_speeds(&tp, &t, &order).unwrap();
        assert_eq!(ups.len(), order.len() - 1);
        let peak = peak_power_speed(&tp.engine.as_ref().unwrap().curve).unwrap();
        for (i, &w) in ups.iter().enumerate() {
            assert!(w > 0.0 && w <= peak, "pair {i}: {w}");
            let gear = RigidGear::new(&tp, &t.elements[order[i]]).unwrap();
            assert!(
                gear.net(w) > 0.0,
                "pair {i}: the engine cannot reach {w} rad/s"
            );
        }
        let time = run_up_time(&tp, &t, &order, &ups, launch_speed(&tp).unwrap(), 1.0).unwrap();
        assert!(time > 0.0 && time < 100.0, "{time}");
    }

    #[test]
    fn rigid_gear_steady_speed_balances_engine_and_rig_load() {
        // Simpson 3rd is direct: ω_ss = T(ω_ss)/d with d = 0.5 on the output.
        let tp = topo(crate::models::SIMPSON_SOURCE);
        let t = GearTable::new(&tp);
        let g = RigidGear::new(&tp, &t.elements[t.find("3").unwrap()]).unwrap();
        let w = g.steady_speed(1e4).unwrap();
        let torque = engine_torque(&tp.engine.as_ref().unwrap().curve, w);
        assert!((0.5 * w - torque).abs() < 1e-6 * torque, "{w} {torque}");
    }
}
