//! From URDF text to a validated serial chain.
//!
//! A URDF file describes a tree of links joined by joints. rmuq simulates one
//! path through it, from a base link held fixed in the world to a tip link,
//! as a chain of rigid bodies each moved by one actuated joint. Everything
//! that is refused is refused here, by name, before any dynamics run: the
//! dynamics code may then assume a physical, well-formed chain.
//!
//! Fixed joints are merged: a link attached by a fixed joint (on the path or
//! hanging off it) becomes part of the moving body above it, its mass, centre
//! of mass and inertia combined by the parallel-axis theorem. Moving joints
//! off the path (a gripper's fingers below the tip, a head on a torso, a
//! second arm) are *locked*: held at one position, they are fixed joints
//! too, and their links merge in the same way, as a reduced model of the
//! whole tree keeps their mass where it hangs. Links above the base, and
//! the base's own attachments, never move and are ignored.

use std::collections::{BTreeMap, HashMap, HashSet};

use nalgebra::{Matrix3, Vector3};

use super::SerialError;
use super::inertia::{Accumulator, Body};
use super::spatial::{Placement, axis_rotation};

/// The most actuated joints a chain may have. The engine compiles the
/// dynamics for each joint count 1..=12 as its own fixed-size code (one
/// monomorphisation per count), and the random-matrix germs are n x n
/// Wishart matrices drawn per sample and step; 12 covers a torso lift under
/// a 7-joint arm and a humanoid's arm counted from the pelvis.
pub const MAX_JOINTS: usize = 12;

/// How an actuated joint moves its body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (rad), within position limits.
    Revolute,
    /// Rotation about the axis (rad), unlimited.
    Continuous,
    /// Translation along the axis (m).
    Prismatic,
}

impl JointKind {
    pub fn is_prismatic(self) -> bool {
        self == JointKind::Prismatic
    }
}

/// One actuated joint of the chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    pub kind: JointKind,
    /// The joint frame in the frame of the body before it (the previous
    /// moving body, or the base), fixed joints in between folded in.
    pub origin: Placement,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits (rad or m), `None` when unlimited (continuous joints,
    /// or a URDF limit with `lower = upper`, which URDF uses for "not given").
    pub limits: Option<(f64, f64)>,
    /// Viscous damping from `<dynamics damping>` (N m s/rad or N s/m), ≥ 0.
    pub damping: f64,
    /// Scale of the joint's column of the input matrix B (gear ratio times
    /// torque constant); 1 by default, as URDF has no such field.
    pub gear: f64,
    /// The file's effort limit `<limit effort>` (N m or N), `None` where it
    /// gives none (absent or 0).
    pub effort: Option<f64>,
    /// The file's `<dynamics friction>` (N m or N): read for reporting only,
    /// as the model has no Coulomb friction.
    pub friction: f64,
}

/// A moving joint off the chain, held at one position.
#[derive(Clone, Debug, PartialEq)]
pub struct LockedJoint {
    /// The URDF joint name.
    pub name: String,
    /// The position it is held at (rad or m).
    pub position: f64,
    /// The joint it follows when it is a mimic joint (`<mimic joint>`): its
    /// position is then `multiplier * leader + offset`.
    pub mimics: Option<String>,
    /// The link it moved (now merged).
    pub link: String,
    /// The moving body its links merge into (the link of that body), or
    /// `None` where it hangs from the base and so never moves.
    pub body: Option<String>,
}

/// A validated serial chain: `joints[i]` moves `bodies[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The URDF robot name.
    pub robot: String,
    pub base_link: String,
    pub tip_link: String,
    pub joints: Vec<Joint>,
    pub bodies: Vec<Body>,
    /// The tip link's frame in the last body's frame.
    pub tip: Placement,
    /// The moving joints off the chain, held at their positions, in the order
    /// the walk meets them: what hangs from the base, then down the chain,
    /// each branch depth first.
    pub locked: Vec<LockedJoint>,
}

impl Chain {
    /// Parses URDF text and extracts the chain from `base_link` (default:
    /// the root link) to `tip_link` (default: the single leaf a joint moves), every moving
    /// joint off it locked at its default position.
    pub fn from_urdf(text: &str, base_link: Option<&str>, tip_link: Option<&str>) -> Result<Chain, SerialError> {
        Chain::from_urdf_locking(text, base_link, tip_link, &BTreeMap::new())
    }

