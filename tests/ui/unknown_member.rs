use orrery::runtime::{Model, System};
use orrery::transmission;
// The generated module, imported before the macro defines it.
use unknown_member::{Params, UnknownMember};

transmission! {
    /// The ring names a member that is not declared.
    pub model UnknownMember;

    input member inp { inertia: 0.1 }
    output member out { inertia: 0.2 }
    member r { inertia: 0.05 }

    // mistake: `b7` is not a member
    gearset EG1: simple { sun: inp, carrier: out, ring: b7, teeth: 30 / 90 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }

    gears { 1: B1 }
}

// Code using the generated module, from another module and through a glob
// import: with the declaration's one mistake it must add no errors.
mod simulation {
    use super::unknown_member::*;

    pub fn state_count() -> usize {
        N + STATE_NAMES.len() + state::omega_inp
    }

    pub fn defaults() -> Params {
        Params::default()
    }

    pub fn model() -> UnknownMember<[f64; M]> {
        UnknownMember::new([0.0; M])
    }
}

fn params_of(model: &UnknownMember<[f64; unknown_member::M]>) -> &Params {
    model.params()
}

fn main() {
    let mut model = simulation::model();
    model.set_params(simulation::defaults());
    let x = [0.0; unknown_member::N];
    let mut dx = [0.0; unknown_member::N];
    model.rhs(0.0, &x, &mut dx);
    let _ = dx[unknown_member::state::omega_inp] + params_of(&model).J_inp;
    let _ = Model::description(&model).name.len() + simulation::state_count();
}
