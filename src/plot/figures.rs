//! What each figure shows, built from `results.layout` and the samples
//! alone: no column is looked up by name, so the same code draws any
//! gearbox. Everything here is computed before any file is written.

use crate::sim::{ElementColumns, GearSetColumns, Results};
use std::f64::consts::PI;

/// A figure: panels in a grid, row by row.
pub(super) struct Figure {
    pub stem: String,
    pub title: String,
    pub rows: usize,
    pub cols: usize,
    pub size: (u32, u32),
    pub t: Vec<f64>,
    pub panels: Vec<Panel>,
}

impl Figure {
    /// A figure of `panels` in `cols` columns, `row_height` pixels a row;
    /// the panels get their letters `(a)`, `(b)`, … here, in order.
    fn new(
        stem: &str,
        title: String,
        src: &Source<'_>,
        cols: usize,
        row_height: u32,
        mut panels: Vec<Panel>,
    ) -> Figure {
        for (i, p) in panels.iter_mut().enumerate() {
            p.caption = format!("({}) {}", letter(i), p.caption);
        }
        let rows = panels.len().div_ceil(cols).max(1);
        let width = if cols == 1 { 1400 } else { 1600 };
        Figure {
            stem: stem.to_string(),
            title,
            rows,
            cols,
            size: (width, rows as u32 * row_height),
            t: src.time().to_vec(),
            panels,
        }
    }
}

/// `a`…`z`, then `aa`, `ab`, … (a model with very many elements).
fn letter(i: usize) -> String {
    let a = |k: usize| char::from(b'a' + (k % 26) as u8);
    if i < 26 {
        a(i).to_string()
    } else {
        format!("{}{}", a(i / 26 - 1), a(i))
    }
}

pub(super) struct Panel {
    pub caption: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    /// Integer y ticks (the gear).
    pub integer_y: bool,
}

pub(super) struct Curve {
    pub label: String,
    /// Points (t, y) as drawn (after unit conversion; reduced later).
    pub points: Vec<(f64, f64)>,
    /// Palette index; `None`: the curve's place in its panel.
    pub color: Option<usize>,
    /// Drawn thin and pale, and left out of the legend (the commanded
    /// pressure behind the actual one; the caption says so).
    pub faint: bool,
}

fn panel(caption: &str, y_label: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        caption: caption.to_string(),
        y_label: y_label.to_string(),
        curves,
        integer_y: false,
    }
}

/// What a column holds, for its conversion to display units and the check
/// that the layout points at a column of that kind.
#[derive(Clone, Copy)]
pub(super) enum Quantity {
    /// Pa, kPa, MPa → bar.
    Pressure,
    /// rad/s → rpm.
    Speed,
    /// m/s → km/h.
    Velocity,
    /// W → kW.
    Power,
    /// As stored (N·m, –, the gear number).
    Plain,
}

impl Quantity {
    /// Factor from `unit` to the display unit; `None` if `unit` is not a
    /// unit of this quantity (the layout points at a wrong column).
    pub(super) fn factor(self, unit: &str) -> Option<f64> {
        let u = unit.trim().to_ascii_lowercase();
        match (self, u.as_str()) {
            (Quantity::Pressure, "bar") => Some(1.0),
            (Quantity::Pressure, "pa") => Some(1e-5),
            (Quantity::Pressure, "kpa") => Some(1e-2),
            (Quantity::Pressure, "mpa") => Some(10.0),
            (Quantity::Speed, "rpm") => Some(1.0),
            (Quantity::Speed, "rad/s") => Some(60.0 / (2.0 * PI)),
            (Quantity::Velocity, "km/h") => Some(1.0),
            (Quantity::Velocity, "m/s") => Some(3.6),
            (Quantity::Power, "kw") => Some(1.0),
            (Quantity::Power, "w") => Some(1e-3),
            (Quantity::Plain, _) => Some(1.0),
            _ => None,
        }
    }

    fn expected(self) -> &'static str {
        match self {
            Quantity::Pressure => "a pressure (Pa, kPa, MPa or bar)",
            Quantity::Speed => "a speed (rad/s or rpm)",
            Quantity::Velocity => "a velocity (m/s or km/h)",
            Quantity::Power => "a power (W or kW)",
            Quantity::Plain => "any quantity",
        }
    }
}

/// The samples of the layout's columns, in display units, with errors that
/// name the quantity and the column.
pub(super) struct Source<'a> {
    pub results: &'a Results,
}

