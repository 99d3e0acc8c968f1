//! Closing the system: each member's balance J·ω̇ = ΣT (system (2)) from the
//! torque terms the kinds left in the builder, the powers the elements
//! deliver to the members, and the finished [`Equations`].

use super::*;

/// The member balances J·ω̇ = ΣT (system (2)), the element powers, and the
/// finished equations.
pub(super) fn balances_and_powers(
    mut b: Builder,
    topo: &Topology,
    throttle_input: Option<usize>,
) -> Equations {
    let mut balances = Vec::new();
    let terms = std::mem::take(&mut b.terms);
    for (mi, member_terms) in terms.iter().enumerate() {
        let mut sum = Vec::new();
        for &(sign, li) in member_terms {
            let t = b.g.symbol(Symbol::Local(li));
            sum.push(if sign > 0.0 { t } else { b.g.neg(t) });
        }
        let total = b.g.sum(&sum);
        let member = &topo.members[mi];
        let fixed = if member.role == MemberRole::Fixed {
            // The housing supplies whatever torque keeps the member at rest.
            let reaction = b.g.neg(total);
            let local = b.local(
                format!("T_fixed_{}", member.name),
                reaction,
                "N·m",
                format!(
                    "torque the housing exerts on fixed member `{}`",
                    member.name
                ),
                Section::Fixed,
            );
            let li = b.index_of(local);
            b.h.members[mi].fixed = Some(li);
            b.derivatives[mi] = Some(b.g.constant(0.0));
            Some(li)
        } else {
            b.derivatives[mi] = Some(b.g.div(total, b.inertia[mi]));
            None
        };
        balances.push(MemberBalance {
            member: mi,
            terms: member_terms
                .iter()
                .map(|&(sign, local)| BalanceTerm { sign, local })
                .collect(),
            fixed,
        });
    }

    // --- element powers (power each element delivers to a member, T·ω; for
    // shift elements the dissipated power T·ω_slip).
    for (li, member) in b.powered.clone() {
        let name = b.locals[li].name.clone();
        let t = b.g.symbol(Symbol::Local(li));
        let p = b.g.mul(t, b.omega[member]);
        let doc = format!(
            "power of `{name}` delivered to member `{}`",
            topo.members[member].name
        );
        let pl = b.local(format!("P{}", &name[1..]), p, "W", doc, Section::Powers);
        let pi = b.index_of(pl);
        for set in &mut b.h.gear_sets {
            for port in 0..3 {
                if set.torques[port] == li {
                    set.powers[port] = pi;
                }
            }
        }
        for load in b.h.loads.iter_mut().chain(&mut b.h.bearings) {
            if load.torque == li {
                load.power = pi;
            }
        }
        if let Some(engine) = b.h.engine.as_mut().filter(|e| e.torque == li) {
            engine.power = pi;
        }
    }
    let (mut hydraulic, mut freewheel, mut converter) = (0, 0, 0);
    for se in &topo.shift_elements {
        // Each clutch, brake and freewheel absorbs T·ω_slip (a freewheel:
        // T·ω_lock, the same product in its locking frame); a converter
        // loses what its pump takes in and its turbine does not give out.
        let p = match se.actuation {
            Actuation::Hydraulic(_) => {
                let h = &b.h.clutches[hydraulic];
                let (t, s) = (h.torque, h.slip);
                let te = b.g.symbol(Symbol::Local(t));
                let sl = b.g.symbol(Symbol::Local(s));
                b.g.mul(te, sl)
            }
            Actuation::Freewheel(_) => {
                let h = &b.h.freewheels[freewheel];
                let (t, s) = (h.torque, h.slip);
                let te = b.g.symbol(Symbol::Local(t));
                let sl = b.g.symbol(Symbol::Local(s));
                b.g.mul(te, sl)
            }
            Actuation::Converter(_) => {
                let h = b.h.converters[converter];
                let tp = b.g.symbol(Symbol::Local(h.pump_torque));
                let tt = b.g.symbol(Symbol::Local(h.turbine_torque));
                let pin =
                    b.g.mul(tp, b.omega[se.from.expect("a converter has a pump")]);
                let pout = b.g.mul(tt, b.omega[se.to]);
                b.g.sub(pin, pout)
            }
        };
        let doc = match se.actuation {
            Actuation::Converter(_) => format!("power lost in the fluid of `{}`", se.name),
            _ => format!("power dissipated in `{}`", se.name),
        };
        let pl = b.local(format!("P_{}", se.name), p, "W", doc, Section::Powers);
        let pi = b.index_of(pl);
        match se.actuation {
            Actuation::Hydraulic(_) => {
                b.h.clutches[hydraulic].power = pi;
                hydraulic += 1;
            }
            Actuation::Freewheel(_) => {
                b.h.freewheels[freewheel].power = pi;
                freewheel += 1;
            }
            Actuation::Converter(_) => {
                b.h.converters[converter].loss = pi;
                converter += 1;
            }
        }
    }
    debug_assert!(
        b.h.gear_sets
            .iter()
            .all(|s| s.powers.iter().all(|&p| p != usize::MAX)),
        "every gear-set port has its power"
    );

    let derivatives = b
        .derivatives
        .iter()
        .map(|d| d.expect("every state gets a derivative"))
        .collect();
    Equations {
        name: topo.name.clone(),
        graph: b.g,
        states: b.states,
        params: b.params,
        inputs: b.inputs,
        locals: b.locals,
        derivatives,
        balances,
        throttle_input,
        handles: b.h,
    }
}
