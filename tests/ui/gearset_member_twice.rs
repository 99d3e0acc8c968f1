use orrery::transmission;

transmission! {
    /// A gear set with the same member on two ports.
    pub model GearsetMemberTwice;

    input member inp { inertia: 0.1 }
    output member out { inertia: 0.2 }
    member r { inertia: 0.05 }

    // mistake: `inp` is both the sun and the ring
    gearset EG1: simple { sun: inp, carrier: out, ring: inp, teeth: 30 / 90 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }

    gears { 1: B1 }
    load drag on r { viscous: 1.0 }
}

fn main() {}