impl<'a> Source<'a> {
    pub(super) fn new(results: &'a Results) -> Result<Self, String> {
        if results.columns.len() != results.data.len() {
            return Err(format!(
                "the results have {} columns but {} data series",
                results.columns.len(),
                results.data.len()
            ));
        }
        if results.is_empty() {
            return Err(format!(
                "the results of scenario `{}` have no samples",
                results.scenario
            ));
        }
        Ok(Source { results })
    }

    pub(super) fn time(&self) -> &'a [f64] {
        self.results.time()
    }

    fn layout(&self) -> &'a crate::sim::Layout {
        &self.results.layout
    }

    /// Column `index` of the layout, which holds `what`, in display units.
    pub(super) fn get(&self, what: &str, index: usize, q: Quantity) -> Result<Vec<f64>, String> {
        let columns = &self.results.columns;
        if index == 0 {
            return Err(format!(
                "{what}: the layout points at column 0, the time `t` (is the results' layout filled in?)"
            ));
        }
        let Some(column) = columns.get(index) else {
            return Err(format!(
                "{what}: the layout points at column {index}, but the results have {} columns",
                columns.len()
            ));
        };
        let values = &self.results.data[index];
        if values.len() != self.time().len() {
            return Err(format!(
                "{what}: column {index} `{}` has {} samples, the time column {}",
                column.name,
                values.len(),
                self.time().len()
            ));
        }
        let k = q.factor(&column.unit).ok_or_else(|| {
            format!(
                "{what}: the layout points at column {index} `{}` in `{}`, expected {}",
                column.name,
                column.unit,
                q.expected()
            )
        })?;
        Ok(values.iter().map(|v| v * k).collect())
    }

    fn curve(&self, label: &str, what: &str, index: usize, q: Quantity) -> Result<Curve, String> {
        Ok(self.curve_of(label, self.get(what, index, q)?))
    }

    fn curve_of(&self, label: &str, y: Vec<f64>) -> Curve {
        Curve {
            label: label.to_string(),
            points: self.time().iter().copied().zip(y).collect(),
            color: None,
            faint: false,
        }
    }

    fn input_speed(&self) -> Result<Vec<f64>, String> {
        let l = self.layout();
        self.get(
            &with_member("the input speed", &l.input_member),
            l.input_speed,
            Quantity::Speed,
        )
    }

    fn output_speed(&self) -> Result<Vec<f64>, String> {
        let l = self.layout();
        self.get(
            &with_member("the output speed", &l.output_member),
            l.output_speed,
            Quantity::Speed,
        )
    }

    /// The speed of a member the layout names for an element's side or a
    /// gear-set port (`role`), rpm.
    fn member_speed(&self, role: &str, member: &(String, usize)) -> Result<Vec<f64>, String> {
        let (name, index) = member;
        self.get(
            &with_member(&format!("the speed of {role}"), name),
            *index,
            Quantity::Speed,
        )
    }

    /// The speeds of a shift element's two sides, rpm, from the members the
    /// layout names: `from` (`None`: the housing, which only a brake has)
    /// and `to`. A layout whose `from` side disagrees with its brake flag
    /// is an error: it describes the element two ways, and the figures
    /// would draw one of them wrongly (a still housing side and the brake
    /// sign convention for what turns on both sides, or the reverse).
    fn sides(&self, e: &ElementColumns) -> Result<(Option<Vec<f64>>, Vec<f64>), String> {
        let role = |side: &str| format!("the {side} side of shift element {}", e.name);
        match (&e.from, e.brake) {
            (Some((m, _)), true) => {
                return Err(format!(
                    "{}: the layout marks {} a brake but names member {m} there (a brake's from side is the housing)",
                    role("from"),
                    e.name
                ));
            }
            (None, false) => {
                return Err(format!(
                    "{}: the layout names no member (the housing) but does not mark {} a brake",
                    role("from"),
                    e.name
                ));
            }
            _ => {}
        }
        let from = e
            .from
            .as_ref()
            .map(|m| self.member_speed(&role("from"), m))
            .transpose()?;
        let to = self.member_speed(&role("to"), &e.to)?;
        Ok((from, to))
    }

    /// Checks the members the layout puts on the sun, carrier and ring of
    /// `set` (their speed columns), and returns their names.
    fn port_members<'s>(&self, set: &'s GearSetColumns) -> Result<[&'s str; 3], String> {
        for (port, member) in PORTS.iter().zip(&set.members) {
            self.member_speed(&format!("the {port} of gear set {}", set.name), member)?;
        }
        Ok(set.members.each_ref().map(|(name, _)| name.as_str()))
    }

    fn element(
        &self,
        e: &ElementColumns,
        what: &str,
        index: usize,
        q: Quantity,
    ) -> Result<Vec<f64>, String> {
        self.get(&format!("the {what} of shift element {}", e.name), index, q)
    }

    fn vehicle_curve(&self) -> Result<Option<Curve>, String> {
        self.layout()
            .vehicle_velocity
            .map(|i| self.curve("vehicle", "the vehicle velocity", i, Quantity::Velocity))
            .transpose()
    }
}

