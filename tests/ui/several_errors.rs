use orrery::transmission;

transmission! {
    /// Six mistakes in six items, all reported at once.
    pub model SeveralErrors;

    input member inp { inertia: 0.1 }
    // mistake 1: negative inertia
    output member out { inertia: -0.2 }
    member r { inertia: 0.05 }
    // mistake 2: connected to nothing
    member spare { inertia: 0.01 }

    // mistake 3: unknown member `rr`
    gearset EG1: simple { sun: inp, carrier: out, ring: rr, teeth: 30 / 90 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }
    // mistake 4: both ends on `r`
    clutch C1 from r to r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }
    // mistake 5: duplicate name `B1`
    brake B1 on inp { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }

    // mistake 6: unknown shift element `B3`
    gears { 1: B1, 2: B3 }
}

fn main() {}
