//! The study file: what a user asks for, exactly as written.
//!
//! A [`Study`] is the TOML document (and, field for field, the protobuf
//! message the server accepts). Every field is optional so that the same
//! type can say "not given, use the default"; [`crate::validate`] turns it
//! into a resolved, checked [`crate::Plan`], and [`crate::Plan::study`] gives
//! back the study with every default filled in (what `summary.json` records).
//! Keeping the raw and the resolved forms apart means defaults live in one
//! place (the plan) and the wire format never has to invent sentinel values.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A whole study, as read from a TOML file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Free label for the study; shown in listings. Default: empty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Monte Carlo samples per uncertain series. Default 100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Master seed; sample `j` of model `m` draws from the stream keyed by
    /// `(seed, j, m)`. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Steps of statistics handed out together (streaming granularity only;
    /// it never changes a number). Default 50.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_steps: Option<u64>,
    /// Samples per shard when servers that share one database split the
    /// study (never changes a number). Default 1,000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard_samples: Option<u64>,
    /// The metrics to report, by name (`rmuq model` lists a robot's), in
    /// any order: they are reported in the mechanism's order. Default: all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "MechanismSpec::is_empty")]
    pub mechanism: MechanismSpec,
    #[serde(default, skip_serializing_if = "TaskSpec::is_empty")]
    pub task: TaskSpec,
    #[serde(default, skip_serializing_if = "UncertaintySpec::is_empty")]
    pub uncertainty: UncertaintySpec,
    /// Run until precise: `samples` is then the pilot, and each uncertain
    /// series adds samples until its statistics reach the target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<PrecisionSpec>,
}

/// A precision target instead of a fixed sample count (docs/study.md, `[precision]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrecisionSpec {
    /// The metric(s) whose statistics must be precise. Default `"e_x"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metric: Option<Names>,
    /// `"mean"` (default), `"std"`, `"p05"`, `"p50"`, `"p95"`, or several.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub statistic: Option<Names>,
    /// Confidence-interval half-width to reach, in the metric's unit, > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absolute: Option<f64>,
    /// Half-width relative to |estimate|, > 0; the larger of the two bounds
    /// counts, so it needs `absolute` as its floor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative: Option<f64>,
    /// Probability that the final intervals hold the truth. Default 0.95.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    /// The time range `[from, to]` (s) whose steps must reach the target,
    /// or one time. Default: every step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t: Option<Numbers>,
    /// Samples added at a time. Default 100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub block: Option<u64>,
    /// The budget of samples per series; reaching it is reported, not an error. Default 10,000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_samples: Option<u64>,
}

/// One name or several: `metric = "e_x"` or `metric = ["e_x", "e_phi"]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Names {
    One(String),
    Many(Vec<String>),
}

impl Names {
    pub fn names(&self) -> &[String] {
        match self {
            Names::One(name) => std::slice::from_ref(name),
            Names::Many(names) => names,
        }
    }
}

/// Which robot, and any changes to its nominal parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanismSpec {
    /// `"prrr3"` (the paper's 3-(P)RRR, default), `"arm2r"`, or `"urdf"`
    /// (a serial robot read from a URDF file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// URDF robots: the file's path as written, relative to the study file.
    /// Whoever reads the study file reads this file into `urdf_text`; the
    /// path itself is only a label (a server never opens it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// URDF robots: the URDF document itself (what validation parses and
    /// the server receives).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf_text: Option<String>,
    /// URDF robots: the link held fixed in the world. Default: the root link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_link: Option<String>,
    /// URDF robots: the link whose origin is the tool tip. Default: the single leaf.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_link: Option<String>,
    /// URDF robots: gravity in the base frame, m/s². Default (0, 0, -9.81).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Vec<f64>>,
    /// URDF robots: per-joint scale of the input matrix B (gear ratio times
    /// torque constant; a number is broadcast), > 0. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear: Option<Numbers>,
    /// URDF robots: per-joint viscous damping (N m s/rad or N s/m; a number
    /// is broadcast), >= 0, in place of the file's `<dynamics damping>`.
    /// Default: the file's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<Numbers>,
    /// URDF robots: the positions (rad or m) at which moving joints off the
    /// chain (fingers, a head, joints below the tip) are held, by joint
    /// name. Default: 0 clamped into each joint's limits; a mimic joint
    /// follows its leader.
    #[serde(default, deserialize_with = "dotted::deserialize", skip_serializing_if = "BTreeMap::is_empty")]
    pub locked: BTreeMap<String, f64>,
    /// Nominal parameter overrides by name: a number (applied to every
    /// element of the group) or an array of the group's length.
    #[serde(default, deserialize_with = "dotted::deserialize", skip_serializing_if = "BTreeMap::is_empty")]
    pub parameters: BTreeMap<String, Numbers>,
}

