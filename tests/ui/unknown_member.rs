use orrery::transmission;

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

fn main() {}
