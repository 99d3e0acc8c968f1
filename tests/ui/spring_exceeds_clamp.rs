use orrery::transmission;

transmission! {
    /// A return spring stronger than the piston at full pressure.
    pub model SpringExceedsClamp;

    input member inp { inertia: 0.1 }
    output member out { inertia: 0.2 }
    member r { inertia: 0.05 }

    gearset EG1: simple { sun: inp, carrier: out, ring: r, teeth: 30 / 90 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    // mistake: 20 bar x 0.01 m^2 = 20 kN < 30 kN
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 30000 }

    gears { 1: B1 }
}

fn main() {}