/// The closed-loop task: where to go, how fast, with which gains.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Initial independent coordinates z0 (m, m, rad, m for the prrr3; the
    /// joint positions, rad or m, for a URDF robot, which may call it `q0`).
    #[serde(default, alias = "q0", skip_serializing_if = "Option::is_none")]
    pub z0: Option<Vec<f64>>,
    /// Target independent coordinates (`q_end` for a URDF robot).
    #[serde(default, alias = "q_end", skip_serializing_if = "Option::is_none")]
    pub z_end: Option<Vec<f64>>,
    /// Simulated time span, s. Default 6.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
    /// Time step, s. Default 0.005.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// `"quintic"` (default) or `"step"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<String>,
    /// Duration T of the quintic, s. Default 3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Proportional gains, one per coordinate (a number is broadcast). Default 15.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<Numbers>,
    /// Derivative gains. Default 5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<Numbers>,
    /// The control law: `"pd"` (the paper's, the only one for the built-ins),
    /// `"pd_gravity"` (plus the nominal g(q); the default for URDF robots)
    /// or `"computed_torque"` (nominal M, C, g).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
    /// The time integrator: `"semi_implicit_euler"` (the paper's step; the
    /// default for the built-ins) or `"linear_implicit_euler"` (damping and
    /// the PD gains implicit, one linear solve per step; the default for URDF
    /// robots, whose light joints and file damping are stiff).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<String>,
    /// A sample whose rate of any coordinate exceeds this in magnitude
    /// (rad/s or m/s) has diverged and is lost. Default 100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rate: Option<f64>,
    /// Saturation of the commanded torques: `"urdf"` (a URDF robot's
    /// `<limit effort>`, divided by the joint's gear), or the largest |τ|
    /// per coordinate (N m or N; a number is broadcast), > 0. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<TorqueLimit>,
}

/// A torque limit as a study gives it: a name (`"urdf"`) or numbers.
#[derive(Clone, Debug, PartialEq)]
pub enum TorqueLimit {
    /// A source of limits, by name; validation knows `"urdf"`.
    Named(String),
    Values(Numbers),
}

impl Serialize for TorqueLimit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            TorqueLimit::Named(name) => s.serialize_str(name),
            TorqueLimit::Values(numbers) => numbers.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for TorqueLimit {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TorqueLimit;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"urdf\", a number or an array of numbers")
            }
            fn visit_str<E: de::Error>(self, name: &str) -> Result<TorqueLimit, E> {
                Ok(TorqueLimit::Named(name.into()))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<TorqueLimit, E> {
                NumbersVisitor.visit_f64(x).map(TorqueLimit::Values)
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<TorqueLimit, E> {
                NumbersVisitor.visit_i64(x).map(TorqueLimit::Values)
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<TorqueLimit, E> {
                NumbersVisitor.visit_u64(x).map(TorqueLimit::Values)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<TorqueLimit, A::Error> {
                NumbersVisitor.visit_seq(seq).map(TorqueLimit::Values)
            }
        }
        d.deserialize_any(V)
    }
}

/// Which uncertainty model(s) to run, and their settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// `"nominal"` (default), `"parametric"`, `"random_matrix"` or `"compare"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    #[serde(default, skip_serializing_if = "ParametricSpec::is_empty")]
    pub parametric: ParametricSpec,
    #[serde(default, skip_serializing_if = "RandomMatrixSpec::is_empty")]
    pub random_matrix: RandomMatrixSpec,
    #[serde(default, skip_serializing_if = "CalibrationSpec::is_empty")]
    pub calibration: CalibrationSpec,
}

