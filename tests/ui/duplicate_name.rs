use orrery::transmission;

transmission! {
    /// Two members share a name.
    pub model DuplicateName;

    input member inp { inertia: 0.1 }
    output member out { inertia: 0.2 }
    member r { inertia: 0.05 }
    // mistake: a second `r`
    member r { inertia: 0.06 }

    gearset EG1: simple { sun: inp, carrier: out, ring: r, teeth: 30 / 90 }

    friction f { curve: [0 => 0.1, 1 => 0.12], sigma0: 1000 }
    brake B1 on r { friction: f, plates: 2, radius: 0.1, piston: 0.01, spring: 100 }

    gears { 1: B1 }
}

fn main() {}