/// `what (member)`, or `what` if the layout names no member.
fn with_member(what: &str, member: &str) -> String {
    if member.is_empty() {
        what.to_string()
    } else {
        format!("{what} ({member})")
    }
}

const SPEED: &str = "Speed n [rpm]";
const PRESSURE: &str = "Pressure p [bar]";
const MU: &str = "Friction coefficient μ [–]";
const TORQUE: &str = "Torque T [N·m]";
const SLIP: &str = "Slip speed [rpm]";
const POWER: &str = "Power P [kW]";
const VELOCITY: &str = "Velocity v [km/h]";
const GEAR: &str = "Gear [–]";

/// The sign convention of brakes, stated on the axis of every panel that
/// shows a brake's slip, μ or torque: slip = 0 − ω (the housing side is
/// still), so all three are negative while the braked member turns forward.
const BRAKE_SIGN: &str = ", brake: 0 − ω";

/// The y label of an element panel: with the brake convention if any of
/// the panel's elements is a brake.
fn element_axis(label: &str, elements: &[&ElementColumns]) -> String {
    if elements.iter().any(|e| e.brake) {
        format!("{label}{BRAKE_SIGN}")
    } else {
        label.to_string()
    }
}

/// An element's legend label: a brake says so (its curves carry the sign
/// of 0 − ω).
fn element_label(e: &ElementColumns) -> String {
    if e.brake {
        format!("{} (brake)", e.name)
    } else {
        e.name.clone()
    }
}

// ---------------------------------------------------------------------------
// The gear.

/// A gear number as its name: −1 is `R`, 0 `N`.
pub(super) fn gear_name(g: f64) -> String {
    match g as i64 {
        -1 => "R".into(),
        0 => "N".into(),
        n => n.to_string(),
    }
}

/// The gear as a number: `R` is −1, `N` 0, a numeric name itself.
fn gear_number(name: &str) -> Option<f64> {
    let name = name.trim();
    match name {
        "R" | "r" => Some(-1.0),
        "N" | "n" => Some(0.0),
        _ => name.parse::<f64>().ok().filter(|g| g.is_finite()),
    }
}

/// The gear over time as the corners of a step line: from the layout's gear
/// column, or, if that column holds no gear at all (every sample NaN), from
/// the `gear` events; `None` if neither holds a gear (a run with scripted
/// pressures and no shift controller).
fn gear_steps(src: &Source<'_>) -> Result<Option<Vec<(f64, f64)>>, String> {
    let t = src.time();
    let t_end = t[t.len() - 1];
    let gear = src.get("the gear", src.layout().gear, Quantity::Plain)?;
    let mut changes: Vec<(f64, f64)> = Vec::new();
    for (&ti, &g) in t.iter().zip(&gear) {
        if g.is_finite() && changes.last().is_none_or(|&(_, last)| last != g) {
            changes.push((ti, g));
        }
    }
    if changes.is_empty() {
        for e in src.results.events_of("gear") {
            if let Some(g) = gear_number(&e.subject) {
                changes.push((e.t, g));
            }
        }
    }
    if changes.is_empty() {
        return Ok(None);
    }
    let mut steps = Vec::with_capacity(2 * changes.len() + 1);
    for (k, &(ti, g)) in changes.iter().enumerate() {
        if k > 0 {
            steps.push((ti, changes[k - 1].1));
        }
        steps.push((ti, g));
    }
    if let Some(&(ti, g)) = steps.last()
        && ti < t_end
    {
        steps.push((t_end, g));
    }
    Ok(Some(steps))
}

/// The gear over time; `None` if the run has no gear information.
fn gear_panel(src: &Source<'_>) -> Result<Option<Panel>, String> {
    let Some(steps) = gear_steps(src)? else {
        return Ok(None);
    };
    Ok(Some(Panel {
        integer_y: true,
        ..panel(
            "Gear",
            GEAR,
            vec![Curve {
                label: "gear".into(),
                points: steps,
                color: None,
                faint: false,
            }],
        )
    }))
}

fn speeds_panel(src: &Source<'_>) -> Result<Panel, String> {
    let l = src.layout();
    Ok(panel(
        "Input and output speeds",
        SPEED,
        vec![
            src.curve_of(&with_member("input", &l.input_member), src.input_speed()?),
            src.curve_of(
                &with_member("output", &l.output_member),
                src.output_speed()?,
            ),
        ],
    ))
}