    /// [`Chain::from_urdf`] with chosen positions (rad or m) for joints off
    /// the chain; the others are held at 0 clamped into their limits.
    pub fn from_urdf_locking(
        text: &str,
        base_link: Option<&str>,
        tip_link: Option<&str>,
        locked: &BTreeMap<String, f64>,
    ) -> Result<Chain, SerialError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| SerialError::Parse(e.to_string()))?;
        Tree::new(&robot)?.chain(&robot.name, base_link, tip_link, locked)
    }

    /// The mass of everything that moves (kg): the sum of the bodies'.
    pub fn moving_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }
}

/// The links and joints of a URDF file, indexed for walking.
struct Tree<'a> {
    links: HashMap<&'a str, &'a urdf_rs::Link>,
    /// Joint index by child link.
    parent_joint: HashMap<&'a str, usize>,
    /// Joint indices by parent link, in file order.
    child_joints: HashMap<&'a str, Vec<usize>>,
    joints: &'a [urdf_rs::Joint],
    link_order: Vec<&'a str>,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Tree<'a>, SerialError> {
        let mut links = HashMap::new();
        for link in &robot.links {
            if links.insert(link.name.as_str(), link).is_some() {
                return Err(SerialError::Structure(format!("link '{}' is defined twice", link.name)));
            }
        }
        let mut parent_joint = HashMap::new();
        let mut child_joints: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, joint) in robot.joints.iter().enumerate() {
            for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
                if !links.contains_key(link.as_str()) {
                    return Err(SerialError::Structure(format!(
                        "joint '{}' names {role} link '{link}', which is not defined",
                        joint.name
                    )));
                }
            }
            if let Some(&other) = parent_joint.get(joint.child.link.as_str()) {
                let other: &urdf_rs::Joint = &robot.joints[other];
                return Err(SerialError::Structure(format!(
                    "link '{}' has two parents (joints '{}' and '{}'): a closed loop, which a serial chain cannot have",
                    joint.child.link, other.name, joint.name
                )));
            }
            parent_joint.insert(joint.child.link.as_str(), i);
            child_joints.entry(joint.parent.link.as_str()).or_default().push(i);
        }
        let link_order = robot.links.iter().map(|l| l.name.as_str()).collect();
        let tree = Tree { links, parent_joint, child_joints, joints: &robot.joints, link_order };
        tree.refuse_cycles()?;
        Ok(tree)
    }

    /// With one parent per link, a loop is a cycle of parents with no root.
    fn refuse_cycles(&self) -> Result<(), SerialError> {
        for &start in &self.link_order {
            let mut seen = vec![start];
            let mut link = start;
            while let Some(&j) = self.parent_joint.get(link) {
                link = self.joints[j].parent.link.as_str();
                if link == start {
                    seen.reverse();
                    return Err(SerialError::Structure(format!(
                        "the links {} form a closed loop, which a serial chain cannot have",
                        seen.iter().map(|l| format!("'{l}'")).collect::<Vec<_>>().join(", ")
                    )));
                }
                if seen.contains(&link) {
                    break;
                }
                seen.push(link);
            }
        }
        Ok(())
    }

    fn children(&self, link: &str) -> &[usize] {
        self.child_joints.get(link).map(Vec::as_slice).unwrap_or(&[])
    }

    fn known(&self, link: &str, role: &str) -> Result<(), SerialError> {
        if self.links.contains_key(link) {
            Ok(())
        } else {
            let mut names: Vec<&str> = self.link_order.clone();
            names.sort_unstable();
            Err(SerialError::Structure(format!("unknown {role} '{link}': the file's links are {}", names.join(", "))))
        }
    }

    fn default_base(&self) -> Result<&'a str, SerialError> {
        let roots: Vec<&str> = self.link_order.iter().copied().filter(|l| !self.parent_joint.contains_key(l)).collect();
        match roots.as_slice() {
            [root] => Ok(root),
            [] => Err(SerialError::Structure("the file has no links".into())),
            _ => Err(SerialError::Structure(format!(
                "the file has several root links ({}): choose one with base_link",
                roots.join(", ")
            ))),
        }
    }

    fn default_tip(&self, base: &str) -> Result<&'a str, SerialError> {
        let mut leaves: Vec<&str> =
            self.below(base).into_iter().filter(|&link| link != base && self.children(link).is_empty()).collect();
        leaves.sort_unstable();
        // A frame fixed to the base itself (a vendor's `base` or `world`
        // frame beside the arm) is no tool tip: only a leaf that some joint
        // moves is one.
        let moved: Vec<&str> = leaves.iter().copied().filter(|leaf| self.moves(base, leaf)).collect();
        let name = |leaf: &str| self.links[leaf].name.as_str();
        match (moved.as_slice(), leaves.as_slice()) {
            ([leaf], _) | (_, [leaf]) => Ok(name(leaf)),
            (_, []) => Err(SerialError::Structure(format!("no link hangs below base link '{base}'"))),
            _ => Err(SerialError::Structure(format!(
                "the tree below '{base}' has several leaves ({}): choose one with tip_link",
                if moved.is_empty() { leaves.join(", ") } else { moved.join(", ") }
            ))),
        }
    }

    /// Whether a joint that is not fixed lies between `base` and `leaf`.
    fn moves(&self, base: &str, leaf: &str) -> bool {
        self.path(base, leaf)
            .is_ok_and(|path| path.iter().any(|&j| !matches!(self.joints[j].joint_type, urdf_rs::JointType::Fixed)))
    }

    /// The joints from `base` down to `tip`, in order.
    fn path(&self, base: &str, tip: &str) -> Result<Vec<usize>, SerialError> {
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            match self.parent_joint.get(link) {
                Some(&j) => {
                    path.push(j);
                    link = self.joints[j].parent.link.as_str();
                }
                None => {
                    return Err(SerialError::Structure(format!("tip link '{tip}' is not below base link '{base}'")));
                }
            }
        }
        path.reverse();
        Ok(path)
    }

    fn chain(
        &self,
        robot: &str,
        base: Option<&str>,
        tip: Option<&str>,
        chosen: &BTreeMap<String, f64>,
    ) -> Result<Chain, SerialError> {
        let base = match base {
            Some(b) => {
                self.known(b, "base link")?;
                b
            }
            None => self.default_base()?,
        };
        let tip = match tip {
            Some(t) => {
                self.known(t, "tip link")?;
                t
            }
            None => self.default_tip(base)?,
        };
        if base == tip {
            return Err(SerialError::Structure(format!("base link and tip link are both '{base}'")));
        }
        let path = self.path(base, tip)?;
        let on_path: HashSet<usize> = path.iter().copied().collect();
        let actuated = path.iter().filter(|&&j| kind_of(&self.joints[j]).ok().flatten().is_some()).count();
        if actuated > MAX_JOINTS {
            return Err(SerialError::TooManyJoints { count: actuated, base: base.into(), tip: tip.into() });
        }
        let walk = Walk { tree: self, on_path, positions: self.lock_positions(base, &path, chosen)? };

        let mut joints = Vec::new();
        let mut bodies: Vec<Body> = Vec::new();
        let mut locked = Vec::new();
        let mut body: Option<Accumulator> = None;
        // What hangs from the base never moves; its locked joints are still reported.
        walk.merge_branches(base, &Placement::identity(), None, &mut locked)?;
        // The frame of the current link in the frame of the current body (or the base).
        let mut frame = Placement::identity();
        for &j in &path {
            let joint = &self.joints[j];
            let link = self.links[joint.child.link.as_str()];
            let here = frame.then(&Placement::of(&joint.origin));
            match kind_of(joint)? {
                None => {
                    frame = here;
                    if let Some(b) = body.as_mut() {
                        b.add(link, &frame)?;
                        b.merged.push(link.name.clone());
                    }
                }
                Some(kind) => {
                    if let Some(b) = body.take() {
                        bodies.push(b.finish()?);
                    }
                    joints.push(actuated_joint(joint, kind, here)?);
                    frame = Placement::identity();
                    let mut b = Accumulator::new(&link.name);
                    b.add(link, &frame)?;
                    body = Some(b);
                }
            }
            walk.merge_branches(&link.name, &frame, body.as_mut(), &mut locked)?;
        }
        let Some(last) = body.take() else {
            return Err(SerialError::Structure(format!(
                "the chain from '{base}' to '{tip}' has no actuated joint (revolute, continuous or prismatic)"
            )));
        };
        bodies.push(last.finish()?);
        Ok(Chain {
            robot: robot.into(),
            base_link: base.into(),
            tip_link: tip.into(),
            joints,
            bodies,
            tip: frame,
            locked,
        })
    }

    /// The links below `base`, the base included.
    fn below<'s>(&'s self, base: &'s str) -> HashSet<&'s str> {
        let mut links = HashSet::new();
        let mut stack = vec![base];
        while let Some(link) = stack.pop() {
            links.insert(link);
            stack.extend(self.children(link).iter().map(|&j| self.joints[j].child.link.as_str()));
        }
        links
    }

    /// The position of every moving joint below `base` and off `path`, by
    /// joint index: the chosen one, else 0 clamped into the joint's limits;
    /// a mimic joint's from its leader's. Refuses a choice that names no
    /// such joint or leaves its limits, and a mimic joint tied to the chain.
    fn lock_positions(
        &self,
        base: &'a str,
        path: &[usize],
        chosen: &BTreeMap<String, f64>,
    ) -> Result<HashMap<usize, f64>, SerialError> {
        let below = self.below(base);
        let index: HashMap<&str, usize> = self.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i)).collect();
        for (name, &value) in chosen {
            let refuse = |reason: String| Err(SerialError::Locked { joint: name.clone(), reason });
            let Some(&j) = index.get(name.as_str()) else {
                let mut lockable: Vec<&str> = (0..self.joints.len())
                    .filter(|j| self.lockable(*j, &below, path))
                    .map(|j| self.joints[j].name.as_str())
                    .collect();
                lockable.sort_unstable();
                let lockable = if lockable.is_empty() { "none".to_string() } else { lockable.join(", ") };
                return refuse(format!("the file has no such joint; the joints off the chain are: {lockable}"));
            };
            let joint = &self.joints[j];
            if path.contains(&j) {
                return refuse("moves on the chain: only joints off the chain are locked".into());
            }
            if kind_of(joint)?.is_none() {
                return refuse("is a fixed joint: it has no position to choose".into());
            }
            if let Some(mimic) = &joint.mimic {
                return refuse(format!(
                    "mimics '{}' and follows it: choose that joint's position instead",
                    mimic.joint
                ));
            }
            if !below.contains(joint.parent.link.as_str()) {
                return refuse(format!("does not hang below base link '{base}': it never moves"));
            }
            if !value.is_finite() {
                return refuse(format!("must be a finite position (got {value})"));
            }
            if let Some((lo, hi)) = limits_of(joint)?
                && !(lo..=hi).contains(&value)
            {
                return refuse(format!("must be within the joint's limits [{lo}, {hi}] (got {value})"));
            }
        }
        let mut positions = HashMap::new();
        let leaders = (0..self.joints.len()).filter(|&j| self.joints[j].mimic.is_none());
        for j in leaders.filter(|&j| self.lockable(j, &below, path)) {
            let joint = &self.joints[j];
            let default = limits_of(joint)?.map_or(0.0, |(lo, hi)| 0.0_f64.clamp(lo, hi));
            positions.insert(j, chosen.get(&joint.name).copied().unwrap_or(default));
        }
        for (j, joint) in self.joints.iter().enumerate() {
            let Some(mimic) = &joint.mimic else { continue };
            if kind_of(joint)?.is_none() || !below.contains(joint.parent.link.as_str()) {
                continue;
            }
            let err = |reason: String| Err(SerialError::Joint { joint: joint.name.clone(), reason });
            let leader = mimic.joint.as_str();
            if path.contains(&j) {
                return err(format!(
                    "mimics '{leader}' but moves on the chain: a mimic joint cannot be one of the chain's \
                     independent joints (end the chain above it with tip_link, or make it fixed)"
                ));
            }
            let (multiplier, offset) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
            if !(multiplier.is_finite() && offset.is_finite()) {
                return err(format!("mimic multiplier {multiplier} and offset {offset} must be finite"));
            }
            let Some(&l) = index.get(leader) else {
                return err(format!("mimics '{leader}', which the file does not define"));
            };
            if path.contains(&l) {
                return err(format!(
                    "mimics '{leader}', which moves on the chain: a locked joint cannot follow a moving one"
                ));
            }
            let Some(&at) = positions.get(&l) else {
                return err(format!(
                    "mimics '{leader}', which is not a moving joint below the base that could lead it \
                     (a fixed joint, another mimic joint, or above base link '{base}')"
                ));
            };
            positions.insert(j, multiplier * at + offset);
        }
        Ok(positions)
    }

    /// Whether joint `j` moves, hangs below the base and is off the path.
    fn lockable(&self, j: usize, below: &HashSet<&str>, path: &[usize]) -> bool {
        let joint = &self.joints[j];
        !path.contains(&j)
            && below.contains(joint.parent.link.as_str())
            && matches!(kind_of(joint), Ok(Some(_)))
            && joint.mimic.is_none()
    }
}

