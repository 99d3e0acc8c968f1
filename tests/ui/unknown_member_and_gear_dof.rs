use orrery::transmission;

transmission! {
    /// Two independent mistakes: a clutch names a misspelt member, and a gear
    /// that does not involve that clutch leaves two degrees of freedom. Both
    /// are reported; gear `3`, which engages the broken clutch, is not
    /// checked (its count cannot be decided).
    pub model UnknownMemberAndGearDof;

    input member inp { inertia: 0.1 }
    member ring1 { inertia: 0.02 }
    member sun { inertia: 0.01 }
    output member carrier_ring { inertia: 0.05 }
    member carrier2 { inertia: 0.03 }

    gearset PG1: simple { sun: sun, carrier: carrier_ring, ring: ring1, teeth: 30 / 72 }
    gearset PG2: simple { sun: sun, carrier: carrier2, ring: carrier_ring, teeth: 30 / 72 }

    friction f { curve: [0 => 0.12], sigma0: 2000 }
    clutch forward from inp to ring1 { friction: f, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }
    brake low on carrier2 { friction: f, plates: 6, radius: 0.1, piston: 0.01, spring: 1000 }
    // mistake 1: `sunn` is not a member
    clutch direct from inp to sunn { friction: f, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }

    // mistake 2: gear `2` engages only `forward` and leaves two degrees of freedom
    gears { 1: forward low, 2: forward, 3: forward direct }
}

fn main() {}