/// `1st`, `2nd`, … for a numeric gear name.
fn ordinal_number(gear: &str) -> Option<String> {
    let n = gear.parse::<u64>().ok()?;
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    Some(format!("{n}{suffix}"))
}

/// `1st gear`, `reverse`, `gear X`.
fn ordinal(gear: &str) -> String {
    match ordinal_number(gear) {
        Some(n) => format!("{n} gear"),
        None if gear == "R" => "reverse".into(),
        None => format!("gear {gear}"),
    }
}

// ---------------------------------------------------------------------------
// Paper Fig. 2: take-off.

/// The element that engages in the run: the subject of the first `lock`
/// event that names a shift element of the layout, else the element whose
/// booster pressure rises most from the first sample to the last.
fn engaging_element<'a>(src: &Source<'a>) -> Result<&'a ElementColumns, String> {
    let elements = &src.layout().elements;
    if elements.is_empty() {
        return Err("the engaging shift element: the layout lists no shift elements".into());
    }
    for e in src.results.events_of("lock") {
        if let Some(el) = elements.iter().find(|el| el.name == e.subject) {
            return Ok(el);
        }
    }
    let mut best: Option<(&ElementColumns, f64)> = None;
    for el in elements {
        let p = src.element(el, "pressure", el.pressure, Quantity::Pressure)?;
        let rise = p[p.len() - 1] - p[0];
        if rise > 0.0 && best.is_none_or(|(_, r)| rise > r) {
            best = Some((el, rise));
        }
    }
    best.map(|(el, _)| el).ok_or_else(|| {
        "the engaging shift element: no `lock` event names a shift element and no element's pressure rises".to_string()
    })
}

/// The ratio to scale the output speed by: that of the gear the run ends in
/// (the layout's gear column at the last sample, looked up in
/// `layout.gear_ratios`), else of the gear whose ratio is within 2 % of the
/// measured ω_in/ω_out at the end, else the measured ratio itself.
fn completed_gear_ratio(
    src: &Source<'_>,
    w_in: &[f64],
    w_out: &[f64],
) -> Result<(Option<String>, f64), String> {
    let l = src.layout();
    let gear = src.get("the gear", l.gear, Quantity::Plain)?;
    let usable = |u: f64| u.is_finite() && u != 0.0;
    if let Some(g) = gear.iter().rev().find(|g| g.is_finite())
        && let Some((name, u)) = l.gear_ratios.iter().find(|(n, _)| *n == gear_name(*g))
        && usable(*u)
    {
        return Ok((Some(name.clone()), *u));
    }
    let measured = w_in[w_in.len() - 1] / w_out[w_out.len() - 1];
    if !usable(measured) {
        return Err(format!(
            "the ratio to scale the output speed by: no gear of the layout's gear table fits, and ω_in/ω_out at the end is {measured}"
        ));
    }
    let fitting = l
        .gear_ratios
        .iter()
        .filter(|(_, u)| usable(*u) && ((u - measured) / u).abs() <= 0.02)
        .min_by(|a, b| (a.1 - measured).abs().total_cmp(&(b.1 - measured).abs()));
    Ok(match fitting {
        Some((name, u)) => (Some(name.clone()), *u),
        None => (None, measured),
    })
}

/// Paper Fig. 2: the take-off with one shift element engaging: its pressure,
/// friction coefficient and friction torque, and the input speed, the
/// output speed × the ratio of the gear it completes and the speeds of the
/// element's two sides (a brake's housing side is 0).
pub(super) fn take_off(src: &Source<'_>, stem: &str) -> Result<Figure, String> {
    let w_in = src.input_speed()?;
    let w_out = src.output_speed()?;
    let el = engaging_element(src)?;
    let (gear, u) = completed_gear_ratio(src, &w_in, &w_out)?;
    let output_label = match &gear {
        Some(g) => format!("output × u{g} (u{g} = {u:.3})"),
        None => format!("output × ω_in/ω_out at the end ({u:.3})"),
    };
    let name = &el.name;
    let mut speeds = vec![
        src.curve_of("input", w_in),
        src.curve_of(&output_label, w_out.iter().map(|w| w * u).collect()),
    ];
    let (from, to) = src.sides(el)?;
    let to_member = &el.to.0;
    match (&el.from, from) {
        (Some((from_member, _)), Some(from)) => {
            speeds.push(src.curve_of(&format!("{name} side {from_member}"), from));
            speeds.push(src.curve_of(&format!("{name} side {to_member}"), to));
        }
        // A brake: its rotating (`to`) part and the housing, still.
        _ => {
            let rotating = with_member(&format!("{name} rotating part"), to_member);
            speeds.push(src.curve_of(&rotating, to));
            speeds.push(src.curve_of(&format!("{name} housing side"), vec![0.0; w_out.len()]));
        }
    }
    let title = match &gear {
        Some(g) => format!(
            "Take-off in {}, {name} engaging — {}",
            ordinal(g),
            src.results.model
        ),
        None => format!("Take-off, {name} engaging — {}", src.results.model),
    };
    let axis = |label| element_axis(label, &[el]);
    let panels = vec![
        panel(
            &format!("{name} pressure"),
            PRESSURE,
            vec![src.curve(
                name,
                &format!("the pressure of shift element {name}"),
                el.pressure,
                Quantity::Pressure,
            )?],
        ),
        panel(
            &format!("{name} friction coefficient"),
            &axis(MU),
            vec![src.curve_of(
                name,
                src.element(
                    el,
                    "friction coefficient",
                    el.friction_coefficient,
                    Quantity::Plain,
                )?,
            )],
        ),
        panel(
            &format!("{name} friction torque"),
            &axis(TORQUE),
            vec![src.curve_of(
                name,
                src.element(el, "friction torque", el.torque, Quantity::Plain)?,
            )],
        ),
        panel("Speeds", SPEED, speeds),
    ];
    Ok(Figure::new(stem, title, src, 2, 550, panels))
}