/// The walk of what hangs off the chain: the path, and where each locked
/// joint is held.
struct Walk<'t, 'a> {
    tree: &'t Tree<'a>,
    on_path: HashSet<usize>,
    positions: HashMap<usize, f64>,
}

impl Walk<'_, '_> {
    /// Merges into `body` every link hanging from `link` off the path,
    /// through fixed joints and locked ones, whose frame sits at `frame` in
    /// the body's frame, and records the locked joints met. With no body
    /// (what hangs from the base) nothing is merged, as it never moves.
    fn merge_branches(
        &self,
        link: &str,
        frame: &Placement,
        mut body: Option<&mut Accumulator>,
        locked: &mut Vec<LockedJoint>,
    ) -> Result<(), SerialError> {
        for &j in self.tree.children(link) {
            if self.on_path.contains(&j) {
                continue;
            }
            let joint = &self.tree.joints[j];
            let child = self.tree.links[joint.child.link.as_str()];
            let mut here = frame.then(&Placement::of(&joint.origin));
            if let Some(kind) = kind_of(joint)? {
                let position = self.positions[&j];
                here = here.then(&joint_motion(kind, &unit_axis(joint)?, position));
                locked.push(LockedJoint {
                    name: joint.name.clone(),
                    position,
                    mimics: joint.mimic.as_ref().map(|m| m.joint.clone()),
                    link: child.name.clone(),
                    body: body.as_ref().map(|b| b.link.clone()),
                });
            }
            if let Some(b) = body.as_deref_mut() {
                b.add(child, &here)?;
                b.merged.push(child.name.clone());
            }
            self.merge_branches(&child.name, &here, body.as_deref_mut(), locked)?;
        }
        Ok(())
    }
}

