//! The shift matrix's static analyses as records: the ratio table, the
//! static torques and the static efficiency of every gear.
//!
//! Every front end shows the same records: `orrery ratios --json` and
//! `orrery statics --json` print them, and the Python package returns the
//! very same JSON text, so a field added here reaches both and the two can
//! never disagree about what a gear holds. The analyses themselves
//! (kinematics, statics: system (2) with J·ω̇ = 0) live in
//! [`orrery_compiler::analysis`]; this module only names their results.

use orrery_compiler::analysis::{
    FreewheelMode, GearKinematics, MeshFlow, efficiency, freewheel_modes, kinematics, ratio_table,
    statics,
};
use orrery_compiler::topology::{GearData, Topology};
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

/// A JSON object whose keys keep the order given (serde_json's own map
/// sorts them; a table's columns should follow the declaration).
#[derive(Clone, Debug, PartialEq)]
pub struct OrderedMap<V>(pub Vec<(String, V)>);

impl<V> OrderedMap<V> {
    /// Whether the map has no entries.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl<V: Serialize> Serialize for OrderedMap<V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// One row of the ratio table: a gear of the shift matrix, or a
/// combination of shift elements that leaves one degree of freedom.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatioRow {
    /// The gear's name (or the combination's elements, joined).
    pub name: String,
    /// The engaged shift elements.
    pub elements: Vec<String>,
    /// Input over output speed; `None` where it is undefined (output held,
    /// more than one degree of freedom).
    pub ratio: Option<f64>,
    /// Degrees of freedom left with these elements engaged.
    pub dof: usize,
    /// Engaged elements that carry no torque in this gear.
    pub idle: Vec<String>,
    /// What every freewheel does in this gear (empty without freewheels).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub freewheels: Vec<FreewheelNote>,
}

/// What one freewheel does in one gear ([`FreewheelMode`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FreewheelNote {
    /// The freewheel's name.
    pub name: String,
    /// `carries`, `overruns in drive`, `idle`, `overruns`, `would lock`,
    /// `still` or `undecided`.
    pub mode: &'static str,
    /// Its torque per unit input torque (`carries`, `overruns in drive`) or
    /// its slip in the locking frame per unit input speed (`overruns`,
    /// `would lock`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The same as one phrase, for tables.
    pub text: String,
}

/// The freewheel notes of the gear engaging `engaged`.
pub fn freewheel_notes(topo: &Topology, engaged: &[usize]) -> Vec<FreewheelNote> {
    freewheel_modes(topo, engaged)
        .into_iter()
        .map(|(i, mode)| {
            let (label, value) = match mode {
                FreewheelMode::Carries(t) => ("carries", Some(t)),
                FreewheelMode::OverrunsInDrive(t) => ("overruns in drive", Some(t)),
                FreewheelMode::Idle => ("idle", None),
                FreewheelMode::Overruns(w) => ("overruns", Some(w)),
                FreewheelMode::WouldLock(w) => ("would lock", Some(w)),
                FreewheelMode::Still => ("still", None),
                FreewheelMode::Undecided => ("undecided", None),
            };
            FreewheelNote {
                name: topo.shift_elements[i].name.clone(),
                mode: label,
                value,
                text: mode.describe(),
            }
        })
        .collect()
}

/// The ratio table as `orrery ratios --json` prints it: `{"gears": [...]}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RatioTable {
    /// One row per gear (or combination).
    pub gears: Vec<RatioRow>,
}

impl RatioTable {
    /// The table of the shift matrix, or of every single-DOF combination of
    /// shift elements when `all_combinations`.
    pub fn of(topo: &Topology, all_combinations: bool) -> RatioTable {
        let gears = ratio_table(topo, all_combinations)
            .into_iter()
            .map(|g| {
                let engaged: Vec<usize> = (g.elements.iter())
                    .filter_map(|n| topo.shift_element(n))
                    .collect();
                RatioRow {
                    freewheels: freewheel_notes(topo, &engaged),
                    name: g.name,
                    elements: g.elements,
                    ratio: g.ratio.filter(|r| r.is_finite()),
                    dof: g.dof,
                    idle: g.idle,
                }
            })
            .collect();
        RatioTable { gears }
    }
}