// ---------------------------------------------------------------------------
// Paper Fig. 3: a power-on shift.

/// The elements that shift: those whose commanded pressure changes by more
/// than 5 % of the largest change; off-going (command ends lower than it
/// starts) first, then on-coming. If none changes, every element.
fn shifting_elements<'a>(
    src: &Source<'a>,
) -> Result<Vec<(&'a ElementColumns, &'static str)>, String> {
    let elements = &src.layout().elements;
    if elements.is_empty() {
        return Err("the shifting elements: the layout lists no shift elements".into());
    }
    let mut changes = Vec::with_capacity(elements.len());
    for el in elements {
        let p = src.element(el, "commanded pressure", el.command, Quantity::Pressure)?;
        changes.push((el, p[p.len() - 1] - p[0]));
    }
    let largest = changes.iter().fold(0.0_f64, |m, (_, d)| m.max(d.abs()));
    let mut off: Vec<_> = changes
        .iter()
        .filter(|(_, d)| *d < -0.05 * largest)
        .map(|(el, _)| (*el, " (off-going)"))
        .collect();
    let on = changes
        .iter()
        .filter(|(_, d)| *d > 0.05 * largest)
        .map(|(el, _)| (*el, " (on-coming)"));
    off.extend(on);
    if off.is_empty() {
        off = elements.iter().map(|el| (el, "")).collect();
    }
    Ok(off)
}

/// Power delivered to the output member by the gear-set ports on it (the
/// ports the layout puts on the output member: by name, or by speed column
/// if the layout names no output member); `None` if no port is on it.
fn output_power(src: &Source<'_>) -> Result<Option<Vec<f64>>, String> {
    let l = src.layout();
    let on_output = |(name, index): &(String, usize)| {
        if l.output_member.is_empty() {
            *index == l.output_speed
        } else {
            *name == l.output_member
        }
    };
    let mut total: Option<Vec<f64>> = None;
    for set in &l.gear_sets {
        src.port_members(set)?;
        for (k, port) in PORTS.iter().enumerate() {
            if !on_output(&set.members[k]) {
                continue;
            }
            let p = src.get(
                &format!("the {port} power of gear set {}", set.name),
                set.powers[k],
                Quantity::Power,
            )?;
            let sum = total.get_or_insert_with(|| vec![0.0; p.len()]);
            sum.iter_mut().zip(&p).for_each(|(s, v)| *s += v);
        }
    }
    Ok(total)
}

const PORTS: [&str; 3] = ["sun", "carrier", "ring"];

/// One panel per gear set: the powers delivered to its sun, carrier and
/// ring (paper Fig. 3 e–h), each labelled with the member it is on.
pub(super) fn gear_set_panels(src: &Source<'_>) -> Result<Vec<Panel>, String> {
    let mut panels = Vec::new();
    for set in &src.layout().gear_sets {
        let on = src.port_members(set)?;
        let mut curves = Vec::with_capacity(3);
        for (k, port) in PORTS.iter().enumerate() {
            curves.push(src.curve(
                &with_member(port, on[k]),
                &format!("the {port} power of gear set {}", set.name),
                set.powers[k],
                Quantity::Power,
            )?);
        }
        panels.push(panel(
            &format!("Powers at the elements of {}", set.name),
            POWER,
            curves,
        ));
    }
    Ok(panels)
}