/// The placement of a joint's child frame in its joint frame at `position`.
fn joint_motion(kind: JointKind, axis: &Vector3<f64>, position: f64) -> Placement {
    match kind {
        JointKind::Prismatic => Placement { position: axis * position, rotation: Matrix3::identity() },
        JointKind::Revolute | JointKind::Continuous => {
            Placement { position: Vector3::zeros(), rotation: axis_rotation(axis, position) }
        }
    }
}

/// `Some(kind)` for an actuated joint, `None` for a fixed one, an error for the rest.
fn kind_of(joint: &urdf_rs::Joint) -> Result<Option<JointKind>, SerialError> {
    use urdf_rs::JointType as T;
    match joint.joint_type {
        T::Revolute => Ok(Some(JointKind::Revolute)),
        T::Continuous => Ok(Some(JointKind::Continuous)),
        T::Prismatic => Ok(Some(JointKind::Prismatic)),
        T::Fixed => Ok(None),
        ref other => Err(SerialError::Joint {
            joint: joint.name.clone(),
            reason: format!(
                "type {} is not supported (revolute, continuous, prismatic or fixed)",
                format!("{other:?}").to_lowercase()
            ),
        }),
    }
}

fn actuated_joint(joint: &urdf_rs::Joint, kind: JointKind, origin: Placement) -> Result<Joint, SerialError> {
    let err = |reason: String| SerialError::Joint { joint: joint.name.clone(), reason };
    let axis = unit_axis(joint)?;
    let limits = limits_of(joint)?;
    let (damping, friction) = joint.dynamics.as_ref().map_or((0.0, 0.0), |d| (d.damping, d.friction));
    if !(damping >= 0.0) || !damping.is_finite() {
        return Err(err(format!("damping {damping} must be finite and >= 0")));
    }
    let effort = joint.limit.effort;
    if !(effort >= 0.0) || !effort.is_finite() {
        return Err(err(format!("effort limit {effort} must be finite and >= 0 (0: none given)")));
    }
    let effort = (effort > 0.0).then_some(effort);
    Ok(Joint { name: joint.name.clone(), kind, origin, axis, limits, damping, gear: 1.0, effort, friction })
}