/// The torques one gear set exerts on its sun, carrier and ring members
/// (T_a, T_b, T_c of system (2)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SetTorques {
    /// On the sun, T_a.
    pub sun: f64,
    /// On the carrier, T_b.
    pub carrier: f64,
    /// On the ring, T_c.
    pub ring: f64,
}

/// The static torques of one gear per unit input torque.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GearStatics {
    /// The gear's name.
    pub name: String,
    /// The engaged shift elements.
    pub engaged: Vec<String>,
    /// Input over output speed, where defined.
    pub ratio: Option<f64>,
    /// Degrees of freedom left in this gear.
    pub dof: usize,
    /// Engaged elements that carry no torque.
    pub idle: Vec<String>,
    /// Torque of every engaged shift element (+T on its `to` member).
    pub elements: OrderedMap<f64>,
    /// Torques each gear set exerts on its members.
    pub gearsets: OrderedMap<SetTorques>,
    /// Torque the housing exerts on every fixed member (empty when the
    /// model has none, so such models print as before).
    #[serde(skip_serializing_if = "OrderedMap::is_empty")]
    pub fixed: OrderedMap<f64>,
    /// Load torque at the output (the ratio, without losses).
    pub output: Option<f64>,
    /// Why there is no equilibrium, when there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// What every freewheel does in this gear (empty without freewheels).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub freewheels: Vec<FreewheelNote>,
}

/// The statics as `orrery statics --json` prints them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StaticsTable {
    /// The unit of every torque.
    pub unit: &'static str,
    /// One entry per gear of the shift matrix.
    pub gears: Vec<GearStatics>,
}

impl StaticsTable {
    /// The statics of every gear of the shift matrix (lossless; unit torque
    /// on the input, the load on the output).
    pub fn of(topo: &Topology) -> StaticsTable {
        let gears = topo
            .gears
            .iter()
            .map(|gear| gear_statics(topo, &gear.name, &gear.elements));
        StaticsTable {
            unit: "N·m per N·m of input torque",
            gears: gears.collect(),
        }
    }
}

/// One gear set's part in a gear's efficiency.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SetEfficiency {
    /// Its basic efficiency η0 (`None`: declared lossless).
    pub eta0: Option<f64>,
    /// `lossless`, `idle`, `sun drives` or `sun driven` (in the carrier's
    /// frame).
    pub flow: &'static str,
    /// Power through its sun–ring train in the carrier's frame, per unit
    /// input power.
    pub through: f64,
    /// Power it loses, per unit input power.
    pub loss: f64,
}

/// The static efficiency of one gear.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GearEfficiencyRow {
    /// The gear's name.
    pub name: String,
    /// The engaged shift elements.
    pub engaged: Vec<String>,
    /// Input over output speed.
    pub ratio: Option<f64>,
    /// Output over input power.
    pub efficiency: Option<f64>,
    /// Output torque per unit input torque, with the losses.
    pub output: Option<f64>,
    /// Every gear set's flow and loss.
    pub sets: OrderedMap<SetEfficiency>,
    /// Why there is no efficiency, when there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The efficiencies as `orrery efficiency --json` prints them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EfficiencyTable {
    /// What the figures are.
    pub basis: &'static str,
    /// One entry per gear.
    pub gears: Vec<GearEfficiencyRow>,
}

impl EfficiencyTable {
    /// The efficiency of every gear of the shift matrix (or of `only`).
    pub fn of<'a>(
        topo: &Topology,
        gears: impl IntoIterator<Item = &'a GearData>,
    ) -> EfficiencyTable {
        let gears = gears
            .into_iter()
            .map(|g| gear_efficiency(topo, &g.name, &g.elements))
            .collect();
        EfficiencyTable {
            basis: "statics with each gear set's basic efficiency eta0 in the direction of its power flow; powers per unit input power",
            gears,
        }
    }
}

