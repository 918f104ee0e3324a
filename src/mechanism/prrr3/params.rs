//! The 3-(P)RRR's parameter table (docs/model.md section 1) and the offsets
//! by which its model reads the flat parameter array.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::mechanism::{Domain, ParamDef};

// Offsets of the parameter groups in the flat array (TABLE order).
pub(super) const L1: usize = 0;
pub(super) const L2: usize = 3;
pub(super) const M1: usize = 6;
pub(super) const M2: usize = 9;
pub(super) const A1: usize = 12;
pub(super) const A2: usize = 15;
pub(super) const R: usize = 18;
pub(super) const BETA: usize = 21;
pub(super) const ELBOW: usize = 24;
pub(super) const MP: usize = 27;
pub(super) const MDELTA: usize = 28;
pub(super) const ALPHA: usize = 29;
pub(super) const G2: usize = 30;
pub(super) const G3: usize = 32;
pub(super) const GP: usize = 34;
pub(super) const K_LINK: usize = 36;
pub(super) const K_PLATFORM: usize = 37;
pub(super) const COUNT: usize = 38;

/// A row of the table as written here, before it becomes owned data.
struct Def {
    name: &'static str,
    nominal: &'static [f64],
    std: &'static [f64],
    unit: &'static str,
    doc: &'static str,
    domain: Domain,
}

const TABLE: &[Def] = &[
    Def {
        name: "l1",
        nominal: &[0.5; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "length L_i1 of each limb's first link",
        domain: Domain::Positive,
    },
    Def {
        name: "l2",
        nominal: &[0.6; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "length L_i2 of each limb's second link",
        domain: Domain::Positive,
    },
    Def {
        name: "m1",
        nominal: &[0.1; 3],
        std: &[0.0; 3],
        unit: "kg",
        doc: "mass m_i1 of each first link",
        domain: Domain::Positive,
    },
    Def {
        name: "m2",
        nominal: &[0.1; 3],
        std: &[0.0; 3],
        unit: "kg",
        doc: "mass m_i2 of each second link",
        domain: Domain::Positive,
    },
    Def {
        name: "a1",
        nominal: &[0.2; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "centre of mass X_Ci1 of each first link, from its base joint",
        domain: Domain::Positive,
    },
    Def {
        name: "a2",
        nominal: &[0.3; 3],
        std: &[0.01; 3],
        unit: "m",
        doc: "centre of mass X_Ci2 of each second link, from the elbow",
        domain: Domain::Positive,
    },
    Def {
        name: "r",
        nominal: &[0.107; 3],
        std: &[0.0; 3],
        unit: "m",
        doc: "distance r_i from the platform centre to pivot P_i",
        domain: Domain::Positive,
    },
    Def {
        name: "beta",
        nominal: &[FRAC_PI_2, 7.0 * PI / 6.0, 11.0 * PI / 6.0],
        std: &[0.0; 3],
        unit: "rad",
        doc: "angle beta_i of pivot P_i on the platform (90, 210, 330 degrees)",
        domain: Domain::Any,
    },
    Def {
        name: "elbow",
        nominal: &[1.0, 1.0, -1.0],
        std: &[0.0; 3],
        unit: "1",
        doc: "working mode: sign s_i of each elbow angle (assumption: +1, +1, -1)",
        domain: Domain::Sign,
    },
    Def { name: "m_p", nominal: &[1.5], std: &[0.05], unit: "kg", doc: "platform mass", domain: Domain::Positive },
    Def { name: "m_delta", nominal: &[1.0], std: &[0.0], unit: "kg", doc: "slider mass", domain: Domain::Positive },
    Def {
        name: "alpha",
        nominal: &[0.0],
        std: &[0.1],
        unit: "rad",
        doc: "direction of the prismatic actuator",
        domain: Domain::Any,
    },
    Def {
        name: "g2",
        nominal: &[0.0, 0.0],
        std: &[0.01; 2],
        unit: "m",
        doc: "base joint G_2 = (X_G2, Y_G2)",
        domain: Domain::Any,
    },
    Def {
        name: "g3",
        nominal: &[0.7, 0.0],
        std: &[0.01; 2],
        unit: "m",
        doc: "base joint G_3 = (X_G3, Y_G3)",
        domain: Domain::Any,
    },
    Def {
        name: "gp",
        nominal: &[0.35, 0.7],
        std: &[0.01; 2],
        unit: "m",
        doc: "origin (X_Gp, Y_Gp) of the prismatic actuator",
        domain: Domain::Any,
    },
    Def {
        name: "k_link",
        nominal: &[1.0 / 12.0],
        std: &[0.0],
        unit: "1",
        doc: "link inertia factor: I = k_link m L^2 (assumption: slender rod, 1/12)",
        domain: Domain::Positive,
    },
    Def {
        name: "k_platform",
        nominal: &[0.5],
        std: &[0.0],
        unit: "1",
        doc: "platform inertia factor: I_p = k_platform m_p r_1^2 (assumption: disk, 1/2)",
        domain: Domain::Positive,
    },
];

/// The table as the [`crate::mechanism::Mechanism`] contract hands it out.
pub(super) fn table() -> Vec<ParamDef> {
    TABLE
        .iter()
        .map(|d| ParamDef {
            name: d.name.into(),
            nominal: d.nominal.to_vec(),
            std: d.std.to_vec(),
            unit: d.unit.into(),
            doc: d.doc.into(),
            domain: d.domain,
        })
        .collect()
}