/// The random-variable model: Gaussian perturbations of physical parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParametricSpec {
    /// `"every_step"` (default, the paper's scheme) or `"once_per_sample"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resample: Option<String>,
    /// Redraws allowed per sample and step before the sample is lost. Default 1000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_redraws: Option<u64>,
    /// Standard-deviation overrides by parameter name (same form as the
    /// nominal overrides).
    #[serde(default, deserialize_with = "dotted::deserialize", skip_serializing_if = "BTreeMap::is_empty")]
    pub std: BTreeMap<String, Numbers>,
    /// URDF robots: the dispersions the table's deviations are built from.
    /// `mass` and `inertia` are relative (1), `com` and `origin` absolute
    /// (m); `mass.<link>`, `inertia.<link>`, `com.<link>` and
    /// `origin.<joint>` override them for one body or joint. Defaults 0.05,
    /// 0.05, 0.005 m, 0.001 m.
    #[serde(default, deserialize_with = "dotted::deserialize", skip_serializing_if = "BTreeMap::is_empty")]
    pub dispersion: BTreeMap<String, f64>,
}

/// The random-matrix model: Wishart germs in the factorized system matrices.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomMatrixSpec {
    /// `"optimal"` (default, Adhikari) or `"mean_matched"` (Soize).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ensemble: Option<String>,
    /// `"every_step"` (default, the paper's scheme; `"per_step"` says the
    /// same) draws fresh germs at every step; `"once_per_sample"` holds each
    /// sample's germs for the whole run (a fixed but unknown robot), which
    /// needs constant dispersions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resample: Option<String>,
    /// Dispersion of the mass matrix germ. Default `"calibrated"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_m: Option<Sigma>,
    /// Dispersion of the Coriolis matrix germ. Default `"calibrated"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_c: Option<Sigma>,
    /// Dispersion of the input matrix germ. Default `"calibrated"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_e: Option<Sigma>,
    /// Dispersion of the gravity germ (URDF robots; the built-ins have no
    /// gravity and allow only 0). Default `"calibrated"` for URDF robots.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_g: Option<Sigma>,
}

/// How calibrated dispersions are estimated along the nominal trajectory.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    /// Parameter draws per step. Default 500.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Calibrated values above this are clamped (and counted). Default 0.9.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_max: Option<f64>,
}

macro_rules! all_none {
    ($t:ty { $($opt:ident),* ; $($map:ident),* }) => {
        impl $t {
            /// True when nothing in this section is set.
            pub fn is_empty(&self) -> bool {
                true $(&& self.$opt.is_none())* $(&& self.$map.is_empty())*
            }
        }
    };
}
all_none!(MechanismSpec { kind, urdf, urdf_text, base_link, tip_link, gravity, gear, damping ; locked, parameters });
all_none!(TaskSpec {
    z0, z_end, t_end, dt, trajectory, duration, kp, kd, controller, integrator, max_rate, torque_limit ;
});
all_none!(ParametricSpec { resample, max_redraws ; std, dispersion });
all_none!(RandomMatrixSpec { ensemble, resample, sigma_m, sigma_c, sigma_e, sigma_g ; });
all_none!(CalibrationSpec { samples, sigma_max ; });

impl UncertaintySpec {
    /// True when nothing in this section is set.
    pub fn is_empty(&self) -> bool {
        self.model.is_none()
            && self.parametric.is_empty()
            && self.random_matrix.is_empty()
            && self.calibration.is_empty()
    }
}

impl Study {
    /// Parses a study from TOML text; unknown fields are errors, and the
    /// first one is reported ([`crate::parse::toml_study`] reports them all).
    pub fn from_toml(text: &str) -> Result<Study, toml::de::Error> {
        toml::from_str(text)
    }

    /// The study as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a study always serializes")
    }
}

/// A number, or an array of numbers: `kp = 15` or `kp = [15, 15, 20, 15]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Numbers {
    Scalar(f64),
    List(Vec<f64>),
}

impl Numbers {
    /// The values for a group of `len` elements, or `None` when an array of
    /// another length was given.
    pub fn expand(&self, len: usize) -> Option<Vec<f64>> {
        match self {
            Numbers::Scalar(x) => Some(vec![*x; len]),
            Numbers::List(v) if v.len() == len => Some(v.clone()),
            Numbers::List(_) => None,
        }
    }

    /// Every value given, for finiteness checks.
    pub fn values(&self) -> &[f64] {
        match self {
            Numbers::Scalar(x) => std::slice::from_ref(x),
            Numbers::List(v) => v,
        }
    }
}