fn gear_efficiency(topo: &Topology, name: &str, engaged: &[usize]) -> GearEfficiencyRow {
    let eff = efficiency(topo, engaged);
    let note = eff
        .is_none()
        .then(|| no_equilibrium(&kinematics(topo, engaged)));
    let sets = eff.as_ref().map_or_else(Vec::new, |e| {
        topo.gearsets
            .iter()
            .enumerate()
            .map(|(g, set)| {
                let flow = match e.flows[g] {
                    MeshFlow::Lossless => "lossless",
                    MeshFlow::Idle => "idle",
                    MeshFlow::SunDrives => "sun drives",
                    MeshFlow::SunDriven => "sun driven",
                };
                let row = SetEfficiency {
                    eta0: set.losses.map(|l| l.efficiency),
                    flow,
                    through: e.relative_power[g].abs(),
                    loss: e.losses[g],
                };
                (set.name.clone(), row)
            })
            .collect()
    });
    GearEfficiencyRow {
        name: name.to_string(),
        engaged: element_names(topo, engaged),
        ratio: eff.as_ref().map(|e| e.ratio),
        efficiency: eff.as_ref().map(|e| e.efficiency),
        output: eff.as_ref().map(|e| e.output_torque),
        sets: OrderedMap(sets),
        note,
    }
}

/// Names of shift elements by index.
pub fn element_names(topo: &Topology, elements: &[usize]) -> Vec<String> {
    elements
        .iter()
        .filter_map(|&e| topo.shift_elements.get(e))
        .map(|s| s.name.clone())
        .collect()
}

/// Why a gear has no statics (and so no efficiency).
fn no_equilibrium(kin: &GearKinematics) -> String {
    if kin.dof != 1 {
        format!("{} degrees of freedom (expected 1)", kin.dof)
    } else {
        "no unique static equilibrium (input or output held)".to_string()
    }
}

/// The error of a per-gear analysis on a model without a shift matrix
/// (`orrery statics`/`efficiency` and their Python methods); `origin` names
/// the file or built-in model.
pub fn require_shift_matrix(origin: &str, topo: &Topology) -> Result<(), String> {
    if topo.gears.is_empty() {
        Err(format!(
            "{origin}: model `{}` has no shift matrix (`gears {{ … }}`)",
            topo.name
        ))
    } else {
        Ok(())
    }
}

/// The statics of one combination of engaged elements.
fn gear_statics(topo: &Topology, name: &str, engaged: &[usize]) -> GearStatics {
    let kin = kinematics(topo, engaged);
    let st = statics(topo, engaged);
    let note = st.is_none().then(|| no_equilibrium(&kin));
    let fixed = st.as_ref().map_or_else(Vec::new, |st| {
        st.fixed_torques
            .iter()
            .map(|&(m, t)| (topo.members[m].name.clone(), t))
            .collect()
    });
    let (elements, gearsets, output) = match &st {
        Some(st) => (
            st.shift_torques
                .iter()
                .filter_map(|&(e, t)| topo.shift_elements.get(e).map(|s| (s.name.clone(), t)))
                .collect(),
            topo.gearsets
                .iter()
                .zip(&st.gearset_torques)
                .map(|(set, t)| {
                    let torques = SetTorques {
                        sun: t[0],
                        carrier: t[1],
                        ring: t[2],
                    };
                    (set.name.clone(), torques)
                })
                .collect(),
            Some(st.output_torque),
        ),
        None => (Vec::new(), Vec::new(), None),
    };
    GearStatics {
        name: name.to_string(),
        engaged: element_names(topo, engaged),
        ratio: kin.ratio.filter(|r| r.is_finite()),
        dof: kin.dof,
        idle: element_names(topo, &kin.idle),
        elements: OrderedMap(elements),
        gearsets: OrderedMap(gearsets),
        fixed: OrderedMap(fixed),
        output,
        note,
        freewheels: freewheel_notes(topo, engaged),
    }
}