/// A moving joint's unit axis, refused when it has no direction.
fn unit_axis(joint: &urdf_rs::Joint) -> Result<Vector3<f64>, SerialError> {
    let axis = Vector3::from(joint.axis.xyz.0);
    let norm = axis.norm();
    if !(norm > 1e-9) || !norm.is_finite() {
        return Err(SerialError::Joint {
            joint: joint.name.clone(),
            reason: format!("axis ({}, {}, {}) has no direction", axis.x, axis.y, axis.z),
        });
    }
    Ok(axis / norm)
}

/// A moving joint's position limits, `None` for a continuous joint or a URDF
/// limit with `lower = upper` (URDF's "not given").
fn limits_of(joint: &urdf_rs::Joint) -> Result<Option<(f64, f64)>, SerialError> {
    let err = |reason: String| Err(SerialError::Joint { joint: joint.name.clone(), reason });
    let (lower, upper) = (joint.limit.lower, joint.limit.upper);
    match joint.joint_type {
        urdf_rs::JointType::Continuous => Ok(None),
        _ if !(lower.is_finite() && upper.is_finite()) => err("limits must be finite".into()),
        _ if lower > upper => err(format!("lower limit {lower} is above upper limit {upper}")),
        _ if lower == upper => Ok(None),
        _ => Ok(Some((lower, upper))),
    }
}
