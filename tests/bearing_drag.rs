//! Bearing drag per member (issue 10, element 4's option): `bearing: d` on a
//! member is a viscous torque −d·ω to the housing.
//!
//! Closed form: a member spinning down on its bearings alone (its clutch to
//! the rest open, no throttle) follows ω(t) = ω0·exp(−d·t/J); the energy
//! audit books the work in its loads channel and closes; the listing shows
//! the term in the member's balance; a negative drag is an error.

use orrery::sim::{Scenario, energy_audit, simulate};

const J: f64 = 0.05;
const D: f64 = 0.01;
const W0: f64 = 300.0;

fn source(bearing: &str) -> String {
    format!(
        "pub model Bearings;\n\
         input member inp {{ inertia: {J}, bearing: {bearing} }}\n\
         output member out {{ inertia: 0.2 }}\n\
         friction wet {{ curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }}\n\
         clutch C from inp to out {{ friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }}\n\
         engine on inp {{ torque: [0 => 100, 6000 => 100] }}\n"
    )
}

#[test]
fn a_member_spins_down_on_its_bearings_exponentially() {
    let m = orrery::compiler::compile_str(&source(&D.to_string()))
        .unwrap_or_else(|e| panic!("{e}"))
        .audited()
        .model();
    let rpm = W0 * 30.0 / std::f64::consts::PI;
    let toml = format!(
        "name = \"spin-down\"\nduration = 5.0\nsample_interval = 0.01\n\
         throttle = [[0.0, 0.0]]\n[solver]\nrtol = 1e-10\natol = 1e-10\n\
         [initial]\nengaged = []\ninput_rpm = {rpm}\noutput_rpm = 0.0\n"
    );
    let scenario = Scenario::from_toml("spin.toml", &toml).unwrap();
    let r = simulate(&m, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let (t, w) = (r.time(), r.column("omega_inp").unwrap());
    let mut worst = 0.0f64;
    for k in 0..t.len() {
        worst = worst.max((w[k] / (W0 * (-D * t[k] / J).exp()) - 1.0).abs());
    }
    assert!(worst < 1e-6, "largest relative deviation {worst:e}");
    let torque = r.column("T_bearing_inp").unwrap();
    assert!((torque[0] - D * W0).abs() < 1e-9 * D * W0);
    let audit = energy_audit(&m, &r).expect("an audit model");
    let loads = audit
        .dissipated_j
        .iter()
        .find(|d| d.0 == "W_loads")
        .unwrap()
        .1;
    let lost = 0.5 * J * (W0 * W0 - w[w.len() - 1].powi(2));
    assert!(
        (loads / lost - 1.0).abs() < 1e-6,
        "bearings took {loads} J of {lost} J"
    );
    assert!(audit.residual_j.abs() <= 1e-6 * lost, "{audit:?}");
}

#[test]
fn the_bearing_torque_is_in_the_member_balance_and_bad_values_are_errors() {
    let c = orrery::compiler::compile_str(&source("0.02")).unwrap();
    assert!(
        c.listing()
            .contains("J_inp · ω̇_inp = T_inp − T_C − T_bearing_inp"),
        "{}",
        c.listing()
    );
    let errors = orrery::compiler::compile_str(&source("-0.02"))
        .err()
        .expect("an error")
        .to_string();
    assert!(
        errors.contains("bearing of member `inp` must not be negative (got -0.02)"),
        "{errors}"
    );
}