/// Paper Fig. 3: a power-on shift: vehicle velocity (if there is a
/// vehicle), input and output speeds, input and output power, the pressures
/// of the off-going and on-coming elements, and the powers at the sun,
/// carrier and ring of every gear set.
pub(super) fn shift(
    src: &Source<'_>,
    stem: &str,
    from_to: Option<(&str, &str)>,
) -> Result<Figure, String> {
    let l = src.layout();
    if l.gear_sets.is_empty() {
        return Err("the powers at the gear sets: the layout lists no gear sets".into());
    }
    let mut panels = Vec::new();
    if let Some(v) = src.vehicle_curve()? {
        panels.push(panel("Vehicle velocity", VELOCITY, vec![v]));
    }
    panels.push(speeds_panel(src)?);
    let w_in = src.input_speed()?;
    let mut power = Vec::new();
    if let Some(i) = l.engine_torque {
        let torque = src.get("the engine torque", i, Quantity::Plain)?;
        let p: Vec<f64> = torque
            .iter()
            .zip(&w_in)
            .map(|(t, n)| t * n * 2.0 * PI / 60.0 * 1e-3)
            .collect();
        power.push(src.curve_of("input (engine)", p));
    }
    if let Some(p) = output_power(src)? {
        power.push(src.curve_of(&format!("output (gear sets → {})", l.output_member), p));
    }
    if !power.is_empty() {
        panels.push(panel("Input and output power", POWER, power));
    }
    let mut pressures = Vec::new();
    for (el, role) in shifting_elements(src)? {
        pressures.push(src.curve(
            &format!("{}{role}", el.name),
            &format!("the pressure of shift element {}", el.name),
            el.pressure,
            Quantity::Pressure,
        )?);
    }
    panels.push(panel("Clutch pressures", PRESSURE, pressures));
    panels.extend(gear_set_panels(src)?);
    let title = match from_to {
        Some((a, b)) => match (ordinal_number(a), ordinal_number(b)) {
            (Some(a), Some(b)) => format!("Shift from {a} to {b} gear — {}", src.results.model),
            _ => format!(
                "Shift from {} to {} — {}",
                ordinal(a),
                ordinal(b),
                src.results.model
            ),
        },
        None => format!("Shift — {}", src.results.model),
    };
    Ok(Figure::new(stem, title, src, 2, 500, panels))
}

// ---------------------------------------------------------------------------
// Full throttle and anything else.

/// The run through the gears: input (engine) speed, gear, and vehicle
/// velocity — or the output speed if the load is not a vehicle.
pub(super) fn full_throttle(src: &Source<'_>, stem: &str) -> Result<Figure, String> {
    let l = src.layout();
    let engine = if l.engine_torque.is_some() {
        "Engine"
    } else {
        "Input"
    };
    let mut panels = vec![
        panel(
            &format!("{engine} speed"),
            SPEED,
            vec![src.curve_of(&with_member("input", &l.input_member), src.input_speed()?)],
        ),
        gear_panel(src)?.ok_or_else(|| {
            format!(
                "the gear: the layout's column `gear` holds no gear and there are no `gear` events in the results of scenario `{}`",
                src.results.scenario
            )
        })?,
    ];
    match src.vehicle_curve()? {
        Some(v) => panels.push(panel("Vehicle velocity", VELOCITY, vec![v])),
        None => panels.push(panel(
            "Output speed",
            SPEED,
            vec![src.curve_of(
                &with_member("output", &l.output_member),
                src.output_speed()?,
            )],
        )),
    }
    let title = format!("Full-throttle run — {}", src.results.model);
    Ok(Figure::new(stem, title, src, 1, 466, panels))
}

/// Shift elements per panel in the generic figures (4 curves, or 4 pairs
/// of commanded and actual pressure, stay readable in one panel).
pub(super) const ELEMENTS_PER_PANEL: usize = 4;

/// Panels for each group of elements: pressures, slip, μ, torque.
pub(super) const PANELS_PER_ELEMENT_GROUP: usize = 4;

/// At most this many panels go into one generic figure; a model with more
/// gets three figures: `<stem>`, `<stem>-elements`, `<stem>-gearsets`.
pub(super) const PANELS_PER_FIGURE: usize = 8;

