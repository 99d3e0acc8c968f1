use orrery::transmission;

transmission! {
    /// Out-of-range values of the opt-in elements: meshing losses, the
    /// thermal model, a freewheel and a torque converter, all reported at
    /// once.
    pub model NewElementValues;

    input member inp { inertia: 0.1 }
    output member out { inertia: 0.2 }
    member r { inertia: 0.05 }

    // mistake: an efficiency above 1
    gearset EG1: simple { sun: inp, carrier: out, ring: r, teeth: 30 / 90, efficiency: 1.2 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    // mistake: a negative heat capacity
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100, heat_capacity: -40 }
    // mistakes: a drag above the capacity, an unknown locking direction
    freewheel F1 on r { capacity: 300, drag: 400, locks: sideways }
    // mistake: speed ratios that go back
    torque_converter TC from inp to out {
        torque_factor: [0 => 4e-3, 0.8 => 3e-3, 0.5 => 2e-3, 1 => 0],
        torque_ratio: [0 => 2.0, 1 => 1.0],
    }

    gears { 1: B1, 2: F1 }
}

fn main() {}