impl Serialize for Numbers {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Numbers::Scalar(x) => s.serialize_f64(*x),
            Numbers::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Numbers {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NumbersVisitor)
    }
}

/// What a [`Numbers`] is read from: a number (a TOML integer too) or an
/// array of them; [`TorqueLimit`] reads its numbers with it.
struct NumbersVisitor;

impl<'de> Visitor<'de> for NumbersVisitor {
    type Value = Numbers;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or an array of numbers")
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Numbers, E> {
        Ok(Numbers::Scalar(x))
    }
    fn visit_i64<E: de::Error>(self, x: i64) -> Result<Numbers, E> {
        Ok(Numbers::Scalar(x as f64))
    }
    fn visit_u64<E: de::Error>(self, x: u64) -> Result<Numbers, E> {
        Ok(Numbers::Scalar(x as f64))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Numbers, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = seq.next_element::<Number>()? {
            v.push(x.0);
        }
        Ok(Numbers::List(v))
    }
}

/// A float that also accepts TOML integers (`kp = [15, 15, 15, 15]`).
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Number, E> {
                Ok(Number(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Number, E> {
                Ok(Number(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Number, E> {
                Ok(Number(x as f64))
            }
        }
        d.deserialize_any(V)
    }
}

/// A dispersion schedule for one system matrix.
#[derive(Clone, Debug, PartialEq)]
pub enum Sigma {
    /// The same dispersion at every step: `sigma_m = 0.2`.
    Constant(f64),
    /// Piecewise-linear in time, held constant outside:
    /// `sigma_c = [[0.0, 0.1], [3.0, 0.4]]` (rows of `[t, sigma]`).
    Table(Vec<[f64; 2]>),
    /// Estimated from parameter draws along the nominal trajectory:
    /// `sigma_e = "calibrated"`.
    Calibrated,
}

impl Serialize for Sigma {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Sigma::Constant(x) => s.serialize_f64(*x),
            Sigma::Table(rows) => rows.serialize(s),
            Sigma::Calibrated => s.serialize_str("calibrated"),
        }
    }
}

impl<'de> Deserialize<'de> for Sigma {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Sigma;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, an array of [t, sigma] rows, or \"calibrated\"")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Sigma, E> {
                Ok(Sigma::Constant(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Sigma, E> {
                Ok(Sigma::Constant(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Sigma, E> {
                Ok(Sigma::Constant(x as f64))
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<Sigma, E> {
                if s == "calibrated" {
                    Ok(Sigma::Calibrated)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(s), &self))
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Sigma, A::Error> {
                let mut rows = Vec::new();
                while let Some(row) = seq.next_element::<Vec<Number>>()? {
                    match row.as_slice() {
                        [t, s] => rows.push([t.0, s.0]),
                        _ => {
                            return Err(de::Error::invalid_length(row.len(), &"a [t, sigma] row of two numbers"));
                        }
                    }
                }
                Ok(Sigma::Table(rows))
            }
        }
        d.deserialize_any(V)
    }
}

/// Maps keyed by dotted names: parameters and dispersions of a URDF robot
/// (`mass.upper_arm`, `com.upper_arm.x`).
///
/// TOML reads an unquoted dotted key as nested tables, so
/// `mass.upper_arm = 0.1` arrives as `mass = { upper_arm = 0.1 }`, and a
/// dict from Python may nest the same way. Both mean the quoted key
/// `"mass.upper_arm" = 0.1`: nested tables are joined back into dotted names
/// here, in the reading of the map, so that every format a study comes in
/// gets the same map. Writing is unchanged (one quoted key per entry).
pub mod dotted {
    use std::collections::BTreeMap;
    use std::fmt;

    use serde::de::value::{
        BoolDeserializer, BorrowedStrDeserializer, F64Deserializer, I64Deserializer, SeqAccessDeserializer,
        StringDeserializer, U64Deserializer,
    };
    use serde::de::{self, DeserializeSeed, MapAccess, SeqAccess, Visitor};
    use serde::{Deserialize, Deserializer};

    /// A map whose values are `V`, nested tables flattened into dotted keys.
    pub fn deserialize<'de, D, V>(d: D) -> Result<BTreeMap<String, V>, D::Error>
    where
        D: Deserializer<'de>,
        V: Deserialize<'de>,
    {
        let mut entries = BTreeMap::new();
        d.deserialize_map(Table { prefix: None, entries: &mut entries })?;
        Ok(entries)
    }

    /// The entries of one table, under the dotted `prefix` of its key.
    struct Table<'a, V> {
        prefix: Option<String>,
        entries: &'a mut BTreeMap<String, V>,
    }

    impl<'de, V: Deserialize<'de>> Visitor<'de> for Table<'_, V> {
        type Value = ();

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a table of names")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
            while let Some(key) = map.next_key::<String>()? {
                let key = match &self.prefix {
                    Some(prefix) => format!("{prefix}.{key}"),
                    None => key,
                };
                map.next_value_seed(Entry { key, entries: &mut *self.entries })?;
            }
            Ok(())
        }
    }

    /// The value under one dotted key: a `V`, or a table of more names.
    struct Entry<'a, V> {
        key: String,
        entries: &'a mut BTreeMap<String, V>,
    }

    impl<V> Entry<'_, V> {
        fn insert<E: de::Error>(self, value: V) -> Result<(), E> {
            if self.entries.contains_key(&self.key) {
                // Quoted and unquoted, the same name twice.
                return Err(E::custom(format!("`{}` is given twice", self.key)));
            }
            self.entries.insert(self.key, value);
            Ok(())
        }
    }

    impl<'de, V: Deserialize<'de>> DeserializeSeed<'de> for Entry<'_, V> {
        type Value = ();

        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
            d.deserialize_any(self)
        }
    }

    /// Anything but a table is the value's own to judge, so that its type
    /// errors read as they would without the flattening.
    impl<'de, V: Deserialize<'de>> Visitor<'de> for Entry<'_, V> {
        type Value = ();

        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a value, or a table of dotted names")
        }

        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<(), A::Error> {
            Table { prefix: Some(self.key), entries: self.entries }.visit_map(map)
        }

        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<(), A::Error> {
            let value = V::deserialize(SeqAccessDeserializer::new(seq))?;
            self.insert(value)
        }

        fn visit_f64<E: de::Error>(self, x: f64) -> Result<(), E> {
            self.insert(V::deserialize(F64Deserializer::new(x))?)
        }

        fn visit_i64<E: de::Error>(self, x: i64) -> Result<(), E> {
            self.insert(V::deserialize(I64Deserializer::new(x))?)
        }

        fn visit_u64<E: de::Error>(self, x: u64) -> Result<(), E> {
            self.insert(V::deserialize(U64Deserializer::new(x))?)
        }

        fn visit_bool<E: de::Error>(self, x: bool) -> Result<(), E> {
            self.insert(V::deserialize(BoolDeserializer::new(x))?)
        }

        fn visit_borrowed_str<E: de::Error>(self, s: &'de str) -> Result<(), E> {
            self.insert(V::deserialize(BorrowedStrDeserializer::new(s))?)
        }

        fn visit_str<E: de::Error>(self, s: &str) -> Result<(), E> {
            self.insert(V::deserialize(StringDeserializer::new(s.to_owned()))?)
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[derive(Debug, Deserialize)]
        struct Holder {
            #[serde(deserialize_with = "deserialize")]
            map: BTreeMap<String, f64>,
        }

        fn read(json: &str) -> Result<BTreeMap<String, f64>, String> {
            serde_json::from_str::<Holder>(json).map(|h| h.map).map_err(|e| e.to_string())
        }

        #[test]
        fn nested_tables_are_dotted_names() {
            let nested = read(r#"{"map": {"mass": 0.1, "com": {"arm": {"x": 2}}, "origin.j1": 3}}"#).unwrap();
            let keys: Vec<&str> = nested.keys().map(String::as_str).collect();
            assert_eq!(keys, ["com.arm.x", "mass", "origin.j1"]);
            assert_eq!(nested["com.arm.x"], 2.0);
        }

        #[test]
        fn the_same_name_nested_and_quoted_is_refused() {
            let e = read(r#"{"map": {"mass.arm": 0.1, "mass": {"arm": 0.2}}}"#).unwrap_err();
            assert!(e.contains("`mass.arm` is given twice"), "{e}");
        }

        #[test]
        fn a_wrong_value_reads_as_the_value_type_says() {
            let e = read(r#"{"map": {"mass": {"arm": "heavy"}}}"#).unwrap_err();
            assert!(e.contains("invalid type: string \"heavy\", expected f64"), "{e}");
        }
    }
}
