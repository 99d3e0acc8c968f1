//! The models the compiler's unit tests run over: every shipped model and
//! fixture, and a rig with the kinds they lack.

use crate::ast;
use crate::topology::Topology;

/// Every shipped model and fixture, and [`RIG`].
pub(crate) const ALL: [(&str, &str); 6] = [
    ("nine_speed", include_str!("../../models/nine_speed.gear")),
    ("simpson", include_str!("../../models/simpson.gear")),
    (
        "lepelletier",
        include_str!("../../tests/fixtures/lepelletier.gear"),
    ),
    (
        "simpson_freewheel",
        include_str!("../../tests/fixtures/simpson_freewheel.gear"),
    ),
    (
        "ten_speed",
        include_str!("../../tests/fixtures/ten_speed.gear"),
    ),
    ("rig", RIG),
];

/// A rig with the kinds the shipped models lack: a converter, a load, a
/// bearing, a fixed member.
pub(crate) const RIG: &str = "\
model Rig;
input member pump { inertia: 0.2 }
output member turbine { inertia: 0.1, bearing: 0.01 }
fixed member case;
member r { inertia: 0.05 }
gearset G: simple { sun: turbine, carrier: r, ring: case, teeth: 30 / 90 }
torque_converter TC from pump to turbine {
    torque_factor: [0 => 4.0e-3, 0.9 => 2.0e-3, 1 => 0],
    torque_ratio: [0 => 2.0, 0.9 => 1.0, 1 => 1.0],
}
friction wet { curve: [0 => 0.10, 20 => 0.125], sigma0: 3000 }
clutch LU from pump to turbine { friction: wet, plates: 4, radius: 0.1, piston: 0.01, spring: 500 }
engine on pump { torque: [0 => 200, 6000 => 200] }
load drag on r { viscous: 1.0 }
gears { 1: LU }
";

/// `src` parsed and checked; panics naming the model on any error.
pub(crate) fn resolve(name: &str, src: &str) -> (ast::Model, Topology) {
    let model = crate::parse::parse_str(src).unwrap_or_else(|e| panic!("{name}: {e}"));
    let topo = crate::check::check(&model).unwrap_or_else(|e| panic!("{name}: {e}"));
    (model, topo)
}