/// The element panels: for each group of at most [`ELEMENTS_PER_PANEL`]
/// elements, commanded and actual pressures, slip, friction coefficient and
/// friction torque.
pub(super) fn element_panels(src: &Source<'_>) -> Result<Vec<Panel>, String> {
    let l = src.layout();
    let mut panels = Vec::new();
    for group in l.elements.chunks(ELEMENTS_PER_PANEL) {
        let refs: Vec<&ElementColumns> = group.iter().collect();
        let names = group
            .iter()
            .map(|e| e.name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        let mut pressures = Vec::new();
        let (mut slips, mut mus, mut torques) = (Vec::new(), Vec::new(), Vec::new());
        for (i, el) in group.iter().enumerate() {
            // The slip shown is ω_from − ω_to: a layout whose sides are
            // broken describes it wrongly.
            src.sides(el)?;
            let label = element_label(el);
            let mut command = src.curve_of(
                &format!("{} commanded", el.name),
                src.element(el, "commanded pressure", el.command, Quantity::Pressure)?,
            );
            command.color = Some(i);
            command.faint = true;
            pressures.push(command);
            let mut actual = src.curve_of(
                &el.name,
                src.element(el, "pressure", el.pressure, Quantity::Pressure)?,
            );
            actual.color = Some(i);
            pressures.push(actual);
            slips.push(src.curve_of(&label, src.element(el, "slip", el.slip, Quantity::Speed)?));
            mus.push(src.curve_of(
                &label,
                src.element(
                    el,
                    "friction coefficient",
                    el.friction_coefficient,
                    Quantity::Plain,
                )?,
            ));
            torques.push(src.curve_of(
                &label,
                src.element(el, "friction torque", el.torque, Quantity::Plain)?,
            ));
        }
        panels.push(panel(
            &format!("Pressures of {names} (pale: commanded)"),
            PRESSURE,
            pressures,
        ));
        panels.push(panel(
            &format!("Slip of {names}"),
            &element_axis(SLIP, &refs),
            slips,
        ));
        panels.push(panel(
            &format!("Friction coefficients of {names}"),
            &element_axis(MU, &refs),
            mus,
        ));
        panels.push(panel(
            &format!("Friction torques of {names}"),
            &element_axis(TORQUE, &refs),
            torques,
        ));
    }
    Ok(panels)
}

/// The first panels of the generic figure set: input and output speeds,
/// gear (if the run has gear information: a `gear` column that is not all
/// NaN, or `gear` events), and vehicle velocity only if the load is a
/// vehicle.
pub(super) fn main_panels(src: &Source<'_>) -> Result<Vec<Panel>, String> {
    let mut main = vec![speeds_panel(src)?];
    main.extend(gear_panel(src)?);
    if let Some(v) = src.vehicle_curve()? {
        main.push(panel("Vehicle velocity", VELOCITY, vec![v]));
    }
    Ok(main)
}

/// The panels of the generic figure set, by the figure they go to when it
/// is split.
pub(super) struct GenericParts {
    pub main: Vec<Panel>,
    pub elements: Vec<Panel>,
    pub gear_sets: Vec<Panel>,
}

/// Any scenario on any model: [`main_panels`], [`element_panels`],
/// [`gear_set_panels`] in one figure, or (`split`) in three: `<stem>`,
/// `<stem>-elements`, `<stem>-gearsets` (a part without panels gets no
/// figure).
pub(super) fn generic(
    src: &Source<'_>,
    stem: &str,
    parts: GenericParts,
    split: bool,
) -> Vec<Figure> {
    let model = &src.results.model;
    let scenario = &src.results.scenario;
    let title = |what: &str| format!("Scenario {scenario}{what} — {model}");
    if !split {
        let mut panels = parts.main;
        panels.extend(parts.elements);
        panels.extend(parts.gear_sets);
        let cols = if panels.len() > 3 { 2 } else { 1 };
        return vec![Figure::new(stem, title(""), src, cols, 500, panels)];
    }
    let mut figures = vec![Figure::new(stem, title(""), src, 1, 500, parts.main)];
    for (suffix, what, panels) in [
        ("-elements", ": shift elements", parts.elements),
        ("-gearsets", ": gear sets", parts.gear_sets),
    ] {
        if !panels.is_empty() {
            figures.push(Figure::new(
                &format!("{stem}{suffix}"),
                title(what),
                src,
                2,
                500,
                panels,
            ));
        }
    }
    figures
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_run_past_z() {
        assert_eq!(letter(0), "a");
        assert_eq!(letter(25), "z");
        assert_eq!(letter(26), "aa");
        assert_eq!(letter(27), "ab");
    }

    #[test]
    fn ordinals() {
        assert_eq!(ordinal("1"), "1st gear");
        assert_eq!(ordinal("2"), "2nd gear");
        assert_eq!(ordinal("3"), "3rd gear");
        assert_eq!(ordinal("4"), "4th gear");
        assert_eq!(ordinal("11"), "11th gear");
        assert_eq!(ordinal("R"), "reverse");
    }

    /// Results of one gear set whose carrier is on the output member and
    /// whose sun and ring are on two members turning at exactly the output
    /// speed all run long (`twin`) and at another (`other`): only the
    /// layout can tell the ports on `twin` from those on the output.
    fn one_set() -> Results {
        use crate::sim::{Column, Layout, RunStats};
        let t: Vec<f64> = (0..50).map(|k| 0.01 * k as f64).collect();
        let out: Vec<f64> = t.iter().map(|t| 100.0 + 50.0 * t).collect();
        let other: Vec<f64> = t.iter().map(|t| 300.0 - 20.0 * t).collect();
        let torque = |a: f64| t.iter().map(|t| a * (1.0 + t)).collect::<Vec<f64>>();
        let (ta, tb, tc) = (torque(40.0), torque(-130.0), torque(90.0));
        let power = |tq: &[f64], w: &[f64]| tq.iter().zip(w).map(|(a, b)| a * b).collect();
        let names = [
            "t", "w_out", "w_other", "w_twin", "Ta", "Tb", "Tc", "Pa", "Pb", "Pc",
        ];
        let units = [
            "s", "rad/s", "rad/s", "rad/s", "N·m", "N·m", "N·m", "W", "W", "W",
        ];
        Results {
            scenario: "s".into(),
            model: "m".into(),
            columns: names
                .iter()
                .zip(units)
                .map(|(n, u)| Column {
                    name: n.to_string(),
                    unit: u.into(),
                })
                .collect(),
            data: vec![
                t.clone(),
                out.clone(),
                other.clone(),
                out.clone(),
                ta.clone(),
                tb.clone(),
                tc.clone(),
                power(&ta, &out),
                power(&tb, &out),
                power(&tc, &other),
            ],
            events: Vec::new(),
            stats: RunStats::default(),
            layout: Layout {
                output_speed: 1,
                output_member: "out".into(),
                member_speeds: vec![("out".into(), 1), ("other".into(), 2), ("twin".into(), 3)],
                gear_sets: vec![GearSetColumns {
                    name: "S".into(),
                    powers: [7, 8, 9],
                    torques: [4, 5, 6],
                    members: [("twin".into(), 3), ("out".into(), 1), ("other".into(), 2)],
                }],
                ..Layout::default()
            },
        }
    }

    #[test]
    fn output_power_is_that_of_the_ports_the_layout_puts_on_the_output_member() {
        let r = one_set();
        let src = Source::new(&r).unwrap();
        let p = output_power(&src).unwrap().expect("a port on the output");
        // The carrier's power alone: the sun on `twin` turns at the output
        // speed too (P = T·ω_out holds for it) but is not on the output.
        for (k, p) in p.iter().enumerate() {
            let expected = -130.0 * (1.0 + r.data[0][k]) * r.data[1][k] * 1e-3;
            assert!(
                (p - expected).abs() <= 1e-9 * expected.abs(),
                "{p} vs {expected}"
            );
        }
        let panels = gear_set_panels(&src).unwrap();
        let labels: Vec<&str> = panels[0].curves.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["sun (twin)", "carrier (out)", "ring (other)"]);
    }

    #[test]
    fn without_an_output_member_name_the_ports_on_the_output_speed_column_count() {
        let mut r = one_set();
        r.layout.output_member.clear();
        let src = Source::new(&r).unwrap();
        let p = output_power(&src).unwrap().expect("a port on the output");
        let expected = -130.0 * r.data[1][0] * 1e-3;
        assert!((p[0] - expected).abs() <= 1e-9 * expected.abs());
        // No port on the output member: no output power.
        let mut r = one_set();
        r.layout.gear_sets[0].members[1] = ("other".into(), 2);
        let src = Source::new(&r).unwrap();
        assert!(output_power(&src).unwrap().is_none());
    }

    #[test]
    fn a_port_member_at_a_column_of_another_kind_is_an_error() {
        let mut r = one_set();
        r.layout.gear_sets[0].members[2].1 = 5;
        let src = Source::new(&r).unwrap();
        let err = output_power(&src).unwrap_err();
        assert!(
            err.contains("the speed of the ring of gear set S (other)"),
            "{err}"
        );
        assert!(err.contains("`Tb`"), "{err}");
        assert!(err.contains("expected a speed"), "{err}");
        assert_eq!(gear_set_panels(&src).err(), Some(err));
    }

    #[test]
    fn units_of_the_wrong_kind_are_refused() {
        assert_eq!(Quantity::Speed.factor("rpm"), Some(1.0));
        assert!(Quantity::Speed.factor("Pa").is_none());
        assert!(Quantity::Pressure.factor("rad/s").is_none());
        assert_eq!(Quantity::Plain.factor("N·m"), Some(1.0));
    }
}
